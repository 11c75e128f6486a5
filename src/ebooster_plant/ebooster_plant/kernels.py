"""The plant's step code, compiled with numba: drive + windings, rod, hydraulic network (10 kHz),
vehicle, the other cars and ESC logic (1 kHz), the sensors.

This module IS the physics of motor.py, booster.py, hydraulics.py, vehicle.py, hcu.py and
world.py (their docstrings explain the model and the discretisation); those classes keep their
state in the numpy arrays below, expose it under the old attribute names, and call these
kernels. ``plant_run`` runs all the inner steps between two events and then the vehicle step
and the ESC logic when due; ``plant_tick`` a whole sensor period (those runs and the other
cars, then the booster's sensor sample, ``booster_sense``, through the sensors' delay,
``sample_delay``), so Python is entered once per 1 ms tick, or once per block of ticks from a
compiled loop (the offline runner). The arithmetic is written in the same order as the
pure-Python code it replaced (numba does not reassociate floating point without ``fastmath``,
which is off), so results agree bit for bit (tests/test_plant_kernels.py).

Compiled with ``cache=True`` (ebooster_common.arrays.njit_calling: the cache also knows the
tables of ebooster_common.tables that ``profile_at`` reads): the first call in a fresh checkout
compiles (~13 s CPU on this 2-core machine, loaded) and writes the machine code to
``__pycache__`` next to this file; later processes load it (~0.5 s). The kernels do not
bounds-check: the Python wrappers check the shapes of what callers pass in.

Array layouts (indices are the constants below; every array is owned by one Python object):
motor ``ms``/``mp`` (MotorDrive.s/.mp), booster ``bs``/``bp`` (Booster.s/.bp), hydraulics
``hs``/``hf``/``hp``/``hw`` (Hydraulics.s/.f/.hp/.work: state, valve and pump flags, parameters,
scratch), vehicle ``vs``/``vp`` (Vehicle.s/.vp), ESC ``cs``/``ci``/``cp`` (Hcu.s/.si/.cp),
the other cars ``wx``/``wp`` (World.x/.wp), sensors ``ss``/``sp``/``so``/``sq``/``vo``
(Plant: state, parameters, the booster sample taken, the delay queue with the sample
delivered, the vehicle sample).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ebooster_common import tables

# The classes keep their state in the kernels' arrays through these views (re-exported).
from ebooster_common.arrays import FlagSlot as FlagSlot
from ebooster_common.arrays import FloatSlot as FloatSlot
from ebooster_common.arrays import njit_calling
from ebooster_common.arrays import view as view

_njit = njit_calling(tables)  # profile_at reads the other cars' profiles with tables.table

Arr = NDArray[np.float64]
Flags = NDArray[np.bool_]
Ints = NDArray[np.int64]
Arr2 = NDArray[np.float64]  # two-dimensional


# --- motor: state ms, parameters mp --------------------------------------------------------
M_ID, M_IQ, M_UD, M_UQ, M_INT_D, M_INT_Q, M_IQ_REF, M_COPPER = range(8)
M_IQ0, M_IQ_SLOPE, M_VLIM, M_ENABLED, M_PHASE_LOSS = range(8, 13)
M_N = 13
MP_L, MP_R, MP_PP, MP_FLUX, MP_KP, MP_KI, MP_KT, MP_ILIM, MP_MOD, MP_VBUS = range(10)
MP_N = 10

# --- booster: state bs, parameters bp ------------------------------------------------------
B_Y, B_V, B_TRAVEL_SPEED, B_TORQUE, B_FRICTION = range(5)
B_STOP_LOSS, B_FRICTION_LOSS, B_BEARING_LOSS, B_MOTOR_WORK, B_INPUT_WORK, B_PISTON_WORK = range(
    5, 11
)
B_N = 11
BP_N_RATIO, BP_M_EQ, BP_B_MOTOR, BP_PRELOAD, BP_RATE = range(5)
BP_COULOMB, BP_STATIC, BP_LOAD_FRICTION, BP_VISCOUS, BP_STRIBECK_V, BP_MAX_TRAVEL = range(5, 11)
BP_N = 11

# --- hydraulics: state hs, flags hf, parameters hp, scratch hw -----------------------------
H_PMC = 0
H_PC = 1  # 2 circuits
H_PW = 3  # 4 wheels
H_VW = 7  # 4 wheels
H_VLPA = 11  # 2 accumulators
H_USV_LIMIT = 13  # 2 circuits
H_THROTTLE, H_PUMP_WORK, H_RESERVOIR = 15, 16, 17
H_GAS = 18  # the MC's cavity volume [m^3] (hyd_step)
H_N = 19
F_INLET_CLOSED = 0  # 4
F_OUTLET_OPEN = 4  # 4
F_USV_CLOSED = 8  # 2
F_HSV_OPEN = 10  # 2
F_STUCK_CLOSED = 12  # 4
F_PUMP_ON, F_PUMP_FAILED = 16, 17
F_N = 18
HP_AREA, HP_G_USV, HP_G_IN, HP_G_OUT, HP_G_CHK, HP_G_PORT, HP_LAMINAR = range(7)
HP_DEAD_TRAVEL, HP_PORT_CLOSE, HP_MC_COMPLIANCE, HP_LINE_COMPLIANCE = range(7, 11)
HP_PUMP_FLOW, HP_PUMP_STALL, HP_ACC_CAPACITY, HP_ACC_PRESSURE = range(11, 15)
HP_PV = 15  # 4 wheels x (v_soft, p_soft, k_stiff)
HP_N = 27
HW_N = 44
#: Gauge pressure at which brake fluid outgasses and cavitates (hydraulics.py) [Pa]: the MC's
#: floor (hyd_step) and where a pump's suction from it delivers nothing.
SUCTION_CAVITATION = -0.8e5


# --- motor ---------------------------------------------------------------------------------
@_njit
def motor_prepare(
    ms: Arr, mp: Arr, dt: float, i_q_ref: float, omega_m: float
) -> tuple[float, float]:
    """MotorDrive.prepare: current loops, d axis; (T_0, S) of T_m = T_0 - S omega_m'."""
    L, R = mp[MP_L], mp[MP_R]
    we = mp[MP_PP] * omega_m
    if ms[M_ENABLED] == 0.0:
        ms[M_IQ_REF] = 0.0
        ms[M_INT_D] = 0.0
        ms[M_INT_Q] = 0.0
        ms[M_UD] = 0.0
        ms[M_UQ] = 0.0
        ms[M_ID] = 0.0
        ms[M_IQ] = 0.0
        ms[M_VLIM] = 0.0
        ms[M_IQ0] = 0.0
        ms[M_IQ_SLOPE] = 0.0
        return 0.0, 0.0
    lim = mp[MP_ILIM]
    iq_ref = lim if i_q_ref > lim else (-lim if i_q_ref < -lim else i_q_ref)
    ms[M_IQ_REF] = iq_ref
    i_d0, i_q0 = ms[M_ID], ms[M_IQ]
    ed = -i_d0
    eq = iq_ref - i_q0
    kp = mp[MP_KP]
    vd = kp * ed + ms[M_INT_D] - we * L * i_q0
    vq = kp * eq + ms[M_INT_Q] + we * (L * i_d0 + mp[MP_FLUX])
    umax = mp[MP_MOD] * mp[MP_VBUS] / math.sqrt(3.0)
    vd_s = umax if vd > umax else (-umax if vd < -umax else vd)
    vq_max = math.sqrt(max(umax * umax - vd_s * vd_s, 0.0))
    vq_s = vq_max if vq > vq_max else (-vq_max if vq < -vq_max else vq)
    ki = mp[MP_KI]
    # Anti-windup by clamping: an axis whose voltage is clipped does not integrate an error
    # that drives it further into the clip, and its integrator keeps the voltage the windings
    # took before (about R i). Back-calculation with a tracking time of one step would set the
    # integrator to the clipped voltage less the P term and the feed-forward instead (+10 V
    # under a -90 A reference at the back-EMF limit): leaving the clip on a reversal, the
    # current overshot the limit by ~20 %.
    if not (vd_s != vd and ed * (vd - vd_s) > 0.0):
        ms[M_INT_D] += ki * ed * dt
    if not (vq_s != vq and eq * (vq - vq_s) > 0.0):
        ms[M_INT_Q] += ki * eq * dt
    ms[M_UD] = vd_s
    ms[M_UQ] = vq_s
    ms[M_VLIM] = 1.0 if (vd_s != vd or vq_s != vq) else 0.0
    a = 1.0 + dt * R / L
    i_d = (i_d0 + dt / L * (vd_s + we * L * i_q0)) / a
    ms[M_ID] = i_d
    k = 0.5 if ms[M_PHASE_LOSS] != 0.0 else 1.0
    iq0 = k * (i_q0 + dt / L * vq_s) / a
    slope = k * dt / L * mp[MP_PP] * (L * i_d + mp[MP_FLUX]) / a
    ms[M_IQ0] = iq0
    ms[M_IQ_SLOPE] = slope
    kt = mp[MP_KT]
    return kt * iq0, kt * slope


