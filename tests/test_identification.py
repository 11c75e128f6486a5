"""Identification from bags (ebooster_tools.identification / identify, issue 20): each fit on a
synthetic record with known parameters, the identifiability report, the params overlay's
checks, and one short offline run through a bag."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_tools import identification as idf
from ebooster_tools import identify, offline

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
BAR = 1e5
DT = 1e-3


@pytest.fixture(scope="module")
def nominal() -> idf.Nominal:
    return identify.load_nominal(CONFIG)[0]


def record(
    t: np.ndarray,
    x: np.ndarray,
    iq: np.ndarray,
    p: np.ndarray,
    n: float,
    cmd: np.ndarray | None = None,
    vehicle: tuple[np.ndarray, ...] | None = None,
) -> idf.Record:
    step = 2 * math.pi / 4096
    angle = np.round(n * x / step) * step  # the rotor sensor's 12 bits
    vt, speed, accel, drive = vehicle if vehicle is not None else (np.zeros(0),) * 4
    return idf.Record(
        t=t,
        angle=angle,
        iq=iq,
        p=p,
        ok=np.ones(len(t), dtype=bool),
        cmd=cmd if cmd is not None else np.full(len(t), np.nan),
        vt=vt,
        speed=speed,
        accel=accel,
        drive=drive,
    )


def test_rod_fit_recovers_known_mechanics(nominal: idf.Nominal) -> None:
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 30.0, DT)
    x = 4.5e-3 + 2.5e-3 * np.sin(2 * np.pi * 0.7 * t) + 0.4e-3 * np.sin(2 * np.pi * 3.1 * t)
    v = np.gradient(x, DT)
    a = np.gradient(v, DT)
    p = 80 * BAR * (np.maximum(x - 1.5e-3, 0.0) / 6e-3) ** 2
    n, area = nominal.ratio, nominal.piston_area
    kt, m_eq, f0, k, fc, mu, b = 0.034, 290.0, 40.0, 2500.0, 38.0, 0.1, 300.0
    force = m_eq * a + area * p + f0 + k * x + np.sign(v) * (fc + mu * area * p) + b * v
    iq = force / (n * kt) + 0.2 * rng.standard_normal(len(t))
    est, used = idf.fit_rod([record(t, x, iq, p, n)], nominal)
    assert used > 5000
    assert est["torque_constant"].value == pytest.approx(kt, rel=0.02)
    j = (m_eq - nominal.moving_mass) / n**2
    assert est["rotor_inertia"].value == pytest.approx(j, rel=0.05)
    assert est["load_friction"].value == pytest.approx(mu, rel=0.05)
    assert est["coulomb_friction"].value == pytest.approx(fc, rel=0.10)
    for e in est.values():
        assert math.isfinite(e.std) == e.identifiable
    # Below 20 mm/s the viscous force (< 6 N) is not told from the Coulomb level: reported.
    assert not est["viscous_friction"].identifiable
    assert est["viscous_friction"].value == est["viscous_friction"].prior


def test_pv_fit_recovers_curve_and_hysteresis(nominal: idf.Nominal) -> None:
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 40.0, DT)
    p = (0.5 + 79.5 * (1 - np.abs(t - 20.0) / 20.0)) * BAR  # 0.5 -> 80 -> 0.5 bar
    s = np.where(t < 20.0, 1.0, -1.0)
    q = np.array([1.2e-3, 40e-6, 4.5e-3, 3.5, 8e-5])
    x = idf.pv_model(q, p, s)
    p_meas = p + 3000.0 * rng.standard_normal(len(t))
    est, q_fit, used, _ = idf.fit_pv(
        [record(t, x, np.zeros(len(t)), p_meas, nominal.ratio)], nominal
    )
    assert used > 1000
    grid = np.linspace(10, 80, 8) * BAR
    true_x = idf.pv_model(q, grid, np.zeros_like(grid))
    fit_x = idf.pv_model(q_fit, grid, np.zeros_like(grid))
    assert np.max(np.abs(fit_x - true_x) / (true_x - q[0])) < 0.02
    assert est["pv_hysteresis"].value == pytest.approx(q[1], abs=10e-6)
    assert est["pv_travel_80bar"].identifiable


def brake_record(theta: float, brake: bool) -> idf.Record:
    """Vehicle samples coasting from 30 m/s, with brake pulses to 40 bar when ``brake``."""
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 12.0, DT)
    p = np.where(
        brake & (np.mod(t, 3.0) > 1.0),
        40 * BAR * np.sin(np.pi * (np.mod(t, 3.0) - 1) / 2) ** 2,
        0.0,
    )
    vt = np.arange(0.0, 12.0, 0.01)
    pv = np.interp(vt - 0.02, t, p)
    c0, c2 = 0.11, 3.5e-4
    speed = np.zeros(len(vt))
    speed[0] = 30.0
    decel = theta * np.maximum(pv - 0.5 * BAR, 0.0) + c0 + c2 * 30.0**2
    for i in range(1, len(vt)):
        decel[i] = theta * max(pv[i] - 0.5 * BAR, 0.0) + c0 + c2 * speed[i - 1] ** 2
        speed[i] = speed[i - 1] - 0.01 * decel[i]
    accel = -decel + 0.02 * rng.standard_normal(len(vt))
    x = np.full(len(t), 1e-3)
    return record(t, x, np.zeros(len(t)), p, 3142.0, vehicle=(vt, speed, accel, np.zeros(len(vt))))


def test_brake_effectiveness_and_unexcited(nominal: idf.Nominal) -> None:
    theta = 1.3e-6
    est, used = idf.fit_brake([brake_record(theta, True)], nominal)
    assert used > 500
    assert est["effectiveness"].identifiable
    assert est["effectiveness"].value == pytest.approx(theta, rel=0.02)
    assert est["brake_lag"].value == pytest.approx(0.02, abs=0.011)
    # Coasting only: no braking while driving, the effectiveness is not guessed.
    none, _ = idf.fit_brake([brake_record(theta, False)], nominal)
    assert not none["effectiveness"].identifiable
    assert none["effectiveness"].value == nominal.effectiveness
    # An identification without it leaves the inverse model out of the overlay.
    res = idf.Result(estimates=none)
    nom, cp, ip = identify.load_nominal(CONFIG)
    pp = offline.load_configs(CONFIG)[0]
    ov = identify.overlay(res, nom, cp, ip, pp, {"inverse_model", "plant"})
    assert "inverse_model" not in ov and "plant" not in ov


def test_dead_time_from_command_to_current() -> None:
    rng = np.random.default_rng(6)
    n = 5000
    cmd = np.cumsum(rng.standard_normal(n)) * 0.5
    lag = 4
    iq = np.zeros(n)
    iq[lag:] = cmd[:-lag]
    iq += 0.05 * rng.standard_normal(n)
    t = np.arange(n) * DT
    rec = record(t, np.full(n, 1e-3), iq, np.zeros(n), 3142.0, cmd=cmd)
    d, _, used = idf.dead_time([rec])
    assert used > 1000
    assert d == pytest.approx((lag - 1) * DT)


def test_overlay_unknown_keys_and_nodes(tmp_path: Path) -> None:
    good = tmp_path / "good.yaml"
    good.write_text(
        "pressure_controller:\n  ros__parameters:\n    nominal:\n      coulomb_friction: 33.0\n"
        "plant:\n  ros__parameters:\n    transmission:\n      coulomb_friction: 40.0\n"
    )
    pp, cp = offline.load_configs(CONFIG, good)[:2]
    assert cp.nominal.coulomb_friction == 33.0
    assert pp.transmission.coulomb_friction == 40.0
    bad_key = tmp_path / "bad_key.yaml"
    bad_key.write_text(
        "plant:\n  ros__parameters:\n    transmission:\n      colomb_friction: 1.0\n"
    )
    with pytest.raises(paramspec.ConfigError, match="colomb_friction"):
        offline.load_configs(CONFIG, bad_key)
    bad_node = tmp_path / "bad_node.yaml"
    bad_node.write_text("plnat:\n  ros__parameters:\n    x: 1.0\n")
    with pytest.raises(paramspec.ConfigError, match="plnat"):
        paramspec.read_overlay(bad_node)
    assert offline.main(["--params", str(bad_key), "--check-params"]) == 2
    assert offline.main(["--params", str(good), "--check-params"]) == 0


def test_offline_bag_identified(tmp_path: Path) -> None:
    """A short brake at rest offline, through a bag: the dead time of the offline loop (the
    sensor's sample + the runner's 1-sample hop) and an overlay the runner accepts."""
    sc = scenario_mod.parse(
        {
            "duration": 4.0,
            "road": {"mu": 1.0, "grade": 0.0},
            "ego": {"speed": 0.0},
            "commands": [[0.0, 0.0], [0.3, 0.0], [1.0, 6.0], [2.0, 6.0], [2.6, 0.0], [4.0, 0.0]],
        },
        "short_brake",
    )
    bag = tmp_path / "bag"
    counts = offline.write_bag(bag, offline.simulate(sc, CONFIG))
    assert counts["/ebooster/state"] > 3900 and counts["/vehicle/state"] >= 399
    rec = identify.read_record(bag)
    nom, cp, ip = identify.load_nominal(CONFIG)
    res = idf.identify([rec], nom)
    pp = offline.load_configs(CONFIG)[0]
    assert res.estimates["dead_time"].value == pytest.approx(
        (pp.sensors.delay_samples + 1) * pp.sim.state_period
    )
    assert not res.estimates["effectiveness"].identifiable  # at rest: no deceleration
    out = tmp_path / "params.yaml"
    identify.write_overlay(
        out, identify.overlay(res, nom, cp, ip, pp, {"pressure_controller"}), res, [bag]
    )
    assert offline.main(["--params", str(out), "--check-params"]) == 0
    # The replay through the plant model the run had reproduces the bag (sensor noise apart).
    v = identify.validate(bag, CONFIG, out, tmp_path / "report")
    assert v["pressure_bar"]["rms"] < 0.3 and v["rod_travel_mm"]["rms"] < 0.05
    assert (tmp_path / "report" / "validation.png").stat().st_size > 0
