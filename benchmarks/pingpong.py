"""Bare rclpy ping-pong with the real loop's message types and QoS: the floor under the
graph's state -> motor command latency on this machine (benchmarks/bench_latency.py).

    python benchmarks/pingpong.py pong MODE           # echoes each BoosterState as a MotorCommand
    python benchmarks/pingpong.py ping SECONDS MODE   # 1 kHz pings; prints the round trips as JSON

MODE ``executor``: both sides on rclpy's SingleThreadedExecutor (``spin`` / ``spin_once``);
``lean``: both on ebooster_common.node_tools.LeanSpinner (one reused wait set, messages taken
directly), as the graph's controller and recorder run.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from ebooster_msgs.msg import BoosterState, MotorCommand
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ebooster_common.node_tools import (
    QOS_SENSOR,
    LeanSpinner,
    dispatch_waiting,
    lean_publisher,
    lean_subscription,
)

QOS_CMD = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def pong(mode: str) -> None:
    node = Node("pingpong_pong")
    pub = lean_publisher(node, MotorCommand, "/bench/cmd", QOS_CMD)

    def on_state(msg: BoosterState) -> None:
        out = MotorCommand()
        out.state_stamp = msg.header.stamp
        out.state_seq = msg.seq
        pub.publish(out)

    lean_subscription(node, BoosterState, "/bench/state", on_state, QOS_SENSOR)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    if mode == "lean":
        LeanSpinner(node, ex, slow_period=0.1).spin()
    else:
        ex.spin()


def ping(seconds: float, mode: str) -> None:
    node = Node("pingpong_ping")
    pub = lean_publisher(node, BoosterState, "/bench/state", QOS_SENSOR)
    sent: dict[int, int] = {}
    rtt: list[int] = []

    def on_cmd(msg: MotorCommand) -> None:
        t = sent.pop(msg.state_seq, None)
        if t is not None:
            rtt.append(time.monotonic_ns() - t)

    lean_subscription(node, MotorCommand, "/bench/cmd", on_cmd, QOS_CMD)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    lean = LeanSpinner(node, ex, slow_period=0.1) if mode == "lean" else None
    t_end = time.monotonic() + 3.0  # discovery
    while time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.05)
    n = round(seconds * 1000)
    start = time.monotonic()
    for k in range(1, n + 1):
        msg = BoosterState()
        msg.seq = k
        sent[k] = time.monotonic_ns()
        pub.publish(msg)
        deadline = start + k * 1e-3
        while True:
            rest = deadline - time.monotonic()
            if rest <= 0.0:
                break
            if lean is not None:
                dispatch_waiting(lean.wait(round(rest * 1e9)))
            else:
                ex.spin_once(timeout_sec=min(rest, 0.0005))
    lat = sorted(rtt)

    def pct(q: float) -> float:
        return lat[min(len(lat) - 1, int(q * len(lat)))] * 1e-6 if lat else float("nan")

    print(
        json.dumps(
            {
                "mode": mode,
                "sent": n,
                "answered": len(lat),
                "latency_ms": {"p50": pct(0.5), "p99": pct(0.99), "max": pct(1.0)},
                "answers_later_than_2ms": sum(1 for x in lat if x > 2_000_000),
            }
        )
    )


def main() -> int:
    rclpy.init(args=sys.argv)
    try:
        if sys.argv[1] == "pong":
            pong(sys.argv[2])
        else:
            ping(float(sys.argv[2]), sys.argv[3])
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
