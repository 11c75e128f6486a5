"""Replay a bag into a live graph, or drive the current graph with a recorded run's commands.

    python -m ebooster_tools.replay BAG [--rate R] [--clock] [--topics T ...] [--exclude T ...]
                                        [--loop] [--start S] [--quiet]
    python -m ebooster_tools.replay BAG --commands-only [--commands T ...]   (in a graph)

Plain replay publishes the bag's raw CDR with its original timing (log times), scaled by
``--rate``; ``--clock`` publishes /clock from the bag's time at ``--clock-rate`` Hz instead of
the recorded /clock (nodes with ``use_sim_time`` then follow the bag); ``--loop`` starts over
at the end (sim time jumps back, as with ``ros2 bag play --loop``). A progress line shows bag
time, share done and messages sent. Each topic is published with the reliability, durability
and depth its recorder saw (metadata), reliable depth 10 when the bag does not say.

Commands-only replay is the regression workflow: the ADAS commands of a recorded run
(``/ebooster/decel_cmd``, ``/ebooster/accel_cmd`` and the ACC's ``/vehicle/drive_cmd`` by
default) drive the current controller and plant. The new plant runs the same scenario without
the ACC; the replayer, on the graph's sim time, publishes each command at the same scenario
time as in the recording and re-stamps its header into the new run's time. Scenario time zero
of a run is found from ``/ebooster/state`` (stamp - seq x sample period), so both runs line
up even when their recorders started at different moments. ``scripts/replay.sh --regress``
runs the whole workflow and records the new run.
"""

from __future__ import annotations

import argparse
import struct
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ebooster_tools.bag import BagReader

COMMAND_TOPICS = ("/ebooster/decel_cmd", "/ebooster/accel_cmd", "/vehicle/drive_cmd")


