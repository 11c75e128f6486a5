"""ROS node of the emergency brake (AEB-style): /vehicle/state + /vehicle/radar in;
/ebooster/decel_cmd (source EMERGENCY, source_id "aeb", with its jerk limit) out while it brakes,
and zero for ``release_time`` after; its stage, TTC and activations on /diagnostics (a warning
level while it warns or brakes). The logic is ``acc_planner.emergency`` (no ROS)."""

from __future__ import annotations

import math

from ebooster_msgs.msg import DecelerationCommand, RadarTarget, VehicleState
from rclpy.node import Node

from acc_planner.emergency import STAGE_NAMES, EmergencyBrake, EmergencyParams
from ebooster_common.lockstep import LockstepPeer
from ebooster_common.node_tools import (
    QOS_COMMAND,
    QOS_SENSOR,
    Diagnostics,
    declare_params,
    guard_subscriptions,
    lean_publisher,
    lean_subscription,
    spin_node,
    stamp_to_ns,
)


class EmergencyBrakeNode(Node):
    def __init__(self) -> None:
        super().__init__("emergency_brake")
        self.params = declare_params(self, EmergencyParams)
        self.core = EmergencyBrake(self.params)
        self.diag = Diagnostics(self, "emergency_brake")
        self.pub = lean_publisher(self, DecelerationCommand, "/ebooster/decel_cmd", QOS_COMMAND)
        lean_subscription(self, VehicleState, "/vehicle/state", self._on_vehicle, QOS_SENSOR)
        lean_subscription(self, RadarTarget, "/vehicle/radar", self._on_radar, QOS_SENSOR)
        self.speed: float | None = None
        self.period = 1.0 / self.params.rate
        # Lockstep graph: inputs are used from the tick after their stamp (deterministic runs).
        self.lockstep = LockstepPeer(self, every_tick=False)
        self.lockstep.create_timer(self.period, self._tick)
        self.type_guard = guard_subscriptions(self, self.diag)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_vehicle(self, msg: VehicleState) -> None:
        if not math.isfinite(msg.speed):
            self.diag.count("rejected_vehicle_state", "non-finite vehicle speed")
            return
        self.lockstep.gate(stamp_to_ns(msg.header.stamp), "vehicle", lambda: self._vehicle(msg))

    def _vehicle(self, msg: VehicleState) -> None:
        self.speed = msg.speed

    def _on_radar(self, msg: RadarTarget) -> None:
        if msg.valid and not (math.isfinite(msg.range) and math.isfinite(msg.range_rate)):
            self.diag.count("rejected_radar", "non-finite radar target")
            return
        self.lockstep.gate(stamp_to_ns(msg.header.stamp), "radar", lambda: self._radar(msg))

    def _radar(self, msg: RadarTarget) -> None:
        self.core.observe(self._now(), msg.valid, msg.track_id, msg.range, msg.range_rate)

    def _tick(self) -> None:
        self.lockstep.flush(self.get_clock().now().nanoseconds)
        if self.speed is None:
            return  # no vehicle state yet: nothing to judge
        out = self.core.step(self._now(), self.period, self.speed)
        self.diag.values["stage"] = STAGE_NAMES[out.stage]
        self.diag.values["time_to_collision_s"] = f"{out.time_to_collision:.2f}"
        self.diag.values["activations"] = str(self.core.activations)
        if out.warning:
            self.diag.count("warning_cycles", "collision warning (AEB)")
        if not out.publish:
            return
        d = DecelerationCommand()
        d.header.stamp = self.get_clock().now().to_msg()
        d.header.frame_id = "base_link"
        d.deceleration = out.deceleration
        d.source = DecelerationCommand.SOURCE_EMERGENCY
        d.source_id = "aeb"
        d.is_defined_jerk_limit = True
        d.jerk_limit = out.jerk_limit
        self.pub.publish(d)


def main(args: list[str] | None = None) -> int:
    return spin_node(EmergencyBrakeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
