"""The compiled pressure controller (ebooster_control/cascade_kernel.py, numba) reproduces the
pure-Python one it replaced.

``tests/data/controller_reference.npz`` holds, for each case below, every output field and the
loop states after every 5th step of ``PressureController`` (1 kHz, 1 s), recorded with the
pure-Python cascade.py and pid.py just before the port (with the online PV model and the
feed-forward lead of issue #4). The cases close the loop over a toy rod and circuit
(``_Rig``: the rod follows the position reference with a lag, a circuit 10 % stiffer than the
controller's nominal PV curve, seeded sensor noise and 12-bit steps), so that every branch
runs with the state it would have in a car: steps up and down to rest, a 100 Hz sine stream
(the extrapolation), ABS holding, the HCU backup's take-over and a learned travel offset,
non-finite inputs and drive faults, the driver's pedal alone and blended with a request, the
hold mode, the PV model adapted while braking, the baseline (no feed-forward, no
compensation, no scheduling) and a parameter swap in the middle of a run.

The port must give the same numbers: max |new - ref| per column, over the largest |ref| of
that column, <= 1e-12 (the arithmetic is the same, in the same order; measured: 0, every
column bit for bit). Regenerate (only with a controller whose behaviour you mean to be the
reference) with ``python tests/test_controller_kernel.py --write``.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import CONFIG  # noqa: E402
from ebooster_common import paramspec  # noqa: E402
from ebooster_control import cascade_kernel as ck  # noqa: E402
from ebooster_control.cascade import (  # noqa: E402
    DRIVE_FAULT,
    DRIVE_OK,
    MODE_ABS,
    MODE_BLENDED,
    MODE_FAULT,
    MODE_HOLD,
    MODE_IDLE,
    MODE_PASSIVE,
    TARGET_ACTIVE,
    TARGET_HOLD,
    TARGET_RELEASE,
    ControllerInput,
    ControllerOutput,
    ControllerParams,
    PressureController,
    interp,
)

REFERENCE = ROOT / "tests" / "data" / "controller_reference.npz"
DT = 1e-3
EVERY = 5  # record every 5th step
OUTPUTS = [f.name for f in dataclasses.fields(ControllerOutput) if f.name != "fault"]
COLUMNS = [*OUTPUTS, "fault", "p_ref", "pid_output", "speed_integral", "travel_offset"]
COLUMNS += ["pv_scale", "pv_offset"]


@dataclasses.dataclass
class Event:
    """What a case does at one step besides the sensors: the request and the driver."""

    target: float = 0.0  # [Pa]
    mode: int = TARGET_ACTIVE
    pedal: float = 0.0  # input-rod travel past the output rod [m] (0: no driver)
    abs_active: bool = False
    drive: int = DRIVE_OK
    nan: str = ""  # an input field made non-finite
    action: Callable[[PressureController], None] | None = None


class _Rig:
    """A toy rod and circuit: the rod follows the position reference (first order, 5 ms),
    the pressure is the nominal PV curve's, 10 % stiffer, with seeded noise and 12-bit steps."""

    def __init__(self, ctrl: PressureController, seed: int) -> None:
        self.ctrl = ctrl
        self.nom = ctrl.p.nominal
        self.y = 0.0
        self.v = 0.0
        self.rng = np.random.default_rng(seed)

    def sample(self, e: Event) -> ControllerInput:
        n = self.nom
        p = 1.1 * interp(self.y, n.pv_travel, n.pv_pressure) if self.y > n.pv_travel[0] else 0.0
        noise = self.rng.standard_normal(2)
        p_meas = round((p + 0.03e5 * noise[0]) / 0.06e5) * 0.06e5
        values = {
            "target_pressure": e.target,
            "target_mode": e.mode,
            "mc_pressure": p_meas,
            "motor_angle": self.y * self.ctrl.n,
            "motor_speed": self.v * self.ctrl.n,
            "pedal_travel": self.y + e.pedal if e.pedal > 0.0 else 0.0,
            "rod_travel": self.y + 2e-6 * noise[1],
            "abs_active": e.abs_active,
            "drive_state": e.drive,
        }
        if e.nan:
            values[e.nan] = math.nan
        return ControllerInput(**values)  # type: ignore[arg-type]

    def follow(self, out: ControllerOutput) -> None:
        y_new = max(0.0, self.y + (out.position_ref - self.y) * DT / 5e-3)
        self.v = (y_new - self.y) / DT
        self.y = y_new


def _steps(t: float) -> Event:
    target = 50e5 if t < 0.4 else (20e5 if t < 0.7 else (80e5 if t < 0.9 else 0.0))
    return Event(target=target, mode=TARGET_ACTIVE if target > 0.0 else TARGET_RELEASE)