# ---- ROS-free helpers ------------------------------------------------------------------------
def restamp(raw: bytes, shift_ns: int) -> bytes:
    """Shift the ``header.stamp`` of a stamped message's CDR by ``shift_ns``; a zero stamp
    ("now") stays zero. The header is the first field: int32 sec, uint32 nanosec at byte 4."""
    if len(raw) < 12:
        return raw
    end = "<" if raw[1] in (1, 3) else ">"
    sec, nsec = struct.unpack_from(end + "iI", raw, 4)
    if sec == 0 and nsec == 0:
        return raw
    t = sec * 1_000_000_000 + nsec + shift_ns
    out = bytearray(raw)
    struct.pack_into(end + "iI", out, 4, t // 1_000_000_000, t % 1_000_000_000)
    return bytes(out)


def scenario_epoch(reader: BagReader) -> int:
    """Sim time [ns] of scenario time zero of the run in the bag.

    From /ebooster/state (the plant stamps sample ``seq`` at epoch + seq x period), else the
    first /clock value, else the bag's first log time.
    """
    if "/ebooster/state" in reader.topics:
        cols = ["header.stamp.sec", "header.stamp.nanosec", "seq"]
        for b in reader.batches({"/ebooster/state": cols}):
            c = b.columns
            stamp = c["header.stamp.sec"].astype(np.int64) * 1_000_000_000 + c[
                "header.stamp.nanosec"
            ].astype(np.int64)
            seq = c["seq"].astype(np.int64)
            if len(seq) >= 2 and seq[-1] != seq[0]:
                period = round((stamp[-1] - stamp[0]) / (seq[-1] - seq[0]))
                return int(np.median(stamp - seq * period))
    if "/clock" in reader.topics:
        for b in reader.batches({"/clock": ["clock.sec", "clock.nanosec"]}):
            c = b.columns
            return int(c["clock.sec"][0]) * 1_000_000_000 + int(c["clock.nanosec"][0])
    return reader.start_time


@dataclass
class Command:
    topic: str
    rel_ns: int  # log time after scenario time zero
    raw: bytes


def load_commands(bag: Path, topics: tuple[str, ...]) -> tuple[list[Command], int, dict[str, str]]:
    """The recorded commands (in log-time order), the run's epoch and the topics' types."""
    with BagReader(bag) as r:
        epoch = scenario_epoch(r)
        present = [t for t in topics if t in r.topics]
        types = {t: r.topics[t].msgtype for t in present}
        cmds = [Command(t, ts - epoch, raw) for t, ts, raw in r.raw_messages(present)]
    cmds.sort(key=lambda c: c.rel_ns)
    return cmds, epoch, types


def qos_of(meta: list[dict[str, Any]]) -> tuple[bool, bool, int]:
    """(reliable, transient_local, depth) from a bag's offered QoS profiles."""
    if not meta:
        return True, False, 10
    q = meta[0]
    rel = str(q.get("reliability", "reliable")).lower() in ("reliable", "1")
    tl = str(q.get("durability", "volatile")).lower() in ("transient_local", "1")
    depth = int(q.get("depth", 10) or 10)
    return rel, tl, max(1, min(depth, 1000))


class Progress:
    def __init__(self, total_s: float, quiet: bool) -> None:
        self.total, self.quiet, self.last = total_s, quiet, 0.0

    def show(self, bag_s: float, sent: int, force: bool = False) -> None:
        now = time.monotonic()
        if self.quiet or (now - self.last < 1.0 and not force):
            return
        self.last = now
        pct = 100.0 * bag_s / self.total if self.total > 0 else 100.0
        print(
            f"\r[replay] {bag_s:8.2f} / {self.total:.2f} s  ({pct:5.1f} %)  {sent} messages",
            end="\n" if force else "",
            file=sys.stderr,
            flush=True,
        )


# ---- ROS side --------------------------------------------------------------------------------
def _msg_class(msgtype: str) -> Any:
    pkg, _, name = msgtype.split("/")
    module = __import__(f"{pkg}.msg", fromlist=[name])
    return getattr(module, name)


def _publishers(node: Any, topics: dict[str, Any]) -> dict[str, Any]:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from ebooster_common.node_tools import lean_publisher

    pubs = {}
    for name, meta in topics.items():
        rel, tl, depth = qos_of(meta.qos)
        qos = QoSProfile(
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE if rel else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if tl else DurabilityPolicy.VOLATILE,
        )
        try:
            cls = _msg_class(meta.msgtype)
        except (ImportError, AttributeError, ValueError):
            print(f"[replay] skipping {name}: type {meta.msgtype} not importable", file=sys.stderr)
            continue
        pubs[name] = lean_publisher(node, cls, name, qos)
    return pubs


def play(ns: argparse.Namespace) -> int:
    import rclpy
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from ebooster_common.node_tools import ns_to_stamp

    reader = BagReader(ns.bag)
    topics = {
        t: m
        for t, m in reader.topics.items()
        if (not ns.topics or t in ns.topics) and t not in ns.exclude
    }
    if ns.clock:
        topics.pop("/clock", None)
    if not topics:
        print(f"[replay] {ns.bag}: no topic to play", file=sys.stderr)
        return 2
    rclpy.init(args=ns.ros_args)
    node = Node("replay", start_parameter_services=False)
    pubs = _publishers(node, topics)
    clock_pub = None
    if ns.clock:
        from rclpy.qos import QoSProfile

        clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=1))
    time.sleep(ns.delay)  # let subscribers match before the first message
    start_ns = reader.start_time + round(ns.start * 1e9)
    prog = Progress(reader.duration, ns.quiet)
    sent = 0
    try:
        while True:
            wall0 = time.monotonic()
            next_clock = 0.0
            for topic, t, raw in reader.raw_messages(list(pubs)):
                if t < start_ns:
                    continue
                due = wall0 + (t - start_ns) * 1e-9 / ns.rate
                while True:
                    now = time.monotonic()
                    if clock_pub is not None and now >= next_clock:
                        bag_ns = start_ns + round((now - wall0) * ns.rate * 1e9)
                        clock_pub.publish(Clock(clock=ns_to_stamp(min(bag_ns, t))))
                        next_clock = now + 1.0 / ns.clock_rate
                    if now >= due:
                        break
                    wake = due if clock_pub is None else min(due, next_clock)
                    time.sleep(max(0.0, min(wake - now, 0.05)))
                pubs[topic].publish(raw)
                sent += 1
                prog.show((t - reader.start_time) * 1e-9, sent)
            prog.show(reader.duration, sent, force=True)
            if not ns.loop or not rclpy.ok():
                break
    except KeyboardInterrupt:
        pass
    finally:
        reader.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def play_commands(ns: argparse.Namespace) -> int:
    import rclpy
    from ebooster_msgs.msg import BoosterState
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from ebooster_common.node_tools import QOS_COMMAND, QOS_SENSOR, lean_publisher, stamp_to_ns

    cmds, epoch_rec, types = load_commands(ns.bag, tuple(ns.commands))
    if not cmds:
        print(f"[replay] {ns.bag}: none of {ns.commands} recorded", file=sys.stderr)
        return 2
    rclpy.init(args=ns.ros_args)
    node = Node(
        "command_replay",
        parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)],
        start_parameter_services=False,
    )
    pubs = {t: lean_publisher(node, _msg_class(mt), t, QOS_COMMAND) for t, mt in types.items()}
    epoch_new: list[int] = []
    first: list[tuple[int, int]] = []

    def on_state(msg: Any) -> None:
        # the plant stamps sample seq at epoch + seq x period: two samples give both
        if epoch_new:
            return
        stamp, seq = stamp_to_ns(msg.header.stamp), int(msg.seq)
        if not first:
            first.append((stamp, seq))
        elif seq != first[0][1]:
            period = round((stamp - first[0][0]) / (seq - first[0][1]))
            epoch_new.append(stamp - seq * period)

    node.create_subscription(BoosterState, "/ebooster/state", on_state, QOS_SENSOR)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    prog = Progress(cmds[-1].rel_ns * 1e-9, ns.quiet)
    i = 0
    deadline = time.monotonic() + ns.wait
    try:
        while rclpy.ok() and i < len(cmds):
            ex.spin_once(timeout_sec=0.0005)
            if not epoch_new:
                if time.monotonic() > deadline:
                    print(
                        "[replay] no /ebooster/state from a plant: nothing to follow",
                        file=sys.stderr,
                    )
                    return 3
                continue
            now = node.get_clock().now().nanoseconds
            rel = now - epoch_new[0]
            while i < len(cmds) and cmds[i].rel_ns <= rel:
                c = cmds[i]
                pubs[c.topic].publish(restamp(c.raw, epoch_new[0] - epoch_rec))
                i += 1
            prog.show(rel * 1e-9, i)
        prog.show(cmds[-1].rel_ns * 1e-9, i, force=True)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args

    raw = list(sys.argv if argv is None else ["replay", *argv])
    args = remove_ros_args(raw)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag", type=Path)
    ap.add_argument("--rate", type=float, default=1.0, help="time factor (2 = twice as fast)")
    ap.add_argument("--clock", action="store_true", help="publish /clock from the bag's time")
    ap.add_argument("--clock-rate", type=float, default=100.0, help="[Hz] of --clock")
    ap.add_argument("--topics", nargs="*", default=[], help="only these topics")
    ap.add_argument("--exclude", nargs="*", default=[], help="not these topics")
    ap.add_argument("--loop", action="store_true")
    ap.add_argument("--start", type=float, default=0.0, help="[s] into the bag")
    ap.add_argument("--delay", type=float, default=1.0, help="[s] for discovery before playing")
    ap.add_argument("--quiet", action="store_true", help="no progress line")
    ap.add_argument("--commands-only", action="store_true", help="regression replay (see doc)")
    ap.add_argument("--commands", nargs="*", default=list(COMMAND_TOPICS))
    ap.add_argument("--wait", type=float, default=60.0, help="[s] to wait for the plant")
    ns = ap.parse_args(args[1:])
    ns.ros_args = raw
    if not ns.bag.exists():
        print(f"[replay] {ns.bag}: no such bag", file=sys.stderr)
        return 2
    if not (0.01 <= ns.rate <= 100.0) or not (1.0 <= ns.clock_rate <= 10000.0) or ns.start < 0:
        print(
            "[replay] --rate must be in [0.01, 100], --clock-rate in [1, 10000] Hz, --start >= 0",
            file=sys.stderr,
        )
        return 2
    try:
        return play_commands(ns) if ns.commands_only else play(ns)
    except (FileNotFoundError, ValueError) as exc:
        print(f"[replay] {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
