"""Typed, unit-carrying parameter sets built from frozen dataclasses (no ROS imports).

A parameter set is a frozen dataclass whose fields are declared with :func:`param`; nested
dataclasses make dotted names (``motor.resistance``), the same names a ROS 2 params file gives
when its YAML is nested. One definition serves three readers: the node declares a ROS parameter
per field (type, description with the unit, range, read-only flag), the offline runner reads
the same YAML file, and tests build sets from plain dicts. A field of a node's configuration
has no default: a missing key is an error that names the key, never a silent fallback. Only a
tool's options, which have no params file (the recorder's), are declared with ``default=``.
No key is unknown either: a params file's key that no parameter of its node reads is an error
naming the key, the file and the nearest known name (a misspelt key must not leave the spelt
one at a value from somewhere else). Each package registers its nodes' parameters
(:class:`NodeParams`, in its ``__init__``), so the ROS-free loader checks a file exactly as the
node does at start-up.

Types: ``float``, ``int``, ``bool``, ``str``, ``tuple[float, ...]`` (a ROS double array) and
``tuple[str, ...]`` (a string array).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
from collections.abc import Callable, Collection, Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar, get_type_hints

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A parameter set is incomplete or a value is out of its range."""


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a parameter that has none (it must be given).
REQUIRED: Any = _Required()


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """Description of one scalar or list parameter."""

    name: str
    kind: type
    unit: str
    description: str
    lo: float
    hi: float
    read_only: bool
    item: type = float  # a tuple's element type (float or str)
    default: Any = REQUIRED  # a default: a tool's options only (see the module docstring)


def param(
    unit: str,
    description: str,
    lo: float = -math.inf,
    hi: float = math.inf,
    read_only: bool = True,
    default: Any = REQUIRED,
) -> Any:
    """Declare a dataclass field as a parameter with a unit, a description and a range."""
    md = {"unit": unit, "description": description, "lo": lo, "hi": hi, "ro": read_only}
    if default is REQUIRED:
        return dataclasses.field(metadata=md)
    return dataclasses.field(default=default, metadata=md)


def _kind(tp: Any) -> tuple[type, type]:
    """(kind, element type): the scalar's own type twice, (tuple, float|str) for a tuple."""
    if tp in (float, int, bool, str):
        return tp, tp
    if getattr(tp, "__origin__", None) is tuple and tp.__args__[0] in (float, str):
        return tuple, tp.__args__[0]
    raise TypeError(f"unsupported parameter type {tp!r}")


def field_specs(cls: type, prefix: str = "") -> tuple[FieldSpec, ...]:
    """All parameters of ``cls`` (recursing into nested sets) with dotted names (computed once
    per class: the type hints' evaluation is most of a config load's cost)."""
    return _field_specs(cls, prefix)


@functools.cache
def _field_specs(cls: Any, prefix: str) -> tuple[FieldSpec, ...]:
    out: list[FieldSpec] = []
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(tp):
            out.extend(field_specs(tp, name + "."))  # type: ignore[arg-type]
            continue
        md = f.metadata
        if "unit" not in md:
            raise TypeError(f"{cls.__name__}.{f.name} is not declared with param()")
        kind, item = _kind(tp)
        # The bounds as floats whatever was written (``param(..., 0, 10)`` gives ints; a
        # descriptor's range must be of the parameter's own type, see node_tools.descriptor).
        lo, hi = float(md["lo"]), float(md["hi"])
        if kind is int and not all(b.is_integer() for b in (lo, hi) if math.isfinite(b)):
            raise TypeError(f"{cls.__name__}.{f.name}: integer parameter with bounds {lo}, {hi}")
        out.append(
            FieldSpec(
                name,
                kind,
                md["unit"],
                md["description"],
                lo,
                hi,
                md["ro"],
                item,
                REQUIRED if f.default is dataclasses.MISSING else f.default,
            )
        )
    return tuple(out)


def _coerce(spec: FieldSpec, value: Any) -> Any:
    if spec.kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{spec.name}: expected true/false, got {value!r}")
        return value
    if spec.kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{spec.name}: expected a string, got {value!r}")
        return value
    if spec.kind is tuple and spec.item is str:
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f"{spec.name}: expected a list of strings, got {value!r}")
        return tuple(value)
    if spec.kind is tuple:
        if not isinstance(value, (list, tuple)) or not value:
            raise ConfigError(f"{spec.name}: expected a non-empty list of numbers, got {value!r}")
        items = tuple(_check_number(spec, v) for v in value)
        return items
    if spec.kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{spec.name}: expected an integer, got {value!r}")
        _check_range(spec, float(value))
        return value
    return _check_number(spec, value)


