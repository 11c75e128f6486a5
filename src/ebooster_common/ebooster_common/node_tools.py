"""ROS-side helpers shared by the ebooster nodes: parameters, QoS, diagnostics, time, entry."""

from __future__ import annotations

import gc
import inspect
import math
import signal
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Collection, Iterable, Iterator, Sequence
from typing import Any, TypeVar, cast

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
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.executors import (
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.subscription import Subscription

from ebooster_common import paramspec, realtime
from ebooster_common.paramspec import (
    REQUIRED,
    ConfigError,
    FieldSpec,
    field_specs,
    from_flat,
    to_flat,
)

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
    cb: Callable[..., None],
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
    (float, float): ParameterType.PARAMETER_DOUBLE,
    (int, int): ParameterType.PARAMETER_INTEGER,
    (bool, bool): ParameterType.PARAMETER_BOOL,
    (str, str): ParameterType.PARAMETER_STRING,
    (tuple, float): ParameterType.PARAMETER_DOUBLE_ARRAY,
    (tuple, str): ParameterType.PARAMETER_STRING_ARRAY,
}


def descriptor(spec: FieldSpec) -> ParameterDescriptor:
    """The ROS descriptor of a parameter: type, description with the unit, read-only flag, and
    for a double or an integer with both bounds finite its range, of the parameter's own type
    (``ros2 param describe`` shows them; rclpy enforces them on a set).

    A range's bounds must be Python floats for a FloatingPointRange and ints for an
    IntegerRange: the generated C conversion of a message reads a float64 field with
    ``PyFloat_AS_DOUBLE``, unchecked, so an int there is sent as the bits of the int object's
    size field (``to_value`` 10 goes out as 5e-324), and with ``ROS_PYTHON_CHECK_FIELDS=1``
    the message's constructor raises."""
    d = ParameterDescriptor(
        name=spec.name,
        type=_PTYPE[spec.kind, spec.item],
        description=f"{spec.description} [{spec.unit}]",
        read_only=spec.read_only,
    )
    if not (math.isfinite(spec.lo) and math.isfinite(spec.hi)):
        return d
    if spec.kind is float:
        d.floating_point_range = [
            FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi), step=0.0)
        ]
    elif spec.kind is int:
        d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    return d


def declare_params(node: Node, cls: type[T]) -> T:
    """Declare one ROS parameter per field of ``cls`` (:func:`descriptor`); every one without
    a default must come from a params file or the command line.

    Exits the process with a message naming each missing or invalid parameter (a node must
    not start on a guessed configuration), and at the first call, each unknown one if the
    node's parameters are registered (paramspec.NodeParams).
    """
    _reject_unregistered(node)
    values: dict[str, Any] = {}
    missing: list[str] = []
    overrides = node._parameter_overrides  # noqa: SLF001 (rclpy keeps the params file here)
    for spec in field_specs(cls):
        if spec.name in overrides:
            value = overrides[spec.name].value
            if spec.kind is float and type(value) is int:
                # ``-p x:=512`` / ``x: 0`` for a double: the same number (rclpy declares the
                # override, not the value given)
                value = float(value)
                overrides[spec.name] = Parameter(spec.name, value=value)
        elif spec.default is not REQUIRED:
            value = list(spec.default) if spec.kind is tuple else spec.default
        else:
            missing.append(spec.name)
            continue
        try:
            p = node.declare_parameter(spec.name, value, descriptor(spec))
        except (
            rclpy.exceptions.InvalidParameterValueException,
            rclpy.exceptions.InvalidParameterTypeException,
        ) as exc:
            fatal(node, f"parameter {spec.name}: {exc}")
        v = p.value
        values[spec.name] = tuple(v) if spec.kind is tuple else v
    _report_refusals(node)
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


def _reject_unregistered(node: Node) -> None:
    """At a node's first parameter set: exit naming each override its registered parameters do
    not know, before a misspelt key shows up as a missing one."""
    if getattr(node, "_eb_known_checked", False):
        return
    node._eb_known_checked = True  # type: ignore[attr-defined]
    try:
        known = paramspec.node_params(node.get_name()).names()
    except ConfigError:
        return  # not registered (a renamed node): spin_node checks what it declared
    reject_unknown(node, known)


