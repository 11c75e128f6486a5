"""Lockstep: a graph run whose sim time advances only when every node has answered the last tick.

The mechanism (both sides live here, so that it is in one place):

* The plant publishes a tick's data (/ebooster/state, /plant/truth, ...) and then /clock, and
  waits until every peer named in its ``lockstep_peers`` parameter has answered that tick on
  ``/lockstep/ack`` (``ebooster_msgs/LockstepAck``), or has said that it has no work before a
  later sim time (``next_due``: a 100 Hz node is waited for at its own ticks only).
* A peer (:class:`LockstepPeer`) answers a tick after it has run every callback that was ready,
  i.e. after its timers due at that tick have published. Inputs from other nodes are *gated by
  stamp*: an input stamped at or after the node's current time is used from the next tick on,
  whatever the order in which DDS delivers it. With every output of a tick sent before its
  sender's answer, and the plant's next tick sent after all answers, each node sees the same
  inputs at the same sim time in every run: the bag's contents repeat exactly (the
  /diagnostics values that report wall-clock figures excepted).
* Start: the plant repeats a pre-roll tick (one tick before the start) until every peer has
  answered it, so every peer sees that time first (:meth:`LockstepPeer.pre_roll`) and its
  subscriptions are matched; then 2 s without /clock for discovery to settle; then the start
  tick. A peer answers each repetition (an answer sent before the plant's subscription
  matched is lost), and what arrives during the pre-roll is not part of the run.
* Cost: one round trip per tick (plant -> controller -> plant) plus the answers; on the
  project's 2-core machine a lockstep run takes about twice its sim time (see README).

Outside lockstep (the default, real-time runs) the gate passes inputs straight through and the
node publishes no answers.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ebooster_msgs.msg import LockstepAck
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ebooster_common.node_tools import (
    LeanSpinner,
    dispatch_waiting,
    lean_publisher,
    lean_subscription,
    ns_to_stamp,
    stamp_to_ns,
)
from ebooster_common.stamp_gate import StampGate

ACK_TOPIC = "/lockstep/ack"
#: Lean spin (node_tools.LeanSpinner): QoS event handlers are served this often [s of wall
#: time] (timers and services as soon as they are ready); each pass costs a 1 kHz node ~0.3 ms.
SLOW_PERIOD = 1.0
#: ``next_due`` of a node that has left the run: the largest stamp a message carries
#: (builtin_interfaces/Time.sec is int32: 2038-01-19; a later value wrapped to a negative
#: time, and the plant waited ``lockstep_timeout`` for every node that had left).
NEVER_NS = (2**31 - 1) * 1_000_000_000
#: Answers must all arrive: reliable, deep enough for every peer's answers of many ticks.
QOS_ACK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def declare_lockstep(node: Node) -> bool:
    """The ``lockstep`` run-mode parameter (false unless a script starts a lockstep graph)."""
    d = ParameterDescriptor(
        description="answer every sim-time tick on /lockstep/ack and gate inputs by stamp "
        "(set by scripts/start_graph.sh --lockstep) [-]",
        read_only=True,
    )
    return bool(node.declare_parameter("lockstep", False, d).value)


class LockstepPeer:
    """The node side: stamp-gated inputs, work after the queue is drained, answers."""

    def __init__(
        self,
        node: Node,
        every_tick: bool,
        answer_period: float = 0.0,
        time_fn: Callable[[], int] | None = None,
    ) -> None:
        """``every_tick``: the node works on every sample (the controller); otherwise it is
        waited for at its timers' due times, or every ``answer_period`` [s] if that is set
        (the recorder: it only has to keep up within its queue depth). ``time_fn``: the
        node's own time [ns] if not its clock (the controller runs on its samples' stamps; the
        plant sends /clock only at ticks where a clock-driven peer is due)."""
        self.node = node
        self.enabled = declare_lockstep(node)
        self.every_tick = every_tick
        self._answer_ns = round(answer_period * 1e9)
        self._time_fn = time_fn
        self._deferred = StampGate()  # the rule the offline runner applies too
        self._idle: list[Callable[[], None]] = []
        self._periodic: list[list[Any]] = []  # [period ns, next due ns, step]
        self._acked = -1
        self._announced = 0  # the next_due last sent: the plant does not wait before it
        self._first_ns: int | None = None  # the plant's pre-roll tick
        self._started = False  # past the pre-roll
        self._clock_sub: Any = None  # the time source's /clock subscription
        self._pub = lean_publisher(node, LockstepAck, ACK_TOPIC, QOS_ACK) if self.enabled else None

    def now_ns(self) -> int:
        if self._time_fn is not None:
            return self._time_fn()
        return int(self.node.get_clock().now().nanoseconds)

    def pre_roll(self) -> bool:
        """True in lockstep until the plant's start tick: while the clock is unset or still at
        the first value this node saw, the plant's pre-roll tick (which every peer answers
        before the plant starts, so no peer sees a later time first).

        Each subscription gets its own copy of a message: a message of the start tick (the
        recorder's own /clock subscription, say) may be served while the start tick's /clock
        still waits on the time source's subscription. So before answering True, that
        subscription is served; without it the recorder left out the start tick's /clock in
        1 of 24 runs."""
        if not self.enabled or self._started:
            return False
        now = self.now_ns()
        if self._first_ns is None and now:
            self._first_ns = now
        if self._first_ns is not None and now > self._first_ns:
            self._started = True
            return False
        if self._clock_sub is None:
            self._clock_sub = next(
                (s for s in self.node.subscriptions if s.topic_name == "/clock" and not s.raw),
                None,
            )
        if self._clock_sub is not None and dispatch_waiting([self._clock_sub]):
            return self.pre_roll()
        return True

    def gate(self, stamp_ns: int, key: str, fn: Callable[[], None]) -> None:
        """Run ``fn`` now, or in lockstep once the node's time is past ``stamp_ns`` (a zero stamp
        counts as the current time). Same-stamp inputs run in ``key`` order."""
        if not self.enabled:
            fn()
            return
        self._deferred.put(stamp_ns or self.now_ns(), key, fn)

    def flush(self, now_ns: int) -> None:
        """Apply the gated inputs stamped before ``now_ns`` (call first in a periodic step)."""
        for fn in self._deferred.due(now_ns):
            fn()

    def on_idle(self, fn: Callable[[], None]) -> None:
        """In lockstep, ``fn`` runs each time the node has drained its ready callbacks."""
        self._idle.append(fn)

    def create_timer(self, period: float, fn: Callable[[], None]) -> None:
        """A periodic step on sim time. Outside lockstep an ordinary rclpy timer; in lockstep
        the peer runs it itself, at sim times that are whole multiples of ``period``, after
        every input that arrived before the tick has been taken (an rclpy timer may be served
        before a subscription that is ready at the same time, which would make runs differ)."""
        if not self.enabled:
            self.node.create_timer(period, fn)
            return
        self._periodic.append([round(period * 1e9), 0, fn])

    def _run_periodic(self, now: int) -> None:
        for entry in self._periodic:
            period, due, fn = entry
            if due == 0:
                due = -(-now // period) * period  # the first multiple of the period >= now
            if now >= due:
                fn()
                due = (now // period + 1) * period
            entry[1] = due

    def _next_due_ns(self, now: int) -> int:
        if self.every_tick:
            return 0
        dues = [int(e[1]) for e in self._periodic]
        if self._answer_ns:
            # The next whole multiple of the answer period, not ``now`` + period: the sim time
            # at which a node happens to answer depends on when DDS woke it, and the plant
            # sends /clock at the ticks where a peer is due, so a due taken from ``now`` made
            # the /clock messages (and what the clock-driven nodes see) differ between runs.
            dues.append((now // self._answer_ns + 1) * self._answer_ns)
        return min(dues) if dues else 0

    def _answer(self) -> None:
        pre_roll = self.pre_roll()  # the first time seen is the pre-roll tick (see there)
        now = self.now_ns()
        if now:
            self._run_periodic(now)
        for fn in self._idle:
            fn()
        now = self.now_ns()  # the idle work may have moved it (the controller's sample time)
        # Answer when the plant waits for this node: every tick, or from the announced due on;
        # in the pre-roll, at each repetition of its tick (an answer sent before the plant's
        # subscription matched this node's publisher is lost, and the plant repeats the tick
        # only while it waits for an answer).
        fresh = now > self._acked and now >= self._announced
        again = pre_roll and now != 0 and now == self._acked
        if (fresh or again) and self._pub is not None:
            m = LockstepAck()
            m.header.stamp = ns_to_stamp(now)
            m.node = self.node.get_name()
            due = self._next_due_ns(now)
            m.next_due = ns_to_stamp(due)
            self._pub.publish(m)
            self._acked = now
            self._announced = due

    def leave(self) -> None:
        """Tell the plant not to wait for this node any more (it has no further work); nothing
        to tell once the node has been shut down (the graph is stopping)."""
        if self._pub is not None and self.node.context.ok():
            m = LockstepAck()
            now = self.now_ns()
            m.header.stamp = ns_to_stamp(now)
            m.node = self.node.get_name()
            m.next_due = ns_to_stamp(NEVER_NS)
            self._pub.publish(m)
            # A node that leaves exits next: without waiting for the plant to acknowledge the
            # answer (reliable), it could go down with the process and the plant would wait
            # ``lockstep_timeout`` for a peer that is gone.
            self._pub.wait_for_all_acked(Duration(seconds=2.0))

    def spin(
        self,
        executor: SingleThreadedExecutor,
        until: Callable[[], bool] = lambda: False,
        batch: float = 0.0,
    ) -> None:
        """Spin the node (until ``until()``) with :class:`~ebooster_common.node_tools.
        LeanSpinner` (one reused wait set, messages taken and timers called directly, rclpy's
        executor only for services and QoS events); in lockstep, answer after each drained
        burst.

        ``batch`` [s]: after a drained burst, sleep this long so that the next wake-up takes
        many messages at once; for a node whose latency does not matter, e.g. the recorder."""
        LeanSpinner(self.node, executor, SLOW_PERIOD).spin(
            until, self._answer if self.enabled else None, batch
        )


class LockstepBarrier:
    """The plant side: which peers have answered which sim time."""

    def __init__(self, node: Node, peers: list[str]) -> None:
        self.peers = list(peers)
        self.acked: dict[str, int] = {p: -1 for p in self.peers}
        self.due: dict[str, int] = {p: 0 for p in self.peers}
        self.every_tick: dict[str, bool] = {p: False for p in self.peers}
        self.unknown: set[str] = set()
        lean_subscription(node, LockstepAck, ACK_TOPIC, self._on_ack, QOS_ACK)

    def _on_ack(self, msg: Any) -> None:
        name = msg.node
        if name not in self.acked:
            self.unknown.add(name)
            return
        stamp = stamp_to_ns(msg.header.stamp)
        due = stamp_to_ns(msg.next_due)
        self.acked[name] = max(self.acked[name], stamp)
        self.due[name] = due if due > stamp else stamp + 1
        self.every_tick[name] = due == 0

    def waiting_for(self, t_ns: int) -> list[str]:
        """The peers that have not answered sim time ``t_ns`` and have work due by then."""
        return [p for p in self.peers if self.acked[p] < t_ns and self.due[p] <= t_ns]

    def clock_needed(self, t_ns: int) -> bool:
        """Whether a peer that runs on /clock (not on every sample) is due by ``t_ns``."""
        return any(
            self.due[p] <= t_ns and not self.every_tick[p] and self.acked[p] < t_ns
            for p in self.peers
        )

    def drop(self, name: str) -> None:
        """Stop waiting for a peer that stopped answering (the run goes on, reported)."""
        if name in self.peers:
            self.peers.remove(name)
