"""Run every scenario of config/scenarios offline (and on the node graph) and write the table.

    python benchmarks/scenario_table.py [--only NAME ...] [--out docs]
        [--graph [--bags bags/scenario_table] [--reuse-bags]]

For each scenario: the ROS-free closed loop (``ebooster_tools.offline.run``: plant, pressure
controller, inverse model, ACC, emergency brake, open-loop commands), its figures
(``ebooster_tools.acc_metrics``) checked against the scenario's own limits. With ``--graph``
also the real node graph in lockstep (``scripts/start_graph.sh NAME BAG --lockstep``, what
``./run.sh NAME`` runs: deterministic, ~2 min of wall time per minute of sim time on two
cores), recorded to ``<bags>/<name>/``, and the same figures from that bag (read with
``ebooster_tools.analyse.load``, computed by ``acc_metrics.bag_figures``); ``--reuse-bags``
takes the bags already in ``<bags>`` instead of running the graph again. Start it with its
own ``ROS_DOMAIN_ID`` exported when others run graphs on the machine.

Writes ``<out>/scenarios.md`` (the summary table, with ``--graph`` a second one from the bags
with each figure's difference to the offline run, then per scenario its limits with the
measured values) and one plot per scenario, ``<out>/img/scenario_<name>.png`` (the graph run
drawn over the offline one). With ``--only`` the table holds those scenarios only. Exit status
1 when a limit is broken (offline or graph). The wall time per scenario is printed; it depends
on the machine's load (the lockstep figures do not).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import graph_run  # benchmarks/graph_run.py, next to this script
import numpy as np

from acc_planner.planner import AccParams
from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_tools import acc_metrics, analyse, offline

ROOT = Path(__file__).resolve().parents[1]
#: Sim time zero of a lockstep graph run (scripts/start_graph.sh: plant epoch) [s since 1970].
LOCKSTEP_EPOCH = 1767225600.0
Figures = dict[str, acc_metrics.Figure]
SUMMARY = (
    ("gap", "min gap [m]"),
    ("time_gap", "min time gap [s]"),
    ("ttc", "min TTC [s]"),
    ("decel_2s", "peak decel 2 s [m/s^2]"),
    ("envelope_decel_ratio", "decel / ISO"),
    ("envelope_jerk_ratio", "jerk / ISO"),
    ("standstill_gap", "standstill gap [m]"),
    ("resume_time", "resume [s]"),
    ("gap_error", "gap error [m]"),
    ("speed_error", "speed error [m/s]"),
)


@dataclass
class Result:
    sc: scenario_mod.Scenario
    figs: Figures
    verdicts: list[acc_metrics.Verdict]
    graph: Figures | None = None  # from the bag of the lockstep graph run
    graph_verdicts: list[acc_metrics.Verdict] | None = None
    graph_notes: tuple[str, ...] = ()  # what went wrong in the graph run but did not stop it

    @property
    def ok(self) -> bool:
        return all(v.ok for v in self.verdicts + (self.graph_verdicts or []))


def record(name: str, bag: Path, timeout: float) -> list[str]:
    """Run scenario ``name`` on the node graph in lockstep (``graph_run.run_graph``, in the
    caller's ROS domain), recorded to ``bag`` (replaced). Returns the plant's reports of
    lockstep peers it dropped (a peer that stopped answering: the run went on without it;
    harmless only when the peer had nothing left to send)."""
    run_dir = ROOT / ".run" / "scenario_table" / name
    shutil.rmtree(bag, ignore_errors=True)
    for f in run_dir.glob("logs/*.log"):
        f.unlink()
    bag.parent.mkdir(parents=True, exist_ok=True)
    graph_run.run_graph(name, bag, run_dir, timeout, "--lockstep", env=dict(os.environ))
    log = (run_dir / "logs" / "plant.log").read_text()
    return [ln.split("]: ", 1)[-1] for ln in log.splitlines() if "lockstep peer(s) lost" in ln]


def graph_series(bag: Path) -> dict[str, dict[str, np.ndarray]]:
    """The bag's series (``analyse.load``), each topic's time in sim time [s]."""
    run = analyse.load(bag, progress=False)
    shift = run.t0 * 1e-9 - LOCKSTEP_EPOCH
    return {k: {**s, "t": s["t"] + shift} for k, s in run.series.items()}


def plot(
    sc: scenario_mod.Scenario,
    tr: offline.Trace,
    path: Path,
    graph: dict[str, dict[str, np.ndarray]] | None = None,
) -> None:
    """Speed, gap, acceleration and pressure of the offline run; the graph run (its bag)
    dotted over it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(tr.t)
    v = np.asarray(tr.speed)
    g = graph["/plant/truth"] if graph else None
    gl = {"color": "k", "ls": ":", "lw": 1.0}
    rows = 4 if sc.vehicles else 3
    fig, ax = plt.subplots(rows, 1, figsize=(9, 2.2 * rows), sharex=True)
    ax[0].plot(t, v * 3.6, label="ego")
    if sc.vehicles:
        lead = np.where(np.isfinite(tr.gap), tr.lead_speed, np.nan)
        ax[0].plot(t, np.asarray(lead) * 3.6, "--", label="lead")
    if sc.commands and not sc.acc_enabled:
        cmd = np.asarray(tr.decel_cmd)
        v_ref = v[0] - np.concatenate(([0.0], np.cumsum(0.5 * (cmd[1:] + cmd[:-1]) * np.diff(t))))
        ax[0].plot(t, v_ref * 3.6, ":", label="v_0 - integral of command")
    if g is not None:
        ax[0].plot(g["t"], g["vehicle_speed"] * 3.6, **gl, label="ego, graph")
    ax[0].set_ylabel("speed [km/h]")
    ax[0].legend(loc="best", fontsize=8)
    i = 1
    if sc.vehicles:
        gap = np.where(np.isfinite(tr.gap), tr.gap, np.nan)
        ax[1].plot(t, gap, label="gap")
        if sc.acc_enabled:
            ax[1].plot(t, 3.5 + sc.time_gap * v, ":", label=f"d_0 + {sc.time_gap:g} s x v")
        if g is not None:
            ax[1].plot(g["t"], np.where(g["gap"] == -1.0, np.nan, g["gap"]), **gl, label="graph")
        ax[1].set_ylabel("gap [m]")
        ax[1].legend(loc="best", fontsize=8)
        i = 2
    k = 50
    a_s = np.convolve(np.asarray(tr.accel), np.ones(k) / k, mode="same")
    ax[i].plot(t, a_s, label="ego accel (50 ms)")
    ax[i].plot(t, -np.asarray(tr.decel_cmd), "--", label="-decel command")
    env = acc_metrics.Envelope()
    ax[i].plot(t, -env.decel(v), "k:", lw=1, label="-ISO D(v)")
    if sc.emergency_enabled:
        ax[i].plot(t, -np.asarray(tr.decel_emergency), "r-.", label="-emergency request")
    if g is not None:
        a_g = np.convolve(g["vehicle_acceleration"], np.ones(k) / k, mode="same")
        ax[i].plot(g["t"], a_g, **{**gl, "color": "m"}, label="ego accel, graph")
    ax[i].set_ylabel("accel [m/s^2]")
    ax[i].legend(loc="best", fontsize=8)
    ax[i + 1].plot(t, np.asarray(tr.p_target) / 1e5, label="target")
    ax[i + 1].plot(t, np.asarray(tr.p_wheel) / 1e5, label="wheel FL")
    if g is not None:
        ax[i + 1].plot(g["t"], g["wheel_pressure"][:, 0] / 1e5, **gl, label="wheel FL, graph")
    ax[i + 1].set_ylabel("pressure [bar]")
    ax[i + 1].set_xlabel("t [s]")
    ax[i + 1].legend(loc="best", fontsize=8)
    for a in ax:
        a.grid(True, alpha=0.3)
    how = "offline closed loop" + ("; dotted: node graph, lockstep bag" if g is not None else "")
    fig.suptitle(f"{sc.name} ({how})")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="scenario names (default: all)")
    ap.add_argument("--config", type=Path, default=ROOT / "config")
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    ap.add_argument("--graph", action="store_true", help="also run the node graph (lockstep)")
    ap.add_argument("--bags", type=Path, default=ROOT / "bags" / "scenario_table")
    ap.add_argument("--reuse-bags", action="store_true", help="analyse the bags in --bags")
    ns = ap.parse_args(argv)
    names = ns.only or scenario_mod.names(ns.config)
    d_0 = paramspec.load(
        AccParams, ns.config / "acc_planner.yaml", "acc_planner"
    ).standstill_distance
    results = []
    for name in names:
        sc = scenario_mod.load(scenario_mod.find(name, ns.config))
        t0 = time.monotonic()
        tr = offline.run(sc, ns.config)
        wall = time.monotonic() - t0
        figs = offline.figures(sc, tr, ns.config)
        res = Result(sc, figs, acc_metrics.check(figs, sc.limits, bool(sc.vehicles)))
        timing = f"offline {wall:.0f} s"
        series = None
        if ns.graph:
            bag = ns.bags / name
            t0 = time.monotonic()
            if not ns.reuse_bags:
                res.graph_notes = tuple(record(name, bag, timeout=120.0 + 20.0 * sc.duration))
            series = graph_series(bag)
            res.graph = acc_metrics.bag_figures(series, standstill_distance=d_0)
            res.graph_verdicts = acc_metrics.check(res.graph, sc.limits, bool(sc.vehicles))
            timing += f", graph {time.monotonic() - t0:.0f} s"
        plot(sc, tr, ns.out / "img" / f"scenario_{sc.name}.png", series)
        print(f"{sc.name}: {'PASS' if res.ok else 'FAIL'} ({sc.duration:g} s sim; {timing} wall)")
        for note in res.graph_notes:
            print(f"  graph run: {note}")
        for how, vs in (("offline", res.verdicts), ("graph", res.graph_verdicts or [])):
            for v in vs:
                if not v.ok:
                    print(f"  broken ({how}): {v.key} = {v.value} ({v.sense} {v.bound:g})")
        results.append(res)
    write_table(results, ns.out / "scenarios.md")
    return 0 if all(r.ok for r in results) else 1


