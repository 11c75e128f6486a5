"""Scenario files (config/scenarios/<name>.yaml): the world, the driver and the pass/fail limits.

A scenario says what happens around the actuator; the nodes' own params files say how the
parts are built. Keys (SI units):

    name, description: text
    duration: run length [s]
    road: {mu: adhesion [-], grade: [rad, + uphill]}
    ego: {speed: initial speed [m/s]}
    vehicles: list of {id, gap: initial gap to the ego front [m],
                       speed: [[t, v], ...] piecewise-linear [s, m/s],
                       in_lane: [t_from, t_until] [s] (optional; default whole run)}
    acc: {enabled: bool, set_speed: [m/s], time_gap: [s]}
    commands: open-loop ADAS deceleration profile [[t, decel], ...] [s, m/s^2] (optional)
    pedal: driver foot force profile [[t, F], ...] [s, N] (optional)
    faults: list of {t: [s], fault: name} (optional)
    limits: {figure: bound, ...} pass/fail limits checked by the analysis (optional)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


class ScenarioError(ValueError):
    """A scenario file is incomplete or inconsistent."""


Points = tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class VehicleSpec:
    id: int
    gap: float
    speed: Points
    in_lane: tuple[float, float]


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration: float
    road_mu: float
    road_grade: float
    ego_speed: float
    vehicles: tuple[VehicleSpec, ...]
    acc_enabled: bool
    set_speed: float
    time_gap: float
    commands: Points
    pedal: Points
    faults: tuple[tuple[float, str], ...]
    limits: dict[str, float] = field(default_factory=dict)


def _points(value: Any, what: str) -> Points:
    if value is None:
        return ()
    try:
        pts = tuple((float(p[0]), float(p[1])) for p in value)
    except (TypeError, ValueError, IndexError) as exc:
        raise ScenarioError(f"{what}: expected [[t, value], ...]") from exc
    if any(not (math.isfinite(a) and math.isfinite(b)) for a, b in pts):
        raise ScenarioError(f"{what}: values must be finite")
    if any(b[0] < a[0] for a, b in zip(pts, pts[1:])):
        raise ScenarioError(f"{what}: times must not decrease")
    return pts


def _num(d: dict[str, Any], key: str, what: str, lo: float, hi: float) -> float:
    if key not in d:
        raise ScenarioError(f"{what}.{key} is missing")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= float(v) <= hi:
        raise ScenarioError(f"{what}.{key} = {v!r} must be a number in [{lo}, {hi}]")
    return float(v)


def parse(data: dict[str, Any], name: str = "") -> Scenario:
    if not isinstance(data, dict):
        raise ScenarioError("a scenario is a mapping")
    duration = _num(data, "duration", "scenario", 0.1, 7200)
    road = data.get("road") or {}
    ego = data.get("ego") or {}
    acc = data.get("acc") or {"enabled": False, "set_speed": 0.0, "time_gap": 1.8}
    vehicles = []
    for i, v in enumerate(data.get("vehicles") or []):
        lane = v.get("in_lane", [0.0, duration + 1.0])
        vehicles.append(
            VehicleSpec(
                id=int(v.get("id", i + 1)),
                gap=_num(v, "gap", f"vehicles[{i}]", -50, 1000),
                speed=_points(v.get("speed"), f"vehicles[{i}].speed"),
                in_lane=(float(lane[0]), float(lane[1])),
            )
        )
        if not vehicles[-1].speed:
            raise ScenarioError(f"vehicles[{i}].speed is missing")
    faults = tuple((float(f["t"]), str(f["fault"])) for f in data.get("faults") or [])
    return Scenario(
        name=str(data.get("name", name)),
        description=str(data.get("description", "")),
        duration=duration,
        road_mu=_num(road, "mu", "road", 0.05, 1.5),
        road_grade=_num(road, "grade", "road", -0.3, 0.3),
        ego_speed=_num(ego, "speed", "ego", 0.0, 70.0),
        vehicles=tuple(vehicles),
        acc_enabled=bool(acc.get("enabled", False)),
        set_speed=_num(acc, "set_speed", "acc", 0.0, 70.0),
        time_gap=_num(acc, "time_gap", "acc", 0.5, 4.0),
        commands=_points(data.get("commands"), "commands"),
        pedal=_points(data.get("pedal"), "pedal"),
        faults=faults,
        limits={str(k): float(v) for k, v in (data.get("limits") or {}).items()},
    )


def load(path: str | Path) -> Scenario:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc}") from exc
    return parse(data, path.stem)


def find(name_or_path: str, config_dir: str | Path) -> Path:
    """A scenario by file path or by name in ``config_dir/scenarios``."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.exists():
        return p
    cand = Path(config_dir) / "scenarios" / f"{name_or_path}.yaml"
    if not cand.exists():
        raise ScenarioError(f"no scenario {name_or_path!r} (looked for {cand})")
    return cand
