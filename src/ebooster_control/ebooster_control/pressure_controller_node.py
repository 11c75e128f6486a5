"""ROS node of the cascaded pressure controller: /ebooster/state in, /ebooster/motor_cmd out.

Event-driven: each booster state sample (1 kHz) is answered by one motor command carrying the
sample's stamp and sequence number (for latency analysis). The latest /ebooster/pressure_target
is the reference; if targets stop for ``target_timeout`` the last one is held (the inverse model
owns the command-loss policy; holding is the safe default here) and a diagnostic is raised.

With ``monitor.adaptation.store`` set, the learned PV model is read from that file at start-up
and written to it (curve_store.py) once a second when it changed and the brake is released,
from a worker thread (a file sync must not stall the 1 kHz loop), and at shutdown.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

from ebooster_msgs.msg import BoosterState, MotorCommand, PressureTarget
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ebooster_common.lockstep import LockstepPeer
from ebooster_common.node_tools import (
    QOS_COMMAND,
    Diagnostics,
    declare_params,
    guard_subscriptions,
    lean_publisher,
    lean_subscription,
    spin_node,
    stamp_to_ns,
)
from ebooster_common.nvm import NotStored, StoreError
from ebooster_control.cascade import (
    TARGET_REJECT_REASONS,
    ControllerInput,
    ControllerParams,
    PressureController,
    sample_dt,
    target_rejection,
)
from ebooster_control.curve_store import CurveStore
from ebooster_control.monitor import (
    FAULT_COMPONENTS,
    LEVEL_NAMES,
    MonitorConfig,
    PlausibilityMonitor,
    supervised_step,
)
from ebooster_control.node_options import ControllerNodeOptions

QOS_STATE = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE
)


class PressureControllerNode(Node):
    def __init__(self) -> None:
        super().__init__("pressure_controller")
        # Every parameter is read-only (the cascade and its monitor are configured once, at
        # start): ros2 param set is refused with the reason.
        self.params = declare_params(self, ControllerParams)
        # The plausibility monitor (monitor.py) runs in front of the cascade.
        mon = declare_params(self, MonitorConfig).monitor
        opts = declare_params(self, ControllerNodeOptions)
        self._target_timeout_ns = round(opts.target_timeout * 1e9)
        self.core = PressureController(self.params)
        self.monitor = PlausibilityMonitor(mon, self.params.nominal)
        self.diag = Diagnostics(self, "ebooster_control", refresh=self._keep_curve)
        self._store: CurveStore | None = None
        self._writer = ThreadPoolExecutor(1, thread_name_prefix="pv_store")
        self._writing: Future[None] | None = None
        self._rod_travel = 0.0  # the last sample's [m]: behind the ports, the brake is released
        if mon.adaptation.enabled and mon.adaptation.store:
            self._restore(Path(mon.adaptation.store))
        self.pub = lean_publisher(
            self,
            MotorCommand,
            "/ebooster/motor_cmd",
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
        )
        for r in TARGET_REJECT_REASONS:  # by reason on every report from the start
            self.diag.counts[f"rejected_target.{r}"] = 0
        # Targets before states: with both waiting, the executor serves a target first.
        lean_subscription(
            self, PressureTarget, "/ebooster/pressure_target", self._on_target, QOS_COMMAND
        )
        # Depth 1: a control loop wants the newest sample; an older one waiting is stale.
        lean_subscription(self, BoosterState, "/ebooster/state", self._on_state, QOS_STATE)
        # Lockstep graph: answer each state sample once the queue is drained, with the targets
        # stamped before the sample (ebooster_common.lockstep).
        self.lockstep = LockstepPeer(
            self,
            every_tick=True,
            time_fn=lambda: self._now_ns or self.get_clock().now().nanoseconds,
        )
        self._pending: BoosterState | None = None
        self.lockstep.on_idle(self._answer_pending)
        self._now_ns = 0
        self.target = PressureTarget()
        self._target_ns = 0
        self._last_ns: int | None = None
        self._last_seq = -1
        self._cmd = MotorCommand()
        self.type_guard = guard_subscriptions(self, self.diag)

    def _restore(self, path: Path) -> None:
        self._store = CurveStore(path, self.monitor)
        try:
            self.get_logger().info(self._store.load())
            self.diag.values["pv_model.restored"] = path.name
        except NotStored as exc:
            self.get_logger().info(f"{exc}: starting from initial_scale / initial_offset")
        except (StoreError, ValueError) as exc:
            # kept aside for a look, not overwritten by the next write
            refused = path.with_name(path.name + ".refused")
            try:
                path.replace(refused)
            except OSError:
                refused = path
            self.diag.count(
                "pv_model_refused",
                f"{exc} ({refused.name}): starting from initial_scale / initial_offset",
            )

    def _keep_curve(self) -> None:
        """Once a second: write the learned PV model if it changed and the brake is released
        (on the worker thread; a failed write is reported and tried again)."""
        st, w = self._store, self._writing
        if st is None:
            return
        if w is not None:
            if not w.done():
                return
            self._writing = None
            if w.exception() is not None:
                self.diag.count("pv_model_store_failed", f"{st.path}: {w.exception()}")
        released = (
            self.target.pressure == 0.0 and self._rod_travel < self.monitor.nominal.pv_travel[0]
        )
        v = st.due(released)
        if v is not None:
            self._writing = self._writer.submit(st.write, v)

    def destroy_node(self) -> None:
        """Ignition off: the last learned model is written before the node goes."""
        self._writer.shutdown(wait=True)
        st = self._store
        v = st.due(released=True) if st is not None else None
        if st is not None and v is not None:
            try:
                st.write(v)
            except (StoreError, OSError) as exc:
                self.get_logger().error(f"PV model not stored in {st.path}: {exc}")
        super().destroy_node()

    def _on_target(self, msg: PressureTarget) -> None:
        why = target_rejection(msg.pressure, msg.mode)
        if why is not None:
            self.diag.count(f"rejected_target.{why}")
            self.diag.count("rejected_target", f"pressure target {msg.pressure} / mode {msg.mode}")
            return
        self.lockstep.gate(stamp_to_ns(msg.header.stamp), "target", lambda: self._use(msg))

    def _use(self, msg: PressureTarget) -> None:
        self.target = msg
        self._target_ns = self._now_ns or self.get_clock().now().nanoseconds

    def _on_state(self, msg: BoosterState) -> None:
        if self.lockstep.enabled:
            self._answer_pending()  # a sample not answered yet is answered first
            self._pending = msg
        else:
            self._answer(msg)

    def _answer_pending(self) -> None:
        if self._pending is not None:
            msg, self._pending = self._pending, None
            self._answer(msg)

    def _answer(self, msg: BoosterState) -> None:
        t_ns = stamp_to_ns(msg.header.stamp)
        # The sample's stamp is the controller's time (sim time at 1 ms resolution; /clock
        # comes at 100 Hz in real-time runs).
        self._now_ns = t_ns
        if self.lockstep.enabled:
            self.lockstep.flush(t_ns)
        dt, jumped = sample_dt(self._last_ns, t_ns)
        if self._last_seq >= 0 and msg.seq != self._last_seq + 1:
            self.diag.count("state_samples_missed")
        self._last_seq = msg.seq
        if jumped:
            gap = (t_ns - (self._last_ns or t_ns)) * 1e-9
            self.diag.count("state_time_jumps", f"state sample dt {gap:.4f} s; assuming 1 ms")
        self._last_ns = t_ns
        self._rod_travel = msg.rod_travel
        now = self._now_ns or self.get_clock().now().nanoseconds
        if self._target_ns and now - self._target_ns > self._target_timeout_ns:
            self.diag.count(
                "target_timeouts",
                f"no pressure target for {self._target_timeout_ns / 1e9:g} s: holding the last",
            )
            self._target_ns = now
        u = ControllerInput(
            target_pressure=self.target.pressure,
            target_mode=self.target.mode,
            mc_pressure=msg.mc_pressure,
            motor_angle=msg.motor_angle,
            motor_speed=msg.motor_speed,
            pedal_travel=msg.pedal_travel,
            rod_travel=msg.rod_travel,
            abs_active=msg.abs_active,
            drive_state=msg.drive_state,
        )
        out, mon = supervised_step(self.core, self.monitor, dt, u, msg.current_q, t_ns * 1e-9)
        if mon.detected_now:
            self.diag.count("monitor_detections", mon.reason)
            self.diag.set_fault(f"{mon.reason} ({LEVEL_NAMES[mon.level]})")
            self.diag.values["monitor.level"] = LEVEL_NAMES[mon.level]
            self.diag.values["monitor.fault_code"] = str(int(mon.code))
            self.diag.values["monitor.fault"] = mon.code.name
            self.diag.values["monitor.component"] = FAULT_COMPONENTS[mon.code]
            self.diag.values["monitor.detected_at"] = f"{now * 1e-9:.3f}"
        if out.fault:
            self.diag.count("faults", out.fault)
        cmd = self._cmd  # one message, refilled: publish() serialises it before returning
        cmd.header.stamp.sec, cmd.header.stamp.nanosec = divmod(now, 1_000_000_000)
        cmd.state_stamp = msg.header.stamp
        cmd.state_seq = msg.seq
        cmd.current_ref = out.current_ref
        cmd.current_inertia = out.current_inertia
        cmd.current_feedback = out.current_feedback
        cmd.current_friction = out.current_friction
        cmd.current_load = out.current_load
        cmd.pressure_ref = out.pressure_ref
        released = u.target_mode == PressureTarget.MODE_RELEASE
        cmd.target_pressure = 0.0 if released else u.target_pressure
        cmd.position_ref = out.position_ref
        cmd.position_ff = out.position_ff
        cmd.speed_ref = out.speed_ref
        cmd.mode = out.mode
        cmd.saturated = out.saturated
        cmd.monitor_level = mon.level
        cmd.monitor_fault = int(mon.code)
        self.pub.publish(cmd)


def main(args: list[str] | None = None) -> int:
    return spin_node(PressureControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
