"""The world around the ego car: other vehicles from the scenario, the radar, the driver."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ebooster_plant.params import SensorParams


class Profile:
    """Piecewise-linear function of time from ``[[t, value], ...]``, held at both ends."""

    def __init__(self, points: list[list[float]] | tuple[tuple[float, float], ...]) -> None:
        if not points:
            raise ValueError("a profile needs at least one [t, value] point")
        ts = [float(p[0]) for p in points]
        if any(b < a for a, b in zip(ts, ts[1:])):
            raise ValueError("profile times must not decrease")
        self.t = ts
        self.y = [float(p[1]) for p in points]

    def __call__(self, t: float) -> float:
        ts, ys = self.t, self.y
        if t <= ts[0]:
            return ys[0]
        if t >= ts[-1]:
            return ys[-1]
        i = bisect.bisect_right(ts, t) - 1
        t0, t1 = ts[i], ts[i + 1]
        if t1 == t0:
            return ys[i + 1]
        return ys[i] + (ys[i + 1] - ys[i]) * (t - t0) / (t1 - t0)


@dataclass
class OtherVehicle:
    """A vehicle ahead: its rear position integrates its speed profile."""

    track_id: int
    position: float
    speed: Profile
    in_lane_from: float
    in_lane_until: float
    radar_hidden: tuple[tuple[float, float], ...] = ()  # [(t_from, t_until)]: radar blind to it

    def in_lane(self, t: float) -> bool:
        return self.in_lane_from <= t < self.in_lane_until

    def hidden(self, t: float) -> bool:
        return any(a <= t < b for a, b in self.radar_hidden)


@dataclass(frozen=True)
class RadarSample:
    valid: bool
    track_id: int
    range: float
    range_rate: float


class World:
    def __init__(self, vehicles: list[OtherVehicle], sensors: SensorParams) -> None:
        self.vehicles = vehicles
        self.s = sensors
        self.rng = np.random.default_rng(sensors.seed + 1)

    def step(self, dt: float, t: float) -> None:
        for veh in self.vehicles:
            # Trapezoidal rule over the step: exact for piecewise-linear speed.
            veh.position += 0.5 * dt * (veh.speed(t) + veh.speed(t + dt))

    def lead(self, t: float, ego_front: float) -> OtherVehicle | None:
        """The nearest in-lane vehicle ahead of the ego front bumper."""
        best: OtherVehicle | None = None
        for veh in self.vehicles:
            if veh.in_lane(t) and veh.position > ego_front - 1.0:
                if best is None or veh.position < best.position:
                    best = veh
        return best

    def radar(self, t: float, ego_front: float, ego_speed: float) -> RadarSample:
        lead = self.lead(t, ego_front)
        if lead is None or lead.hidden(t):
            return RadarSample(False, 0, 0.0, 0.0)
        rng_true = lead.position - ego_front
        if rng_true > self.s.radar_max_range or rng_true < 0.0:
            return RadarSample(False, 0, 0.0, 0.0)
        if self.rng.random() < self.s.radar_dropout:
            return RadarSample(False, lead.track_id, 0.0, 0.0)
        noise = self.rng.standard_normal(2)
        rr = lead.speed(t) - ego_speed
        return RadarSample(
            True,
            lead.track_id,
            max(0.0, rng_true + self.s.radar_range_noise * float(noise[0])),
            rr + self.s.radar_rate_noise * float(noise[1]),
        )

    def lead_gap(self, t: float, ego_front: float) -> tuple[float, float]:
        """(gap to the lead vehicle [m], inf without one; its speed [m/s], 0 without one)."""
        lead = self.lead(t, ego_front)
        return (math.inf, 0.0) if lead is None else (lead.position - ego_front, lead.speed(t))
