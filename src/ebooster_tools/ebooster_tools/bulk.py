"""Bulk decoding of CDR messages with numpy structured dtypes, computed from the definition.

A ROS 2 message whose strings and sequences have the same lengths in every sample (e.g. every
``/ebooster/state`` sample carries ``frame_id = "base_link"``) has one byte layout for all its
samples: field offsets follow from the CDR alignment rules (each primitive aligned to its size,
counted from the end of the 4-byte encapsulation header; strings and sequences a uint32 length
first). :func:`compile_layout` walks the definition once over a sample message and returns a
numpy dtype with explicit offsets plus the length words it relied on; :func:`decode` checks
those length words for a whole batch in one vectorised comparison and views the batch as a
structured array. Samples that do not fit (another length) are decoded by the fallback the
caller gives (rosbags' deserialiser), so the result is the same either way.

Field names are dotted paths (``header.stamp.sec``); fixed arrays of primitives are one field
with a shape (``wheel_pressure`` -> (n, 4)); strings come out as ``str``.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

PRIMITIVES: dict[str, tuple[str, int]] = {
    "bool": ("u1", 1),
    "byte": ("u1", 1),
    "char": ("u1", 1),
    "int8": ("i1", 1),
    "uint8": ("u1", 1),
    "int16": ("i2", 2),
    "uint16": ("u2", 2),
    "int32": ("i4", 4),
    "uint32": ("u4", 4),
    "int64": ("i8", 8),
    "uint64": ("u8", 8),
    "float32": ("f4", 4),
    "float64": ("f8", 8),
}
# rosbags' Nodetype values (rosbags.typesys.base.Nodetype)
BASE, NAME, ARRAY, SEQUENCE = 1, 2, 3, 4
MAX_EXPANDED = 256  # a sequence of structs longer than this is left to the fallback


class Unsupported(Exception):
    """The layout depends on more than string and sequence lengths (or is too big to expand)."""


@dataclass(frozen=True)
class Layout:
    dtype: np.dtype[Any]
    size: int  # bytes of the whole serialised message, encapsulation header included
    checks: tuple[tuple[int, int], ...]  # (offset, uint32 value) the layout relies on
    little: bool
    strings: frozenset[str]  # fields holding a string (bytes in the dtype)
    bools: frozenset[str]

    def matches(self, raw: np.ndarray) -> np.ndarray:
        """Rows of ``raw`` (n, size) uint8 that have this layout's length words."""
        ok = np.ones(len(raw), dtype=bool)
        end = "<" if self.little else ">"
        for off, val in self.checks:
            ok &= raw[:, off : off + 4].copy().view(f"{end}u4")[:, 0] == val
        return ok


