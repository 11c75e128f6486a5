"""The offline runner's compiled blocks (``offline.run_ticks``: PV-model adaptation and
controller step, plant tick and trace row for all the ticks between two events in one call)
give the trace of a tick-by-tick loop through the Python objects (``Plant.tick_samples``,
``PvAdaptation.step`` with ``PressureController.set_pv_model``, ``PressureController.step``,
the world's lead), bit for bit, also where the library's scenarios do not go: the driver's
pedal, faults due between two events, the noise block running out (every ~12 s), the
emergency brake and the commands of another stack next to the ACC. Without faults they give
the trace of the node's step, ``monitor.supervised_step`` with a real plausibility monitor,
bit for bit (offline leaves the monitor out: with faults the node's monitor stops the
adaptation, degrades the cascade's input or takes over from the backup, offline does not)."""

from __future__ import annotations

import dataclasses

import numpy as np

from acc_planner.emergency import EmergencyBrake, EmergencyParams
from acc_planner.planner import AccPlanner, Ego, Radar
from conftest import CONFIG, make_scenario
from ebooster_common import paramspec
from ebooster_common.scenario import Scenario
from ebooster_common.stamp_gate import StampGate
from ebooster_control.cascade import DRIVE_OK, PressureController
from ebooster_control.inverse_model import (
    SOURCE_ACC,
    SOURCE_EMERGENCY,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
)
from ebooster_control.monitor import OK, MonitorConfig, PlausibilityMonitor, supervised_step
from ebooster_plant.plant import Plant
from ebooster_plant.world import Profile
from ebooster_tools import offline


