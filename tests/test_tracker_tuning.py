"""The ACC's radar tracker gains (config/acc_planner.yaml, ``tracker``): they are the
steady-state Kalman gains for the radar's noise figures (config/plant.yaml, sensors), the
tracked range rate is quieter than with the former alpha-beta gains without reacting later to
a braking lead, and the ACC command of full_speed_acc jitters less while braking."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are
from scipy.signal import butter, sosfiltfilt

from acc_planner.planner import AccParams
from acc_planner.tracker import TargetTracker, TrackerParams
from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_plant.params import PlantParams
from ebooster_tools import offline

CONFIG = Path(__file__).resolve().parents[1] / "config"
#: White relative acceleration of the constant-velocity model [m/s^2] (the tuning's choice,
#: config/acc_planner.yaml).
SIGMA_A = 3.0
#: The gains before this tuning (alpha, beta, rate_blend).
FORMER = TrackerParams(0.5, 0.1, 0.5, 0.5, 2, 5.0, 200.0)


@pytest.fixture(scope="module")
def tracker_params() -> TrackerParams:
    return paramspec.load(AccParams, CONFIG / "acc_planner.yaml", "acc_planner").tracker


def radar_noise() -> tuple[float, float, float]:
    """(range noise [m], range-rate noise [m/s], period [s]) of the plant's radar."""
    pp = paramspec.load(PlantParams, CONFIG / "plant.yaml", "plant")
    return pp.sensors.radar_range_noise, pp.sensors.radar_rate_noise, pp.sim.radar_period


def test_gains_are_the_steady_state_kalman_gains(tracker_params: TrackerParams) -> None:
    s_r, s_v, T = radar_noise()
    F = np.array([[1.0, T], [0.0, 1.0]])
    G = np.array([[T * T / 2.0], [T]])
    Q = G @ G.T * SIGMA_A**2
    R = np.diag([s_r**2, s_v**2])
    P = solve_discrete_are(F.T, np.eye(2), Q, R)  # a-priori covariance
    K = P @ np.linalg.inv(P + R)
    (k_rr, _), (k_vr, k_vv) = K
    assert tracker_params.alpha == pytest.approx(k_rr, rel=0.02)
    assert tracker_params.rate_blend == pytest.approx(k_vv, rel=0.02)
    assert tracker_params.beta == pytest.approx(k_vr * T / (1.0 - k_vv), rel=0.05)


def track(p: TrackerParams, lead_accel: float, seconds: float, seed: int = 1) -> np.ndarray:
    """Tracker errors (t [s], range error [m], rate error [m/s]) against a target at 40 m,
    closing speed 0, that accelerates at ``lead_accel`` [m/s^2] from t = 60 s; radar samples
    with the plant's noise figures."""
    s_r, s_v, T = radar_noise()
    tr = TargetTracker(p)
    rng = np.random.default_rng(seed)
    r, v = 40.0, 0.0
    rows = []
    for k in range(round(seconds / T)):
        t = k * T
        tr.observe(t, True, 1, r + s_r * rng.standard_normal(), v + s_v * rng.standard_normal())
        tg = tr.target(t)
        if tg is not None:
            rows.append((t, tg.range - r, tg.range_rate - v))
        a = lead_accel if t >= 60.0 else 0.0
        r += v * T + 0.5 * a * T * T
        v += a * T
    return np.array(rows)


def test_quieter_and_not_slower(tracker_params: TrackerParams) -> None:
    steady = track(tracker_params, 0.0, 60.0)[20:]
    former = track(FORMER, 0.0, 60.0)[20:]
    # Measured: rate noise 0.046 m/s (former 0.113), range noise 0.017 m (former 0.060).
    assert np.std(steady[:, 2]) <= 0.06
    assert np.std(steady[:, 2]) <= 0.5 * np.std(former[:, 2])
    assert np.std(steady[:, 1]) <= np.std(former[:, 1])

    # A lead braking at 5 m/s^2: the mean rate error over the first second (the lag the ACC
    # reacts with) 0.023 m/s (former 0.175); the range error peaks at 0.24 m (former 0.13 m).
    def braking(p: TrackerParams) -> tuple[float, float]:
        run = track(p, -5.0, 63.0)
        after = run[run[:, 0] >= 60.0]
        first = after[after[:, 0] < 61.0]
        return float(np.mean(first[:, 2])), float(np.max(np.abs(after[:, 1])))

    lag, range_peak = braking(tracker_params)
    lag_former, _ = braking(FORMER)
    assert abs(lag) <= 0.05 and abs(lag) < abs(lag_former)
    assert range_peak <= 0.4


def test_acc_command_jitter_while_braking() -> None:
    """full_speed_acc offline, 13-20 s (the ACC brakes): the ACC command after a 2nd-order
    2 Hz high-pass (zero phase). Measured 0.032 m/s^2 std, 0.17 m/s^2 peak-to-peak (former
    gains: 0.063, 0.35)."""
    sc = scenario_mod.load(scenario_mod.find("full_speed_acc", CONFIG))
    sc = replace(sc, duration=21.0)
    tr = offline.run(sc, CONFIG)
    t = np.asarray(tr.t)
    sos = butter(2, 2.0, "highpass", fs=1.0 / (t[1] - t[0]), output="sos")
    hp = sosfiltfilt(sos, np.asarray(tr.decel_cmd))[(t >= 13.0) & (t <= 20.0)]
    assert np.std(hp) <= 0.045
    assert np.ptp(hp) <= 0.25
