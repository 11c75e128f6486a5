"""ebooster_control: every loop by hand (dt = 1, integer gains), the cascade's semantics, the
inverse model against eq. (12) by hand, and the key closed-loop figures of
benchmarks/bench_control.py held with margins (on the plant's true pressure and speed)."""

from __future__ import annotations

import math
from dataclasses import replace

import bench_control as bench
import numpy as np
import pytest

from ebooster_common import paramspec
from ebooster_control import cascade_kernel as ck
from ebooster_control.cascade import (
    DRIVE_FAULT,
    MODE_ABS,
    MODE_FAULT,
    MODE_IDLE,
    ControllerInput,
    PressureController,
)
from ebooster_control.inverse_model import (
    MODE_ACTIVE,
    SOURCE_ACC,
    SOURCE_EMERGENCY,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
    G,
    pressure_for_deceleration,
)
from ebooster_control.pid import IncrementalPid, PiController, profile_step


# --- PI --------------------------------------------------------------------------------------
def test_pi_back_calculation_by_hand() -> None:
    # kp 2, ki 1, clamp at 3, tracking time 2 s, dt 1, e = 1 each step:
    # n=1: u = 2 + 0 = 2 (free); I = 0 + 1*(1 + 0/2) = 1
    # n=2: u = 2 + 1 = 3 (at the clamp); I = 1 + 1 = 2
    # n=3: u = 2 + 2 = 4 -> 3; I = 2 + (1 + (3 - 4)/2) = 2.5
    # n=4: u = 4.5 -> 3;         I = 2.5 + (1 + (3 - 4.5)/2) = 2.75
    pi = PiController(kp=2.0, ki=1.0, lo=-3.0, hi=3.0, tracking_time=2.0)
    outs, ints = [], []
    for _ in range(4):
        outs.append(pi.step(1.0, 1.0))
        ints.append(pi.integral)
    assert outs == [2.0, 3.0, 3.0, 3.0]
    assert ints == [1.0, 2.0, 2.5, 2.75]
    assert pi.saturated
    # Back-calculation converges to I* with ki e + (hi - kp e - I*)/Tt = 0 -> I* = 3: bounded.
    for _ in range(200):
        pi.step(1.0, 1.0)
    assert pi.integral == pytest.approx(3.0, abs=1e-9)


@pytest.mark.parametrize(
    ("kw", "says"),
    [
        ({"lo": 3.0, "hi": -3.0}, r"PiController: output limits need lo <= hi, got lo = 3\.0"),
        ({"lo": math.nan}, "PiController: output limits need lo <= hi"),
        ({"kp": math.inf}, "PiController: kp = inf is not finite"),
        ({"ki": math.nan}, "PiController: ki = nan is not finite"),
        ({"tracking_time": -1.0}, "PiController: tracking_time = -1.0 must be >= 0"),
    ],
)
def test_pi_refuses_inconsistent_settings(kw: dict[str, float], says: str) -> None:
    args = {"kp": 2.0, "ki": 1.0, "lo": -3.0, "hi": 3.0, "tracking_time": 1.0} | kw
    with pytest.raises(paramspec.ConfigError, match=says):
        PiController(**args)


@pytest.mark.parametrize(
    ("kw", "says"),
    [
        ({"lo": 1.0, "hi": 0.0}, "IncrementalPid: output limits need lo <= hi"),
        ({"ti": 0.0}, r"IncrementalPid: ti = 0\.0 \[s\] must be > 0"),
        ({"ti": -0.5}, "IncrementalPid: ti = -0.5"),
        ({"ti": math.nan}, "IncrementalPid: ti = nan is not finite"),
        ({"td": -1e-3}, r"IncrementalPid: td = -0\.001 \[s\] must be >= 0"),
        ({"kp": math.nan}, "IncrementalPid: kp = nan is not finite"),
    ],
)
def test_pid_refuses_inconsistent_settings(kw: dict[str, float], says: str) -> None:
    args = {"kp": 1.0, "ti": 1.0, "td": 0.0, "lo": -1.0, "hi": 1.0} | kw
    with pytest.raises(paramspec.ConfigError, match=says):
        IncrementalPid(**args)


def test_pi_and_pid_accept_a_fixed_output_and_open_limits() -> None:
    """lo == hi pins the output; infinite limits leave a side open."""
    assert PiController(1.0, 0.0, 2.0, 2.0, 0.0).step(1.0, -5.0) == 2.0
    assert IncrementalPid(1.0, 1.0, 0.0, -math.inf, math.inf).step(1.0, 1e6) == 2e6


def test_pi_feedforward_and_gain_scale_and_limits() -> None:
    pi = PiController(kp=2.0, ki=1.0, lo=-10.0, hi=10.0, tracking_time=1.0)
    assert pi.step(1.0, 1.0, gain_scale=3.0, ff=1.0) == 1.0 + 6.0  # ff + scale kp e + I(0)
    assert pi.integral == 3.0  # scale ki e
    assert pi.step(1.0, -100.0) == -10.0  # clamped low
    assert pi.step(0.0, 5.0) == -10.0  # dt == 0: last output
    with pytest.raises(ValueError, match="dt must be >= 0"):
        pi.step(-0.1, 0.0)
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="non-finite"):
            pi.step(1.0, bad)
        with pytest.raises(ValueError, match="non-finite"):
            pi.step(1.0, 0.0, ff=bad)


# --- incremental PID (eq. 1) -------------------------------------------------------------------
def test_incremental_pid_with_derivative_by_hand() -> None:
    # kp 1, Ti 2, Td 1, dt 1: du = (e - e1) + e/2 + (e - 2 e1 + e2)
    pid = IncrementalPid(kp=1.0, ti=2.0, td=1.0, lo=-100.0, hi=100.0)
    assert pid.step(1.0, 2.0) == 2.0 + 1.0 + 2.0  # 5
    assert pid.step(1.0, 2.0) == 5.0 + 0.0 + 1.0 + (2.0 - 4.0 + 0.0)  # 4
    assert pid.step(1.0, 0.0) == 4.0 - 2.0 + 0.0 + (0.0 - 4.0 + 2.0)  # 0
    assert pid.step(0.0, 9.0) == 0.0
    with pytest.raises(ValueError, match="dt"):
        pid.step(-1.0, 0.0)
    with pytest.raises(ValueError, match="non-finite"):
        pid.step(1.0, math.nan)


