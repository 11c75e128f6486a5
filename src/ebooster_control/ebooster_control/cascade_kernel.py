"""The pressure controller's step (cascade.py's algorithm), compiled with numba.

``controller_step`` is the whole cascade of cascade.py's module docstring on two flat float
arrays, the state ``s`` (``S_*``, with the pressure PID's and the speed PI's own arrays,
pid.py, inside it) and the parameters ``p`` (``P_*``, the PV curve and the gain schedule at
the end), so that a compiled loop (the offline runner) can step it without Python, and the
node's step costs a few microseconds. ``PressureController`` (cascade.py) is its Python face:
it fills ``p`` from the parameter set, keeps ``s`` and reads the output array ``o``
(``O_*``). Without fastmath numba keeps Python's floating-point order: the same step run by
the interpreter (``NUMBA_DISABLE_JIT=1``) gives the same bits
(tests/test_controller_kernel.py checks the compiled step against recorded traces).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ebooster_common import tables
from ebooster_common.arrays import njit_calling
from ebooster_control import pid as pid_module
from ebooster_control import pressure_estimate as pe
from ebooster_control.pid import (
    PI_HI,
    PI_LO,
    PI_N,
    PI_SATURATED,
    PID_E1,
    PID_E2,
    PID_N,
    PID_OUTPUT,
    clamp_output,
    pi_reset,
    pi_step,
    pid_reset,
    pid_step,
    profile_step,
    rate_limit,
)

Arr = NDArray[np.float64]
njit = njit_calling(pid_module, pe, tables)  # the kernels below call pid.py's, pe's, tables'

MODE_IDLE, MODE_ACTIVE, MODE_PASSIVE, MODE_BLENDED, MODE_ABS, MODE_HOLD, MODE_FAULT = range(7)
TARGET_RELEASE, TARGET_ACTIVE, TARGET_HOLD, TARGET_FALLBACK = range(4)
DRIVE_OK, DRIVE_WATCHDOG, DRIVE_FAULT = 0, 1, 2

# --- state s ---------------------------------------------------------------------------------
# p_ref, its low-pass; the request stream's last value, last change, time since then and the
# extrapolation (rate, horizon) of ``extrapolate``; the feed-forward trajectory (travel, rod
# speed, motor speed, filtered acceleration); the travel held in ABS and whether one is held;
# the PV curve's travel offset [m] and the take-over flag (PressureController.take_over);
# the PV model's scale [-] and offset [m] (PressureController.set_pv_model); the last motor
# angle [rad] (NaN: none yet; ``loop_speed``); the take-over ended since the last step
# (``set_travel_offset``: the pressure PID takes over bumpless on the next one).
S_P_REF, S_P_FILT, S_REQ, S_REQ_INC, S_REQ_AGE, S_REQ_RATE, S_REQ_HORIZON = range(7)
S_Y_FF, S_V_FF, S_W_FF, S_ALPHA_FF, S_Y_HOLD, S_HOLDING, S_TRAVEL_OFFSET, S_TAKEOVER = range(7, 15)
S_PV_SCALE, S_PV_OFFSET, S_ANGLE_PREV, S_TAKEOVER_END = 15, 16, 17, 18
S_PID = 19  # the pressure PID's array (pid.PID_*)
S_PI = S_PID + PID_N  # the speed PI's array (pid.PI_*)
S_EST = S_PI + PI_N  # the fused pressure estimate's array (pressure_estimate.E_*)
S_N = S_EST + pe.E_N

# --- parameters p ----------------------------------------------------------------------------
P_RATIO, P_J_EQ, P_KT, P_AREA, P_COULOMB, P_LOAD_FRICTION, P_SPRING_RATE, P_PRELOAD = range(8)
P_DEADBAND, P_PV_ADAPTATION, P_MAX_COMPLIANCE, P_BASELINE_PT, P_POSITION_KP = range(8, 13)
P_CURRENT, P_SPEED, P_ACCELERATION, P_PORT_TRAVEL, P_PORT_SPEED, P_BUILD_ACC = range(13, 19)
P_PORT_OPEN, P_PRESSURE_MAX, P_RATE_UP, P_RATE_DOWN, P_REST_CURRENT, P_REST_TRAVEL = range(19, 25)
P_FRICTION_SPEED, P_REF_TAU, P_HOLD_MAX = range(25, 28)
P_FEEDFORWARD, P_FRICTION_COMP, P_LOAD_COMP, P_INERTIA_COMP, P_SCHEDULING = range(28, 33)
P_PEDAL_THRESHOLD, P_RELATIVE_GAIN, P_RELATIVE_TARGET, P_FEEDFORWARD_LEAD = range(33, 37)
P_STATIC, P_STRIBECK_SPEED, P_BREAKAWAY_SPEED = range(37, 40)  # break-away compensation
P_PV_N, P_SCHEDULE_N = 40, 41  # table lengths
P_BUILD_PORT_SPEED = 42  # the feed-forward's speed through the ports in a build
# the fused pressure estimate (pressure_estimate.py; tau 0: the sensor alone)
P_ESTIMATE_TAU, P_ESTIMATE_BAND, P_ESTIMATE_MARGIN = 43, 44, 45
P_POSITION_BAND = 46  # the position loop's hysteresis while the rod is at rest
P_APPROACH_TIME, P_APPROACH_RAMP = 47, 48  # the feed-forward's gentle approach of a goal
P_TABLES = 49  # pv_travel, pv_pressure (P_PV_N each), schedule p, position, speed


def params_size(pv_points: int, schedule_points: int) -> int:
    return P_TABLES + 2 * pv_points + 3 * schedule_points


# --- output o --------------------------------------------------------------------------------
O_CURRENT_REF, O_CURRENT_INERTIA, O_CURRENT_FEEDBACK, O_CURRENT_FRICTION = range(4)
O_CURRENT_LOAD, O_PRESSURE_REF, O_POSITION_REF, O_POSITION_FF, O_SPEED_REF = range(4, 9)
O_MODE, O_SATURATED, O_FAULT, O_STEP = 9, 10, 11, 12  # O_STEP: outputs written so far
O_N = 13
#: O_FAULT: none, a non-finite or out-of-range input (``-code - 1``: bit i set for
#: ``INPUT_NAMES[i]``), the drive faulted.
FAULT_NONE, FAULT_DRIVE = 0, 1
SENSOR_LIMIT = 1e9  # [Pa, rad, rad/s, m] no sensor of the booster reads more in magnitude
#: [m] a travel (the motor angle's, the rod's, the pedal's) beyond this is no reading of the
#: mechanism (its stroke is 25 mm): the sample is refused as a non-finite one is. Kept, such
#: a value would go into the travel states (the take-over's trajectory start, the ABS hold)
#: and overflow the next sample's trajectory speed (n (y_ff - y_prev) / dt).
TRAVEL_LIMIT = 1.0
INPUT_NAMES = (
    "target_pressure",
    "mc_pressure",
    "motor_angle",
    "motor_speed",
    "pedal_travel",
    "rod_travel",
)


# --- tables: the PV curve, the gain schedule (ebooster_common.tables) ------------------------
@njit
def curve_travel(
    p: Arr, first: int, n: int, scale: float, offset: float, pressure: float
) -> float:
    """Travel [m] of the adapted PV curve at ``pressure`` [Pa]: the nominal curve in ``p`` (its
    ``n`` travel points from ``first``, then the pressure at each) stretched by ``scale``
    beyond its zero-pressure travel y_0 and moved by ``offset``:
    y_0 + offset + scale (PV_nom^-1(p) - y_0) (pv_adaptation.py)."""
    y0 = p[first]
    return float(y0 + offset + scale * (tables.table(p, first + n, first, n, pressure) - y0))


@njit
def curve_pressure(
    p: Arr, first: int, n: int, scale: float, offset: float, travel: float
) -> float:
    """Pressure [Pa] of the adapted PV curve at ``travel`` [m] (the inverse of
    ``curve_travel``)."""
    y0 = p[first]
    return tables.table(p, first, first + n, n, y0 + (travel - y0 - offset) / scale)


@njit
def pv_travel(pv: Arr, scale: float, offset: float, pressure: float) -> float:
    """``curve_travel`` on a table of its own, ``pv``: the travel points, then the pressures
    (fewer arguments: for Python callers)."""
    return curve_travel(pv, 0, pv.size // 2, scale, offset, pressure)


@njit
def pv_pressure(pv: Arr, scale: float, offset: float, travel: float) -> float:
    """``curve_pressure`` on a table of its own (``pv_travel``)."""
    return curve_pressure(pv, 0, pv.size // 2, scale, offset, travel)


@njit
def travel_for(s: Arr, p: Arr, pressure: float) -> float:
    """Travel [m] of the controller's PV model at ``pressure`` [Pa] (``curve_travel``)."""
    return curve_travel(p, P_TABLES, int(p[P_PV_N]), s[S_PV_SCALE], s[S_PV_OFFSET], pressure)


