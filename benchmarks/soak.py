"""Soak: the real-time graph with the recorder for a long drive, with a CPU hog beside it.

    python benchmarks/soak.py [--minutes 60] [--seed 1] [--no-hog] [--keep DIR]
        [--out docs/soak_benchmark.json]

The drive is generated from ``--seed`` (:func:`drive`): the ACC follows a lead car that cruises
at random speeds between 30 and 110 km/h, slows down and stops at random (0.8-3 m/s^2, stops
of 3-15 s) and drives off again (1-2 m/s^2), so the request stream is random but always one a
real ACC could send. One busy-loop process at normal priority keeps a CPU busy throughout
(``--no-hog``: none). Every 5 s the resident set size (VmRSS) of every node is sampled, and the
host's steal (ebooster_common.realtime.StealRecorder) all along.

Figures, written to ``--out`` (JSON) and the table made from it (same name, ``.md``):
- crashes: nodes that were not alive at the end of the drive, or left a traceback in their log;
- the bag: for each 1 kHz topic with a sequence number, the samples recorded against the ones
  published (the sequence span), the largest gap, all decoded with mcap_ros2's decoder;
- RSS growth of every node [MB/h], a least-squares slope over the drive after its first minute;
- drive-watchdog trips and monitor trips, each with whether the host stole a CPU around it.

``tests/test_soak.py`` runs 2 minutes of the same and asserts what holds by construction.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from graph_run import ROOT, fifo_cpu_seconds, graph_env, log_times, wait_for_exit

from ebooster_common.realtime import StealRecorder

RESULTS = ROOT / "docs" / "soak_benchmark.json"
RSS_PERIOD = 5.0  # [s]
#: [s] around a trip in which host steal explains it (as in bench_visitors.STEAL_WINDOW)
STEAL_WINDOW = (0.1, 0.03)
SEQ_TOPICS = ("/ebooster/state",)


def drive(minutes: float, seed: int) -> dict[str, Any]:
    """The soak's scenario (a dict in the scenario file format) for ``minutes`` of driving."""
    rng = random.Random(seed)
    duration = 60.0 * minutes
    t, v = 0.0, 13.89
    points = [[0.0, v]]
    while t < duration:
        if v > 0.0 and rng.random() < 0.3:  # a stop
            decel = rng.uniform(0.8, 3.0)
            t += v / decel
            v = 0.0
            points.append([round(t, 2), 0.0])
            t += rng.uniform(3.0, 15.0)
        else:  # a new cruise speed
            target = rng.uniform(8.3, 30.6)
            rate = rng.uniform(1.0, 2.0) if target > v else rng.uniform(0.8, 2.5)
            t += abs(target - v) / rate
            v = target
            points.append([round(t, 2), round(v, 2)])
            t += rng.uniform(5.0, 40.0)
        points.append([round(t, 2), round(v, 2)])
    points = [p for p in points if p[0] < duration] + [[duration, 0.0]]
    return {
        "name": f"soak_{seed}",
        "description": f"Soak drive, seed {seed}: benchmarks/soak.py",
        "duration": duration,
        "road": {"mu": 1.0, "grade": 0.0},
        "ego": {"speed": 13.89},
        "vehicles": [{"id": 1, "gap": 30.0, "speed": points}],
        "acc": {"enabled": True, "set_speed": 33.33, "time_gap": 1.8},
        "limits": {"min_gap": 2.0},
    }


