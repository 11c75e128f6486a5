"""The whole graph's cores in one process, no DDS: plant, inverse model, pressure controller,
ACC planner and emergency brake (when the scenario enables them) and the scenario's open-loop
commands, each at the rate its node runs at.

Timing mirrors the lockstep graph (README, "Run modes") on every hop but one:

* every 10 ms hop takes one sample of transport, as on the graph: a node uses an input from
  its first step after the input's stamp (``ebooster_common.stamp_gate``, the rule of
  ``LockstepPeer.gate``). The inverse model (100 Hz) takes the vehicle state, the booster
  sample and the requests stamped before its step (the tick before its own); the ACC and the
  emergency brake (at their ``rate``) the vehicle state and radar samples stamped before their
  step; the controller a new target from the sample after the target's stamp; the plant the
  target and the drive torque at its next tick. The open-loop commands come at 50 Hz (as
  command_player).
* the 1 kHz hop, controller -> plant: the controller answers each booster sample and the plant
  applies the answer from the tick after next (one full 1 ms sample of delay, as
  tests/fault_loop.py, benchmarks/bench_control.py and the speed loop's margins assume: the
  bound of a real ECU's computation and transport, a fraction of a sample). The lockstep
  graph's plant waits for the answer and runs its very next tick on it (no delay): offline
  is 1 ms later there. On ``cut_out_stopped_car`` the two stops end 0.02 m apart (6.65 m
  short offline, 6.63 m on the graph; 6.53 / 6.59 m before the break-away friction
  compensation and the inverse model's request ramp).

Left out as well: the graph's nodes take time as float seconds since 1970 (the lockstep epoch
is 1.77e9 s, one ulp 2.4e-7 s), offline as seconds since the start. With the 1 kHz hop applied
as the graph applies it and the nodes' clock fed in, offline's inverse-model targets, ACC drive
commands and vehicle samples equal the graph bag's bit for bit (checked on
``cut_out_stopped_car`` and on the lockstep test's brake pulse).

The controller learns its PV model as in the node (``monitor.supervised_step``: the online
adaptation, pv_adaptation.py, stepped on each sample before the cascade, its model handed over
with ``set_pv_model``), but without the plausibility monitor: the sensors are always trusted
and there is no take-over from the HCU backup (nor its travel offset), so the adaptation holds
only while ABS or the backup works the valves (and ``settle_time`` after). On a run without
faults that is what the node does: the trace equals a tick-by-tick loop through
``supervised_step``, bit for bit (tests/test_offline_blocks.py). With a fault the node's
monitor would catch, offline goes on learning from the faulty reading (within the filter's
gate) and its cascade sees the raw sensors.

Speed: Python runs only at those events (and the vehicle and radar samples, the scenario's
faults); the 1 kHz ticks between two of them (the adaptation's and the controller's steps, the
plant's tick, the trace) run in one compiled call (``run_ticks``) on the plant's, the
adaptation's and the controller's own arrays, the same kernels the nodes call once per tick,
in the same order: the trace is the one a tick-by-tick loop through the Python objects gives,
bit for bit (tests/test_offline_blocks.py).

    python -m ebooster_tools.offline SCENARIO   (prints the figures and the limits' verdicts;
                                                exit status 1 when a limit is broken)
        [--params OVERLAY]   a params overlay on the config files (paramspec.read_overlay)
        [--bag DIR]          also the bag a car would log (write_bag: /ebooster/state,
                             /ebooster/motor_cmd, /vehicle/state, each at its stamp)
    python -m ebooster_tools.offline --params OVERLAY --check-params   (exit 2: bad overlay)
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
from ebooster_common import paramspec, tables
from ebooster_common import scenario as scenario_mod
from ebooster_common.arrays import njit_calling
from ebooster_common.records import record
from ebooster_common.stamp_gate import StampGate
from ebooster_control import cascade_kernel as ck
from ebooster_control import pid as pid_module
from ebooster_control import pressure_estimate as pe
from ebooster_control import pv_adaptation as pva
from ebooster_control.cascade import ControllerInput, ControllerParams, PressureController
from ebooster_control.inverse_model import (
    SOURCE_ACC,
    SOURCE_EMERGENCY,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
    InverseModelParams,
)
from ebooster_control.pv_adaptation import PvAdaptation, PvAdaptationParams
from ebooster_plant import kernels as kn
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import BoosterSample, Plant
from ebooster_plant.world import Profile
from ebooster_tools import acc_metrics, actuator_metrics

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
    current_ref: Array  # I*: the controller's answer to the tick's sample [A]
    motor_speed: Array  # the motor speed of that sample (sensor, /ebooster/state) [rad/s]
    motor_speed_true: Array  # the true motor speed at the tick's end (analysis only) [rad/s]
    electrical_energy: Array  # into the drive since the start (analysis only) [J]
    copper_energy: Array  # dissipated in the windings since the start (analysis only) [J]

    @classmethod
    def from_table(cls, table: Array) -> Trace:
        """From one row per tick, its values in field order (``T_*``)."""
        names = [f.name for f in fields(cls)]
        cols: dict[str, Any] = dict(zip(names, np.ascontiguousarray(table.T)))
        cols["takeover"] = cols["takeover"] != 0.0
        return cls(**cols)


# Columns of the trace table (Trace's fields in order).
T_T, T_SPEED, T_ACCEL, T_GAP, T_LEAD_SPEED, T_P_TARGET, T_P_WHEEL, T_DECEL = range(8)
T_POSITION, T_TAKEOVER, T_EMERGENCY, T_CURRENT, T_MOTOR_SPEED = range(8, 13)
T_MOTOR_SPEED_TRUE, T_ELECTRICAL, T_COPPER = range(13, 16)
T_N = 16

# Columns of the log table, what the nodes publish per tick (``write_bag``): the booster
# sample delivered at the tick's end (/ebooster/state) and the controller's answer to the
# sample before it (/ebooster/motor_cmd), with that sample's number.
L_SEQ, L_ANGLE, L_SPEED, L_IQ, L_ID, L_ROD, L_PEDAL, L_P = range(8)
L_DRIVE, L_ABS, L_BACKUP = range(8, 11)
L_CMD_SEQ, L_CURRENT, L_INERTIA, L_FEEDBACK, L_FRICTION, L_LOAD = range(11, 17)
L_P_REF, L_TARGET, L_POSITION_REF, L_POSITION_FF, L_SPEED_REF, L_MODE, L_SATURATED = range(17, 24)
L_N = 24


@njit_calling(kn, ck, pid_module, pe, pva, tables)
def run_ticks(
    m: int,
    row: int,
    table: Array,
    log: Array,
    pending: float,
    current_ref: float,
    last_cmd_t: float,
    steps: int,
    ticks: int,
    spt: int,
    period: float,
    target: float,
    target_mode: int,
    first_target: float,
    first_mode: int,
    decel: float,
    takeover: float,
    decel_emergency: float,
    pedal: Array,
    noise: Array,
    i: int,
    a_s: Array,
    a_p: Array,
    cs: Array,
    cp: Array,
    co: Array,
    hs: Array,
    vs: Array,
    wx: Array,
    wp: Array,
    plant_args: tuple[Any, ...],
    sense_args: tuple[Any, ...],
) -> tuple[float, float, float]:
    """``m`` iterations of ``run``'s loop between two events, from trace row ``row``: the plant
    takes the last answer (``pending``; it has ``current_ref``, given at ``last_cmd_t``), the
    adaptation (``a_s``, ``a_p``) and the controller (``cs``, ``cp``, ``co``) answer the sample
    delivered (``sense_args[3][-1]``) as ``monitor.supervised_step`` does with a monitor that
    trusts the sensors and never takes over (the first iteration with ``first_target`` and
    ``first_mode``: a target published at this event reaches the controller with the next
    sample, as over DDS), the plant ticks
    (``kernels.plant_tick``, ``spt`` steps, from step ``steps`` and tick ``ticks``, with the
    draws ``noise[i:]``, the input-rod forces ``pedal``: empty or ``m spt + 1``), the row is
    written (from the hydraulics', the vehicle's and the other cars' states ``hs``, ``vs``,
    ``wx``, ``wp``, also in ``plant_args``). Returns (the answer pending, the plant's current
    and when it was given)."""
    dt = plant_args[0]
    sample = sense_args[3][-1]
    for j in range(m):
        if math.isfinite(pending):  # Plant.command_current
            current_ref, last_cmd_t = pending, steps * dt
        abs_active = sample[kn.SO_ABS] != 0.0
        drive_state = int(sample[kn.SO_DRIVE_STATE])
        busy = (
            abs_active
            or drive_state != ck.DRIVE_OK
            or cs[ck.S_TAKEOVER] != 0.0
            or cs[ck.S_TRAVEL_OFFSET] != 0.0
        )
        rod, p_mc = sample[kn.SO_ROD], sample[kn.SO_P]
        pva.adaptation_step(a_s, a_p, period, rod, p_mc, sample[kn.SO_SPEED], busy, True)
        if a_s[pva.A_SCALE] != cs[ck.S_PV_SCALE] or a_s[pva.A_OFFSET] != cs[ck.S_PV_OFFSET]:
            ck.set_pv_model(cs, cp, a_s[pva.A_SCALE], a_s[pva.A_OFFSET])
        ck.controller_step(
            cs,
            cp,
            period,
            first_target if j == 0 else target,
            first_mode if j == 0 else target_mode,
            sample[kn.SO_P],
            sample[kn.SO_ANGLE],
            sample[kn.SO_SPEED],
            sample[kn.SO_PEDAL],
            rod,
            abs_active,
            drive_state,
            co,
        )
        pending = co[ck.O_CURRENT_REF]
        motor_speed = sample[kn.SO_SPEED]
        g = log[row + j]
        g[L_CMD_SEQ] = sample[kn.SO_SEQ]
        g[L_CURRENT], g[L_INERTIA] = pending, co[ck.O_CURRENT_INERTIA]
        g[L_FEEDBACK], g[L_FRICTION] = co[ck.O_CURRENT_FEEDBACK], co[ck.O_CURRENT_FRICTION]
        g[L_LOAD], g[L_P_REF] = co[ck.O_CURRENT_LOAD], co[ck.O_PRESSURE_REF]
        g[L_TARGET] = first_target if j == 0 else target
        g[L_POSITION_REF], g[L_POSITION_FF] = co[ck.O_POSITION_REF], co[ck.O_POSITION_FF]
        g[L_SPEED_REF], g[L_MODE], g[L_SATURATED] = (
            co[ck.O_SPEED_REF],
            co[ck.O_MODE],
            co[ck.O_SATURATED],
        )
        f_in = pedal[j * spt : (j + 1) * spt + 1] if pedal.size > 0 else pedal
        kn.plant_tick(
            spt,
            steps,
            current_ref,
            last_cmd_t,
            f_in,
            noise,
            i + j * kn.SAMPLE_NOISE,
            ticks,
            *plant_args,
            *sense_args,
        )
        steps += spt
        ticks += 1
        t = steps * dt
        x = vs[kn.V_X]
        r = table[row + j]
        r[T_T], r[T_SPEED], r[T_ACCEL] = t, vs[kn.V_V], vs[kn.V_A]
        lead = kn.world_lead(wx, wp, t, x)
        if lead < 0:
            r[T_GAP], r[T_LEAD_SPEED] = math.inf, 0.0
        else:
            r[T_GAP], r[T_LEAD_SPEED] = wx[lead] - x, kn.vehicle_speed(wp, lead, t)
        r[T_P_TARGET], r[T_P_WHEEL], r[T_DECEL] = target, hs[kn.H_PW], decel
        r[T_POSITION], r[T_TAKEOVER], r[T_EMERGENCY] = x, takeover, decel_emergency
        r[T_CURRENT], r[T_MOTOR_SPEED] = pending, motor_speed
        bs, bp = plant_args[8], plant_args[9]
        r[T_MOTOR_SPEED_TRUE] = bs[kn.B_V] * bp[kn.BP_N_RATIO]
        r[T_ELECTRICAL], r[T_COPPER] = plant_args[5][0], plant_args[6][kn.M_COPPER]
        g[L_SEQ], g[L_ANGLE], g[L_SPEED] = (
            sample[kn.SO_SEQ],
            sample[kn.SO_ANGLE],
            sample[kn.SO_SPEED],
        )
        g[L_IQ], g[L_ID], g[L_ROD] = sample[kn.SO_IQ], sample[kn.SO_ID], sample[kn.SO_ROD]
        g[L_PEDAL], g[L_P] = sample[kn.SO_PEDAL], sample[kn.SO_P]
        g[L_DRIVE], g[L_ABS], g[L_BACKUP] = (
            sample[kn.SO_DRIVE_STATE],
            sample[kn.SO_ABS],
            sample[kn.SO_BACKUP],
        )
    return pending, current_ref, last_cmd_t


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
    config: Path, overlay: Path | None = None
) -> tuple[PlantParams, ControllerParams, InverseModelParams, AccParams, PvAdaptationParams]:
    """The parameter sets, each node's file with the params ``overlay``'s section for that
    node on top (``paramspec.read_overlay``: e.g. what ebooster_tools.identify fitted); the
    PV-model adaptation's is in the monitor's section of the controller's file (read once for
    both)."""
    extra = paramspec.read_overlay(overlay) if overlay is not None else {}

    def flat(node: str) -> dict[str, Any]:
        f = paramspec.read_node_params(config / f"{node}.yaml", node)
        f.update(extra.get(node, {}))
        return f

    ctrl = flat("pressure_controller")
    return (
        paramspec.from_flat(PlantParams, flat("plant")),
        paramspec.from_flat(ControllerParams, ctrl),
        paramspec.from_flat(InverseModelParams, flat("inverse_model")),
        paramspec.from_flat(AccParams, flat("acc_planner")),
        paramspec.from_flat(PvAdaptationParams, ctrl, "monitor.adaptation."),
    )


@dataclass(frozen=True)
class Run:
    """An offline run: the trace, what the nodes published per tick (``log``, ``L_*``
    columns) and the vehicle samples (``vehicle``: one row per /vehicle/state, ``V_*``)."""

    trace: Trace
    log: Array
    vehicle: Array
    period: float


# Columns of the vehicle samples (/vehicle/state).
V_T, V_SPEED, V_ACCEL, V_GRADE, V_WHEEL, V_DRIVE, V_STANDSTILL = 0, 1, 2, 3, 4, 8, 9
V_N = 10


def acc_params(ap: AccParams, sc: scenario_mod.Scenario) -> AccParams:
    """The ACC's parameters with the scenario's set speed and time gap (as start_graph.sh
    passes them to the node); raises ConfigError for a value the ACC does not take."""
    if not sc.acc_enabled:
        return ap
    return paramspec.replace_flat(ap, {"set_speed": sc.set_speed, "time_gap": sc.time_gap})


def run(
    sc: scenario_mod.Scenario,
    config: Path,
    plant_params: PlantParams | None = None,
    ctrl_params: ControllerParams | None = None,
) -> Trace:
    """The scenario's trace (``simulate``)."""
    return simulate(sc, config, plant_params, ctrl_params).trace


