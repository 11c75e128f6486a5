"""The compiled PV-model adaptation (``pv_adaptation.adaptation_step``, numba, behind
``PvAdaptation``) reproduces the pure-Python Kalman filter it replaced.

``tests/data/pv_adaptation_reference.npz`` holds, for each case below, the inputs of every
sample and what ``PvAdaptation.step`` answered and held after it (changed, scale, offset,
p_ss, p_so, p_oo, updates), recorded with the pure-Python ``PvAdaptation`` just before the
port. The cases: seeded random samples around a circuit 7 % stiffer than the nominal curve
(the nominal plant's ~0.933) with offset, travel noise, outliers beyond the gate, motor speed
above and below ``quasi_static_speed``, pressure below and above ``min_pressure``, valves busy
and untrusted episodes, the rod behind the ports (a new brake's offset uncertainty),
non-finite readings, irregular ``dt`` (0 included) and ``reset`` calls; a scripted run that
pins the scale at ``scale_max`` and the offset at ``offset_max``; a disabled adaptation; a
start from stored values.

The port must give the same bits (the same arithmetic in the same order). Regenerate (only
with an adaptation whose behaviour you mean to be the reference) with
``python tests/test_pv_adaptation_kernel.py --write``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import CONFIG  # noqa: E402
from ebooster_common import paramspec  # noqa: E402
from ebooster_control.cascade import ControllerParams, interp  # noqa: E402
from ebooster_control.monitor import MonitorConfig  # noqa: E402
from ebooster_control.pv_adaptation import PvAdaptation, PvAdaptationParams  # noqa: E402

REFERENCE = ROOT / "tests" / "data" / "pv_adaptation_reference.npz"
#: Inputs per sample: dt, rod travel, pressure, motor speed, valves busy, trusted, reset
#: before the step.
INPUTS = ("dt", "rod_travel", "pressure", "motor_speed", "valves_busy", "trusted", "reset")
OUTPUTS = ("changed", "scale", "offset", "p_ss", "p_so", "p_oo", "updates")
N = 8000


def _params(**changes: object) -> tuple[PvAdaptationParams, tuple[float, ...], tuple[float, ...]]:
    path = CONFIG / "pressure_controller.yaml"
    mp = paramspec.load(MonitorConfig, path, "pressure_controller").monitor
    n = paramspec.load(ControllerParams, path, "pressure_controller").nominal
    ap = paramspec.replace_flat(mp.adaptation, changes) if changes else mp.adaptation
    return ap, n.pv_travel, n.pv_pressure


def _random_inputs(
    seed: int, pv_y: tuple[float, ...], pv_p: tuple[float, ...], scale: float, offset: float
) -> np.ndarray:
    """``N`` samples: braking episodes at random levels on the curve (scale, offset) with
    noise and the disturbances of the module docstring."""
    rng = np.random.default_rng(seed)
    x = np.zeros((N, len(INPUTS)))
    y0 = pv_y[0]
    level, busy, untrusted, fast = 30e5, 0, 0, 0
    for k in range(N):
        if rng.random() < 0.004:  # a new level: release (behind the ports) or a brake
            level = 0.0 if rng.random() < 0.25 else rng.uniform(2e5, 120e5)
        if rng.random() < 0.0005:
            busy = int(rng.integers(50, 400))
        if rng.random() < 0.0003:
            untrusted = int(rng.integers(20, 200))
        if rng.random() < 0.003:
            fast = int(rng.integers(5, 60))
        p = max(0.0, level + rng.normal(0.0, 0.05e5))
        y = y0 + offset + scale * (interp(p, pv_p, pv_y) - y0) + rng.normal(0.0, 5e-6)
        if level == 0.0:
            y = y0 - rng.uniform(0.0, 0.001)  # behind the ports
        if rng.random() < 0.01:
            y += rng.choice((-1.0, 1.0)) * rng.uniform(2e-4, 1e-3)  # beyond the gate
        w = rng.normal(0.0, 5.0) + (rng.uniform(50.0, 300.0) if fast else 0.0)
        dt = 1e-3
        r = rng.random()
        if r < 0.002:
            dt = 0.0
        elif r < 0.02:
            dt = rng.uniform(0.2e-3, 3e-3)
        row = [dt, y, p, w, float(busy > 0), float(untrusted == 0), 0.0]
        if rng.random() < 0.001:
            row[int(rng.integers(1, 4))] = rng.choice((np.nan, np.inf, -np.inf))
        if rng.random() < 0.0002:
            row[6] = 1.0
        x[k] = row
        busy, untrusted, fast = max(busy - 1, 0), max(untrusted - 1, 0), max(fast - 1, 0)
    return x


def _scripted_inputs(pv_y: tuple[float, ...], pv_p: tuple[float, ...]) -> np.ndarray:
    """A curve far outside the bounds (scale 3, offset 5 mm): scale and offset end at them."""
    x = np.zeros((N // 4, len(INPUTS)))
    y0 = pv_y[0]
    for k in range(len(x)):
        p = (10.0 + 70.0 * ((k // 200) % 2)) * 1e5
        y = y0 + 5e-3 + 3.0 * (interp(p, pv_p, pv_y) - y0)
        x[k] = [1e-3, y, p, 0.0, 0.0, 1.0, float(k == len(x) - 500)]
    return x


def cases() -> dict[str, tuple[dict[str, object], np.ndarray]]:
    _, pv_y, pv_p = _params()
    return {
        "random": ({}, _random_inputs(1, pv_y, pv_p, 0.933, 0.2e-3)),
        "random_soft": ({}, _random_inputs(2, pv_y, pv_p, 1.12, -0.3e-3)),
        "bounded": ({"gate": 100.0}, _scripted_inputs(pv_y, pv_p)),
        "disabled": ({"enabled": False}, _random_inputs(3, pv_y, pv_p, 0.9, 0.0)[: N // 4]),
        "stored": (
            {"initial_scale": 0.95, "initial_offset": 1e-4},
            _random_inputs(4, pv_y, pv_p, 0.933, 0.0)[: N // 2],
        ),
    }


def trace(changes: dict[str, object], x: np.ndarray) -> np.ndarray:
    ap, pv_y, pv_p = _params(**changes)
    a = PvAdaptation(ap, pv_y, pv_p)
    out = np.zeros((len(x), len(OUTPUTS)))
    for k, (dt, y, p, w, busy, trusted, reset) in enumerate(x.tolist()):
        if reset:
            a.reset()
        changed = a.step(dt, y, p, w, bool(busy), bool(trusted))
        out[k] = (changed, a.scale, a.offset, a.p_ss, a.p_so, a.p_oo, a.updates)
    return out


@pytest.mark.parametrize("name", list(cases()))
def test_compiled_adaptation_matches_the_python_reference(name: str) -> None:
    ref = np.load(REFERENCE)
    changes, _ = cases()[name]
    x = ref[f"{name}_inputs"]
    new, old = trace(changes, x), ref[f"{name}_outputs"]
    for j, col in enumerate(OUTPUTS):
        bad = np.flatnonzero(new[:, j] != old[:, j])
        assert bad.size == 0, f"{col}: first difference at sample {bad[:1]}"
    # The cases go where they are meant to: learning, held, bounded.
    if name.startswith("random"):
        assert 100 < old[:, 6].max() < 800 and (x[:, 4] != 0).any() and np.isnan(x).any()
    if name == "bounded":
        p = _params(gate=100.0)[0]
        assert (old[-501, 1], old[-501, 2]) == (p.scale_max, p.offset_max)
    if name == "disabled":
        assert old[-1, 6] == 0 and (old[:, 1] == 1.0).all()


def main() -> int:
    if "--write" not in sys.argv:
        print(__doc__)
        return 2
    data: dict[str, np.ndarray] = {}
    for name, (changes, x) in cases().items():
        data[f"{name}_inputs"] = x
        data[f"{name}_outputs"] = out = trace(changes, x)
        print(name, x.shape, "updates", out[-1, 6], "scale", out[-1, 1], "offset", out[-1, 2])
    REFERENCE.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(REFERENCE, **data)  # type: ignore[arg-type]
    print(REFERENCE.relative_to(ROOT), REFERENCE.stat().st_size, "bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
