"""The soak, shortened: 2 minutes of the real-time graph with the recorder on the seeded random
ACC drive of benchmarks/soak.py, with one CPU hog beside it (the hour and its figures:
``python benchmarks/soak.py``, docs/soak_benchmark.md). Asserted: what holds by construction,
not timing figures of a noisy machine."""

from __future__ import annotations

import os
import random
from pathlib import Path

import graph_run
import pytest
import soak

MINUTES = 2.0
#: Drive-watchdog trips allowed without host steal in /proc/stat around them. The plant's own
#: loop was held 9-10 ms once in 2 of 6 soaks of 1-6 minutes (8-9 ticks integrated unpublished,
#: no garbage-collector pause over 1 ms), and the drive then saw its command 10 ms old. The
#: steal column counts in 10 ms steps, so a shorter theft may not show; the cause is not
#: proven. The trip is the watchdog doing its job, and the monitor must stay quiet through it.
UNEXPLAINED_TRIPS = 1


@pytest.mark.graph
def test_a_two_minute_soak_under_a_hog_is_complete_and_trips_nothing(tmp_path: Path) -> None:
    """No node crashes or leaves a traceback. On a machine fast enough for the real-time graph
    (``graph_run.SLOW_LOOP_SHARE``; else an expected failure with the figures): every
    /ebooster/state sample the plant published is in the bag (read with the mcap package and
    mcap_ros2's decoder, by sequence number), the monitor does not trip (a release behind the
    ports after an HCU backup phase must not read as a sensor drift: tests/test_faults.py), and
    the drive's watchdog trips only while the host stole a CPU (bench_visitors.STEAL_WINDOW: the
    watchdog doing its job on a loop that could not run)."""
    domain = int(os.environ.get("EBOOSTER_GRAPH_DOMAIN") or 0) or random.randint(221, 230)
    out = soak.run(MINUTES, seed=1, hog=True, tmp=tmp_path, domain=domain)
    assert out["crashed"] == [], out["crashed"]
    assert out["tracebacks"] == [], out["tracebacks"]
    state = out["bag"]["/ebooster/state"]
    assert state["published"] is not None, state
    slow = graph_run.too_slow(out["plant_loop_share"])
    if slow:
        # the recorder and the loops then share too little CPU: what is recorded and what
        # trips measures the machine (graph_run.SLOW_LOOP_SHARE)
        pytest.xfail(
            f"{slow}: {state['recorded']} of {state['published']} samples recorded,"
            f" {out['drive_watchdog_trips']} drive-watchdog trips, {out['monitor_trips']}"
            " monitor trips"
        )
    # 2 minutes of 1 kHz samples, less the ticks a late wake integrated without publishing
    assert state["published"] >= 0.99 * 60_000 * MINUTES
    # every published sample recorded (a stall's silent ticks are not in the count)
    assert state["recorded"] == state["published"], state
    assert out["monitor_trips"] == 0, out
    own_trips = out["drive_watchdog_trips"] - out["drive_watchdog_trips_with_host_steal"]
    assert own_trips <= UNEXPLAINED_TRIPS, out
