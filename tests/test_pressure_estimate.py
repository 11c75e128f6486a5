"""The fused pressure estimate (ebooster_control/pressure_estimate.py) on signals with known
answers: a noisy, quantised sensor and a PV curve that is off by a constant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ebooster_control.pressure_estimate import Mechanics, PressureEstimator

# A curve 0..100 bar over 1.4..16 mm, and nominal-like mechanics.
PV_TRAVEL = (0.0014, 0.004, 0.008, 0.012, 0.016)
PV_PRESSURE = (0.0, 2e5, 1e6, 5e6, 1e7)
MECH = Mechanics(
    ratio=2 * math.pi * 3.0 / 0.006,
    torque_constant=0.031,
    piston_area=4.453e-4,
    spring_preload=45.0,
    spring_rate=3000.0,
    static_friction=45.0,
    load_friction=0.07,
)
DT = 1e-3
SIGMA, LSB = 3e3, 6.1e3  # the sensor: 0.03 bar noise, 12-bit steps


def estimator() -> PressureEstimator:
    return PressureEstimator(
        PV_TRAVEL, PV_PRESSURE, MECH, tau=0.05, z_band=1e4, sensor_sigma=SIGMA
    )


def balance_current(p: float, y: float) -> float:
    """The current that holds ``p`` at ``y`` with no friction."""
    return (p * MECH.piston_area + MECH.spring_preload + MECH.spring_rate * y) / (
        MECH.ratio * MECH.torque_constant
    )


def sensor(rng: np.random.Generator, p: float) -> float:
    return float(np.round((p + SIGMA * rng.standard_normal()) / LSB) * LSB)


def test_the_estimate_averages_the_sensor_noise_and_learns_the_curve_error() -> None:
    est = estimator()
    rng = np.random.default_rng(3)
    y = 0.008  # the curve says 10 bar; the circuit holds 12 bar here (curve off by 2 bar)
    p_true = 12e5
    errs, raw = [], []
    for k in range(2000):
        s = sensor(rng, p_true)
        e = est.step(DT, s, y, balance_current(p_true, y))
        if k >= 500:
            errs.append(e.pressure - p_true)
            raw.append(s - p_true)
    errs_a = np.array(errs)
    assert abs(errs_a.mean()) < 0.2 * SIGMA  # the curve's 2 bar error is learned
    assert errs_a.std() < 0.3 * np.std(raw)  # the noise is averaged out
    assert e.confidence > 0.8


def test_the_travel_carries_the_fast_part_and_a_real_change_is_followed_fast() -> None:
    est = estimator()
    rng = np.random.default_rng(4)
    y = 0.008
    for _ in range(300):
        est.step(DT, sensor(rng, 10e5), y, balance_current(10e5, y))
    # the rod moves to 50 bar's travel: the estimate follows at once, through the curve
    y2 = 0.012
    e = est.step(DT, sensor(rng, 50e5), y2, balance_current(50e5, y2))
    assert e.pressure == pytest.approx(50e5, abs=0.2e5)
    # the circuit's pressure steps by 1 bar at a fixed travel (fluid trapped or let go):
    # followed within 5 ms, not over the 50 ms of the noise filter
    for _ in range(5):
        e = est.step(DT, sensor(rng, 51e5), y2, balance_current(51e5, y2))
    assert e.pressure == pytest.approx(51e5, abs=0.1e5)


def test_without_a_valid_sensor_the_estimate_runs_on_the_travel() -> None:
    est = estimator()
    rng = np.random.default_rng(5)
    y = 0.008
    for _ in range(500):
        est.step(DT, sensor(rng, 12e5), y, balance_current(12e5, y))
    # the sensor drops out (reads 0, declared invalid): the learned 2 bar residual is held
    y2 = 0.012  # the curve: 50 bar, the circuit 52 bar (same 2 bar residual)
    for _ in range(50):
        e = est.step(DT, 0.0, y2, balance_current(52e5, y2), sensor_valid=False)
    assert e.pressure == pytest.approx(52e5, abs=0.1e5)
    assert e.confidence <= 0.5
    # a non-finite reading counts as invalid too
    e = est.step(DT, math.nan, y2, balance_current(52e5, y2))
    assert math.isfinite(e.pressure) and e.confidence <= 0.5


def test_a_current_that_disagrees_lowers_the_confidence() -> None:
    est = estimator()
    rng = np.random.default_rng(6)
    y = 0.012
    for _ in range(300):
        good = est.step(DT, sensor(rng, 50e5), y, balance_current(50e5, y))
    assert good.confidence > 0.8
    # the current holds 20 bar less than the estimate, far beyond its friction band
    bad = est.step(DT, sensor(rng, 50e5), y, balance_current(30e5, y))
    assert bad.confidence < 0.05
    # moving, the current is not judged (the rotor's acceleration takes part of it)
    moving = est.step(DT, sensor(rng, 50e5), y, balance_current(30e5, y), at_rest=False)
    assert moving.confidence > 0.8
    # a non-finite travel: no estimate to trust
    assert est.step(DT, 50e5, math.nan, 10.0).confidence == 0.0


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(ValueError):
        PressureEstimator(PV_TRAVEL, PV_PRESSURE[:-1], MECH)
    with pytest.raises(ValueError):
        PressureEstimator(PV_TRAVEL, PV_PRESSURE, MECH, z_band=0.0)
    est = estimator()
    with pytest.raises(ValueError):
        est.set_curve(0.0, 0.0)
    est.set_curve(1.1, 1e-4)  # the learned model moves the curve
    assert est.curve_pressure(0.008 + 1e-4) == pytest.approx(
        PressureEstimator(PV_TRAVEL, PV_PRESSURE, MECH).curve_pressure(0.0014 + 0.0066 / 1.1)
    )