def test_incremental_pid_hold_and_clamp() -> None:
    pid = IncrementalPid(kp=1.0, ti=1.0, td=0.0, lo=-2.0, hi=2.0)
    assert pid.step(1.0, 1.0) == 2.0  # 1 + 1
    assert pid.step(1.0, 1.0) == 2.0  # 2 + 1 clamped
    assert pid.step(1.0, 5.0, hold=True) == 2.0  # frozen, but e is tracked
    assert pid.e1 == 5.0
    # Leaves the clamp at once when the error turns (no hidden integrator); the proportional
    # increment is taken from the error seen during the hold (bumpless): 2 + (-1 - 5) - 1 -> -2.
    assert pid.step(1.0, -1.0) == -2.0
    assert pid.step(1.0, -1.0) == -2.0  # -2 + 0 - 1, clamped low
    assert pid.step(1.0, 0.5) == -2.0 + 1.5 + 0.5


def test_incremental_pid_gain_scale_is_bumpless_and_hold_integrates() -> None:
    # A scheduled gain scales the increment, not the error: with e constant, halving the gain
    # changes only the integral rate (kp s dt/Ti e), no proportional kick (s(n) - s(n-1)) e.
    pid = IncrementalPid(kp=1.0, ti=2.0, td=0.0, lo=-100.0, hi=100.0)
    assert pid.step(1.0, 4.0, gain_scale=2.0) == 2.0 * (4.0 + 2.0)  # 12
    assert pid.step(1.0, 4.0, gain_scale=1.0) == 12.0 + 0.0 + 2.0  # 14, no kick of -4
    # The hold freezes P (and tracks e) but integrates its own error: kp s dt/Ti e_hold.
    assert pid.step(1.0, 9.0, gain_scale=1.0, hold=True, hold_error=-2.0) == 14.0 - 1.0
    assert pid.e1 == 9.0
    assert pid.step(1.0, 9.0, hold=True) == 13.0  # hold_error 0: frozen
    assert pid.step(1.0, 9.0, gain_scale=1.0) == 13.0 + 0.0 + 4.5  # bumpless release
    with pytest.raises(ValueError, match="non-finite"):
        pid.step(1.0, 0.0, hold=True, hold_error=math.nan)


def test_profile_step_by_hand() -> None:
    # goal 10, v_max 2, a_max 1, dt 1: speed grows by 1 per step up to 2, then brakes to land.
    y, v = 0.0, 0.0
    path = []
    for _ in range(8):
        y, v = profile_step(y, v, 10.0, 2.0, 1.0, 1.0)
        path.append((y, v))
    assert path[0] == (1.0, 1.0)
    assert path[1] == (3.0, 2.0)
    assert max(v for _, v in path) == 2.0
    assert all(b[1] - a[1] >= -1.0 - 1e-12 for a, b in zip(path, path[1:]))  # decel bounded
    assert path[-1] == (10.0, 0.0)
    assert all(y <= 10.0 for y, _ in path)  # never past the goal
    assert profile_step(3.0, 1.0, 10.0, 2.0, 1.0, 0.0) == (3.0, 1.0)
    with pytest.raises(ValueError, match="dt"):
        profile_step(0.0, 0.0, 1.0, 1.0, 1.0, -1.0)
    # a_up: speeding up in the positive direction at 2 per step, braking still at a_max 1.
    assert profile_step(0.0, 0.0, 10.0, 4.0, 1.0, 1.0, a_up=2.0) == (2.0, 2.0)
    assert profile_step(0.0, 0.0, -10.0, 4.0, 1.0, 1.0, a_up=2.0) == (-1.0, -1.0)
    assert profile_step(8.0, 3.0, 10.0, 4.0, 1.0, 1.0, a_up=2.0) == (10.0, 2.0)


# --- the cascade -----------------------------------------------------------------------------
def _u(p_target: float = 50e5, **kw: float) -> ControllerInput:
    base = dict(
        target_pressure=p_target,
        target_mode=1,
        mc_pressure=0.0,
        motor_angle=0.0,
        motor_speed=0.0,
        pedal_travel=0.0,
        rod_travel=0.0,
        abs_active=False,
        drive_state=0,
    )
    base.update(kw)
    return ControllerInput(**base)  # type: ignore[arg-type]


def test_cascade_semantics(ctrl_params) -> None:  # type: ignore[no-untyped-def]
    c = PressureController(ctrl_params)
    o1 = c.step(1e-3, _u())
    assert c.step(0.0, _u(0.0)) is o1  # dt == 0 returns the last output
    with pytest.raises(ValueError, match="dt"):
        c.step(-1e-3, _u())
    # The parts of I* add up (unsaturated) and stay within the current limit.
    lim = ctrl_params.limits.current
    for k in range(50):
        o = c.step(1e-3, _u(motor_angle=k * 0.2, mc_pressure=k * 0.2e5))
        parts = o.current_inertia + o.current_feedback + o.current_friction + o.current_load
        assert o.current_ref == pytest.approx(parts, abs=1e-9)
        assert abs(o.current_ref) <= lim
    bad = c.step(1e-3, _u(mc_pressure=math.nan))
    assert bad.mode == MODE_FAULT and "mc_pressure" in bad.fault and bad.current_ref == 0.0
    drv = c.step(1e-3, _u(drive_state=DRIVE_FAULT))
    assert drv.mode == MODE_FAULT and "HCU backup" in drv.fault and drv.current_ref == 0.0
    rest = PressureController(ctrl_params).step(1e-3, _u(0.0, target_mode=0))
    assert rest.mode == MODE_IDLE
    assert rest.current_ref == -ctrl_params.limits.rest_current


