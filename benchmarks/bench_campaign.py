"""Campaign throughput (issue #19): a campaign on a LocalCluster of this machine's cores against
one core's offline speed in the same conditions.

* one core: a sample of the campaign's variants (``--sample``, spread evenly over them) run one
  after another in this process (``ebooster_tools.campaign.run_variant``, as a worker runs
  them), half before the campaign and half after it, after a warm-up run (numba's kernels
  load); its speed in simulated seconds per wall second;
* the campaign: ``python -m ebooster_tools.campaign`` on a LocalCluster (``--workers``, default
  one per core; cluster start-up included) into a fresh folder, ``--limit`` variants of the
  campaign file (default all of them); the cluster's start (to the tasks' submission) is
  stated apart;
* efficiency = (the variants' simulated time / one core's speed / cores) / the campaign's wall
  time: 100 % is every core as fast as the one-core sample, with nothing lost to scheduling,
  transfers or Parquet; ``cpu efficiency``: the variants' CPU time / (wall time x cores).

The machine's load average (os.getloadavg) is recorded before, between and after: other
processes on the cores slow both measurements, the campaign's more (it needs every core).

    python benchmarks/bench_campaign.py [--file config/campaigns/bench_lead_brake.yaml]
        [--limit N] [--sample 12] [--workers N]     -> docs/campaign_benchmark.{json,md}
    python benchmarks/bench_campaign.py --markdown  # the .md again from the .json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from ebooster_tools import campaign, campaign_spec

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def one_core(variants: list[campaign_spec.Variant], texts: dict[str, str]) -> dict[str, float]:
    """Wall and CPU time of ``variants`` run one after another here, and their sim time."""
    w0, c0 = time.monotonic(), time.process_time()
    for v in variants:
        campaign.run_variant(v, texts)
    return {
        "variants": len(variants),
        "sim_s": sum(float(v.scenario["duration"]) for v in variants),
        "wall_s": time.monotonic() - w0,
        "cpu_s": time.process_time() - c0,
    }


def markdown(r: dict[str, Any]) -> str:
    c, s = r["campaign"], r["one_core"]
    loaded = r["load"]["max"] > 0.5 * r["cores"]
    lines = [
        "# Campaign benchmark",
        "",
        f"Made by `{r['command']}` on {r['machine']}. The campaign file "
        f"`{r['file']}` runs {c['variants']} of its {r['variants_in_file']} variants "
        f"({c['sim_s'] / c['variants']:.1f} s of simulated time each on average, "
        f"{r['duration_range'][0]:.0f}-{r['duration_range'][1]:.0f} s) on a LocalCluster of "
        f"{r['workers']} workers; one core's speed from {s['variants']} of the same variants "
        "run one after another in one process, half before and half after the campaign.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| one core: simulated s per wall s | {s['speed']:.1f} (CPU share of the core "
        f"{s['cpu_s'] / s['wall_s']:.2f}) |",
        f"| campaign wall time | {c['wall_s']:.0f} s ({c['variants'] / c['wall_s']:.2f} "
        f"variants/s), {c['start_s']:.0f} s of it the cluster's start |",
        f"| ideal: sim time / one core's speed / {r['cores']} cores | {r['ideal_wall_s']:.0f} s |",
        f"| **efficiency** (ideal / wall) | **{100 * r['efficiency']:.0f} %** (goal 90 %); "
        f"after the start {100 * r['efficiency_after_start']:.0f} % |",
        f"| CPU efficiency: variants' CPU / ((wall - start) x cores) | "
        f"{100 * r['cpu_efficiency']:.0f} % |",
        f"| CPU per simulated second: one core / the workers | "
        f"{1e3 * s['cpu_s'] / s['sim_s']:.1f} ms / {1e3 * c['cpu_s'] / c['sim_s']:.1f} ms |",
        f"| load average (1 min) before / between / after | {r['load']['before']:.2f} / "
        f"{r['load']['between']:.2f} / {r['load']['after']:.2f} |",
        "",
    ]
    if loaded:
        lines += [
            f"The machine was loaded by other processes (load average up to "
            f"{r['load']['max']:.1f} on {r['cores']} cores): the one-core sample and the "
            "campaign competed with them for the cores, the campaign (which needs all of them) "
            "the more. The efficiency measured under that load is lower than on a quiet "
            "machine; the CPU efficiency says how much of the cores' time the workers got and "
            "spent in the variants, and the CPU per simulated second whether a variant costs "
            "a worker more than it costs one core alone (scheduling, transfers and Parquet "
            "run outside the variants' CPU time, in the client and the scheduler).",
            "",
        ]
    if c["variants"] < r["variants_in_file"]:
        lines += [
            f"Run with `--limit {c['variants']}`: {c['variants']} of the campaign's "
            f"{r['variants_in_file']} variants (the script runs them all without it).",
            "",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--file", type=Path, default=ROOT / "config/campaigns/bench_lead_brake.yaml")
    ap.add_argument("--limit", type=int, help="run this many of the campaign's variants")
    ap.add_argument("--sample", type=int, default=12, help="variants of the one-core sample")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--config", type=Path, default=ROOT / "config")
    ap.add_argument("--out", type=Path, default=DOCS)
    ap.add_argument("--markdown", action="store_true", help="rewrite the .md from the .json")
    ns = ap.parse_args(argv)
    if ns.markdown:
        res = json.loads((ns.out / "campaign_benchmark.json").read_text())
        (ns.out / "campaign_benchmark.md").write_text(markdown(res))
        return 0
    if ns.sample < 2 or ns.workers < 1 or (ns.limit is not None and ns.limit < 1):
        ap.error("--sample must be >= 2, --workers and --limit >= 1")
    camp = campaign_spec.load(ns.file, ns.config)
    variants = camp.variants()
    run = variants[: ns.limit] if ns.limit else variants
    texts = campaign.config_texts(ns.config)
    step = max(1, len(run) // ns.sample)
    sample = run[::step][: ns.sample]
    load0 = os.getloadavg()[0]
    campaign.run_variant(sample[0], texts)  # warm-up: the kernels load
    first = one_core(sample[: len(sample) // 2], texts)
    load1 = os.getloadavg()[0]
    timing: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        out = campaign.run_campaign(
            ns.file,
            Path(tmp) / "out",
            config=ns.config,
            workers=ns.workers,
            limit=ns.limit,
            report=False,
            timing=timing,
        )
        table = campaign.read_results(out)
    wall, start = timing["wall_s"], timing["start_s"]
    load2 = os.getloadavg()[0]
    second = one_core(sample[len(sample) // 2 :], texts)
    load3 = os.getloadavg()[0]
    s = {k: first[k] + second[k] for k in first}
    s["speed"] = s["sim_s"] / s["wall_s"]
    sim = sum(float(v.scenario["duration"]) for v in run)
    cpu = sum(table.column("cpu_s").to_pylist())
    errors = sum(bool(e) for e in table.column("error").to_pylist())
    cores = os.cpu_count() or 1
    ideal = sim / s["speed"] / cores
    loads = [load0, load1, load2, load3]
    res: dict[str, Any] = {
        "command": shlex.join(["python", "benchmarks/bench_campaign.py", *(argv or sys.argv[1:])]),
        "machine": f"{platform.machine()}, {cores} cores, Python {platform.python_version()}",
        "file": str(ns.file.resolve().relative_to(ROOT)),
        "variants_in_file": len(variants),
        "duration_range": [
            min(float(v.scenario["duration"]) for v in run),
            max(float(v.scenario["duration"]) for v in run),
        ],
        "cores": cores,
        "workers": ns.workers,
        "one_core": s,
        "campaign": {
            "variants": table.num_rows,
            "errors": errors,
            "sim_s": sim,
            "wall_s": wall,
            "start_s": start,
            "cpu_s": cpu,
        },
        "ideal_wall_s": ideal,
        "efficiency": ideal / wall,
        "efficiency_after_start": ideal / (wall - start),
        "cpu_efficiency": cpu / ((wall - start) * cores),
        "load": {
            "before": load0,
            "between": (load1 + load2) / 2,
            "after": load3,
            "max": max(loads),
            "samples": loads,
        },
    }
    ns.out.mkdir(parents=True, exist_ok=True)
    (ns.out / "campaign_benchmark.json").write_text(json.dumps(res, indent=1) + "\n")
    (ns.out / "campaign_benchmark.md").write_text(markdown(res))
    print(markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