def simulate(
    sc: scenario_mod.Scenario,
    config: Path,
    plant_params: PlantParams | None = None,
    ctrl_params: ControllerParams | None = None,
    overlay: Path | None = None,
    learning: bool = True,
) -> Run:
    """Run the scenario on the configuration in ``config`` (with the params ``overlay`` on
    top; ``plant_params``, ``ctrl_params``: these sets instead). ``learning`` False: neither
    the PV model's adaptation nor the inverse model's effectiveness estimate learns (the
    controller runs on its configured models alone)."""
    pp, cp, ip, ap, adaptation = load_configs(config, overlay)
    pp = plant_params or pp
    cp = ctrl_params or cp
    if not learning:
        adaptation = paramspec.replace_flat(adaptation, {"enabled": False})
        ip = paramspec.replace_flat(ip, {"estimation.enabled": False})
    ap = acc_params(ap, sc)
    plant = Plant(pp, sc)
    ctrl = PressureController(cp)
    pv_model = PvAdaptation(adaptation, cp.nominal.pv_travel, cp.nominal.pv_pressure)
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
    # The iterations that need Python (samples of the vehicle or radar, the periodic steps)
    # are multiples of ``every``.
    every = math.gcd(
        inv_every,
        round(pp.sim.vehicle_period / period),
        round(pp.sim.radar_period / period),
        acc_every if acc is not None else 0,
        aeb_every if aeb is not None else 0,
        cmd_every if cmds is not None else 0,
    )
    decel = decel_aeb = p_target = 0.0
    target_mode = 0
    takeover = False
    n = round(sc.duration / period)
    table = np.zeros((n, T_N))  # the trace, one row per tick
    log = np.zeros((n, L_N))
    vehicle_rows: list[list[float]] = []
    # Each node's inputs wait for its first step after their stamp (tick k), as in the
    # lockstep graph (ebooster_common.stamp_gate): one sample of transport per hop.
    to_inv, to_acc, to_aeb = StampGate(), StampGate(), StampGate()
    # The newest vehicle state the ACC has taken ("ego") and the emergency brake ("speed").
    taken: dict[str, Any] = {"ego": None, "speed": None}
    spt = plant.steps_per_tick
    arrays: tuple[Any, ...] = (pv_model.s, pv_model.pa, ctrl.s, ctrl.pa, ctrl.o)
    arrays += (plant.hyd.s, plant.vehicle.s)
    arrays += (plant.world.x, plant.world.wp, plant.kernel_args, plant.sense_args)
    out = plant.tick_samples()
    vehicle, radar = out.vehicle, out.radar
    pending = 0.0
    k = 1
    while k <= n:
        t = plant.t
        if vehicle is not None:
            v = vehicle
            vehicle_rows.append(
                [t, v.speed, v.acceleration, v.grade, *v.wheel_speed, v.drive_torque]
                + [float(v.standstill)]
            )
            to_inv.put(
                k,
                "vehicle",
                lambda _, v=v: inv.set_vehicle(
                    v.speed,
                    v.grade,
                    v.acceleration,
                    pp.sim.vehicle_period,
                    v.wheel_speed,
                    v.drive_torque,
                ),
            )
            if acc is not None:
                ego = Ego(v.speed, v.acceleration, v.grade)
                to_acc.put(k, "vehicle", lambda _, ego=ego: taken.__setitem__("ego", ego))
            if aeb is not None:
                to_aeb.put(k, "vehicle", lambda _, x=v.speed: taken.__setitem__("speed", x))
        if radar is not None:
            r = radar
            if acc is not None:
                seen = Radar(r.valid, r.track_id, r.range, r.range_rate)
                to_acc.put(k, "radar", lambda now, seen=seen: acc.observe(now, seen))
            if aeb is not None:
                to_aeb.put(
                    k,
                    "radar",
                    lambda now, r=r: aeb.observe(now, r.valid, r.track_id, r.range, r.range_rate),
                )
        if acc is not None and k % acc_every == 0:
            for fn in to_acc.due(k):
                fn(t)
            if taken["ego"] is not None:
                a = acc.step(t, 1.0 / ap.rate, taken["ego"])
                d_acc = a.deceleration
                to_inv.put(
                    k,
                    f"decel:{SOURCE_ACC}:acc",
                    lambda now, ts=t, d=d_acc: inv.submit(now, ts, d, SOURCE_ACC, "acc", None),
                )
                plant.command_drive(a.drive_torque)  # the plant takes it at its next tick
                decel, takeover = a.deceleration, a.takeover_request
        if aeb is not None and k % aeb_every == 0:
            for fn in to_aeb.due(k):
                fn(t)
            if taken["speed"] is not None:
                e = aeb.step(t, 1.0 / ep.rate, taken["speed"])
                decel_aeb = e.deceleration
                if e.publish:
                    to_inv.put(
                        k,
                        f"decel:{SOURCE_EMERGENCY}:aeb",
                        lambda now, ts=t, d=e.deceleration, j=e.jerk_limit: inv.submit(
                            now, ts, d, SOURCE_EMERGENCY, "aeb", j
                        ),
                    )
        if cmds is not None and k % cmd_every == 0:
            playing = t <= sc.commands[-1][0]
            d_ext = max(0.0, cmds(t)) if playing else 0.0
            if playing:
                to_inv.put(
                    k,
                    f"decel:{SOURCE_EXTERNAL}:scenario",
                    lambda now, ts=t, d=d_ext: inv.submit(
                        now, ts, d, SOURCE_EXTERNAL, "scenario", None
                    ),
                )
            if acc is None:
                decel = d_ext
        # The controller answers this tick's sample with the target it had: a target published
        # now reaches it with the next sample (one sample of transport, as over DDS).
        ctrl_target, ctrl_mode = p_target, target_mode
        if k % inv_every == 0:
            b = plant.booster_sample()  # the newest sample, as the node takes it at its tick
            own = b.drive_state == ck.DRIVE_OK and not b.backup_active
            to_inv.put(k, "booster", lambda _, own=own: inv.set_booster(own))
            for fn in to_inv.due(k):
                fn(t)
            target = inv.step(t, 0.01)
            p_target, target_mode = target.pressure, target.mode
            plant.request_pressure(p_target if target.mode else 0.0)
        # The iterations up to the next event, the next fault (injected at the start of the
        # tick it is due at) and the end of the noise block, in one compiled call.
        plant.inject_due_faults()
        m = min(every - k % every, n + 1 - k)
        s0, fault_t = plant.steps, plant.next_fault_time
        if (s0 + (m - 1) * spt) * plant.dt >= fault_t:
            m = 1
            while (s0 + m * spt) * plant.dt < fault_t:
                m += 1
        noise, i, m = plant.noise.reserve(kn.SAMPLE_NOISE, m)
        pending, current_ref, last_cmd_t = run_ticks(
            m,
            k - 1,
            table,
            log,
            pending,
            plant.current_ref,
            plant.last_command_time,
            s0,
            plant.ticks,
            spt,
            period,
            p_target,
            target_mode,
            ctrl_target,
            ctrl_mode,
            decel,
            float(takeover),
            decel_aeb,
            plant.pedal_forces(s0, m * spt + 1),
            noise,
            i,
            *arrays,
        )
        plant.advanced(m, current_ref, last_cmd_t)
        k += m
        vehicle, radar = plant.samples_due()
    veh = np.array(vehicle_rows, dtype=np.float64).reshape(-1, V_N)
    return Run(Trace.from_table(table), log, veh, period)