def _diff(graph: float, off: float) -> str:
    """graph - off to the precision the table shows ``off`` at (3 significant digits)."""
    dec = max(0, 2 - math.floor(math.log10(abs(off)))) if off else 3
    d = round(graph - off, dec)
    return "0" if d == 0 else f"{d:+.{dec}f}"


def _delta(graph: acc_metrics.Figure, off: acc_metrics.Figure) -> str:
    """``graph`` and its difference to ``off`` (the offline figure), for a table cell."""
    fmt = acc_metrics.format_figure
    if isinstance(graph, tuple) and isinstance(off, tuple):
        d = "/".join(_diff(a, b) for a, b in zip(graph, off, strict=True))
        return f"{fmt(graph)} ({d})"
    if isinstance(graph, bool) or isinstance(off, bool) or graph is None or off is None:
        return fmt(graph)
    if not (math.isfinite(graph) and math.isfinite(off)):
        return fmt(graph)
    return f"{fmt(graph)} ({_diff(graph, off)})"


def _summary(results: list[Result], graph: bool) -> list[str]:
    lines = [
        "| scenario | result | " + " | ".join(h for _, h in SUMMARY) + " |",
        "|---|---|" + "---|" * len(SUMMARY),
    ]
    for r in results:
        figs = r.graph if graph else r.figs
        assert figs is not None
        vs = r.graph_verdicts if graph else r.verdicts
        ok = all(v.ok for v in vs or [])
        if graph:
            cells = [_delta(figs.get(k), r.figs.get(k)) for k, _ in SUMMARY]
        else:
            cells = [acc_metrics.format_figure(figs.get(k)) for k, _ in SUMMARY]
        lines.append(
            f"| [{r.sc.name}](#{r.sc.name}) | {'pass' if ok else '**FAIL**'} | "
            + " | ".join(cells)
            + " |"
        )
    return lines


