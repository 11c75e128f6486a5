"""Unit tests of the ROS-free building blocks: parameter sets, PI/PID, inverse model."""

from __future__ import annotations

import math

import pytest

from conftest import CONFIG, make_scenario
from ebooster_common import paramspec, scenario
from ebooster_control.cascade import interp
from ebooster_control.inverse_model import (
    SOURCE_ACC,
    SOURCE_EMERGENCY,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
    pressure_for_deceleration,
)
from ebooster_control.pid import IncrementalPid, PiController, rate_limit
from ebooster_plant.params import PlantParams


def test_params_missing_key_is_named() -> None:
    flat = paramspec.read_params_file(CONFIG / "plant.yaml", "plant")
    del flat["motor.resistance"]
    with pytest.raises(paramspec.ConfigError, match="motor.resistance"):
        paramspec.from_flat(PlantParams, flat)


def test_params_out_of_range_rejected() -> None:
    flat = paramspec.read_params_file(CONFIG / "plant.yaml", "plant")
    flat["vehicle.mass"] = -5.0
    with pytest.raises(paramspec.ConfigError, match="vehicle.mass"):
        paramspec.from_flat(PlantParams, flat)
    flat["vehicle.mass"] = float("nan")
    with pytest.raises(paramspec.ConfigError, match="not finite"):
        paramspec.from_flat(PlantParams, flat)


def test_scenario_rejects_bad_profile() -> None:
    with pytest.raises(scenario.ScenarioError, match="times must not decrease"):
        make_scenario(commands=[[1.0, 2.0], [0.5, 1.0]])
    with pytest.raises(scenario.ScenarioError, match="duration"):
        scenario.parse({"road": {"mu": 1, "grade": 0}}, "x")


def test_pi_exact_steps_and_semantics() -> None:
    pi = PiController(kp=2.0, ki=1.0, lo=-100, hi=100, tracking_time=1.0)
    assert pi.step(1.0, 1.0) == 2.0  # kp e + integral(0) ; integral becomes 1
    assert pi.step(1.0, 1.0) == 3.0
    assert pi.step(0.0, 50.0) == 3.0  # dt == 0 returns the last output
    with pytest.raises(ValueError, match="dt"):
        pi.step(-1.0, 1.0)
    with pytest.raises(ValueError, match="non-finite"):
        pi.step(1.0, math.nan)


def test_pi_anti_windup_unwinds() -> None:
    pi = PiController(kp=1.0, ki=10.0, lo=-1.0, hi=1.0, tracking_time=0.01)
    for _ in range(1000):
        pi.step(0.01, 5.0)
    assert pi.output == 1.0 and pi.saturated
    assert pi.integral < 2.0  # back-calculation kept the integrator near the limit
    pi.step(0.01, -1.0)
    pi.step(0.01, -1.0)
    assert pi.output < 1.0  # leaves saturation at once when the error reverses


def test_incremental_pid_matches_eq1() -> None:
    pid = IncrementalPid(kp=2.0, ti=1.0, td=0.0, lo=-1e9, hi=1e9)
    errs = [1.0, 2.0, 0.5]
    outs = [pid.step(1.0, e) for e in errs]
    # eq. (1): u(n) = kp (e(n) + T/Ti sum e)
    assert outs == [2.0 * (1.0 + 1.0), 2.0 * (2.0 + 3.0), 2.0 * (0.5 + 3.5)]
    pid2 = IncrementalPid(kp=1.0, ti=1.0, td=0.0, lo=-1.0, hi=1.0)
    for _ in range(50):
        pid2.step(1.0, 10.0)
    assert pid2.output == 1.0
    assert pid2.step(1.0, -0.5) < 1.0  # the velocity form does not wind up


def test_rate_limit_and_interp() -> None:
    assert rate_limit(0.0, 10.0, 2.0, 5.0, 1.0) == 2.0
    assert rate_limit(10.0, 0.0, 2.0, 5.0, 1.0) == 5.0
    assert interp(1.5, (0.0, 1.0, 2.0), (0.0, 10.0, 30.0)) == 20.0
    assert interp(-1.0, (0.0, 1.0), (3.0, 4.0)) == 3.0


