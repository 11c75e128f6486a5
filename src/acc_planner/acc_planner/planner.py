"""Full-speed-range ACC with stop and go (no ROS).

Control law: constant time gap (CTG) with a lead-acceleration feed-forward,
    d_des    = d_0 + tau v
    a_follow = clip(k_d (d - d_des), -b_gap, a_gap) + k_v (v_lead - v) + k_a a_lead
    a_follow = max(a_follow, -c_app (v - v_lead)^2 / (2 (d - d_des)))   (gap too large, closing)
    a_safe   = -a_need(v, d, v_lead - v, a_lead, margin = d_0)          (when a_need > a_min)
    a_cruise = k_s (v_set - v)
    a_req    = min(a_cruise, a_follow, a_safe)          (a_follow, a_safe only with a target)
with d the filtered radar range, v_lead - v its range rate and a_lead the lead's acceleration
(estimated from the range-rate derivative plus the ego's kinematic acceleration, low-passed).
The gap term is capped at ``a_gap`` when the gap is too large (a lead that drove away is
closed up on at most a_gap / k_v faster than the lead, not by overspeeding it by metres per
second) and at -``b_gap`` when it is too small (a car cutting in at a short gap is dropped back
from gently, at about b_gap / k_v, instead of braking at the envelope for a gap error that is
no danger). Approaching a slower lead from far, the range-rate term alone would brake at the
envelope 150 m away; the approach bound lets it brake only ``approach_factor`` times the
constant deceleration that reaches d_des at the lead's speed (re-evaluated each cycle, this
converges onto d_des with c_app < 2). Safety does not rest on these shaped terms: a_safe is the
kinematic deceleration (``required_deceleration``) that keeps d_0 to the lead, closing at
constant speed or braking to a stop, and once it exceeds ``safe_decel_min`` a_req never brakes
less than that.

Why CTG: it needs only range and range rate, it is what production ACCs are built on, and a
time-gap policy (tau > 0) can be made string stable without talking to the lead, which a
constant-spacing policy cannot (Rajamani, Vehicle Dynamics and Control, 2nd ed., ch. 5). With a
constant-speed lead the gap error e = d - d_des obeys e'' + (k_v + k_d tau) e' + k_d e = 0; the
gains in ``config/acc_planner.yaml`` put its poles at -0.25 and -0.91 1/s at tau = 1.8 s (both
real: the gap does not overshoot). An MPC was not chosen: the envelope here is two saturations
and a rate limit, which the clipped CTG law meets exactly, at a fraction of the cost.

Stop point: the CTG law reaches d_0 only asymptotically (its slow pole leaves the car creeping
at decimetres per second for many seconds behind a stopped car), and its range-rate term
brakes far harder than needed for a stopped car seen from afar. With a stopped lead (slower
than ``resume_speed``) the planner uses a stop-point law on the remaining distance s = d - d_0:
    v_ref(s) = sqrt(2 a_stop s),     a = a_fb - v^2 / (2 max(s, s_min))
    a_fb = k_stop (min(v_ref, v_app) - v)   below the approach speed v_app
    a_fb = min(0, k_stop (v_ref - v))       at or above it
the second term is the constant deceleration that ends exactly at s = 0, the first one pulls
the speed onto the comfort profile: above v_app it only brakes (the car never speeds up
towards a stopped car at more than walking-to-cycling pace), below it the car rolls up to the
stop point at up to v_app instead of crawling. It reaches standstill in finite time at d_0.

States (AccStatus STATE_*): CRUISE (no target, or the target is faster than the set speed),
FOLLOW (CTG), STOPPING (stopped lead, stop-point law), HOLD (at standstill: a hold request the
inverse model turns into a standstill pressure that also holds on a grade), RESUME (after the
lead drove away by ``resume_gap`` beyond d_0 faster than ``resume_speed``; ends above
``resume_exit_speed``). A target lost while holding keeps the car held: driving off towards a
target the radar cannot see is the one thing a stop-and-go ACC must not do.

Lost lead: the tracker coasts a target through dropouts (``coast_time``); a target that is still
lost after that is gone for the planner (CRUISE), but a lead it was following may well still be
there (out of the radar's field of view on a curve, a persistent dropout). For
``lost_hold_time`` after such a loss the planner does not accelerate (it holds its speed, and
still slows down to a lower set speed); then it resumes set-speed control. It does not brake
for the lost target either: the coasted track is acted on only while it is coasted.

Envelope (ISO 15622 / ISO 22179 as widely quoted): deceleration no more than D(v) and jerk no
more than J(v), linear between 5 m/s (5 m/s^2, 5 m/s^3) and 20 m/s (3.5 m/s^2, 2.5 m/s^3). The
command is clipped instantaneously to D(v), which is stricter than the standard's 2 s average.
When the deceleration needed to avoid the lead (constant closing speed, or the lead braking to a
stop at its estimated deceleration) exceeds D(v), ACC raises a takeover request (kept for
``takeover_hold_time`` after the condition ends) and stays within its envelope: braking beyond
it is the emergency source's job (``acc_planner.emergency``), never ACC's.

Output: deceleration (>= 0) for the brake, and a wheel drive torque (>= 0) for the powertrain,
from the nominal vehicle's mass and road loads. ``step(now, dt, ego)`` with dt == 0 returns the
last output; dt < 0 raises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from acc_planner.tracker import Target, TargetTracker, TrackerParams
from ebooster_common.paramspec import ConfigError, param

CRUISE, FOLLOW, STOPPING, HOLD, RESUME = range(5)
STATE_NAMES = ("cruise", "follow", "stopping", "hold", "resume")
G = 9.80665


@dataclass(frozen=True)
class AccParams:
    tracker: TrackerParams
    rate: float = param("Hz", "planner cycle rate", 5.0, 200.0)
    set_speed: float = param("m/s", "driver's set speed (0..150 km/h)", 0.0, 41.67, False)
    time_gap: float = param("s", "selected time gap tau", 0.8, 2.5, read_only=False)
    time_gap_options: tuple[float, ...] = param("s", "selectable time gaps (ISO 15622)")
    standstill_distance: float = param("m", "gap d_0 at standstill", 2.0, 5.0)
    k_gap: float = param("1/s^2", "gap error gain k_d", 0.0, 2.0)
    k_speed: float = param("1/s", "relative speed gain k_v", 0.0, 5.0)
    k_lead_accel: float = param("-", "lead acceleration feed-forward k_a", 0.0, 1.0)
    lead_accel_time_constant: float = param("s", "low-pass of the lead accel estimate", 0.05, 5)
    k_cruise: float = param("1/s", "set-speed gain k_s", 0.0, 2.0)
    max_accel: float = param("m/s^2", "largest drive acceleration", 0.1, 4.0)
    decel_low_speed: float = param("m/s^2", "deceleration limit at <= 5 m/s", 0.5, 5.0)
    decel_high_speed: float = param("m/s^2", "deceleration limit at >= 20 m/s", 0.5, 3.5)
    jerk_low_speed: float = param("m/s^3", "jerk limit at <= 5 m/s", 0.5, 5.0)
    jerk_high_speed: float = param("m/s^3", "jerk limit at >= 20 m/s", 0.5, 2.5)
    stop_decel: float = param("m/s^2", "comfort deceleration a_stop of the stop profile", 0.3, 3)
    k_stop: float = param("1/s", "speed gain k_stop of the stop-point law", 0.1, 5.0)
    approach_speed: float = param("m/s", "stop-point law: roll up at most this fast", 0.5, 5.0)
    stop_jerk: float = param("m/s^3", "comfort stop: deceleration <= sqrt(2 j v)", 0.5, 5.0)
    gap_accel_max: float = param("m/s^2", "cap a_gap of the gap term (gap too large)", 0.1, 3)
    gap_decel_max: float = param("m/s^2", "cap b_gap of the gap term (gap too small)", 0.1, 5)
    approach_factor: float = param("-", "c_app: braking vs kinematic need, far approach", 1, 2)
    safe_decel_min: float = param("m/s^2", "a_safe binds above this kinematic need", 0.0, 5.0)
    hold_deceleration: float = param("m/s^2", "request while holding at standstill", 0.5, 5)
    standstill_speed: float = param("m/s", "speed counted as standstill", 0.01, 0.5)
    resume_gap: float = param("m", "lead must move this far beyond d_0 to resume", 0.1, 10)
    resume_speed: float = param("m/s", "lead speed that counts as driving away", 0.1, 5)
    resume_exit_speed: float = param("m/s", "RESUME ends above this ego speed", 0.5, 10)
    takeover_margin: float = param("m", "gap left when ACC brakes at its limit", 0.0, 10.0)
    takeover_hold_time: float = param("s", "keep a takeover request this long", 0.0, 10.0)
    lost_hold_time: float = param("s", "no acceleration this long after losing the lead", 0, 10)
    mass: float = param("kg", "nominal mass for the drive torque", 500, 5000)
    wheel_radius: float = param("m", "nominal wheel radius", 0.2, 0.5)
    rolling_resistance: float = param("-", "nominal rolling resistance", 0, 0.05)
    drag_area: float = param("m^2", "nominal C_d A", 0.1, 3)
    air_density: float = param("kg/m^3", "air density", 0.9, 1.4)

    def validate(self) -> None:
        opts = self.time_gap_options
        if not opts or min(opts) < 0.8 or not any(1.5 <= t <= 2.2 for t in opts):
            raise ConfigError(
                "time_gap_options: smallest >= 0.8 s and one in 1.5-2.2 s (ISO 15622)"
            )
        if all(abs(self.time_gap - t) > 1e-9 for t in opts):
            raise ConfigError(f"time_gap {self.time_gap} is not one of {list(opts)}")
        if self.resume_exit_speed <= self.standstill_speed:
            raise ConfigError("resume_exit_speed must exceed standstill_speed")


@dataclass(frozen=True)
class Ego:
    speed: float  # [m/s]
    acceleration: float  # accelerometer [m/s^2, + forward], includes g sin(grade)
    grade: float  # [rad, + uphill]


@dataclass(frozen=True)
class Radar:
    valid: bool
    track_id: int
    range: float  # [m]
    range_rate: float  # [m/s], > 0 opening


@dataclass(frozen=True)
class AccOutput:
    deceleration: float  # [m/s^2] >= 0, to /ebooster/decel_cmd
    drive_torque: float  # [N m] >= 0 at the wheels, to /vehicle/drive_cmd
    state: int  # CRUISE..RESUME
    desired_gap: float  # d_0 + tau v [m]
    accel_request: float  # control law before the envelope [m/s^2]
    accel_command: float  # after the envelope [m/s^2]
    time_to_collision: float  # [s], inf when the gap does not close
    takeover_request: bool
    target_valid: bool
    target_range: float  # [m], 0 without a target
    required_decel: float  # deceleration needed to avoid the lead [m/s^2]
    envelope_decel: float  # D(v) [m/s^2]
    lead_accel: float  # estimated lead acceleration [m/s^2]


def envelope(v: float, low: float, high: float) -> float:
    """Linear between 5 m/s (``low``) and 20 m/s (``high``), held outside."""
    f = min(max((v - 5.0) / 15.0, 0.0), 1.0)
    return low + (high - low) * f


def required_deceleration(
    v: float, rng: float, range_rate: float, lead_accel: float, margin: float
) -> float:
    """Deceleration [m/s^2] the ego needs to stay ``margin`` behind the lead.

    The larger of: constant lead speed (closing^2 / 2 s) and the lead braking to a stop at
    ``lead_accel`` < 0 (v^2 / 2 (s + lead's stopping distance)), s = rng - margin.
    """
    s = max(rng - margin, 0.1)
    closing = -range_rate
    need = closing * closing / (2.0 * s) if closing > 0.0 else 0.0
    v_lead = max(v + range_rate, 0.0)
    if lead_accel < -0.3 and v > 0.0:
        x_lead = v_lead * v_lead / (2.0 * -lead_accel)
        need = max(need, v * v / (2.0 * (s + x_lead)) if v > v_lead else 0.0)
    return need


class AccPlanner:
    def __init__(self, p: AccParams) -> None:
        self.p = p
        self.tracker = TargetTracker(p.tracker)
        self.state = CRUISE
        self._a_cmd = 0.0
        self._lead_acc = 0.0
        self._prev_rate = math.nan
        self._prev_id = -1
        self._takeover_until = -math.inf
        self._following = False  # the last step acted on a target (FOLLOW, STOPPING, RESUME)
        self._no_accel_until = -math.inf
        self._last: AccOutput | None = None

    def configure(self, p: AccParams) -> None:
        self.p = p
        self.tracker.configure(p.tracker)

    def observe(self, now: float, r: Radar) -> None:
        """Feed one radar sample into the target tracker."""
        self.tracker.observe(now, r.valid, r.track_id, r.range, r.range_rate)

    def _lead_accel(self, dt: float, ego: Ego, tgt: Target | None) -> float:
        if tgt is None or tgt.track_id != self._prev_id or not math.isfinite(self._prev_rate):
            self._lead_acc = 0.0
        else:
            a_ego = ego.acceleration - G * math.sin(ego.grade)
            a_lead = a_ego + (tgt.range_rate - self._prev_rate) / dt
            k = min(1.0, dt / self.p.lead_accel_time_constant)
            self._lead_acc += k * (a_lead - self._lead_acc)
        self._prev_rate = tgt.range_rate if tgt else math.nan
        self._prev_id = tgt.track_id if tgt else -1
        return self._lead_acc

    def step(self, now: float, dt: float, ego: Ego) -> AccOutput:
        if dt < 0.0 or not math.isfinite(dt):
            raise ValueError(f"dt = {dt!r} must be finite and >= 0")
        if dt == 0.0 and self._last is not None:
            return self._last
        dt = max(dt, 1e-6)
        p = self.p
        v = max(ego.speed, 0.0) if math.isfinite(ego.speed) else 0.0
        tgt = self.tracker.target(now)
        if tgt is None and self._following:
            self._no_accel_until = now + p.lost_hold_time
        a_lead = self._lead_accel(dt, ego, tgt)
        d0 = p.standstill_distance
        d_des = d0 + p.time_gap * v
        a_cruise = p.k_cruise * (p.set_speed - v)
        a_follow = a_stop = math.inf
        ttc = math.inf
        need = 0.0
        rng = tgt.range if tgt else math.inf
        v_lead = max(v + tgt.range_rate, 0.0) if tgt else math.inf
        if tgt is not None:
            a_follow = (
                min(max(p.k_gap * (rng - d_des), -p.gap_decel_max), p.gap_accel_max)
                + p.k_speed * tgt.range_rate
                + p.k_lead_accel * a_lead
            )
            room = rng - d_des
            if room > 0.0 and tgt.range_rate < 0.0:
                a_app = tgt.range_rate * tgt.range_rate / (2.0 * room)
                a_follow = max(a_follow, -p.approach_factor * a_app)
            s = rng - d0
            v_ref = math.sqrt(2.0 * p.stop_decel * max(s, 0.0))
            if v < p.approach_speed:
                fb = p.k_stop * (min(v_ref, p.approach_speed) - v)
            else:
                fb = min(0.0, p.k_stop * (v_ref - v))
            a_stop = max(fb - v * v / (2.0 * max(s, 0.05)), -math.sqrt(2.0 * p.stop_jerk * v))
            if tgt.range_rate < 0.0:
                ttc = rng / -tgt.range_rate
            need = required_deceleration(v, rng, tgt.range_rate, a_lead, p.takeover_margin)
        lead_stopped = tgt is not None and v_lead < p.resume_speed
        lead_away = tgt is not None and rng > d0 + p.resume_gap and v_lead > p.resume_speed
        stopped = v < p.standstill_speed
        st = self.state
        if st == HOLD:
            if lead_away:
                st = RESUME
        elif stopped and (lead_stopped or (tgt is not None and rng < d_des)):
            st = HOLD
        elif lead_stopped:
            st = STOPPING
        elif st == RESUME and v < p.resume_exit_speed and tgt is not None:
            pass
        else:
            st = FOLLOW if tgt is not None and a_follow < a_cruise else CRUISE
        self.state = st
        if st == HOLD:
            # Still rolling: the comfort stop's bound until the car stands (then the hold).
            a_req = -p.hold_deceleration
            if v > 0.0:
                a_req = max(a_req, -math.sqrt(2.0 * p.stop_jerk * v))
        elif st == STOPPING:
            a_req = min(a_cruise, a_stop)
        elif tgt is not None:
            need_d0 = required_deceleration(v, rng, tgt.range_rate, a_lead, d0)
            a_safe = -need_d0 if need_d0 > p.safe_decel_min else math.inf
            a_req = min(a_cruise, a_follow, a_safe)
        elif now < self._no_accel_until:
            a_req = min(a_cruise, 0.0)  # the lost lead may still be there: hold the speed
        else:
            a_req = a_cruise
        self._following = tgt is not None and st in (FOLLOW, STOPPING, RESUME)
        # Envelope: acceleration, deceleration and jerk limits.
        d_max = envelope(v, p.decel_low_speed, p.decel_high_speed)
        j_max = envelope(v, p.jerk_low_speed, p.jerk_high_speed)
        a_lim = min(max(a_req, -d_max), p.max_accel)
        step = j_max * dt
        self._a_cmd = min(max(a_lim, self._a_cmd - step), self._a_cmd + step)
        a = self._a_cmd
        if need > d_max and st != HOLD:
            self._takeover_until = now + p.takeover_hold_time
        takeover = now <= self._takeover_until and st != HOLD
        decel = max(0.0, -a)
        torque = 0.0
        if a > 0.0 and st != HOLD:
            res = (
                p.rolling_resistance * G * math.cos(ego.grade) + G * math.sin(ego.grade)
            ) * p.mass
            res += 0.5 * p.air_density * p.drag_area * v * v
            torque = max(0.0, (p.mass * a + res) * p.wheel_radius)
        out = AccOutput(
            decel,
            torque,
            st,
            d_des,
            a_req,
            a,
            ttc,
            takeover,
            tgt is not None,
            rng if tgt is not None else 0.0,
            need,
            d_max,
            a_lead,
        )
        self._last = out
        return out
