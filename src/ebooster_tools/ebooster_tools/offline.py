"""The whole graph's cores in one process, no DDS: plant, inverse model, pressure controller,
ACC planner and emergency brake (when the scenario enables them) and the scenario's open-loop
commands, each at the rate its node runs at.

Timing mirrors the graph: the controller answers each booster sample and the plant applies the
answer on its next tick (one sample of transport delay, as over DDS); the inverse model runs at
100 Hz, the ACC and the emergency brake at their ``rate`` on the newest vehicle state and radar
samples, the open-loop commands at 50 Hz (as command_player).

    python -m ebooster_tools.offline SCENARIO   (prints the figures and the limits' verdicts;
                                                exit status 1 when a limit is broken)
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acc_planner.emergency import EmergencyBrake, EmergencyParams
from acc_planner.planner import AccParams, AccPlanner, Ego, Radar
from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_control.cascade import ControllerInput, ControllerParams, PressureController
from ebooster_control.inverse_model import (
    SOURCE_ACC,
    SOURCE_EMERGENCY,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
    InverseModelParams,
)
from ebooster_plant import kernels as kn
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import BoosterSample, Plant, record
from ebooster_plant.world import Profile
from ebooster_tools import acc_metrics

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Trace:
    """What ``figures`` and the plots need, one value per 1 ms tick."""

    t: Array
    speed: Array
    accel: Array
    gap: Array  # inf: no lead
    lead_speed: Array
    p_target: Array
    p_wheel: Array  # front left
    decel_cmd: Array  # the ACC's or the scenario's [m/s^2]
    position: Array  # ego position [m]
    takeover: NDArray[np.bool_]  # ACC takeover request
    decel_emergency: Array  # emergency request [m/s^2]

    @classmethod
    def from_rows(cls, rows: list[tuple[float, ...]]) -> Trace:
        """From one tuple per tick, its values in field order."""
        names = [f.name for f in fields(cls)]
        table = np.array(rows, dtype=np.float64).reshape(len(rows), len(names))
        cols: dict[str, Any] = dict(zip(names, np.ascontiguousarray(table.T)))
        cols["takeover"] = cols["takeover"] != 0.0
        return cls(**cols)


def controller_input(target: float, mode: int, b: BoosterSample) -> ControllerInput:
    """The pressure controller's input from a booster sample, as its node builds it from
    /ebooster/state: target pressure [Pa] and mode, and the sensors."""
    return record(
        ControllerInput,
        target_pressure=target,
        target_mode=mode,
        mc_pressure=b.mc_pressure,
        motor_angle=b.motor_angle,
        motor_speed=b.motor_speed,
        pedal_travel=b.pedal_travel,
        rod_travel=b.rod_travel,
        abs_active=b.abs_active,
        drive_state=b.drive_state,
    )


def load_configs(
    config: Path,
) -> tuple[PlantParams, ControllerParams, InverseModelParams, AccParams]:
    return (
        paramspec.load(PlantParams, config / "plant.yaml", "plant"),
        paramspec.load(
            ControllerParams, config / "pressure_controller.yaml", "pressure_controller"
        ),
        paramspec.load(InverseModelParams, config / "inverse_model.yaml", "inverse_model"),
        paramspec.load(AccParams, config / "acc_planner.yaml", "acc_planner"),
    )


def run(
    sc: scenario_mod.Scenario,
    config: Path,
    plant_params: PlantParams | None = None,
    ctrl_params: ControllerParams | None = None,
) -> Trace:
    pp, cp, ip, ap = load_configs(config)
    pp = plant_params or pp
    cp = ctrl_params or cp
    if sc.acc_enabled:
        ap = paramspec.replace_flat(ap, {"set_speed": sc.set_speed, "time_gap": sc.time_gap})
    plant = Plant(pp, sc)
    ctrl = PressureController(cp)
    inv = BrakeRequestManager(ip)
    acc = AccPlanner(ap) if sc.acc_enabled else None
    ep = paramspec.load(EmergencyParams, config / "emergency_brake.yaml", "emergency_brake")
    aeb = EmergencyBrake(ep) if sc.emergency_enabled else None
    cmds = Profile(sc.commands) if sc.commands else None
    period = pp.sim.state_period
    inv_every = round(0.01 / period)
    acc_every = round(1.0 / ap.rate / period)
    aeb_every = round(1.0 / ep.rate / period)
    cmd_every = round(0.02 / period)
    decel = decel_aeb = p_target = 0.0
    takeover = False
    n = round(sc.duration / period)
    rows: list[tuple[float, ...]] = [()] * n  # the trace, one tuple per tick
    target = None
    ego: Ego | None = None
    veh_s, hyd_s, world = plant.vehicle.s, plant.hyd.s, plant.world
    out = plant.tick_samples()
    pending = 0.0
    for k in range(1, n + 1):
        t = out.t
        plant.command_current(pending)
        if out.vehicle is not None:
            v = out.vehicle
            ego = Ego(v.speed, v.acceleration, v.grade)
            inv.set_vehicle(v.speed, v.grade, v.acceleration, pp.sim.vehicle_period, v.wheel_speed)
        if out.radar is not None:
            r = out.radar
            if acc is not None:
                acc.observe(t, Radar(r.valid, r.track_id, r.range, r.range_rate))
            if aeb is not None:
                aeb.observe(t, r.valid, r.track_id, r.range, r.range_rate)
        if acc is not None and ego is not None and k % acc_every == 0:
            a = acc.step(t, 1.0 / ap.rate, ego)
            inv.submit(t, t, a.deceleration, SOURCE_ACC, "acc", None)
            plant.command_drive(a.drive_torque)
            decel, takeover = a.deceleration, a.takeover_request
        if aeb is not None and ego is not None and k % aeb_every == 0:
            e = aeb.step(t, 1.0 / ep.rate, ego.speed)
            decel_aeb = e.deceleration
            if e.publish:
                inv.submit(t, t, e.deceleration, SOURCE_EMERGENCY, "aeb", e.jerk_limit)
        if cmds is not None and k % cmd_every == 0:
            playing = t <= sc.commands[-1][0]
            d_ext = max(0.0, cmds(t)) if playing else 0.0
            if playing:
                inv.submit(t, t, d_ext, SOURCE_EXTERNAL, "scenario", None)
            if acc is None:
                decel = d_ext
        if k % inv_every == 0:
            target = inv.step(t, 0.01)
            p_target = target.pressure
            plant.request_pressure(p_target if target.mode else 0.0)
        o = ctrl.step(
            period, controller_input(p_target, target.mode if target else 0, out.booster)
        )
        pending = o.current_ref
        out = plant.tick_samples()
        t = out.t
        x = veh_s.item(kn.V_X)
        gap, lead_speed = world.lead_gap(t, x)
        rows[k - 1] = (
            t,
            veh_s.item(kn.V_V),
            veh_s.item(kn.V_A),
            gap,
            lead_speed,
            p_target,
            hyd_s.item(kn.H_PW),
            decel,
            x,
            takeover,
            decel_aeb,
        )
    return Trace.from_rows(rows)


def figures(sc: scenario_mod.Scenario, tr: Trace, config: Path) -> dict[str, acc_metrics.Figure]:
    """The scenario figures of an offline run (``acc_metrics.figures`` on the trace)."""
    ap = paramspec.load(AccParams, config / "acc_planner.yaml", "acc_planner")
    acc = sc.acc_enabled
    return acc_metrics.figures(
        tr.t,
        tr.speed,
        gap=tr.gap if sc.vehicles else None,
        lead_speed=tr.lead_speed if sc.vehicles else None,
        accel=tr.accel,
        decel_cmd=tr.decel_cmd if sc.commands and not acc else None,
        position=tr.position,
        takeover=tr.takeover if acc else None,
        emergency=tr.decel_emergency if sc.emergency_enabled else None,
        p_target=tr.p_target,
        p_wheel=tr.p_wheel,
        set_speed=sc.set_speed if acc else math.nan,
        time_gap=sc.time_gap if acc else math.nan,
        standstill_distance=ap.standstill_distance if acc else math.nan,
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Run a scenario offline (no DDS)")
    ap.add_argument("scenario")
    ap.add_argument("--config", type=Path, default=Path("config"))
    ns = ap.parse_args(argv)
    sc = scenario_mod.load(scenario_mod.find(ns.scenario, ns.config))
    tr = run(sc, ns.config)
    figs = figures(sc, tr, ns.config)
    print(f"{sc.name}:")
    for k, x in figs.items():
        if x is not None:
            print(f"  {k:24s} {acc_metrics.format_figure(x)}")
    verdicts = acc_metrics.check(figs, sc.limits, bool(sc.vehicles))
    for v in verdicts:
        val = "-" if v.value is None else f"{v.value:.3g}"
        print(f"  {'PASS' if v.ok else 'FAIL'} {v.key} = {val} ({v.sense} {v.bound:g})")
    return 0 if all(v.ok for v in verdicts) else 1


if __name__ == "__main__":
    raise SystemExit(main())
