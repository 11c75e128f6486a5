"""Real-time figures of the node graph at 1 kHz on this machine (issue #8), while recording.

1. A bare rclpy ping-pong (benchmarks/pingpong.py) with the loop's message types and QoS, at
   the loop's scheduling (SCHED_FIFO where allowed): the floor that DDS + rclpy put under any
   Python node pair here, once with rclpy's executor on both sides and once with the lean
   loop (node_tools.LeanSpinner) the graph's nodes use.
2. The whole graph in real time (scripts/start_graph.sh, recorder on) on a scenario: the
   latency from each /ebooster/state sample to the /ebooster/motor_cmd that answers it, measured
   by the plant (publication -> answer taken, wall clock), the answers later than 2 ms, the
   plant's late ticks, and the CPU use of every node process.

    python benchmarks/bench_latency.py [--scenario full_speed_acc] [--ping-seconds 10]
    EBOOSTER_LOOP_CPUS=1 python benchmarks/bench_latency.py    (the pair pinned, start_graph.sh)

Prints a markdown table (record it in the README with the machine). Takes the scenario's
duration plus about 30 s.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ebooster_common import scenario as scenario_mod

ROOT = Path(__file__).resolve().parents[1]
NODES = ("plant", "pressure_controller", "inverse_model", "acc_planner", "recorder")
TICK_S = os.sysconf("SC_CLK_TCK")
#: benchmarks/pingpong.py's two modes, run back to back.
PING_MODES = ("executor", "lean")


def _loads(load: tuple[float, float, float]) -> str:
    return " ".join(f"{x:.2f}" for x in load)


def _latency(result: dict[str, object]) -> dict[str, float]:
    lat = result["latency_ms"]
    assert isinstance(lat, dict)
    return lat


def cpu_seconds(pid: int) -> float | None:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return None
    return (int(fields[11]) + int(fields[12])) / TICK_S  # utime + stime


def rt_prefix(env: dict[str, str]) -> list[str]:
    """``chrt -f N``: the scheduling start_graph.sh gives the graph's 1 kHz loop, where the user
    may (EBOOSTER_RT_PRIORITY, default 20; 0 or no right: normal scheduling)."""
    prio = env.get("EBOOSTER_RT_PRIORITY", "20")
    if prio in ("", "0") or subprocess.run(["chrt", "-f", prio, "true"]).returncode != 0:
        return []
    return ["chrt", "-f", prio]


def run_pingpong(seconds: float, env: dict[str, str], mode: str) -> dict[str, object]:
    script = str(ROOT / "benchmarks/pingpong.py")
    pre = rt_prefix(env)  # the graph loop's priority (not its pinning): a fair floor
    pong = subprocess.Popen([*pre, sys.executable, script, "pong", mode], env=env)
    try:
        out = subprocess.run(
            [*pre, sys.executable, script, "ping", str(seconds), mode],
            env=env,
            check=True,
            capture_output=True,
            text=True,
            timeout=seconds + 60,
        )
    finally:
        pong.terminate()
        pong.wait(timeout=10)
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def start_probes(seconds: float, env: dict[str, str], tmp: Path) -> list[subprocess.Popen[bytes]]:
    """benchmarks/wakeup_probe.py for ``seconds`` on each CPU (pinned), 10 above the loop's
    SCHED_FIFO priority: it preempts the graph, so its late wake-ups are the machine's own (a
    kernel path of another process that this kernel does not preempt, the hypervisor), not
    the graph's work. Writes probe-CPU.json into ``tmp``."""
    pre = rt_prefix(env)
    if pre:
        pre = ["chrt", "-f", str(int(pre[-1]) + 10)]
    procs = []
    for cpu in sorted(os.sched_getaffinity(0)):
        out = tmp / f"probe-{cpu}.json"
        probe = [sys.executable, str(ROOT / "benchmarks/wakeup_probe.py"), str(seconds), str(out)]
        procs.append(subprocess.Popen(["taskset", "-c", str(cpu), *pre, *probe], env=env))
    return procs


def coincident(at_s: list[float], stalls_s: list[float], window: float = 0.005) -> int:
    """How many of the events ``at_s`` fall within ``window`` [s] of a probe stall."""
    return sum(1 for t in at_s if any(abs(t - u) <= window for u in stalls_s))


