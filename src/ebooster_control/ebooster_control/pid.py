"""PI and incremental PID building blocks with named anti-windup (no ROS).

Semantics (after control_toolbox): the output is clamped; ``dt == 0`` returns the last output;
``dt < 0`` raises; a non-finite input raises ``ValueError`` (the caller reports it, nothing is
absorbed silently).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def _check(dt: float, *values: float) -> None:
    if dt < 0.0:
        raise ValueError(f"dt must be >= 0, got {dt}")
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"non-finite controller input {v}")


@dataclass
class PiController:
    """u = kp e + ki integral(e), clamped to [lo, hi].

    Anti-windup by back-calculation: the integrator is driven by ``(u_sat - u) / tracking_time``
    besides ``ki e``, so it unwinds with the tracking time constant whenever the output clips;
    ``tracking_time <= dt`` makes it exact clamping.
    """

    kp: float
    ki: float
    lo: float
    hi: float
    tracking_time: float
    integral: float = 0.0
    output: float = 0.0
    saturated: bool = False

    def step(self, dt: float, error: float, gain_scale: float = 1.0, ff: float = 0.0) -> float:
        _check(dt, error, gain_scale, ff)
        if dt == 0.0:
            return self.output
        u = ff + gain_scale * self.kp * error + self.integral
        u_sat = min(max(u, self.lo), self.hi)
        tt = max(self.tracking_time, dt)
        self.integral += dt * (gain_scale * self.ki * error + (u_sat - u) / tt)
        self.saturated = u_sat != u
        self.output = u_sat
        return u_sat

    def reset(self, integral: float = 0.0) -> None:
        self.integral = integral
        self.output = 0.0
        self.saturated = False


@dataclass
class IncrementalPid:
    """The paper's eq. (1) in velocity form, with the output clamped to [lo, hi].

    du(n) = kp [e(n) - e(n-1)] + kp T/Ti e(n) + kp Td/T [e(n) - 2 e(n-1) + e(n-2)]
    u(n) = clamp(u(n-1) + du(n))
    Summing the increments gives eq. (1); clamping the sum is the velocity form's natural
    anti-windup (there is no separate integrator to wind up).
    """

    kp: float
    ti: float
    td: float
    lo: float
    hi: float
    output: float = 0.0
    e1: float = 0.0
    e2: float = 0.0

    def step(
        self,
        dt: float,
        error: float,
        gain_scale: float = 1.0,
        hold: bool = False,
        hold_error: float = 0.0,
    ) -> float:
        """One sample; ``hold`` freezes the P and D terms (conditional integration; e is
        tracked, so there is no kick on release) and integrates ``hold_error`` instead of e
        (0: the output is frozen)."""
        _check(dt, error, gain_scale, hold_error)
        if dt == 0.0:
            return self.output
        if hold:
            self.e2, self.e1 = self.e1, error
            du = self.kp * gain_scale * dt / self.ti * hold_error
            self.output = min(max(self.output + du, self.lo), self.hi)
            return self.output
        kp = self.kp * gain_scale
        du = kp * (error - self.e1) + kp * dt / self.ti * error
        du += kp * self.td / dt * (error - 2.0 * self.e1 + self.e2)
        self.output = min(max(self.output + du, self.lo), self.hi)
        self.e2, self.e1 = self.e1, error
        return self.output

    def reset(self, output: float = 0.0) -> None:
        self.output = output
        self.e1 = self.e2 = 0.0


def rate_limit(current: float, target: float, up: float, down: float, dt: float) -> float:
    """Move ``current`` towards ``target`` at most ``up``/``down`` per second."""
    if target > current:
        return min(target, current + up * dt)
    return max(target, current - down * dt)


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
    _check(dt, y, v, goal, v_max, a_max, a_hi)
    if dt == 0.0:
        return y, v
    e = goal - y
    v_des = math.copysign(min(v_max, math.sqrt(2.0 * a_max * abs(e)), abs(e) / dt), e)
    v_new = min(max(v_des, v - a_max * dt), v + (a_hi if v >= 0.0 else a_max) * dt)
    y_new = y + v_new * dt
    if (goal - y_new) * e < 0.0:  # would cross the goal: land on it
        return goal, (goal - y) / dt
    return y_new, v_new