def _check_number(spec: FieldSpec, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{spec.name}: expected a number [{spec.unit}], got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{spec.name}: {v} is not finite")
    _check_range(spec, v)
    return v


def _check_range(spec: FieldSpec, v: float) -> None:
    if not spec.lo <= v <= spec.hi:
        raise ConfigError(
            f"{spec.name} = {v} [{spec.unit}] is outside its range [{spec.lo}, {spec.hi}]"
        )


def from_flat(cls: type[T], flat: Mapping[str, Any], prefix: str = "") -> T:
    """Build a parameter set from dotted keys; every field without a default is required;
    every value is checked."""
    specs = field_specs(cls, prefix)
    missing = [s.name for s in specs if s.name not in flat and s.default is REQUIRED]
    if missing:
        raise ConfigError(f"{cls.__name__}: missing parameter(s): {', '.join(missing)}")
    return _build(cls, flat, prefix)


def _build(cls: type[T], flat: Mapping[str, Any], prefix: str) -> T:
    hints = get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        tp = hints[f.name]
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(tp):
            kwargs[f.name] = _build(tp, flat, name + ".")  # type: ignore[arg-type]
        else:
            spec = next(s for s in field_specs(cls, prefix) if s.name == name)
            kwargs[f.name] = _coerce(spec, flat[name] if name in flat else spec.default)
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        check()
    return obj


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mapping -> dotted keys, as ROS 2 does with a nested params file."""
    out: dict[str, Any] = {}
    for k, v in tree.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def to_flat(obj: Any, prefix: str = "") -> dict[str, Any]:
    """A parameter set -> dotted keys (the inverse of :func:`from_flat`)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            out.update(to_flat(v, f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = list(v) if isinstance(v, tuple) else v
    return out


def read_params_file(path: str | Path, node_name: str) -> dict[str, Any]:
    """The flat parameters of ``node_name`` in a ROS 2 params file (``/**`` merged first)."""
    # libyaml's parser where the yaml package has it (~10 x faster than the pure-Python one).
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    data = yaml.load(Path(path).read_text(), Loader=loader)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a ROS 2 params file")
    flat: dict[str, Any] = {}
    for key in ("/**", node_name, f"/{node_name}"):
        section = data.get(key)
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            flat.update(flatten(section["ros__parameters"]))
    if not flat:
        raise ConfigError(f"{path}: no '{node_name}: ros__parameters:' section")
    return flat


#: Parameters every ebooster node declares besides its parameter sets: rclpy's own two, and the
#: lockstep run mode (ebooster_common.lockstep, set by the scripts).
NODE_PARAMETERS = ("use_sim_time", "start_type_description_service", "lockstep")


@dataclasses.dataclass(frozen=True)
class NodeParams:
    """Every parameter one node reads: its parameter sets and the few its node module declares
    itself (run-mode settings the scripts pass with ``-p``, without a value in the params file).

    ``sets`` returns the parameter-set classes when called (their modules load compiled
    kernels, which a package's ``__init__`` must not do)."""

    node: str
    sets: Callable[[], tuple[type, ...]]
    extra: tuple[str, ...] = ()

    def names(self) -> frozenset[str]:
        specs = (s.name for cls in self.sets() for s in field_specs(cls))
        return frozenset((*specs, *self.extra, *NODE_PARAMETERS))


_NODES: dict[str, NodeParams] = {}


def register(node: NodeParams) -> None:
    """Make ``node``'s parameters known to :func:`load` (from the package's ``__init__``)."""
    _NODES[node.node] = node


def node_params(node_name: str) -> NodeParams:
    """The registered parameters of ``node_name``."""
    try:
        return _NODES[node_name]
    except KeyError:
        raise ConfigError(
            f"no parameters registered for node {node_name!r} (known: {sorted(_NODES)})"
        ) from None


def unknown(keys: Iterable[str], known: Collection[str]) -> list[str]:
    """Each key not in ``known``, quoted, with the nearest known name if one is close."""
    out = []
    for key in keys:
        if key in known:
            continue
        near = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
        out.append(f"'{key}'" + (f" (did you mean '{near[0]}'?)" if near else ""))
    return out


def check_known(keys: Iterable[str], known: Collection[str], source: str) -> None:
    """Raise a ConfigError naming every key of ``source`` that is not ``known``."""
    bad = unknown(keys, known)
    if bad:
        raise ConfigError(f"unknown parameter(s) in {source}: {', '.join(bad)}")


def read_node_params(path: str | Path, node_name: str) -> dict[str, Any]:
    """:func:`read_params_file`, every key checked against the node's registered parameters."""
    flat = read_params_file(path, node_name)
    check_known(flat, node_params(node_name).names(), str(path))
    return flat


def read_overlay(path: str | Path) -> dict[str, dict[str, Any]]:
    """A params overlay: a ROS 2 params file with a section for some of the registered nodes
    (``plant``, ``pressure_controller``, ...), each key one that node reads (its values are
    checked when a set is built from it). Returns node -> flat parameters; an unknown node or
    key is an error naming it."""
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    data = yaml.load(Path(path).read_text(), Loader=loader)
    if not isinstance(data, dict) or not data:
        raise ConfigError(f"{path}: not a ROS 2 params file (node: ros__parameters: ...)")
    out: dict[str, dict[str, Any]] = {}
    for key, section in data.items():
        node = str(key).lstrip("/")
        if node not in _NODES:
            near = unknown([node], list(_NODES))
            raise ConfigError(f"{path}: unknown node {near[0]} (known: {sorted(_NODES)})")
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise ConfigError(f"{path}: section '{key}' needs 'ros__parameters:'")
        flat = flatten(section["ros__parameters"])
        check_known(flat, node_params(node).names(), f"{path} ({node})")
        out[node] = flat
    return out


def load(cls: type[T], path: str | Path, node_name: str, prefix: str = "") -> T:
    """Read a parameter set of ``cls`` for ``node_name`` from a params file whose every key the
    node knows."""
    return from_flat(cls, read_node_params(path, node_name), prefix)


def replace_flat(obj: T, changes: Mapping[str, Any]) -> T:
    """A copy of ``obj`` with dotted-key changes applied and checked."""
    flat = to_flat(obj)
    unknown = [k for k in changes if k not in flat]
    if unknown:
        raise ConfigError(f"unknown parameter(s): {', '.join(unknown)}")
    flat.update(changes)
    return from_flat(type(obj), flat)
