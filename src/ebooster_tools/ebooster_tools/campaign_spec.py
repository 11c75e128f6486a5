"""Campaign files (config/campaigns/<name>.yaml): which variants a validation campaign runs.

A variant is one offline run: a library scenario with some of its values set from sampled
parameters, the plant's parameter spread, at most one injected fault and the sensor-noise seed.
Keys (anything else is an error, as in scenario files):

    name, description: text (name defaults to the file's stem)
    scenarios: list of
        {scenario: a library scenario (config/scenarios/<name>.yaml),
         name: label (optional; default the scenario's name, unique in the campaign),
         parameters: {NAME: DIM, ...} (optional): the scenario's sampled parameters,
         set: {PATH: VALUE, ...} (optional): where they go. PATH is one of duration,
              road.mu, road.grade, ego.speed, acc.enabled, acc.set_speed, acc.time_gap,
              emergency.enabled, commands, pedal, limits.<limit key>,
              vehicles.<id>.gap | speed | in_lane | radar_hidden (<id>: the vehicle's id).
              VALUE is YAML; a string in it is an expression of the parameters (numbers,
              + - * / **, parentheses, min(), max(), abs()), e.g.
              vehicles.1.speed: [[0, v], [4, v], [4 + v / decel, 0], [60, 0]]
              (quote an expression with a comma in a YAML flow list: "max(a, b)")}
    plant: (optional) the spread, each a DIM:
        stiffness, friction, pad_mu, mass, sensor_noise: factors on the nominal plant
            (ebooster_plant.spread: 1.0 = nominal),
        params: {DOTTED: DIM}: any parameter of config/plant.yaml's plant section, absolute
            (e.g. the sensors' calibration offsets sensors.pressure_offset and
            sensors.travel_offset, or sensors.radar_dropout), applied after the factors
    faults: (optional) list of "none" or {fault: NAME, t: DIM [s]} (ebooster_plant.plant.FAULTS);
        each variant gets one of them (default: none)
    seeds: N (seeds 1..N) or a list of seeds: the plant's sensor-noise seed; every sampled point
        runs once per seed (default: 1)
    sampling: {method: grid | lhs | random, count: N (lhs and random: points per scenario),
               seed: S (lhs and random; default 0)}
    report: (optional) {maps: list of {x: INPUT, y: INPUT, facet: INPUT (optional: one panel
                                       per value), limit: KEY (optional; default all limits),
                                       scenario: NAME (optional; default every entry with both)},
                        worst: N (the worst variants listed; default 10)}
            INPUT: a parameter's name, plant.<factor or dotted name>, fault_t or seed. Without
            maps, each entry's first two sampled inputs are mapped.

A DIM is a number (fixed), {values: [...]} (a list to choose from) or {range: [lo, hi]} with
``steps: N`` on a grid (N points from lo to hi) and without it otherwise (lhs: a Latin
hypercube, scipy.stats.qmc; random: uniform). Every dimension of a scenario entry (its
parameters, the spread, the fault and its time) is sampled together.

Each variant's inputs are plain data (``Variant``): the resolved scenario as a mapping that
``ebooster_common.scenario.parse`` checks, the plant's changes, the fault and the seed; its id is
a hash of them. The same campaign file gives the same variants, in the same order.
"""

from __future__ import annotations

import ast
import hashlib
import itertools
import json
import math
import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.stats import qmc

from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import FAULTS
from ebooster_plant.spread import Spread, changes


class CampaignError(ValueError):
    """A campaign file is incomplete or inconsistent."""


_TOP_KEYS = {"name", "description", "scenarios", "plant", "faults", "seeds", "sampling", "report"}
_REPORT_KEYS = {"maps", "worst"}
_MAP_KEYS = {"x", "y", "facet", "limit", "scenario"}
_ENTRY_KEYS = {"scenario", "name", "parameters", "set"}
_SAMPLING_KEYS = {"method", "count", "seed"}
_METHODS = ("grid", "lhs", "random")
SPREAD_FACTORS = ("stiffness", "friction", "pad_mu", "mass", "sensor_noise")
_PLANT_KEYS = {*SPREAD_FACTORS, "params"}
_FAULT_KEYS = {"fault", "t"}
_SCALAR_PATHS = {
    "duration",
    "road.mu",
    "road.grade",
    "ego.speed",
    "acc.enabled",
    "acc.set_speed",
    "acc.time_gap",
    "emergency.enabled",
    "commands",
    "pedal",
}
_VEHICLE_FIELDS = {"gap", "speed", "in_lane", "radar_hidden"}


