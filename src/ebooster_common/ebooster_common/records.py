"""Frozen per-sample records without the frozen dataclass ``__init__``'s cost."""

from __future__ import annotations

from dataclasses import fields
from typing import Any, TypeVar

_R = TypeVar("_R")
_CHECKED: set[type] = set()


def record(cls: type[_R], **values: Any) -> _R:
    """``cls(**values)`` for frozen per-tick records (dataclasses without ``__post_init__``),
    without the frozen ``__init__``'s per-field ``object.__setattr__`` (a third of a tick's
    Python time for the plant's ``Truth``, 5 of 6 us for a ``ControllerOutput``). Every field
    must be given, in field order (checked once per class)."""
    if cls not in _CHECKED:
        names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
        if list(values) != names or hasattr(cls, "__post_init__"):
            raise TypeError(f"{cls.__name__}: fields {names}, got {list(values)}; no post-init")
        _CHECKED.add(cls)
    obj: _R = object.__new__(cls)  # type: ignore[call-overload]
    obj.__dict__.update(values)
    return obj