@njit
def pressure_for(s: Arr, p: Arr, travel: float) -> float:
    """Pressure [Pa] of the controller's PV model at ``travel`` [m] (``curve_pressure``)."""
    return curve_pressure(p, P_TABLES, int(p[P_PV_N]), s[S_PV_SCALE], s[S_PV_OFFSET], travel)


@njit
def feedforward_goal(s: Arr, p: Arr, pressure: float) -> float:
    """Where the feed-forward travel goes for ``pressure`` [Pa]: the PV model's travel plus the
    travel offset (with fluid left by the HCU backup, offset < 0, the same pressure needs less
    travel), never behind the ports (they would vent the wheels)."""
    goal = travel_for(s, p, pressure) + s[S_TRAVEL_OFFSET]
    first = p[P_TABLES]
    return float(first if first > goal else goal)


@njit
def compliance(s: Arr, p: Arr, pressure: float) -> float:
    """dy/dp of the adapted PV curve at ``pressure`` [m/Pa] (piecewise linear)."""
    n = int(p[P_PV_N])
    ys, ps = P_TABLES, P_TABLES + n
    i = tables.bisect_right(p, ps, n, pressure) - 1
    if i < 0:
        i = 0
    if i > n - 2:
        i = n - 2
    dy, dp = p[ys + i + 1] - p[ys + i], p[ps + i + 1] - p[ps + i]
    return float(s[S_PV_SCALE] * dy / dp)


