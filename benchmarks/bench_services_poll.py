"""What serving the parameter services costs a 1 kHz loop that nobody calls: the CPU time of one
``LeanSpinner.poll()`` (the plant's look at each tick) on a node shaped as the plant (three
subscriptions, two timers), without the parameter services, with them, and with them in every
wait (``SERVICE_PERIOD`` = 0). Thread CPU time, the best of 20 rounds of 5000 polls each.

    python benchmarks/bench_services_poll.py
"""

from __future__ import annotations

import time

import rclpy
from ebooster_msgs.msg import DriveCommand, MotorCommand, PressureTarget
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from ebooster_common import node_tools
from ebooster_common.node_tools import QOS_COMMAND, LeanSpinner, lean_subscription

ROUNDS, POLLS = 20, 5000


def _spinner(name: str, services: bool) -> tuple[Node, LeanSpinner]:
    n = Node(name, start_parameter_services=services)
    for topic, t in (("/a", MotorCommand), ("/b", DriveCommand), ("/c", PressureTarget)):
        lean_subscription(n, t, f"/bench_services{topic}", lambda _: None, QOS_COMMAND)
    n.create_timer(1.0, lambda: None)
    n.create_timer(1.0, lambda: None)
    ex = SingleThreadedExecutor()
    ex.add_node(n)
    return n, LeanSpinner(n, ex, slow_period=1.0)


def main() -> int:
    rclpy.init()
    cases = {
        "no parameter services": (_spinner("bench_none", False), node_tools.SERVICE_PERIOD),
        "parameter services": (_spinner("bench_params", True), node_tools.SERVICE_PERIOD),
        "services in every wait": (_spinner("bench_every", True), 0.0),
    }
    cpu: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(ROUNDS):  # interleaved: the machine's load weighs on every case alike
        for name, ((_, lean), period) in cases.items():
            node_tools.SERVICE_PERIOD = period
            t0 = time.thread_time_ns()
            for _ in range(POLLS):
                lean.poll()
            cpu[name].append((time.thread_time_ns() - t0) / POLLS / 1e3)
    for name, ((node, _), period) in cases.items():
        v = sorted(cpu[name])
        print(
            f"{name:24s} {len(list(node.services))} services, SERVICE_PERIOD {period * 1e3:g} ms:"
            f" CPU per poll best {v[0]:.2f} us, median {v[len(v) // 2]:.2f} us"
        )
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