def write_table(results: list[Result], path: Path) -> None:
    fmt = acc_metrics.format_figure
    graph = all(r.graph is not None for r in results)
    lines = [
        "# Scenario table",
        "",
        f"Written by `python benchmarks/scenario_table.py{' --graph' if graph else ''}` "
        f"({datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}). Figures from "
        "`ebooster_tools.acc_metrics` (definitions in its docstring), checked against each "
        "scenario's own `limits:`; '-' = not applicable to the scenario. "
        "`tests/test_scenarios.py` runs the offline loop on every scenario and fails on the "
        "same limits.",
        "",
        "## Offline closed loop",
        "",
        "Every scenario of `config/scenarios/` through the ROS-free closed loop "
        "(`ebooster_tools.offline`: plant, pressure controller, inverse model, ACC planner, "
        "emergency brake, open-loop commands, in one process).",
        "",
        *_summary(results, graph=False),
        "",
    ]
    if graph:
        lines += [
            "## Node graph, from the recorded bags",
            "",
            "The same scenarios on the real node processes in lockstep (`./run.sh NAME` runs "
            "one: `scripts/start_graph.sh NAME BAG --lockstep`, deterministic), recorded to an "
            "MCAP bag; the figures are computed from the bag (`ebooster_tools.analyse.load`, "
            "`acc_metrics.bag_figures`: the same inputs as the offline run). In brackets: "
            "graph - offline. Both take one tick of transport on each 10 ms hop; on the 1 kHz "
            "hop the graph's plant applies the controller's answer 1 ms earlier than offline "
            "(README, run modes).",
            "",
            *_summary(results, graph=True),
            "",
        ]
    for r in results:
        sc, figs = r.sc, r.figs
        lines += [f"## {sc.name}", "", " ".join(sc.description.split()), ""]
        if graph:
            lines += ["| limit | bound | offline | graph | |", "|---|---|---|---|---|"]
        else:
            lines += ["| limit | bound | measured | |", "|---|---|---|---|"]
        gv = r.graph_verdicts or [None] * len(r.verdicts)
        for v, w in zip(r.verdicts, gv, strict=True):
            ok = v.ok and (w is None or w.ok)
            verdict = "pass" if ok else "**FAIL**"
            if v.key == "no_collision":
                cells = [fmt(figs.get("collision"))]
                if r.graph is not None:
                    cells.append(fmt(r.graph.get("collision")))
                lines.append(f"| no collision | - | {' | '.join(cells)} | {verdict} |")
                continue
            unit = scenario_mod.FIGURES[v.figure][0]
            op = ">=" if v.sense == "min" else "<="
            cells = ["not measured" if v.value is None else fmt(v.value)]
            if w is not None:
                cells.append("not measured" if w.value is None else fmt(w.value))
            lines.append(
                f"| {v.key} | {op} {v.bound:g} {unit} | {' | '.join(cells)} | {verdict} |"
            )
        for how, fg in (("offline", figs), ("graph", r.graph)):
            if fg is None:
                continue
            extra = [
                f"{k} {fmt(x)}"
                for k, x in fg.items()
                if x is not None
                and k != "collision"
                and not (isinstance(x, float) and math.isnan(x))
            ]
            label = f"All figures ({how})" if graph else "All figures"
            lines += ["", f"{label}: " + ", ".join(extra) + "."]
        for note in r.graph_notes:
            lines += ["", f'Graph run: the plant reported "{note}" and went on without it.']
        lines += ["", f"![{sc.name}](img/scenario_{sc.name}.png)", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())
