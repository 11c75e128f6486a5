"""ROS tests: messages, one node in-process, and the real graph of processes with a bag."""

from __future__ import annotations

import os
import random
import re
import subprocess
import time
import warnings
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosbags.highlevel import AnyReader

import bagcheck
from conftest import CONFIG, ROOT, run_graph


def _domain(lo: int, hi: int) -> int:
    """``EBOOSTER_GRAPH_DOMAIN`` if set (a user's own domain), else a random one in lo-hi."""
    return int(os.environ.get("EBOOSTER_GRAPH_DOMAIN") or 0) or random.randint(lo, hi)


def test_messages_build_and_carry_units() -> None:
    from ebooster_msgs.msg import BoosterState, DecelerationCommand, MotorCommand, PlantTruth

    cmd = DecelerationCommand(deceleration=2.0, source=DecelerationCommand.SOURCE_ACC)
    assert cmd.deceleration == 2.0 and DecelerationCommand.SOURCE_EMERGENCY == 2
    assert len(PlantTruth().wheel_pressure) == 4
    assert hasattr(MotorCommand(), "current_friction") and hasattr(BoosterState(), "mc_pressure")
    text = (ROOT / "src/ebooster_msgs/msg/BoosterState.msg").read_text()
    assert "[Pa]" in text and "[rad/s]" in text


