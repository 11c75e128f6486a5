"""Wait until a graph's nodes are up, before its plant starts the clock (scripts/start_graph.sh).

    python -m ebooster_tools.wait_nodes [--timeout S] [--recorder NAME] NODE ...

Returns 0 once every NODE is on the ROS graph of this ``ROS_DOMAIN_ID`` and, with
``--recorder``, that recorder has subscribed to every topic the other nodes publish (it finds
topics by polling, every 0.5 s): then a recording holds the run from its first tick. Returns 1
naming what is missing after ``--timeout`` seconds (default 60).

A fixed pause is not enough on a loaded machine: with the plant, the controller and the chain
started under SCHED_FIFO, the recorder (normal priority) took up to 11 s to start on a 2-core
machine with other graphs running, and the plant had run that long unrecorded.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any


def missing(node: Any, names: list[str], recorder: str) -> list[str]:
    """What is not there yet: node names, then ``recorder -> /topic`` subscriptions."""
    from ebooster_common.node_tools import unsubscribed

    up = {n for n, _ in node.get_node_names_and_namespaces()}
    out = [n for n in names if n not in up]
    if out or not recorder:
        return out
    return unsubscribed(node, names, [recorder])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("nodes", nargs="+")
    ap.add_argument("--timeout", type=float, default=60.0, help="[s] at most")
    ap.add_argument("--recorder", default="", help="this node records all the others' topics")
    ns = ap.parse_args(argv)

    import rclpy
    from rclpy.node import Node

    rclpy.init(args=[])
    node = Node("wait_nodes", start_parameter_services=False)
    try:
        t0 = time.monotonic()
        while True:
            left = missing(node, ns.nodes, ns.recorder)
            if not left:
                print(f"[wait_nodes] all up after {time.monotonic() - t0:.1f} s", file=sys.stderr)
                return 0
            if time.monotonic() - t0 > ns.timeout:
                print(
                    f"[wait_nodes] not up after {ns.timeout:g} s: {', '.join(left)}",
                    file=sys.stderr,
                )
                return 1
            time.sleep(0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
