"""Radar target tracking shared by the ACC planner and the emergency brake (no ROS).

The radar (``/vehicle/radar``) reports one selected in-lane target per sample: validity, a
track id, range [m] and range rate [m/s, > 0 opening]. The tracker turns that into the target
the functions act on:

* validity: a sample with ``valid`` false, a non-finite value, a negative range or a range
  beyond ``max_range`` is not a measurement (it is counted, never used);
* confirmation: a new track id must be seen in ``confirm_samples`` consecutive valid samples
  before it becomes the target (a single ghost return does not brake the car), except when it
  is closer than the current target by more than ``cut_in_margin`` (a cut-in is acted on at
  once: a late reaction costs more than a false one at that range);
* dropouts: between measurements the target is predicted at constant range rate and coasted
  for at most ``coast_time``; after that the target is lost;
* filtering: an alpha-beta filter on range, blended with the measured range rate.

Conventions: times in seconds on the caller's clock, ``observe`` for each radar sample,
``target(now)`` whenever a function steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ebooster_common.paramspec import param


@dataclass(frozen=True)
class TrackerParams:
    alpha: float = param("-", "alpha-beta filter alpha (range)", 0.01, 1.0)
    beta: float = param("-", "alpha-beta filter beta (range rate)", 0.001, 1.0)
    rate_blend: float = param("-", "weight of the measured range rate per sample", 0.0, 1.0)
    coast_time: float = param("s", "coast the target through dropouts this long", 0.0, 3.0)
    confirm_samples: int = param("-", "consecutive samples that confirm a new track", 1, 20)
    cut_in_margin: float = param("m", "a new track this much closer is taken at once", 0, 50)
    max_range: float = param("m", "ignore returns beyond", 10.0, 300.0)


@dataclass(frozen=True)
class Target:
    track_id: int
    range: float
    range_rate: float
    age: float  # time since the last measurement [s]


class TargetTracker:
    """One target, confirmed, filtered and coasted (see the module docstring)."""

    def __init__(self, p: TrackerParams) -> None:
        self.p = p
        self.track_id = -1
        self._range = 0.0
        self._rate = 0.0
        self._last_seen = -math.inf
        self._cand_id = -1
        self._cand_count = 0
        self.rejected = 0  # samples that were not measurements (invalid, non-finite, range)
        self.switches = 0  # times the target changed identity

    def configure(self, p: TrackerParams) -> None:
        self.p = p

    def observe(
        self, now: float, valid: bool, track_id: int, rng: float, range_rate: float
    ) -> None:
        p = self.p
        if not valid or not (math.isfinite(rng) and math.isfinite(range_rate)):
            self.rejected += 1
            return
        if rng < 0.0 or rng > p.max_range:
            self.rejected += 1
            return
        live = now - self._last_seen <= p.coast_time
        if track_id == self.track_id and live:
            dt = max(now - self._last_seen, 1e-3)
            pred = self._range + self._rate * dt
            res = rng - pred
            self._range = pred + p.alpha * res
            rate = self._rate + p.beta * res / dt
            self._rate = rate + p.rate_blend * (range_rate - rate)
            self._last_seen = now
            self._cand_id, self._cand_count = -1, 0
            return
        # A new identity: confirm it first, unless it is a clear cut-in ahead of a live target.
        if track_id == self._cand_id:
            self._cand_count += 1
        else:
            self._cand_id, self._cand_count = track_id, 1
        cut_in = live and rng < self.predicted_range(now) - p.cut_in_margin
        if self._cand_count >= p.confirm_samples or cut_in:
            self.track_id, self._range, self._rate = track_id, rng, range_rate
            self._last_seen = now
            self.switches += 1
            self._cand_id, self._cand_count = -1, 0

    def predicted_range(self, now: float) -> float:
        return self._range + self._rate * (now - self._last_seen)

    def target(self, now: float) -> Target | None:
        """The target at ``now``, or None when there is none (or it was lost)."""
        age = now - self._last_seen
        if age > self.p.coast_time:
            return None
        return Target(self.track_id, max(self.predicted_range(now), 0.0), self._rate, age)