#: What ``write_bag`` records: the topics a car logs of the actuator and the vehicle.
BAG_TOPICS = {
    "/ebooster/state": ("ebooster_msgs/msg/BoosterState", False),
    "/ebooster/motor_cmd": ("ebooster_msgs/msg/MotorCommand", True),
    "/vehicle/state": ("ebooster_msgs/msg/VehicleState", False),
}
#: Sim time of scenario time zero in a written bag: the lockstep graph's epoch
#: (scripts/start_graph.sh, 2026-01-01T00:00:00Z) [ns].
BAG_EPOCH_NS = 1_767_225_600_000_000_000


def write_bag(path: Path, r: Run) -> dict[str, int]:
    """The run as a rosbag2 MCAP bag of ``BAG_TOPICS``, each message at its stamp (the
    sample's time for /ebooster/state, the answered sample's for /ebooster/motor_cmd, which
    the controller answers at once). Returns the message count per topic."""
    from ebooster_tools.bag import BagWriter, qos_dict
    from ebooster_tools.synth import block_rows, stamp_columns, template
    from ebooster_tools.typestore import msgdef, project_typestore

    ts = project_typestore()
    ns = round(r.period * 1e9)
    g = r.log[r.log[:, L_SEQ] > 0]
    seq = g[:, L_SEQ].astype(np.int64)
    cols: dict[str, dict[str, Any]] = {}
    st: dict[str, Any] = {
        "seq": seq,
        "motor_angle": g[:, L_ANGLE],
        "motor_speed": g[:, L_SPEED],
        "current_q": g[:, L_IQ],
        "current_d": g[:, L_ID],
        "rod_travel": g[:, L_ROD],
        "pedal_travel": g[:, L_PEDAL],
        "mc_pressure": g[:, L_P],
        "drive_state": g[:, L_DRIVE].astype(np.uint8),
        "abs_active": g[:, L_ABS] != 0.0,
        "backup_active": g[:, L_BACKUP] != 0.0,
    }
    t_state = BAG_EPOCH_NS + seq * ns
    stamp_columns(st, t_state)
    cols["/ebooster/state"] = st
    answered = g[:, L_CMD_SEQ].astype(np.int64)
    t_cmd = BAG_EPOCH_NS + answered * ns
    cmd: dict[str, Any] = {
        "state_seq": answered,
        "current_ref": g[:, L_CURRENT],
        "current_inertia": g[:, L_INERTIA],
        "current_feedback": g[:, L_FEEDBACK],
        "current_friction": g[:, L_FRICTION],
        "current_load": g[:, L_LOAD],
        "pressure_ref": g[:, L_P_REF],
        "target_pressure": g[:, L_TARGET],
        "position_ref": g[:, L_POSITION_REF],
        "position_ff": g[:, L_POSITION_FF],
        "speed_ref": g[:, L_SPEED_REF],
        "mode": g[:, L_MODE].astype(np.uint8),
        "saturated": g[:, L_SATURATED] != 0.0,
    }
    stamp_columns(cmd, t_cmd)
    stamp_columns(cmd, t_cmd, "state_stamp")
    cols["/ebooster/motor_cmd"] = cmd
    v = r.vehicle
    t_veh = BAG_EPOCH_NS + np.round(v[:, V_T] * 1e9).astype(np.int64)
    veh: dict[str, Any] = {
        "speed": v[:, V_SPEED],
        "acceleration": v[:, V_ACCEL],
        "grade": v[:, V_GRADE],
        "wheel_speed": v[:, V_WHEEL : V_WHEEL + 4],
        "drive_torque": v[:, V_DRIVE],
        "standstill": v[:, V_STANDSTILL] != 0.0,
    }
    stamp_columns(veh, t_veh)
    cols["/vehicle/state"] = veh
    times = {"/ebooster/state": t_state, "/ebooster/motor_cmd": t_cmd, "/vehicle/state": t_veh}
    msgs: list[tuple[int, int, int, bytes]] = []
    with BagWriter(path, custom_data={"generator": "ebooster_tools.offline"}) as bw:
        ids = {}
        for order, (topic, (mt, reliable)) in enumerate(BAG_TOPICS.items()):
            ids[order] = bw.add_topic(
                topic, mt, msgdef(ts, mt), ts.hash_rihs01(mt), [qos_dict(reliable)]
            )
            tpl, layout = template(ts, mt)
            rows = block_rows(tpl, layout, len(times[topic]), cols[topic])
            msgs += [
                (tn, order, i, rows[i].tobytes()) for i, tn in enumerate(times[topic].tolist())
            ]
        msgs.sort(key=lambda m: (m[0], m[1], m[2]))
        for tn, order, _, raw in msgs:
            bw.write(ids[order], tn, raw)
    return {topic: len(times[topic]) for topic in BAG_TOPICS}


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


