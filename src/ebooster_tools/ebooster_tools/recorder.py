"""Recorder node: writes every topic of the graph (or a chosen list) to a rosbag2 MCAP bag.

Raw CDR as received (``raw=True`` subscriptions, no deserialise/serialise round trip), message
definitions embedded, metadata.yaml written on close. Topics are discovered every 0.5 s, so the
recorder can be started before or after the nodes; each subscription matches the reliability
of the topic's publishers (a reliable subscriber would not hear a best-effort publisher).
Receive times are taken from the node's clock (sim time in the graph). SIGINT/SIGTERM close the
bag cleanly.

    ros2 run ebooster_tools recorder --ros-args -p output:=bags/run1 [-p topics:="['/a','/b']"]
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin

from ebooster_common.node_tools import lean_subscription
from ebooster_tools.typestore import project_typestore


class Recorder(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        self.declare_parameter("output", "")
        self.declare_parameter("topics", [""])
        out = self.get_parameter("output").value
        if not out:
            self.get_logger().fatal("parameter 'output' (bag directory) is required")
            raise SystemExit(2)
        self.only = [t for t in self.get_parameter("topics").value if t]
        self.path = Path(out)
        if self.path.exists():
            self.get_logger().fatal(f"{self.path} exists; choose a new bag directory")
            raise SystemExit(2)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.store = project_typestore()
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.conns: dict[str, Any] = {}
        self.subs: list[Any] = []
        self.count = 0
        self.create_timer(0.5, self._discover, clock=rclpy.clock.Clock())
        self._discover()
        self.get_logger().info(f"recording to {self.path}")

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.conns or (self.only and topic not in self.only):
                continue
            if topic.startswith("/rosout") or topic == "/parameter_events":
                continue
            msgtype = types[0]
            if msgtype not in self.store.fielddefs:
                self.get_logger().warning(f"skipping {topic}: type {msgtype} unknown")
                self.conns[topic] = None
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            best_effort = any(
                i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos
            )
            qos = QoSProfile(
                depth=1000,
                reliability=ReliabilityPolicy.BEST_EFFORT
                if best_effort
                else ReliabilityPolicy.RELIABLE,
            )
            conn = self.writer.add_connection(topic, msgtype, typestore=self.store)
            self.conns[topic] = conn
            self.subs.append(
                lean_subscription(
                    self, self._msg_class(msgtype), topic, self._make_cb(conn), qos, raw=True
                )
            )

    @staticmethod
    def _msg_class(msgtype: str) -> Any:
        pkg, _, name = msgtype.split("/")
        module = __import__(f"{pkg}.msg", fromlist=[name])
        return getattr(module, name)

    def _make_cb(self, conn: Any) -> Any:
        def cb(data: bytes) -> None:
            t = self.get_clock().now().nanoseconds or time.time_ns()
            self.writer.write(conn, t, data)
            self.count += 1

        return cb

    def close(self) -> None:
        self.writer.close()
        print(f"[recorder] wrote {self.count} messages to {self.path}", file=sys.stderr)


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args if args is not None else sys.argv)
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    node = None
    try:
        node = Recorder()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        return int(exc.code or 0)
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