def _override_source(node_name: str, key: str, argv: Sequence[str]) -> str:
    """Where ``key`` came from in ``argv``'s ROS arguments: "the command line" (``-p``, which
    takes precedence), the last params file giving it, or "the parameter overrides"."""
    source = "the parameter overrides"
    tokens = list(argv)
    for flag, value in zip(tokens, tokens[1:]):
        if flag in ("-p", "--param"):
            target, _, name = value.partition(":=")[0].rpartition(":")
            if name == key and target.lstrip("/") in ("", node_name, "**", "*"):
                return "the command line"
        elif flag == "--params-file":
            try:
                if key in paramspec.read_params_file(value, node_name):
                    source = value
            except (ConfigError, OSError, ValueError):
                continue
    return source


def reject_unknown(node: Node, known: Collection[str], argv: Sequence[str] | None = None) -> None:
    """Exit (:func:`fatal`) naming each parameter override of ``node`` not in ``known``, the
    params file or the command line it came from, and the nearest known name."""
    overrides = node._parameter_overrides  # noqa: SLF001 (rclpy keeps the params file here)
    argv = sys.argv if argv is None else argv
    by_source: dict[str, list[str]] = {}
    for key in overrides:
        if key not in known:
            by_source.setdefault(_override_source(node.get_name(), key, argv), []).append(key)
    errors = []
    for source, keys in by_source.items():
        try:
            paramspec.check_known(keys, known, source)
        except ConfigError as exc:
            errors.append(str(exc))
    if errors:
        fatal(node, "; ".join(errors))


def _descriptor_refusal(node: Node, p: Any) -> str:
    """Why rclpy's own checks (declared, read-only, type, range) will refuse ``p``, or ''."""
    if not node.has_parameter(p.name):
        return f"unknown parameter {p.name}"
    d = node.describe_parameter(p.name)
    if d.read_only:
        return f"{p.name} is read-only (a change at run time would be unsafe)"
    v = p.value
    if d.type and p.type_ != d.type:
        return f"{p.name}: wrong type {p.type_.name}"
    for r in d.floating_point_range:
        if isinstance(v, float) and not (math.isfinite(v) and r.from_value <= v <= r.to_value):
            return f"{p.name} = {v} outside [{r.from_value}, {r.to_value}]"
    for r in d.integer_range:
        if isinstance(v, int) and not r.from_value <= v <= r.to_value:
            return f"{p.name} = {v} outside [{r.from_value}, {r.to_value}]"
    return ""


def _report_refusals(node: Node) -> None:
    """Count every run-time parameter change that rclpy will refuse (read-only, type, range)
    on the node's /diagnostics; registered once per node, before the change is checked."""
    if getattr(node, "_eb_refusals_reported", False):
        return
    node._eb_refusals_reported = True  # type: ignore[attr-defined]

    def pre_set(params: list[Any]) -> list[Any]:
        for p in params:
            why = _descriptor_refusal(node, p)
            if why:
                _report_rejected_parameter(node, why)
        return params

    node.add_pre_set_parameters_callback(pre_set)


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
            if k in flat:  # others (use_sim_time, lockstep...) are not this set's to check
                flat[k] = v
        try:
            candidate = from_flat(cls, flat)
        except ConfigError as exc:
            _report_rejected_parameter(node, str(exc))
            return SetParametersResult(successful=False, reason=str(exc))
        apply(candidate)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def _report_rejected_parameter(node: Node, why: str) -> None:
    """Count a refused run-time parameter change on the node's /diagnostics (the node's
    ``diag``, which nodes create after registering their update callback)."""
    diag = getattr(node, "diag", None)
    if isinstance(diag, Diagnostics):
        diag.count("rejected_parameters", f"parameter change refused: {why}")
    else:
        node.get_logger().warning(f"parameter change refused: {why}")


def stamp_to_ns(stamp: TimeMsg) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> TimeMsg:
    return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