@_njit
def motor_finish(ms: Arr, mp: Arr, dt: float, omega_m: float) -> float:
    """MotorDrive.finish: i_q at the rotor's new speed, copper loss; returns T_m [N m]."""
    if ms[M_ENABLED] == 0.0:
        return 0.0
    i_q = ms[M_IQ0] - ms[M_IQ_SLOPE] * omega_m
    ms[M_IQ] = i_q
    i_d = ms[M_ID]
    ms[M_COPPER] += 1.5 * mp[MP_R] * (i_d * i_d + i_q * i_q) * dt
    return float(mp[MP_KT] * i_q)


# --- booster -------------------------------------------------------------------------------
@_njit
def booster_step(
    bs: Arr,
    bp: Arr,
    dt: float,
    motor_torque: float,
    input_force: float,
    hyd_force: float,
    torque_slope: float,
) -> None:
    """Booster.step: the rod under T_0 - S omega_m', the driver, the MC load and friction."""
    n = bp[BP_N_RATIO]
    y0 = bs[B_Y]
    spring = bp[BP_PRELOAD] + bp[BP_RATE] * y0
    drive = n * motor_torque + input_force - hyd_force - spring
    load = abs(hyd_force)
    f_c = bp[BP_COULOMB] + bp[BP_LOAD_FRICTION] * load
    f_s = bp[BP_STATIC] + bp[BP_LOAD_FRICTION] * load
    b_motor = bp[BP_B_MOTOR]
    b = bp[BP_VISCOUS] + b_motor
    m = bp[BP_M_EQ]
    v = bs[B_V]
    f_stop = drive + m * v / dt
    if abs(f_stop) <= f_s:
        v_new = 0.0
        friction = f_stop
    else:
        stribeck = (f_s - f_c) * math.exp(-((v / bp[BP_STRIBECK_V]) ** 2))
        f = math.copysign(f_c + stribeck, f_stop)
        b_emf = torque_slope * n * n
        v_new = (v + dt / m * (drive - f)) / (1.0 + dt * (b + b_emf) / m)
        friction = f + b * v_new
    bs[B_FRICTION] = friction
    y_new = y0 + dt * v_new
    v_end = v_new
    max_travel = bp[BP_MAX_TRAVEL]
    if y_new < 0.0 or y_new > max_travel:
        y_new = 0.0 if y_new < 0.0 else max_travel
        v_end = 0.0
        v_work = (y_new - y0) / dt
    else:
        v_work = v_new
    bearing = b_motor * v_new
    w_fric = (friction - bearing) * v_work * dt
    w_bear = bearing * v_work * dt
    torque = motor_torque - torque_slope * n * v_work
    bs[B_TORQUE] = torque
    w_motor = n * torque * v_work * dt
    w_in = input_force * v_work * dt
    w_hyd = hyd_force * v_work * dt
    bs[B_FRICTION_LOSS] += w_fric
    bs[B_BEARING_LOSS] += w_bear
    bs[B_MOTOR_WORK] += w_motor
    bs[B_INPUT_WORK] += w_in
    bs[B_PISTON_WORK] += w_hyd
    if v_end != v_new:
        w_spring = spring * v_work * dt
        net = w_motor + w_in - w_hyd - w_spring - w_fric - w_bear
        bs[B_STOP_LOSS] += 0.5 * m * v * v + net
    bs[B_Y] = y_new
    bs[B_V] = v_end
    bs[B_TRAVEL_SPEED] = v_work


# --- hydraulics ----------------------------------------------------------------------------
@_njit
def pv_compliance(v_soft: float, p_soft: float, k: float, p: float) -> float:
    pe = p if p > 0.0 else 0.0
    return v_soft / p_soft * math.exp(-pe / p_soft) + 1.0 / k


@_njit
def pv_volume(v_soft: float, p_soft: float, k: float, p: float) -> float:
    if p <= 0.0:
        return p * pv_compliance(v_soft, p_soft, k, 0.0)
    return v_soft * (1.0 - math.exp(-p / p_soft)) + p / k


