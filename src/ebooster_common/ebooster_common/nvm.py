"""Non-volatile memory for learned values (no ROS): what an ECU keeps across ignition cycles.

One record per file, JSON, written whole: a temporary file next to it, flushed and synced,
then renamed over the old one (``os.replace`` is atomic on POSIX), so a power loss or a kill
during a write leaves the old record or the new one, never half of each. A record names its
``kind`` (what wrote it) and a ``key`` (what its values are relative to, e.g. a hash of the
nominal model they were learned against): a record of another kind or key, a newer schema,
unreadable JSON or a value that is not a finite number is refused with the reason
(``StoreError``), and the caller starts from its defaults.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping
from pathlib import Path

SCHEMA = 1


class StoreError(Exception):
    """A record that cannot be used; the message says why."""


class NotStored(StoreError):
    """No record yet (a new ECU, or one after a service reset)."""


def write_record(path: Path, kind: str, key: str, values: Mapping[str, float]) -> None:
    """Write ``values`` atomically to ``path`` (its folder is created)."""
    bad = [k for k, v in values.items() if not math.isfinite(v)]
    if bad:
        raise StoreError(f"not finite, not stored: {', '.join(bad)}")
    doc = {
        "schema": SCHEMA,
        "kind": kind,
        "key": key,
        "written_unix_s": round(time.time(), 3),
        "values": {k: float(v) for k, v in values.items()},
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)  # the rename itself
    finally:
        os.close(fd)


def read_record(path: Path, kind: str, key: str, names: tuple[str, ...]) -> dict[str, float]:
    """The values ``names`` of the record at ``path``, or StoreError with the reason."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise NotStored(f"{path.name}: none stored yet") from None
    except OSError as exc:
        raise StoreError(f"{path.name}: unreadable ({exc.strerror})") from None
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise StoreError(f"{path.name}: not JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise StoreError(f"{path.name}: not a record")
    if doc.get("schema") != SCHEMA:
        raise StoreError(f"{path.name}: schema {doc.get('schema')!r}, this code reads {SCHEMA}")
    if doc.get("kind") != kind:
        raise StoreError(f"{path.name}: holds {doc.get('kind')!r}, not {kind!r}")
    if doc.get("key") != key:
        raise StoreError(
            f"{path.name}: learned against another nominal model (key {doc.get('key')!r}, "
            f"this one {key!r})"
        )
    values = doc.get("values")
    if not isinstance(values, dict):
        raise StoreError(f"{path.name}: no values")
    out: dict[str, float] = {}
    for n in names:
        v = values.get(n)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise StoreError(f"{path.name}: {n} is {v!r}, not a finite number")
        out[n] = float(v)
    return out
