"""ROS node of the plant: owns sim time, steps the plant core, publishes sensors and truth.

Sim time starts at the wall-clock epoch (rounded to the ms) so that commands stamped with a
stack's system time stay comparable; in real-time mode it is paced to the wall clock (the node
reports ticks that fell behind), otherwise it runs as fast as the machine allows.
"""

from __future__ import annotations

import json
import math
import os
import time
from typing import Any

import rclpy
from ebooster_msgs.msg import (
    BoosterState,
    DriveCommand,
    MotorCommand,
    PlantTruth,
    PressureTarget,
    RadarTarget,
    VehicleState,
)
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import (
    SingleThreadedExecutor,
)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ebooster_common import scenario as scenario_mod
from ebooster_common.lockstep import SLOW_PERIOD, LockstepBarrier, declare_lockstep
from ebooster_common.node_tools import (
    QOS_COMMAND,
    Diagnostics,
    LeanSpinner,
    declare_params,
    fatal,
    guard_subscriptions,
    lean_publisher,
    lean_subscription,
    ns_to_stamp,
    spin_node,
    stamp_to_ns,
    unsubscribed,
)
from ebooster_common.pacing import Pacer
from ebooster_plant.inputs import (
    MOTOR_CMD_KEYS,
    drive_command_rejection,
    motor_command_rejection,
    target_rejection,
)
from ebooster_plant.params import PlantNodeOptions, PlantParams
from ebooster_plant.plant import Plant, TickOutput

#: Sensor streams out: best effort (a late sample is worthless to a controller, whose reader
#: keeps the newest only), but a deep writer history, so that a reader that takes in batches
#: (the recorder) finds every sample: Fast DDS delivers from the writer's history on one host.
#: Lockstep: the longest wait for an answer before the plant looks at the barrier again [ns].
WAIT_NS = 1_000_000
#: The latency goal of issue #8 [ns]: an answer later than this counts as late.
LATE_ANSWER_NS = 2_000_000
QOS_SENSOR_OUT = QoSProfile(
    depth=500, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE
)