def test_pressure_controller_node_answers_each_state_sample() -> None:
    from ebooster_msgs.msg import BoosterState, MotorCommand, PressureTarget
    from rclpy.parameter import Parameter

    from ebooster_common.paramspec import read_params_file
    from ebooster_control.pressure_controller_node import PressureControllerNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=_domain(120, 160))
    try:
        flat = read_params_file(CONFIG / "pressure_controller.yaml", "pressure_controller")
        overrides = [
            Parameter(k, value=list(v) if isinstance(v, list) else v) for k, v in flat.items()
        ]

        # Build the node through its normal constructor but on the private context.
        orig = Node.__init__

        def patched(self, name, **kw):  # type: ignore[no-untyped-def]
            kw.setdefault("context", ctx)
            kw.setdefault("parameter_overrides", overrides)
            orig(self, name, **kw)

        Node.__init__ = patched  # type: ignore[method-assign]
        try:
            node = PressureControllerNode()
            helper = Node("helper")
        finally:
            Node.__init__ = orig  # type: ignore[method-assign]
        assert node.get_parameter("gains.position_kp").value == flat["gains.position_kp"]
        got: list[MotorCommand] = []
        helper.create_subscription(MotorCommand, "/ebooster/motor_cmd", got.append, 10)
        pub_s = helper.create_publisher(BoosterState, "/ebooster/state", 10)
        pub_t = helper.create_publisher(PressureTarget, "/ebooster/pressure_target", 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(helper)
        deadline = time.monotonic() + 10.0
        seq = 0
        while time.monotonic() < deadline and len(got) < 20:
            pub_t.publish(PressureTarget(pressure=30e5, mode=PressureTarget.MODE_ACTIVE))
            # A drive that delivers the commanded current (a state with 0 A under a rising
            # command is a phase loss to the plausibility monitor: MODE_FAULT after ~15 ms).
            st = BoosterState(seq=seq, current_q=got[-1].current_ref if got else 0.0)
            st.header.stamp.sec, st.header.stamp.nanosec = 100, seq * 1_000_000
            pub_s.publish(st)
            seq += 1
            for _ in range(5):
                ex.spin_once(timeout_sec=0.01)
        assert len(got) >= 20
        last = got[-1]
        assert last.mode == MotorCommand.MODE_ACTIVE
        assert last.current_ref > 0.0  # a 30 bar request at rest pushes the rod forward
        parts = (
            last.current_inertia
            + last.current_feedback
            + last.current_friction
            + last.current_load
        )
        assert parts == pytest.approx(last.current_ref, abs=1e-9)
        assert last.state_seq == got[-2].state_seq + 1 or last.state_seq > got[-2].state_seq
    finally:
        rclpy.shutdown(context=ctx)


def test_lean_spinner_serves_subscriptions_in_creation_order_and_timers() -> None:
    """The controller's and the recorder's loop (node_tools.LeanSpinner): messages waiting on
    several subscriptions are served subscription by subscription in creation order (as
    rclpy's executor serves them: a target before a state), a burst is drained before
    ``after_burst``, and timers are called from the same wait set, once per period."""
    from std_msgs.msg import Int32

    from ebooster_common.node_tools import LeanSpinner

    ctx = Context()
    rclpy.init(context=ctx, domain_id=_domain(120, 160))
    try:
        node = Node("lean", context=ctx)
        log: list[str] = []
        node.create_subscription(Int32, "/lean/first", lambda m: log.append(f"a{m.data}"), 10)
        node.create_subscription(Int32, "/lean/second", lambda m: log.append(f"b{m.data}"), 10)
        node.create_timer(0.02, lambda: log.append("timer"))
        pub_a = node.create_publisher(Int32, "/lean/first", 10)
        pub_b = node.create_publisher(Int32, "/lean/second", 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        spinner = LeanSpinner(node, ex, slow_period=0.1)
        deadline = time.monotonic() + 5.0
        while len(spinner.wait(0)) < 2 and time.monotonic() < deadline:
            for k in range(3):  # the second topic first: the order served must not follow it
                pub_b.publish(Int32(data=k))
                pub_a.publish(Int32(data=k))
            time.sleep(0.1)
        bursts: list[int] = []
        spinner.spin(
            until=lambda: "timer" in log or time.monotonic() > deadline,
            after_burst=lambda: bursts.append(len(log)),
        )
        messages = [e for e in log if e != "timer"]
        firsts = [e for e in messages if e.startswith("a")]
        assert firsts and len(firsts) < len(messages)
        assert messages == firsts + [e for e in messages if e.startswith("b")]
        assert "timer" in log, "timers run"
        assert bursts and bursts[0] >= len(messages), "the whole burst before after_burst"
        # Called directly, each due timer once (not again by the executor's periodic pass).
        log.clear()
        t0 = time.monotonic()
        spinner.spin(until=lambda: log.count("timer") >= 10 or time.monotonic() > deadline)
        assert log.count("timer") == 10
        assert log.count("timer") <= (time.monotonic() - t0) / 0.02 + 1.0
    finally:
        rclpy.shutdown(context=ctx)


def _plant_timing(run_dir: Path) -> tuple[int, float] | None:
    """(late ticks, worst lag [ms]) from the plant's end-of-run report in its log."""
    log = run_dir / "logs" / "plant.log"
    text = log.read_text(errors="replace") if log.exists() else ""
    m = re.search(r"late ticks (\d+), worst lag ([\d.]+) ms", text)
    return (int(m.group(1)), float(m.group(2))) if m else None


#: A real-time run the machine starved: the plant (SCHED_FIFO where allowed) fell more than
#: 50 ms behind the wall clock, or 5 % of its ticks were late. Under two CPU hogs the plant of
#: a passing run reported 0.4-1.7 % late ticks and a worst lag of 17-24 ms; the runs that
#: missed a rate (with other graphs on the two cores) 9 % and 94 ms. Catching up, the plant
#: sends several /clock messages at once and every node on a sim-time timer (the inverse model,
#: the ACC) loses the ticks in between: the rates then say how busy the machine was.
STARVED_WORST_LAG_MS = 50.0
STARVED_LATE_SHARE = 0.05
#: The chain's topics, sent from sim-time timers of nodes at normal priority (nice -10, not
#: SCHED_FIFO: start_graph.sh). A tick that comes more than a period late is not made up
#: (rcl's timer skips it; catching it up would send a stale request): the inverse model sent
#: 88.5-91 % of its 100 Hz ticks on a 2-core host beside the 1 kHz pair, 77.5 % on a slower
#: one (its own stamps: 20-45 ms gaps), the ACC 99.5 %. The controller holds and extrapolates
#: the last target (cascade_kernel.extrapolate), so a missed tick is a 10 ms hold, not a loss
#: of the request. The floor catches a wrong period (half the rate), not the host's lateness.
SIM_TIMER_TOPICS = {
    "/ebooster/pressure_target",
    "/ebooster/decel_cmd",
    "/acc/status",
    "/vehicle/drive_cmd",
}
CHAIN_FLOOR = 0.6
SMOKE_TICKS = 20_000  # smoke_follow: 20 s at the plant's 1 ms state period


@pytest.mark.graph
def test_graph_smoke_run_records_every_topic(tmp_path: Path) -> None:
    """The real processes for 20 s of sim time in real time: topics, rates, and the car slowed
    down. With SCHED_FIFO for the plant and the controller (start_graph.sh, where allowed) the
    controller answers every sample (measured 99.9 %); without, five Python nodes share the two
    cores and it answers ~70 % (README, "Run modes"): the bound follows what the machine allows.
    A run that misses a bound while the plant itself reports it was starved (see
    ``STARVED_WORST_LAG_MS``) is run once more on a fresh graph; a second miss, or a miss in a
    run that kept time, fails."""
    try:
        _smoke_once(tmp_path / "try1")
    except AssertionError as first:
        timing = _plant_timing(tmp_path / "try1" / "run")
        if timing is None:
            raise
        late, worst = timing
        if worst <= STARVED_WORST_LAG_MS and late <= STARVED_LATE_SHARE * SMOKE_TICKS:
            raise
        warnings.warn(
            f"smoke run 1 missed a bound ({first}) with the plant starved ({late} late ticks, "
            f"worst lag {worst:.0f} ms); again",
            stacklevel=1,
        )
        _smoke_once(tmp_path / "try2")


def _smoke_once(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    run_graph("smoke_follow", bag, tmp_path / "run", 120.0)
    timing = _plant_timing(tmp_path / "run")
    # SCHED_FIFO was used if this user may and EBOOSTER_RT_PRIORITY did not turn it off
    chrt = subprocess.run(["chrt", "-f", "20", "true"], capture_output=True).returncode == 0
    rt = chrt and os.environ.get("EBOOSTER_RT_PRIORITY", "20") not in ("", "0")
    expected = {
        "/ebooster/state": 1000,
        "/plant/truth": 1000,
        "/clock": 100,  # clock_period 10 ms in real-time runs
        "/ebooster/motor_cmd": 1000,
        "/ebooster/pressure_target": 100,
        "/vehicle/state": 100,
        "/vehicle/radar": 20,
        "/ebooster/decel_cmd": 50,
        "/diagnostics": None,
        "/acc/status": 50,
        "/vehicle/drive_cmd": 50,
    }
    speeds: list[float] = []
    with AnyReader([bag]) as reader:  # definitions from the bag itself
        duration = (reader.end_time - reader.start_time) * 1e-9
        counts = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if c.topic == "/plant/truth"]
        for i, (conn, _, raw) in enumerate(reader.messages(connections=conns)):
            if i % 100 == 0:
                speeds.append(reader.deserialize(raw, conn.msgtype).vehicle_speed)
    assert duration > 15.0
    for topic, rate in expected.items():
        assert topic in counts, f"{topic} missing from the bag"
        if rate is not None:
            measured = counts[topic] / duration
            if topic == "/ebooster/motor_cmd" and not rt:
                assert measured > 0.6 * rate, f"{topic}: {measured:.1f} Hz (no SCHED_FIFO)"
                continue
            if topic in SIM_TIMER_TOPICS:
                assert CHAIN_FLOOR * rate <= measured <= 1.02 * rate, (
                    f"{topic}: {measured:.1f} Hz (plant: late ticks, worst lag [ms] {timing})"
                )
                continue
            assert measured == pytest.approx(rate, rel=0.10), (
                f"{topic}: {measured:.1f} Hz (plant: late ticks, worst lag [ms] {timing})"
            )
    assert speeds[0] > 14.0 and min(speeds) < 7.0  # the lead slowed from 15 to 5 m/s; so did we
    # standard tools: every message of every topic decoded by mcap_ros2 (mcap's reader) equals
    # the project's decoding; log_time never decreases, in one file (the start of a real-time
    # run, before the recorder's first /clock, neither goes back nor splits the bag)
    assert bagcheck.compare_with_project_decoder(bag) > 15_000 * 3 * 10
    assert len(list(bag.glob("*.mcap"))) == 1