@njit
def _schedule(p: Arr, pressure: float) -> tuple[float, float]:
    if p[P_SCHEDULING] == 0.0:
        return 1.0, 1.0
    n, m = int(p[P_PV_N]), int(p[P_SCHEDULE_N])
    sp = P_TABLES + 2 * n
    return tables.table(p, sp, sp + m, m, pressure), tables.table(p, sp, sp + 2 * m, m, pressure)


# --- pieces of the step ----------------------------------------------------------------------
@njit
def driver_demand(p: Arr, pedal_travel: float, rod_travel: float, p_meas: float) -> float:
    """Pressure the driver asks for through the reaction disc [Pa]."""
    if pedal_travel <= p[P_PEDAL_THRESHOLD]:
        return 0.0
    rel = pedal_travel - rod_travel - p[P_RELATIVE_TARGET]
    d = p_meas + p[P_RELATIVE_GAIN] * rel
    return float(d if d > 0.0 else 0.0)


@njit
def extrapolate(s: Arr, p: Arr, dt: float, req: float) -> float:
    """The ADAS request [Pa] between the samples of its stream (100 Hz from the inverse
    model, held here for 10 ms): a staircase would make the feed-forward trajectory
    start and stop every sample (I* chatter) and lags by half a period. When the request
    changes after a hold of at most ``target_hold_max`` and by at most twice its previous
    change in the same direction (a ramp or a sine, not a step), it is continued at the
    rate of that change for as long as the hold was (one first-order-hold extrapolation);
    when no change follows within 1.5 holds, the stream has stopped and the request is
    taken as it is again. Steps, the first change and slow streams pass unchanged."""
    s[S_REQ_AGE] += dt
    if req != s[S_REQ]:
        inc = req - s[S_REQ]
        age = s[S_REQ_AGE]
        ramp = (
            age <= p[P_HOLD_MAX]
            and inc * s[S_REQ_INC] > 0.0
            and abs(inc) <= 2.0 * abs(s[S_REQ_INC])
        )
        s[S_REQ_RATE] = inc / age if ramp else 0.0
        s[S_REQ_HORIZON] = age
        s[S_REQ] = req
        s[S_REQ_INC] = inc
        s[S_REQ_AGE] = 0.0
    age, horizon = s[S_REQ_AGE], s[S_REQ_HORIZON]
    if age > 1.5 * horizon:
        return req
    x = req + s[S_REQ_RATE] * (horizon if horizon < age else age)
    return float(x if x > 0.0 else 0.0)


@njit
def loop_speed(s: Arr, p: Arr, dt: float, motor_angle: float, motor_speed: float) -> float:
    """The motor speed the speed loop feeds back [rad/s]: the difference of two angle samples.
    The drive's speed signal is that difference low-passed (its sample is already one period
    old), which delays it by one more period; at the speed loop's crossover that period
    costs ~10 deg of its phase margin, while the difference's own quantisation (one 12-bit
    count a period, 1.5 rad/s) is 0.3 A of I* at the loop's gain. The first sample (no angle
    before it) takes the drive's signal. Beyond twice the speed limit (the motor cannot go
    there) a difference is an angle glitch: it is bounded there, or a single sample of it
    would wind the PI's integrator through the back-calculation."""
    prev = s[S_ANGLE_PREV]
    s[S_ANGLE_PREV] = motor_angle
    w = motor_speed if math.isnan(prev) else (motor_angle - prev) / dt
    w_max = 2.0 * p[P_SPEED]
    if w > w_max:
        return float(w_max)
    if -w_max > w:
        return float(-w_max)
    return float(w)