@_njit
def pv_pressure(v_soft: float, p_soft: float, k: float, v: float, guess: float) -> float:
    """PvCurve.pressure: Newton inverse of the PV curve from ``guess``. The iterate stays > 0,
    where volume and compliance share one exponential (``pv_volume``, ``pv_compliance``
    written out); the compliance at 0 is ``v_soft / p_soft + 1 / k`` (exp(0) = 1)."""
    if v <= 0.0:
        return v / (v_soft / p_soft + 1.0 / k)
    p = guess if guess > 0.0 else v / (v_soft / p_soft + 1.0 / k)
    for _ in range(8):
        decay = math.exp(-p / p_soft)
        volume = v_soft * (1.0 - decay) + p / k
        dp = (volume - v) / (v_soft / p_soft * decay + 1.0 / k)
        p -= dp
        if p <= 0.0:
            p = 0.5 * (p + dp)
        if abs(dp) < 1e-3:
            break
    return p


@_njit
def lpa_pressure(hs: Arr, hp: Arr, k: int) -> float:
    fill = hs[H_VLPA + k] / hp[HP_ACC_CAPACITY]
    if fill <= 1.0:
        return float(hp[HP_ACC_PRESSURE] * (1.0 + fill))
    return float(hp[HP_ACC_PRESSURE] * 2.0 + (fill - 1.0) * 1e8)


@_njit
def pump_flow(hs: Arr, hf: Flags, hp: Arr, k: int) -> float:
    if not hf[F_PUMP_ON] or hf[F_PUMP_FAILED]:
        return 0.0
    q = hp[HP_PUMP_FLOW] * max(0.0, 1.0 - hs[H_PC + k] / hp[HP_PUMP_STALL])
    if hf[F_HSV_OPEN + k]:
        if hs[H_PMC] < 0.0:
            x = hs[H_PMC] / SUCTION_CAVITATION
            q *= max(0.0, 1.0 - x * x)
        return float(q)
    return float(q) if hs[H_VLPA + k] > 0.0 else 0.0


@_njit
def _g(gmax: float, dp: float, lam: float) -> float:
    return gmax / math.sqrt(abs(dp) + lam)


@_njit
def hyd_step(
    hs: Arr, hf: Flags, hp: Arr, hw: Arr, dt: float, rod_travel: float, rod_speed: float
) -> None:
    """Hydraulics.step: the network by linearised backward Euler, wheels -> circuits -> MC."""
    # scratch: alpha 0-1, beta 2-3, g_usv 4-5, q_pump 6-7, p_lpa 8-9, wheel e 10-13, f 14-17,
    # g_in 18-21, g_out 22-25, pc' 26-27, pw' 28-31, q_in 32-35, q_out 36-39, q_usv 40-41,
    # USV offset 42-43 (q_usv = g_usv (p_c - p_m - offset): the relief limit, or 0)
    pm0 = hs[H_PMC]
    g_lam = hp[HP_LAMINAR]
    open_frac = (hp[HP_DEAD_TRAVEL] - rod_travel) / hp[HP_PORT_CLOSE]
    open_frac = 0.0 if open_frac < 0.0 else (1.0 if open_frac > 1.0 else open_frac)
    g_port = hp[HP_G_PORT] * open_frac / math.sqrt(abs(pm0) + g_lam)
    if pm0 < 0.0:
        g_port += hp[HP_G_PORT] / math.sqrt(abs(pm0) + g_lam)
    q_piston = hp[HP_AREA] * rod_speed
    a_m = hp[HP_MC_COMPLIANCE] / dt
    lhs_m = a_m + g_port
    rhs_m = a_m * pm0 + q_piston
    for k in range(2):
        hw[6 + k] = pump_flow(hs, hf, hp, k)
    for k in range(2):
        hw[8 + k] = lpa_pressure(hs, hp, k)
    for k in range(2):
        if not hf[F_HSV_OPEN + k]:
            hw[6 + k] = min(hw[6 + k], hs[H_VLPA + k] / dt)
    for k in range(2):
        pc0 = hs[H_PC + k]
        a_c = hp[HP_LINE_COMPLIANCE] / dt
        lhs_c = a_c
        rhs_c = a_c * pc0 + hw[6 + k]
        if hf[F_USV_CLOSED + k]:
            excess = pc0 - pm0 - hs[H_USV_LIMIT + k]
            hw[42 + k] = hs[H_USV_LIMIT + k]
            gu = _g(hp[HP_G_USV], excess, g_lam) if excess > 0.0 else 0.0
            if excess <= 0.0 and pm0 > pc0:
                # The closed USV's check valve: the MC can always feed the circuit.
                gu = _g(hp[HP_G_CHK], pc0 - pm0, g_lam)
                hw[42 + k] = 0.0
            hw[4 + k] = gu
            rhs_c += gu * hw[42 + k]
        else:
            gu = _g(hp[HP_G_USV], pc0 - pm0, g_lam)
            hw[4 + k] = gu
            hw[42 + k] = 0.0
        lhs_c += hw[4 + k]
        for jj in range(2):
            j = (0, 3)[jj] if k == 0 else (1, 2)[jj]
            pw0 = hs[H_PW + j]
            pv = HP_PV + 3 * j
            a_w = pv_compliance(hp[pv], hp[pv + 1], hp[pv + 2], pw0) / dt
            dp = pc0 - pw0
            g_in = 0.0
            if not hf[F_INLET_CLOSED + j] and not hf[F_STUCK_CLOSED + j]:
                g_in = _g(hp[HP_G_IN], dp, g_lam)
            if dp < 0.0:
                g_in += _g(hp[HP_G_CHK], dp, g_lam)
            pl = hw[8 + k]
            g_out = _g(hp[HP_G_OUT], pw0 - pl, g_lam) if hf[F_OUTLET_OPEN + j] else 0.0
            d = a_w + g_in + g_out
            e = (a_w * pw0 + g_out * pl) / d
            f = g_in / d
            hw[10 + j], hw[14 + j], hw[18 + j], hw[22 + j] = e, f, g_in, g_out
            lhs_c += g_in * (1.0 - f)
            rhs_c += g_in * e
        hw[k] = rhs_c / lhs_c
        hw[2 + k] = hw[4 + k] / lhs_c
        lhs_m += hw[4 + k] * (1.0 - hw[2 + k])
        rhs_m += hw[4 + k] * hw[k]
        if hf[F_HSV_OPEN + k]:
            rhs_m -= hw[6 + k]
    if hf[F_USV_CLOSED] or hf[F_USV_CLOSED + 1]:
        for k in range(2):
            if hf[F_USV_CLOSED + k]:
                rhs_m -= hw[4 + k] * hw[42 + k]
    # Cavitation: brake fluid cannot be pulled below ~0.2 bar absolute (dissolved air comes
    # out, then vapour), so the MC's pressure has that floor. A piston retracting faster than
    # the cup seals, the ports or the circuits refill the chambers (the USVs closed in a
    # backup, the rod still forward) leaves a cavity instead of a deeper vacuum: before, the
    # MC went to -9.6 bar gauge (-8.6 bar absolute) at -94 mm/s and pulled the rod forward
    # with ~430 N. The cavity's volume is a state: inflow first fills it, at the floor
    # pressure, and only then compresses the liquid. The MC node's balance with it, over the
    # step: lhs_m pm = rhs_m - (gas_0 - gas) / dt, gas >= 0.
    gas = hs[H_GAS]
    pm = (rhs_m - gas / dt) / lhs_m
    if pm < SUCTION_CAVITATION:
        hs[H_GAS] = gas - (rhs_m - lhs_m * SUCTION_CAVITATION) * dt
        pm = SUCTION_CAVITATION
    else:
        hs[H_GAS] = 0.0
    for k in range(2):
        hw[26 + k] = hw[k] + hw[2 + k] * pm
    for j in range(4):
        k = 0 if (j == 0 or j == 3) else 1
        pc = hw[26 + k]
        pw = hw[10 + j] + hw[14 + j] * pc
        q_in = hw[18 + j] * (pc - pw)
        q_out = hw[22 + j] * (pw - hw[8 + k])
        hw[32 + j], hw[36 + j] = q_in, q_out
        hs[H_VLPA + k] += q_out * dt
        hs[H_VW + j] += (q_in - q_out) * dt
        pv = HP_PV + 3 * j
        hw[28 + j] = pv_pressure(hp[pv], hp[pv + 1], hp[pv + 2], hs[H_VW + j], pw)
    for k in range(2):
        hw[40 + k] = hw[4 + k] * (hw[26 + k] - pm - hw[42 + k])
        if hw[6 + k] > 0.0 and not hf[F_HSV_OPEN + k]:
            hs[H_VLPA + k] = max(0.0, hs[H_VLPA + k] - hw[6 + k] * dt)
    q_port = g_port * pm
    hs[H_RESERVOIR] += q_port * dt
    mm = 0.5 * (pm0 + pm)
    mc0 = 0.5 * (hs[H_PC] + hw[26])
    mc1 = 0.5 * (hs[H_PC + 1] + hw[27])
    ml0 = 0.5 * (hw[8] + lpa_pressure(hs, hp, 0))
    ml1 = 0.5 * (hw[9] + lpa_pressure(hs, hp, 1))
    loss = q_port * mm
    for j in range(4):
        c = 0 if (j == 0 or j == 3) else 1
        mc = mc0 if c == 0 else mc1
        ml = ml0 if c == 0 else ml1
        mw = 0.5 * (hs[H_PW + j] + hw[28 + j])
        loss += hw[32 + j] * (mc - mw) + hw[36 + j] * (mw - ml)
    for k in range(2):
        mc = mc0 if k == 0 else mc1
        ml = ml0 if k == 0 else ml1
        loss += hw[40 + k] * (mc - mm)
        if hw[6 + k] > 0.0:
            suction = mm if hf[F_HSV_OPEN + k] else ml
            hs[H_PUMP_WORK] += hw[6 + k] * (mc - suction) * dt
    hs[H_THROTTLE] += loss * dt
    hs[H_PMC] = pm
    hs[H_PC] = hw[26]
    hs[H_PC + 1] = hw[27]
    for j in range(4):
        hs[H_PW + j] = hw[28 + j]


