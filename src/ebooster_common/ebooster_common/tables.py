"""Piecewise-linear tables for the compiled kernels (numba): a table is two runs of one flat
float array, the points ``a[xs : xs + n]`` (not decreasing) and the values ``a[ys : ys + n]``,
so that it can sit in a kernel's parameter array (the controller's PV curve and gain
schedule, the other cars' speed profiles of the plant). Kernels of other files that call these
name this module in their ``njit_calling``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ebooster_common.arrays import njit

Arr = NDArray[np.float64]


@njit
def bisect_right(a: Arr, first: int, n: int, x: float) -> int:
    """Python's ``bisect.bisect_right`` on ``a[first : first + n]``, counted from ``first``."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < a[first + mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit
def table(a: Arr, xs: int, ys: int, n: int, x: float) -> float:
    """Linear interpolation in the table ``a[xs : xs + n] -> a[ys : ys + n]`` at ``x``, held at
    both ends; at an inner jump (two equal points) ``x`` on it takes the later value."""
    if x <= a[xs]:
        return float(a[ys])
    if x >= a[xs + n - 1]:
        return float(a[ys + n - 1])
    i = bisect_right(a, xs, n, x) - 1
    return float(
        a[ys + i] + (a[ys + i + 1] - a[ys + i]) * (x - a[xs + i]) / (a[xs + i + 1] - a[xs + i])
    )
