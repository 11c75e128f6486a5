"""ROS-side helpers shared by the ebooster nodes: parameters, QoS, diagnostics, time, entry."""

from __future__ import annotations

import math
import sys
from collections import Counter
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from ebooster_common.paramspec import ConfigError, FieldSpec, field_specs, from_flat, to_flat

T = TypeVar("T")

#: Commands and targets: every message matters.
QOS_COMMAND = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
#: High-rate sensor streams: the newest sample matters, a late one does not.
QOS_SENSOR = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


def lean_publisher(node: Node, msg_type: Any, topic: str, qos: QoSProfile) -> Any:
    """A publisher without QoS event handlers: each handler is one more entity in every wait
    set, and rclpy's wait-set build is the main cost of a 1 kHz Python node."""
    return node.create_publisher(
        msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(use_default_callbacks=False)
    )


def lean_subscription(
    node: Node,
    msg_type: Any,
    topic: str,
    cb: Callable[[Any], None],
    qos: QoSProfile,
    raw: bool = False,
) -> Any:
    """A subscription without QoS event handlers (see :func:`lean_publisher`)."""
    return node.create_subscription(
        msg_type,
        topic,
        cb,
        qos,
        raw=raw,
        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
    )


_PTYPE = {
    float: ParameterType.PARAMETER_DOUBLE,
    int: ParameterType.PARAMETER_INTEGER,
    bool: ParameterType.PARAMETER_BOOL,
    str: ParameterType.PARAMETER_STRING,
    tuple: ParameterType.PARAMETER_DOUBLE_ARRAY,
}


def _descriptor(spec: FieldSpec) -> ParameterDescriptor:
    d = ParameterDescriptor(
        name=spec.name,
        type=_PTYPE[spec.kind],
        description=f"{spec.description} [{spec.unit}]",
        read_only=spec.read_only,
    )
    finite = math.isfinite(spec.lo) and math.isfinite(spec.hi)
    if spec.kind is float and finite:
        d.floating_point_range = [FloatingPointRange(from_value=spec.lo, to_value=spec.hi)]
    if spec.kind is int and finite:
        d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    return d


def declare_params(node: Node, cls: type[T]) -> T:
    """Declare one ROS parameter per field of ``cls``; every one must come from a params file.

    Exits the process with a message naming each missing or invalid parameter (a node must
    not start on a guessed configuration).
    """
    values: dict[str, Any] = {}
    missing: list[str] = []
    overrides = node._parameter_overrides  # noqa: SLF001 (rclpy keeps the params file here)
    for spec in field_specs(cls):
        if spec.name not in overrides:
            missing.append(spec.name)
            continue
        try:
            p = node.declare_parameter(spec.name, overrides[spec.name].value, _descriptor(spec))
        except (
            rclpy.exceptions.InvalidParameterValueException,
            rclpy.exceptions.InvalidParameterTypeException,
        ) as exc:
            fatal(node, f"parameter {spec.name}: {exc}")
        v = p.value
        values[spec.name] = tuple(v) if spec.kind is tuple else v
    if missing:
        fatal(
            node,
            "missing parameter(s), give a params file (--ros-args --params-file "
            f"config/<node>.yaml): {', '.join(missing)}",
        )
    try:
        return from_flat(cls, values)
    except ConfigError as exc:
        fatal(node, f"invalid configuration: {exc}")
    raise AssertionError("unreachable")


def fatal(node: Node, text: str) -> None:
    node.get_logger().fatal(text)
    raise SystemExit(2)


def runtime_updates(
    node: Node, cls: type[T], current: Callable[[], T], apply: Callable[[T], None]
) -> None:
    """Validate run-time parameter changes as a whole candidate set; swap it in when valid."""

    def on_set(params: list[Any]) -> SetParametersResult:
        changes = {
            p.name: (tuple(p.value) if isinstance(p.value, list) else p.value) for p in params
        }
        flat = to_flat(current())
        for k, v in changes.items():
            if k not in flat:
                return SetParametersResult(successful=False, reason=f"unknown parameter {k}")
            flat[k] = v
        try:
            candidate = from_flat(cls, flat)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        apply(candidate)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def stamp_to_ns(stamp: TimeMsg) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> TimeMsg:
    return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class Diagnostics:
    """Counters and a health level for one node, published on /diagnostics at a fixed rate.

    ``count(key)`` tallies events (rejected inputs, timeouts); ``set_fault(text)`` raises the
    level to ERROR until ``clear_fault``; warnings are raised for the next report only.
    """

    def __init__(self, node: Node, hardware_id: str, period: float = 1.0) -> None:
        self._node = node
        self._hw = hardware_id
        self._pub = lean_publisher(node, DiagnosticArray, "/diagnostics", QOS_COMMAND)
        self.counts: Counter[str] = Counter()
        self.values: dict[str, str] = {}
        self._warn: list[str] = []
        self._fault = ""
        node.create_timer(period, self.publish)

    def count(self, key: str, why: str = "") -> None:
        self.counts[key] += 1
        if why:
            self._warn.append(why)
            if self.counts[key] in (1, 10, 100, 1000) or self.counts[key] % 10000 == 0:
                self._node.get_logger().warning(f"{key} (x{self.counts[key]}): {why}")

    def set_fault(self, text: str) -> None:
        if text != self._fault:
            self._node.get_logger().error(text)
        self._fault = text

    def clear_fault(self) -> None:
        self._fault = ""

    def publish(self) -> None:
        st = DiagnosticStatus(name=self._node.get_fully_qualified_name(), hardware_id=self._hw)
        if self._fault:
            st.level, st.message = DiagnosticStatus.ERROR, self._fault
        elif self._warn:
            st.level, st.message = DiagnosticStatus.WARN, self._warn[-1]
        else:
            st.level, st.message = DiagnosticStatus.OK, "ok"
        self._warn.clear()
        st.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self.counts.items())]
        st.values += [KeyValue(key=k, value=v) for k, v in sorted(self.values.items())]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(msg)


def spin_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """The Jazzy entry idiom: init, spin, shut down cleanly on Ctrl-C or external shutdown."""
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        return int(exc.code or 0)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