class PlantNode(Node):
    def __init__(self) -> None:
        # The parameter services as every node serves them (ros2 param list/describe/get/set):
        # the loop's look at each tick includes them every 10 ms only (node_tools.
        # SERVICE_PERIOD): idle, they cost the loop no measurable CPU.
        super().__init__("plant")
        self.opts = declare_params(self, PlantNodeOptions)
        params = declare_params(self, PlantParams)
        cfg = os.environ.get("EBOOSTER_CONFIG", os.path.join(os.getcwd(), "config"))
        try:
            self.scenario = scenario_mod.load(scenario_mod.find(self.opts.scenario, cfg))
        except scenario_mod.ScenarioError as exc:
            fatal(self, str(exc))
        # Load the compiled kernels (numba cache) on a throw-away plant before the clock starts:
        # the first call takes ~0.5 s, which would be a stall in a real-time run.
        Plant(params, self.scenario).tick()
        self.plant = Plant(params, self.scenario)
        if self.opts.epoch > 0.0:
            self.epoch_ns = round(self.opts.epoch * 1e3) * 1_000_000
        else:
            self.epoch_ns = (time.time_ns() // 1_000_000) * 1_000_000
        # Lockstep: sim time advances when every named peer has answered (see lockstep.py).
        self.lockstep = declare_lockstep(self)
        peers_desc = ParameterDescriptor(
            description="lockstep: names of the nodes the plant waits for, comma-separated [-]",
            read_only=True,
        )
        peers = str(self.declare_parameter("lockstep_peers", "", peers_desc).value)
        self.barrier = LockstepBarrier(self, [p for p in peers.replace(",", " ").split() if p])
        recorders_desc = ParameterDescriptor(
            description="start the clock (lockstep: the pre-roll) once these nodes "
            "(comma-separated) have subscribed to the plant's topics, 30 s at most [-]",
            read_only=True,
        )
        recorders = str(self.declare_parameter("start_after_subscribed", "", recorders_desc).value)
        self.start_after = [r for r in recorders.replace(",", " ").split() if r]
        commanders_desc = ParameterDescriptor(
            description="real time: start the clock once these nodes (comma-separated) "
            "subscribe to /ebooster/state and their /ebooster/motor_cmd has matched the "
            "plant's, 30 s at most; lockstep's pre-roll does this by itself [-]",
            read_only=True,
        )
        commanders = str(
            self.declare_parameter("start_after_commanding", "", commanders_desc).value
        )
        self.commanders = [c for c in commanders.replace(",", " ").split() if c]
        self.diag = Diagnostics(self, "ebooster_plant")
        self.pub_clock = lean_publisher(self, Clock, "/clock", QoSProfile(depth=1))
        self.pub_state = lean_publisher(self, BoosterState, "/ebooster/state", QOS_SENSOR_OUT)
        self.pub_truth = lean_publisher(self, PlantTruth, "/plant/truth", QOS_SENSOR_OUT)
        self.pub_vehicle = lean_publisher(self, VehicleState, "/vehicle/state", QOS_SENSOR_OUT)
        self.pub_radar = lean_publisher(self, RadarTarget, "/vehicle/radar", QOS_SENSOR_OUT)
        self.sub_motor = lean_subscription(
            self,
            MotorCommand,
            "/ebooster/motor_cmd",
            self._on_motor,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
        )
        lean_subscription(self, DriveCommand, "/vehicle/drive_cmd", self._on_drive, QOS_COMMAND)
        lean_subscription(
            self, PressureTarget, "/ebooster/pressure_target", self._on_target, QOS_COMMAND
        )
        self.late_ticks = 0
        # /clock wakes every sim-time node: at 100 Hz instead of 1 kHz it costs them a tenth
        # (their periodic steps are 100 Hz and slower; the controller runs on the state stamps).
        self._clock_every = max(1, round(self.opts.clock_period / params.sim.state_period))
        self._sent_ns = [0] * 4096  # wall time each state sample was sent, by seq
        self._sent_seq = 0
        self.latency_ns: list[int] = []
        # When each late answer's sample was sent and each late tick's deadline fell (wall clock
        # [ns]), for the stats file: a benchmark can tell a start-up transient from a stall.
        self.late_answer_ns: list[int] = []
        self.unanswered_ns: dict[int, int] = {}  # seq -> sent, until its answer comes
        self.late_tick_ns: list[int] = []
        self.stalls: list[int] = []  # the ticks missed at each of late_tick_ns
        self.stall_seqs: list[int] = []  # the seq the first of them would have had
        self._drive_state = BoosterState.DRIVE_OK
        self._commanded = False  # a motor command has been applied since the start
        # One message per topic, refilled every tick (publish() serialises before returning;
        # building a PlantTruth costs ~35 us).
        self._st, self._tr = BoosterState(), PlantTruth()
        self._vs, self._rt = VehicleState(), RadarTarget()
        for m in (self._st, self._vs, self._rt):
            m.header.frame_id = "base_link"
        self.type_guard = guard_subscriptions(self, self.diag)
        self.get_logger().info(
            f"scenario {self.scenario.name!r}: {self.scenario.duration:.1f} s, step "
            f"{params.sim.step * 1e6:.0f} us, real_time={self.opts.real_time}"
        )

    def _on_motor(self, msg: MotorCommand, info: Any) -> None:
        age = self.now_ns() - stamp_to_ns(msg.state_stamp)
        why = motor_command_rejection(
            msg.current_ref,
            msg.mode == MotorCommand.MODE_FAULT,
            age,
            self.plant.params.motor.watchdog_time * 1e9,
        )
        if why is not None and why[0] == "non_finite":
            self.diag.count(MOTOR_CMD_KEYS[why[0]], why[1])
            return
        if self.opts.stats_file and 0 < self._sent_seq - msg.state_seq < len(self._sent_ns):
            # Round trip from this state sample's publication to the answer's arrival (DDS
            # reception time, system clock) [ns]; kept only when asked (a list that grows).
            got = int(info["received_timestamp"]) or time.time_ns()
            sent = self._sent_ns[msg.state_seq % 4096]
            self.latency_ns.append(got - sent)
            self.unanswered_ns.pop(msg.state_seq, None)
            if got - sent > LATE_ANSWER_NS:
                self.late_answer_ns.append(sent)
        if why is not None:
            # MODE_FAULT (the controller releases the drive), a stale answer (the rx-lag
            # check) or one from the future: no watchdog refresh, so the drive zeroes its
            # current and the HCU backup brakes (docs/reliability.md).
            self.diag.count(MOTOR_CMD_KEYS[why[0]], "" if why[0] == "fault_mode" else why[1])
            return
        self.plant.command_current(msg.current_ref, msg.target_pressure)
        self._commanded = True

    def _report_drive(self, state: int, backup: bool) -> None:
        """/diagnostics: the drive's watchdog or fault and the HCU backup taking over."""
        self._drive_state = state
        if state == BoosterState.DRIVE_OK:
            self.diag.clear_fault()
            return
        if state == BoosterState.DRIVE_WATCHDOG and not self._commanded:
            # Power-up: the drive has not had its first command yet. Not a trip (nothing
            # stopped answering); the HCU backup serves a brake request meanwhile.
            self.diag.count(
                "drive_awaiting_first_command",
                "booster drive waiting for its first motor command; the HCU backup brakes "
                "on the pressure target until then",
            )
            return
        why = (
            "watchdog: no motor command (or not qualified yet to take the brake back)"
            if state == BoosterState.DRIVE_WATCHDOG
            else "fault"
        )
        self.diag.count(f"drive_{'watchdog' if state == 1 else 'fault'}_trips")
        self.diag.set_fault(f"booster drive {why}; the HCU backup brakes on the pressure target")

    def _on_drive(self, msg: DriveCommand) -> None:
        why = drive_command_rejection(msg.torque)
        if why is not None:
            self.diag.count("rejected_drive_cmd", why)
            return
        self.plant.command_drive(msg.torque)

    def _on_target(self, msg: PressureTarget) -> None:
        why = target_rejection(msg.pressure)
        if why is not None:
            self.diag.count("rejected_pressure_target", why)
            return
        self.plant.request_pressure(
            msg.pressure if msg.mode != PressureTarget.MODE_RELEASE else 0.0
        )

    def now_ns(self) -> int:
        return self.epoch_ns + self.plant.ticks * round(self.plant.params.sim.state_period * 1e9)

    def publish(self, out: TickOutput) -> None:
        """The tick's samples, then /clock (last: a node that sees the clock has the data)."""
        stamp = ns_to_stamp(self.now_ns())
        b = out.booster
        st = self._st
        st.header.stamp = stamp
        st.seq = b.seq
        st.motor_angle = b.motor_angle
        st.motor_speed = b.motor_speed
        st.current_q = b.current_q
        st.current_d = b.current_d
        st.rod_travel = b.rod_travel
        st.pedal_travel = b.pedal_travel
        st.mc_pressure = b.mc_pressure
        st.bus_voltage = b.bus_voltage
        st.drive_state = b.drive_state
        if b.drive_state != self._drive_state:
            self._report_drive(b.drive_state, b.backup_active)
        st.abs_active = b.abs_active
        st.backup_active = b.backup_active
        self._sent_ns[b.seq % 4096] = now_ns = time.time_ns()
        self._sent_seq = b.seq + 1
        if self.opts.stats_file:
            self.unanswered_ns[b.seq] = now_ns
        self.pub_state.publish(st)
        t = out.truth
        tr = self._tr
        tr.header.stamp = stamp
        tr.wheel_pressure = list(t.wheel_pressure)
        tr.mc_pressure = t.mc_pressure
        tr.circuit_pressure = list(t.circuit_pressure)
        tr.rod_position, tr.rod_speed, tr.motor_speed = t.rod_position, t.rod_speed, t.motor_speed
        tr.current_q, tr.current_d = t.current_q, t.current_d
        tr.voltage_q, tr.voltage_d = t.voltage_q, t.voltage_d
        tr.motor_torque, tr.friction_force = t.motor_torque, t.friction_force
        tr.hydraulic_force, tr.pedal_force = t.hydraulic_force, t.pedal_force
        tr.wheel_slip = list(t.wheel_slip)
        tr.brake_torque = list(t.brake_torque)
        tr.tyre_force = list(t.tyre_force)
        tr.inlet_closed = list(t.inlet_closed)
        tr.outlet_open = list(t.outlet_open)
        tr.accumulator_volume = list(t.accumulator_volume)
        tr.pump_on = t.pump_on
        tr.vehicle_speed, tr.vehicle_acceleration = t.vehicle_speed, t.vehicle_acceleration
        tr.vehicle_position = t.vehicle_position
        tr.lead_position = t.lead_position if math.isfinite(t.lead_position) else 0.0
        tr.lead_speed = t.lead_speed
        tr.gap = t.gap if math.isfinite(t.gap) else -1.0
        tr.road_mu, tr.grade = t.road_mu, t.grade
        tr.electrical_energy = t.electrical_energy
        tr.fault = t.fault
        self.pub_truth.publish(tr)
        if out.vehicle is not None:
            v = out.vehicle
            vs = self._vs
            vs.header.stamp = stamp
            vs.speed, vs.acceleration, vs.grade = v.speed, v.acceleration, v.grade
            vs.wheel_speed = list(v.wheel_speed)
            vs.drive_torque, vs.standstill = v.drive_torque, v.standstill
            self.pub_vehicle.publish(vs)
        if out.radar is not None:
            r = out.radar
            rt = self._rt
            rt.header.stamp = stamp
            rt.valid, rt.track_id, rt.range, rt.range_rate = (
                r.valid,
                r.track_id,
                r.range,
                r.range_rate,
            )
            self.pub_radar.publish(rt)
        # Real time: /clock at clock_period. Lockstep: also at every tick where a peer that
        # runs on the clock is due (the controller runs on the samples' stamps).
        ticks = self.plant.ticks
        if ticks % self._clock_every == 0 or (
            self.lockstep and self.barrier.clock_needed(self.now_ns())
        ):
            self.pub_clock.publish(Clock(clock=stamp))


def main(args: list[str] | None = None) -> int:
    return spin_node(PlantNode, args, run=run)


def await_peers(node: PlantNode, lean: LeanSpinner, t_ns: int, timeout: float) -> bool:
    """Serve callbacks until every lockstep peer has answered ``t_ns``; drop the silent ones."""
    barrier = node.barrier
    deadline = time.monotonic() + timeout
    while rclpy.ok():
        waiting = barrier.waiting_for(t_ns)
        if not waiting:
            lean.poll()  # the peers' outputs arrived before their answers
            return True
        if time.monotonic() > deadline:
            for name in waiting:
                barrier.drop(name)
                node.diag.count("lockstep_peers_lost", f"lockstep peer {name} stopped answering")
                node.diag.set_fault(f"lockstep peer(s) lost: {', '.join(waiting)}")
            return False
        lean.poll(WAIT_NS)  # wakes on the next answer
    return False


def start_lockstep(node: PlantNode, lean: LeanSpinner) -> None:
    """Hand-shake in two steps. Pre-roll: /clock one tick before the start, repeated until
    every peer has answered it (a peer whose subscription matched late gets it again), then
    2 s without /clock to let discovery settle (the recorder finds topics every 0.5 s; it
    leaves out what arrives during pre-roll; no repetition of the pre-roll tick is then in
    flight when the start tick comes). Then the start tick, answered by all, with every
    subscription matched: from here on each run is the same."""
    t0 = node.now_ns()
    pre = Clock(clock=ns_to_stamp(t0 - round(node.plant.params.sim.state_period * 1e9)))
    pre_ns = stamp_to_ns(pre.clock)
    deadline = time.monotonic() + max(30.0, node.opts.lockstep_timeout)
    settle_until: float | None = None
    next_pre = 0.0
    while rclpy.ok():
        now = time.monotonic()
        if not node.barrier.waiting_for(pre_ns):
            settle_until = settle_until or now + 2.0
            if now >= settle_until:
                break
        elif now > deadline:
            await_peers(node, lean, pre_ns, 0.0)  # drops and reports them
            break
        elif now >= next_pre:  # every 0.1 s: each peer answers each repetition
            node.pub_clock.publish(pre)
            next_pre = now + 0.1
        lean.poll(100_000_000)
    node.pub_clock.publish(Clock(clock=ns_to_stamp(t0)))
    await_peers(node, lean, t0, node.opts.lockstep_timeout)
    node.get_logger().info(f"lockstep with {', '.join(node.barrier.peers) or 'no peers'}")


def run(node: PlantNode, ex: SingleThreadedExecutor) -> None:
    # Subscriptions, timers and services from one reused wait set (node_tools.LeanSpinner):
    # an rclpy executor pass (~0.3 ms of Python here) costs more than a whole plant tick.
    lean = LeanSpinner(node, ex, slow_period=SLOW_PERIOD)
    if node.lockstep:
        run_lockstep(node, lean)
    else:
        run_real_time(node, lean)


def run_lockstep(node: PlantNode, lean: LeanSpinner) -> None:
    """Advance sim time tick by tick, each when the peers have answered the last one."""
    plant = node.plant
    n_end = round(node.scenario.duration / plant.params.sim.state_period)
    if node.start_after:
        await_subscribers(node, node.start_after)
    start_lockstep(node, lean)
    start = time.monotonic()
    while rclpy.ok():
        out = plant.tick()
        node.publish(out)
        await_peers(node, lean, node.now_ns(), node.opts.lockstep_timeout)
        if plant.ticks % 1000 == 0:
            node.diag.values["sim_time"] = f"{plant.t:.1f}"
            elapsed = time.monotonic() - start
            node.diag.values["real_time_ratio"] = f"{plant.t / max(elapsed, 1e-9):.3f}"
        if node.opts.exit_at_end and plant.ticks >= n_end:
            elapsed = time.monotonic() - start
            node.get_logger().info(
                f"scenario done at t={plant.t:.2f} s (lockstep, {plant.t / elapsed:.2f} x real "
                f"time)"
            )
            node.diag.publish()
            break


def await_subscribers(node: PlantNode, names: list[str], timeout: float = 30.0) -> None:
    """Before the first tick (lockstep: before the pre-roll), wait until each of ``names``
    (the recorder) has subscribed to every topic the plant publishes. The recorder finds
    topics by polling (every 0.5 s), and only once the plant is up; on a loaded 2-core
    machine it missed the first 0.8 s of /ebooster/state and 2.5 s of /vehicle/state. Real
    time: sim time then starts from now."""
    deadline = time.monotonic() + timeout
    while rclpy.ok():
        missing = unsubscribed(node, [node.get_name()], names)
        if not missing:
            break
        if time.monotonic() > deadline:
            node.get_logger().warning(f"starting without: {', '.join(missing)}")
            break
        time.sleep(0.05)
    restart_epoch(node)


def restart_epoch(node: PlantNode) -> None:
    """After a wait before the first tick: sim time starts from now (unless ``epoch`` fixes
    it), as without the wait."""
    if node.opts.epoch <= 0.0:
        node.epoch_ns = (time.time_ns() // 1_000_000) * 1_000_000


def uncommanded(node: PlantNode, names: list[str]) -> list[str]:
    """Which of ``names`` cannot command the drive yet: not subscribed to /ebooster/state or
    not publishing /ebooster/motor_cmd in this node's view of the graph, or (for all of them)
    no publisher matched on the plant's subscription, no reader on its state publisher."""
    readers = {s.node_name for s in node.get_subscriptions_info_by_topic("/ebooster/state")}
    writers = {p.node_name for p in node.get_publishers_info_by_topic("/ebooster/motor_cmd")}
    out = [n for n in names if n not in readers or n not in writers]
    if not out and (
        node.sub_motor.get_publisher_count() < len(names)
        or node.pub_state.get_subscription_count() < len(names) + len(node.start_after)
    ):
        out = ["(matching)"]
    return out


def await_commanders(node: PlantNode, names: list[str], timeout: float = 30.0) -> None:
    """Real time, before the first tick: wait until ``names`` (the pressure controller) can
    answer the first sample. Started before that, the drive has no command for the
    first 0.3-2 s of a run (discovery), and the HCU backup brakes meanwhile on the pressure
    target with fluid drawn from the reservoir: the booster then takes over a circuit with a
    surplus, where its rod brakes close to the compensation ports."""
    deadline = time.monotonic() + timeout
    while rclpy.ok():
        missing = uncommanded(node, names)
        if not missing:
            break
        if time.monotonic() > deadline:
            node.get_logger().warning(
                f"starting without a drive command from: {', '.join(missing)}; the HCU "
                "backup brakes until the first one"
            )
            break
        time.sleep(0.02)


def run_real_time(node: PlantNode, lean: LeanSpinner) -> None:
    """Tick at the sensor period of wall time (``real_time``; otherwise as fast as the machine
    allows). Sim time keeps to the wall clock: a tick is due at its deadline, and a loop that
    wakes late (the process was not scheduled) integrates the ticks it missed without
    publishing them, counts each as a late tick, and publishes the tick due now. Sim time
    never falls behind the wall clock by more than one period, so the stamps another stack
    takes from its system clock stay comparable, and the drive's watchdog and the sensors'
    gap see the stall as the physics would: the commands in force are held meanwhile."""
    plant, opts = node.plant, node.opts
    if node.commanders:
        await_commanders(node, node.commanders)
        restart_epoch(node)
    if node.start_after:
        await_subscribers(node, node.start_after)
    period = plant.params.sim.state_period
    wall_period = period / opts.real_time_factor
    n_end = round(node.scenario.duration / period)
    start = time.monotonic()
    start_ns = time.time_ns()
    pacer = Pacer(start, wall_period, n_end - 1)
    next_report = 1000
    try:
        while rclpy.ok():
            lean.poll()  # the commands that arrived during the last period act from this tick
            if opts.real_time:
                missed = pacer.missed(time.monotonic(), plant.ticks)
                if missed:
                    if opts.stats_file:
                        node.late_tick_ns.append(time.time_ns())
                        node.stalls.append(missed)
                        node.stall_seqs.append(node._sent_seq)  # the first silent sample's seq
                    for _ in range(missed):
                        plant.tick_samples()
            out = plant.tick()
            node.publish(out)
            if opts.real_time:
                ahead = pacer.wait(time.monotonic(), plant.ticks)
                if ahead > 0.0:
                    time.sleep(ahead)
            if plant.ticks >= next_report:
                next_report += 1000
                node.diag.values["sim_time"] = f"{plant.t:.1f}"
                node.diag.values["late_ticks"] = str(pacer.late_ticks)
                node.diag.values["worst_lag_ms"] = f"{pacer.worst_lag * 1e3:.2f}"
                elapsed = time.monotonic() - start
                node.diag.values["real_time_ratio"] = f"{plant.t / max(elapsed, 1e-9):.3f}"
            if opts.exit_at_end and plant.ticks >= n_end:
                node.get_logger().info(
                    f"scenario done at t={plant.t:.2f} s; late ticks {pacer.late_ticks}, "
                    f"worst lag {pacer.worst_lag * 1e3:.2f} ms"
                )
                node.diag.publish()
                if opts.stats_file:
                    lean.poll(2_000_000)  # the answers to the last samples, taken as in the loop
                break
    finally:  # at the scenario's end, or stopped before it (SIGINT, SIGTERM): the figures so far
        if opts.stats_file:
            node.late_ticks = pacer.late_ticks
            write_stats(node, time.monotonic() - start, pacer.worst_lag, start_ns)


def write_stats(node: PlantNode, elapsed: float, worst_lag: float, start_ns: int) -> None:
    """The run's timing figures as JSON (benchmarks/bench_latency.py reads them). The late
    answers and ticks are also listed by when they happened [s from the start of the run], and
    with the wall-clock start and the system - monotonic clock offset [ns], to find them in a
    system trace (perf sched record -k CLOCK_MONOTONIC)."""
    lat = sorted(node.latency_ns)
    ticks = node.plant.ticks
    end_ns = time.time_ns()
    unanswered = [t for t in node.unanswered_ns.values() if t < end_ns - LATE_ANSWER_NS]

    def pct(q: float) -> float:
        return lat[min(len(lat) - 1, int(q * len(lat)))] * 1e-6 if lat else math.nan

    stats = {
        "ticks": ticks,
        "sim_time_s": node.plant.t,
        "wall_time_s": elapsed,
        "answered": len(lat),
        "latency_ms": {"p50": pct(0.5), "p99": pct(0.99), "max": lat[-1] * 1e-6 if lat else None},
        "answers_later_than_2ms": sum(1 for x in lat if x > LATE_ANSWER_NS),
        # Samples never answered (each seq once: the sensor delay repeats the first), but not
        # those sent in the last 2 ms, whose answers were in flight when the run stopped.
        "unanswered": len(unanswered),
        "in_flight_at_end": len(node.unanswered_ns) - len(unanswered),
        "late_ticks": node.late_ticks,
        "worst_tick_lag_ms": worst_lag * 1e3,
        "late_answers_at_s": [(t - start_ns) * 1e-9 for t in node.late_answer_ns],
        "late_ticks_at_s": [(t - start_ns) * 1e-9 for t in node.late_tick_ns],
        "ticks_missed_there": node.stalls,
        "silent_from_seq": node.stall_seqs,
        "unanswered_at_s": sorted((t - start_ns) * 1e-9 for t in unanswered),
        "start_ns": start_ns,
        "system_minus_monotonic_ns": time.time_ns() - time.monotonic_ns(),
    }
    with open(node.opts.stats_file, "w", encoding="utf-8") as f:
        json.dump(stats, f, indent=1)


if __name__ == "__main__":
    raise SystemExit(main())
