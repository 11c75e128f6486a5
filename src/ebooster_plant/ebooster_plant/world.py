"""The world around the ego car: other vehicles from the scenario, the radar, the driver."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ebooster_plant import kernels as kn
from ebooster_plant.params import SensorParams


class Profile:
    """Piecewise-linear function of time from ``[[t, value], ...]``, held at both ends (a jump
    where two points share a time); evaluated by ``kernels.profile_at``."""

    def __init__(self, points: list[list[float]] | tuple[tuple[float, float], ...]) -> None:
        if not points:
            raise ValueError("a profile needs at least one [t, value] point")
        ts = [float(p[0]) for p in points]
        if any(b < a for a, b in zip(ts, ts[1:])):
            raise ValueError("profile times must not decrease")
        self.t = ts
        self.y = [float(p[1]) for p in points]
        self.points = np.array(self.t + self.y)  # the times, then the values

    def __call__(self, t: float) -> float:
        return kn.profile_at(self.points, 0, len(self.t), t)


@dataclass
class OtherVehicle:
    """A vehicle ahead: its rear position (``World.x``, from ``start``) integrates its speed
    profile."""

    track_id: int
    start: float  # rear position at t = 0 [m]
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
    """The other vehicles and the radar. Their rear positions are the array ``x``, their lanes
    and speed profiles the array ``wp`` (layout ``kernels.W_*``); ``kernels.world_step``
    advances them (the plant does, after each vehicle step)."""

    def __init__(self, vehicles: list[OtherVehicle], sensors: SensorParams) -> None:
        self.vehicles = vehicles
        self.s = sensors
        self.rng = np.random.default_rng(sensors.seed + 1)
        self.x = np.array([veh.start for veh in vehicles], dtype=np.float64)
        header: list[float] = [float(len(vehicles))]
        points: list[float] = []
        first = 1 + kn.W_PER * len(vehicles)
        for veh in vehicles:
            n = len(veh.speed.t)
            header += [veh.in_lane_from, veh.in_lane_until, first + len(points), n]
            points += veh.speed.t + veh.speed.y
        self.wp = np.array(header + points, dtype=np.float64)

    def lead(self, t: float, ego_front: float) -> int:
        """Index of the nearest in-lane vehicle ahead of the ego front bumper (-1: none)."""
        return kn.world_lead(self.x, self.wp, t, ego_front)

    def radar(self, t: float, ego_front: float, ego_speed: float) -> RadarSample:
        k = self.lead(t, ego_front)
        if k < 0 or self.vehicles[k].hidden(t):
            return RadarSample(False, 0, 0.0, 0.0)
        lead = self.vehicles[k]
        rng_true = self.x.item(k) - ego_front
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
        k = self.lead(t, ego_front)
        if k < 0:
            return math.inf, 0.0
        return self.x.item(k) - ego_front, self.vehicles[k].speed(t)