@njit
def loop_pressure(
    s: Arr, p: Arr, o: Arr, dt: float, mc_pressure: float, y: float, w: float
) -> float:
    """The pressure the loop feeds back [Pa]: the fused estimate (pressure_estimate.py) of the
    sensor, the rod's travel from the motor angle through the adapted PV model (with the
    travel offset) and the current (the last I*, which the drive's current loop settles
    within a sample; judged while the rotor is within the Stribeck speed), or the sensor
    alone with ``estimate_time_constant`` 0. The pressure PID, its PV-offset learning and
    the load compensation read it; the driver's demand reads the sensor."""
    tau = p[P_ESTIMATE_TAU]
    if tau <= 0.0:
        return mc_pressure
    area = p[P_AREA]
    p_i = (p[P_KT] * p[P_RATIO] * o[O_CURRENT_REF] - p[P_PRELOAD] - p[P_SPRING_RATE] * y) / area
    band = (p[P_STATIC] + p[P_LOAD_FRICTION] * (p_i if p_i > 0.0 else 0.0) * area) / area
    margin = p[P_ESTIMATE_MARGIN] if abs(w) < p[P_STRIBECK_SPEED] else 0.0
    return pe.estimate_step(
        s[S_EST : S_EST + pe.E_N],
        dt,
        tau,
        p[P_ESTIMATE_BAND],
        p[P_DEADBAND],
        mc_pressure,
        True,
        pressure_for(s, p, y - s[S_TRAVEL_OFFSET]),
        p_i,
        band,
        margin,
    )


@njit
def position_error(p: Arr, e: float, w: float) -> float:
    """The travel error the position loop acts on [m]: while the rotor is within the Stribeck
    speed (about at rest) only what lies beyond +-``position_band``, counted from its edge
    (continuous); moving, all of it. A rod at rest holds by its friction anywhere in the
    band: a request that moves by micrometres (a slow ramp, the last of the request's noise)
    is taken up in one slip once the band is left, instead of a stick-slip back and forth
    around each sample (reversals). Leaving the band on the other side takes twice its
    width."""
    band = p[P_POSITION_BAND]
    if band <= 0.0 or abs(w) >= p[P_STRIBECK_SPEED]:
        return e
    c = -band if -band > e else e
    c = band if band < c else c
    return e - c


@njit
def outside_deadband(p: Arr, e: float) -> float:
    """The pressure error beyond +-``pressure_deadband``, counted from its edge [Pa]."""
    band = p[P_DEADBAND]
    c = -band if -band > e else e
    c = band if band < c else c
    return e - c


@njit
def friction_current(p: Arr, w_ref: float, w: float, w_ff: float, load_force: float) -> float:
    """The friction the compensation cancels [N at the rod], in the direction the speed
    reference asks for: the load-dependent kinetic level F_c + mu_l F_hyd while the rod moves,
    the break-away level F_s + mu_l F_hyd while it is at rest, blended over the measured motor
    speed ``w`` with the nominal Stribeck curve r = exp(-(w / w_s)^2).

    Moving, the direction is tanh(w_ref / ``friction_speed``). At rest it is
    tanh(w_ref / ``breakaway_speed``), a narrower blend: holding a pressure, w_ref is the
    position loop's answer to a few micrometres of travel error (1 um is ~0.1 rad/s at
    40 bar), so with the moving blend only a fraction of the friction was compensated and the
    integrators had to wind I* through the rest of the stick band (up to 2 F_s, ~6 A at 45 bar
    on a +30 % friction plant) before the rod broke away; it then jumped past its target and
    stuck on the other side (a 3 Hz stick-slip hunting of +-0.15-0.2 bar). The narrow blend is
    still smooth (no sign switch on one angle count of error) and the level is the NOMINAL
    break-away force, bounded by it."""
    f_load = p[P_LOAD_FRICTION] * load_force
    x = w / p[P_STRIBECK_SPEED]
    x_ff = w_ff / p[P_STRIBECK_SPEED]
    rest = math.exp(-(x * x + x_ff * x_ff))
    moving = math.tanh(w_ref / p[P_FRICTION_SPEED]) * (p[P_COULOMB] + f_load)
    breakaway = math.tanh(w_ref / p[P_BREAKAWAY_SPEED]) * (p[P_STATIC] + f_load)
    return float((1.0 - rest) * moving + rest * breakaway)


@njit
def _output(
    o: Arr,
    current: float,
    inertia: float,
    feedback: float,
    friction: float,
    load: float,
    pressure: float,
    position: float,
    position_ff: float,
    speed: float,
    mode: int,
    saturated: bool,
    fault: int,
) -> None:
    o[O_CURRENT_REF], o[O_CURRENT_INERTIA], o[O_CURRENT_FEEDBACK] = current, inertia, feedback
    o[O_CURRENT_FRICTION], o[O_CURRENT_LOAD], o[O_PRESSURE_REF] = friction, load, pressure
    o[O_POSITION_REF], o[O_POSITION_FF], o[O_SPEED_REF] = position, position_ff, speed
    o[O_MODE], o[O_SATURATED], o[O_FAULT] = mode, 1.0 if saturated else 0.0, fault
    o[O_STEP] += 1.0