def test_cascade_saturates_with_anti_windup(ctrl_params) -> None:  # type: ignore[no-untyped-def]
    # A stalled rod (angle stays 0): I* sits at the limit, the speed PI integrator does not run
    # away, and I* reverses within a few samples once the rod is seen past its reference.
    c = PressureController(ctrl_params)
    for _ in range(500):
        o = c.step(1e-3, _u(150e5))
    lim = ctrl_params.limits.current
    assert o.saturated and o.current_ref == pytest.approx(lim)
    assert abs(c.speed_pi.integral) < 2 * lim
    assert abs(c.pid.output) <= ctrl_params.gains.pressure_trim + 1e-12
    y_past = o.position_ref + 0.002
    # The speed loop reads the 2 mm jump of the angle as a motion past the reference at its
    # glitch bound (cascade_kernel.loop_speed): I* leaves the clamp at once, onto the negative
    # limit for that sample; the integrator is not wound either way (back-calculation of a
    # bounded spike), so I* is off both clamps at the next sample and falls at the integral's
    # rate (~2 A/ms) after it.
    o = c.step(1e-3, _u(150e5, motor_angle=y_past * c.n))
    assert o.current_ref < 0.8 * lim
    o = c.step(1e-3, _u(150e5, motor_angle=y_past * c.n))
    assert not o.saturated and o.current_ref < 0.25 * lim
    for _ in range(8):
        o = c.step(1e-3, _u(150e5, motor_angle=y_past * c.n))
    assert o.current_ref < 0.1 * lim