# --- vehicle: state vs, parameters vp -------------------------------------------------------
V_V, V_X, V_A, V_DRIVE, V_DRIVE_REQ, V_MU, V_GRADE, V_BRAKE_LOSS = range(8)
V_W, V_FX, V_TB, V_SLIP = 8, 12, 16, 20  # 4 wheels each
V_N = 24
VP_MASS, VP_CG_FRONT, VP_WHEELBASE, VP_CG_HEIGHT, VP_DRIVE_MAX, VP_DRIVE_TAU = range(6)
VP_SLIP_FLOOR, VP_TYRE_B, VP_TYRE_C, VP_TYRE_E, VP_ROLLING, VP_RADIUS = range(6, 12)
VP_AIR_DENSITY, VP_DRAG_AREA, VP_PUSHOUT, VP_G = range(12, 16)
VP_KB, VP_INERTIA = 16, 20  # 4 wheels each
VP_N = 24


@_njit
def vehicle_step(vs: Arr, vp: Arr, dt: float, wheel_pressure: Arr) -> None:
    """Vehicle.step: tyres, brakes, implicit wheels, explicit body (vehicle.py)."""
    r = vp[VP_RADIUS]
    g = vp[VP_G]
    cos_t, sin_t = math.cos(vs[V_GRADE]), math.sin(vs[V_GRADE])
    m = vp[VP_MASS]
    wb = vp[VP_WHEELBASE]
    lf = vp[VP_CG_FRONT]
    lr = wb - lf
    transfer = m * vs[V_A] * vp[VP_CG_HEIGHT] / wb
    fz_f = max(0.0, 0.5 * (m * g * cos_t * lr / wb - transfer))
    fz_r = max(0.0, 0.5 * (m * g * cos_t * lf / wb + transfer))
    req = min(max(vs[V_DRIVE_REQ], 0.0), vp[VP_DRIVE_MAX])
    vs[V_DRIVE] += dt / vp[VP_DRIVE_TAU] * (req - vs[V_DRIVE])
    drive = vs[V_DRIVE]
    v = vs[V_V]
    den_v = max(abs(v), vp[VP_SLIP_FLOOR])
    bb, cc, ee = vp[VP_TYRE_B], vp[VP_TYRE_C], vp[VP_TYRE_E]
    mu = vs[V_MU]
    fx_sum = 0.0
    jv = 0.0  # -d(sum fx)/dv at fixed wheel speeds [N s/m]
    for i in range(4):
        fz = fz_f if i < 2 else fz_r
        w = vs[V_W + i]
        den = max(den_v, abs(w * r))
        k = (w * r - v) / den
        bk = bb * k
        phi = bk - ee * (bk - math.atan(bk))
        fmax = mu * fz
        fx = fmax * math.sin(cc * math.atan(phi))
        dphi = bb * (1.0 - ee + ee / (1.0 + bk * bk))
        dfx_dk = fmax * math.cos(cc * math.atan(phi)) * cc / (1.0 + phi * phi) * dphi
        dfx_dw = max(dfx_dk, 0.0) * r / den
        roll = vp[VP_ROLLING] * fz * r
        troll = roll * math.tanh(w * r / 0.05)
        droll = roll * r / 0.05 / math.cosh(min(w * r / 0.05, 50.0)) ** 2
        tdrive = 0.5 * drive if i < 2 else 0.0
        inertia = vp[VP_INERTIA + i]
        jac = (r * dfx_dw + droll) / inertia
        f = (tdrive - r * fx - troll) / inertia
        w_free = w + dt * f / (1.0 + dt * jac)
        tb = vp[VP_KB + i] * max(0.0, wheel_pressure[i] - vp[VP_PUSHOUT])
        dw_brake = dt * tb / inertia / (1.0 + dt * jac)
        if abs(w_free) <= dw_brake:
            w_new = 0.0
            tb_i = (w_free / dw_brake) * tb if dw_brake > 0 else 0.0
        else:
            w_new = w_free - math.copysign(dw_brake, w_free)
            tb_i = math.copysign(tb, w_free)
        vs[V_TB + i] = tb_i
        vs[V_BRAKE_LOSS] += abs(tb_i * w_new) * dt
        vs[V_W + i] = w_new
        vs[V_FX + i] = fx
        vs[V_SLIP + i] = -k
        # On the body: the force the wheel's implicit step used (fx at its new speed), so that
        # wheel and body see the same tyre force; d fx / dv at that speed for the body's step.
        fx_sum += min(max(fx + dfx_dw * (w_new - w), -fmax), fmax)
        jv += max(dfx_dk, 0.0) / den
    aero = 0.5 * vp[VP_AIR_DENSITY] * vp[VP_DRAG_AREA] * v * abs(v)
    # Linearised implicit body step, like the wheels': near standstill the tyre is stiff
    # (dt * jv / m ~ 1.9 at 1 ms below v_floor) and the explicit step, on the force of the
    # slip before the wheels' step, rang from sample to sample (+-9 m/s^2 of body
    # acceleration while stopping and driving off); at speed the factor is ~1.
    acc = (fx_sum - aero - m * g * sin_t) / m / (1.0 + dt * jv / m)
    vs[V_V] = v + dt * acc
    vs[V_X] += dt * vs[V_V]
    vs[V_A] = acc