def actuator_figures(sc: scenario_mod.Scenario, tr: Trace) -> dict[str, float]:
    """The actuator's figures of an offline run (``actuator_metrics.figures`` on the trace:
    the true motor speed for the reversals, the ADAS request for its rate)."""
    return actuator_metrics.figures(
        tr.t,
        p_wheel=tr.p_wheel,
        current_ref=tr.current_ref,
        motor_speed=tr.motor_speed_true,
        p_target=tr.p_target,
        decel_cmd=tr.decel_cmd,
        emergency=tr.decel_emergency if sc.emergency_enabled else None,
        accel=tr.accel,
        electrical_energy=tr.electrical_energy,
        copper_energy=tr.copper_energy,
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Run a scenario offline (no DDS)")
    ap.add_argument("scenario", nargs="?")
    ap.add_argument("--config", type=Path, default=Path("config"))
    ap.add_argument(
        "--params",
        type=Path,
        help="params overlay on top of the config files: a ROS 2 params file with sections "
        "for plant, pressure_controller, inverse_model, ... (ebooster_tools.identify writes one)",
    )
    ap.add_argument(
        "--check-params", action="store_true", help="only check --params (every key known)"
    )
    ap.add_argument("--bag", type=Path, help="also write the run to this bag (BAG_TOPICS)")
    ns = ap.parse_args(argv)
    if ns.check_params or ns.scenario is None:
        if ns.params is None:
            ap.error("a scenario, or --check-params with --params")
        try:
            load_configs(ns.config, ns.params)
        except (paramspec.ConfigError, OSError) as e:
            print(f"[offline] {e}")
            return 2
        print(f"[offline] {ns.params}: ok")
        return 0
    sc = scenario_mod.load(scenario_mod.find(ns.scenario, ns.config))
    r = simulate(sc, ns.config, overlay=ns.params)
    tr = r.trace
    if ns.bag is not None:
        counts = write_bag(ns.bag, r)
        print(f"[offline] bag {ns.bag}: {counts}")
    figs = figures(sc, tr, ns.config)
    print(f"{sc.name}:")
    for k, x in figs.items():
        if x is not None:
            print(f"  {k:24s} {acc_metrics.format_figure(x)}")
    for k, y in actuator_figures(sc, tr).items():
        print(f"  {k:24s} {y:.4g}")
    verdicts = acc_metrics.check(figs, sc.limits, bool(sc.vehicles))
    for v in verdicts:
        val = "-" if v.value is None else f"{v.value:.3g}"
        print(f"  {'PASS' if v.ok else 'FAIL'} {v.key} = {val} ({v.sense} {v.bound:g})")
    return 0 if all(v.ok for v in verdicts) else 1


if __name__ == "__main__":
    raise SystemExit(main())
