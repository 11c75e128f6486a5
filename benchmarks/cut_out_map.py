"""The cut-out map (issue #19's own campaign): where the ACC and the emergency brake still stop
the car before a stopped car that a cut-out reveals, over speed x mu x the ACC's time gap
(config/campaigns/cut_out_map.yaml says how the scene is built).

Runs the campaign (or resumes it: ``campaigns/cut_out_map``), then writes, per mu and time
gap, the highest speed of the grid from which the car stops with at least ``min_gap`` left (and
every slower one too), against the highest speed from which an ideal brake could: full adhesion
(mu g) from the moment of the reveal, no latency, stopping within the revealed gap. Writes
docs/campaign_cut_out.json and .md and copies the map to docs/img/campaign_cut_out_map.png.

    python benchmarks/cut_out_map.py [--scheduler tcp://HOST:8786]
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
from pathlib import Path
from typing import Any

from ebooster_tools import campaign

ROOT = Path(__file__).resolve().parents[1]
FILE = ROOT / "config/campaigns/cut_out_map.yaml"
G = 9.81
LEAD_LENGTH, SWERVE = 4.7, 2.0  # [m] as the campaign file builds the scene
D0 = 3.5  # [m] the ACC's standstill distance in the scene


def revealed(v: float, tau: float) -> float:
    """The gap [m] at which the stopped car comes into view."""
    return D0 + tau * v + LEAD_LENGTH + SWERVE


def ideal_speed(mu: float, tau: float, margin: float) -> float:
    """The highest speed [m/s] from which braking at mu g from the reveal on stops with
    ``margin`` left: v^2 / (2 mu g) = revealed(v, tau) - margin."""
    a = 2.0 * mu * G
    c = D0 + LEAD_LENGTH + SWERVE - margin
    return 0.5 * (a * tau + math.sqrt((a * tau) ** 2 + 4.0 * a * c))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scheduler")
    ap.add_argument("--out", type=Path, default=ROOT / "campaigns/cut_out_map")
    ns = ap.parse_args(argv)
    out = campaign.run_campaign(FILE, ns.out, config=ROOT / "config", scheduler=ns.scheduler)
    rows = campaign.read_results(out).to_pylist()
    margin = 0.5  # [m] the scenario's min_gap
    cells: list[dict[str, Any]] = []
    for mu in sorted({r["in.mu"] for r in rows}):
        for tau in sorted({r["in.tau"] for r in rows}):
            rs = sorted(
                (r for r in rows if r["in.mu"] == mu and r["in.tau"] == tau),
                key=lambda r: r["in.v"],
            )
            ok = [r for r in rs if r["ok.min_gap"]]
            best = 0.0
            for r in rs:  # the highest speed below which every speed passes
                if not r["ok.min_gap"]:
                    break
                best = r["in.v"]
            cells.append(
                {
                    "mu": mu,
                    "tau": tau,
                    "highest_v": best,
                    "passing": len(ok),
                    "of": len(rs),
                    "ideal_v": ideal_speed(mu, tau, margin),
                    "gap_at_highest_v": next(
                        (r["f.gap"] for r in rs if r["in.v"] == best), math.nan
                    ),
                }
            )
    res = {
        "command": "python benchmarks/cut_out_map.py",
        "campaign": str(FILE.relative_to(ROOT)),
        "variants": len(rows),
        "pass": sum(bool(r["ok.min_gap"]) for r in rows),
        "errors": sum(bool(r["error"]) for r in rows),
        "speeds": sorted({r["in.v"] for r in rows}),
        "cells": cells,
    }
    (ROOT / "docs/campaign_cut_out.json").write_text(json.dumps(res, indent=1) + "\n")
    shutil.copy(out / "img/map_0_cut_out.png", ROOT / "docs/img/campaign_cut_out_map.png")
    (ROOT / "docs/campaign_cut_out.md").write_text(markdown(res))
    print(markdown(res))
    return 0


def markdown(res: dict[str, Any]) -> str:
    speeds = res["speeds"]
    step = speeds[1] - speeds[0] if len(speeds) > 1 else 0.0
    lines = [
        "# Cut-out map: where the ACC and the emergency brake still stop",
        "",
        f"Made by `{res['command']}` (the campaign `{res['campaign']}`, {res['variants']} "
        f"variants on a grid, {res['errors']} errors; its report: "
        "`campaigns/cut_out_map/campaign_report.html`).",
        "",
        "The scene is `cut_out_stopped_car` at the speed v (ego, lead and ACC set speed), on a "
        "road of adhesion mu, with the ACC's time gap tau: the lead follows at the ACC's own "
        "gap and leaves the lane at t = 4 s, 2 m before it would reach a stopped car, so the "
        "stopped car comes into view 10.2 m + tau v ahead. A variant passes when the car stops "
        "with at least 0.5 m left (the scenario's `min_gap`); a collision fails it.",
        "",
        "![pass/fail map](img/campaign_cut_out_map.png)",
        "",
        f"Highest speed of the grid (steps of {step:g} m/s) from which the car stops, every "
        "slower speed too, against the highest speed from which an ideal brake stops with "
        "0.5 m left (mu g from the reveal on, no latency):",
        "",
        "| mu | tau [s] | highest v [m/s] | gap left there [m] | ideal [m/s] | share of ideal |",
        "|---|---|---|---|---|---|",
    ]
    for c in res["cells"]:
        share = c["highest_v"] / c["ideal_v"] if c["highest_v"] > 0 else 0.0
        hv = f"{c['highest_v']:g}" if c["highest_v"] > 0 else "none"
        gap = f"{c['gap_at_highest_v']:.1f}" if c["highest_v"] > 0 else "-"
        lines.append(
            f"| {c['mu']:g} | {c['tau']:g} | {hv} | {gap} | {c['ideal_v']:.1f} | "
            f"{100 * share:.0f} % |"
        )
    mus = sorted({c["mu"] for c in res["cells"]})
    taus = sorted({c["tau"] for c in res["cells"]})
    dry = [c for c in res["cells"] if c["mu"] == mus[-1]]
    snow = [c for c in res["cells"] if c["mu"] == mus[0]]

    def shares(tau: float) -> list[float]:
        cells = [c for c in res["cells"] if c["tau"] == tau and c["highest_v"] > 0]
        return [c["highest_v"] / c["ideal_v"] for c in cells]

    lo, hi = shares(taus[0]), shares(taus[-1])
    lines += [
        "",
        "What it shows:",
        "",
        f"- On a dry road (mu {mus[-1]:g}) the pair stops from "
        f"{min(c['highest_v'] for c in dry):g}-{max(c['highest_v'] for c in dry):g} m/s, the "
        "longer the time gap the faster (the gap at the reveal grows with tau v). On snow "
        f"(mu {mus[0]:g}) it stops from {max(c['highest_v'] for c in snow):g} m/s at most, "
        "and at the shorter time gaps from none of the grid's speeds.",
        f"- Where it stops at all, it reaches {100 * min(lo + hi):.0f}-"
        f"{100 * max(lo + hi):.0f} % of the ideal brake's speed, and the share falls as the "
        f"time gap grows (tau {taus[0]:g} s: "
        f"{100 * min(lo):.0f}-{100 * max(lo):.0f} %, tau {taus[-1]:g} s: "
        f"{100 * min(hi):.0f}-{100 * max(hi):.0f} %): the ideal brake uses the whole sight "
        "distance from the reveal on, while the emergency source's stages start at fixed times "
        "to collision (config/emergency_brake.yaml: partial braking at 1.6 s, full at 0.9 s) "
        "and the ACC brakes within its comfort envelope until then. A longer sight distance "
        "is thus used only in part; stages that start on the deceleration needed to stop, or "
        "scale with the adhesion, would use more of it.",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