# --- dimensions --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Dim:
    """One sampled input: ``values`` (a choice) or ``lo``..``hi`` (``steps`` points on a grid)."""

    name: str
    values: tuple[Any, ...] = ()
    lo: float = math.nan
    hi: float = math.nan
    steps: int = 0

    def grid(self) -> tuple[Any, ...]:
        if self.values:
            return self.values
        return tuple(float(x) for x in np.linspace(self.lo, self.hi, self.steps))

    def at(self, u: float) -> Any:
        """The value at ``u`` in [0, 1) (a choice: the ``floor(u n)``-th value)."""
        if self.values:
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        return self.lo + u * (self.hi - self.lo)


def _number(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise CampaignError(f"{what} = {v!r} must be a finite number")
    return float(v)


def _dim(name: str, raw: Any, method: str) -> Dim:
    if not isinstance(raw, dict):
        if isinstance(raw, (str, bool)):
            return Dim(name, values=(raw,))
        return Dim(name, values=(_number(raw, name),))
    extra = sorted(set(raw) - {"values", "range", "steps"})
    if extra:
        raise CampaignError(f"{name}: unknown key(s) {extra}; use values, or range (and steps)")
    if ("values" in raw) == ("range" in raw):
        raise CampaignError(f"{name}: give either values: [...] or range: [lo, hi]")
    if "values" in raw:
        vals = raw["values"]
        if not isinstance(vals, list) or not vals:
            raise CampaignError(f"{name}.values must be a non-empty list")
        if "steps" in raw:
            raise CampaignError(f"{name}: steps goes with range, not values")
        return Dim(name, values=tuple(vals))
    rng = raw["range"]
    if not isinstance(rng, list) or len(rng) != 2:
        raise CampaignError(f"{name}.range must be [lo, hi]")
    lo, hi = (_number(x, f"{name}.range") for x in rng)
    if not lo <= hi:
        raise CampaignError(f"{name}.range: lo must not exceed hi")
    steps = raw.get("steps", 0)
    if method == "grid":
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise CampaignError(f"{name}: a range on a grid needs steps: N (N >= 1)")
    elif "steps" in raw:
        raise CampaignError(f"{name}.steps: only the grid method takes steps ({method} samples)")
    return Dim(name, lo=lo, hi=hi, steps=int(steps))


# --- expressions -------------------------------------------------------------------------------
_BINARY: dict[type, Callable[[Any, Any], Any]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_CALLS: dict[str, Callable[..., Any]] = {"min": min, "max": max, "abs": abs}


def _eval(node: ast.AST, names: Mapping[str, Any], text: str) -> Any:
    if isinstance(node, ast.Expression):
        return _eval(node.body, names, text)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return node.value
    if isinstance(node, ast.Name):
        if node.id not in names:
            raise CampaignError(f"{text!r}: unknown parameter {node.id!r} (have {sorted(names)})")
        return names[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        return _BINARY[type(node.op)](
            _eval(node.left, names, text), _eval(node.right, names, text)
        )
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        x = _eval(node.operand, names, text)
        return -x if isinstance(node.op, ast.USub) else x
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in _CALLS
        and not node.keywords
    ):
        return _CALLS[node.func.id](*(_eval(a, names, text) for a in node.args))
    raise CampaignError(f"{text!r}: only numbers, parameters, + - * / **, min, max, abs")


def evaluate(value: Any, names: Mapping[str, Any]) -> Any:
    """``value`` with every string in it evaluated as an expression of ``names``."""
    if isinstance(value, str):
        try:
            tree = ast.parse(value, mode="eval")
        except SyntaxError as exc:
            raise CampaignError(f"{value!r}: not an expression") from exc
        try:
            return _eval(tree, names, value)
        except ZeroDivisionError as exc:
            raise CampaignError(f"{value!r}: division by zero") from exc
    if isinstance(value, list):
        return [evaluate(v, names) for v in value]
    if isinstance(value, dict):
        return {k: evaluate(v, names) for k, v in value.items()}
    return value


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set ``path`` (see the module docstring) in a scenario's mapping ``data``."""
    parts = path.split(".")
    if parts[0] == "vehicles":
        if len(parts) != 3 or parts[2] not in _VEHICLE_FIELDS:
            raise CampaignError(
                f"set.{path}: expected vehicles.<id>.<{'|'.join(sorted(_VEHICLE_FIELDS))}>"
            )
        for i, v in enumerate(data.get("vehicles") or []):
            if str(v.get("id", i + 1)) == parts[1]:
                v[parts[2]] = value
                return
        raise CampaignError(f"set.{path}: the scenario has no vehicle with id {parts[1]}")
    if parts[0] == "limits" and len(parts) == 2:
        try:
            scenario_mod.limit_figure(parts[1])
        except scenario_mod.ScenarioError as exc:
            raise CampaignError(f"set.{path}: {exc}") from exc
    elif path not in _SCALAR_PATHS:
        raise CampaignError(
            f"set.{path}: unknown; known: {', '.join(sorted(_SCALAR_PATHS))}, limits.<key>, "
            "vehicles.<id>.<field>"
        )
    node = data
    for p in parts[:-1]:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise CampaignError(f"set.{path}: {p} is not a mapping in the scenario")
    node[parts[-1]] = value


# --- the campaign ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Variant:
    """One run's inputs, as plain data (what a worker gets)."""

    index: int  # its place in the campaign
    id: str  # hash of everything below
    entry: str  # the scenario entry's name
    scenario: dict[str, Any]  # the resolved scenario file (``scenario.parse`` checks it)
    inputs: dict[str, Any]  # the sampled values, by dimension name (plant.*, fault, fault_t)
    spread: dict[str, float]  # the spread's factors (ebooster_plant.spread.Spread)
    plant: dict[str, Any]  # absolute plant parameters (dotted), after the factors
    fault: str
    fault_t: float
    seed: int


@dataclass(frozen=True)
class Entry:
    name: str
    scenario: str
    base: dict[str, Any]  # the library scenario's mapping
    parameters: tuple[Dim, ...]
    set: dict[str, Any]


@dataclass(frozen=True)
class MapSpec:
    """A pass/fail map over two inputs (``campaign_report``)."""

    x: str
    y: str
    facet: str = ""
    limit: str = ""  # a limit key; "": every limit (the variant's pass)
    scenario: str = ""  # an entry's name; "": each entry that has the inputs


@dataclass(frozen=True)
class Campaign:
    name: str
    description: str
    entries: tuple[Entry, ...]
    spread: tuple[Dim, ...]  # dims named plant.<factor>
    plant: tuple[Dim, ...]  # dims named plant.<dotted>
    faults: tuple[tuple[str, Dim], ...]  # (fault name, its time [s])
    seeds: tuple[int, ...]
    method: str
    count: int
    sampling_seed: int
    maps: tuple[MapSpec, ...] = ()
    worst: int = 10

    def dims(self, entry: Entry) -> list[Dim]:
        """The dimensions sampled for ``entry``: its parameters, the spread, the plant's
        parameters, then the fault (a choice) and its time (a fraction of its range)."""
        out = [*entry.parameters, *self.spread, *self.plant]
        if len(self.faults) > 1:
            out.append(Dim("fault", values=tuple(range(len(self.faults)))))
        if any(not t.values for _, t in self.faults) or any(
            len(t.values) > 1 for _, t in self.faults
        ):
            out.append(Dim("fault_t", lo=0.0, hi=1.0, steps=1))
        return out

    def points(self, entry: Entry) -> list[dict[str, Any]]:
        """The sampled points of ``entry``: the value of each dimension (the fault as the
        index of its option, its time already resolved)."""
        dims = self.dims(entry)
        if self.method == "grid":
            return self._grid(entry, dims)
        n, d = self.count, len(dims)
        # Each entry its own stream: adding an entry leaves the others' points as they were.
        seed = int.from_bytes(
            hashlib.sha256(f"{self.sampling_seed}:{entry.name}".encode()).digest()[:8]
        )
        if d == 0:
            u = np.zeros((n, 0))
        elif self.method == "lhs":
            u = qmc.LatinHypercube(d=d, seed=np.random.default_rng(seed)).random(n)
        else:
            u = np.random.default_rng(seed).random((n, d))
        pts = []
        for row in u:
            p = {dim.name: dim.at(float(x)) for dim, x in zip(dims, row)}
            k = int(p.pop("fault", 0))
            frac = float(p.pop("fault_t", 0.0))
            p["fault"] = k
            p["fault_t"] = self.faults[k][1].at(frac) if self.faults else math.nan
            pts.append(p)
        return pts

    def _grid(self, entry: Entry, dims: list[Dim]) -> list[dict[str, Any]]:
        own = [d for d in dims if d.name not in ("fault", "fault_t")]
        options = [(k, t) for k, (_, tdim) in enumerate(self.faults) for t in tdim.grid()] or [
            (0, math.nan)
        ]
        pts = []
        for combo in itertools.product(*(d.grid() for d in own), options):
            p = {d.name: v for d, v in zip(own, combo[:-1])}
            p["fault"], p["fault_t"] = combo[-1]
            pts.append(p)
        return pts

    def variants(self) -> list[Variant]:
        out: list[Variant] = []
        for entry in self.entries:
            for p in self.points(entry):
                for seed in self.seeds:
                    out.append(self._variant(len(out), entry, p, seed))
        ids = [v.id for v in out]
        if len(set(ids)) != len(ids):
            raise CampaignError("two variants have the same inputs (a dimension repeats a value)")
        return out

    def _variant(self, index: int, entry: Entry, p: dict[str, Any], seed: int) -> Variant:
        names = {d.name: p[d.name] for d in entry.parameters}
        data = json.loads(json.dumps(entry.base))  # a deep copy
        for path, value in entry.set.items():
            set_path(data, path, evaluate(value, names))
        fault = self.faults[p["fault"]][0] if self.faults else "none"
        fault_t = float(p["fault_t"]) if fault != "none" else math.nan
        if fault != "none":
            data["faults"] = [*(data.get("faults") or []), {"t": fault_t, "fault": fault}]
        data["name"] = entry.name
        shown = ", ".join(
            f"{k} {x:.6g}" if isinstance(x, float) else f"{k} {x}" for k, x in names.items()
        )
        data["description"] = f"{self.name}, {entry.scenario}: {shown}"
        spread = {d.name.split(".", 1)[1]: float(p[d.name]) for d in self.spread}
        plant = {d.name.split(".", 1)[1]: p[d.name] for d in self.plant}
        inputs: dict[str, Any] = dict(names)
        inputs.update({d.name: p[d.name] for d in (*self.spread, *self.plant)})
        key = json.dumps(
            [entry.name, data, spread, plant, fault, fault_t, seed], sort_keys=True, default=str
        )
        vid = hashlib.sha256(key.encode()).hexdigest()[:16]
        return Variant(index, vid, entry.name, data, inputs, spread, plant, fault, fault_t, seed)


def _mapping(v: Any, what: str, known: set[str]) -> dict[str, Any]:
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise CampaignError(f"{what} must be a mapping")
    extra = sorted(set(v) - known)
    if extra:
        raise CampaignError(f"{what}: unknown key(s) {extra}; known: {sorted(known)}")
    return v


def parse(data: Any, name: str, config: Path) -> Campaign:
    """A campaign from its file's mapping; the scenarios are read from ``config/scenarios``
    and every variant's scenario and plant are checked as the runs will use them."""
    top = _mapping(data, "a campaign", _TOP_KEYS)
    sampling = _mapping(top.get("sampling"), "sampling", _SAMPLING_KEYS)
    method = sampling.get("method", "grid")
    if method not in _METHODS:
        raise CampaignError(f"sampling.method = {method!r}: expected one of {', '.join(_METHODS)}")
    count = sampling.get("count", 0)
    if method == "grid":
        if "count" in sampling:
            raise CampaignError(
                "sampling.count: a grid runs every point (count is for lhs/random)"
            )
    elif isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise CampaignError(f"sampling.count = {count!r}: {method} needs a count >= 1")
    s_seed = sampling.get("seed", 0)
    if isinstance(s_seed, bool) or not isinstance(s_seed, int) or s_seed < 0:
        raise CampaignError(f"sampling.seed = {s_seed!r} must be an integer >= 0")

    plant_raw = _mapping(top.get("plant"), "plant", _PLANT_KEYS)
    spread = tuple(
        _dim(f"plant.{k}", plant_raw[k], method) for k in SPREAD_FACTORS if k in plant_raw
    )
    for d in spread:
        vals = d.values or (d.lo, d.hi)
        if any(isinstance(x, (bool, str)) or not 0.1 <= x <= 10.0 for x in vals):
            raise CampaignError(f"{d.name}: factors must be numbers in [0.1, 10]")
    params_raw = plant_raw.get("params") or {}
    if not isinstance(params_raw, dict):
        raise CampaignError("plant.params must be a mapping of dotted parameter: DIM")
    known = {s.name for s in paramspec.field_specs(PlantParams)}
    bad = paramspec.unknown(params_raw, known)
    if bad:
        raise CampaignError(f"plant.params: unknown plant parameter(s) {', '.join(bad)}")
    plant = tuple(_dim(f"plant.{k}", v, method) for k, v in params_raw.items())

    faults: list[tuple[str, Dim]] = []
    raw_faults = top.get("faults") or []
    if not isinstance(raw_faults, list):
        raise CampaignError("faults must be a list of none or {fault: NAME, t: DIM}")
    for i, f in enumerate(raw_faults):
        if f == "none":
            faults.append(("none", Dim("fault_t", values=(math.nan,))))
            continue
        f = _mapping(f, f"faults[{i}]", _FAULT_KEYS)
        fname = f.get("fault")
        if fname not in FAULTS or fname == "none":
            raise CampaignError(
                f"faults[{i}].fault = {fname!r}: expected one of {', '.join(FAULTS)}"
            )
        if "t" not in f:
            raise CampaignError(f"faults[{i}].t is missing (the injection time [s])")
        faults.append((str(fname), _dim(f"faults[{i}].t", f["t"], method)))

    raw_seeds = top.get("seeds", 1)
    if isinstance(raw_seeds, int) and not isinstance(raw_seeds, bool) and raw_seeds >= 1:
        seeds = tuple(range(1, raw_seeds + 1))
    elif (
        isinstance(raw_seeds, list)
        and raw_seeds
        and all(
            isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**31 for s in raw_seeds
        )
    ):
        seeds = tuple(raw_seeds)
        if len(set(seeds)) != len(seeds):
            raise CampaignError("seeds: a seed is listed twice")
    else:
        raise CampaignError(f"seeds = {raw_seeds!r}: expected N >= 1 or a list of seeds")

    raw_entries = top.get("scenarios")
    if not isinstance(raw_entries, list) or not raw_entries:
        raise CampaignError("scenarios: expected a non-empty list of {scenario: NAME, ...}")
    entries = []
    for i, e in enumerate(raw_entries):
        e = _mapping(e, f"scenarios[{i}]", _ENTRY_KEYS)
        if "scenario" not in e:
            raise CampaignError(f"scenarios[{i}].scenario is missing")
        try:
            path = scenario_mod.find(str(e["scenario"]), config)
        except scenario_mod.ScenarioError as exc:
            raise CampaignError(f"scenarios[{i}]: {exc}") from exc
        base = yaml.safe_load(path.read_text())
        scenario_mod.parse(base, path.stem)  # the library file itself is valid
        params_map = e.get("parameters") or {}
        if not isinstance(params_map, dict):
            raise CampaignError(f"scenarios[{i}].parameters must be a mapping NAME: DIM")
        for pname in params_map:
            if not str(pname).isidentifier() or pname in _CALLS:
                raise CampaignError(f"scenarios[{i}].parameters.{pname}: not a usable name")
        dims = tuple(_dim(str(k), v, method) for k, v in params_map.items())
        sets = e.get("set") or {}
        if not isinstance(sets, dict):
            raise CampaignError(f"scenarios[{i}].set must be a mapping PATH: VALUE")
        unused = set(params_map) - set(_names_in(sets))
        if unused:
            raise CampaignError(f"scenarios[{i}]: parameter(s) {sorted(unused)} set nothing")
        entries.append(Entry(str(e.get("name", path.stem)), path.stem, base, dims, dict(sets)))
    labels = [en.name for en in entries]
    if len(set(labels)) != len(labels):
        raise CampaignError(f"scenarios: names must be unique, got {labels} (use name:)")
    rep = _mapping(top.get("report"), "report", _REPORT_KEYS)
    maps = []
    raw_maps = rep.get("maps") or []
    if not isinstance(raw_maps, list):
        raise CampaignError("report.maps must be a list of {x: INPUT, y: INPUT, ...}")
    for i, m in enumerate(raw_maps):
        m = _mapping(m, f"report.maps[{i}]", _MAP_KEYS)
        if "x" not in m or "y" not in m:
            raise CampaignError(f"report.maps[{i}]: x and y are needed")
        maps.append(MapSpec(**{k: str(v) for k, v in m.items()}))
    worst = rep.get("worst", 10)
    if isinstance(worst, bool) or not isinstance(worst, int) or worst < 0:
        raise CampaignError(f"report.worst = {worst!r} must be an integer >= 0")
    camp = Campaign(
        name=str(top.get("name", name)),
        description=str(top.get("description", "")),
        entries=tuple(entries),
        spread=spread,
        plant=plant,
        faults=tuple(faults),
        seeds=seeds,
        method=method,
        count=int(count),
        sampling_seed=s_seed,
        maps=tuple(maps),
        worst=worst,
    )
    inputs = {"fault_t", "seed", *(d.name for d in (*spread, *plant))}
    for i, m in enumerate(camp.maps):
        if m.scenario and m.scenario not in labels:
            raise CampaignError(f"report.maps[{i}].scenario = {m.scenario!r}: not in {labels}")
        for en in entries:
            if m.scenario in ("", en.name):
                have = inputs | {d.name for d in en.parameters}
                bad = [a for a in (m.x, m.y, m.facet) if a and a not in have]
                if bad and m.scenario:
                    raise CampaignError(f"report.maps[{i}]: {bad} not inputs of {en.name}")
        if m.limit and m.limit != "no_collision":
            try:
                scenario_mod.limit_figure(m.limit)
            except scenario_mod.ScenarioError as exc:
                raise CampaignError(f"report.maps[{i}].limit: {exc}") from exc
    check(camp, config)
    return camp


def _names_in(value: Any) -> list[str]:
    """The names in the expressions of ``value``."""
    if isinstance(value, str):
        try:
            tree = ast.parse(value, mode="eval")
        except SyntaxError:
            return []
        return [n.id for n in ast.walk(tree) if isinstance(n, ast.Name)]
    if isinstance(value, list):
        return [x for v in value for x in _names_in(v)]
    if isinstance(value, dict):
        return [x for v in value.values() for x in _names_in(v)]
    return []


def check(camp: Campaign, config: Path) -> None:
    """Every variant's scenario, plant and ACC settings as the runs build them: a bad value
    fails here, naming the variant, not in a worker."""
    from acc_planner.planner import AccParams
    from ebooster_tools.offline import acc_params

    pp = paramspec.load(PlantParams, config / "plant.yaml", "plant")
    ap = paramspec.load(AccParams, config / "acc_planner.yaml", "acc_planner")
    for v in camp.variants():
        try:
            acc_params(ap, scenario_mod.parse(v.scenario, v.entry))
            plant_params(pp, v)
        except (scenario_mod.ScenarioError, paramspec.ConfigError) as exc:
            raise CampaignError(f"variant {v.index} ({v.entry}, {v.inputs}): {exc}") from exc


def plant_params(pp: PlantParams, v: Variant) -> PlantParams:
    """The variant's plant: the spread's factors, its absolute parameters and its seed."""
    ch = changes(pp, Spread(**v.spread))
    ch.update(v.plant)
    ch["sensors.seed"] = v.seed
    return paramspec.replace_flat(pp, ch)


def load(path: str | Path, config: str | Path) -> Campaign:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise CampaignError(f"cannot read campaign {path}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise CampaignError(f"campaign {path} is not valid YAML: {exc}") from exc
    try:
        return parse(data, path.stem, Path(config))
    except (CampaignError, scenario_mod.ScenarioError, paramspec.ConfigError) as exc:
        raise CampaignError(f"{path}: {exc}") from exc