#: This process's garbage-collector pauses, reported by every Diagnostics (set in ``main``).
GC_PAUSES: realtime.GcPauses | None = None


class Diagnostics:
    """Counters and a health level for one node, published on /diagnostics at a fixed rate.

    ``count(key)`` tallies events (rejected inputs, timeouts); ``set_fault(text)`` raises the
    level to ERROR until ``clear_fault``; warnings are raised for the next report only.
    ``refresh()``, when given, fills ``values`` just before each report (a figure that changes
    every step is formatted once a report, not once a step).
    """

    def __init__(
        self,
        node: Node,
        hardware_id: str,
        period: float = 1.0,
        refresh: Callable[[], None] | None = None,
    ) -> None:
        self._node = node
        self._refresh = refresh
        self._hw = hardware_id
        self._pub = lean_publisher(node, DiagnosticArray, "/diagnostics", QOS_COMMAND)
        self.counts: Counter[str] = Counter()
        self.values: dict[str, str] = {}
        self._warn: list[str] = []
        self._fault = ""
        node.create_timer(period, self.publish)

    def count(self, key: str, why: str = "") -> None:
        """Tally ``key``; ``why`` (naming the input and the reason) becomes the next report's
        WARN message and stays on /diagnostics as the value ``<key>.last``."""
        self.counts[key] += 1
        if why:
            self._warn.append(why)
            self.values[f"{key}.last"] = why
            if self.counts[key] in (1, 10, 100, 1000) or self.counts[key] % 10000 == 0:
                self._node.get_logger().warning(f"{key} (x{self.counts[key]}): {why}")

    def set_fault(self, text: str) -> None:
        if text != self._fault:
            self._node.get_logger().error(text)
        self._fault = text

    def clear_fault(self) -> None:
        self._fault = ""

    def publish(self) -> None:
        if self._refresh is not None:
            self._refresh()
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
        if GC_PAUSES is not None:
            st.values += [
                KeyValue(key="gc_worst_ms", value=f"{GC_PAUSES.worst * 1e3:.2f}"),
                KeyValue(key="gc_over_1ms", value=str(GC_PAUSES.over)),
            ]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(msg)


class TopicTypeGuard:
    """Finds publishers of the wrong message type on the topics a node subscribes to.

    DDS does not match a writer and a reader of different types, so such a message never
    reaches the callback (it cannot crash the node) and would go unnoticed: every ``period``
    the guard looks the topics up in the ROS graph and reports each foreign publisher on
    /diagnostics (``wrong_type_publishers``, naming the topic, the type and the publisher).
    """

    def __init__(
        self, node: Node, diag: Diagnostics, topics: dict[str, str], period: float = 1.0
    ) -> None:
        self._node = node
        self._diag = diag
        self._topics = topics  # topic -> expected type, e.g. "ebooster_msgs/msg/BoosterState"
        self._seen: set[tuple[str, str]] = set()
        node.create_timer(period, self.check)

    def check(self) -> list[str]:
        """Report new foreign publishers; returns a description of each one found now."""
        found: list[str] = []
        for topic, expected in self._topics.items():
            for info in self._node.get_publishers_info_by_topic(topic):
                if info.topic_type == expected:
                    continue
                who = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                if "UNKNOWN" in info.node_name:  # discovery has not named the node yet
                    who = "(a node not yet discovered)"
                text = f"{topic}: publisher {who} sends {info.topic_type}, expected {expected}"
                found.append(text)
                key = (topic, info.topic_type)
                if key not in self._seen:
                    self._seen.add(key)
                    self._diag.count("wrong_type_publishers", text)
        self._diag.values["wrong_type_publishers.now"] = str(len(found))
        return found


