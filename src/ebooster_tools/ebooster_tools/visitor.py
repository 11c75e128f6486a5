"""A visitor of a running graph: one process that does what the stock ROS 2 tools do when a user
opens a second shell, then leaves.

    python -m ebooster_tools.visitor [--listen S] [--publish S] [--json FILE]

Like ``ros2 topic echo``, ``ros2 topic pub``, ``ros2 param list/describe/get/set`` and
``ros2 service call .../get_type_description``, each run:

- creates its own participant and node (``visitor_<pid>``, on the wall clock, as ros2cli's
  ``_ros2cli_<pid>`` node is), and waits for discovery to show the graph (its node list
  unchanged for two seconds);
- subscribes to every topic of the graph with the QoS ``ros2 topic echo`` picks (reliable and
  transient-local only when every publisher offers it) and counts what it receives;
- publishes on /ebooster/decel_cmd (DecelerationCommand, source EXTERNAL, ``cli``) and
  /ebooster/accel_cmd (AccelStamped) at 10 Hz, stamped with its own wall clock as
  ``ros2 topic pub`` with ``stamp: now`` does, requesting no deceleration (0 m/s^2: the
  graph's own request stays the strongest, so the brake must not change);
- ends those subscriptions (the echo is over) and calls every node's list_parameters,
  describe_parameters, get_parameters and get_type_description services, and set_parameters
  twice: every writable parameter to the value it has (an unchanged configuration) and one
  read-only parameter (which must be refused with a reason);
- destroys its node and exits.

It prints (or writes, ``--json``) what it saw: messages per topic, the nodes whose services
answered and the refusals. ``tests/test_visitors.py`` and ``benchmarks/bench_visitors.py``
start it many times against a braking real-time graph.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from typing import Any

import rclpy
from ebooster_msgs.msg import DecelerationCommand
from geometry_msgs.msg import AccelStamped
from rcl_interfaces.msg import Parameter, ParameterType
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    ListParameters,
    SetParameters,
)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from type_description_interfaces.srv import GetTypeDescription

#: [s] the longest wait for a service, and then for its answer (as ros2cli's default)
SERVICE_TIMEOUT = 5.0


def _msg_type(name: str) -> Any:
    """``pkg/msg/Name`` -> the message class, or None when it is not importable here."""
    pkg, kind, cls = name.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
    except (ImportError, AttributeError):
        return None


def _echo_qos(node: Node, topic: str) -> QoSProfile:
    """The QoS ``ros2 topic echo`` chooses: what every publisher of the topic offers."""
    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(
        i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos
    )
    latched = bool(infos) and all(
        i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos
    )
    return QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


#: [s] discovery is taken as done when the graph's node list has not changed for this long
SETTLE = 2.0
#: [ms] each service call's round trip, by service name (the visit's report)
CALL_MS: dict[str, float] = {}


#: the calls sent a second time (their first answer did not come)
RETRIED: list[str] = []


def _call(node: Node, srv_type: Any, name: str, request: Any) -> Any:
    """One service call with the ros2cli pattern (wait for the service, call, spin until the
    future is done); None when it did not answer in time. A request that goes out as soon as
    the client has matched the server's request reader can lose its answer: the server's
    response writer may not have matched the client's reader yet (DDS delivers to matched
    readers only; ROS 2 services have no handshake for it). A user sends such a command again;
    so does this, once, and says so (``RETRIED``)."""
    client = node.create_client(srv_type, name)
    try:
        if not client.wait_for_service(timeout_sec=SERVICE_TIMEOUT):
            return None
        for attempt in range(2):
            t0 = time.monotonic()
            future = client.call_async(request)
            rclpy.spin_until_future_complete(node, future, timeout_sec=SERVICE_TIMEOUT)
            CALL_MS[name] = round((time.monotonic() - t0) * 1e3, 2)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
            if attempt == 0:
                RETRIED.append(name)
        return None
    finally:
        node.destroy_client(client)


def visit_node(node: Node, target: str, report: dict[str, Any]) -> None:
    """The parameter and type-description calls on ``target`` (a fully qualified name). A
    node that offers no parameter services is left out, as ``ros2 param list`` leaves it."""
    ns, _, name = target.rpartition("/")
    offered = {s for s, _ in node.get_service_names_and_types_by_node(name, ns or "/")}
    if f"{target}/list_parameters" not in offered:
        report["without_parameter_services"].append(target)
        return
    listed = _call(node, ListParameters, f"{target}/list_parameters", ListParameters.Request())
    if listed is None:
        report["unanswered"].append(f"{target}/list_parameters")
        return
    names = list(listed.result.names)
    desc = _call(
        node,
        DescribeParameters,
        f"{target}/describe_parameters",
        DescribeParameters.Request(names=names),
    )
    got = _call(
        node, GetParameters, f"{target}/get_parameters", GetParameters.Request(names=names)
    )
    if desc is None or got is None:
        report["unanswered"].append(f"{target}/describe|get_parameters")
        return
    writable: list[Parameter] = []
    read_only: list[Parameter] = []
    for d, v in zip(desc.descriptors, got.values):
        if v.type == ParameterType.PARAMETER_NOT_SET:
            continue
        (read_only if d.read_only else writable).append(Parameter(name=d.name, value=v))
    for batch in (writable, read_only[:1]):
        if not batch:
            continue
        res = _call(
            node,
            SetParameters,
            f"{target}/set_parameters",
            SetParameters.Request(parameters=batch),
        )
        if res is None:
            report["unanswered"].append(f"{target}/set_parameters")
            continue
        for p, r in zip(batch, res.results):
            if not r.successful:
                report["refused"].append(f"{target}: {p.name}: {r.reason}")
    # get_type_description for a type the node publishes (as a type-aware tool asks).
    req = GetTypeDescription.Request(include_type_sources=True)
    short = target.rsplit("/", 1)[-1]
    for topic, _ in node.get_topic_names_and_types():
        for info in node.get_publishers_info_by_topic(topic):
            if info.node_name == short:
                req.type_name = info.topic_type
                req.type_hash = str(info.topic_type_hash)
                break
        if req.type_name:
            break
    td = _call(node, GetTypeDescription, f"{target}/get_type_description", req)
    if td is None:
        report["unanswered"].append(f"{target}/get_type_description")
    report["nodes"].append(target)


def visit(listen: float, publish: float, wait_graph: float = 10.0) -> dict[str, Any]:
    """One visit (see the module docstring); returns what it saw."""
    rclpy.init()
    node = rclpy.create_node(f"visitor_{os.getpid()}")
    report: dict[str, Any] = {
        "node": node.get_name(),
        "received": {},
        "nodes": [],
        "unanswered": [],
        "refused": [],
        "without_parameter_services": [],
        "phases_ns": {"created": time.time_ns()},  # when each phase began (system clock)
    }
    phases = report["phases_ns"]
    try:
        # Discovery: until the graph's nodes are seen and their list has not changed for
        # SETTLE seconds (each participant announces itself at start-up and every 3 s after;
        # a tool that asks at once sees part of the graph, as `ros2 node list` right after
        # `ros2 daemon start` does).
        deadline = time.monotonic() + wait_graph
        seen: set[str] = set()
        stable_since = time.monotonic()
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
            names = {n for n, _ in node.get_node_names_and_namespaces()}
            if names != seen:
                seen, stable_since = names, time.monotonic()
            elif any(t.startswith("/ebooster") for t, _ in node.get_topic_names_and_types()):
                if time.monotonic() - stable_since >= SETTLE:
                    break
        phases["subscribe"] = time.time_ns()
        counts: dict[str, int] = {}
        subs = []
        for topic, types in node.get_topic_names_and_types():
            cls = _msg_type(types[0])
            if cls is None:
                continue
            counts[topic] = 0

            def cb(_msg: Any, topic: str = topic) -> None:
                counts[topic] += 1

            subs.append(node.create_subscription(cls, topic, cb, _echo_qos(node, topic)))
        pub_decel = node.create_publisher(DecelerationCommand, "/ebooster/decel_cmd", 10)
        pub_accel = node.create_publisher(AccelStamped, "/ebooster/accel_cmd", 10)
        phases["publish"] = time.time_ns()
        end = time.monotonic() + max(listen, publish)
        next_pub = time.monotonic()
        pub_end = time.monotonic() + publish
        while time.monotonic() < end:
            now = time.monotonic()
            if now >= next_pub and now < pub_end:
                stamp = node.get_clock().now().to_msg()
                d = DecelerationCommand(deceleration=0.0, source=0, source_id="cli")
                d.header.stamp, d.header.frame_id = stamp, "base_link"
                pub_decel.publish(d)
                a = AccelStamped()
                a.header.stamp, a.header.frame_id = stamp, "base_link"
                pub_accel.publish(a)
                next_pub = now + 0.1
            rclpy.spin_once(node, timeout_sec=0.02)
        # The echo ends before the parameter calls, as two stock commands run one after the
        # other: a process that kept 3 kHz of subscriptions while calling would queue each
        # answer behind them (calls of 0.2-5 s on a 2-core machine beside the 1 kHz pair).
        for sub in subs:
            node.destroy_subscription(sub)
        graph = [
            f"{ns.rstrip('/')}/{n}"
            for n, ns in node.get_node_names_and_namespaces()
            if not n.startswith("visitor_") and not n.startswith("_")
        ]
        phases["services"] = time.time_ns()
        for target in sorted(graph):
            visit_node(node, target, report)
        report["received"] = counts
        report["call_ms"] = dict(CALL_MS)
        report["retried"] = list(RETRIED)
    finally:
        phases["leave"] = time.time_ns()
        node.destroy_node()
        rclpy.try_shutdown()
        phases["left"] = time.time_ns()
    return report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--listen", type=float, default=1.0, help="[s] receive this long")
    ap.add_argument("--publish", type=float, default=1.0, help="[s] publish commands this long")
    ap.add_argument("--json", default="", help="write the report here instead of stdout")
    a = ap.parse_args(argv)
    report = visit(a.listen, a.publish)
    text = json.dumps(report, indent=1)
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            f.write(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
