"""The whole graph's cores in one process, no DDS: plant, inverse model, pressure controller and
ACC planner (or the scenario's open-loop commands), each at the rate its node runs at.

Timing mirrors the graph: the controller answers each booster sample and the plant applies the
answer on its next tick (one sample of transport delay, as over DDS); the inverse model runs at
100 Hz, the ACC at its ``rate`` on the newest vehicle state and radar samples.

    python -m ebooster_tools.offline SCENARIO   (prints the figures)
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path

from acc_planner.planner import AccParams, AccPlanner, Ego, Radar
from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_control.cascade import ControllerInput, ControllerParams, PressureController
from ebooster_control.inverse_model import (
    SOURCE_ACC,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
    InverseModelParams,
)
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import Plant
from ebooster_plant.world import Profile


@dataclass
class Trace:
    t: list[float] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)
    accel: list[float] = field(default_factory=list)
    gap: list[float] = field(default_factory=list)
    lead_speed: list[float] = field(default_factory=list)
    p_target: list[float] = field(default_factory=list)
    p_wheel: list[float] = field(default_factory=list)
    decel_cmd: list[float] = field(default_factory=list)
    current: list[float] = field(default_factory=list)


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
    cmds = Profile(sc.commands) if sc.commands else None
    period = pp.sim.state_period
    inv_every = round(0.01 / period)
    acc_every = round(1.0 / ap.rate / period)
    n = round(sc.duration / period)
    tr = Trace()
    target = None
    ego: Ego | None = None
    out = plant.tick()
    pending = 0.0
    for k in range(1, n + 1):
        t = out.t
        plant.command_current(pending)
        if out.vehicle is not None:
            v = out.vehicle
            ego = Ego(v.speed, v.acceleration, v.grade)
            inv.set_vehicle(v.speed, v.grade)
        if acc is not None and out.radar is not None:
            r = out.radar
            acc.observe(t, Radar(r.valid, r.track_id, r.range, r.range_rate))
        decel = 0.0
        if k % acc_every == 0:
            if acc is not None and ego is not None:
                a = acc.step(t, 1.0 / ap.rate, ego)
                inv.submit(t, t, a.deceleration, SOURCE_ACC, "acc", None)
                plant.command_drive(a.drive_torque)
                decel = a.deceleration
            elif cmds is not None and t <= sc.commands[-1][0]:
                decel = max(0.0, cmds(t))
                inv.submit(t, t, decel, SOURCE_EXTERNAL, "scenario", None)
        if k % inv_every == 0:
            target = inv.step(t, 0.01)
            plant.request_pressure(target.pressure if target.mode else 0.0)
        b = out.booster
        o = ctrl.step(
            period,
            ControllerInput(
                target.pressure if target else 0.0,
                target.mode if target else 0,
                b.mc_pressure,
                b.motor_angle,
                b.motor_speed,
                b.pedal_travel,
                b.rod_travel,
                b.abs_active,
                b.drive_state,
            ),
        )
        pending = o.current_ref
        out = plant.tick()
        tru = out.truth
        tr.t.append(out.t)
        tr.speed.append(tru.vehicle_speed)
        tr.accel.append(tru.vehicle_acceleration)
        tr.gap.append(tru.gap)
        tr.lead_speed.append(tru.lead_speed)
        tr.p_target.append(target.pressure if target else 0.0)
        tr.p_wheel.append(tru.wheel_pressure[0])
        tr.decel_cmd.append(decel)
        tr.current.append(o.current_ref)
    return tr


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Run a scenario offline (no DDS)")
    ap.add_argument("scenario")
    ap.add_argument("--config", type=Path, default=Path("config"))
    ns = ap.parse_args(argv)
    sc = scenario_mod.load(scenario_mod.find(ns.scenario, ns.config))
    tr = run(sc, ns.config)
    gaps = [g for g in tr.gap if math.isfinite(g)]
    print(
        f"{sc.name}: end speed {tr.speed[-1]:.2f} m/s, min gap "
        f"{min(gaps) if gaps else float('nan'):.2f} m, max decel {-min(tr.accel):.2f} m/s^2"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
