"""Compiled cores on flat float arrays: the numba decorator and the attribute views that let a
Python object keep its state in the array a kernel works on (plant kernels, controller).

``njit``: ``numba.njit(cache=True)``; the machine code is written to ``__pycache__`` next to
the module on the first call and loaded from there by later processes (``njit_calling`` for
a kernel that calls kernels of other files). Without fastmath
numba keeps Python's floating-point order, so a kernel gives the same bits as the same code
run by the interpreter (``NUMBA_DISABLE_JIT=1``).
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


def njit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` that keeps the function's type for mypy."""
    return cast(_F, numba.njit(cache=True)(fn))


def njit_calling(*modules: ModuleType) -> Callable[[_F], _F]:
    """``njit`` for a kernel that calls compiled functions of ``modules`` (other files; list
    what those call in turn too). numba's cache checks only the kernel's own file: after a
    change to a callee in another file it would go on loading machine code built with the old
    callee. Here the cached code's stamp also holds the modules' source hashes, so such a
    change recompiles (tests/test_kernel_cache.py)."""
    deps = tuple(hashlib.sha256(Path(str(m.__file__)).read_bytes()).hexdigest() for m in modules)

    def deco(fn: _F) -> _F:
        kernel = numba.njit(cache=True)(fn)
        cache = getattr(kernel, "_cache", None)  # None with NUMBA_DISABLE_JIT=1
        if cache is not None:
            index = cache._cache_file  # numba.core.caching.IndexDataCacheFile
            index._source_stamp = (index._source_stamp, deps)
        return cast(_F, kernel)

    return deco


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
