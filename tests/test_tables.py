"""ebooster_common.tables: the compiled piecewise-linear tables (the controller's PV curve and
gain schedule, the other cars' speed profiles)."""

from __future__ import annotations

import bisect

import numpy as np
import pytest

from ebooster_common.tables import bisect_right, table


def test_a_table_interpolates_holds_its_ends_and_jumps_at_equal_points() -> None:
    # Points (0, 1, 1, 3) at a[1:5], values (10, 20, 40, 50) at a[5:9]; a[0] is not the table's.
    a = np.array([99.0, 0.0, 1.0, 1.0, 3.0, 10.0, 20.0, 40.0, 50.0])
    assert table(a, 1, 5, 4, -1.0) == 10.0
    assert table(a, 1, 5, 4, 0.5) == 15.0
    assert table(a, 1, 5, 4, 1.0) == 40.0  # on the jump: the later value
    assert table(a, 1, 5, 4, 2.0) == 45.0
    assert table(a, 1, 5, 4, 7.0) == 50.0
    assert table(np.array([2.0, 5.0]), 0, 1, 1, 0.0) == table(np.array([2.0, 5.0]), 0, 1, 1, 9.0)


def test_bisect_and_interpolation_agree_with_python_and_numpy() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(2, 12))
        xs = np.sort(rng.uniform(-5.0, 5.0, n))
        ys = rng.normal(size=n)
        a = np.concatenate([xs, ys])
        for x in rng.uniform(-6.0, 6.0, 20):
            assert bisect_right(a, 0, n, x) == bisect.bisect_right(list(xs), x)
            assert table(a, 0, n, n, x) == pytest.approx(np.interp(x, xs, ys), abs=1e-12)
