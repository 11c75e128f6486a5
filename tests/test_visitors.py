"""Visitors: processes that do what the stock ROS 2 tools do join a braking real-time graph, one
after another, and must not disturb the brake (benchmarks/bench_visitors.py keeps the timing
figures; here the zero trips are asserted).

Each visitor (ebooster_tools.visitor) creates a node, subscribes to every topic with the QoS
``ros2 topic echo`` picks, publishes on /ebooster/decel_cmd and /ebooster/accel_cmd stamped
with its own wall clock as ``ros2 topic pub`` does, calls every node's list / describe / get /
set parameter services (as ``ros2 param``) and get_type_description, and leaves.
"""

from __future__ import annotations

import os
import random
from pathlib import Path

import bench_visitors
import graph_run
import pytest

VISITORS = 10
GRAPH_NODES = {"/plant", "/pressure_controller", "/inverse_model", "/acc_planner", "/recorder"}
ALWAYS_FLOWING = ("/clock", "/ebooster/state", "/ebooster/motor_cmd", "/ebooster/pressure_target")


@pytest.mark.graph
def test_visitors_do_not_disturb_the_brake(tmp_path: Path) -> None:
    domain = int(os.environ.get("EBOOSTER_GRAPH_DOMAIN") or 0) or random.randint(231, 232)
    res = bench_visitors.visited_run(tmp_path, VISITORS, quiet=5.0, domain=domain)
    # the 1 kHz pair: the loop thread alone at SCHED_FIFO 20, on a CPU of its own, the
    # middleware's threads below it; the 100 / 50 Hz chain and the recorder at normal
    # priority, nice -10
    threads = res["realtime_threads"]
    loop_cpus = []
    for node in ("plant", "pressure_controller"):
        at_top = [t for t in threads[node] if ":FIFO:20:" in t]
        assert len(at_top) == 1, (node, threads[node])
        assert all(t.startswith(("dds.", "nice=")) for t in threads[node] if t not in at_top)
        loop_cpus.append(at_top[0].rpartition("cpus=")[2])
    if len(os.sched_getaffinity(0)) >= 2:
        assert "," not in "".join(loop_cpus) and loop_cpus[0] != loop_cpus[1], loop_cpus
    for node in ("inverse_model", "acc_planner", "recorder"):
        assert threads[node] == ["nice=-10"], (node, threads[node])
    share = res["cpu_share_with_visitors"]
    assert all(share[n]["fifo"] == 0.0 for n in ("inverse_model", "acc_planner", "recorder"))
    slow = graph_run.too_slow(share["plant"]["fifo"])
    if slow:
        # a visitor then starts in ~30 s and waits for answers: how many came, and what
        # tripped, measures the machine
        pytest.xfail(f"{slow}: {res['visitors']} visitors, {res['with_visitors']}")
    assert res["visitors"] == VISITORS, "the scenario ended before every visitor had come"
    for rep in res["visitor_reports"]:
        who = rep.get("node", "a visitor")
        assert rep["returncode"] == 0, f"{who} failed: {rep['stderr_tail']}"
        for topic in ALWAYS_FLOWING:
            assert rep["received"].get(topic, 0) > 0, f"{who} received nothing on {topic}"
        # every node it found answered; discovery may still miss one for a visitor that asks
        # early (as `ros2 node list` may), so all of them together must have found every node
        assert rep["nodes"] and rep["unanswered"] == [], f"{who}: {rep['unanswered']}"
        # only the inverse model's unspun reader node serves no parameters (it has none)
        assert set(rep["without_parameter_services"]) <= {"/inverse_model_booster_reader"}
        # setting every writable parameter to the value it has is accepted; only the
        # read-only one each visitor tries is refused, with the reason
        for refusal in rep["refused"]:
            assert "read-only" in refusal or "read only" in refusal, refusal
    found = {n for rep in res["visitor_reports"] for n in rep["nodes"]}
    assert GRAPH_NODES <= found, f"no visitor found {GRAPH_NODES - found}"
    visited = res["with_visitors"]
    # A trip while the hypervisor stole this machine's CPU is the watchdog doing its job on a
    # loop that could not run; every other trip is the graph's (bench_visitors.STEAL_WINDOW).
    own_trips = visited["drive_watchdog_trips"] - visited["drive_watchdog_trips_with_host_steal"]
    assert own_trips == 0, visited
    assert visited["monitor_not_ok_commands"] == 0, visited
    assert visited["fallback_targets"] == 0, visited
    assert visited["rejected_future_stamps"] == 0, visited
    assert res["without_visitors"]["monitor_not_ok_commands"] == 0, res["without_visitors"]
    assert res["drive_watchdog_trips_first_second"] == 0, "a trip reported at power-up"
