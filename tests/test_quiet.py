"""A quiet actuator (issue 16's goals on the offline cores, no ROS): the pressure loop under a
slowly moving 100 Hz request stream with the small command-to-command noise an ACC request
keeps after shaping does not reverse the motor or chatter, and the inverse model shapes a
noisy comfort stream but passes an emergency request unshaped."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import CONFIG
from ebooster_common import paramspec
from ebooster_common.scenario import parse
from ebooster_control.cascade import DRIVE_OK, ControllerParams, PressureController
from ebooster_control.inverse_model import (
    SOURCE_ACC,
    SOURCE_EMERGENCY,
    BrakeRequestManager,
    InverseModelParams,
)
from ebooster_control.monitor import (
    MonitorConfig,
    MonitorParams,
    PlausibilityMonitor,
    supervised_step,
)
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import Plant
from ebooster_tools import actuator_metrics as am
from ebooster_tools.offline import controller_input

DURATION = 4.0
#: The quiet pieces of the cascade, off: the controller without them.
QUIET_OFF = {
    "gains.estimate_time_constant": 0.0,
    "gains.position_band": 0.0,
    "limits.approach_time": 0.0,
}


def request(t: float) -> float:
    """8 bar from 0.2 s, falling at 0.5 bar/s from 1 s, with +-0.01 bar from one 10 ms sample
    to the next (a fixed sequence)."""
    if t < 0.2:
        return 0.0
    k = int(t * 100)
    noise = 1e3 * math.sin(12.9898 * k)  # a fixed pseudo-random sequence
    return 8e5 - 0.5e5 * max(0.0, t - 1.0) + noise


def quiet_figures(pp: PlantParams, cp: ControllerParams, mp: MonitorParams) -> dict[str, float]:
    sc = parse(
        {
            "duration": DURATION,
            "road": {"mu": 1.0, "grade": 0.0},
            "ego": {"speed": 0.0},
            "acc": {"enabled": False, "set_speed": 0.0, "time_gap": 1.8},
        },
        "quiet",
    )
    plant = Plant(pp, sc)
    ctrl = PressureController(cp)
    mon = PlausibilityMonitor(mp, cp.nominal)
    n = round(DURATION / 1e-3)
    t, cur, w, wheel = (np.zeros(n) for _ in range(4))
    out = plant.tick()
    pending, target = 0.0, 0.0
    for k in range(n):
        plant.command_current(pending)
        if k % 10 == 0:
            target = request(out.t) if out.booster.drive_state == DRIVE_OK else 0.0
        b = out.booster
        o, _ = supervised_step(
            ctrl,
            mon,
            1e-3,
            controller_input(target, 1 if target > 0 else 0, b),
            b.current_q,
            out.t,
        )
        pending = o.current_ref
        out = plant.tick()
        t[k], cur[k], wheel[k] = out.t, o.current_ref, out.truth.wheel_pressure[0]
        w[k] = plant.booster.motor_speed
    after = (t > 1.2) & (wheel > am.BRAKING_PRESSURE)  # the slow fall, settled
    return {
        "hf": am.highpass_rms(t, cur, after, am.CHATTER_CUTOFF),
        "reversals": am.per_second(t, am.reversal_flags(w), after),
        "error": float(
            np.sqrt(np.mean((wheel[after] - np.array([request(x) for x in t[after]])) ** 2))
        ),
    }


def test_the_loop_is_quiet_under_a_slowly_moving_stream(
    plant_params: PlantParams, ctrl_params: ControllerParams
) -> None:
    monitor_params = paramspec.load(
        MonitorConfig, CONFIG / "pressure_controller.yaml", "pressure_controller"
    ).monitor
    new = quiet_figures(plant_params, ctrl_params, monitor_params)
    assert new["hf"] <= 1.5  # [A] issue 16: I* above 10 Hz
    assert new["reversals"] <= 2.0  # [1/s]
    assert new["error"] <= 0.1e5  # and it still follows the request
    old = quiet_figures(
        plant_params, paramspec.replace_flat(ctrl_params, QUIET_OFF), monitor_params
    )
    assert old["reversals"] > 2.0  # without the quiet pieces the rotor hunts


def shaped_targets(ip: InverseModelParams, source: int, jerk: float | None) -> np.ndarray:
    inv = BrakeRequestManager(ip)
    inv.set_vehicle(20.0, 0.0, -1.0, 0.01)
    rng = np.random.default_rng(2)
    out = []
    d = 1.0
    for k in range(300):
        now = k * 0.01
        if k % 2 == 0:  # 50 Hz, +-0.03 m/s^2 from one command to the next
            d = 1.0 + 0.03 * rng.standard_normal()
            inv.submit(now, now, d, source, "acc" if source == SOURCE_ACC else "aeb", jerk)
        inv.set_vehicle(20.0, 0.0, -1.0, 0.01)
        out.append(inv.step(now, 0.01).pressure)
    return np.array(out[100:])


def test_the_inverse_model_shapes_a_comfort_stream_not_an_emergency(
    inv_params: InverseModelParams,
) -> None:
    # eq. (12) alone: no feedback correction, no effectiveness estimate
    plain = {"feedback.integral_gain": 0.0, "estimation.enabled": False}
    on = paramspec.replace_flat(inv_params, plain)
    off = paramspec.replace_flat(inv_params, {**plain, "arbitration.shaping_time": 0.0})
    shaped = shaped_targets(on, SOURCE_ACC, None)
    raw = shaped_targets(off, SOURCE_ACC, None)
    t = np.arange(raw.size, dtype=np.float64) * 0.01
    every = np.ones(raw.size, dtype=bool)

    def hf(p: np.ndarray) -> float:  # the target above 10 Hz [Pa RMS]
        return am.highpass_rms(t, p - p[0], every, am.CHATTER_CUTOFF)

    assert hf(shaped) < 0.3 * hf(raw)
    assert np.mean(shaped) == pytest.approx(np.mean(raw), rel=0.02)
    aeb = shaped_targets(on, SOURCE_EMERGENCY, 50.0)
    assert np.array_equal(aeb, shaped_targets(off, SOURCE_EMERGENCY, 50.0))
