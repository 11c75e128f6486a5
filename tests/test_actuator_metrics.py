"""The actuator figures (ebooster_tools.actuator_metrics) on signals with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ebooster_tools import actuator_metrics as am

T = np.arange(0.0, 4.0, 0.001)  # 1 kHz, 4 s


def test_highpass_rms_keeps_chatter_and_drops_the_brake_shape() -> None:
    everywhere = np.ones(T.size, dtype=bool)
    late = T > 0.5  # the filter has settled
    chatter = 3.0 * np.sin(2 * math.pi * 50.0 * T)
    shape = 40.0 * np.sin(2 * math.pi * 1.0 * T)
    assert am.highpass_rms(T, chatter, late, 10.0) == pytest.approx(3.0 / math.sqrt(2), rel=0.03)
    assert am.highpass_rms(T, shape, late, 10.0) < 0.5  # 1 Hz at 40 A: -40 dB
    assert am.highpass_rms(T, shape + chatter, everywhere & late, 10.0) == pytest.approx(
        3.0 / math.sqrt(2), rel=0.1
    )
    assert math.isnan(am.highpass_rms(T, chatter, np.zeros(T.size, dtype=bool), 10.0))


def test_reversals_count_direction_changes_beyond_the_band() -> None:
    w = 5.0 * np.sin(2 * math.pi * 3.0 * T)  # 3 Hz: 6 reversals a second
    flags = am.reversal_flags(w)
    # 12 periods, 2 reversals each; the first half period has no direction before it
    assert int(flags.sum()) == 23
    braking = np.ones(T.size, dtype=bool)
    assert am.per_second(T, flags, braking) == pytest.approx(23 / 4.0, rel=1e-3)
    # a rotor jittering within the band (quantisation, creep) does not reverse
    rng = np.random.default_rng(1)
    assert not am.reversal_flags(rng.uniform(-0.9, 0.9, T.size)).any()
    # only the reversals inside the mask count, per second of the mask
    first = T < 1.0
    assert am.per_second(T, flags, first) == pytest.approx(5.0, abs=1.01)


def test_held_marks_a_target_still_for_the_settle_time() -> None:
    p = np.where(T < 1.0, 20e5, 30e5) + 2e3 * np.sin(2 * math.pi * 20 * T)  # 0.02 bar ripple
    h = am.held(T, p)
    assert not h[T < am.HOLD_SETTLE].any()
    assert h[(T > 0.35) & (T < 0.99)].all()
    assert not h[(T >= 1.0) & (T < 1.0 + am.HOLD_SETTLE - 0.002)].any()  # the step
    assert h[T > 1.0 + am.HOLD_SETTLE + 0.002].all()
    ramp = 20e5 + 10e5 * T  # 10 bar/s: never held
    assert not am.held(T, ramp).any()


def test_rate_max_is_the_100ms_average_rate_outside_the_masked_windows() -> None:
    ok = np.ones(T.size, dtype=bool)
    ramp = np.clip(2.0 * (T - 1.0), 0.0, 3.0)  # 2 m/s^3 up to 3 m/s^2
    assert am.rate_max(T, ramp, ok) == pytest.approx(2.0, rel=1e-6)
    step = np.where(T < 2.0, 0.0, 1.5)  # a 1.5 m/s^2 step: 15 m/s^3 over the window
    assert am.rate_max(T, step, ok) == pytest.approx(15.0, rel=1e-6)
    assert am.rate_max(T, -step, ok) == pytest.approx(15.0, rel=1e-6)  # release too
    emergency = (T > 1.95) & (T < 2.05)
    assert am.rate_max(T, step, ~emergency) == pytest.approx(0.0, abs=1e-12)


def test_figures_on_a_synthetic_brake() -> None:
    p_wheel = np.where((T > 1.0) & (T < 3.0), 20e5, 0.0)
    current = 10.0 + 2.0 * np.sin(2 * math.pi * 100.0 * T)
    w = np.where((T > 2.0) & (T < 3.0), 4.0 * np.sign(np.sin(2 * math.pi * 5.0 * T)), 0.0)
    energy = 5.0 * T
    f = am.figures(
        T,
        p_wheel=p_wheel,
        current_ref=current,
        motor_speed=w,
        p_target=p_wheel,
        decel_cmd=np.zeros(T.size),
        accel=np.zeros(T.size),
        electrical_energy=energy,
        copper_energy=0.5 * energy,
    )
    assert f["braking_s"] == pytest.approx(2.0, abs=0.002)
    assert f["current_hf_rms_a"] == pytest.approx(2.0 / math.sqrt(2), rel=0.03)
    assert f["reversals_per_s"] == pytest.approx(9 / 2.0, abs=0.51)  # 5 Hz square for 1 s
    assert f["hold_s"] == pytest.approx(2.0 - am.HOLD_SETTLE, abs=0.003)
    assert f["hold_reversals_per_s"] == pytest.approx(9 / 1.7, abs=0.6)
    assert f["electrical_energy_j"] == pytest.approx(5.0 * T[-1])
    assert f["copper_loss_j"] == pytest.approx(2.5 * T[-1])
    assert f["request_rate_max_mps3"] == 0.0
