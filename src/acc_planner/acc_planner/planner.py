"""Full-speed-range ACC with stop and go (no ROS).

Control law: constant time gap (CTG) with a lead-acceleration feed-forward,
    d_des = d_0 + tau v
    a_follow = k_d (d - d_des) + k_v (v_lead - v) + k_a a_lead
    a_cruise = k_s (v_set - v)
    a_req = min(a_cruise, a_follow)          (a_follow only with a valid target)
chosen because it is string-stable for k_v tau > ... (the standard CTG result), needs only range
and range rate, and is what production ACCs use as their core. The target is tracked with an
alpha-beta filter that coasts through radar dropouts for ``track_coast_time``; a new track id
(a cut-in) re-initialises it.

Envelope (ISO 15622 / 22179 as widely quoted): deceleration no more than D(v) and jerk no more
than J(v), linear between 5 m/s (5 m/s^2, 5 m/s^3) and 20 m/s (3.5 m/s^2, 2.5 m/s^3). When the
kinematic deceleration needed to avoid the lead exceeds D(v), ACC raises a takeover request and
stays within its envelope; braking beyond it is the emergency source's job (see the README).

Stop and go: STOPPING when the lead is (nearly) stopped and close; HOLD at standstill with a
hold deceleration request (the inverse model turns it into a standstill-hold pressure); RESUME
when the lead has moved away by ``resume_gap`` and drives faster than ``resume_speed``.
Output: deceleration (>= 0) for the brake, and a wheel drive torque (>= 0) for the powertrain,
from the nominal vehicle's mass and road loads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ebooster_common.paramspec import ConfigError, param

CRUISE, FOLLOW, STOPPING, HOLD, RESUME = range(5)
G = 9.80665


@dataclass(frozen=True)
class AccParams:
    rate: float = param("Hz", "planner cycle rate", 5.0, 200.0)
    set_speed: float = param("m/s", "driver's set speed", 0.0, 42.0, read_only=False)
    time_gap: float = param("s", "selected time gap tau", 0.8, 2.5, read_only=False)
    time_gap_options: tuple[float, ...] = param("s", "selectable time gaps")
    standstill_distance: float = param("m", "gap d_0 at standstill", 2.0, 5.0)
    k_gap: float = param("1/s^2", "gap error gain k_d", 0.0, 2.0)
    k_speed: float = param("1/s", "relative speed gain k_v", 0.0, 5.0)
    k_lead_accel: float = param("-", "lead acceleration feed-forward k_a", 0.0, 1.0)
    k_cruise: float = param("1/s", "set-speed gain k_s", 0.0, 2.0)
    max_accel: float = param("m/s^2", "largest drive acceleration", 0.1, 4.0)
    decel_low_speed: float = param("m/s^2", "deceleration limit at <= 5 m/s", 0.5, 5.0)
    decel_high_speed: float = param("m/s^2", "deceleration limit at >= 20 m/s", 0.5, 3.5)
    jerk_low_speed: float = param("m/s^3", "jerk limit at <= 5 m/s", 0.5, 5.0)
    jerk_high_speed: float = param("m/s^3", "jerk limit at >= 20 m/s", 0.5, 2.5)
    hold_deceleration: float = param("m/s^2", "request while holding at standstill", 0.5, 5)
    standstill_speed: float = param("m/s", "speed counted as standstill", 0.01, 0.5)
    resume_gap: float = param("m", "lead must move this far beyond d_0 to resume", 0.1, 10)
    resume_speed: float = param("m/s", "lead speed that counts as driving away", 0.1, 5)
    track_alpha: float = param("-", "alpha-beta filter alpha", 0.01, 1)
    track_beta: float = param("-", "alpha-beta filter beta", 0.001, 1)
    track_coast_time: float = param("s", "coast a track through dropouts this long", 0, 3)
    max_range: float = param("m", "ignore targets beyond", 10, 300)
    mass: float = param("kg", "nominal mass for the drive torque", 500, 5000)
    wheel_radius: float = param("m", "nominal wheel radius", 0.2, 0.5)
    rolling_resistance: float = param("-", "nominal rolling resistance", 0, 0.05)
    drag_area: float = param("m^2", "nominal C_d A", 0.1, 3)
    air_density: float = param("kg/m^3", "air density", 0.9, 1.4)

    def validate(self) -> None:
        opts = self.time_gap_options
        if min(opts) < 0.8 or not any(1.5 <= t <= 2.2 for t in opts):
            raise ConfigError(
                "time_gap_options: smallest >= 0.8 s and one in 1.5-2.2 s (ISO 15622)"
            )
        if all(abs(self.time_gap - t) > 1e-9 for t in opts):
            raise ConfigError(f"time_gap {self.time_gap} is not one of {list(opts)}")


@dataclass(frozen=True)
class Ego:
    speed: float
    acceleration: float
    grade: float


@dataclass(frozen=True)
class Radar:
    valid: bool
    track_id: int
    range: float
    range_rate: float


@dataclass(frozen=True)
class AccOutput:
    deceleration: float
    drive_torque: float
    state: int
    desired_gap: float
    accel_request: float
    accel_command: float
    time_to_collision: float
    takeover_request: bool
    target_valid: bool
    target_range: float


def envelope(v: float, low: float, high: float) -> float:
    """Linear between 5 m/s (``low``) and 20 m/s (``high``)."""
    f = min(max((v - 5.0) / 15.0, 0.0), 1.0)
    return low + (high - low) * f


class AccPlanner:
    def __init__(self, p: AccParams) -> None:
        self.p = p
        self.state = CRUISE
        self._track_id = -1
        self._range = 0.0
        self._rate = 0.0
        self._last_seen = -math.inf
        self._lead_acc = 0.0
        self._a_cmd = 0.0

    def configure(self, p: AccParams) -> None:
        self.p = p

    def observe(self, now: float, r: Radar) -> None:
        """Feed one radar sample into the alpha-beta tracker."""
        p = self.p
        if not r.valid or not (math.isfinite(r.range) and math.isfinite(r.range_rate)):
            return
        if r.range > p.max_range:
            return
        dt = now - self._last_seen
        if r.track_id != self._track_id or dt > p.track_coast_time:
            self._track_id, self._range, self._rate, self._lead_acc = (
                r.track_id,
                r.range,
                r.range_rate,
                0.0,
            )
        else:
            pred = self._range + self._rate * dt
            res = r.range - pred
            self._range = pred + p.track_alpha * res
            rate_new = self._rate + p.track_beta * res / max(dt, 1e-3)
            rate_new += 0.5 * (r.range_rate - rate_new)
            self._rate = rate_new
        self._last_seen = now

    def step(self, now: float, dt: float, ego: Ego) -> AccOutput:
        p = self.p
        v = max(ego.speed, 0.0)
        has_target = now - self._last_seen <= p.track_coast_time
        rng = self._range + self._rate * (now - self._last_seen) if has_target else math.inf
        v_lead = v + self._rate if has_target else math.inf
        d_des = p.standstill_distance + p.time_gap * v
        a_cruise = p.k_cruise * (p.set_speed - v)
        a_req = a_cruise
        ttc = math.inf
        takeover = False
        if has_target:
            a_follow = p.k_gap * (rng - d_des) + p.k_speed * self._rate
            a_req = min(a_cruise, a_follow)
            closing = -self._rate
            if closing > 0.0:
                ttc = rng / closing
                room = max(rng - p.standstill_distance, 0.1)
                needed = closing * closing / (2.0 * room)
                takeover = needed > envelope(v, p.decel_low_speed, p.decel_high_speed)
        # Stop and go.
        stopped = v < p.standstill_speed
        lead_stopped = has_target and v_lead < p.resume_speed
        if self.state == HOLD:
            moved = (not has_target) or (
                rng > p.standstill_distance + p.resume_gap and v_lead > p.resume_speed
            )
            if moved:
                self.state = RESUME
            else:
                a_req = -p.hold_deceleration
        elif stopped and (lead_stopped or (has_target and rng < d_des)):
            self.state = HOLD
            a_req = -p.hold_deceleration
        elif has_target and lead_stopped and rng < d_des + 15.0:
            self.state = STOPPING
            # Kinematic stop at d_0 when the CTG law would brake too late.
            room = max(rng - p.standstill_distance, 0.05)
            a_req = min(a_req, -(v * v) / (2.0 * room))
        elif self.state == RESUME and v < 2.0:
            pass
        else:
            self.state = FOLLOW if has_target and a_req < a_cruise else CRUISE
        # Envelope: acceleration, deceleration and jerk limits.
        d_max = envelope(v, p.decel_low_speed, p.decel_high_speed)
        j_max = envelope(v, p.jerk_low_speed, p.jerk_high_speed)
        a_lim = min(max(a_req, -d_max), p.max_accel)
        if self.state == HOLD:
            a_lim = -p.hold_deceleration
        step = j_max * dt
        self._a_cmd = min(max(a_lim, self._a_cmd - step), self._a_cmd + step)
        a = self._a_cmd
        decel = max(0.0, -a)
        torque = 0.0
        if a > 0.0:
            res = (
                p.rolling_resistance * G * math.cos(ego.grade) + G * math.sin(ego.grade)
            ) * p.mass
            res += 0.5 * p.air_density * p.drag_area * v * v
            torque = max(0.0, (p.mass * a + res) * p.wheel_radius)
        return AccOutput(
            decel,
            torque,
            self.state,
            d_des,
            a_req,
            a,
            ttc,
            takeover,
            has_target,
            rng if has_target else 0.0,
        )
