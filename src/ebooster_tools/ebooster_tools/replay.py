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
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ebooster_tools.bag import BagReader, restamp, scenario_epoch

COMMAND_TOPICS = ("/ebooster/decel_cmd", "/ebooster/accel_cmd", "/vehicle/drive_cmd")


# ---- ROS-free helpers ------------------------------------------------------------------------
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
            # a reliable writer drops what a slow reader has not acked once its history is
            # full: keep at least 100 samples, so a busy subscriber does not lose commands
            depth=max(depth, 100) if rel else depth,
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


def _drain(node: Any, pubs: dict[str, Any]) -> None:
    """Before exiting: every reliable subscriber gets the last messages (``wait_for_acks``)."""
    from ebooster_common.node_tools import wait_for_acks

    late = wait_for_acks(node, pubs.values())
    if late:
        print(f"[replay] not acknowledged within 2 s: {', '.join(late)}", file=sys.stderr)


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
    # let subscribers match before the first message: until every topic has one, or --delay
    end = time.monotonic() + ns.delay
    while time.monotonic() < end and any(
        p.get_subscription_count() < ns.subscribers for p in pubs.values()
    ):
        time.sleep(0.05)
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
        _drain(node, pubs)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def play_commands(ns: argparse.Namespace) -> int:
    import rclpy
    from ebooster_msgs.msg import BoosterState
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from ebooster_common.node_tools import QOS_SENSOR, lean_publisher, stamp_to_ns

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
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {t: lean_publisher(node, _msg_class(mt), t, qos) for t, mt in types.items()}
    epoch_new: list[int] = []
    samples: list[tuple[int, int]] = []

    def on_state(msg: Any) -> None:
        # the plant stamps sample seq at epoch + seq x period: as scenario_epoch does for a bag,
        # take the integer median over the first 5 samples (the very first may be irregular)
        if epoch_new:
            return
        samples.append((stamp_to_ns(msg.header.stamp), int(msg.seq)))
        if len(samples) >= 5:
            steps = sorted(
                round((b[0] - a[0]) / (b[1] - a[1]))
                for a, b in zip(samples, samples[1:])
                if b[1] > a[1]
            )
            if not steps:
                return
            period = steps[len(steps) // 2]
            e = sorted(s - q * period for s, q in samples)
            epoch_new.append(e[len(e) // 2])

    node.create_subscription(BoosterState, "/ebooster/state", on_state, QOS_SENSOR)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    # give the subscribers (the inverse model, a recorder) --delay s to match first
    end = time.monotonic() + ns.delay
    while time.monotonic() < end and any(
        p.get_subscription_count() < ns.subscribers for p in pubs.values()
    ):
        ex.spin_once(timeout_sec=0.05)
    print(
        f"[replay] {len(cmds)} commands on {', '.join(types)}; waiting for the plant",
        file=sys.stderr,
        flush=True,
    )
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
        _drain(node, pubs)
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
    ap.add_argument(
        "--delay",
        type=float,
        default=3.0,
        help="[s] at most, waiting for each topic to have a subscriber before playing",
    )
    ap.add_argument(
        "--subscribers", type=int, default=1, help="subscribers per topic to wait for (--delay)"
    )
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
