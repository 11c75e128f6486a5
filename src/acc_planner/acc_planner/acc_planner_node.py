"""ROS node of the ACC planner: /vehicle/state + /vehicle/radar in; /ebooster/decel_cmd
(source ACC, source_id "acc"), /vehicle/drive_cmd and /acc/status out at ``rate``.
``set_speed`` and ``time_gap`` may be changed at run time; a change is checked as a whole
parameter set and refused with the reason when invalid. /diagnostics carries the state, the
takeover request (WARN level while raised), and counts of rejected / invalid radar samples and
target switches. The logic is ``acc_planner.planner`` (no ROS)."""

from __future__ import annotations

import math

from ebooster_msgs.msg import (
    AccStatus,
    DecelerationCommand,
    DriveCommand,
    RadarTarget,
    VehicleState,
)
from rclpy.node import Node

from acc_planner.planner import STATE_NAMES, AccParams, AccPlanner, Ego, Radar
from ebooster_common.lockstep import LockstepPeer
from ebooster_common.node_tools import (
    QOS_COMMAND,
    QOS_SENSOR,
    Diagnostics,
    declare_params,
    guard_subscriptions,
    lean_publisher,
    lean_subscription,
    runtime_updates,
    spin_node,
    stamp_to_ns,
)


class AccPlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("acc_planner")
        self.params = declare_params(self, AccParams)
        self.core = AccPlanner(self.params)
        runtime_updates(self, AccParams, lambda: self.params, self._apply)
        self.diag = Diagnostics(self, "acc_planner")
        self.pub_decel = lean_publisher(
            self, DecelerationCommand, "/ebooster/decel_cmd", QOS_COMMAND
        )
        self.pub_drive = lean_publisher(self, DriveCommand, "/vehicle/drive_cmd", QOS_COMMAND)
        self.pub_status = lean_publisher(self, AccStatus, "/acc/status", QOS_COMMAND)
        lean_subscription(self, VehicleState, "/vehicle/state", self._on_vehicle, QOS_SENSOR)
        lean_subscription(self, RadarTarget, "/vehicle/radar", self._on_radar, QOS_SENSOR)
        self.ego: Ego | None = None
        self.period = 1.0 / self.params.rate
        # Lockstep graph: inputs are used from the tick after their stamp (deterministic runs).
        self.lockstep = LockstepPeer(self, every_tick=False)
        self.lockstep.create_timer(self.period, self._tick)
        self.type_guard = guard_subscriptions(self, self.diag)

    def _apply(self, p: AccParams) -> None:
        self.params = p
        self.core.configure(p)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_vehicle(self, msg: VehicleState) -> None:
        self.lockstep.gate(stamp_to_ns(msg.header.stamp), "vehicle", lambda: self._vehicle(msg))

    def _vehicle(self, msg: VehicleState) -> None:
        if not (math.isfinite(msg.speed) and math.isfinite(msg.acceleration)):
            self.diag.count("rejected_vehicle_state", "non-finite vehicle state")
            return
        self.ego = Ego(msg.speed, msg.acceleration, msg.grade)

    def _on_radar(self, msg: RadarTarget) -> None:
        self.lockstep.gate(stamp_to_ns(msg.header.stamp), "radar", lambda: self._radar(msg))

    def _radar(self, msg: RadarTarget) -> None:
        if msg.valid and not (math.isfinite(msg.range) and math.isfinite(msg.range_rate)):
            self.diag.count("rejected_radar", "non-finite radar target")
            return
        if not msg.valid:
            self.diag.count("radar_invalid_samples")
        self.core.observe(self._now(), Radar(msg.valid, msg.track_id, msg.range, msg.range_rate))

    def _tick(self) -> None:
        self.lockstep.flush(self.get_clock().now().nanoseconds)
        if self.ego is None:
            return
        out = self.core.step(self._now(), self.period, self.ego)
        stamp = self.get_clock().now().to_msg()
        d = DecelerationCommand()
        d.header.stamp = stamp
        d.header.frame_id = "base_link"
        d.deceleration = out.deceleration
        d.source = DecelerationCommand.SOURCE_ACC
        d.source_id = "acc"
        self.pub_decel.publish(d)
        dc = DriveCommand()
        dc.header.stamp = stamp
        dc.torque = out.drive_torque
        self.pub_drive.publish(dc)
        s = AccStatus()
        s.header.stamp = stamp
        s.state = out.state
        s.set_speed = self.params.set_speed
        s.time_gap = self.params.time_gap
        s.desired_gap = out.desired_gap
        s.acceleration_request = out.accel_request
        s.acceleration_command = out.accel_command
        s.time_to_collision = out.time_to_collision
        s.takeover_request = out.takeover_request
        self.pub_status.publish(s)
        self.diag.values["state"] = STATE_NAMES[out.state]
        self.diag.values["takeover_request"] = str(out.takeover_request)
        self.diag.values["target_switches"] = str(self.core.tracker.switches)
        self.diag.values["required_decel_mps2"] = f"{out.required_decel:.2f}"
        if out.takeover_request:
            self.diag.count("takeover_cycles", "ACC authority not enough: takeover request")


def main(args: list[str] | None = None) -> int:
    return spin_node(AccPlannerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
