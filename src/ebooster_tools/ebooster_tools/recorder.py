"""Recorder node: writes every topic of the graph (or a chosen list) to a rosbag2 MCAP bag.

Raw CDR as received (``raw=True`` subscriptions, no deserialise/serialise round trip), ros2msg
definitions with their dependencies embedded, written by :class:`ebooster_tools.bag.BagWriter`
(``mcap.writer.Writer``): chunk compression
(``zstd`` default, ``lz4``, or ``none``), optional split by size or duration, each finished
chunk (1 MiB or 1 s, whichever first) handed to the OS at once, metadata.yaml at start, at each
split and on close. Topics are discovered every 0.5 s, so the recorder can be started before or
after the nodes; each subscription matches the reliability of the topic's publishers (a
reliable subscriber would not hear a best-effort publisher). log_time is the receive time on
the node's clock (sim time in the graph; what arrives before the first /clock is written at
its value: :class:`ebooster_tools.bag.GraphClockWriter`), non-decreasing in each file.
SIGINT/SIGTERM close the bag cleanly; after a SIGKILL the bag is readable by this project's
reader up to its last chunk and ``python -m ebooster_tools.bagtool recover BAG`` makes it
whole for any reader. The parameters (:class:`RecorderOptions`) are read at start and
read-only: ``ros2 param set`` is refused with the reason.

    ros2 run ebooster_tools recorder --ros-args -p output:=bags/run1 [-p topics:="['/a','/b']"]
        [-p compression:=lz4] [-p split_size_mb:=512] [-p split_duration_s:=600.0]
"""

from __future__ import annotations

import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ebooster_common.lockstep import LockstepPeer
from ebooster_common.node_tools import declare_params, lean_subscription, spin_node, take_waiting
from ebooster_common.paramspec import ConfigError, param
from ebooster_tools.bag import BagWriter, GraphClockWriter, qos_dict
from ebooster_tools.typestore import ensure_type, msgdef, project_typestore


@dataclass(frozen=True)
class RecorderOptions:
    """The recorder's parameters: all read-only (a bag's layout is chosen once, at start)."""

    output: str = param("-", "bag directory to create (required; must not exist)", default="")
    topics: tuple[str, ...] = param("-", "topics to record (['']: every topic)", default=("",))
    compression: str = param("-", "chunk compression: zstd, lz4 or none", default="zstd")
    split_size_mb: float = param(
        "MB", "start a new file at this size (0: never)", 0, 1e6, default=0.0
    )
    split_duration_s: float = param(
        "s", "start a new file after this much time (0: never)", 0, 1e6, default=0.0
    )
    chunk_size_kb: int = param("KiB", "close a chunk at this size", 1, 65536, default=1024)
    chunk_interval_s: float = param(
        "s", "close a chunk after this much wall time", 0.01, 60.0, default=1.0
    )
    queue_depth: int = param(
        "-",
        "messages each subscription holds until the recorder takes them: how long it may fall "
        "behind (5 s of a 1 kHz topic) before it loses any",
        10,
        100000,
        default=5000,
    )

    def validate(self) -> None:
        if not self.output:
            raise ConfigError("parameter 'output' (bag directory) is required")
        if self.compression not in ("zstd", "lz4", "none", ""):
            raise ConfigError(f"compression {self.compression!r}: zstd, lz4 or none")