def _sine(t: float) -> Event:
    held = math.floor(t / 0.01) * 0.01  # the inverse model's 100 Hz stream
    return Event(target=max(0.0, 30e5 + 25e5 * math.sin(2.0 * math.pi * 2.0 * held)))


def _abs(t: float) -> Event:
    return Event(target=80e5 if t < 0.8 else 10e5, abs_active=0.3 <= t < 0.6)


def _takeover(t: float) -> Event:
    # The drive off (the HCU backup brakes 40 bar), back at 0.3 s: the monitor's take-over,
    # a surplus travel offset learned at 0.45 s, the learning done at 0.6 s.
    drive = DRIVE_FAULT if 0.1 <= t < 0.3 else DRIVE_OK
    action = None
    if abs(t - 0.3) < DT / 2:
        action = lambda c: (c.take_over(40e5), c.set_travel_offset(0.0, True))  # noqa: E731
    elif abs(t - 0.45) < DT / 2:
        action = lambda c: c.set_travel_offset(-0.6e-3, True)  # noqa: E731
    elif abs(t - 0.6) < DT / 2:
        action = lambda c: c.set_travel_offset(-0.6e-3, False)  # noqa: E731
    return Event(target=40e5, drive=drive, action=action)


def _faults(t: float) -> Event:
    k = round(t / DT)
    nan = {120: "mc_pressure", 121: "target_pressure", 300: "rod_travel", 301: "motor_angle"}
    drive = DRIVE_FAULT if 500 <= k < 520 else DRIVE_OK
    return Event(target=60e5, nan=nan.get(k, ""), drive=drive)


def _driver(t: float) -> Event:
    pedal = 1.5e-3 if 0.1 <= t < 0.5 else (0.8e-3 if 0.5 <= t < 0.8 else 0.0)
    return Event(target=30e5 if t >= 0.35 else 0.0, pedal=pedal)


def _hold(t: float) -> Event:
    return Event(target=45e5, mode=TARGET_HOLD if t >= 0.3 else TARGET_ACTIVE)


def _pv_model(t: float) -> Event:
    # The PV model adapted twice while braking (pv_adaptation.py's updates, bumpless).
    action = None
    if abs(t - 0.3) < DT / 2:
        action = lambda c: c.set_pv_model(1.08, 0.2e-3)  # noqa: E731
    elif abs(t - 0.6) < DT / 2:
        action = lambda c: c.set_pv_model(0.95, -0.1e-3)  # noqa: E731
    return Event(target=60e5 if t < 0.8 else 30e5, action=action)


def _reconfigure(params: ControllerParams) -> Callable[[float], Event]:
    soft = paramspec.replace_flat(params, {"gains.pressure_kp": 0.5 * params.gains.pressure_kp})

    def case(t: float) -> Event:
        action = None
        if abs(t - 0.35) < DT / 2:
            action = lambda c: c.configure(soft)  # noqa: E731
        return Event(target=70e5 if t < 0.6 else 25e5, action=action)

    return case


def baseline(params: ControllerParams) -> ControllerParams:
    off = {f"features.{k}": False for k in paramspec.to_flat(params.features)}
    return paramspec.replace_flat(params, off)


#: The pieces added after the port (issue 16: the fused pressure estimate, the position
#: hysteresis at rest, the gentle approach of small goal changes), off: the reference is the
#: ported controller.
AFTER_PORT = {
    "gains.estimate_time_constant": 0.0,
    "gains.position_band": 0.0,
    "limits.approach_time": 0.0,
}


def cases(
    params: ControllerParams,
) -> dict[str, tuple[ControllerParams, Callable[[float], Event]]]:
    params = paramspec.replace_flat(params, AFTER_PORT)
    return {
        "steps": (params, _steps),
        "sine": (params, _sine),
        "abs": (params, _abs),
        "takeover": (params, _takeover),
        "faults": (params, _faults),
        "driver": (params, _driver),
        "hold": (params, _hold),
        "pv_model": (params, _pv_model),
        "reconfigure": (params, _reconfigure(params)),
        "baseline": (baseline(params), _steps),
    }


def trace(params: ControllerParams, case: Callable[[float], Event], seed: int) -> np.ndarray:
    """One row per ``EVERY`` steps (``COLUMNS``; ``fault``: 1 when the output names a fault)."""
    ctrl = PressureController(params)
    rig = _Rig(ctrl, seed)
    rows = []
    for k in range(1000):
        e = case(k * DT)
        if e.action is not None:
            e.action(ctrl)
        out = ctrl.step(DT, rig.sample(e))
        rig.follow(out)
        vals = [float(getattr(out, f)) for f in OUTPUTS]
        vals += [float(bool(out.fault)), ctrl.p_ref, ctrl.pid.output]
        vals += [ctrl.speed_pi.integral, ctrl.travel_offset, ctrl.pv_scale, ctrl.pv_offset]
        if k % EVERY == EVERY - 1:
            rows.append(vals)
    return np.array(rows, dtype=np.float64)