class _Walker:
    def __init__(self, fielddefs: dict[str, Any], data: bytes) -> None:
        self.defs = fielddefs
        self.data = data
        if len(data) < 4 or data[0] != 0:
            raise Unsupported("not a plain CDR encapsulation")
        self.little = data[1] in (1, 3)
        self.end = "<" if self.little else ">"
        self.pos = 4
        self.names: list[str] = []
        self.formats: list[Any] = []
        self.offsets: list[int] = []
        self.checks: list[tuple[int, int]] = []
        self.strings: set[str] = set()
        self.bools: set[str] = set()

    def align(self, n: int) -> None:
        self.pos = 4 + (-(-(self.pos - 4) // n)) * n

    def u32(self) -> int:
        self.align(4)
        if self.pos + 4 > len(self.data):
            raise Unsupported("message shorter than its definition")
        (v,) = struct.unpack_from(self.end + "I", self.data, self.pos)
        self.checks.append((self.pos, v))
        self.pos += 4
        return int(v)

    def add(self, name: str, fmt: Any, nbytes: int) -> None:
        self.names.append(name)
        self.formats.append(fmt)
        self.offsets.append(self.pos)
        self.pos += nbytes

    def message(self, msgtype: str, prefix: str) -> None:
        if msgtype not in self.defs:
            raise Unsupported(f"type {msgtype} has no definition")
        _, fields = self.defs[msgtype]
        for fname, desc in fields:
            self.field(prefix + fname, desc)

    def field(self, name: str, desc: tuple[int, Any]) -> None:
        kind, det = desc
        if kind == BASE:
            self.base(name, det[0])
        elif kind == NAME:
            self.message(det, name + ".")
        elif kind in (ARRAY, SEQUENCE):
            sub, count = det
            if kind == SEQUENCE:
                count = self.u32()
            if sub[0] == BASE and sub[1][0] in PRIMITIVES:
                code, size = PRIMITIVES[sub[1][0]]
                self.align(size)
                if sub[1][0] == "bool":
                    self.bools.add(name)
                self.add(name, (self.end + code, (count,)), size * count)
            else:
                if count > MAX_EXPANDED:
                    raise Unsupported(f"{name}: {count} elements")
                for i in range(count):
                    self.field(f"{name}[{i}]", sub)
        else:
            raise Unsupported(f"{name}: node type {kind}")

    def base(self, name: str, typ: str) -> None:
        if typ == "string":
            n = self.u32()
            self.strings.add(name)
            self.add(name, f"S{max(n, 1)}", n)
        elif typ in PRIMITIVES:
            code, size = PRIMITIVES[typ]
            self.align(size)
            if typ == "bool":
                self.bools.add(name)
            self.add(name, self.end + code, size)
        else:
            raise Unsupported(f"{name}: type {typ}")


def compile_layout(fielddefs: dict[str, Any], msgtype: str, sample: bytes) -> Layout:
    """The byte layout of messages of ``msgtype`` shaped like ``sample`` (raw CDR)."""
    w = _Walker(fielddefs, sample)
    w.message(msgtype, "")
    if w.pos > len(sample):
        raise Unsupported("message shorter than its definition")
    dt = np.dtype(
        {"names": w.names, "formats": w.formats, "offsets": w.offsets, "itemsize": len(sample)}
    )
    return Layout(
        dt, len(sample), tuple(w.checks), w.little, frozenset(w.strings), frozenset(w.bools)
    )


def field_names(fielddefs: dict[str, Any], msgtype: str, sample: bytes) -> list[str]:
    return list(compile_layout(fielddefs, msgtype, sample).dtype.names or ())


def gather(buf: np.ndarray, starts: np.ndarray, size: int) -> np.ndarray:
    """(n, size) uint8 array of the ``size`` bytes at each start offset of ``buf``."""
    # rows of a strided window view: numpy copies whole rows, not byte by byte
    rows: np.ndarray = np.lib.stride_tricks.sliding_window_view(buf, size)[starts]
    return rows


def _column(arr: np.ndarray, name: str, layout: Layout) -> np.ndarray:
    col = arr[name]
    if name in layout.strings:
        return np.array([b.decode() for b in col], dtype=object)
    if name in layout.bools:
        return col.astype(bool)
    return np.ascontiguousarray(col).astype(col.dtype.newbyteorder("="), copy=False)


class BulkDecoder:
    """Decodes batches of raw CDR messages of one type into columns, caching layouts by size.

    ``fallback(raw) -> message object`` (rosbags' deserialiser) decodes what no layout fits;
    ``stats`` counts messages decoded each way.
    """

    def __init__(
        self, fielddefs: dict[str, Any], msgtype: str, fallback: Callable[[bytes], Any]
    ) -> None:
        self.defs = fielddefs
        self.msgtype = msgtype
        self.fallback = fallback
        self.layouts: dict[int, Layout | None] = {}
        self.stats = {"bulk": 0, "fallback": 0}

    def layout_for(self, sample: bytes) -> Layout | None:
        n = len(sample)
        if n not in self.layouts:
            try:
                self.layouts[n] = compile_layout(self.defs, self.msgtype, sample)
            except (Unsupported, struct.error, ValueError):
                self.layouts[n] = None
        return self.layouts[n]

    def decode(
        self, buf: np.ndarray, starts: np.ndarray, sizes: np.ndarray, fields: Sequence[str] | None
    ) -> dict[str, np.ndarray]:
        """Columns for the messages at ``starts`` (byte offsets of the CDR) in ``buf`` (uint8).

        ``fields=None`` decodes every field that all the messages have (a variable layout,
        e.g. a sequence of statuses of varying length, leaves the fields they share). Rows keep
        their order.
        """
        n = len(starts)
        out: dict[str, np.ndarray] = {}
        if n == 0:
            return out
        pending = np.ones(n, dtype=bool)
        parts: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
        for size in np.unique(sizes):
            rows = np.flatnonzero(sizes == size)
            s0 = int(starts[rows[0]])
            layout = self.layout_for(bytes(buf[s0 : s0 + int(size)]))
            if layout is None:
                continue
            raw = gather(buf, starts[rows], int(size))
            ok = layout.matches(raw)
            rows, raw = rows[ok], raw[ok]
            if not len(rows):
                continue
            arr = raw.view(layout.dtype)[:, 0]
            names = fields if fields is not None else list(layout.dtype.names or ())
            missing = [f for f in names if f not in (layout.dtype.names or ())]
            if missing:
                continue  # a field this layout lacks (e.g. sequence element): fallback decodes
            parts.append((rows, {f: _column(arr, f, layout) for f in names}))
            pending[rows] = False
            self.stats["bulk"] += len(rows)
        rest = np.flatnonzero(pending)
        if len(rest):
            msgs = [
                self.fallback(bytes(buf[int(starts[i]) : int(starts[i]) + int(sizes[i])]))
                for i in rest
            ]
            names = list(fields) if fields is not None else _object_fields(msgs[0])
            parts.append((rest, {f: _from_objects(msgs, f) for f in names}))
            self.stats["fallback"] += len(rest)
        if len(parts) == 1 and len(parts[0][0]) == n:
            return parts[0][1]
        order = np.concatenate([p[0] for p in parts])
        inv = np.empty(n, dtype=np.int64)
        inv[order] = np.arange(n)
        for f in common_columns([p[1] for p in parts]):
            col = np.concatenate([p[1][f] for p in parts])
            out[f] = col[inv]
        return out


def common_columns(parts: Sequence[dict[str, np.ndarray]]) -> list[str]:
    """The column names every part has, in the first part's order."""
    return [f for f in parts[0] if all(f in p for p in parts[1:])]


def get_path(msg: Any, path: str) -> Any:
    """Attribute path ``a.b[2].c`` of a deserialised message object."""
    obj = msg
    for part in path.split("."):
        if "[" in part:
            name, _, idx = part.partition("[")
            obj = getattr(obj, name)[int(idx[:-1])]
        else:
            obj = getattr(obj, part)
    return obj


def _object_fields(msg: Any, prefix: str = "") -> list[str]:
    out: list[str] = []
    for name in getattr(msg, "__dataclass_fields__", {}):
        v = getattr(msg, name)
        if hasattr(v, "__dataclass_fields__"):
            out += _object_fields(v, f"{prefix}{name}.")
        elif isinstance(v, list):
            continue  # sequences of messages: not a column
        else:
            out.append(prefix + name)
    return out


def _from_objects(msgs: list[Any], path: str) -> np.ndarray:
    vals = [get_path(m, path) for m in msgs]
    if vals and isinstance(vals[0], str):
        return np.array(vals, dtype=object)
    if vals and isinstance(vals[0], np.ndarray):
        return np.stack(vals)
    return np.asarray(vals)
