"""Visitors joining a braking real-time graph: the brake's figures with and without them.

    python benchmarks/bench_visitors.py [--visitors N] [--quiet S] [--no-shared-memory-run]

A real-time run of ``tests/data/visitors.yaml`` (120 s: the ACC follows a lead that brakes and
speeds up again every 15 s). For the first ``--quiet`` seconds nobody visits; then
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
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from graph_run import ROOT, graph_env, wait_for_exit

SCENARIO = ROOT / "tests" / "data" / "visitors.yaml"
RESULTS = ROOT / "docs" / "visitors_benchmark.json"
#: What scripts/env.sh sets for the project's processes that a stock shell has not.
STOCK_UNSET = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_BUILTIN_TRANSPORTS")
#: The graph's processes whose threads are checked (the 1 kHz pair under SCHED_FIFO).
LOOP_NODES = ("plant", "pressure_controller")


def _count_lines(log: Path, text: str) -> list[float]:
    """The wall times [s since the epoch] of the log lines holding ``text`` (rclpy's
    ``[LEVEL] [time] [node]: ...`` format)."""
    out = []
    if not log.exists():
        return out
    for line in log.read_text(errors="replace").splitlines():
        if text in line:
            try:
                out.append(float(line.split("[", 2)[2].split("]", 1)[0]))
            except (IndexError, ValueError):
                out.append(float("nan"))
    return out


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
    try:
        subprocess.run(start, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
        plant_pid = int((run_dir / "plant.pid").read_text())
        time.sleep(quiet)
        for node in LOOP_NODES:
            pid = int((run_dir / f"{node}.pid").read_text())
            threads[node] = [
                f"{t.name}:{'FIFO' if t.policy == os.SCHED_FIFO else t.policy}:{t.priority}"
                for t in thread_scheduling(pid)
                if t.policy != os.SCHED_OTHER
            ]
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
        if not wait_for_exit(plant_pid, 180.0):
            raise TimeoutError("the plant did not finish the scenario")
    finally:
        subprocess.run(
            [str(ROOT / "scripts/stop_graph.sh")], env=env, cwd=ROOT, stdout=subprocess.DEVNULL
        )
    return _figures(run_dir, bag, stats, reports, threads, first_visit, last_visit)


def _figures(
    run_dir: Path,
    bag: Path,
    stats_file: Path,
    reports: list[dict[str, Any]],
    threads: dict[str, list[str]],
    first_visit: float,
    last_visit: float,
) -> dict[str, Any]:
    from ebooster_msgs.msg import MotorCommand, PressureTarget

    from ebooster_tools.bag import BagReader

    stats = json.loads(stats_file.read_text())
    start_s = stats["start_ns"] * 1e-9
    split = first_visit - start_s  # [s from the start of the run]
    at = np.array(stats["late_ticks_at_s"])
    missed = np.array(stats["ticks_missed_there"])
    logs = run_dir / "logs"
    trips = np.array(_count_lines(logs / "plant.log", "booster drive watchdog")) - start_s
    future = np.array(_count_lines(logs / "inverse_model.log", "in the future")) - start_s
    with BagReader(bag) as r:
        data = r.read(
            {"/ebooster/motor_cmd": ["monitor_level"], "/ebooster/pressure_target": ["mode"]}
        )
    t_cmd, cmd = data["/ebooster/motor_cmd"]
    t_tgt, tgt = data["/ebooster/pressure_target"]
    # bag log times are on the graph clock, which starts at the run's wall-clock start
    t_cmd = t_cmd * 1e-9 - start_s
    t_tgt = t_tgt * 1e-9 - start_s
    monitor = t_cmd[cmd["monitor_level"] != MotorCommand.MONITOR_OK]
    fallback = t_tgt[tgt["mode"] == PressureTarget.MODE_FALLBACK]

    def phase(lo: float, hi: float) -> dict[str, Any]:
        sel = (at >= lo) & (at < hi)
        return {
            "seconds": round(hi - lo, 1),
            "late_ticks": int(missed[sel].sum()),
            "stalls": int(sel.sum()),
            "worst_stall_ms": float(missed[sel].max()) if sel.any() else 0.0,
            "drive_watchdog_trips": int(((trips >= lo) & (trips < hi)).sum()),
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
        },
        # power-up: the drive waits for its first command, which is no trip
        "drive_watchdog_trips_first_second": int((trips < 1.0).sum()),
        "without_visitors": phase(0.0, split),
        "with_visitors": phase(split, min(end, last_visit - start_s + 1.0)),
        "visitors": len(reports),
        "service_calls_retried": sum(len(r.get("retried", [])) for r in reports),
        "drive_watchdog_trips_during": [during(t) for t in trips if t >= split],
        "visitor_reports": reports,
        "realtime_threads": threads,
    }


ROWS = (
    ("late_ticks", "plant ticks missed (late by a period or more)"),
    ("stalls", "stalls (wake-ups that missed a tick)"),
    ("worst_stall_ms", "ticks missed in the worst stall"),
    ("drive_watchdog_trips", "drive-watchdog trips"),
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
        f"1-minute load {m['load_1min_at_end']:.1f} at the end). Each run: 120 s of "
        "`tests/data/visitors.yaml` in real time; in its second phase visitors "
        "(`ebooster_tools.visitor`: what the stock tools do) come one after another. `udp`: "
        "the project's transport profile (`config/dds/loopback_udp.xml`); `shared_memory`: the "
        "same graph on Fast DDS's default shared-memory transport, for comparison.",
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
            f"Trips during: {', '.join(res['drive_watchdog_trips_during']) or 'none'}.",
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