class OfferedCounter:
    """How many messages the publishers offered, from the DDS publication sequence numbers in
    a subscription's message info (so the samples a keep-last queue dropped count too: a node
    that is flooded sees only what it can take)."""

    def __init__(self) -> None:
        self._last: dict[str, int] = {}
        self.offered = 0

    def observe(self, key: str, info: dict[str, int] | None) -> None:
        """One received message of the publisher ``key``; ``info`` as rclpy passes it."""
        seq = int(info.get("publication_sequence_number", 0)) if info else 0
        last = self._last.get(key)
        self._last[key] = seq
        self.offered += seq - last if last is not None and seq > last else 1

    def take(self) -> int:
        """The count since the last call."""
        n, self.offered = self.offered, 0
        return n


def guard_subscriptions(node: Node, diag: Diagnostics) -> TopicTypeGuard:
    """A :class:`TopicTypeGuard` over every topic ``node`` has subscribed to so far."""
    topics: dict[str, str] = {}
    for sub in node.subscriptions:
        t = cast(type, sub.msg_type)
        pkg = t.__module__.split(".")[0]
        topics[node.resolve_topic_name(sub.topic_name)] = f"{pkg}/msg/{t.__name__}"
    return TopicTypeGuard(node, diag, topics)


def wait_for_acks(
    node: Node, publishers: Iterable[Any] | None = None, timeout_s: float = 2.0
) -> list[str]:
    """Wait (at most ``timeout_s`` in all) until every reliable subscriber has acknowledged
    what ``publishers`` (default: all the node's) sent; returns the topics still
    unacknowledged then.

    rmw_fastrtps sends asynchronously: a process that publishes and exits at once (a command
    player at the end of its profile, the plant after its last report) can take the samples
    still in its send queue down with it. A subscriber that vanished cannot ack, hence the
    bound. Nothing to wait for once the context is shut down (Ctrl-C: the graph is stopping).
    Best-effort publishers return at once."""
    if not node.context.ok():
        return []
    pending: list[str] = []
    deadline = time.monotonic() + timeout_s
    for pub in list(node.publishers if publishers is None else publishers):
        left = max(0.0, deadline - time.monotonic())
        if not pub.wait_for_all_acked(Duration(nanoseconds=round(left * 1e9))):
            pending.append(pub.topic_name)
    return pending


def unsubscribed(node: Node, publishers: Iterable[str], recorders: Iterable[str]) -> list[str]:
    """``recorder -> /topic`` for every topic one of the ``publishers`` (node names) publishes
    that a recorder has not subscribed to yet, from this node's view of the ROS graph
    (/rosout and /parameter_events aside). Used before a run's clock starts: by
    ``ebooster_tools.wait_nodes`` for the other nodes' topics and by the plant for its own."""
    names, recs = set(publishers), list(recorders)
    out = []
    for topic, _ in node.get_topic_names_and_types():
        if topic == "/parameter_events" or topic.startswith("/rosout"):
            continue
        pubs = node.get_publishers_info_by_topic(topic)
        if not any(p.node_name in names and p.node_name not in recs for p in pubs):
            continue
        subs = {s.node_name for s in node.get_subscriptions_info_by_topic(topic)}
        out += [f"{r} -> {topic}" for r in recs if r not in subs]
    return out


def take_waiting(sub: Any) -> Iterator[tuple[Any, Any]]:
    """Every (message, info) already waiting on a subscription, taken without a wait set (a
    wait set's build is the main cost of a busy Python node)."""
    while True:
        with sub.handle:
            got = sub.handle.take_message(sub.msg_type, sub.raw)
        if got is None:
            return
        yield got


def dispatch_waiting(subs: Iterable[Subscription], per_sub: int = 0) -> int:
    """Take every message waiting on ``subs`` (at most ``per_sub`` from each, if given) and run
    its callback, subscription by subscription in the order given (a node's creation order, as
    rclpy's executor serves them). Returns the number of messages."""
    n = 0
    for sub in subs:
        message_only = sub._callback_type is Subscription.CallbackType.MessageOnly  # noqa: SLF001
        for k, (msg, info) in enumerate(take_waiting(sub), 1):
            if message_only:
                sub.callback(msg)
            else:
                sub.callback(msg, info)
            n += 1
            if k == per_sub:
                break
    return n


