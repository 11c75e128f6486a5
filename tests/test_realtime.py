"""The real-time loop's pacing and thread scheduling (ROS-free: ebooster_common.pacing,
ebooster_common.realtime)."""

from __future__ import annotations

import os
import threading

import pytest

from ebooster_common import realtime
from ebooster_common.pacing import Pacer


def test_a_late_wake_skips_the_missed_ticks_so_sim_time_keeps_to_the_wall_clock() -> None:
    p = Pacer(start=100.0, period=1e-3, last=59_999)
    assert p.missed(100.0, 0) == 0 and p.wait(100.0, 1) == pytest.approx(1e-3)
    # on time, a little late (less than a period): nothing is skipped
    assert p.missed(100.0104, 10) == 0
    # a 333 ms stall before tick 11: ticks 11..343 are missed, tick 344 is due now
    now = 100.011 + 0.333
    n = p.missed(now, 11)
    assert n == 333
    done = 11 + n + 1  # the missed ticks integrated silently, then the one published
    sim_time = done * 1e-3  # [s] since the start: the published sample's stamp (its end)
    assert 0.0 <= sim_time - (now - 100.0) <= 1e-3 + 1e-9  # not behind the wall clock
    assert p.late_ticks == 333 and p.worst_lag == pytest.approx(0.333)
    assert p.wait(now, done) == pytest.approx(100.0 + done * 1e-3 - now)
    # no tick is skipped past the scenario's last one
    assert p.missed(200.0, 59_990) == 9


def test_the_user_data_receivers_are_found_by_their_rtps_port() -> None:
    # domain 42: metatraffic unicast 7400 + 250 * 42 + 10 + 2 p, user unicast ... + 11 + 2 p
    assert realtime.is_user_data_receiver("dds.udp.17911", 42)  # participant 0
    assert realtime.is_user_data_receiver("dds.shm.17915", 42)  # participant 2
    assert not realtime.is_user_data_receiver("dds.udp.17910", 42)  # discovery, participant 0
    assert not realtime.is_user_data_receiver("dds.udp.17900", 42)  # multicast discovery
    assert not realtime.is_user_data_receiver("dds.udp.17911", 41)  # another domain
    assert not realtime.is_user_data_receiver("dds.ev.0", 42)
    assert not realtime.is_user_data_receiver("dds.shm.wdog", 42)


def test_requested_priority_is_checked() -> None:
    assert realtime.requested_priority({}) == 0
    assert realtime.requested_priority({realtime.ENV: " 20 "}) == 20
    for bad in ("fifo", "120", "-1"):
        with pytest.raises(ValueError, match=realtime.ENV):
            realtime.requested_priority({realtime.ENV: bad})


def test_only_the_calling_thread_is_raised_and_its_new_threads_are_not() -> None:
    """Run in a thread of its own, so the test process's main thread is left as it was."""
    seen: dict[str, object] = {}

    def loop() -> None:
        seen["tid"] = threading.get_native_id()
        seen["why"] = realtime.promote_this_thread(5)
        child = threading.Thread(target=lambda: seen.setdefault("child", os.sched_getscheduler(0)))
        child.start()
        child.join()
        seen["self"] = os.sched_getscheduler(0)
        seen["threads"] = realtime.thread_scheduling(os.getpid())

    t = threading.Thread(target=loop, name="rt-loop")
    t.start()
    t.join()
    if seen["why"]:
        pytest.fail(f"this machine refuses SCHED_FIFO: {seen['why']}")
    assert seen["self"] == os.SCHED_FIFO | os.SCHED_RESET_ON_FORK
    assert seen["child"] == os.SCHED_OTHER  # reset on fork: the loop's new threads are normal
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the main thread was not touched
    fifo = [s for s in seen["threads"] if s.policy == os.SCHED_FIFO]  # type: ignore[attr-defined]
    assert [(s.tid, s.priority) for s in fifo] == [(seen["tid"], 5)]


def test_requested_cpu_is_checked() -> None:
    allowed = sorted(os.sched_getaffinity(0))
    assert realtime.requested_cpu({}) is None
    assert realtime.requested_cpu({realtime.CPU_ENV: f" {allowed[-1]} "}) == allowed[-1]
    for bad in ("last", str(max(allowed) + 1), "-1"):
        with pytest.raises(ValueError, match=realtime.CPU_ENV):
            realtime.requested_cpu({realtime.CPU_ENV: bad})


def test_only_the_calling_thread_is_pinned() -> None:
    cpu = sorted(os.sched_getaffinity(0))[-1]
    before = os.sched_getaffinity(0)
    seen: dict[str, object] = {}

    def loop() -> None:
        seen["why"] = realtime.pin_this_thread(cpu)
        seen["mine"] = os.sched_getaffinity(0)

    t = threading.Thread(target=loop)
    t.start()
    t.join()
    assert seen["why"] == ""
    assert seen["mine"] == {cpu}
    assert os.sched_getaffinity(0) == before  # the main thread was not touched
    assert realtime.pin_this_thread(None) == ""


def test_the_rt_budget_is_read_from_the_kernel() -> None:
    runtime, period = realtime.rt_budget()
    assert period > 0 and (runtime == -1 or 0 <= runtime <= period)