def test_inverse_model_by_hand(inv_params) -> None:  # type: ignore[no-untyped-def]
    v = inv_params.vehicle
    decel, speed = 3.0, 20.0
    p, achieved, limited = pressure_for_deceleration(v, decel, speed, 0.0)
    g = 9.80665
    f_need = (
        v.mass * v.rotating_mass_factor * decel
        - v.rolling_resistance * v.mass * g
        - 0.5 * v.air_density * v.drag_area * speed**2
    )
    p_hand = v.pushout_pressure + f_need * v.wheel_radius / (
        2 * (v.front_brake_factor + v.rear_brake_factor)
    )
    assert p == pytest.approx(p_hand, rel=1e-12)
    assert achieved == pytest.approx(decel, rel=1e-12) and not limited
    # Uphill helps: less pressure for the same deceleration.
    p_up, _, _ = pressure_for_deceleration(v, decel, speed, 0.05)
    assert p_up < p
    # Adhesion: 15 m/s^2 is beyond mu = 1.0 and gets capped.
    p_hi, a_hi, lim_hi = pressure_for_deceleration(v, 15.0, speed, 0.0)
    assert lim_hi and a_hi < 10.0


def test_arbitration_and_rejection(inv_params) -> None:  # type: ignore[no-untyped-def]
    m = BrakeRequestManager(inv_params)
    m.set_vehicle(20.0, 0.0)
    assert m.submit(10.0, 10.0, 2.0, SOURCE_ACC, "acc", None) is None
    assert m.submit(10.0, None, 1.0, SOURCE_EXTERNAL, "external", None) is None
    for (stamp, decel, sid, frame), reason, text in (
        ((10.0, 1.0, "intruder", ""), "allow_list", "allow-list"),
        ((10.0, 50.0, "external", ""), "range", "outside"),
        ((10.0, math.nan, "external", ""), "non_finite", "non-finite"),
        ((8.0, 1.0, "external", ""), "stale", "stale"),
        ((11.0, 1.0, "external", ""), "future", "future"),
        ((10.0, 1.0, "external", "map"), "frame", "frame"),
    ):
        why = m.submit(10.0, stamp, decel, SOURCE_EXTERNAL, sid, None, frame)
        assert why is not None and why.reason == reason and text in why.text
    out = None
    for k in range(100):  # 1 s at 100 Hz: jerk-limited rise to the strongest request (2.0)
        m.submit(10.0 + k * 0.01, None, 2.0, SOURCE_ACC, "acc", None)
        out = m.step(10.0 + k * 0.01, 0.01)
    assert out is not None and out.source == SOURCE_ACC
    assert m.decel == pytest.approx(2.0)
    m.submit(11.0, None, 6.0, SOURCE_EMERGENCY, "aeb", None)
    m.step(11.0, 0.01)
    assert m.decel == pytest.approx(2.0 + 50.0 * 0.01)  # emergency jerk limit 50 m/s^3


def test_command_loss_holds_then_ramps(inv_params) -> None:  # type: ignore[no-untyped-def]
    a = inv_params.arbitration
    m = BrakeRequestManager(inv_params)
    m.set_vehicle(20.0, 0.0)
    t = 0.0
    for _ in range(200):
        m.submit(t, None, 2.0, SOURCE_ACC, "acc", None)
        m.step(t, 0.01)
        t += 0.01
    t_last = t
    decels = []
    while t < t_last + a.source_timeout + a.fallback_hold_time + 2.0:
        decels.append((t - t_last, m.step(t, 0.01).mode, m.decel))
        t += 0.01
    held = [d for dt, _, d in decels if dt < a.source_timeout + a.fallback_hold_time - 0.02]
    assert min(held) == pytest.approx(2.0)
    assert decels[-1][2] < 2.0 - a.fallback_jerk * 0.5  # ramping out afterwards
    # At standstill the brakes stay on after the command source is lost.
    m2 = BrakeRequestManager(inv_params)
    m2.set_vehicle(0.0, 0.0)
    m2.submit(0.0, None, 1.0, SOURCE_ACC, "acc", None)
    for k in range(500):
        out = m2.step(k * 0.01, 0.01)
    assert out.mode == 2 and out.pressure >= a.hold_pressure
