"""The compiled plant core (ebooster_plant/kernels.py, numba) reproduces the pure-Python plant.

``tests/data/plant_reference.npz`` holds traces recorded through ``Plant.tick()``, every truth
field, a few sensor samples and the whole energy account, every 10th tick of three runs; the
first two with the pure-Python step code (HEAD 410a2e9, before the numba port), ``backup``
re-recorded with the compiled code when the closed USVs got their check valve (issue #7: the
MC, at 30 bar when the booster dies there, now feeds the circuit through it; the other two
runs were bit-identical before and after that change):

* ``apply_release``: standstill, a pedal push on top, I* from the test-bench rig once per tick:
  80 bar, 20 bar, release onto the end stop;
* ``abs_mu03``: 20 m/s on mu = 0.3, the rig's current for 100 bar: ABS cycles, pumps run;
* ``backup``: booster dead at 50 ms, 40 bar requested: USVs closed and relieving, HSVs open,
  pumps sucking through the MC.

In all three runs the sensor samples' noisy channels (``current_q``, ``rod_travel``,
``mc_pressure``) were re-recorded when the booster sample moved into the kernel with a fixed
five normal draws per sample (kernels.SAMPLE_NOISE; before, the pedal's draw came and went with
the pedal); every other column of that recording was bit-identical to the one before.

``abs_mu03`` was re-recorded with the pure-Python code (``NUMBA_DISABLE_JIT=1``) when the
body step became implicit in v and took the tyre force the wheel's step used (the standstill
ringing fix); the other two runs, at standstill, were bit-identical before and after.

``apply_release`` was re-recorded (``NUMBA_DISABLE_JIT=1``) when the MC got its cavitation
floor (kernels.hyd_step: the release onto the end stop had pulled it to -0.82 bar gauge, now
-0.80 with a cavity; deviations up to 3.3e-4 of a field's range from 1.07 s on); the other two
runs were bit-identical before and after.

All three are recorded (``NUMBA_DISABLE_JIT=1``) with the drive's clamping anti-windup
(kernels.motor_prepare: a clipped axis does not integrate into the clip).

The port must change the arithmetic at most in the last bits: max |new - ref| per field, over
the largest |ref| of that field, <= 1e-9. Regenerate (only with a plant whose physics you mean
to be the reference) with ``NUMBA_DISABLE_JIT=1 python tests/test_plant_kernels.py --write``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import CONFIG, make_scenario  # noqa: E402
from ebooster_common import paramspec  # noqa: E402
from ebooster_plant.limits import PressureRig  # noqa: E402
from ebooster_plant.params import PlantParams  # noqa: E402
from ebooster_plant.plant import Plant, TickOutput  # noqa: E402

REFERENCE = ROOT / "tests" / "data" / "plant_reference.npz"
EVERY = 10  # record every 10th tick (1 ms ticks)

RUNS: dict[str, dict[str, Any]] = {
    "apply_release": {
        "scenario": {"duration": 1.5, "pedal": [[0.0, 0.0], [0.2, 0.0], [0.4, 150.0], [0.7, 0.0]]},
        "seconds": 1.4,
        "p_ref": lambda t: 80e5 if t < 0.6 else (20e5 if t < 1.0 else 0.0),
    },
    "abs_mu03": {
        "scenario": {"duration": 2.0, "road": {"mu": 0.3, "grade": 0.0}, "ego": {"speed": 20.0}},
        "seconds": 1.5,
        "p_ref": lambda t: 100e5,
    },
    "backup": {
        "scenario": {"duration": 1.0, "faults": [{"t": 0.05, "fault": "booster_failed"}]},
        "seconds": 0.6,
        "p_ref": lambda t: 40e5,
    },
}


def _row(plant: Plant, out: TickOutput) -> dict[str, float]:
    """Every truth field, some sensor samples, the energy account and the hidden states."""
    vals: dict[str, float] = {"t": out.t}
    for key, v in vars(out.truth).items():
        for i, x in enumerate(v if isinstance(v, tuple) else (v,)):
            vals[f"truth.{key}.{i}"] = float(x)
    for key in ("motor_angle", "motor_speed", "current_q", "rod_travel", "mc_pressure"):
        vals[f"sample.{key}"] = float(getattr(out.booster, key))
    vals["sample.abs_active"] = float(out.booster.abs_active)
    vals["sample.backup_active"] = float(out.booster.backup_active)
    vals["sample.drive_state"] = float(out.booster.drive_state)
    for key, x in vars(plant.energy_account()).items():
        vals[f"energy.{key}"] = float(x)
    h, b = plant.hyd, plant.booster
    for i, x in enumerate(h.v_w):
        vals[f"hyd.v_w.{i}"] = float(x)
    for key in ("reservoir_volume", "pump_work", "throttle_loss"):
        vals[f"hyd.{key}"] = float(getattr(h, key))
    for key in ("motor_work", "piston_work", "travel_speed"):
        vals[f"booster.{key}"] = float(getattr(b, key))
    return vals


def trace(params: PlantParams, name: str) -> tuple[list[str], np.ndarray]:
    """(column names, rows) of one run."""
    spec = RUNS[name]
    plant = Plant(params, make_scenario(**spec["scenario"]))
    rig = PressureRig(plant)
    rows: list[dict[str, float]] = []
    for k in range(round(spec["seconds"] / params.sim.state_period)):
        p = spec["p_ref"](plant.t)
        plant.request_pressure(p)
        plant.command_current(rig.current(p))
        out = plant.tick()
        if k % EVERY == EVERY - 1:
            rows.append(_row(plant, out))
    names = list(rows[0])
    return names, np.array([[r[n] for n in names] for r in rows], dtype=np.float64)


def _load_params() -> PlantParams:
    return paramspec.load(PlantParams, CONFIG / "plant.yaml", "plant")


@pytest.mark.parametrize("name", list(RUNS))
def test_compiled_plant_matches_the_pure_python_reference(plant_params, name) -> None:  # type: ignore[no-untyped-def]
    data = np.load(REFERENCE)
    ref, ref_names = data[name], [str(n) for n in data[name + ".names"]]
    names, new = trace(plant_params, name)
    assert names == ref_names
    assert new.shape == ref.shape
    finite = np.isfinite(ref)
    assert np.array_equal(finite, np.isfinite(new))  # e.g. the gap without a lead car
    scale = np.max(np.where(finite, np.abs(ref), 0.0), axis=0)
    diff = np.abs(np.where(finite, new, 0.0) - np.where(finite, ref, 0.0))
    dev = diff.max(axis=0) / np.where(scale > 0, scale, 1.0)
    worst = int(np.argmax(dev))
    assert dev[worst] <= 1e-9, f"{names[worst]}: relative deviation {dev[worst]:.3e}"
    # The runs exercise what they are for (not the trace of a plant at rest).
    col = {n: ref[:, i] for i, n in enumerate(names)}
    if name == "abs_mu03":
        assert col["sample.abs_active"].any() and col["truth.pump_on.0"].any()
        assert col["truth.outlet_open.0"].any()
    elif name == "backup":
        assert col["sample.backup_active"].any() and col["truth.wheel_pressure.0"][-1] > 30e5
    else:
        assert col["truth.mc_pressure.0"].max() > 70e5 and col["energy.end_stop"][-1] > 0.0
        assert col["truth.pedal_force.0"].max() > 100.0


def _state(plant: Plant) -> np.ndarray:
    return np.concatenate(
        [plant.drive.s, plant.booster.s, plant.hyd.s, plant.hyd.f, plant.vehicle.s, plant._acc]
        + [plant.hcu.s, plant.hcu.si]
    )


def test_tick_equals_single_steps_with_offset_event_rates(plant_params) -> None:  # type: ignore[no-untyped-def]
    """``tick()`` runs the inner steps between events in one compiled call; with the ESC logic
    at 0.5 ms and the vehicle at 2 ms (events inside and across ticks), 10 kHz single
    ``step()`` calls must give bit-identical states (the chunking changes no arithmetic)."""
    pp = paramspec.replace_flat(plant_params, {"abs.period": 5e-4, "sim.vehicle_step": 2e-3})
    sc = make_scenario(
        duration=1.0,
        road={"mu": 0.3, "grade": 0.0},
        ego={"speed": 15.0},
        pedal=[[0.0, 0.0], [0.1, 200.0]],
        faults=[{"t": 0.25, "fault": "phase_loss"}],
    )
    a, b = Plant(pp, sc), Plant(pp, sc)
    assert (a._abs_every, a._veh_every, a.steps_per_tick) == (5, 20, 10)
    rig_a, rig_b = PressureRig(a), PressureRig(b)
    for _ in range(300):
        i_ref = rig_a.current(120e5)
        a.command_current(i_ref)
        a.tick()
        b.command_current(rig_b.current(120e5))
        while b._faults and b._faults[0][0] <= b.t:  # what tick() does first
            b.inject_fault(b._faults.pop(0)[1])
        for _ in range(b.steps_per_tick):
            b.step()
        assert a._steps == b._steps and a.t == b.t
    assert np.array_equal(_state(a), _state(b))
    assert (
        a.hcu.state.tolist() == b.hcu.state.tolist() and a.hcu.abs_active
    )  # ABS cycled on mu 0.3
    assert a.fault == b.fault != 0


def main() -> int:
    if "--write" not in sys.argv:
        print(__doc__)
        return 2
    params = _load_params()
    data: dict[str, np.ndarray] = {}
    for name in RUNS:
        names, rows = trace(params, name)
        data[name], data[name + ".names"] = rows, np.array(names)
        print(name, rows.shape, math.fsum(rows[:, 1]))
    REFERENCE.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(REFERENCE, **data)  # type: ignore[arg-type]
    print(REFERENCE, REFERENCE.stat().st_size, "bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
