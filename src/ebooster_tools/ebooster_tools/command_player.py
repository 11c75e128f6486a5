"""Publishes braking requests into the graph, as another ADAS stack would.

Two uses:
  * a scenario's open-loop deceleration profile (``commands:`` in config/scenarios/*.yaml, the
    paper's Fig. 10 tests): ``command_player --scenario fig10_sine``;
  * one constant request from the command line: ``command_player --decel 2.0 --duration 3``.
Requests go to /ebooster/decel_cmd at ``--rate`` Hz, source EXTERNAL, stamped with the node's
clock (sim time in the graph).
"""

from __future__ import annotations

import argparse
import os
import sys

from ebooster_msgs.msg import DecelerationCommand
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from ebooster_common import scenario as scenario_mod
from ebooster_common.lockstep import LockstepPeer
from ebooster_common.node_tools import QOS_COMMAND, spin_node, wait_for_acks


def _profile(points: tuple[tuple[float, float], ...], t: float) -> float:
    if t <= points[0][0]:
        return points[0][1]
    for (t0, v0), (t1, v1) in zip(points, points[1:]):
        if t0 <= t <= t1:
            return v0 if t1 == t0 else v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    return points[-1][1]


class CommandPlayer(Node):
    def __init__(
        self, points: tuple[tuple[float, float], ...], duration: float, rate: float, source_id: str
    ) -> None:
        super().__init__("command_player")
        self.points, self.duration, self.source_id = points, duration, source_id
        self.pub = self.create_publisher(DecelerationCommand, "/ebooster/decel_cmd", QOS_COMMAND)
        self.t0: float | None = None
        self.done = False
        self.lockstep = LockstepPeer(self, every_tick=False)
        self.lockstep.create_timer(1.0 / rate, self._tick)

    def _tick(self) -> None:
        now = self.get_clock().now()
        if now.nanoseconds == 0 or self.lockstep.pre_roll():
            return  # no /clock yet (or the lockstep pre-roll: the profile starts at the start)
        t = now.nanoseconds * 1e-9
        if self.t0 is None:
            self.t0 = t
        rel = t - self.t0
        if rel > self.duration:
            self.done = True
            return
        m = DecelerationCommand()
        m.header.stamp = now.to_msg()
        m.header.frame_id = "base_link"
        m.deceleration = max(0.0, _profile(self.points, rel))
        m.source = DecelerationCommand.SOURCE_EXTERNAL
        m.source_id = self.source_id
        self.pub.publish(m)


def main(args: list[str] | None = None) -> int:
    argv = remove_ros_args(args if args is not None else sys.argv)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", help="play the scenario's commands: profile")
    ap.add_argument("--decel", type=float, help="constant deceleration [m/s^2]")
    ap.add_argument("--duration", type=float, default=3.0, help="[s] for --decel")
    ap.add_argument("--rate", type=float, default=50.0, help="[Hz]")
    ap.add_argument("--source-id", default="", help="source_id (default: scenario or cli)")
    ns = ap.parse_args(argv[1:])
    if ns.scenario:
        cfg = os.environ.get("EBOOSTER_CONFIG", "config")
        sc = scenario_mod.load(scenario_mod.find(ns.scenario, cfg))
        if not sc.commands:
            print(f"scenario {sc.name} has no commands: profile", file=sys.stderr)
            return 2
        points, duration, sid = sc.commands, sc.commands[-1][0], ns.source_id or "scenario"
    elif ns.decel is not None:
        points, duration, sid = ((0.0, ns.decel),), ns.duration, ns.source_id or "cli"
    else:
        ap.error("give --scenario or --decel")

    def run(node: CommandPlayer, executor: SingleThreadedExecutor) -> None:
        node.lockstep.spin(executor, until=lambda: node.done)
        # the profile's last commands may still be in the send queue: the subscribers (the
        # inverse model, a recorder) get them before the lockstep peer leaves and the process
        # exits
        wait_for_acks(node, [node.pub])
        node.lockstep.leave()

    return spin_node(lambda: CommandPlayer(points, duration, ns.rate, sid), args, run=run)


if __name__ == "__main__":
    raise SystemExit(main())