@njit
def fault(s: Arr, o: Arr, code: int) -> None:
    """Zero current, loops reset (PressureController's fault answer)."""
    pid_reset(s[S_PID : S_PID + PID_N], 0.0)
    pi_reset(s[S_PI : S_PI + PI_N], 0.0)
    s[S_P_REF] = 0.0
    s[S_P_FILT] = 0.0
    _output(o, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, MODE_FAULT, False, code)


@njit
def controller_step(
    s: Arr,
    p: Arr,
    dt: float,
    target_pressure: float,
    target_mode: int,
    mc_pressure: float,
    motor_angle: float,
    motor_speed: float,
    pedal_travel: float,
    rod_travel: float,
    abs_active: bool,
    drive_state: int,
    o: Arr,
) -> None:
    """One step of the cascade (PressureController.step, ``dt`` > 0) into ``o``."""
    takeover_ended = s[S_TAKEOVER_END] != 0.0
    s[S_TAKEOVER_END] = 0.0
    bad = 0
    inputs = (target_pressure, mc_pressure, motor_angle, motor_speed, pedal_travel, rod_travel)
    for k in range(6):
        # a sensor far beyond any physical value (|x| > SENSOR_LIMIT) is as broken as a NaN:
        # carried through the loops it overflows them
        if not math.isfinite(inputs[k]) or (k > 0 and abs(inputs[k]) > SENSOR_LIMIT):
            bad |= 1 << k
    travels = (motor_angle / p[P_RATIO], pedal_travel, rod_travel)
    for k in range(3):
        if abs(travels[k]) > TRAVEL_LIMIT:
            bad |= 1 << (2, 4, 5)[k]
    if bad:
        fault(s, o, -bad - 1)
        return
    w = loop_speed(s, p, dt, motor_angle, motor_speed)
    if drive_state == DRIVE_FAULT:
        fault(s, o, FAULT_DRIVE)
        return
    pid = s[S_PID : S_PID + PID_N]
    pi = s[S_PI : S_PI + PI_N]
    n = p[P_RATIO]
    ff_on = p[P_FEEDFORWARD] != 0.0
    y = motor_angle / n
    p_meas = loop_pressure(s, p, o, dt, mc_pressure, y, w)
    p_max = p[P_PRESSURE_MAX]
    # Requests: ADAS target, driver's boost demand; the stronger wins (driver override).
    p_adas = 0.0
    if target_mode != TARGET_RELEASE:
        p_adas = p_max if p_max < target_pressure else target_pressure
    p_drv = driver_demand(p, pedal_travel, rod_travel, mc_pressure)
    p_drv = p_max if p_max < p_drv else p_drv
    p_target = extrapolate(s, p, dt, p_adas)
    if p_drv > p_target:
        p_target = p_drv
    if 0.0 > p_target:
        p_target = 0.0
    if p_drv > 0.0 and p_adas > 0.0:
        mode = MODE_BLENDED
    elif p_drv > 0.0:
        mode = MODE_PASSIVE
    elif target_mode == TARGET_HOLD and p_adas > 0.0:
        mode = MODE_HOLD
    elif p_adas > 0.0:
        mode = MODE_ACTIVE
    else:
        mode = MODE_IDLE
    # Optional smoothing of the request before rate limiting (``reference_time_constant``;
    # the feed-forward trajectory below already bounds speed and acceleration, so the
    # shipped configuration uses one sample: every millisecond of lag costs tracking).
    k_filt = dt / p[P_REF_TAU]
    s[S_P_FILT] += (1.0 if 1.0 < k_filt else k_filt) * (p_target - s[S_P_FILT])
    p_last = s[S_P_REF]
    s[S_P_REF] = rate_limit(s[S_P_REF], s[S_P_FILT], p[P_RATE_UP], p[P_RATE_DOWN], dt)
    p_ref = s[S_P_REF]
    p_lead = p_ref + p[P_FEEDFORWARD_LEAD] * (p_ref - p_last) / dt
    p_lead = p_lead if p_lead > 0.0 else 0.0
    if mode == MODE_IDLE and p_ref <= 0.0 and y < p[P_REST_TRAVEL]:
        # Released and at rest: hold the rod on its stop, keep the loops unwound.
        pid_reset(pid, 0.0)
        pi_reset(pi, 0.0)
        s[S_Y_FF] = s[S_V_FF] = s[S_W_FF] = s[S_ALPHA_FF] = 0.0
        s[S_HOLDING] = 0.0
        i = -p[P_REST_CURRENT]
        _output(o, i, 0.0, i, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, MODE_IDLE, False, FAULT_NONE)
        return
    offset = s[S_TRAVEL_OFFSET]
    takeover = s[S_TAKEOVER] != 0.0
    pv_first = p[P_TABLES]
    if takeover and drive_state != DRIVE_OK:
        # Take-over armed, the drive still off (its watchdog tripped: it does not apply I*
        # yet): bumpless transfer, the loop's states follow the rod the drive lets go. The
        # feed-forward trajectory starts where the rod is, at the speed it has, so that the
        # first I* the drive applies asks for no step of travel or speed; the speed PI starts
        # unwound (what it held before the drive tripped, with other loads, does not hold
        # now; the load compensation carries the measured pressure). A fresh controller's
        # trajectory would otherwise start at zero travel: after a short gap (a starved
        # process, 12-36 ms) the rod is still far forward (13-14 mm at 100 bar, the MC
        # isolated by the closed USVs), so the take-over drove it back at full speed
        # (-94 mm/s, ~100 ms) and brought it to the wheels again at the trajectory's
        # 92 mm/s: the hand-back took ~110 ms and rang (+0.2 to +7.0 bar over the gaps).
        # From the rod, the MC meets the wheels within ~10-45 ms at <~40 mm/s.
        s[S_Y_FF] = y
        s[S_V_FF] = w / n
        s[S_W_FF] = w
        s[S_ALPHA_FF] = 0.0
        pi_reset(pi, 0.0)
    # Pressure -> position.
    # Feed-forward travel: a trajectory the rod can follow (90 % of the speed limit, the
    # acceleration limit), so the speed feed-forward and the inertia term stay bounded.
    y_ff = 0.0
    v_new = 0.0
    y_prev = s[S_Y_FF]
    arrived = False
    if ff_on:
        v_ff = 0.9 * p[P_SPEED] / n
        # No request: retract to the rest stop (the ports open, the wheels release).
        y_goal = feedforward_goal(s, p, p_lead) if p_ref > 0.0 else 0.0
        # Through the compensation ports in a build at ``build_port_speed``, about the
        # speed limit: what a fast crossing traps in the circuits (the ports throttle it)
        # the PV adaptation learns as an offset. Wide open (up to port_open_travel) they
        # vent the fluid at any speed: fast there, braking so that the rod is at the port
        # speed by port_open_travel. After a take-over from the HCU backup (wheels it
        # filled, fluid it left in the circuit) the rod meets them on the way: slowly, at
        # ``port_speed`` (hand-back overshoot).
        fast = not takeover and offset >= 0.0
        if y_prev < p[P_PORT_TRAVEL] and y_goal > y_prev:
            v_port = (p[P_BUILD_PORT_SPEED] if fast else p[P_PORT_SPEED]) / n
            to_window = 0.0
            if fast:
                to_window = p[P_PORT_OPEN] - y_prev
                if 0.0 > to_window:
                    to_window = 0.0
            v_lim = math.sqrt(v_port**2 + 2.0 * p[P_ACCELERATION] / n * to_window)
            if v_lim < v_ff:
                v_ff = v_lim
        a_up = (p[P_BUILD_ACC] if fast else p[P_ACCELERATION]) / n
        # Small goal changes (the request's last noise, a slow ramp's 10 ms steps) gently:
        # at most |e| / approach_time, a first-order approach, instead of a
        # full-acceleration kick of a few micrometres at each sample (the rotor reversing).
        # A fast ramp (its extrapolation's rate, ``extrapolate``, beyond ``approach_ramp``:
        # a sine, not a comfort request) adds its own travel speed (no lag on it; on slower
        # ramps the extrapolation's sawtooth would pass to the rod). Steps
        # larger than v_ff approach_time keep the full speed until the braking curve takes
        # over. A goal on the PV curve's first point (no pressure: the rest stop, or the
        # ports' edge where fluid the HCU backup left is vented) is landed on at full speed:
        # approached first-order the rod would hover just short of the ports, which then stay
        # shut, and the pressure would not come down.
        t_app = p[P_APPROACH_TIME]
        if t_app > 0.0 and y_goal > pv_first:
            ramp = 0.0
            if s[S_REQ_AGE] <= 1.5 * s[S_REQ_HORIZON]:  # extrapolating: the stream goes on
                if abs(s[S_REQ_RATE]) > p[P_APPROACH_RAMP]:
                    ramp = abs(s[S_REQ_RATE]) * compliance(s, p, p_ref)
            v_app = abs(y_goal - y_prev) / t_app + ramp
            if v_app < v_ff:
                v_ff = v_app
        y_ff, v_new = profile_step(
            y_prev, s[S_V_FF], y_goal, v_ff, p[P_ACCELERATION] / n, dt, a_up
        )
        # The pressure the nominal model expects at the feed-forward travel: comparing the
        # sensor with it (not with the step) makes the PID see model error, not lag.
        if abs(y_goal - y_ff) > 1e-9:
            p_ref = pressure_for(s, p, y_ff - offset)
        else:
            arrived = True
    c_pt = p_ref if p[P_SCHEDULING] != 0.0 else p[P_BASELINE_PT]
    comp = compliance(s, p, c_pt)
    if abs_active:
        mode = MODE_ABS
        if s[S_HOLDING] == 0.0:
            s[S_Y_HOLD] = y
            s[S_HOLDING] = 1.0
        # Hold the travel, but follow a falling request down (release is always allowed).
        y_hold = s[S_Y_HOLD]
        y_ref = y_ff + pid[PID_OUTPUT]
        if not y_ref < y_hold:
            y_ref = y_hold
        if y_hold < y_ff:
            y_ff = y_hold
    else:
        s[S_HOLDING] = 0.0
        # Conditional integration: while the rod lags its reference the pressure error
        # says nothing about the model, so the PID's P term is held. While the rod is
        # behind a reference it moves to (a build), the integral learns the PV curve's
        # offset where the rod really is instead: the pressure the trimmed nominal curve
        # gives at the measured travel minus the measured one (a softer or stiffer plant
        # is corrected during the build, not after it). Past its reference (overshoot,
        # release) nothing is learned.
        lag = y_ff + pid[PID_OUTPUT] - y
        lagging = ff_on and abs(lag) > 3e-4
        # Take-over: the feed-forward alone places the rod (take_over), until it has put the
        # rod on a goal that already holds a learned offset. There the PID takes on: if the MC
        # has not met the wheels yet, that offset is too large (one an earlier hand-back left,
        # the backup having held the wheels again since; with a goal at the ports' edge, at
        # 12-22 bar after a few trips, the MC could not build pressure at all: the USVs stayed
        # closed, the pressure checks resumed after 0.2 s and read a sensor dropout, or lost
        # the braking). The surplus estimate stays the monitor's (it reads this trim).
        if takeover and not (arrived and not lagging and offset < 0.0):
            pid[PID_OUTPUT] = 0.0
            lagging = True
        if mode == MODE_IDLE and p_ref <= 0.0:
            # Released, the feed-forward behind the port point: there the MC pressure is zero
            # at any travel, so the pressure error says nothing about the trim. Integrating
            # the sensor's noise instead held the rod off its stop and walked it towards the
            # ports (1.20 -> 1.33 mm in 30 s after a brake, on ~0.5 A). The trim winds back
            # at the port speed, and the rod retracts to its rest stop.
            trim = pid[PID_OUTPUT]
            step = p[P_PORT_SPEED] / n * dt
            if trim > step:
                trim -= step
            elif trim < -step:
                trim += step
            else:
                trim = 0.0
            pid_reset(pid, trim)
        else:
            e_p = outside_deadband(p, p_ref - p_meas)
            e_y = 0.0
            if lagging and lag > 0.0:
                e_y = outside_deadband(
                    p, pressure_for(s, p, y - pid[PID_OUTPUT] - offset) - p_meas
                )
            # The compliance schedules the gain, not the error: in the velocity form a
            # scaled error would kick the output by (C(n) - C(n-1)) e each time the
            # operating point crosses a PV segment (a step of C, up to +0.8 mm).
            if takeover_ended:
                # The first PID step after the take-over (``set_travel_offset`` put the
                # trajectory on its goal, p_ref the target): its error history is the
                # error it sees now, so the velocity form's P and D terms start from zero
                # (the take-over's last error was against the trajectory's pressure on the
                # way: a kick of kp C (e - e_1), up to -0.22 mm at 40 bar, that pulled the
                # rod into the ports).
                pid[PID_E1] = pid[PID_E2] = e_p
            c_max = p[P_MAX_COMPLIANCE]
            trim = pid_step(
                pid, dt, e_p, c_max if c_max < comp else comp, lagging, p[P_PV_ADAPTATION] * e_y
            )
        y_ref = y_ff + trim
    # With backup fluid in the circuit the ports vent it: not behind them while braking.
    y_min = pv_first if offset < 0.0 and s[S_P_REF] > 0.0 else 0.0
    if y_min > y_ref:
        y_ref = y_min
    y_top = p[P_TABLES + int(p[P_PV_N]) - 1]
    if y_top < y_ref:
        y_ref = y_top
    # Position -> speed (P with speed feed-forward from the feed-forward travel).
    ky_scale, kw_scale = _schedule(p, p_ref)
    w_ff_new = n * (y_ff - y_prev) / dt if ff_on else 0.0
    s[S_Y_FF] = y_ff
    s[S_V_FF] = v_new
    a_ff = (w_ff_new - s[S_W_FF]) / dt
    k_acc = dt / 0.005
    s[S_ALPHA_FF] += (1.0 if 1.0 < k_acc else k_acc) * (a_ff - s[S_ALPHA_FF])
    s[S_W_FF] = w_ff_new
    w_ref = n * p[P_POSITION_KP] * ky_scale * position_error(p, y_ref - y, w) + w_ff_new
    w_lim = p[P_SPEED]
    if -w_lim > w_ref:
        w_ref = -w_lim
    if w_lim < w_ref:
        w_ref = w_lim
    # Compensations.
    kt = p[P_KT]
    kt_n = kt * n
    load_force = (0.0 if 0.0 > p_meas else p_meas) * p[P_AREA]
    i_load = 0.0
    if p[P_LOAD_COMP] != 0.0:
        i_load = (load_force + p[P_PRELOAD] + p[P_SPRING_RATE] * y) / kt_n
    i_fric = 0.0
    if p[P_FRICTION_COMP] != 0.0:
        i_fric = friction_current(p, w_ref, w, w_ff_new, load_force) / kt_n
    i_in = p[P_J_EQ] * s[S_ALPHA_FF] / kt if p[P_INERTIA_COMP] != 0.0 else 0.0
    ff = i_load + i_fric + i_in
    # Speed -> current: the PI sees the saturation of the total I* (anti-windup).
    pi[PI_LO], pi[PI_HI] = -p[P_CURRENT], p[P_CURRENT]
    total = pi_step(pi, dt, w_ref - w, kw_scale, ff)
    i_fb = total - ff
    _output(
        o,
        total,
        i_in,
        i_fb,
        i_fric,
        i_load,
        p_ref,
        y_ref,
        y_ff,
        w_ref,
        mode,
        pi[PI_SATURATED] != 0.0,
        FAULT_NONE,
    )


