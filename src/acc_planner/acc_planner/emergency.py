"""Emergency brake (AEB-style), a separate command source beside the ACC (no ROS).

ACC stays inside its comfort envelope (ISO 15622: at most 3.5-5 m/s^2) and says so with a
takeover request when that is not enough. This function is the one that may brake harder: it
publishes on /ebooster/decel_cmd with source EMERGENCY, which the inverse model's arbitration
lets win (strongest request wins; on a tie the higher priority, EMERGENCY > ACC > EXTERNAL), with
its own jerk limit. It is kept out of the ACC on purpose: a different function with a
different safety argument (ISO 26262 item), off by default in a scenario, and one that must
keep working when the ACC node is not running.

Logic, per cycle, on the tracked radar target (``acc_planner.tracker``):
    TTC      = d / (-d')                                 (d' < 0: closing)
    a_need   = required_deceleration(v, d, d', 0, margin)  (constant lead speed)
    WARNING  when TTC < ttc_warning                       (no braking, a flag)
    BRAKING  when TTC < ttc_brake and a_need > trigger_decel, or TTC < ttc_full
             decel = min(max(gain a_need, partial_decel), full_decel), full_decel once
             TTC < ttc_full; the level never drops while braking (latched) until
    RELEASE  the gap stops closing (d' >= 0) while still moving, or
    HOLD     the car stopped: the request is kept ``standstill_hold_time`` (the ACC or the
             driver then holds the car), then released.
On release the node publishes zero for ``release_time`` so the arbitration drops the request at
once rather than after its source timeout. Below ``min_speed`` nothing triggers (parking).

Why TTC with a required-deceleration gate: TTC alone fires at low closing speeds where a
gentle ACC brake suffices; the gate keeps AEB out of what ACC can handle (a_need below the
trigger), the last TTC stage fires whatever the gate says (the kinematics are then beyond any
comfort function). The thresholds follow the usual staged AEB design (warning ~2.6 s, partial
braking ~1.6 s, full braking ~0.9 s, as in Euro NCAP AEB test descriptions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from acc_planner.planner import required_deceleration
from acc_planner.tracker import TargetTracker, TrackerParams
from ebooster_common.paramspec import ConfigError, param

IDLE, WARNING, BRAKING, HOLD, RELEASE = range(5)
STAGE_NAMES = ("idle", "warning", "braking", "hold", "release")


@dataclass(frozen=True)
class EmergencyParams:
    tracker: TrackerParams
    rate: float = param("Hz", "cycle rate", 10.0, 200.0)
    ttc_warning: float = param("s", "warn below this time to collision", 0.5, 5.0)
    ttc_brake: float = param("s", "brake below this TTC (with the gate)", 0.3, 4.0)
    ttc_full: float = param("s", "full braking below this TTC", 0.2, 3.0)
    trigger_decel: float = param("m/s^2", "gate: brake only when a_need exceeds this", 0, 10)
    gain: float = param("-", "request = gain x a_need (margin on the kinematics)", 1.0, 3.0)
    partial_decel: float = param("m/s^2", "least braking level", 1.0, 10.0)
    full_decel: float = param("m/s^2", "full braking level", 3.0, 10.0)
    margin: float = param("m", "gap to keep when stopping", 0.0, 10.0)
    jerk_limit: float = param("m/s^3", "jerk limit sent with each request", 5.0, 100.0)
    min_speed: float = param("m/s", "no triggering below this ego speed", 0.0, 10.0)
    standstill_speed: float = param("m/s", "speed counted as standstill", 0.01, 0.5)
    standstill_hold_time: float = param("s", "keep braking this long after stopping", 0, 10)
    release_time: float = param("s", "publish zero this long after releasing", 0.0, 2.0)

    def validate(self) -> None:
        if not self.ttc_full <= self.ttc_brake <= self.ttc_warning:
            raise ConfigError("need ttc_full <= ttc_brake <= ttc_warning")
        if self.partial_decel > self.full_decel:
            raise ConfigError("partial_decel must not exceed full_decel")


@dataclass(frozen=True)
class EmergencyOutput:
    stage: int  # IDLE..RELEASE
    publish: bool  # send a request this cycle (braking, hold, or the zero after release)
    deceleration: float  # [m/s^2] >= 0
    jerk_limit: float  # [m/s^3]
    warning: bool  # collision warning (TTC below ttc_warning or braking)
    time_to_collision: float  # [s], inf when not closing
    required_decel: float  # [m/s^2]


class EmergencyBrake:
    def __init__(self, p: EmergencyParams) -> None:
        self.p = p
        self.tracker = TargetTracker(p.tracker)
        self.stage = IDLE
        self._level = 0.0
        self._since = -math.inf
        self.activations = 0
        self._last: EmergencyOutput | None = None

    def observe(
        self, now: float, valid: bool, track_id: int, rng: float, range_rate: float
    ) -> None:
        self.tracker.observe(now, valid, track_id, rng, range_rate)

    def step(self, now: float, dt: float, speed: float) -> EmergencyOutput:
        if dt < 0.0 or not math.isfinite(dt):
            raise ValueError(f"dt = {dt!r} must be finite and >= 0")
        if dt == 0.0 and self._last is not None:
            return self._last
        p = self.p
        v = max(speed, 0.0) if math.isfinite(speed) else 0.0
        tgt = self.tracker.target(now)
        ttc, need = math.inf, 0.0
        if tgt is not None and tgt.range_rate < 0.0:
            ttc = tgt.range / -tgt.range_rate
            need = required_deceleration(v, tgt.range, tgt.range_rate, 0.0, p.margin)
        closing = tgt is not None and tgt.range_rate < 0.0
        st = self.stage
        if st in (IDLE, WARNING, RELEASE):
            fire = v >= p.min_speed and closing
            fire = fire and (ttc < p.ttc_full or (ttc < p.ttc_brake and need > p.trigger_decel))
            if fire:
                st, self._level = BRAKING, 0.0
                self.activations += 1
            elif st == RELEASE and now - self._since < p.release_time:
                pass
            else:
                st = WARNING if ttc < p.ttc_warning and v >= p.min_speed else IDLE
        if st == BRAKING:
            level = min(max(p.gain * need, p.partial_decel), p.full_decel)
            if ttc < p.ttc_full:
                level = p.full_decel
            self._level = max(self._level, level)
            if v < p.standstill_speed:
                st, self._since = HOLD, now
            elif not closing:
                st, self._since = RELEASE, now
        elif st == HOLD and now - self._since > p.standstill_hold_time:
            st, self._since = RELEASE, now
        self.stage = st
        braking = st in (BRAKING, HOLD)
        decel = self._level if braking else 0.0
        out = EmergencyOutput(
            st,
            braking or st == RELEASE,
            decel,
            p.jerk_limit,
            braking or ttc < p.ttc_warning,
            ttc,
            need,
        )
        self._last = out
        return out