def tick_by_tick(sc: Scenario, monitor: bool) -> tuple[offline.Trace, PlausibilityMonitor]:
    """``offline.run`` as one Python iteration per tick (the loop before the compiled blocks):
    the adaptation's and the controller's steps as offline takes them (``monitor`` False) or
    as the node does, ``supervised_step``. Returns the trace and the monitor (with the
    adaptation)."""
    pp, cp, ip, ap, _ = offline.load_configs(CONFIG)
    mp = paramspec.load(MonitorConfig, CONFIG / "pressure_controller.yaml", "pressure_controller")
    mon = PlausibilityMonitor(mp.monitor, cp.nominal)
    pv = mon.adaptation
    ap = paramspec.replace_flat(ap, {"set_speed": sc.set_speed, "time_gap": sc.time_gap})
    ep = paramspec.load(EmergencyParams, CONFIG / "emergency_brake.yaml", "emergency_brake")
    plant, ctrl, inv = Plant(pp, sc), PressureController(cp), BrakeRequestManager(ip)
    acc, aeb, cmds = AccPlanner(ap), EmergencyBrake(ep), Profile(sc.commands)
    period = pp.sim.state_period
    decel = decel_aeb = p_target = 0.0
    mode = 0
    takeover = False
    # One sample of transport per hop, as the lockstep graph: each node takes what was
    # stamped before its step (ebooster_common.stamp_gate).
    to_inv, to_acc, to_aeb = StampGate(), StampGate(), StampGate()
    ego: list[Ego] = []  # the vehicle states the ACC has taken
    speed: list[float] = []  # ... and the emergency brake
    rows = []
    out = plant.tick_samples()
    pending = 0.0
    for k in range(1, round(sc.duration / period) + 1):
        t = out.t
        plant.command_current(pending)
        if out.vehicle is not None:
            v = out.vehicle
            args = (v.speed, v.grade, v.acceleration, pp.sim.vehicle_period, v.wheel_speed)
            to_inv.put(k, "vehicle", lambda _, a=args, q=v.drive_torque: inv.set_vehicle(*a, q))
            e = Ego(v.speed, v.acceleration, v.grade)
            to_acc.put(k, "vehicle", lambda _, e=e: ego.append(e))
            to_aeb.put(k, "vehicle", lambda _, x=v.speed: speed.append(x))
        if out.radar is not None:
            r = out.radar
            seen = Radar(r.valid, r.track_id, r.range, r.range_rate)
            to_acc.put(k, "radar", lambda now, s=seen: acc.observe(now, s))
            to_aeb.put(
                k,
                "radar",
                lambda now, r=r: aeb.observe(now, r.valid, r.track_id, r.range, r.range_rate),
            )
        if k % round(1.0 / ap.rate / period) == 0:
            for fn in to_acc.due(k):
                fn(t)
            if ego:
                a = acc.step(t, 1.0 / ap.rate, ego[-1])
                d = a.deceleration
                to_inv.put(
                    k,
                    "decel:1",
                    lambda now, ts=t, d=d: inv.submit(now, ts, d, SOURCE_ACC, "acc", None),
                )
                plant.command_drive(a.drive_torque)
                decel, takeover = a.deceleration, a.takeover_request
        if k % round(1.0 / ep.rate / period) == 0:
            for fn in to_aeb.due(k):
                fn(t)
            if speed:
                e = aeb.step(t, 1.0 / ep.rate, speed[-1])
                decel_aeb = e.deceleration
                if e.publish:
                    d, j = e.deceleration, e.jerk_limit
                    to_inv.put(
                        k,
                        "decel:2",
                        lambda now, ts=t, d=d, j=j: inv.submit(
                            now, ts, d, SOURCE_EMERGENCY, "aeb", j
                        ),
                    )
        if k % round(0.02 / period) == 0 and t <= sc.commands[-1][0]:
            d = max(0.0, cmds(t))
            to_inv.put(
                k,
                "decel:0",
                lambda now, ts=t, d=d: inv.submit(now, ts, d, SOURCE_EXTERNAL, "scenario", None),
            )
        u_target, u_mode = p_target, mode  # a new target reaches the controller next sample
        if k % round(0.01 / period) == 0:
            b = plant.booster_sample()  # the newest sample, as the node takes it at its tick
            own = b.drive_state == DRIVE_OK and not b.backup_active
            to_inv.put(k, "booster", lambda _, own=own: inv.set_booster(own))
            for fn in to_inv.due(k):
                fn(t)
            target = inv.step(t, 0.01)
            p_target, mode = target.pressure, target.mode
            plant.request_pressure(p_target if target.mode else 0.0)
        b = out.booster
        u = offline.controller_input(u_target, u_mode, b)
        if monitor:
            pending = supervised_step(ctrl, mon, period, u, b.current_q, t)[0].current_ref
        else:
            busy = u.abs_active or u.drive_state != DRIVE_OK
            pv.step(period, u.rod_travel, u.mc_pressure, u.motor_speed, busy, True)
            if (pv.scale, pv.offset) != (ctrl.pv_scale, ctrl.pv_offset):
                ctrl.set_pv_model(pv.scale, pv.offset)
            pending = ctrl.step(period, u).current_ref
        out = plant.tick_samples()
        gap, lead_speed = plant.world.lead_gap(out.t, plant.vehicle.x)
        veh = plant.vehicle
        row = (out.t, veh.v, veh.a, gap, lead_speed, p_target, plant.hyd.p_w[0], decel)
        rows.append((*row, veh.x, float(takeover), decel_aeb, pending, b.motor_speed))
        e = plant.energy_account()
        rows[-1] += (plant.booster.motor_speed, e.electrical, e.copper)
    return offline.Trace.from_table(np.array(rows)), mon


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
    ref, mon = tick_by_tick(sc, monitor=False)
    new = offline.run(sc, CONFIG)
    _assert_equal(ref, new)
    # The run goes where it is meant to: braking behind the lead, the driver, the commands,
    # the PV model learned.
    assert new.p_wheel.max() > 20e5 and np.isfinite(new.gap).any()
    assert np.ptp(new.decel_cmd) > 1.0
    assert mon.adaptation.updates > 0 and mon.adaptation.scale != 1.0  # 3 updates here


def test_compiled_blocks_equal_the_nodes_supervised_step_without_faults() -> None:
    """ACC behind a lead that brakes twice, an external brake, the driver: quasi-static
    braking for the adaptation to learn the nominal plant's PV model (scale ~0.93)."""
    sc = make_scenario(
        duration=14.0,
        ego={"speed": 20.0},
        acc={"enabled": True, "set_speed": 20.0, "time_gap": 1.8},
        emergency={"enabled": True},
        vehicles=[
            {
                "id": 1,
                "gap": 45.0,
                "speed": [[0, 20.0], [2, 20.0], [4, 12.0], [6, 12.0], [8, 4.0], [14, 4.0]],
            }
        ],
        commands=[[0.0, 0.0], [10.0, 0.0], [10.5, 3.0], [11.5, 3.0], [12.0, 0.0]],
        pedal=[[0.0, 0.0], [12.5, 0.0], [12.8, 100.0], [13.3, 100.0], [13.6, 0.0]],
    )
    ref, mon = tick_by_tick(sc, monitor=True)
    new = offline.run(sc, CONFIG)
    assert mon.level == OK and not mon.reason, mon.reason  # no fault seen
    _assert_equal(ref, new)
    a = mon.adaptation
    assert a.updates > 100 and abs(a.scale - 1.0) > 0.02, (a.updates, a.scale)