# --- ESC logic: state cs (float), ci (int), parameters cp -----------------------------------
NORMAL, HOLD, DUMP, REAPPLY = 0, 1, 2, 3
C_VREF, C_PUMP_TIMER, C_BACKUP, C_BACKUP_REQ = range(4)
C_PULSE_T, C_W_PREV = 4, 8  # 4 wheels each
C_HANDBACK = 12
# Qualification of the drive while the backup holds (hcu_update): how long the drive has been
# fed on time by commands that agree with the request [s]; the pressure target the command in
# force serves [Pa] (-1: the command states none).
C_QUALIFIED, C_CMD_PRESSURE = 13, 14
# Probation after a qualification: how much of it is left [s].
C_PROBATION = 15
C_N = 16
CI_STATE, CI_PULSES = 0, 4  # 4 wheels each
CI_N = 8
CP_MIN_SPEED, CP_SLIP_HOLD, CP_SLIP_DUMP, CP_SLIP_REAPPLY, CP_DECEL_HOLD = range(5)
CP_OPEN_TIME, CP_CLOSED_TIME, CP_PULSES, CP_RUN_ON, CP_RADIUS = range(5, 10)
CP_HANDBACK_TOL, CP_QUALIFY_TIME, CP_QUALIFY_GAP, CP_QUALIFY_TOL = 10, 11, 12, 13
CP_PROBATION_TIME, CP_PROBATION_GAP = 14, 15
CP_N = 16


