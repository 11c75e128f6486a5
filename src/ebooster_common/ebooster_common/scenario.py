"""Scenario files (config/scenarios/<name>.yaml): the world, the driver and the pass/fail limits.

A scenario says what happens around the actuator; the nodes' own params files say how the
parts are built. Keys (SI units; anything else is an error, so a typo cannot pass silently):

    name, description: text
    duration: run length [s]
    road: {mu: adhesion [-], grade: [rad, + uphill]}
    ego: {speed: initial speed [m/s]}
    vehicles: list of {id, gap: initial gap to the ego front [m],
                       speed: [[t, v], ...] piecewise-linear [s, m/s], v >= 0,
                       in_lane: [t_from, t_until] [s] (optional; default whole run),
                       radar_hidden: [[t_from, t_until], ...] [s] (optional): windows in
                           which the radar does not see this vehicle while it stays in the
                           lane (it leaves the field of view on a curve, or a dropout
                           persists); the truth (gap, collision) still counts it}
    acc: {enabled: bool, set_speed: [m/s], time_gap: [s]}     (optional; default off)
    emergency: {enabled: bool}   start the emergency brake (AEB) source (optional; off)
    commands: open-loop ADAS deceleration profile [s, m/s^2] (optional), either points
              [[t, decel], ...] or a generated shape:
                {shape: sine, t_start, t_end, mean, amplitude, period, step}
                    d(t) = mean - amplitude cos(2 pi (t - t_start) / period) inside
                    [t_start, t_end], 0 outside (mean = amplitude starts and ends at zero)
                {shape: trapezoid, t_start, level, ramp_up, hold, ramp_down}
                    0 -> level in ramp_up [s], held for hold [s], back to 0 in ramp_down [s]
    pedal: driver foot force profile [[t, F], ...] [s, N] (optional)
    faults: list of {t: [s], fault: name} (optional)
    limits: {key: bound, ...} pass/fail limits of the figures (optional). A key is
            ``min_<figure>`` (the figure must be >= bound) or ``max_<figure>`` (<= bound) for a
            figure in ``FIGURES`` (computed by ebooster_tools.acc_metrics). A run with a lead
            vehicle also always fails on a collision.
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

#: Figures a scenario may put limits on: name -> (unit, meaning). See acc_metrics.py.
FIGURES: dict[str, tuple[str, str]] = {
    "gap": ("m", "smallest gap to the lead"),
    "time_gap": ("s", "smallest gap / ego speed (ego above 1 m/s)"),
    "ttc": ("s", "smallest time to collision, gap / closing speed"),
    "decel": ("m/s^2", "peak ego deceleration (50 ms average)"),
    "decel_2s": ("m/s^2", "peak 2 s average ego deceleration"),
    "jerk": ("m/s^3", "peak negative jerk (1 s average)"),
    "envelope_decel_ratio": ("-", "peak 2 s average deceleration / ISO limit D(v)"),
    "envelope_jerk_ratio": ("-", "peak 1 s average negative jerk / ISO limit J(v)"),
    "gap_error": ("m", "largest |gap - (d_0 + tau v)| in steady following"),
    "speed_error": ("m/s", "largest |v - v_target| in steady following or cruise"),
    "standstill_gap": ("m", "gap at each standstill behind the lead (min and max)"),
    "resume_time": ("s", "lead drives off -> ego moves (largest)"),
    "hold_drift": ("m", "largest ego travel while held at standstill"),
    "speed_tracking_error": ("m/s", "largest |v - (v_0 - integral of the command)|"),
    "decel_tracking_error": ("m/s^2", "RMS of measured - commanded deceleration"),
    "pressure_rms_error_bar": ("bar", "RMS of wheel pressure - target while braking"),
    "end_speed": ("m/s", "ego speed at the end"),
    "takeover_time": ("s", "total time with the ACC takeover request raised"),
    "emergency_time": ("s", "total time the emergency source braked"),
}
_TOP_KEYS = {
    "name",
    "description",
    "duration",
    "road",
    "ego",
    "vehicles",
    "acc",
    "emergency",
    "commands",
    "pedal",
    "faults",
    "limits",
}

_VEHICLE_KEYS = {"id", "gap", "speed", "in_lane", "radar_hidden"}


@dataclass(frozen=True)
class VehicleSpec:
    id: int
    gap: float
    speed: Points
    in_lane: tuple[float, float]
    radar_hidden: Points = ()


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
    emergency_enabled: bool = False


def limit_figure(key: str) -> tuple[str, str]:
    """``min_gap`` -> ("gap", "min"); raises ScenarioError for an unknown key."""
    sense, _, fig = key.partition("_")
    if sense not in ("min", "max") or fig not in FIGURES:
        raise ScenarioError(
            f"limits.{key}: unknown; use min_<figure> or max_<figure> with a figure of "
            + ", ".join(FIGURES)
        )
    return fig, sense


def _points(value: Any, what: str) -> Points:
    if value is None:
        return ()
    try:
        pts = tuple((float(p[0]), float(p[1])) for p in value)
    except (TypeError, ValueError, IndexError, KeyError) as exc:
        raise ScenarioError(f"{what}: expected [[t, value], ...]") from exc
    if any(not (math.isfinite(a) and math.isfinite(b)) for a, b in pts):
        raise ScenarioError(f"{what}: values must be finite")
    if any(b[0] < a[0] for a, b in zip(pts, pts[1:])):
        raise ScenarioError(f"{what}: times must not decrease")
    return pts


def _num(d: Any, key: str, what: str, lo: float, hi: float) -> float:
    if not isinstance(d, dict):
        raise ScenarioError(f"{what} must be a mapping")
    if key not in d:
        raise ScenarioError(f"{what}.{key} is missing")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= float(v) <= hi:
        raise ScenarioError(f"{what}.{key} = {v!r} must be a number in [{lo}, {hi}]")
    return float(v)


def _section(data: dict[str, Any], key: str) -> dict[str, Any]:
    v = data.get(key) or {}
    if not isinstance(v, dict):
        raise ScenarioError(f"{key} must be a mapping")
    return v


def _commands(value: Any) -> Points:
    """The open-loop command profile: points, or a generated Fig. 10 shape."""
    if not isinstance(value, dict):
        pts = _points(value, "commands")
        if any(d < 0.0 or d > 15.0 for _, d in pts):
            raise ScenarioError("commands: decelerations must be in [0, 15] m/s^2")
        return pts
    shape = value.get("shape")
    w = "commands"
    if shape == "sine":
        t0 = _num(value, "t_start", w, 0, 7200)
        t1 = _num(value, "t_end", w, t0, 7200)
        mean = _num(value, "mean", w, 0, 10)
        amp = _num(value, "amplitude", w, 0, mean)
        period = _num(value, "period", w, 0.1, 100)
        step = _num(value, "step", w, 0.001, period / 4)
        n = max(1, round((t1 - t0) / step))
        sine: list[tuple[float, float]] = [(0.0, 0.0)] if t0 > 0.0 else []
        for k in range(n + 1):
            t = t0 + (t1 - t0) * k / n
            sine.append((t, mean - amp * math.cos(2.0 * math.pi * (t - t0) / period)))
        sine.append((t1, 0.0))
        return tuple(sine)
    if shape == "trapezoid":
        t0 = _num(value, "t_start", w, 0, 7200)
        level = _num(value, "level", w, 0, 10)
        up = _num(value, "ramp_up", w, 0, 100)
        hold = _num(value, "hold", w, 0, 1000)
        down = _num(value, "ramp_down", w, 0, 100)
        return (
            (0.0, 0.0),
            (t0, 0.0),
            (t0 + up, level),
            (t0 + up + hold, level),
            (t0 + up + hold + down, 0.0),
        )
    raise ScenarioError(f"commands.shape = {shape!r}: expected 'sine' or 'trapezoid'")


def parse(data: dict[str, Any], name: str = "") -> Scenario:
    if not isinstance(data, dict):
        raise ScenarioError("a scenario is a mapping")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ScenarioError(f"unknown key(s) {unknown}; known: {sorted(_TOP_KEYS)}")
    duration = _num(data, "duration", "scenario", 0.1, 7200)
    road = _section(data, "road")
    ego = _section(data, "ego")
    acc = _section(data, "acc") or {"enabled": False, "set_speed": 0.0, "time_gap": 1.8}
    emergency = _section(data, "emergency")
    raw_vehicles = data.get("vehicles") or []
    if not isinstance(raw_vehicles, list):
        raise ScenarioError("vehicles must be a list")
    vehicles: list[VehicleSpec] = []
    for i, v in enumerate(raw_vehicles):
        what = f"vehicles[{i}]"
        if not isinstance(v, dict):
            raise ScenarioError(f"{what} must be a mapping")
        extra = sorted(set(v) - _VEHICLE_KEYS)
        if extra:
            raise ScenarioError(f"{what}: unknown key(s) {extra}; known: {sorted(_VEHICLE_KEYS)}")
        lane = v.get("in_lane", [0.0, duration + 1.0])
        try:
            in_lane = (float(lane[0]), float(lane[1]))
        except (TypeError, ValueError, IndexError, KeyError) as exc:
            raise ScenarioError(f"{what}.in_lane: expected [t_from, t_until]") from exc
        if not in_lane[0] <= in_lane[1]:
            raise ScenarioError(f"{what}.in_lane: t_from must not exceed t_until")
        hidden = _points(v.get("radar_hidden"), f"{what}.radar_hidden")
        if any(b < a for a, b in hidden):
            raise ScenarioError(f"{what}.radar_hidden: t_from must not exceed t_until")
        speed = _points(v.get("speed"), f"{what}.speed")
        if not speed:
            raise ScenarioError(f"{what}.speed is missing")
        if any(s < 0.0 or s > 70.0 for _, s in speed):
            raise ScenarioError(f"{what}.speed: speeds must be in [0, 70] m/s")
        vehicles.append(
            VehicleSpec(
                id=int(v.get("id", i + 1)),
                gap=_num(v, "gap", what, -50, 1000),
                speed=speed,
                in_lane=in_lane,
                radar_hidden=hidden,
            )
        )
    ids = [v.id for v in vehicles]
    if len(set(ids)) != len(ids):
        raise ScenarioError(f"vehicles: ids must be unique, got {ids}")
    raw_faults = data.get("faults") or []
    try:
        faults = tuple((float(f["t"]), str(f["fault"])) for f in raw_faults)
    except (TypeError, ValueError, KeyError) as exc:
        raise ScenarioError("faults: expected a list of {t: [s], fault: name}") from exc
    raw_limits = data.get("limits") or {}
    if not isinstance(raw_limits, dict):
        raise ScenarioError("limits must be a mapping of key: bound")
    limits: dict[str, float] = {}
    for k, b in raw_limits.items():
        limit_figure(str(k))
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b):
            raise ScenarioError(f"limits.{k} = {b!r} must be a finite number")
        limits[str(k)] = float(b)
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
        commands=_commands(data.get("commands")),
        pedal=_points(data.get("pedal"), "pedal"),
        faults=faults,
        limits=limits,
        emergency_enabled=bool(emergency.get("enabled", False)),
    )


def load(path: str | Path) -> Scenario:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise ScenarioError(f"scenario {path} is not valid YAML: {exc}") from exc
    try:
        return parse(data, path.stem)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from exc


def find(name_or_path: str, config_dir: str | Path) -> Path:
    """A scenario by file path or by name in ``config_dir/scenarios``."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.exists():
        return p
    cand = Path(config_dir) / "scenarios" / f"{name_or_path}.yaml"
    if not cand.exists():
        raise ScenarioError(f"no scenario {name_or_path!r} (looked for {cand})")
    return cand


