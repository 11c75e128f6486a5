"""ROS node of the inverse brake model: braking requests in, /ebooster/pressure_target out.

Inputs: /ebooster/decel_cmd (ebooster_msgs/DecelerationCommand), /ebooster/accel_cmd
(geometry_msgs/AccelStamped, linear.x < 0 brakes; source EXTERNAL, source_id "accel_cmd"),
/vehicle/state (speed and grade for eq. 12; the accelerometer, wheel speeds and drive torque
for the brake-effectiveness estimate), and, for the estimate's gate only, /ebooster/state (the
drive's state and the HCU backup flag) and /ebooster/motor_cmd (the pressure controller's
monitor level): the estimate learns only while the booster alone brakes and is trusted.
Publishes the target at 100 Hz. Every rejected request is counted on /diagnostics, in all
(``rejected_commands``, the last one's reason in ``rejected_commands.last``) and by reason
(``rejected_commands.<reason>``, ``inverse_model.REJECT_REASONS``: source, allow_list, frame,
non_finite, range, jerk, stale, future); a zero stamp means "now" and is counted too.
"""

from __future__ import annotations

import functools
from typing import Any

from ebooster_msgs.msg import (
    BoosterState,
    DecelerationCommand,
    MotorCommand,
    PressureTarget,
    VehicleState,
)
from geometry_msgs.msg import AccelStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ebooster_common.lockstep import LockstepPeer
from ebooster_common.node_tools import (
    QOS_COMMAND,
    QOS_SENSOR,
    Diagnostics,
    OfferedCounter,
    declare_params,
    guard_subscriptions,
    lean_publisher,
    lean_subscription,
    spin_node,
    stamp_to_ns,
    take_waiting,
)
from ebooster_control.inverse_model import (
    REJECT_REASONS,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
    InverseModelParams,
    decel_from_accel,
)

PERIOD = 0.01
FLOOD_PER_TICK = 20  # more commands than this per tick (2 kHz) are reported as a flood
VEHICLE_PERIOD = 0.01  # [s] /vehicle/state period (100 Hz) for the accelerometer low-pass
#: /ebooster/state and /ebooster/motor_cmd (1 kHz): the newest sample of each is taken at each
#: 100 Hz tick (a failed drive latches DRIVE_FAULT, a watchdog trip and the backup last at least
#: the 10 ms watchdog time, the monitor's level is latched).
QOS_BOOSTER = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