@_njit
def _abs_step(cs: Arr, ci: Ints, cp: Arr, i: int, slip: float, rim_acc: float, dt: float) -> None:
    s = ci[CI_STATE + i]
    if s == NORMAL:
        if slip > cp[CP_SLIP_HOLD] or (
            rim_acc < -cp[CP_DECEL_HOLD] and slip > cp[CP_SLIP_REAPPLY]
        ):
            s = HOLD
    elif s == HOLD:
        if slip > cp[CP_SLIP_DUMP]:
            s = DUMP
        elif slip < cp[CP_SLIP_REAPPLY]:
            s = REAPPLY
            cs[C_PULSE_T + i] = 0.0
            ci[CI_PULSES + i] = 0
    elif s == DUMP:
        if slip < cp[CP_SLIP_HOLD] and rim_acc > 0.0:
            s = HOLD
    else:
        cycle = cp[CP_OPEN_TIME] + cp[CP_CLOSED_TIME]
        before = int(cs[C_PULSE_T + i] // cycle)
        cs[C_PULSE_T + i] += dt
        ci[CI_PULSES + i] += int(cs[C_PULSE_T + i] // cycle) - before
        if slip > cp[CP_SLIP_DUMP]:
            s = DUMP
        elif slip > cp[CP_SLIP_HOLD]:
            s = HOLD
        elif ci[CI_PULSES + i] >= cp[CP_PULSES]:
            s = NORMAL
    ci[CI_STATE + i] = s


@_njit
def hcu_update(
    cs: Arr,
    ci: Ints,
    cp: Arr,
    hs: Arr,
    hf: Flags,
    dt: float,
    wheel_speeds: Arr,
    booster_ok: bool,
    accel: float,
    cmd_age: float,
) -> None:
    """Hcu.update: ABS per wheel, the booster backup, the drive's qualification and the
    hand-back, the pump (hcu.py). ``cmd_age``: how old the drive's command is [s]."""
    r = cp[CP_RADIUS]
    vmax = wheel_speeds[0]
    for i in range(1, 4):
        if wheel_speeds[i] > vmax:
            vmax = wheel_speeds[i]
    vmax = vmax * r
    cs[C_VREF] = max(vmax, cs[C_VREF] + min(0.0, max(accel, -1.2 * 9.81)) * dt)
    v_ref = cs[C_VREF]
    for i in range(4):
        w = wheel_speeds[i]
        rim_acc = (w - cs[C_W_PREV + i]) * r / dt
        cs[C_W_PREV + i] = w
        if v_ref < cp[CP_MIN_SPEED]:
            ci[CI_STATE + i] = NORMAL
        else:
            slip = (v_ref - w * r) / v_ref
            _abs_step(cs, ci, cp, i, slip, rim_acc, dt)
        s = ci[CI_STATE + i]
        if s == NORMAL:
            hf[F_INLET_CLOSED + i], hf[F_OUTLET_OPEN + i] = False, False
        elif s == HOLD:
            hf[F_INLET_CLOSED + i], hf[F_OUTLET_OPEN + i] = True, False
        elif s == DUMP:
            hf[F_INLET_CLOSED + i], hf[F_OUTLET_OPEN + i] = True, True
        else:
            cycle = cp[CP_OPEN_TIME] + cp[CP_CLOSED_TIME]
            hf[F_INLET_CLOSED + i] = cs[C_PULSE_T + i] % cycle >= cp[CP_OPEN_TIME]
            hf[F_OUTLET_OPEN + i] = False
    request = cs[C_BACKUP_REQ]
    backup = cs[C_BACKUP] != 0.0
    if request <= 0.0:
        backup = False  # nothing to hold or to take back
    elif not booster_ok:
        backup = True
        cs[C_QUALIFIED] = cs[C_PROBATION] = 0.0
    elif cs[C_PROBATION] > 0.0:
        # Probation (the hand-back and after it): a command gap over probation_gap puts the
        # brake back with the backup at once (the USVs trap the wheels, the output goes off)
        # instead of letting the drive hold a stale current until its watchdog.
        if cmd_age > cp[CP_PROBATION_GAP]:
            backup = True
            cs[C_QUALIFIED] = cs[C_PROBATION] = 0.0
        else:
            cs[C_PROBATION] = max(0.0, cs[C_PROBATION] - dt)
    elif backup:
        # The drive is fed again while the backup holds: it gets the brake back once its
        # commands have come on time (no gap over qualify_gap) and agreed with the request
        # (the pressure target they serve within qualify_tolerance) for qualify_time on end.
        p_cmd = cs[C_CMD_PRESSURE]
        agree = p_cmd < 0.0 or abs(p_cmd - request) <= cp[CP_QUALIFY_TOL]  # < 0: none stated
        if cmd_age <= cp[CP_QUALIFY_GAP] and agree:
            cs[C_QUALIFIED] += dt
        else:
            cs[C_QUALIFIED] = 0.0
        backup = cs[C_QUALIFIED] < cp[CP_QUALIFY_TIME] - 1e-12
        if not backup:
            cs[C_PROBATION] = cp[CP_PROBATION_TIME]
    cs[C_BACKUP] = 1.0 if backup else 0.0
    handback = False
    for k in range(2):
        if backup:
            hf[F_USV_CLOSED + k] = True
            hf[F_HSV_OPEN + k] = hs[H_PC + k] < request
            hs[H_USV_LIMIT + k] = request
        elif (
            hf[F_USV_CLOSED + k]
            and request > 0.0
            and hs[H_PMC] < hs[H_PC + k] - cp[CP_HANDBACK_TOL]
        ):
            # Hand-back: the USV holds the wheels until the booster's MC pressure has come up
            # to the circuit's; it relieves the circuit into the MC above the request.
            hf[F_HSV_OPEN + k] = False
            hs[H_USV_LIMIT + k] = max(0.0, request - hs[H_PMC])
            handback = True
        else:
            hf[F_USV_CLOSED + k] = False
            hf[F_HSV_OPEN + k] = False
            hs[H_USV_LIMIT + k] = 0.0
    cs[C_HANDBACK] = 1.0 if handback else 0.0
    active = False
    for i in range(4):
        if ci[CI_STATE + i] != NORMAL:
            active = True
    if active or hs[H_VLPA] > 0.0 or hs[H_VLPA + 1] > 0.0:
        cs[C_PUMP_TIMER] = cp[CP_RUN_ON]
    else:
        cs[C_PUMP_TIMER] = max(0.0, cs[C_PUMP_TIMER] - dt)
    hf[F_PUMP_ON] = cs[C_PUMP_TIMER] > 0.0 or hf[F_HSV_OPEN] or hf[F_HSV_OPEN + 1]


# --- other vehicles: positions wx, parameters wp --------------------------------------------
# wp: the count, then per vehicle (in lane from, in lane until [s], where its speed profile's
# points start in wp, how many), then the profiles (per vehicle: the times, then the values).
W_COUNT = 0
W_LANE_FROM, W_LANE_UNTIL, W_FIRST, W_POINTS = range(4)
W_PER = 4


@_njit
def profile_at(a: Arr, first: int, count: int, t: float) -> float:
    """world.Profile at ``t``: the times ``a[first : first + count]``, then the values."""
    return tables.table(a, first, first + count, count, t)


@_njit
def vehicle_speed(wp: Arr, k: int, t: float) -> float:
    """Speed of the other vehicle ``k`` at ``t`` [m/s]."""
    b = 1 + W_PER * k
    return profile_at(wp, int(wp[b + W_FIRST]), int(wp[b + W_POINTS]), t)


@_njit
def world_step(wx: Arr, wp: Arr, dt: float, t: float) -> None:
    """World.step: each other vehicle's rear position over ``[t, t + dt]`` (trapezoidal rule,
    exact for its piecewise-linear speed)."""
    for k in range(int(wp[W_COUNT])):
        wx[k] += 0.5 * dt * (vehicle_speed(wp, k, t) + vehicle_speed(wp, k, t + dt))


@_njit
def world_lead(wx: Arr, wp: Arr, t: float, ego_front: float) -> int:
    """World.lead: the nearest in-lane vehicle ahead of the ego front bumper (-1: none)."""
    best = -1
    for k in range(int(wp[W_COUNT])):
        b = 1 + W_PER * k
        if wp[b + W_LANE_FROM] <= t < wp[b + W_LANE_UNTIL] and wx[k] > ego_front - 1.0:
            if best < 0 or wx[k] < wx[best]:
                best = k
    return best


# --- the whole inner loop ------------------------------------------------------------------
@_njit
def plant_run(
    n: int,
    steps: int,
    dt: float,
    current_ref: float,
    last_cmd_t: float,
    watchdog: float,
    pedal: Arr,
    acc: Arr,
    ms: Arr,
    mp: Arr,
    bs: Arr,
    bp: Arr,
    hs: Arr,
    hf: Flags,
    hp: Arr,
    hw: Arr,
    vehicle_dt: float,
    vs: Arr,
    vp: Arr,
    abs_dt: float,
    cs: Arr,
    ci: Ints,
    cp: Arr,
) -> bool:
    """``n`` plant steps from step count ``steps`` (Plant.step without the 1 kHz events).

    ``pedal``: the input-rod force of each step [N] (empty: none); ``acc[0]``: the electrical
    energy in [J]. ``vehicle_dt`` > 0: the vehicle's step of that length is due after the last
    step (``vs``, ``vp``: Vehicle); ``abs_dt`` > 0: then the ESC logic of that period (``cs``,
    ``ci``, ``cp``: Hcu), on the drive state of the last step. While the backup holds the brake
    (``cs[C_BACKUP]``) the drive's output stays off. Returns whether the drive was OK
    (enabled, watchdog fed) at the last step.
    """
    ok = False
    nratio = bp[BP_N_RATIO]
    area = hp[HP_AREA]
    holding = cs[C_BACKUP] != 0.0  # the backup holds the brake: the drive's output stays off
    t = steps * dt
    for s in range(n):
        t = (steps + s) * dt
        ok = ms[M_ENABLED] != 0.0 and not (t - last_cmd_t > watchdog)
        i_ref = current_ref if ok and not holding else 0.0
        t0, slope = motor_prepare(ms, mp, dt, i_ref, nratio * bs[B_V])
        f_in = pedal[s] if pedal.size > 0 else 0.0
        booster_step(bs, bp, dt, t0, f_in, hs[H_PMC] * area, slope)
        motor_finish(ms, mp, dt, nratio * bs[B_TRAVEL_SPEED])
        acc[0] += 1.5 * (ms[M_UD] * ms[M_ID] + ms[M_UQ] * ms[M_IQ]) * dt
        hyd_step(hs, hf, hp, hw, dt, bs[B_Y], bs[B_TRAVEL_SPEED])
    if vehicle_dt > 0.0:
        vehicle_step(vs, vp, vehicle_dt, hs[H_PW : H_PW + 4])
    if abs_dt > 0.0:
        hcu_update(cs, ci, cp, hs, hf, abs_dt, vs[V_W : V_W + 4], ok, vs[V_A], t - last_cmd_t)
    return ok


@_njit
def plant_advance(
    n: int,
    steps: int,
    current_ref: float,
    last_cmd_t: float,
    pedal: Arr,
    dt: float,
    watchdog: float,
    veh_every: int,
    abs_every: int,
    abs_period: float,
    acc: Arr,
    ms: Arr,
    mp: Arr,
    bs: Arr,
    bp: Arr,
    hs: Arr,
    hf: Flags,
    hp: Arr,
    hw: Arr,
    vs: Arr,
    vp: Arr,
    cs: Arr,
    ci: Ints,
    cp: Arr,
    wx: Arr,
    wp: Arr,
) -> None:
    """``n`` plant steps from step count ``steps`` (Plant.step and Plant.tick): the inner steps
    between two events in one ``plant_run`` each, the vehicle and the other cars (every
    ``veh_every`` steps) and the ESC logic (every ``abs_every``, period ``abs_period``) after
    the step they are due at. ``pedal``: the input-rod force of each of the ``n`` steps [N]
    (empty: none; more values are ignored). The arguments after ``pedal`` are the same at every
    call (Plant passes them as one tuple)."""
    done = 0
    vdt = dt * veh_every
    while done < n:
        s0 = steps + done
        m = min(n - done, veh_every - s0 % veh_every, abs_every - s0 % abs_every)
        f_in = pedal[done : done + m] if pedal.size > 0 else pedal
        veh_due = (s0 + m) % veh_every == 0
        abs_due = (s0 + m) % abs_every == 0
        plant_run(
            m,
            s0,
            dt,
            current_ref,
            last_cmd_t,
            watchdog,
            f_in,
            acc,
            ms,
            mp,
            bs,
            bp,
            hs,
            hf,
            hp,
            hw,
            vdt if veh_due else 0.0,
            vs,
            vp,
            abs_period if abs_due else 0.0,
            cs,
            ci,
            cp,
        )
        if veh_due:  # the other cars over the vehicle's last step
            world_step(wx, wp, vdt, (s0 + m - 1) * dt - vdt + dt)
        done += m


# --- sensors: state ss, parameters sp, the sample out so ------------------------------------
#: Sensor faults (plant.FAULTS codes the sample reacts to).
FAULT_PRESSURE_STUCK, FAULT_PRESSURE_DROPOUT, FAULT_PRESSURE_DRIFT, FAULT_ANGLE = 2, 3, 4, 5
SS_ANGLE_PREV, SS_SPEED_FILT, SS_P_HOLD, SS_P_DRIFT, SS_ANGLE_HOLD, SS_FAULT = range(6)
SS_N = 6
SP_ANGLE_STEP, SP_PERIOD, SP_P_NOISE, SP_P_RES, SP_I_NOISE, SP_I_RES, SP_TRAVEL_NOISE = range(7)
SP_DISC_RATIO, SP_DISC_STIFFNESS, SP_MAX_RELATIVE = range(7, 10)  # the reaction disc (pedal)
SP_WHEEL_NOISE, SP_ACCEL_NOISE = 10, 11  # the vehicle sample (vehicle_sense)
SP_P_OFFSET, SP_TRAVEL_OFFSET = 12, 13  # calibration offsets (added after the noise)
SP_N = 14
SO_ANGLE, SO_SPEED, SO_IQ, SO_ID, SO_ROD, SO_P, SO_DRIVE_STATE, SO_ABS, SO_BACKUP = range(9)
SO_PEDAL, SO_SEQ = 9, 10  # input-rod travel [m]; the sample's tick number
SO_N = 11
DRIVE_OK, DRIVE_WATCHDOG, DRIVE_FAULT = 0, 1, 2  # BoosterSample.drive_state
#: Normal draws per booster sample, in this order: MC pressure, i_q, i_d, rod travel, pedal
#: travel (drawn whether used or not: every channel's noise is the same whatever the others do).
SAMPLE_NOISE = 5


@_njit
def quantise(value: float, step: float) -> float:
    """``value`` rounded to a multiple of ``step`` (half to even, as Python's ``round``)."""
    return float(np.rint(value / step) * step) if step > 0.0 else value


@_njit
def input_rod_travel(bs: Arr, sp: Arr, input_force: float, output_force: float) -> float:
    """Input-rod travel: rod travel plus the reaction disc's deflection between the rods.

    The disc is incompressible rubber: its pressure is output_force / A_disc, so the input
    rod is pushed back with disc_area_ratio * output_force; the difference compresses it.
    """
    rel = (input_force - sp[SP_DISC_RATIO] * output_force) / sp[SP_DISC_STIFFNESS]
    lim = sp[SP_MAX_RELATIVE]
    rel = rel if rel < lim else lim
    rel = rel if rel > -lim else -lim
    if input_force <= 0.0:
        return 0.0
    travel = bs[B_Y] + rel
    return float(travel if travel > 0.0 else 0.0)


@_njit
def booster_sense(
    ss: Arr,
    sp: Arr,
    noise: Arr,
    i: int,
    t: float,
    last_cmd_t: float,
    watchdog: float,
    pedal: Arr,
    ms: Arr,
    bs: Arr,
    bp: Arr,
    hs: Arr,
    hp: Arr,
    cs: Arr,
    ci: Ints,
    so: Arr,
) -> None:
    """The booster's sensors now into ``so``, with the normal draws
    ``noise[i : i + SAMPLE_NOISE]``; the drive state at time ``t``; ``pedal``: empty (no
    driver) or ending with the input-rod force now [N]."""
    angle = quantise(bp[BP_N_RATIO] * bs[B_Y], sp[SP_ANGLE_STEP])
    fault = ss[SS_FAULT]
    if fault == FAULT_ANGLE:
        angle = ss[SS_ANGLE_HOLD]
    period = sp[SP_PERIOD]
    raw_speed = (angle - ss[SS_ANGLE_PREV]) / period
    ss[SS_ANGLE_PREV] = angle
    ss[SS_SPEED_FILT] += 0.5 * (raw_speed - ss[SS_SPEED_FILT])
    p = hs[H_PMC] + sp[SP_P_NOISE] * noise[i] + sp[SP_P_OFFSET]
    if fault == FAULT_PRESSURE_STUCK:
        p = ss[SS_P_HOLD]
    elif fault == FAULT_PRESSURE_DROPOUT:
        p = 0.0
    elif fault == FAULT_PRESSURE_DRIFT:
        ss[SS_P_DRIFT] += 20e5 * period
        p += ss[SS_P_DRIFT]
    so[SO_ANGLE] = angle
    so[SO_SPEED] = ss[SS_SPEED_FILT]
    so[SO_P] = min(max(quantise(p, sp[SP_P_RES]), -1e5), 250e5)
    i_noise, i_res = sp[SP_I_NOISE], sp[SP_I_RES]
    so[SO_IQ] = quantise(ms[M_IQ] + i_noise * noise[i + 1], i_res)
    so[SO_ID] = quantise(ms[M_ID] + i_noise * noise[i + 2], i_res)
    so[SO_ROD] = bs[B_Y] + sp[SP_TRAVEL_NOISE] * noise[i + 3] + sp[SP_TRAVEL_OFFSET]
    state = DRIVE_OK
    if ms[M_ENABLED] == 0.0:
        state = DRIVE_FAULT
    elif t - last_cmd_t > watchdog or cs[C_BACKUP] != 0.0:
        state = DRIVE_WATCHDOG  # or fed, but not qualified yet: its output stays off
    so[SO_DRIVE_STATE] = state
    active = False
    for w in range(4):
        if ci[CI_STATE + w] != NORMAL:
            active = True
    so[SO_ABS] = 1.0 if active else 0.0
    so[SO_BACKUP] = cs[C_BACKUP]
    travel = 0.0
    if pedal.size > 0:
        travel = input_rod_travel(bs, sp, pedal[pedal.size - 1], hs[H_PMC] * hp[HP_AREA])
        if travel > 0.0:
            travel += sp[SP_TRAVEL_NOISE] * noise[i + SAMPLE_NOISE - 1]
    so[SO_PEDAL] = travel


# The vehicle sample (vehicle_sense): wheel speeds, their speed, the accelerometer, standstill.
VO_W, VO_SPEED, VO_ACCEL, VO_STANDSTILL = 0, 4, 5, 6
VO_N = 7
VEHICLE_NOISE = 5  # normal draws per vehicle sample: 4 wheels, the accelerometer


@_njit
def vehicle_sense(vs: Arr, vp: Arr, sp: Arr, noise: Arr, i: int, vo: Arr) -> None:
    """The vehicle sample into ``vo`` with the draws ``noise[i : i + VEHICLE_NOISE]``: a
    turning wheel's speed with noise (clipped at 0), a stopped one's (<= 0.05 rad/s) as it is;
    the speed from their mean; the accelerometer (it feels the grade)."""
    total = 0.0
    standstill = True
    for k in range(4):
        w = vs[V_W + k]
        if w > 0.05:
            x = w + sp[SP_WHEEL_NOISE] * noise[i + k]
            x = x if x > 0.0 else 0.0
        else:
            x = 0.0 if 0.0 > w else w
        vo[VO_W + k] = x
        total += x
        standstill = standstill and x == 0.0
    vo[VO_SPEED] = total / 4.0 * vp[VP_RADIUS]
    vo[VO_ACCEL] = vs[V_A] + 9.80665 * math.sin(vs[V_GRADE]) + sp[SP_ACCEL_NOISE] * noise[i + 4]
    vo[VO_STANDSTILL] = 1.0 if standstill else 0.0


@_njit
def sample_delay(sq: Arr2, pushes: int, so: Arr) -> None:
    """The sensors' delay of ``n = sq.shape[0] - 2`` samples: ``so`` is the ``pushes``-th
    sample (from 0) into the ring of rows ``0..n``; the last row becomes the sample from ``n``
    pushes ago (the first sample until there is one)."""
    ring = sq.shape[0] - 1
    row = pushes % ring
    for k in range(SO_N):
        sq[row, k] = so[k]
    old = (pushes - ring + 1) % ring if pushes >= ring - 1 else 0
    for k in range(SO_N):
        sq[ring, k] = sq[old, k]


@_njit
def plant_tick(
    n: int,
    steps: int,
    current_ref: float,
    last_cmd_t: float,
    pedal: Arr,
    noise: Arr,
    i: int,
    ticks: int,
    dt: float,
    watchdog: float,
    veh_every: int,
    abs_every: int,
    abs_period: float,
    acc: Arr,
    ms: Arr,
    mp: Arr,
    bs: Arr,
    bp: Arr,
    hs: Arr,
    hf: Flags,
    hp: Arr,
    hw: Arr,
    vs: Arr,
    vp: Arr,
    cs: Arr,
    ci: Ints,
    cp: Arr,
    wx: Arr,
    wp: Arr,
    ss: Arr,
    sp: Arr,
    so: Arr,
    sq: Arr2,
) -> None:
    """One sensor period in one call (Plant.tick): ``plant_advance`` by ``n`` steps, then
    ``booster_sense`` at the period's end with the draws ``noise[i : i + SAMPLE_NOISE]``, the
    sample numbered ``ticks + 1``, through the delay (``sample_delay``: the sample delivered is
    the last row of ``sq``). ``pedal``: empty or the ``n`` steps' input-rod forces and the
    one at the period's end [N]."""
    plant_advance(
        n,
        steps,
        current_ref,
        last_cmd_t,
        pedal,
        dt,
        watchdog,
        veh_every,
        abs_every,
        abs_period,
        acc,
        ms,
        mp,
        bs,
        bp,
        hs,
        hf,
        hp,
        hw,
        vs,
        vp,
        cs,
        ci,
        cp,
        wx,
        wp,
    )
    sense_pedal = pedal[n:] if pedal.size > 0 else pedal
    booster_sense(
        ss,
        sp,
        noise,
        i,
        (steps + n) * dt,
        last_cmd_t,
        watchdog,
        sense_pedal,
        ms,
        bs,
        bp,
        hs,
        hp,
        cs,
        ci,
        so,
    )
    so[SO_SEQ] = ticks + 1
    sample_delay(sq, ticks, so)