def serve_executor(executor: SingleThreadedExecutor) -> int:
    """Run every callback the executor has ready now (timers, services, subscriptions), without
    waiting. Returns the number run."""
    n = 0
    while True:
        try:
            handler, _, _ = executor.wait_for_ready_callbacks(timeout_sec=0.0)
        except TimeoutException:
            return n
        handler()
        exc = handler.exception()
        if exc is not None:
            raise exc
        n += 1


#: LeanSpinner: messages taken from one subscription before the others, the timers and the
#: services get their turn (a flood on one topic must not starve them; what is left is taken
#: in the same burst).
PER_WAKE = 20
#: LeanSpinner: a wait that does not block (the plant's look at each 1 kHz tick, the waits
#: within a burst) looks at the services at most this often [s of wall time]; a blocking wait
#: always does. A node's seven services (parameters, type description) in every wait cost a
#: plant-shaped node's idle poll 4-7 us of CPU (best 24 -> 29-31 us; every 10 ms: 24 us as
#: without them; benchmarks/bench_services_poll.py); a request waits <= 10 ms more.
SERVICE_PERIOD = 0.01


class LeanSpinner:
    """A node served from one reused rcl wait set: messages taken and timers called, their
    callbacks run directly; rclpy's executor only when a service is ready, and at least every
    ``slow_period`` [s] of wall time for what is not in the wait set (QoS event handlers). An
    executor pass for the 1 Hz diagnostics timers took 1-1.8 ms of the controller's 1 kHz
    thread once a second; calling the two timers directly takes ~0.25 ms.

    rclpy's executor builds a new wait set from every entity of the node at each wake-up and
    runs each callback as a task: ~0.1-0.4 ms of Python per wake-up on this machine, the
    largest cost of a 1 kHz node pair. Here a wake-up costs the wait and the takes. Order as
    the executor's between subscriptions: the ready ones in creation order (up to
    :data:`PER_WAKE` messages each, then the ready timers and services, and again); what
    arrives meanwhile is taken in the same burst, before ``after_burst``."""

    def __init__(self, node: Node, executor: SingleThreadedExecutor, slow_period: float) -> None:
        self._node = node
        self._executor = executor
        self._slow_ns = round(slow_period * 1e9)
        self._entities: tuple[list[Any], list[Any], list[Any]] = ([], [], [])
        self._ws: Any = None
        self._others = False  # a service was ready in a wait since the last serve
        self._timers: list[Any] = []  # the timers ready in the last wait, not yet called
        self._next_slow = 0  # monotonic [ns]: the executor's next pass for QoS events
        self._next_services = 0  # monotonic [ns]: the next non-blocking wait with services

    def _wait_set(self) -> Any:
        n = self._node
        entities = (list(n.subscriptions), list(n.timers), list(n.services))
        if self._ws is None or entities != self._entities:  # the recorder adds topics
            self._entities = entities
            subs, timers, services = entities
            self._ws = _rclpy.WaitSet(
                len(subs), 0, len(timers), 0, len(services), 0, n.context.handle
            )
        return self._ws

    def wait(self, timeout_ns: int) -> list[Subscription]:
        """The subscriptions with messages, in creation order, after waiting up to
        ``timeout_ns`` (0: just look) for a message, a timer or a service request (a look
        includes the services once every :data:`SERVICE_PERIOD`)."""
        ws = self._wait_set()
        subs, timers, services = self._entities
        ws.clear_entities()
        for sub in subs:
            ws.add_subscription(sub.handle)
        for tmr in timers:
            ws.add_timer(tmr.handle)
        with_services = timeout_ns != 0
        if not with_services and services:
            now = time.monotonic_ns()
            with_services = now >= self._next_services
            if with_services:
                self._next_services = now + round(SERVICE_PERIOD * 1e9)
        if with_services:
            for srv in services:
                ws.add_service(srv.handle)
        ws.wait(timeout_ns)
        if with_services and ws.get_ready_entities("service"):
            self._others = True
        due = ws.get_ready_entities("timer")
        if due:
            self._timers = [t for t in timers if t.handle.pointer in due]
        ready = ws.get_ready_entities("subscription")
        if not ready:
            return []
        return [s for s in subs if s.handle.pointer in ready]

    def _serve_others(self) -> int:
        """Call the timers found ready (a coroutine callback through the executor) and, when
        a service was ready, run the executor. Returns the number of callbacks run."""
        n = 0
        timers, self._timers = self._timers, []
        for tmr in timers:
            if inspect.iscoroutinefunction(tmr.callback):
                self._others = True
                continue
            try:
                with tmr.handle:
                    if not tmr.handle.is_timer_ready():
                        continue  # cancelled, or called by the executor meanwhile
                    tmr.handle.call_timer()
            except InvalidHandle:
                continue  # destroyed since the wait
            tmr.callback()
            n += 1
        if self._others:
            self._others = False
            n += serve_executor(self._executor)
        return n

    def _serve_slow(self) -> int:
        """The executor's pass every ``slow_period``, for what is not in the wait set."""
        now = time.monotonic_ns()
        if now < self._next_slow:
            return 0
        self._next_slow = now + self._slow_ns
        return serve_executor(self._executor)

    def poll(self, timeout_ns: int = 0) -> int:
        """Wait up to ``timeout_ns`` (0: just look), run the callbacks of every message waiting
        and of the timers and services ready, and the executor every ``slow_period``. Returns
        the number run."""
        n = dispatch_waiting(self.wait(timeout_ns), PER_WAKE)
        return n + self._serve_others() + self._serve_slow()

    def spin(
        self,
        until: Callable[[], bool] = lambda: False,
        after_burst: Callable[[], None] | None = None,
        batch: float = 0.0,
    ) -> None:
        """Serve the node until ``until()`` or shutdown. ``after_burst`` runs when a burst of
        messages (or executor callbacks) has been drained; ``batch`` [s]: sleep this long after
        a burst (see :meth:`LockstepPeer.spin`)."""
        context = self._node.context
        while context.ok() and not until():
            try:
                ready = self.wait(self._slow_ns)
                n = 0
                while True:
                    n += dispatch_waiting(ready, PER_WAKE)  # first: the executor takes them too
                    # Within the burst: a flood must not starve the timers and services.
                    n += self._serve_others()
                    if not ready:
                        break
                    ready = self.wait(0)
                n += self._serve_slow()
            except (ShutdownException, _rclpy.RCLError):
                if context.ok():
                    raise
                return  # shut down (Ctrl-C, SIGTERM) while waiting
            if n:
                if after_burst is not None:
                    after_burst()
                if batch > 0.0:
                    time.sleep(batch)


