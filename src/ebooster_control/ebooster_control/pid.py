"""PI and incremental PID building blocks with named anti-windup (no ROS), compiled with numba.

Semantics (after control_toolbox): the output is clamped; ``dt == 0`` returns the last output;
``dt < 0`` raises; a non-finite input raises ``ValueError`` (the caller reports it, nothing is
absorbed silently).

Each controller keeps its gains, limits and state in one float array (layout ``PI_*`` /
``PID_*``), which the step functions (``pi_step``, ``pid_step``) work on; the classes are their
Python face, and the compiled pressure controller (cascade_kernel.py) embeds the same arrays
in its own state and calls the same functions.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ebooster_common.arrays import FlagSlot, FloatSlot, njit
from ebooster_common.paramspec import ConfigError

Arr = NDArray[np.float64]

PI_KP, PI_KI, PI_LO, PI_HI, PI_TRACKING, PI_INTEGRAL, PI_OUTPUT, PI_SATURATED = range(8)
PI_N = 8
PID_KP, PID_TI, PID_TD, PID_LO, PID_HI, PID_OUTPUT, PID_E1, PID_E2 = range(8)
PID_N = 8


def check_settings(what: str, gains: dict[str, float], lo: float, hi: float) -> None:
    """Raise ConfigError unless every gain is finite and the output range is ordered (an
    infinite limit leaves that side open)."""
    for name, v in gains.items():
        if not math.isfinite(v):
            raise ConfigError(f"{what}: {name} = {v} is not finite")
    if not lo <= hi:  # NaN included
        raise ConfigError(f"{what}: output limits need lo <= hi, got lo = {lo}, hi = {hi}")


@njit
def check_finite(dt: float, a: float, b: float, c: float) -> None:
    if dt < 0.0:
        raise ValueError("dt must be >= 0")
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        raise ValueError("non-finite controller input")


@njit
def pi_step(pi: Arr, dt: float, error: float, gain_scale: float, ff: float) -> float:
    """PiController.step on its array ``pi``."""
    check_finite(dt, error, gain_scale, ff)
    if dt == 0.0:
        return float(pi[PI_OUTPUT])
    u = ff + gain_scale * pi[PI_KP] * error + pi[PI_INTEGRAL]
    u_sat = u
    if pi[PI_LO] > u_sat:
        u_sat = pi[PI_LO]
    if pi[PI_HI] < u_sat:
        u_sat = pi[PI_HI]
    tt = pi[PI_TRACKING]
    if dt > tt:
        tt = dt
    pi[PI_INTEGRAL] += dt * (gain_scale * pi[PI_KI] * error + (u_sat - u) / tt)
    pi[PI_SATURATED] = 1.0 if u_sat != u else 0.0
    pi[PI_OUTPUT] = u_sat
    return float(u_sat)


@njit
def pi_reset(pi: Arr, integral: float) -> None:
    pi[PI_INTEGRAL] = integral
    pi[PI_OUTPUT] = 0.0
    pi[PI_SATURATED] = 0.0


@njit
def clamp_output(pid: Arr, u: float) -> float:
    """The PID's output set to ``u`` clamped to [lo, hi]; returns it."""
    if pid[PID_LO] > u:
        u = pid[PID_LO]
    if pid[PID_HI] < u:
        u = pid[PID_HI]
    pid[PID_OUTPUT] = u
    return float(u)


@njit
def pid_step(
    pid: Arr, dt: float, error: float, gain_scale: float, hold: bool, hold_error: float
) -> float:
    """IncrementalPid.step on its array ``pid``."""
    check_finite(dt, error, gain_scale, hold_error)
    if dt == 0.0:
        return float(pid[PID_OUTPUT])
    if hold:
        pid[PID_E2] = pid[PID_E1]
        pid[PID_E1] = error
        du = pid[PID_KP] * gain_scale * dt / pid[PID_TI] * hold_error
        return clamp_output(pid, pid[PID_OUTPUT] + du)
    kp = pid[PID_KP] * gain_scale
    e1, e2 = pid[PID_E1], pid[PID_E2]
    du = kp * (error - e1) + kp * dt / pid[PID_TI] * error
    du += kp * pid[PID_TD] / dt * (error - 2.0 * e1 + e2)
    out = clamp_output(pid, pid[PID_OUTPUT] + du)
    pid[PID_E2] = e1
    pid[PID_E1] = error
    return out


@njit
def pid_reset(pid: Arr, output: float) -> None:
    pid[PID_OUTPUT] = output
    pid[PID_E1] = 0.0
    pid[PID_E2] = 0.0


