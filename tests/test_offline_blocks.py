"""The offline runner's compiled blocks (``offline.run_ticks``: controller step, plant tick and
trace row for all the ticks between two events in one call) give the trace of a tick-by-tick
loop through the Python objects (``Plant.tick_samples``, ``PressureController.step``, the
world's lead), bit for bit, also where the library's scenarios do not go: the driver's pedal,
faults due between two events, the noise block running out (every ~12 s), the emergency
brake and the commands of another stack next to the ACC."""

from __future__ import annotations

import dataclasses

import numpy as np

from acc_planner.emergency import EmergencyBrake, EmergencyParams
from acc_planner.planner import AccPlanner, Ego, Radar
from conftest import CONFIG, make_scenario
from ebooster_common import paramspec
from ebooster_common.scenario import Scenario
from ebooster_control.cascade import PressureController
from ebooster_control.inverse_model import (
    SOURCE_ACC,
    SOURCE_EMERGENCY,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
)
from ebooster_plant.plant import Plant
from ebooster_plant.world import Profile
from ebooster_tools import offline


def tick_by_tick(sc: Scenario) -> offline.Trace:
    """``offline.run`` as one Python iteration per tick (the loop before the compiled blocks)."""
    pp, cp, ip, ap = offline.load_configs(CONFIG)
    ap = paramspec.replace_flat(ap, {"set_speed": sc.set_speed, "time_gap": sc.time_gap})
    ep = paramspec.load(EmergencyParams, CONFIG / "emergency_brake.yaml", "emergency_brake")
    plant, ctrl, inv = Plant(pp, sc), PressureController(cp), BrakeRequestManager(ip)
    acc, aeb, cmds = AccPlanner(ap), EmergencyBrake(ep), Profile(sc.commands)
    period = pp.sim.state_period
    decel = decel_aeb = p_target = 0.0
    mode = 0
    takeover = False
    ego: Ego | None = None
    rows = []
    out = plant.tick_samples()
    pending = 0.0
    for k in range(1, round(sc.duration / period) + 1):
        t = out.t
        plant.command_current(pending)
        if out.vehicle is not None:
            v = out.vehicle
            ego = Ego(v.speed, v.acceleration, v.grade)
            inv.set_vehicle(v.speed, v.grade, v.acceleration, pp.sim.vehicle_period, v.wheel_speed)
        if out.radar is not None:
            r = out.radar
            acc.observe(t, Radar(r.valid, r.track_id, r.range, r.range_rate))
            aeb.observe(t, r.valid, r.track_id, r.range, r.range_rate)
        if ego is not None and k % round(1.0 / ap.rate / period) == 0:
            a = acc.step(t, 1.0 / ap.rate, ego)
            inv.submit(t, t, a.deceleration, SOURCE_ACC, "acc", None)
            plant.command_drive(a.drive_torque)
            decel, takeover = a.deceleration, a.takeover_request
        if ego is not None and k % round(1.0 / ep.rate / period) == 0:
            e = aeb.step(t, 1.0 / ep.rate, ego.speed)
            decel_aeb = e.deceleration
            if e.publish:
                inv.submit(t, t, e.deceleration, SOURCE_EMERGENCY, "aeb", e.jerk_limit)
        if k % round(0.02 / period) == 0 and t <= sc.commands[-1][0]:
            inv.submit(t, t, max(0.0, cmds(t)), SOURCE_EXTERNAL, "scenario", None)
        if k % round(0.01 / period) == 0:
            target = inv.step(t, 0.01)
            p_target, mode = target.pressure, target.mode
            plant.request_pressure(p_target if target.mode else 0.0)
        u = offline.controller_input(p_target, mode, out.booster)
        pending = ctrl.step(period, u).current_ref
        out = plant.tick_samples()
        gap, lead_speed = plant.world.lead_gap(out.t, plant.vehicle.x)
        veh = plant.vehicle
        row = (out.t, veh.v, veh.a, gap, lead_speed, p_target, plant.hyd.p_w[0], decel)
        rows.append((*row, veh.x, float(takeover), decel_aeb))
    return offline.Trace.from_table(np.array(rows))


def test_compiled_blocks_equal_the_tick_by_tick_loop() -> None:
    sc = make_scenario(
        duration=13.0,
        ego={"speed": 20.0},
        acc={"enabled": True, "set_speed": 20.0, "time_gap": 1.8},
        emergency={"enabled": True},
        vehicles=[{"id": 1, "gap": 45.0, "speed": [[0, 20.0], [3, 20.0], [7, 5.0], [13, 5.0]]}],
        commands=[[0.0, 0.0], [9.0, 0.0], [9.5, 4.0], [10.5, 4.0], [11.0, 0.0]],
        pedal=[[0.0, 0.0], [5.0, 0.0], [5.3, 120.0], [6.0, 120.0], [6.3, 0.0]],
        faults=[
            {"t": 2.0037, "fault": "pressure_sensor_drift"},
            {"t": 8.5012, "fault": "phase_loss"},
        ],
    )
    ref = tick_by_tick(sc)
    new = offline.run(sc, CONFIG)
    for f in dataclasses.fields(offline.Trace):
        a, b = getattr(ref, f.name), getattr(new, f.name)
        assert np.array_equal(a, b), f"{f.name}: first difference at tick {np.argmax(a != b)}"
    # The run goes where it is meant to: braking behind the lead, the driver, the commands.
    assert new.p_wheel.max() > 20e5 and np.isfinite(new.gap).any()
    assert np.ptp(new.decel_cmd) > 1.0