def _real_time_loop(node: Node) -> None:
    """The thread about to spin ``node`` under SCHED_FIFO when ``EBOOSTER_RT_PRIORITY`` asks
    for it, and no other thread of the process (ebooster_common.realtime): called once the
    node, its endpoints and the middleware's threads exist."""
    try:
        prio = realtime.requested_priority()
        cpu = realtime.requested_cpu()
    except ValueError as exc:
        fatal(node, str(exc))
    why = realtime.pin_this_thread(cpu)
    if why:
        node.get_logger().warning(f"{why}; the loop runs on any CPU")
    elif cpu is not None:
        node.get_logger().info(f"loop thread on CPU {cpu}")
    why = realtime.promote_this_thread(prio)
    if why:
        node.get_logger().warning(f"{why}; the loop runs at normal priority")
    elif prio:
        domain = node.context.get_domain_id()
        receivers = realtime.promote_receivers(max(1, prio - 1), domain)
        node.get_logger().info(
            f"loop thread at SCHED_FIFO {prio}, the user-data receptions "
            f"({', '.join(receivers) or 'none found'}) at {max(1, prio - 1)}, the middleware's "
            f"other threads at {max(1, prio - 2)}"
        )


#: What an rclpy call raises when the context is shut down under it: rclpy's signal handler
#: shuts the context down from its own thread, so a SIGINT/SIGTERM may end a publish, a wait
#: or an executor pass in the main thread with one of these.
SHUTDOWN_ERRORS = (_rclpy.RCLError, InvalidHandle, ShutdownException, ExternalShutdownException)