class Recorder(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        # In a lockstep run the plant waits until the recorder has drained each tick's data.
        # (answers every 0.1 s of sim time: far within its queues' depth)
        self.lockstep = LockstepPeer(self, every_tick=False, answer_period=0.1)
        opts = self.opts = declare_params(self, RecorderOptions)
        self.only = [t for t in opts.topics if t]
        self.path = Path(opts.output)
        if self.path.exists():
            self.get_logger().fatal(f"{self.path} exists; choose a new bag directory")
            raise SystemExit(2)
        comp = "" if opts.compression == "none" else opts.compression
        split_mb, split_s = opts.split_size_mb, opts.split_duration_s
        chunk_kb, chunk_s = opts.chunk_size_kb, opts.chunk_interval_s
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.store = project_typestore()
        self.writer = BagWriter(
            self.path,
            compression=comp,
            chunk_size=chunk_kb * 1024,
            chunk_interval=round(chunk_s * 1e9),
            split_size=round(split_mb * 1e6),
            split_duration=round(split_s * 1e9),
            custom_data={"recorder": "ebooster_tools"},
        )
        self.out = GraphClockWriter(self.writer, time.time_ns)
        self.conns: dict[str, int | None] = {}
        self.subs: list[tuple[int, Any]] = []  # (topic id in the bag, subscription)
        self.count = 0
        self.create_timer(0.5, self._discover, clock=rclpy.clock.Clock())
        # a chunk also closes after chunk_interval_s of wall time without new messages
        self.create_timer(chunk_s, self.writer.flush, clock=rclpy.clock.Clock())
        self._discover()
        self.get_logger().info(
            f"recording to {self.path} (compression {comp or 'none'}, split "
            f"{split_mb:g} MB / {split_s:g} s)"
        )

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.conns or (self.only and topic not in self.only):
                continue
            if topic.startswith("/rosout") or topic == "/parameter_events":
                continue
            msgtype = types[0]
            if not ensure_type(self.store, msgtype):
                self.get_logger().warning(f"skipping {topic}: no definition of {msgtype} found")
                self.conns[topic] = None
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            best_effort = any(
                i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos
            )
            latched = all(
                i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos
            )
            qos = QoSProfile(
                depth=self.opts.queue_depth,
                reliability=ReliabilityPolicy.BEST_EFFORT
                if best_effort
                else ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if latched
                else DurabilityPolicy.VOLATILE,
            )
            depth = max(int(i.qos_profile.depth) for i in infos)
            tid = self.writer.add_topic(
                topic,
                msgtype,
                msgdef(self.store, msgtype),
                self.store.hash_rihs01(msgtype),
                [qos_dict(not best_effort, depth, latched)],
            )
            self.conns[topic] = tid
            holder: list[Any] = []
            sub = lean_subscription(
                self, self._msg_class(msgtype), topic, self._make_cb(tid, holder), qos, raw=True
            )
            holder.append(sub)
            self.subs.append((tid, sub))

    @staticmethod
    def _msg_class(msgtype: str) -> Any:
        pkg, _, name = msgtype.split("/")
        module = __import__(f"{pkg}.msg", fromlist=[name])
        return getattr(module, name)

    def _make_cb(self, tid: int, holder: list[Any]) -> Any:
        """The topic's callback: writes the message, then every other one already waiting on
        the subscription (the executor takes one message per subscription per wake-up; with
        batched wake-ups a 1 kHz topic would fall behind)."""
        clock = self.get_clock()
        write = self.out.write
        pre_roll = self.lockstep.pre_roll

        def cb(data: bytes) -> None:
            if pre_roll():
                return  # lockstep: what arrives before the start tick may race discovery
            now = clock.now().nanoseconds  # one reading for the messages taken in this wake-up
            write(tid, now, data)
            for got in take_waiting(holder[0]):
                write(tid, now, got[0])

        return cb

    def destroy_node(self) -> None:
        """Write what is still queued on the subscriptions (a stop must not lose the tail of
        the run), close the bag (metadata, summary), then the node."""
        for tid, sub in [] if self.lockstep.pre_roll() else self.subs:
            try:
                for got in take_waiting(sub):
                    self.out.write(tid, self.get_clock().now().nanoseconds, got[0])
            except Exception as exc:  # noqa: BLE001 - a context torn down: keep what we have
                print(f"[recorder] could not drain {sub.topic_name}: {exc}", file=sys.stderr)
                break
        self.out.close()
        n = self.writer.message_count
        wall = self.out.released_at_wall
        print(
            f"[recorder] wrote {n} messages, {len(self.writer.files)} file(s), to {self.path}"
            + (f" ({wall} at wall-clock time: no /clock came)" if wall else ""),
            file=sys.stderr,
        )
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    # Batched wake-ups (every 2 ms at most): the queues (queue_depth) hold far more.
    return spin_node(Recorder, args, run=lambda node, ex: node.lockstep.spin(ex, batch=0.002))


if __name__ == "__main__":
    raise SystemExit(main())
