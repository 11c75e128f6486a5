"""Visitors joining a braking real-time graph: the brake's figures with and without them.

    python benchmarks/bench_visitors.py [--visitors N] [--quiet S] [--no-shared-memory-run]

A real-time run of ``tests/data/visitors.yaml`` (the ACC follows a lead that brakes and speeds
up again every 15 s; stopped ``AFTER_VISITS`` after the last visitor, as a user stops the graph).
For the first ``--quiet`` seconds nobody visits; then
``--visitors`` processes of ``ebooster_tools.visitor`` (what the stock tools do: a node, a
subscription to every topic, commands on /ebooster/decel_cmd and /ebooster/accel_cmd, every
node's parameter and type-description services) come one after another, with a stock shell's
transports. The run's figures are split at the first visitor's start: late ticks, the worst
stall, drive-watchdog trips (each labelled with the visitor phase it fell in), monitor trips,
FALLBACK targets and requests rejected as stamped in the future. A second run does the same
with the graph's nodes on Fast DDS's shared-memory transport, for comparison. Writes
``docs/visitors_benchmark.json`` and the tables made from it, ``docs/visitors_benchmark.md``.

``tests/test_visitors.py`` runs the same (fewer seconds) and asserts the zero trips; this
script keeps the timing figures, which depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from graph_run import ROOT, graph_env, log_times, wait_for_exit

from ebooster_common.realtime import StealRecorder

SCENARIO = ROOT / "tests" / "data" / "visitors.yaml"
#: [s] the graph runs on this long after the last visitor has left, then it is stopped
AFTER_VISITS = 5.0
RESULTS = ROOT / "docs" / "visitors_benchmark.json"
#: What scripts/env.sh sets for the project's processes that a stock shell has not.
STOCK_UNSET = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_BUILTIN_TRANSPORTS")
#: [s] before and after a stall or a trip in which a CPU stolen by the host explains it (the
#: steal counter moves in 4 ms steps, sampled every 4 ms; a trip is logged after the 10 ms
#: watchdog time).
STEAL_WINDOW = (0.1, 0.03)


def visited_run(
    tmp: Path,
    visitors: int,
    quiet: float,
    scenario: Path = SCENARIO,
    domain: int = 0,
    shared_memory: bool = False,
) -> dict[str, Any]:
    """One run (see the module docstring); returns its figures and the visitors' reports.
    ``shared_memory``: the graph's nodes on Fast DDS's shared-memory transport as well, as
    without the project's profile (``EBOOSTER_DDS_SHM=1``), for comparison."""
    from ebooster_common.realtime import thread_scheduling

    run_dir, bag, stats = tmp / "run", tmp / "bag", tmp / "timing.json"
    env = graph_env(run_dir, domain)
    if shared_memory:
        env = {k: v for k, v in env.items() if k not in STOCK_UNSET}
        env.update(EBOOSTER_DDS_SHM="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    start = [str(ROOT / "scripts/start_graph.sh"), str(scenario), str(bag), "--"]
    start += ["-p", f"plant:stats_file:={stats}"]
    # the visitors as a stock ROS 2 shell has them: Fast DDS's own transports (shared memory
    # and UDP), the LOCALHOST discovery range, on the graph's domain
    stock = {k: v for k, v in env.items() if k not in STOCK_UNSET}
    stock["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    reports: list[dict[str, Any]] = []
    threads: dict[str, list[str]] = {}
    steal = StealRecorder().start()  # stopped in the finally clause
    try:
        subprocess.run(start, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
        plant_pid = int((run_dir / "plant.pid").read_text())
        pids = {f.stem: int(f.read_text()) for f in run_dir.glob("*.pid")}
        time.sleep(quiet)
        for node, pid in pids.items():
            threads[node] = [
                f"{t.name}:{'FIFO' if t.policy == os.SCHED_FIFO else t.policy}:{t.priority}"
                f":cpus={','.join(map(str, sorted(os.sched_getaffinity(t.tid))))}"
                for t in thread_scheduling(pid)
                if t.policy != os.SCHED_OTHER
            ]
            threads[node].append(f"nice={os.getpriority(os.PRIO_PROCESS, pid)}")
        cpu_before = {node: thread_scheduling(pid) for node, pid in pids.items()}
        first_visit = time.time()
        for k in range(visitors):
            try:
                os.kill(plant_pid, 0)
            except ProcessLookupError:
                break  # the scenario ended first
            out = tmp / f"visitor-{k}.json"
            cmd = [sys.executable, "-m", "ebooster_tools.visitor", "--json", str(out)]
            proc = subprocess.run(cmd, env=stock, cwd=ROOT, capture_output=True, text=True)
            rep = json.loads(out.read_text()) if out.exists() else {}
            rep["returncode"], rep["stderr_tail"] = proc.returncode, proc.stderr[-2000:]
            reports.append(rep)
        last_visit = time.time()
        cpu_share = _cpu_share(cpu_before, pids, last_visit - first_visit)
        # A while after the last visitor has left, then the graph is stopped as a user stops
        # it (the plant writes its figures up to there; the scenario is long enough for the
        # visits on a slow machine and need not run out).
        if not wait_for_exit(plant_pid, AFTER_VISITS):  # else the scenario ran out first
            os.kill(plant_pid, signal.SIGINT)
            if not wait_for_exit(plant_pid, 30.0):
                raise TimeoutError("the plant did not stop on SIGINT")
    finally:
        steal.stop()
        subprocess.run(
            [str(ROOT / "scripts/stop_graph.sh")], env=env, cwd=ROOT, stdout=subprocess.DEVNULL
        )
    out = _figures(run_dir, bag, stats, reports, threads, first_visit, last_visit, steal)
    out["cpu_share_with_visitors"] = cpu_share
    out["run_s"] = round(json.loads(stats.read_text())["wall_time_s"], 1)
    return out


def _cpu_share(before: dict[str, Any], pids: dict[str, int], seconds: float) -> dict[str, Any]:
    """Per node, [% of one CPU] its threads ran since ``before`` (their snapshot), in all and
    under SCHED_FIFO: the real-time budget the graph takes (ebooster_common/realtime.py)."""
    from ebooster_common.realtime import rt_budget, thread_scheduling

    out: dict[str, Any] = {}
    for node, pid in pids.items():
        start = {t.tid: t.cpu_time for t in before[node]}
        now = thread_scheduling(pid)
        used = [(t, t.cpu_time - start.get(t.tid, 0.0)) for t in now]
        out[node] = {
            "all": round(100.0 * sum(d for _, d in used) / seconds, 1),
            "fifo": round(
                100.0 * sum(d for t, d in used if t.policy == os.SCHED_FIFO) / seconds, 1
            ),
        }
    runtime, period = rt_budget()
    out["kernel_rt_budget_percent_per_cpu"] = 100.0 * runtime / period if runtime >= 0 else None
    return out


def _figures(
    run_dir: Path,
    bag: Path,
    stats_file: Path,
    reports: list[dict[str, Any]],
    threads: dict[str, list[str]],
    first_visit: float,
    last_visit: float,
    steal: StealRecorder,
) -> dict[str, Any]:
    """The run's figures by phase. A stall or a drive-watchdog trip counts as the host's
    (``..._host_steal``) when the hypervisor stole a CPU of this machine within
    ``STEAL_WINDOW`` of it: no priority inside the machine helps against that."""
    from ebooster_msgs.msg import MotorCommand, PressureTarget

    from ebooster_tools.bag import BagReader

    stats = json.loads(stats_file.read_text())
    start_s = stats["start_ns"] * 1e-9
    split = first_visit - start_s  # [s from the start of the run]
    at = np.array(stats["late_ticks_at_s"])
    missed = np.array(stats["ticks_missed_there"])
    logs = run_dir / "logs"
    trips = np.array(log_times(logs / "plant.log", "booster drive watchdog")) - start_s
    future = np.array(log_times(logs / "inverse_model.log", "in the future")) - start_s
    with BagReader(bag) as r:
        data = r.read(
            {
                "/ebooster/motor_cmd": ["monitor_level"],
                "/ebooster/pressure_target": ["mode"],
                "/ebooster/state": ["seq"],
            }
        )
    t_state, _ = data["/ebooster/state"]
    t_cmd, cmd = data["/ebooster/motor_cmd"]
    t_tgt, tgt = data["/ebooster/pressure_target"]
    # bag log times are on the graph clock, which starts at the run's wall-clock start
    t_cmd = t_cmd * 1e-9 - start_s
    t_tgt = t_tgt * 1e-9 - start_s
    monitor = t_cmd[cmd["monitor_level"] != MotorCommand.MONITOR_OK]
    fallback = t_tgt[tgt["mode"] == PressureTarget.MODE_FALLBACK]

    def host(t: float, before: float = 0.0) -> bool:
        """Whether a CPU was stolen around ``t`` [s from the start of the run]."""
        wall = t + start_s
        return steal.stolen(wall - before - STEAL_WINDOW[0], wall + STEAL_WINDOW[1]) > 0.0

    stall_host = np.array([host(t, m * 1e-3) for t, m in zip(at, missed)], dtype=bool)
    trip_host = np.array([host(t) for t in trips], dtype=bool)

    def phase(lo: float, hi: float) -> dict[str, Any]:
        sel = (at >= lo) & (at < hi)
        in_trips = (trips >= lo) & (trips < hi)
        wall = (lo + start_s, hi + start_s)
        return {
            "seconds": round(hi - lo, 1),
            "late_ticks": int(missed[sel].sum()),
            "stalls": int(sel.sum()),
            "worst_stall_ms": float(missed[sel].max()) if sel.any() else 0.0,
            "stalls_with_host_steal": int((sel & stall_host).sum()),
            "worst_stall_without_host_steal_ms": float(missed[sel & ~stall_host].max())
            if (sel & ~stall_host).any()
            else 0.0,
            "host_steal_ms": round(1e3 * steal.stolen(*wall), 1),
            "drive_watchdog_trips": int(in_trips.sum()),
            "drive_watchdog_trips_with_host_steal": int((in_trips & trip_host).sum()),
            "monitor_not_ok_commands": int(((monitor >= lo) & (monitor < hi)).sum()),
            "fallback_targets": int(((fallback >= lo) & (fallback < hi)).sum()),
            "rejected_future_stamps": int(((future >= lo) & (future < hi)).sum()),
        }

    def during(t: float) -> str:
        """The visitor and its phase at ``t`` [s from the start of the run]."""
        wall = (t + start_s) * 1e9
        for rep in reports:
            ph = sorted(rep.get("phases_ns", {}).items(), key=lambda kv: kv[1])
            for (name, t0), (_, t1) in zip(ph, ph[1:]):
                if t0 <= wall < t1:
                    return f"{rep['node']}: {name}"
        return "between visitors"

    end = stats["wall_time_s"]
    return {
        "run": {
            "late_ticks": stats["late_ticks"],
            "worst_tick_lag_ms": round(stats["worst_tick_lag_ms"], 3),
            "answers_later_than_2ms": stats["answers_later_than_2ms"],
            "latency_ms": stats["latency_ms"],
            # every sample the plant published, recorded? (the recorder at normal priority)
            "state_samples_recorded": round(len(t_state) / stats["ticks"], 4),
        },
        # power-up: the drive waits for its first command, which is no trip
        "drive_watchdog_trips_first_second": int((trips < 1.0).sum()),
        "without_visitors": phase(0.0, split),
        "with_visitors": phase(split, min(end, last_visit - start_s + 1.0)),
        "visitors": len(reports),
        "service_calls_retried": sum(len(r.get("retried", [])) for r in reports),
        "drive_watchdog_trips_during": [
            during(t) + (" (host steal)" if h else "")
            for t, h in zip(trips, trip_host)
            if t >= split
        ],
        "visitor_reports": reports,
        "realtime_threads": threads,
    }


ROWS = (
    ("late_ticks", "plant ticks missed (late by a period or more)"),
    ("stalls", "stalls (wake-ups that missed a tick)"),
    ("worst_stall_ms", "ticks missed in the worst stall"),
    ("host_steal_ms", "CPU time the host stole from this machine [ms]"),
    ("stalls_with_host_steal", "stalls with the host stealing a CPU"),
    ("worst_stall_without_host_steal_ms", "ticks missed in the worst stall without host steal"),
    ("drive_watchdog_trips", "drive-watchdog trips"),
    ("drive_watchdog_trips_with_host_steal", "drive-watchdog trips with the host stealing a CPU"),
    ("monitor_not_ok_commands", "motor commands with the monitor not OK"),
    ("fallback_targets", "pressure targets in FALLBACK"),
    ("rejected_future_stamps", "requests rejected as stamped in the future"),
)


def markdown(out: dict[str, Any]) -> str:
    """``docs/visitors_benchmark.md``, from the benchmark's JSON: per run, the two phases side
    by side."""
    m = out["machine"]
    lines = [
        "# Visitors joining a braking real-time graph",
        "",
        f"Made by `{out['command']}` from `docs/visitors_benchmark.json` ({m['cpus']} CPUs, "
        f"1-minute load {m['load_1min_at_end']:.1f} at the end). Each run: "
        f"{max(r.get('run_s', 120) for r in out['runs'].values()):.0f} s of"
        " `tests/data/visitors.yaml` in real time; in its second phase visitors "
        "(`ebooster_tools.visitor`: what the stock tools do) come one after another. `udp`: "
        "the project's transport profile (`config/dds/loopback_udp.xml`)"
        + (
            "; `shared_memory`: the same graph on Fast DDS's default shared-memory transport, "
            "for comparison."
            if "shared_memory" in out["runs"]
            else " (`--no-shared-memory-run`: no comparison run on shared memory)."
        ),
        "",
    ]
    for name, res in out["runs"].items():
        a, b, run = res["without_visitors"], res["with_visitors"], res["run"]
        lat = run["latency_ms"]
        lines += [
            f"## {name}",
            "",
            f"| figure | without visitors ({a['seconds']} s) | with {res['visitors']} "
            f"visitors ({b['seconds']} s) |",
            "|---|---|---|",
        ]
        lines += [f"| {label} | {a[k]} | {b[k]} |" for k, label in ROWS]
        lines += [
            "",
            f"Whole run: state -> motor command latency p50 {lat['p50']:.2f} ms, p99 "
            f"{lat['p99']:.2f} ms, max {lat['max']:.1f} ms; {run['answers_later_than_2ms']} "
            f"answers later than 2 ms; worst tick lag {run['worst_tick_lag_ms']:.1f} ms. "
            f"Trips during: {', '.join(res['drive_watchdog_trips_during']) or 'none'}. "
            f"/ebooster/state samples recorded: {100 * run['state_samples_recorded']:.2f} %.",
            "",
            "CPU [% of one CPU] with visitors, all threads / SCHED_FIFO threads: "
            + ", ".join(
                f"{node} {v['all']} / {v['fifo']}"
                for node, v in res["cpu_share_with_visitors"].items()
                if isinstance(v, dict)
            )
            + " (the kernel's real-time budget: "
            + f"{res['cpu_share_with_visitors']['kernel_rt_budget_percent_per_cpu']} % of each "
            + "CPU).",
            "",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--visitors", type=int, default=12)
    ap.add_argument("--quiet", type=float, default=15.0, help="[s] before the first visitor")
    ap.add_argument(
        "--no-shared-memory-run",
        action="store_true",
        help="skip the comparison run with the shared-memory transport",
    )
    ap.add_argument("--out", type=Path, default=RESULTS)
    a = ap.parse_args(argv)
    variants = [("udp", False)] + ([] if a.no_shared_memory_run else [("shared_memory", True)])
    out: dict[str, Any] = {"command": "python benchmarks/bench_visitors.py", "runs": {}}
    for name, shm in variants:
        with tempfile.TemporaryDirectory() as d:
            res = visited_run(Path(d), a.visitors, a.quiet, shared_memory=shm)
        out["runs"][name] = {k: v for k, v in res.items() if k != "visitor_reports"}
    out["machine"] = {"cpus": os.cpu_count(), "load_1min_at_end": os.getloadavg()[0]}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    a.out.with_suffix(".md").write_text(markdown(out))
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