def _sigint_as_shutdown() -> None:
    """SIGINT stops a node as SIGTERM does: rclpy's handler (installed by ``rclpy.init`` over
    this one, which it then calls) shuts the context down and the node's loop, which checks
    the context, returns. Python's own KeyboardInterrupt is not raised: it lands at whatever
    bytecode runs, and inside a C callback it cannot be caught (numba loading its kernels
    through llvmlite's object-cache callback: ``Exception ignored``, then SIGSEGV)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, lambda *_: None)


def _ignore_stop_signals() -> None:
    """From here on the process is leaving: a second SIGINT/SIGTERM (a user's second Ctrl-C,
    stop_node.sh's SIGTERM after SIGINT) must not cut the exit path (last acknowledgements, a
    recorder closing its bag, the controller storing its PV model) with a traceback."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _leave(node: Node) -> None:
    """The exit path: wait for the last acknowledgements, destroy the node. Errors of a context
    that a signal shut down meanwhile are the stop itself, not a failure."""
    try:
        # a node that ends by itself (the plant at the scenario's end) exits next: its last
        # reliable messages (the final /diagnostics) must reach the recorder first
        late = wait_for_acks(node)
        if late:
            print(
                f"[{node.get_name()}] not acknowledged at exit: {', '.join(late)}", file=sys.stderr
            )
        node.destroy_node()
    except SHUTDOWN_ERRORS:
        if node.context.ok():
            raise


def spin_node(
    factory: Callable[[], Node],
    args: list[str] | None = None,
    run: Callable[[Any, SingleThreadedExecutor], None] | None = None,
) -> int:
    """The Jazzy entry idiom: init, spin, shut down cleanly on Ctrl-C or external shutdown.

    ``run(node, executor)`` replaces the default spin (the plant's own loop); by default a node
    with a ``lockstep`` peer spins through it (ebooster_common.lockstep). SIGINT and SIGTERM,
    from here on, end it with exit code 0 and no traceback."""
    _sigint_as_shutdown()
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    try:
        # Built first: an executor built on a context that a signal has just shut down fails
        # half-way, and rclpy's Executor.__del__ then prints an AttributeError traceback.
        executor = SingleThreadedExecutor()
        node = factory()
        # Every override must be a parameter the node declared (its sets and its own).
        reject_unknown(node, node._parameters, args)  # noqa: SLF001
        # The compiled kernels' machine code, loaded now and not at their first call in the
        # loop (ebooster_common.arrays.load_compiled: ~0.5 s for the first, then ms each);
        # a node without kernels (the recorder) does not import numba for it.
        t0 = time.monotonic()
        arrays = sys.modules.get("ebooster_common.arrays")
        loaded = arrays.load_compiled() if arrays is not None else 0
        if loaded:
            node.get_logger().info(
                f"loaded {loaded} compiled kernels in {time.monotonic() - t0:.2f} s"
            )
        # Everything built so far (modules, numba kernels, the node) lives as long as the
        # process: frozen, the garbage collector no longer scans it. Unfrozen, a full
        # collection in the plant took up to 35 ms, a stall in a 1 kHz loop.
        gc.collect()
        gc.freeze()
        global GC_PAUSES  # noqa: PLW0603 - one per process, as the collector is
        GC_PAUSES = realtime.GcPauses().install()
        executor.add_node(node)
        _real_time_loop(node)
        peer = getattr(node, "lockstep", None)
        if run is not None:
            run(node, executor)
        elif peer is not None:
            peer.spin(executor)
        else:
            executor.spin()
    except KeyboardInterrupt:
        pass  # a node's own signal handler may raise it (the recorder's for SIGTERM)
    except SHUTDOWN_ERRORS:
        if rclpy.ok():
            raise  # not a stop: the context is still up
    except SystemExit as exc:
        return int(exc.code or 0)
    finally:
        _ignore_stop_signals()
        if node is not None:
            _leave(node)
        rclpy.try_shutdown()  # puts back the handlers rclpy found at init
        _ignore_stop_signals()
    return 0