@njit
def set_travel_offset(s: Arr, p: Arr, offset: float, learning: bool) -> None:
    """PressureController.set_travel_offset on the arrays."""
    grew = offset < s[S_TRAVEL_OFFSET]
    s[S_TRAVEL_OFFSET] = offset
    if s[S_TAKEOVER] != 0.0 and not learning and s[S_P_REF] > 0.0:
        # The take-over ends with the offset set to the quasi-static residual (monitor.py):
        # its goal is where the rod holds the target. The trajectory was stopped at the goal
        # of the running minimum, up to ~0.3 mm behind (the closed-USV MC overshoots the
        # wheels as they meet); from there it would run forward again at up to
        # sqrt(2 a e) ~30 mm/s and push the settled rod into the wheels (+4-5 bar at 100
        # bar). It starts on the new goal at rest instead: the position loop takes up the
        # residual. No speed feed-forward or inertia term from the jump (below).
        s[S_Y_FF] = feedforward_goal(s, p, s[S_P_REF])
        s[S_V_FF] = s[S_W_FF] = s[S_ALPHA_FF] = 0.0
        s[S_TAKEOVER_END] = 1.0
    s[S_TAKEOVER] = 1.0 if (s[S_TAKEOVER] != 0.0 and learning) else 0.0
    if grew and s[S_P_REF] > 0.0:
        goal = feedforward_goal(s, p, s[S_P_REF])
        if s[S_Y_FF] > goal:
            s[S_Y_FF] = goal
            v = s[S_V_FF]
            s[S_V_FF] = 0.0 if 0.0 < v else v
            # A stop, not a planned deceleration: the inertia compensation would otherwise
            # differentiate the speed feed-forward's drop (~110 rad/s in one step) and,
            # through its 5 ms filter, keep braking the rotor (J_eq alpha / K_t, -23 A
            # decaying over ~5 ms) after the reference has stopped, while the wheels'
            # pressure and the speed loop already brake it: the rod rebounded at up to
            # -28 mm/s, at low targets into the ports, which vented the circuit (dips).
            s[S_W_FF] = s[S_ALPHA_FF] = 0.0


@njit
def set_pv_model(s: Arr, p: Arr, scale: float, offset: float) -> None:
    """PressureController.set_pv_model on the arrays (scale > 0 and both finite: checked by
    the caller)."""
    before = travel_for(s, p, s[S_P_REF])
    s[S_PV_SCALE] = scale
    s[S_PV_OFFSET] = offset
    if s[S_P_REF] > 0.0 and p[P_FEEDFORWARD] != 0.0:
        shift = travel_for(s, p, s[S_P_REF]) - before
        s[S_Y_FF] += shift
        pid = s[S_PID : S_PID + PID_N]
        clamp_output(pid, pid[PID_OUTPUT] - shift)