def _assert_equal(ref: offline.Trace, new: offline.Trace) -> None:
    for f in dataclasses.fields(offline.Trace):
        a, b = getattr(ref, f.name), getattr(new, f.name)
        assert np.array_equal(a, b), f"{f.name}: first difference at tick {np.argmax(a != b)}"


def test_stamp_gate_holds_an_input_until_a_step_after_its_stamp() -> None:
    """The lockstep rule (LockstepPeer.gate) and offline's: an input stamped t is used from the
    first step later than t, never at t; same stamps in key order, then arrival order."""
    g, seen = StampGate(), []
    g.put(20, "vehicle", lambda: seen.append("v20"))
    g.put(10, "vehicle", lambda: seen.append("v10"))
    g.put(10, "decel:2", lambda: seen.append("aeb10"))
    g.put(10, "booster", lambda: seen.append("b10"))
    g.put(10, "booster", lambda: seen.append("b10'"))
    for fn in g.due(10):
        fn()
    assert seen == [] and len(g) == 5
    for fn in g.due(20):
        fn()
    assert seen == ["b10", "b10'", "aeb10", "v10"] and len(g) == 1
    for fn in g.due(21):
        fn()
    assert seen[-1] == "v20" and len(g) == 0


def test_offline_inverse_model_takes_its_inputs_one_sample_late(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """One sample of transport per hop, as on the graph: the inverse model's step at t has the
    vehicle sample stamped t - 10 ms (not the one of t) and every request 10 ms after its
    stamp (offline once took both at t: its estimate learned on a measurement 10 ms fresher
    than the node's, and cut_out_stopped_car stopped 0.8 m shorter offline)."""
    samples: dict[int, float] = {}  # vehicle sample stamp [ms] -> its speed

    class Recorded(Plant):
        def samples_due(self):  # type: ignore[no-untyped-def]
            v, r = super().samples_due()
            if v is not None:
                samples[round(self.t * 1000)] = v.speed
            return v, r

    log: list[tuple[str, float]] = []

    class Recording(BrakeRequestManager):
        def set_vehicle(self, speed, *a):  # type: ignore[no-untyped-def]
            log.append(("vehicle", speed))
            super().set_vehicle(speed, *a)

        def submit(self, now, stamp, *a):  # type: ignore[no-untyped-def]
            log.append(("request", now - stamp))
            return super().submit(now, stamp, *a)

        def step(self, now, dt):  # type: ignore[no-untyped-def]
            log.append(("step", now))
            return super().step(now, dt)

    monkeypatch.setattr(offline, "Plant", Recorded)
    monkeypatch.setattr(offline, "BrakeRequestManager", Recording)
    sc = make_scenario(
        duration=3.0,
        ego={"speed": 20.0},
        acc={"enabled": True, "set_speed": 20.0, "time_gap": 1.8},
        emergency={"enabled": True},
        vehicles=[{"id": 1, "gap": 40.0, "speed": [[0, 20.0], [1, 20.0], [3, 10.0]]}],
        commands=[[0.0, 0.0], [1.0, 0.0], [1.5, 2.0], [3.0, 2.0]],
    )
    offline.run(sc, CONFIG)
    steps = vehicles = 0
    last: float | None = None
    ages = [x for kind, x in log if kind == "request"]
    for kind, x in log:
        if kind == "vehicle":
            last = x
        elif kind == "step" and last is not None:
            ms = round(x * 1000)
            assert last == samples[ms - 10], f"step at {x:.3f} s"
            vehicles += last != samples[ms]  # the sample of t itself is not there yet
            steps += 1
    assert steps > 250 and vehicles > 250, (steps, vehicles)
    assert len(ages) > 200 and all(abs(a - 0.01) < 1e-9 for a in ages), sorted(set(ages))[:5]