def _params() -> ControllerParams:
    return paramspec.load(
        ControllerParams, CONFIG / "pressure_controller.yaml", "pressure_controller"
    )


@pytest.mark.parametrize("name", list(cases(_params())))
def test_compiled_controller_matches_the_python_reference(ctrl_params, name) -> None:  # type: ignore[no-untyped-def]
    data = np.load(REFERENCE)
    assert [str(c) for c in data["columns"]] == COLUMNS
    params, case = cases(ctrl_params)[name]
    new = trace(params, case, seed=len(name))
    ref = data[name]
    assert new.shape == ref.shape
    scale = np.max(np.abs(ref), axis=0)
    dev = np.max(np.abs(new - ref), axis=0) / np.where(scale > 0, scale, 1.0)
    worst = int(np.argmax(dev))
    assert dev[worst] <= 1e-12, f"{COLUMNS[worst]}: relative deviation {dev[worst]:.3e}"
    # The case runs what it is for (the reference is not a controller at rest).
    mode = ref[:, COLUMNS.index("mode")]
    want = {
        "steps": MODE_IDLE,
        "abs": MODE_ABS,
        "faults": MODE_FAULT,
        "takeover": MODE_FAULT,
        "driver": MODE_PASSIVE,
        "hold": MODE_HOLD,
    }
    if name in want:
        assert (mode == want[name]).any()
    if name == "driver":
        assert (mode == MODE_BLENDED).any()
    if name == "takeover":
        assert ref[:, COLUMNS.index("travel_offset")].min() < 0.0
    if name == "pv_model":
        assert set(ref[:, COLUMNS.index("pv_scale")]) == {1.0, 1.08, 0.95}
    assert ref[:, COLUMNS.index("pressure_ref")].max() > 20e5


def test_the_pv_model_is_the_nominal_curve_scaled_beyond_the_ports(ctrl_params) -> None:  # type: ignore[no-untyped-def]
    """The PV model (cascade_kernel.curve_travel, curve_pressure): through the table's points
    nominal; adapted, the port point moves by the offset and the travel beyond it scales;
    held beyond the table; the pressure inverts the travel; on a table of its own
    (cascade_kernel.pv_travel, pv_pressure: the plausibility monitor's) the same curve."""
    n = ctrl_params.nominal
    ys, ps = n.pv_travel, n.pv_pressure
    own = np.array(ys + ps)
    ctrl = PressureController(ctrl_params)
    for y, p in zip(ys, ps):
        assert ctrl.travel_for(p) == y and ctrl.pressure_for(y) == p
    inside = np.linspace(ps[0], ps[-1], 97)[1:-1]
    nominal = [ctrl.travel_for(p) for p in inside]
    for scale, offset in ((1.12, 0.3e-3), (0.9, -0.2e-3)):
        ctrl.set_pv_model(scale, offset)
        port = ys[0] + offset
        for p, y_nom in zip(inside, nominal):
            y = ctrl.travel_for(p)
            assert y - port == pytest.approx(scale * (y_nom - ys[0]), rel=1e-12)
            assert ctrl.pressure_for(y) == pytest.approx(p, rel=1e-9)
            assert y == ck.pv_travel(own, scale, offset, p)
            assert ctrl.pressure_for(y) == ck.pv_pressure(own, scale, offset, y)
        assert ctrl.travel_for(ps[0] - 5e5) == ctrl.travel_for(ps[0]) == port
        top = ctrl.travel_for(ps[-1])
        assert ctrl.travel_for(1.2 * ps[-1]) == top
        assert top == pytest.approx(port + scale * (ys[-1] - ys[0]), rel=1e-12)
        assert ctrl.pressure_for(port - 1e-3) == ps[0] and ctrl.pressure_for(top + 1e-3) == ps[-1]


def main() -> int:
    if "--write" not in sys.argv:
        print(__doc__)
        return 2
    params = _params()
    data: dict[str, np.ndarray] = {"columns": np.array(COLUMNS)}
    for name, (p, case) in cases(params).items():
        data[name] = trace(p, case, seed=len(name))
        print(name, data[name].shape, math.fsum(data[name][:, 0]))
    REFERENCE.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(REFERENCE, **data)  # type: ignore[arg-type]
    print(REFERENCE, REFERENCE.stat().st_size, "bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