class InverseModelNode(Node):
    def __init__(self) -> None:
        super().__init__("inverse_model")
        self.params = declare_params(self, InverseModelParams)
        self.core = BrakeRequestManager(self.params)
        self.diag = Diagnostics(self, "ebooster_control", refresh=self._report_learned)
        # The rejections in all and by reason, on every report from the start (0: none yet).
        for key in ("rejected_commands", *(f"rejected_commands.{r}" for r in REJECT_REASONS)):
            self.diag.counts[key] = 0
        self.pub = lean_publisher(self, PressureTarget, "/ebooster/pressure_target", QOS_COMMAND)
        lean_subscription(
            self, DecelerationCommand, "/ebooster/decel_cmd", self._on_decel, QOS_COMMAND
        )
        lean_subscription(self, AccelStamped, "/ebooster/accel_cmd", self._on_accel, QOS_COMMAND)
        lean_subscription(self, VehicleState, "/vehicle/state", self._on_vehicle, QOS_SENSOR)
        # The booster's samples only gate the estimate: the newest is taken at the tick from a
        # reader of a node that is not spun (a wake-up per 1 kHz sample cost +5.7 s of CPU per
        # 20 s of a lockstep run, 29 % of a core; all ten per tick +1.7 s; the newest ~+0.3 s).
        # It serves no services (it is never spun: a service there would never answer a
        # `ros2 param list` or a type-description request; the parameters are the node's).
        self._reader = Node(
            "inverse_model_booster_reader",
            context=self.context,
            start_parameter_services=False,
            parameter_overrides=[Parameter("start_type_description_service", value=False)],
        )
        self._booster = lean_subscription(
            self._reader, BoosterState, "/ebooster/state", lambda _: None, QOS_BOOSTER
        )
        self._motor = lean_subscription(
            self._reader, MotorCommand, "/ebooster/motor_cmd", lambda _: None, QOS_BOOSTER
        )
        self._booster_ok = True  # the drive is OK and the HCU backup is off
        self._controller_trusted = True  # the controller's monitor trusts booster and sensors
        # Lockstep graph: inputs are used from the tick after their stamp (deterministic runs).
        self.lockstep = LockstepPeer(self, every_tick=False)
        self.lockstep.create_timer(PERIOD, self._tick)
        self._offered = OfferedCounter()  # commands sent to us since the last tick (flood)
        self.type_guard = guard_subscriptions(self, self.diag)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self, header: Any) -> float | None:
        ns = stamp_to_ns(header.stamp)
        if ns == 0:
            self.diag.count("zero_stamp_as_now")
            return None
        return ns * 1e-9

    def _submit(
        self, decel: float, source: int, source_id: str, jerk: float | None, header: Any
    ) -> None:
        why = self.core.submit(
            self._now(), self._stamp(header), decel, source, source_id, jerk, header.frame_id
        )
        if why is None:
            self.diag.count(f"accepted_{source_id or source}")
            return
        self.diag.count(f"rejected_commands.{why.reason}")
        self.diag.count("rejected_commands", f"{source_id or source}: {why.text}")

    def _on_decel(self, msg: DecelerationCommand, info: dict[str, int] | None = None) -> None:
        self._offered.observe(f"{msg.source}:{msg.source_id}", info)
        jerk = msg.jerk_limit if msg.is_defined_jerk_limit else None
        self.lockstep.gate(
            stamp_to_ns(msg.header.stamp),
            f"decel:{msg.source}:{msg.source_id}",
            lambda: self._submit(msg.deceleration, msg.source, msg.source_id, jerk, msg.header),
        )

    def _on_accel(self, msg: AccelStamped) -> None:
        ax = msg.accel.linear.x
        self.lockstep.gate(
            stamp_to_ns(msg.header.stamp),
            "accel",
            lambda: self._submit(
                decel_from_accel(ax), SOURCE_EXTERNAL, "accel_cmd", None, msg.header
            ),
        )

    def _on_vehicle(self, msg: VehicleState) -> None:
        self.lockstep.gate(stamp_to_ns(msg.header.stamp), "vehicle", lambda: self._vehicle(msg))

    def _vehicle(self, msg: VehicleState) -> None:
        self.core.set_vehicle(
            msg.speed,
            msg.grade,
            msg.acceleration,
            VEHICLE_PERIOD,
            tuple(msg.wheel_speed),
            msg.drive_torque,
        )

    def _take_booster(self) -> None:
        """The newest controller command and booster sample, if they came since the last tick,
        each with its stamp; either one updates the core's gate with both verdicts."""
        for cmd, _ in take_waiting(self._motor):
            trusted = cmd.monitor_level == MotorCommand.MONITOR_OK
            self.lockstep.gate(
                stamp_to_ns(cmd.header.stamp),
                "monitor",
                functools.partial(self._gate, trusted=trusted),
            )
        for msg, _ in take_waiting(self._booster):
            own = msg.drive_state == BoosterState.DRIVE_OK and not msg.backup_active
            self.lockstep.gate(
                stamp_to_ns(msg.header.stamp), "booster", functools.partial(self._gate, own=own)
            )

    def _gate(self, own: bool | None = None, trusted: bool | None = None) -> None:
        if own is not None:
            self._booster_ok = own
        if trusted is not None:
            self._controller_trusted = trusted
        self.core.set_booster(self._booster_ok and self._controller_trusted)

    def destroy_node(self) -> None:
        self._reader.destroy_node()
        super().destroy_node()

    def _tick(self) -> None:
        offered = self._offered.take()
        if offered > FLOOD_PER_TICK:
            self.diag.count(
                "command_flood",
                f"/ebooster/decel_cmd: {offered} commands sent in one {PERIOD * 1e3:.0f} ms tick "
                f"(> {FLOOD_PER_TICK}): only the newest per source is used",
            )
        self._take_booster()
        self.lockstep.flush(self.get_clock().now().nanoseconds)
        out = self.core.step(self._now(), PERIOD)
        m = PressureTarget()
        m.header.stamp = self.get_clock().now().to_msg()
        m.pressure = out.pressure
        m.deceleration = out.deceleration
        m.deceleration_request = out.deceleration_request
        m.mode = out.mode
        m.source = out.source
        m.adhesion_limited = out.adhesion_limited
        self.pub.publish(m)

    def _report_learned(self) -> None:
        """What the model has learned, on /diagnostics: theta and the feedback trim."""
        self.diag.values["effectiveness"] = f"{self.core.effectiveness:.4f}"
        self.diag.values["correction"] = f"{self.core.correction:.4f}"


def main(args: list[str] | None = None) -> int:
    return spin_node(InverseModelNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