def _rss_mb(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except (FileNotFoundError, ProcessLookupError):
        return None
    return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def run(minutes: float, seed: int, hog: bool, tmp: Path, domain: int = 0) -> dict[str, Any]:
    """One soak (module docstring); returns its figures."""
    scenario, run_dir, bag = tmp / "soak.yaml", tmp / "run", tmp / "bag"
    scenario.write_text(yaml.safe_dump(drive(minutes, seed), sort_keys=False))
    env = graph_env(run_dir, domain)
    hog_proc = None
    rss: dict[str, list[tuple[float, float]]] = {}
    alive_at_end: dict[str, bool] = {}
    steal = StealRecorder().start()  # stopped in the finally clause
    try:
        if hog:
            hog_proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        stats = run_dir / "plant_stats.json"
        start = [str(ROOT / "scripts/start_graph.sh"), str(scenario), str(bag)]
        start += ["--", "-p", f"plant:stats_file:={stats}"]
        subprocess.run(start, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
        pids = {f.stem: int(f.read_text()) for f in run_dir.glob("*.pid")}
        t0 = time.monotonic()
        plant = pids["plant"]
        fifo0, fifo_t = fifo_cpu_seconds(plant), (t0, 0.0)
        while _alive(plant) and time.monotonic() - t0 < 60.0 * minutes + 120.0:
            now = time.monotonic() - t0
            fifo = fifo_cpu_seconds(plant)
            if fifo > 0.0:
                fifo_t = (time.monotonic(), fifo - fifo0)
            for node, pid in pids.items():
                mb = _rss_mb(pid)
                if mb is not None:
                    rss.setdefault(node, []).append((now, mb))
            time.sleep(RSS_PERIOD)
        finished = wait_for_exit(plant, 30.0)
        alive_at_end = {n: _alive(p) for n, p in pids.items() if n != "plant"}
        alive_at_end["plant"] = finished and "scenario done" in (
            run_dir / "logs" / "plant.log"
        ).read_text(errors="replace")
    finally:
        steal.stop()
        if hog_proc is not None:
            hog_proc.kill()
            hog_proc.wait()
        subprocess.run(
            [str(ROOT / "scripts/stop_graph.sh")], env=env, cwd=ROOT, stdout=subprocess.DEVNULL
        )
    out = _figures(run_dir, bag, rss, alive_at_end, steal, minutes, seed, hog)
    out["plant_loop_share"] = round(100.0 * fifo_t[1] / max(fifo_t[0] - t0, 1e-9), 1)
    return out


def _silent_in(stats: dict[str, Any], first: int, last: int) -> int:
    """The silent samples (seqs never published) within ``first``..``last``, from the plant's
    stats file: each stall's first silent seq and its count."""
    n = 0
    for seq, count in zip(stats["silent_from_seq"], stats["ticks_missed_there"], strict=True):
        lo, hi = max(seq, first), min(seq + count - 1, last)
        n += max(0, hi - lo + 1)
    return n


def _bag_figures(bag: Path, stats_file: Path) -> dict[str, Any]:
    """Recorded against published for each topic of SEQ_TOPICS, read with the mcap package's
    reader and mcap_ros2's decoder (the user's tools, not the project's). A sample's sequence
    number is its tick: the ticks a late wake integrated without publishing
    (ebooster_common/pacing.py) are in the span but were never published; the plant's stats
    file says which (a stall before the recorder's first sample is not in the span), else its
    last /diagnostics report counts them all (``late_ticks``)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    seqs: dict[str, list[int]] = {t: [] for t in SEQ_TOPICS}
    silent = 0
    gc_pauses: dict[str, dict[str, float]] = {}
    for f in sorted(bag.glob("*.mcap")):
        with open(f, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            topics = [*SEQ_TOPICS, "/diagnostics"]
            for _, channel, _, msg in reader.iter_decoded_messages(topics=topics):
                if channel.topic != "/diagnostics":
                    seqs[channel.topic].append(int(msg.seq))
                    continue
                for st in msg.status:
                    kv = {v.key: v.value for v in st.values}
                    if "gc_worst_ms" in kv:
                        gc_pauses[st.name.lstrip("/")] = {
                            "worst_ms": float(kv["gc_worst_ms"]),
                            "over_1ms": int(kv["gc_over_1ms"]),
                        }
                    if st.name.endswith("plant"):
                        silent = int(kv.get("late_ticks", silent))
    out: dict[str, Any] = {"silent_ticks": silent, "gc_pauses": gc_pauses}
    stats = json.loads(stats_file.read_text()) if stats_file.exists() else None
    for topic, s in seqs.items():
        if not s:
            out[topic] = {"recorded": 0, "published": None, "largest_gap": None}
            continue
        a = np.unique(np.array(s))
        gaps = np.diff(a) - 1
        if stats is not None:
            silent = _silent_in(stats, int(a[0]), int(a[-1]))
            out["silent_ticks"] = silent
        published = int(a[-1] - a[0] + 1) - silent
        out[topic] = {
            "recorded": int(a.size),
            "published": published,
            "fraction": round(float(a.size / max(published, 1)), 5),
            "largest_gap": int(gaps.max()) if gaps.size else 0,
            "gaps": int((gaps > 0).sum()),
        }
    return out


def _figures(
    run_dir: Path,
    bag: Path,
    rss: dict[str, list[tuple[float, float]]],
    alive: dict[str, bool],
    steal: StealRecorder,
    minutes: float,
    seed: int,
    hog: bool,
) -> dict[str, Any]:
    logs = run_dir / "logs"
    tracebacks = {
        f.stem: True for f in logs.glob("*.log") if "Traceback" in f.read_text(errors="replace")
    }
    growth = {}
    for node, samples in rss.items():
        pts = np.array([s for s in samples if s[0] >= 60.0] or samples)
        if len(pts) >= 3:
            slope = np.polyfit(pts[:, 0], pts[:, 1], 1)[0]  # [MB/s]
            growth[node] = {
                "mb_per_hour": round(float(slope * 3600.0), 2),
                "first_mb": round(float(pts[0, 1]), 1),
                "last_mb": round(float(pts[-1, 1]), 1),
            }

    def with_steal(times: list[float]) -> int:
        return sum(steal.stolen(t - STEAL_WINDOW[0], t + STEAL_WINDOW[1]) > 0.0 for t in times)

    trips = log_times(logs / "plant.log", "booster drive watchdog")
    monitor = log_times(logs / "pressure_controller.log", "not trusted")
    return {
        "command": "python benchmarks/soak.py",
        "minutes": minutes,
        "seed": seed,
        "hog": hog,
        "crashed": sorted(n for n, ok in alive.items() if not ok),
        "tracebacks": sorted(tracebacks),
        "bag": _bag_figures(bag, run_dir / "plant_stats.json"),
        "rss": growth,
        "drive_watchdog_trips": len(trips),
        "drive_watchdog_trips_with_host_steal": with_steal(trips),
        "monitor_trips": len(monitor),
        "host_steal_ms": round(1e3 * sum(d for _, _, d in steal.events), 1),
        "machine": {"cpus": os.cpu_count(), "load_1min_at_end": os.getloadavg()[0]},
    }


def markdown(out: dict[str, Any]) -> str:
    """The soak's table, from its JSON."""
    m = out["machine"]
    lines = [
        "# Soak",
        "",
        f"Made by `{out['command']} --minutes {out['minutes']:g} --seed {out['seed']}"
        f"{'' if out['hog'] else ' --no-hog'}` ({m['cpus']} CPUs, 1-minute load "
        f"{m['load_1min_at_end']:.1f} at the end): the real-time graph with the recorder on a "
        "random ACC drive, with a CPU hog beside it.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| nodes crashed | {', '.join(out['crashed']) or 'none'} |",
        f"| logs with a traceback | {', '.join(out['tracebacks']) or 'none'} |",
    ]
    for topic, b in out["bag"].items():
        if topic in ("silent_ticks", "gc_pauses"):
            continue
        lines.append(
            f"| {topic} recorded / published | {b['recorded']} / {b['published']} "
            f"({100 * b.get('fraction', 0):.2f} %, largest gap {b['largest_gap']}) |"
        )
    for node, g in sorted(out["rss"].items()):
        lines.append(
            f"| RSS of {node} | {g['first_mb']} -> {g['last_mb']} MB, "
            f"{g['mb_per_hour']:+.1f} MB/h |"
        )
    for node, g in sorted(out["bag"].get("gc_pauses", {}).items()):
        lines.append(
            f"| garbage-collector pauses of {node} | longest {g['worst_ms']:.2f} ms, "
            f"{g['over_1ms']} over 1 ms |"
        )
    lines += [
        f"| drive-watchdog trips (with host steal) | {out['drive_watchdog_trips']} "
        f"({out['drive_watchdog_trips_with_host_steal']}) |",
        f"| monitor trips | {out['monitor_trips']} |",
        f"| CPU time the host stole [ms] | {out['host_steal_ms']} |",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-hog", action="store_true", help="no CPU hog beside the graph")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--keep", type=Path, help="keep the run (scenario, logs, bag) in this folder")
    a = ap.parse_args(argv)
    if a.keep:
        a.keep.mkdir(parents=True, exist_ok=True)
        out = run(a.minutes, a.seed, not a.no_hog, a.keep)
    else:
        with tempfile.TemporaryDirectory() as d:
            out = run(a.minutes, a.seed, not a.no_hog, Path(d))
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    a.out.with_suffix(".md").write_text(markdown(out))
    print(markdown(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