def run_graph(scenario: str, env: dict[str, str], tmp: Path) -> dict[str, object]:
    run_dir = tmp / "run"
    env = dict(env, EBOOSTER_RUN_DIR=str(run_dir))
    stats = tmp / "timing.json"
    try:
        subprocess.run(
            [
                str(ROOT / "scripts/start_graph.sh"),
                scenario,
                str(tmp / "bag"),
                "--",
                "-p",
                f"plant:stats_file:={stats}",
            ],
            check=True,
            env=env,
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
        )
        pids = {
            n: int((run_dir / f"{n}.pid").read_text())
            for n in NODES
            if (run_dir / f"{n}.pid").exists()
        }
        t0 = time.monotonic()
        c0 = {n: cpu_seconds(p) for n, p in pids.items()}
        last = dict(c0)
        t_last = t0
        while cpu_seconds(pids["plant"]) is not None:
            for n, p in pids.items():
                c = cpu_seconds(p)
                if c is not None:
                    last[n] = c
            t_last = time.monotonic()
            time.sleep(0.5)
    finally:
        subprocess.run(
            [str(ROOT / "scripts/stop_graph.sh")], env=env, cwd=ROOT, stdout=subprocess.DEVNULL
        )
    wall = max(t_last - t0, 1e-9)
    cpu = {n: 100.0 * ((last[n] or 0.0) - (c0[n] or 0.0)) / wall for n in pids}
    result = dict(json.loads(stats.read_text()))
    result["cpu_percent"] = cpu
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="full_speed_acc")
    ap.add_argument("--ping-seconds", type=float, default=10.0)
    ap.add_argument(
        "--domain",
        type=int,
        default=int(os.environ.get("EBOOSTER_GRAPH_DOMAIN", "0")),
        help="ROS domain of the runs (default: EBOOSTER_GRAPH_DOMAIN, else a random 160-200)",
    )
    ap.add_argument(
        "--probe",
        action="store_true",
        help="run benchmarks/wakeup_probe.py next to the graph: the machine's own late wake-ups",
    )
    ap.add_argument("--stats-out", type=Path, help="also keep the plant's timing JSON here")
    ap.add_argument("--logs-out", type=Path, help="also keep the graph's node logs here")
    ns = ap.parse_args(argv)
    env = dict(os.environ, ROS_DOMAIN_ID=str(ns.domain or random.randint(160, 200)))
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="ebooster-latency-") as d:
        pps = {m: run_pingpong(ns.ping_seconds, env, m) for m in PING_MODES}
        duration = scenario_mod.load(scenario_mod.find(ns.scenario, ROOT / "config")).duration
        probes = start_probes(duration + 15.0, env, Path(d)) if ns.probe else []
        g = run_graph(ns.scenario, env, Path(d))
        for pr in probes:
            pr.wait(timeout=duration + 60.0)
        if probes:
            g["probe"] = {
                f.stem.split("-")[1]: json.loads(f.read_text())
                for f in sorted(Path(d).glob("probe-*.json"))
            }
        if ns.logs_out:
            shutil.copytree(Path(d) / "run/logs", ns.logs_out, dirs_exist_ok=True)
    if ns.stats_out:
        ns.stats_out.write_text(json.dumps(g, indent=1))
    load1 = os.getloadavg()
    cols = [*(pps[m] for m in PING_MODES), g]
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}; load average (1, 5, 15 min) "
        f"{_loads(load0)} before, {_loads(load1)} after"
    )
    print(f"graph: {ns.scenario}, {g['sim_time_s']:.0f} s of sim time in {g['wall_time_s']:.1f} s")
    pinned = env.get("EBOOSTER_LOOP_CPUS", "")
    print(f"1 kHz pair on CPUs {pinned}, the other nodes on the rest" if pinned else "no pinning")
    print()
    print(
        "| figure | ping-pong, rclpy executor | ping-pong, lean loop "
        "| graph (state -> motor_cmd) | goal |"
    )
    print("|---|---|---|---|---|")
    for q in ("p50", "p99", "max"):
        vals = " | ".join(f"{_latency(c)[q]:.3f}" for c in cols)
        print(f"| latency {q} [ms] | {vals} | {'<= 1' if q == 'p99' else '-'} |")
    vals = " | ".join(f"{c['answers_later_than_2ms']} of {c['answered']}" for c in cols)
    print(f"| answers later than 2 ms | {vals} | 0 |")
    vals = " | ".join(str(int(pps[m]["sent"]) - int(pps[m]["answered"])) for m in PING_MODES)
    flight = g.get("in_flight_at_end", 0)
    print(
        f"| unanswered samples | {vals} | {g['unanswered']} (+{flight} in flight at the end) | 0 |"
    )
    print(
        f"| plant ticks later than one period | - | - | {g['late_ticks']} "
        f"(worst {g['worst_tick_lag_ms']:.2f} ms) | 0 |"
    )
    for what, key in (
        ("late answers", "late_answers_at_s"),
        ("unanswered samples", "unanswered_at_s"),
        ("late ticks", "late_ticks_at_s"),
    ):
        at = g.get(key) or []
        assert isinstance(at, list)
        shown = ", ".join(f"{t:.3f}" for t in at[:20]) + (" ..." if len(at) > 20 else "")
        print(f"\n{what} at [s from the start]: {shown or 'none'}")
    probed = g.get("probe")
    if isinstance(probed, dict):
        start_ns = int(str(g["start_ns"]))
        stalls: list[float] = []
        print()
        for cpu, pr in probed.items():
            at = [(t - start_ns) * 1e-9 for t in pr["later_than_2ms_at_ns"]]
            during = [t for t in at if 0.0 <= t <= float(g["wall_time_s"])]  # type: ignore[arg-type]
            stalls += during
            lat = pr["late_ms"]
            print(
                f"probe on CPU {cpu} (1 kHz sleep loop above the loop's priority): lateness p50 "
                f"{lat['p50']:.3f}, p99 {lat['p99']:.3f}, max {lat['max']:.2f} ms; later than "
                f"2 ms {len(at)} times, {len(during)} during the run"
                + (f" (at {', '.join(f'{t:.3f}' for t in during[:10])} s)" if during else "")
            )
        for what, key in (
            ("late answers", "late_answers_at_s"),
            ("late ticks", "late_ticks_at_s"),
        ):
            at = g.get(key) or []
            assert isinstance(at, list)
            print(
                f"{what} within 5 ms of a probe's late wake-up: "
                f"{coincident(at, stalls)} of {len(at)}"
            )
    cpu = g["cpu_percent"]
    assert isinstance(cpu, dict)
    print()
    print("| node | CPU [% of one core] |")
    print("|---|---|")
    for n, c in cpu.items():
        print(f"| {n} | {c:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