def test_cascade_extrapolates_a_held_request_stream(ctrl_params) -> None:  # type: ignore[no-untyped-def]
    # A 100 Hz staircase 0, 1, 2, 3 bar (1 bar per 10 ms): the first change passes as it is;
    # from the second on the reference goes on at the stream's rate (100 bar/s = 0.1 bar/ms)
    # for one hold and is dropped when no change follows within 1.5 holds (the stream
    # stopped); a step after a long hold passes unchanged (no extrapolation).
    assert ctrl_params.limits.target_hold_max >= 0.01
    c = PressureController(ctrl_params)
    refs = []
    for k in range(50):
        c.step(1e-3, _u(1e5 * min(k // 10, 3)))
        refs.append(c.p_ref / 1e5)
    assert refs[9] == 0.0 and refs[10] == pytest.approx(1.0) and refs[15] == pytest.approx(1.0)
    assert refs[20] == pytest.approx(2.0)
    assert refs[25] == pytest.approx(2.5)  # 2 bar + 5 ms x 100 bar/s
    assert refs[29] == pytest.approx(2.9)
    assert refs[30] == pytest.approx(3.0) and refs[39] == pytest.approx(3.0 + 0.9)
    assert refs[44] == pytest.approx(4.0)  # held up to 1.5 holds after the last change
    assert refs[49] == pytest.approx(3.0)  # then the request as it is (rate-limited back)
    s = PressureController(ctrl_params)
    for _ in range(200):
        s.step(1e-3, _u(0.0))
    for _ in range(30):
        s.step(1e-3, _u(10e5))
    assert s.p_ref == pytest.approx(10e5)  # rate-limited step, not extrapolated


def test_cascade_abs_holds_travel(ctrl_params) -> None:  # type: ignore[no-untyped-def]
    c = PressureController(ctrl_params)
    y = 0.012
    ang = y * c.n
    for _ in range(20):
        c.step(1e-3, _u(60e5, motor_angle=ang, mc_pressure=50e5))
    o = c.step(1e-3, _u(100e5, motor_angle=ang, mc_pressure=50e5, abs_active=True))
    assert o.mode == MODE_ABS
    assert o.position_ref <= y + 1e-12  # does not push against the HCU


def test_baseline_is_a_configuration(ctrl_params) -> None:  # type: ignore[no-untyped-def]
    base = bench.baseline(ctrl_params)
    assert not any(paramspec.to_flat(base.features).values())
    c = PressureController(base)
    o = c.step(1e-3, _u(50e5, motor_angle=1.0))
    assert o.position_ff == 0.0 and o.current_friction == 0.0 and o.current_load == 0.0
    assert o.current_inertia == 0.0


def test_friction_compensation_breaks_away_at_rest(ctrl_params) -> None:  # type: ignore[no-untyped-def]
    """cascade_kernel.friction_current: the nominal break-away level F_s + mu_l F at rest, the
    kinetic level F_c + mu_l F moving, in the direction of the speed reference, never more
    than the nominal break-away force, zero with no speed reference."""
    pa = PressureController(ctrl_params).pa
    n, lim = ctrl_params.nominal, ctrl_params.limits
    load = 2000.0  # [N] ~45 bar on the MC piston
    f_s = n.static_friction + n.load_friction * load
    f_c = n.coulomb_friction + n.load_friction * load
    assert f_s > f_c
    big = 50.0 * lim.friction_speed  # [rad/s] of speed reference: tanh = 1
    for sign in (1.0, -1.0):
        assert ck.friction_current(pa, sign * big, 0.0, 0.0, load) == pytest.approx(sign * f_s)
        moving = ck.friction_current(pa, sign * big, sign * 10 * n.stribeck_speed, 0.0, load)
        assert moving == pytest.approx(sign * f_c)
    assert ck.friction_current(pa, 0.0, 0.0, 0.0, load) == 0.0
    # A reference of one breakaway_speed at rest already gives tanh(1) of the break-away level,
    # the moving blend only tanh(breakaway / friction) of the kinetic one.
    w = lim.breakaway_speed
    assert ck.friction_current(pa, w, 0.0, 0.0, load) == pytest.approx(math.tanh(1.0) * f_s)
    assert lim.breakaway_speed < lim.friction_speed
    # The feed-forward moving (a trajectory under way) is not a break-away.
    ff = ck.friction_current(pa, big, 0.0, 10 * n.stribeck_speed, load)
    assert ff == pytest.approx(f_c)
    # Bounded and continuous over a grid of rod speeds and speed references.
    prev = None
    for w_rod in (-40.0, -8.0, -2.0, -0.5, 0.0, 0.5, 2.0, 8.0, 40.0):
        for w_ref in (-100.0, -5.0, -1.0, -0.1, 0.0, 0.1, 1.0, 5.0, 100.0):
            f = ck.friction_current(pa, w_ref, w_rod, 0.0, load)
            assert abs(f) <= f_s * (1 + 1e-12)
            assert f * w_ref >= 0.0
        f0 = ck.friction_current(pa, 1.0, w_rod, 0.0, load)
        if prev is not None:
            assert abs(f0 - prev) < 0.5 * f_s
        prev = f0


# --- the inverse model -----------------------------------------------------------------------
def test_eq12_by_hand_with_grade_and_adhesion(inv_params) -> None:  # type: ignore[no-untyped-def]
    v = inv_params.vehicle
    d, speed, grade = 2.0, 10.0, 0.04
    p, achieved, limited = pressure_for_deceleration(v, d, speed, grade)
    f_roll = v.rolling_resistance * v.mass * G * math.cos(grade)
    f_aero = 0.5 * v.air_density * v.drag_area * speed**2
    f_grade = v.mass * G * math.sin(grade)
    f_b = v.mass * v.rotating_mass_factor * d - f_roll - f_aero - f_grade
    kb = 2 * (v.front_brake_factor + v.rear_brake_factor)
    assert p == pytest.approx(v.pushout_pressure + f_b * v.wheel_radius / kb, rel=1e-12)
    assert achieved == pytest.approx(d, rel=1e-12) and not limited
    # The rear axle limit by hand: F_b = mu m g cos l_f / (L phi_r + mu h).
    mu = 0.3
    vl = replace(v, road_mu=mu)
    phi_f = v.front_brake_factor / (v.front_brake_factor + v.rear_brake_factor)
    lf, L, h = v.cg_to_front, v.wheelbase, v.cg_height
    f_front = mu * v.mass * G * (L - lf) / (L * phi_f - mu * h)
    f_rear = mu * v.mass * G * lf / (L * (1 - phi_f) + mu * h)
    f_max = min(f_front, f_rear)
    p2, a2, lim2 = pressure_for_deceleration(vl, 8.0, 0.0, 0.0)
    assert lim2
    assert p2 == pytest.approx(v.pushout_pressure + f_max * v.wheel_radius / kb, rel=1e-12)
    assert a2 == pytest.approx(f_max / (v.mass * v.rotating_mass_factor), rel=1e-12)
    # Nothing to brake: the resistances alone give more than asked -> zero pressure.
    assert pressure_for_deceleration(v, 0.05, 30.0, 0.0)[0] == 0.0


def test_arbitration_tie_timeout_and_priority(inv_params) -> None:  # type: ignore[no-untyped-def]
    a = inv_params.arbitration
    m = BrakeRequestManager(inv_params)
    m.set_vehicle(20.0, 0.0)
    m.submit(0.0, None, 3.0, SOURCE_EXTERNAL, "external", None)
    m.submit(0.0, None, 3.0, SOURCE_EMERGENCY, "aeb", None)
    m.submit(0.0, None, 3.0, SOURCE_ACC, "acc", None)
    assert m.step(0.0, 0.01).source == SOURCE_EMERGENCY  # tie: the higher priority
    m.submit(0.01, None, 4.0, SOURCE_EXTERNAL, "external", None)
    assert m.step(0.01, 0.01).source == SOURCE_EXTERNAL  # the strongest request wins
    # Only ACC keeps sending: each other source expires after its own timeout.
    t = 0.02
    seen = []
    while t < max(a.timeout_external, a.timeout_emergency) + 0.1:
        m.submit(t, None, 1.0, SOURCE_ACC, "acc", None)
        out = m.step(t, 0.01)
        seen.append((t, out.source))
        t += 0.01
    assert out.source == SOURCE_ACC and out.mode == MODE_ACTIVE
    # The external request (4.0, sent at 0.01 s) wins until 0.01 + timeout_external.
    ext = [tt for tt, src in seen if src == SOURCE_EXTERNAL]
    assert max(ext) == pytest.approx(0.01 + a.timeout_external, abs=0.011)
    jerk = m.submit(t, None, 1.0, SOURCE_ACC, "acc", -1.0)
    assert jerk is not None and jerk.reason == "jerk" and "jerk limit" in jerk.text
    unknown = m.submit(t, None, 1.0, 7, "acc", None)
    assert unknown is not None and unknown.reason == "source" and "unknown source" in unknown.text


def test_a_50_hz_request_stream_ramps_instead_of_stepping(inv_params) -> None:  # type: ignore[no-untyped-def]
    """The ACC's 50 Hz requests at the inverse model's 100 Hz: each is reached over the
    source's 20 ms interval (two equal increments, a ramp), not in one step every other tick
    (a 50 Hz staircase the pressure loop followed as I* chatter). A first request is only
    jerk-limited, a stream slower than ``command_spread_max`` is not spread, nor is an
    emergency function's (no latency added to it)."""
    a = inv_params.arbitration
    assert 0.02 <= a.command_spread_max < 0.1
    m = BrakeRequestManager(inv_params)
    m.set_vehicle(20.0, 0.0)
    t, d = 0.0, 1.0
    m.submit(t, None, d, SOURCE_ACC, "acc", None)  # the first: jerk-limited only
    out = m.step(t, 0.01)
    assert m.decel == pytest.approx(a.jerk_acc * 0.01)
    for _ in range(60):  # reach 1.0 m/s^2
        t += 0.01
        if round(t / 0.01) % 2 == 0:
            m.submit(t, None, d, SOURCE_ACC, "acc", None)
        m.step(t, 0.01)
    assert m.decel == pytest.approx(d)
    incs = []
    for k in range(40):  # +0.04 m/s^2 per 20 ms (2 m/s^3, below the jerk limit)
        t += 0.01
        if k % 2 == 0:
            d += 0.04
            m.submit(t, None, d, SOURCE_ACC, "acc", None)
        before = m.decel
        out = m.step(t, 0.01)
        incs.append(m.decel - before)
    assert out.mode == MODE_ACTIVE
    # After the first interval (which starts from rest) every 10 ms tick moves by half a step.
    assert incs[2:] == pytest.approx([0.02] * (len(incs) - 2), abs=1e-9)
    # A 10 Hz stream (100 ms apart, beyond command_spread_max): each step at the jerk limit.
    m2 = BrakeRequestManager(inv_params)
    m2.set_vehicle(20.0, 0.0)
    m2.submit(0.0, None, 1.0, SOURCE_EXTERNAL, "external", None)
    for k in range(20):
        m2.step(k * 0.01, 0.01)
    m2.submit(0.2, None, 1.2, SOURCE_EXTERNAL, "external", None)
    m2.step(0.2, 0.01)
    assert m2.decel == pytest.approx(1.0 + a.jerk_external * 0.01)
    # An emergency stream at 50 Hz: a small step is taken at once (within its jerk limit).
    m3 = BrakeRequestManager(inv_params)
    m3.set_vehicle(20.0, 0.0)
    for k in range(40):
        if k % 2 == 0:
            m3.submit(k * 0.01, None, 2.0 if k < 30 else 2.3, SOURCE_EMERGENCY, "aeb", None)
        m3.step(k * 0.01, 0.01)
        if k == 30:
            assert m3.decel == pytest.approx(2.3)


def test_decel_feedback_corrects_and_is_bounded(inv_params) -> None:  # type: ignore[no-untyped-def]
    fb = inv_params.feedback
    m = BrakeRequestManager(inv_params)
    t = 0.0
    # The car brakes 30 % weaker than the model: the correction grows, bounded by c_max.
    for _ in range(1000):
        m.submit(t, None, 2.0, SOURCE_ACC, "acc", None)
        out = m.step(t, 0.01)
        m.set_vehicle(20.0, 0.0, -0.7 * (m.decel + m.correction), 0.01)
        t += 0.01
    # 30 % weaker: d = 0.7 (2 + c) = 2 -> c = 0.857 m/s^2 (below c_max).
    assert out.correction == pytest.approx(2.0 / 0.7 - 2.0, rel=0.02)
    assert out.correction <= fb.max_correction
    p_nominal = pressure_for_deceleration(inv_params.vehicle, 2.0, 20.0, 0.0)[0]
    assert out.pressure > p_nominal
    # A car that brakes as modelled leaves no correction; a request below min_deceleration
    # does not integrate.
    m2 = BrakeRequestManager(inv_params)
    for k in range(300):
        m2.submit(k * 0.01, None, 2.0, SOURCE_ACC, "acc", None)
        m2.step(k * 0.01, 0.01)
        m2.set_vehicle(20.0, 0.0, -m2._d_model, 0.01)
    # What is left is the one-sample measurement delay over the jerk-limited ramp:
    # jerk x 0.01 s x (2 / jerk) s x k_I = 0.02 k_I (0.16 m/s^2 at 8/s), against 0.86 m/s^2
    # for the weak car.
    assert abs(m2.correction) < 1.2 * 0.02 * fb.integral_gain
    m3 = BrakeRequestManager(inv_params)
    for k in range(300):
        m3.submit(k * 0.01, None, 0.5 * fb.min_deceleration, SOURCE_ACC, "acc", None)
        m3.step(k * 0.01, 0.01)
        m3.set_vehicle(20.0, 0.0, 0.0, 0.01)
    assert m3.correction == 0.0
    # A slipping wheel (ABS on low mu) freezes the learning: the road, not the model, is short.
    m4 = BrakeRequestManager(inv_params)
    r = inv_params.vehicle.wheel_radius
    locked = (20.0 / r * (1 - 2 * fb.slip_freeze), 20.0 / r, 20.0 / r, 20.0 / r)
    for k in range(300):
        m4.submit(k * 0.01, None, 4.0, SOURCE_ACC, "acc", None)
        m4.step(k * 0.01, 0.01)
        m4.set_vehicle(20.0, 0.0, -1.0, 0.01, locked)
    assert m4.correction == 0.0
    # Non-finite vehicle data is ignored, not absorbed.
    m3.set_vehicle(math.nan, math.nan, math.nan, 0.01)
    assert m3.speed == 20.0 and math.isfinite(m3._d_meas)


# --- closed loop: the benchmark's key figures ----------------------------------------------
@pytest.fixture(scope="module")
def params():  # type: ignore[no-untyped-def]
    return bench.load_params()


def test_step_0_80_rise_and_overshoot(params) -> None:  # type: ignore[no-untyped-def]
    pp, cp = params
    st = bench.STEPS[2]
    f = bench.step_figures(
        bench.pressure_loop(pp, cp, st.profile(), st.duration, bench.PRESSURE_TEST_PERIOD), st
    )
    lim = bench.physical_rise_limit(pp, 80e5)
    assert f["rise"] <= 1.25 * (lim if lim is not None else 0.06)
    assert f["overshoot"] <= 1.0
    assert f["steady"] <= 0.2


def test_step_0_80_time_to_90_against_the_physical_limit(params) -> None:  # type: ignore[no-untyped-def]
    """The time from the step to 90 % (what a brake engineer sees, dead time included, not only
    the 10-90 % rise) within 1.55 x the plant's own (the fastest step at full current: 0.135 s).
    Measured 0.202 s (1.50 x): the build speeds up at ``build_acceleration`` and crosses the
    wide-open ports fast (``port_open_travel``); 0.218 s (1.61 x) with the old tuning (the whole
    trajectory at 6000 rad/s^2, 0..1.9 mm at ``port_speed``)."""
    pp, cp = params
    st = bench.STEPS[2]
    f = bench.step_figures(
        bench.pressure_loop(pp, cp, st.profile(), st.duration, bench.PRESSURE_TEST_PERIOD), st
    )
    lim = bench.physical_times(pp, st.p_end)
    assert lim is not None
    t10_lim, t90_lim = lim
    assert 0.1 < t90_lim < 0.2 and t10_lim < t90_lim  # the rig's limit itself is sane
    assert f["t90"] <= 1.55 * t90_lim
    assert f["overshoot"] <= 1.0


@pytest.mark.parametrize("p_end", [10e5, 20e5, 50e5])
def test_step_dead_time_against_the_physical_limit(params, p_end: float) -> None:  # type: ignore[no-untyped-def]
    """The first brake's time from a step from rest to 10 % of it within 1.85 x the plant's own
    (full current from the first step; measured 1.74, 1.62, 1.51 x at 10, 20, 50 bar): in a
    build the feed-forward crosses the compensation ports at ``build_port_speed`` (200 rad/s).
    At 100 rad/s the first 10 % took 2.84, 2.39, 1.98 x the limit's time. Overshoot <= 1 bar
    (measured <= 0.05 bar)."""
    pp, cp = params
    st = bench.StepTest("step", 0.0, p_end)
    f = bench.step_figures(
        bench.pressure_loop(pp, cp, st.profile(), st.duration, bench.PRESSURE_TEST_PERIOD), st
    )
    lim = bench.physical_times(pp, p_end)
    assert lim is not None
    assert f["t10"] <= 1.85 * lim[0]
    assert f["overshoot"] <= 1.0


def test_sine_1hz(params) -> None:  # type: ignore[no-untyped-def]
    pp, cp = params
    sn = bench.SINES[0]
    f = bench.sine_figures(
        bench.pressure_loop(pp, cp, sn.profile(), sn.duration, bench.PRESSURE_TEST_PERIOD), sn
    )
    assert f["rms"] <= 0.5
    assert abs(f["lag"]) <= 10.0
    assert f["gain"] == pytest.approx(1.0, abs=0.05)
    # With the graph's 100 Hz target stream (held): the extrapolation keeps it close
    # (benchmark: 0.17 bar, 0.16 deg; 1.24 bar and 3.8 deg with the plain hold).
    f100 = bench.sine_figures(
        bench.pressure_loop(pp, cp, sn.profile(), sn.duration, bench.TARGET_PERIOD), sn
    )
    assert f100["rms"] <= 0.4 and abs(f100["lag"]) <= 1.5
    # The plain cascade (features off) on the same plant is far behind (benchmark: 4.2 bar,
    # 17 deg): the feed-forward, compensation and scheduling earn their keep.
    base = bench.sine_figures(
        bench.pressure_loop(
            pp, bench.baseline(cp), sn.profile(), sn.duration, bench.PRESSURE_TEST_PERIOD
        ),
        sn,
    )
    assert base["rms"] > 5 * f["rms"] and base["lag"] > abs(f["lag"]) + 5.0


def test_fig10_trapezoid_plateau_and_speed(params) -> None:  # type: ignore[no-untyped-def]
    pp, cp = params
    sc = bench.fig10_scenario("trapezoid")
    f = bench.fig10_figures(bench.fig10_run(sc, pp, cp), sc)
    assert f["plateau_rms"] <= 0.1
    assert f["speed_err"] <= 0.3


#: The spread corner with the worst trapezoid plateau (docs/control_benchmark.md): the rod's
#: friction +30 %, its PV curve +15 % stiffer, a plateau at ~44 bar (pad mu -20 %, mass +40 %).
STICKY = bench.Spread(1.15, 1.3, 0.8, 1.4)


def test_fig10_plateau_without_stick_slip_on_the_high_friction_corner(params) -> None:  # type: ignore[no-untyped-def]
    """The Fig. 10 trapezoid's plateau on the +30 % friction corner within the 0.1 bar goal
    (measured 0.084 bar RMS). Without the break-away term (the rest blend as wide as the moving
    one, the break-away level the Coulomb one) the rod hunts in 3 Hz stick-slip against the
    static friction: 0.153 bar RMS, +-0.2 bar."""
    pp, cp = params
    ps = bench.spread_plant(pp, STICKY)
    sc = bench.fig10_scenario("trapezoid")
    f = bench.fig10_figures(bench.fig10_run(sc, ps, cp), sc)
    assert f["plateau_rms"] <= 0.1
    assert f["speed_err"] <= 0.3
    off = paramspec.replace_flat(
        cp,
        {
            "nominal.static_friction": cp.nominal.coulomb_friction,
            "limits.breakaway_speed": cp.limits.friction_speed,
        },
    )
    f_off = bench.fig10_figures(bench.fig10_run(sc, ps, off), sc)
    assert f_off["plateau_rms"] > 1.3 * f["plateau_rms"]


# --- closed loop on spread plants (issue #4's spread, not retuned) -------------------------
#: Monte-Carlo draw 4 of ``benchmarks/monte_carlo.py --samples 16`` (seed 1): PV stiffness
#: +12 %, friction -28 %, pad mu -19 %, mass +22 %. Before the compliance scheduled the PID's
#: gain instead of its error, the 0 -> 80 bar step (100 Hz target) overshot by 16.4 bar: the
#: trim jumped +0.76 mm when the operating point crossed 7 bar, and froze there for the build.
OUTLIER = bench.Spread(1.1204282372834449, 0.7183539898201321, 0.8101783443973843, 1.2165649891)
OUTLIER_SEED = 2016807462


def test_monte_carlo_outlier_draw_does_not_overshoot(params) -> None:  # type: ignore[no-untyped-def]
    pp, cp = params
    ps = paramspec.replace_flat(bench.spread_plant(pp, OUTLIER), {"sensors.seed": OUTLIER_SEED})
    st = bench.STEPS[2]
    f = bench.step_figures(bench.pressure_loop(ps, cp, st.profile(), st.duration), st)
    assert f["overshoot"] <= 2.5  # measured 1.5 bar (a +12 % stiffer PV curve)
    assert f["steady"] <= 0.2


def test_soft_corner_rise_against_its_own_limit(params) -> None:  # type: ignore[no-untyped-def]
    """The -15 % PV stiffness corner needs more travel; the PV adaptation during the build
    keeps its rise within 2 x the nominal ratio of its own physical limit (measured 1.22 vs
    1.02 nominal; 2.42 before the adaptation)."""
    pp, cp = params
    ps = bench.spread_plant(pp, bench.Spread(0.85, 1.3, 0.8, 1.4))
    st = bench.STEPS[2]
    f = bench.step_figures(
        bench.pressure_loop(ps, cp, st.profile(), st.duration, bench.PRESSURE_TEST_PERIOD), st
    )
    lim = bench.physical_rise_limit(ps, st.p_end)
    assert lim is not None
    assert f["rise"] / lim <= 1.6
    assert f["overshoot"] <= 1.0


# --- the PV model's online adaptation (pv_adaptation.py) -----------------------------------
def _hand_scale(pp, cp, stiffness: float) -> float:  # type: ignore[no-untyped-def]
    """The true PV scale of a plant whose circuit is ``stiffness`` x as stiff, by hand from
    config/plant.yaml at 50 bar: each wheel holds V_j = v_soft (1 - exp(-p/p_soft)) + p/k
    (front 9e-7 m^3 (1 - e^-12.5) + 5e6 Pa / 9e12 Pa/m^3 = 1.456 cm^3, rear 0.4 + 0.227 =
    0.627 cm^3), MC and lines (1e-14 + 2 x 1e-14 m^3/Pa) 5e6 Pa = 0.150 cm^3: 4.316 cm^3 in
    all, over the 4.453 cm^2 piston 9.692 mm beyond the dead travel; every volume / stiffness.
    The nominal curve has 11.77 - 1.40 = 10.37 mm there: scale = 9.692 / 10.37 / stiffness
    (0.935 nominal, 0.813 at +15 %, 1.100 at -15 %)."""
    h, p = pp.hydraulics, 50e5
    wheels = [
        (h.front_pv_soft_volume, h.front_pv_soft_pressure, h.front_pv_stiffness),
        (h.rear_pv_soft_volume, h.rear_pv_soft_pressure, h.rear_pv_stiffness),
    ]
    v = sum(2.0 * (vs * (1.0 - math.exp(-p / ps)) + p / k) for vs, ps, k in wheels)
    v += (h.mc_compliance + 2.0 * h.line_compliance) * p
    area = math.pi / 4.0 * h.mc_bore**2
    y_nom = cp.nominal.pv_travel[cp.nominal.pv_pressure.index(p)] - cp.nominal.pv_travel[0]
    return v / area / y_nom / stiffness


@pytest.mark.parametrize("stiffness", [0.85, 1.15])
def test_pv_adaptation_learns_a_softer_and_a_stiffer_plant(params, stiffness: float) -> None:  # type: ignore[no-untyped-def]
    """One learning brake (``bench_control.LEARNING_BRAKE``: 40 bar, 70 bar, 15 bar) on a plant
    15 % softer or stiffer: the scale within 1 % of the hand-computed truth (measured 1.0983
    vs 1.0995, 0.8117 vs 0.8127: 0.1 %); the offset (-0.56 / -0.53 mm measured) is the 0.1 mm
    shorter nominal dead travel plus the fluid the compensation ports trap on a fast approach
    (-0.6..-0.7 mm of travel, measured on every corner and step size; no yaml value to
    compute it from). With the learned model the feed-forward alone puts
    the rod where the pressure is: the PID's trim at a 50 bar hold falls from +0.48 / -2.47 mm
    (nominal curve; the trapped fluid offsets part of the softer curve's error) to below
    0.1 mm (measured 0.02 / 0.03 mm)."""
    pp, cp = params
    ps = bench.spread_plant(pp, bench.Spread(stiffness, 1.0, 1.0, 1.0))
    mp = bench.learned(ps, cp, bench.load_monitor())
    truth = _hand_scale(pp, cp, stiffness)
    assert truth == pytest.approx(0.9346 / stiffness, rel=2e-3)  # the docstring's figures
    a = mp.adaptation
    assert a.initial_scale == pytest.approx(truth, rel=0.01)
    assert -1.0e-3 < a.initial_offset < -0.3e-3
    st = bench.STEPS[1]
    hold = bench.pressure_loop(ps, cp, st.profile(), st.duration, bench.PRESSURE_TEST_PERIOD, mp)
    assert abs(hold.parts["trim"][-1]) < 1e-4
    mp0 = paramspec.replace_flat(mp, {"adaptation.enabled": False})
    nominal = bench.pressure_loop(
        ps, cp, st.profile(), st.duration, bench.PRESSURE_TEST_PERIOD, mp0
    )
    assert abs(nominal.parts["trim"][-1]) > 3e-4


def _adaptation(**changes: object):  # type: ignore[no-untyped-def]
    from ebooster_control.pv_adaptation import PvAdaptation

    mp = paramspec.replace_flat(bench.load_monitor(), changes)
    _, cp = bench.load_params()
    return PvAdaptation(mp.adaptation, cp.nominal.pv_travel, cp.nominal.pv_pressure)


def _feed(a, scale: float, offset: float, n: int, **kw: object) -> None:  # type: ignore[no-untyped-def]
    """``n`` samples 1 ms apart at 10..80 bar, quasi-static, on the curve (scale, offset)."""
    from ebooster_control.cascade import interp

    _, cp = bench.load_params()
    ys, pv = cp.nominal.pv_travel, cp.nominal.pv_pressure
    for k in range(n):
        p = (10.0 + 70.0 * ((k // 200) % 2)) * 1e5  # 0.2 s at 10 bar, 0.2 s at 80 bar, ...
        y = ys[0] + offset + scale * (interp(p, pv, ys) - ys[0])
        args = {"valves_busy": False, "trusted": True, "motor_speed": 0.0, **kw}
        a.step(1e-3, y, p, args["motor_speed"], args["valves_busy"], args["trusted"])


def test_pv_adaptation_holds_and_is_bounded() -> None:
    a = _adaptation()
    _feed(a, 1.1, -0.5e-3, 2000)
    assert a.scale == pytest.approx(1.1, abs=2e-3) and a.offset == pytest.approx(-0.5e-3, abs=2e-5)
    learned = (a.scale, a.offset)
    # No update while ABS / the HCU backup / a take-over works the valves, while the pressure
    # is not trusted, while the rod moves, below the take-up pressure.
    for kw in (
        {"valves_busy": True},
        {"trusted": False},
        {"motor_speed": 60.0},  # rad/s, above quasi_static_speed 40
    ):
        _feed(a, 0.8, 0.5e-3, 400, **kw)
        assert (a.scale, a.offset) == learned, kw
    a.step(1e-3, 0.003, 3e5, 0.0, False, True)  # 3 bar: below min_pressure 5 bar
    assert (a.scale, a.offset) == learned
    # After the valves are quiet again it waits settle_time (0.2 s) before it learns.
    _feed(a, 1.1, -0.5e-3, 1, valves_busy=True)
    n0 = a.updates
    _feed(a, 1.1, -0.5e-3, 190)
    assert a.updates == n0
    _feed(a, 1.1, -0.5e-3, 30)
    assert a.updates > n0
    # Data off the curve by more than the gate (a transient, a fault) is not learned.
    _feed(a, 0.8, 0.5e-3, 400)
    assert a.scale == pytest.approx(1.1, abs=2e-3)
    # Bounded: a curve far outside the bounds (gate opened) ends at the bounds.
    b = _adaptation(**{"adaptation.gate": 100.0})
    _feed(b, 3.0, 5e-3, 2000)
    assert b.scale == 1.3 and abs(b.offset) <= 1.5e-3  # scale_max, offset_max
    b.reset()
    assert (b.scale, b.offset) == (1.0, 0.0)


def test_supervised_step_holds_the_adaptation_under_abs_and_faults(params) -> None:  # type: ignore[no-untyped-def]
    """What the node and the pressure tests run: the monitor's step feeds the adaptation,
    which holds under ABS, a faulted drive, and once the pressure sensor is not trusted; the
    cascade gets the learned model (set_pv_model), never the plant's truth."""
    from ebooster_control.cascade import DRIVE_OK
    from ebooster_control.monitor import PRESSURE_OFF, PlausibilityMonitor, supervised_step

    _, cp = params
    n = cp.nominal

    def run(**kw: object) -> PlausibilityMonitor:  # type: ignore[no-untyped-def]
        ctrl, mon = PressureController(cp), PlausibilityMonitor(bench.load_monitor(), n)
        level = kw.pop("level", None)
        if level is not None:
            mon.level = level
        y = n.pv_travel[0] + 1.1 * (n.pv_travel[n.pv_pressure.index(30e5)] - n.pv_travel[0])
        i_q = 0.0  # the drive delivers what it was asked for
        for k in range(500):
            u = ControllerInput(30e5, 1, 30e5, y * ctrl.n, 0.0, 0.0, y, **kw)  # type: ignore[arg-type]
            i_q = supervised_step(ctrl, mon, 1e-3, u, i_q, 1e-3 * k)[0].current_ref
        assert (ctrl.pv_scale, ctrl.pv_offset) == (mon.adaptation.scale, mon.adaptation.offset)
        return mon

    assert run(abs_active=False, drive_state=DRIVE_OK).adaptation.updates > 20
    assert run(abs_active=True, drive_state=DRIVE_OK).adaptation.updates == 0
    assert run(abs_active=False, drive_state=DRIVE_FAULT).adaptation.updates == 0
    held = run(abs_active=False, drive_state=DRIVE_OK, level=PRESSURE_OFF)
    assert held.adaptation.updates == 0 and held.adaptation.scale == 1.0


#: The spread corners that were worst before the adaptation (docs/control_benchmark.md):
#: 0 -> 80 bar overshoot on the stiff low-friction corner, the 1 Hz sine on the soft one.
STIFF = bench.Spread(1.15, 0.7, 1.0, 1.0)
SOFT = bench.Spread(0.85, 1.3, 1.0, 1.0)


def test_worst_spread_corners_with_the_learned_pv_model(params) -> None:  # type: ignore[no-untyped-def]
    """After one learning brake on that plant: the 0->80 bar overshoot on the stiff corner
    <= 0.5 bar (measured 0.16 bar; 1.10 bar with the nominal curve) and the 1 Hz sine on the
    soft corner within 0.3 bar RMS and 0.5 deg (measured 0.20 bar, the quiet hold band and
    approach included; with the nominal curve and no feed-forward lead 0.32 bar and 1.23 deg:
    that fails the phase bound)."""
    pp, cp = params
    mp = bench.load_monitor()
    ps = bench.spread_plant(pp, STIFF)
    st = bench.STEPS[2]
    f = bench.step_figures(
        bench.pressure_loop(
            ps,
            cp,
            st.profile(),
            st.duration,
            bench.PRESSURE_TEST_PERIOD,
            bench.learned(ps, cp, mp),
        ),
        st,
    )
    assert f["overshoot"] <= 0.5 and f["steady"] <= 0.2
    ps = bench.spread_plant(pp, SOFT)
    sn = bench.SINES[0]
    f = bench.sine_figures(
        bench.pressure_loop(
            ps,
            cp,
            sn.profile(),
            sn.duration,
            bench.PRESSURE_TEST_PERIOD,
            bench.learned(ps, cp, mp),
        ),
        sn,
    )
    assert f["rms"] <= 0.3 and abs(f["lag"]) <= 0.5


@pytest.mark.parametrize("stiffness", [1.0, 1.15])
def test_a_released_brake_returns_the_rod_to_its_rest_stop(params, stiffness: float) -> None:  # type: ignore[no-untyped-def]
    """After the learning brake (released at 3.4 s) the rod is back on its stop, held there by
    the rest current, within 0.25 s, and stays there for 10 s, with the trim unwound and the
    wheels released. Before, the PID's trim held the rod at 1.2 mm and integrated the pressure
    sensor's noise, walking it towards the ports (1.20 -> 1.33 mm in 30 s, ~0.5 A)."""
    pp, cp = params
    if stiffness != 1.0:
        pp = bench.spread_plant(pp, bench.Spread(stiffness, 1.0, 1.0, 1.0))
    release = bench.LEARNING_BRAKE[-3][0]
    r = bench.pressure_loop(pp, cp, bench.learning_brake, release + 10.5)
    rest = r.t > release + 0.25
    assert (r.current[rest] == -cp.limits.rest_current).all()
    assert (r.parts["trim"][rest] == 0.0).all()
    assert np.abs(r.wheel[rest]).max() < 0.05 * bench.BAR
