"""Run every scenario of config/scenarios offline and write the scenario table.

    python benchmarks/scenario_table.py [--only NAME ...] [--out docs]

For each scenario: the ROS-free closed loop (``ebooster_tools.offline.run``: plant, pressure
controller, inverse model, ACC, emergency brake, open-loop commands), its figures
(``ebooster_tools.acc_metrics``) checked against the scenario's own limits. Writes
``<out>/scenarios.md`` (a summary table, then per scenario its limits with the measured values)
and one plot per scenario, ``<out>/img/scenario_<name>.png``. With ``--only`` the table holds
those scenarios only. Exit status 1 when a limit is broken. The wall time per scenario is
printed; it depends on the machine's load and is no benchmark of the plant.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ebooster_common import scenario as scenario_mod
from ebooster_tools import acc_metrics, offline

ROOT = Path(__file__).resolve().parents[1]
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


def plot(sc: scenario_mod.Scenario, tr: offline.Trace, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(tr.t)
    v = np.asarray(tr.speed)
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
    ax[0].set_ylabel("speed [km/h]")
    ax[0].legend(loc="best", fontsize=8)
    i = 1
    if sc.vehicles:
        gap = np.where(np.isfinite(tr.gap), tr.gap, np.nan)
        ax[1].plot(t, gap, label="gap")
        if sc.acc_enabled:
            ax[1].plot(t, 3.5 + sc.time_gap * v, ":", label=f"d_0 + {sc.time_gap:g} s x v")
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
    ax[i].set_ylabel("accel [m/s^2]")
    ax[i].legend(loc="best", fontsize=8)
    ax[i + 1].plot(t, np.asarray(tr.p_target) / 1e5, label="target")
    ax[i + 1].plot(t, np.asarray(tr.p_wheel) / 1e5, label="wheel FL")
    ax[i + 1].set_ylabel("pressure [bar]")
    ax[i + 1].set_xlabel("t [s]")
    ax[i + 1].legend(loc="best", fontsize=8)
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(f"{sc.name} (offline closed loop)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="scenario names (default: all)")
    ap.add_argument("--config", type=Path, default=ROOT / "config")
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    ns = ap.parse_args(argv)
    names = ns.only or scenario_mod.names(ns.config)
    results = []
    for name in names:
        sc = scenario_mod.load(scenario_mod.find(name, ns.config))
        t0 = time.monotonic()
        tr = offline.run(sc, ns.config)
        wall = time.monotonic() - t0
        figs = offline.figures(sc, tr, ns.config)
        verdicts = acc_metrics.check(figs, sc.limits, bool(sc.vehicles))
        ok = all(v.ok for v in verdicts)
        plot(sc, tr, ns.out / "img" / f"scenario_{sc.name}.png")
        print(
            f"{sc.name}: {'PASS' if ok else 'FAIL'} ({sc.duration:g} s sim in {wall:.0f} s wall)"
        )
        for v in verdicts:
            if not v.ok:
                print(f"  broken: {v.key} = {v.value} ({v.sense} {v.bound:g})")
        results.append((sc, figs, verdicts, ok))
    write_table(results, ns.out / "scenarios.md")
    return 0 if all(r[3] for r in results) else 1


def write_table(
    results: list[
        tuple[
            scenario_mod.Scenario, dict[str, acc_metrics.Figure], list[acc_metrics.Verdict], bool
        ]
    ],
    path: Path,
) -> None:
    fmt = acc_metrics.format_figure
    lines = [
        "# Scenario table",
        "",
        "Written by `python benchmarks/scenario_table.py` "
        f"({datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}): every scenario of "
        "`config/scenarios/` through the ROS-free closed loop (`ebooster_tools.offline`: "
        "plant, pressure controller, inverse model, ACC planner, emergency brake, open-loop "
        "commands), figures from `ebooster_tools.acc_metrics` (definitions in its docstring), "
        "checked against each scenario's own `limits:`. `tests/test_scenarios.py` runs the "
        "same loop and fails on the same limits. '-' = not applicable to the scenario.",
        "",
        "| scenario | result | " + " | ".join(h for _, h in SUMMARY) + " |",
        "|---|---|" + "---|" * len(SUMMARY),
    ]
    for sc, figs, _, ok in results:
        cells = [fmt(figs.get(k)) for k, _ in SUMMARY]
        lines.append(
            f"| [{sc.name}](#{sc.name}) | {'pass' if ok else '**FAIL**'} | "
            + " | ".join(cells)
            + " |"
        )
    lines.append("")
    for sc, figs, verdicts, _ in results:
        lines += [f"## {sc.name}", "", " ".join(sc.description.split()), ""]
        lines += ["| limit | bound | measured | |", "|---|---|---|---|"]
        for v in verdicts:
            if v.key == "no_collision":
                lines.append(
                    f"| no collision | - | {fmt(figs.get('collision'))} | "
                    f"{'pass' if v.ok else '**FAIL**'} |"
                )
                continue
            unit = scenario_mod.FIGURES[v.figure][0]
            op = ">=" if v.sense == "min" else "<="
            val = "not measured" if v.value is None else fmt(v.value)
            lines.append(
                f"| {v.key} | {op} {v.bound:g} {unit} | {val} | {'pass' if v.ok else '**FAIL**'} |"
            )
        extra = [
            f"{k} {fmt(x)}"
            for k, x in figs.items()
            if x is not None and k != "collision" and not (isinstance(x, float) and math.isnan(x))
        ]
        lines += ["", "All figures: " + ", ".join(extra) + ".", ""]
        lines += [f"![{sc.name}](img/scenario_{sc.name}.png)", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())