class PiController:
    """u = kp e + ki integral(e), clamped to [lo, hi].

    Anti-windup by back-calculation: the integrator is driven by ``(u_sat - u) / tracking_time``
    besides ``ki e``, so it unwinds with the tracking time constant whenever the output clips;
    ``tracking_time <= dt`` makes it exact clamping. ``array``: keep the state in this
    (``PI_N``) array, e.g. a slice of a compiled controller's state. Refused (ConfigError):
    ``lo > hi``, a negative tracking time, a non-finite gain.
    """

    kp = FloatSlot("a", PI_KP, "proportional gain")
    ki = FloatSlot("a", PI_KI, "integral gain")
    lo = FloatSlot("a", PI_LO, "lower output limit")
    hi = FloatSlot("a", PI_HI, "upper output limit")
    tracking_time = FloatSlot("a", PI_TRACKING, "anti-windup tracking time")
    integral = FloatSlot("a", PI_INTEGRAL, "integrator state")
    output = FloatSlot("a", PI_OUTPUT, "last output")
    saturated = FlagSlot("a", PI_SATURATED, "the last output was clamped")

    def __init__(
        self,
        kp: float,
        ki: float,
        lo: float,
        hi: float,
        tracking_time: float,
        integral: float = 0.0,
        array: Arr | None = None,
    ) -> None:
        check_settings(
            "PiController", {"kp": kp, "ki": ki, "tracking_time": tracking_time}, lo, hi
        )
        if tracking_time < 0.0:
            raise ConfigError(f"PiController: tracking_time = {tracking_time} must be >= 0")
        self.a = np.zeros(PI_N) if array is None else array
        self.a[:] = (kp, ki, lo, hi, tracking_time, integral, 0.0, 0.0)

    def step(self, dt: float, error: float, gain_scale: float = 1.0, ff: float = 0.0) -> float:
        return pi_step(self.a, dt, error, gain_scale, ff)

    def reset(self, integral: float = 0.0) -> None:
        pi_reset(self.a, integral)


class IncrementalPid:
    """The paper's eq. (1) in velocity form, with the output clamped to [lo, hi].

    du(n) = kp [e(n) - e(n-1)] + kp T/Ti e(n) + kp Td/T [e(n) - 2 e(n-1) + e(n-2)]
    u(n) = clamp(u(n-1) + du(n))
    Summing the increments gives eq. (1); clamping the sum is the velocity form's natural
    anti-windup (there is no separate integrator to wind up). ``step``'s ``hold`` freezes the
    P and D terms (conditional integration; e is tracked, so there is no kick on release) and
    integrates ``hold_error`` instead of e (0: the output is frozen). ``array``: keep the
    state in this (``PID_N``) array. Refused (ConfigError): ``lo > hi``, ``ti <= 0`` (T/Ti),
    ``td < 0``, a non-finite gain.
    """

    kp = FloatSlot("a", PID_KP, "proportional gain")
    ti = FloatSlot("a", PID_TI, "integral time T_i [s]")
    td = FloatSlot("a", PID_TD, "derivative time T_d [s]")
    lo = FloatSlot("a", PID_LO, "lower output limit")
    hi = FloatSlot("a", PID_HI, "upper output limit")
    output = FloatSlot("a", PID_OUTPUT, "last output u(n)")
    e1 = FloatSlot("a", PID_E1, "error e(n-1)")
    e2 = FloatSlot("a", PID_E2, "error e(n-2)")

    def __init__(
        self,
        kp: float,
        ti: float,
        td: float,
        lo: float,
        hi: float,
        output: float = 0.0,
        array: Arr | None = None,
    ) -> None:
        check_settings("IncrementalPid", {"kp": kp, "ti": ti, "td": td}, lo, hi)
        if not ti > 0.0:
            raise ConfigError(f"IncrementalPid: ti = {ti} [s] must be > 0 (the I term is T/Ti)")
        if td < 0.0:
            raise ConfigError(f"IncrementalPid: td = {td} [s] must be >= 0")
        self.a = np.zeros(PID_N) if array is None else array
        self.a[:] = (kp, ti, td, lo, hi, output, 0.0, 0.0)

    def step(
        self,
        dt: float,
        error: float,
        gain_scale: float = 1.0,
        hold: bool = False,
        hold_error: float = 0.0,
    ) -> float:
        return pid_step(self.a, dt, error, gain_scale, hold, hold_error)

    def reset(self, output: float = 0.0) -> None:
        pid_reset(self.a, output)


@njit
def rate_limit(current: float, target: float, up: float, down: float, dt: float) -> float:
    """Move ``current`` towards ``target`` at most ``up``/``down`` per second."""
    if target > current:
        c = current + up * dt
        return float(c if c < target else target)
    c = current - down * dt
    return float(c if c > target else target)


@njit
def profile_step(
    y: float,
    v: float,
    goal: float,
    v_max: float,
    a_max: float,
    dt: float,
    a_up: float | None = None,
) -> tuple[float, float]:
    """One step of a speed- and acceleration-limited trajectory towards ``goal``.

    The speed asked for is the largest that still stops at the goal with ``a_max``
    (``sqrt(2 a_max |e|)``), at most ``v_max`` and at most ``|e| / dt`` (lands exactly); the speed
    then changes by at most ``a_max dt``, or, speeding up in the positive direction, by at most
    ``a_up dt`` (``a_up`` None: ``a_max``). Returns the new (position, speed). Units are the
    caller's (e.g. m, m/s, m/s^2, s)."""
    a_hi = a_max if a_up is None else a_up
    check_finite(dt, y, v, goal)
    check_finite(dt, v_max, a_max, a_hi)
    if dt == 0.0:
        return y, v
    e = goal - y
    s = v_max
    c = math.sqrt(2.0 * a_max * abs(e))
    if c < s:
        s = c
    c = abs(e) / dt
    if c < s:
        s = c
    v_des = math.copysign(s, e)
    lo = v - a_max * dt
    v_new = lo if lo > v_des else v_des
    hi = v + (a_hi if v >= 0.0 else a_max) * dt
    if hi < v_new:
        v_new = hi
    y_new = y + v_new * dt
    if (goal - y_new) * e < 0.0:  # would cross the goal: land on it
        return goal, (goal - y) / dt
    return y_new, v_new
