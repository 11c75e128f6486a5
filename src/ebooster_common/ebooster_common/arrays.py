"""Compiled cores on flat float arrays: the numba decorator and the attribute views that let a
Python object keep its state in the array a kernel works on (plant kernels, controller).

``njit``: ``numba.njit(cache=True)``; the machine code is written to ``__pycache__`` next to
the module on the first call and loaded from there by later processes (``njit_calling`` for
a kernel that calls kernels of other files). Without fastmath
numba keeps Python's floating-point order, so a kernel gives the same bits as the same code
run by the interpreter (``NUMBA_DISABLE_JIT=1``).

``load_compiled``: numba loads cached machine code lazily, at a kernel's first call: the first
call of any kernel in a process costs ~0.5 s (numba's own start-up), each further kernel ~5-20
ms. A node calls it before its loop starts (ebooster_common.node_tools.spin_node), so neither
its first ticks nor a rare path (the HCU backup, ABS) pay that inside a 1 kHz loop.
"""

from __future__ import annotations

import hashlib
import operator
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar, cast, overload

import numba  # type: ignore[import-untyped]

_F = TypeVar("_F", bound=Callable[..., Any])

#: Every kernel made by ``njit`` / ``njit_calling`` in this process (for ``load_compiled``).
KERNELS: list[Any] = []


def _kernel(fn: _F) -> Any:
    kernel = numba.njit(cache=True)(fn)
    KERNELS.append(kernel)
    return kernel


def njit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` that keeps the function's type for mypy."""
    return cast(_F, _kernel(fn))


def njit_calling(*modules: ModuleType) -> Callable[[_F], _F]:
    """``njit`` for a kernel that calls compiled functions of ``modules`` (other files; list
    what those call in turn too). numba's cache checks only the kernel's own file: after a
    change to a callee in another file it would go on loading machine code built with the old
    callee. Here the cached code's stamp also holds the modules' source hashes, so such a
    change recompiles (tests/test_kernel_cache.py)."""
    deps = tuple(hashlib.sha256(Path(str(m.__file__)).read_bytes()).hexdigest() for m in modules)

    def deco(fn: _F) -> _F:
        kernel = _kernel(fn)
        cache = getattr(kernel, "_cache", None)  # None with NUMBA_DISABLE_JIT=1
        if cache is not None:
            index = cache._cache_file  # numba.core.caching.IndexDataCacheFile
            index._source_stamp = (index._source_stamp, deps)
        return cast(_F, kernel)

    return deco


def load_compiled() -> int:
    """Load every overload the disk cache holds, for this machine and the current source, of
    every kernel made so far; returns how many. A kernel that has no cached code (never called
    on this machine, or its source changed) is left to compile on its first call, as numba
    does. Uses numba's cache index (numba.core.caching, as ``njit_calling`` does): where that
    does not work (another numba), the kernel is left to load lazily as before."""
    loaded = 0
    for kernel in KERNELS:
        cache = getattr(kernel, "_cache", None)  # None with NUMBA_DISABLE_JIT=1
        if cache is None:
            continue
        try:
            index = cache._cache_file._load_index()
            codegen = kernel.targetctx.codegen()
            for key in index:
                sig = key[0]
                if sig not in kernel.overloads and cache._index_key(sig, codegen) == key:
                    kernel.compile(sig)
                    loaded += 1
        except Exception:  # a cache this numba cannot read: the first call compiles
            continue
    return loaded


class FloatSlot:
    """Descriptor: a float attribute kept in ``obj.<array>[index]``."""

    def __init__(self, array: str, index: int, doc: str) -> None:
        self.array, self.index, self.__doc__ = array, index, doc

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> FloatSlot: ...
    @overload
    def __get__(self, obj: object, owner: type | None = None) -> float: ...
    def __get__(self, obj: object, owner: type | None = None) -> FloatSlot | float:
        if obj is None:
            return self
        return cast(float, getattr(obj, self.array).item(self.index))

    def __set__(self, obj: object, value: float) -> None:
        getattr(obj, self.array)[self.index] = value


class FlagSlot:
    """Descriptor: a bool attribute in ``obj.<array>[index]`` (bool array, or 0/1 floats)."""

    def __init__(self, array: str, index: int, doc: str) -> None:
        self.array, self.index, self.__doc__ = array, index, doc

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> FlagSlot: ...
    @overload
    def __get__(self, obj: object, owner: type | None = None) -> bool: ...
    def __get__(self, obj: object, owner: type | None = None) -> FlagSlot | bool:
        if obj is None:
            return self
        return bool(getattr(obj, self.array).item(self.index))

    def __set__(self, obj: object, value: bool) -> None:
        getattr(obj, self.array)[self.index] = bool(value)


def view(private: str, doc: str) -> Any:
    """Property for a numpy VIEW into a state array that the instance keeps as ``private``:
    item assignments act on the kernels' state, assigning the attribute copies values in."""

    def set_(obj: object, value: Any) -> None:
        getattr(obj, private)[:] = value

    return property(operator.attrgetter(private), set_, doc=doc)