def names(config_dir: str | Path) -> list[str]:
    """The scenarios of ``config_dir/scenarios``, sorted by name."""
    return sorted(p.stem for p in (Path(config_dir) / "scenarios").glob("*.yaml"))


def shell_summary(sc: Scenario) -> str:
    """What scripts/start_graph.sh needs, as shell assignments (numbers and 0/1 only)."""
    return (
        f"acc={int(sc.acc_enabled)} emergency={int(sc.emergency_enabled)} "
        f"cmds={int(bool(sc.commands))} set_speed={sc.set_speed!r} time_gap={sc.time_gap!r} "
        f"duration={sc.duration!r}"
    )


def main(argv: list[str] | None = None) -> int:
    """``python -m ebooster_common.scenario FILE``: validate a scenario file; with ``--shell``
    print the shell assignments of :func:`shell_summary` (exit 2 with the reason if invalid)."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(description="validate a scenario file")
    ap.add_argument("file")
    ap.add_argument("--shell", action="store_true", help="print shell assignments")
    ns = ap.parse_args(argv)
    try:
        sc = load(ns.file)
    except ScenarioError as exc:
        print(f"invalid scenario: {exc}", file=sys.stderr)
        return 2
    print(shell_summary(sc) if ns.shell else f"{sc.name}: ok ({sc.duration:g} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
