"""Compare two runs (e.g. before/after a change): metrics side by side with deltas, figures.

    python -m ebooster_tools.compare BAG_A BAG_B [--out reports/compare-A-vs-B] [--quiet]

Writes ``compare.json`` (A, B, B - A and relative change of every numeric metric),
``compare.png`` (speed, acceleration, pressure target and wheel pressure, I*, each with A and
B overlaid on the left and B - A on the right) and ``compare.html``. The two runs are put on
one time axis by their scenario time zero (found from /ebooster/state, see
:func:`ebooster_tools.bag.scenario_epoch`), so a regression run recorded by another recorder
start still lines up; deltas are taken on A's samples with B held (zero-order) at those times.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ebooster_tools.analyse import BAR, Run, _hold, _plt, _thin, check_bag, load, metrics
from ebooster_tools.bag import BagReader, scenario_epoch

SIGNALS = (
    ("/plant/truth", "vehicle_speed", 1.0, "speed [m/s]"),
    ("/plant/truth", "vehicle_acceleration", 1.0, "acceleration [m/s^2]"),
    ("/plant/truth", "wheel_pressure", 1.0 / BAR, "FL wheel pressure [bar]"),
    ("/ebooster/pressure_target", "pressure", 1.0 / BAR, "target pressure [bar]"),
    ("/ebooster/motor_cmd", "current_ref", 1.0, "I* [A]"),
)


def _flat(m: dict[str, Any], prefix: str = "") -> dict[str, float]:
    out: dict[str, float] = {}
    for k, v in m.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        elif isinstance(v, bool):
            out[prefix + k] = float(v)
        elif isinstance(v, int | float):
            out[prefix + k] = float(v)
    return out


def delta_table(ma: dict[str, Any], mb: dict[str, Any]) -> dict[str, dict[str, float | None]]:
    fa, fb = _flat(ma), _flat(mb)
    rows: dict[str, dict[str, float | None]] = {}
    for k in sorted(set(fa) | set(fb)):
        if k.startswith("rates_hz."):
            continue
        a, b = fa.get(k), fb.get(k)
        d = b - a if a is not None and b is not None else None
        rel = d / abs(a) if d is not None and a not in (None, 0.0) else None
        rows[k] = {"a": a, "b": b, "delta": d, "rel": rel}
    return rows


def _signal(run: Run, topic: str, f: str, shift: float) -> tuple[np.ndarray, np.ndarray] | None:
    if not run.has(topic, f):
        return None
    s = run.series[topic]
    y = s[f][:, 0] if s[f].ndim == 2 else s[f]
    return s["t"] - shift, y


def figure(ra: Run, rb: Run, sa: float, sb: float, out: Path) -> Path:
    plt = _plt()
    rows = [r for r in SIGNALS if ra.has(r[0], r[1]) or rb.has(r[0], r[1])]
    fig, ax = plt.subplots(
        max(1, len(rows)), 2, figsize=(14, 2.6 * max(1, len(rows)) + 1), squeeze=False, sharex=True
    )
    for i, (topic, f, scale, label) in enumerate(rows):
        a, b = _signal(ra, topic, f, sa), _signal(rb, topic, f, sb)
        for sig, name, style in ((a, "A", "-"), (b, "B", "--")):
            if sig is not None:
                t, y = _thin(*sig)
                ax[i, 0].plot(t, y * scale, style, lw=0.9, label=f"{name}")
        ax[i, 0].set_ylabel(label, fontsize=8)
        ax[i, 0].legend(loc="best", fontsize=8)
        if a is not None and b is not None and len(b[0]):
            d = (_hold(b[0], b[1], a[0], float("nan")) - a[1]) * scale
            d[a[0] > b[0][-1]] = np.nan  # no delta after B has ended
            t, dd = _thin(a[0], d)
            ax[i, 1].plot(t, dd, color="tab:red", lw=0.8)
            ok = np.isfinite(d)
            if ok.any():
                ax[i, 1].set_title(
                    f"B - A: rms {math.sqrt(float(np.mean(d[ok] ** 2))):.3g}, "
                    f"max |.| {float(np.abs(d[ok]).max()):.3g}",
                    fontsize=8,
                )
        ax[i, 1].set_ylabel("delta", fontsize=8)
    ax[-1, 0].set_xlabel("scenario time [s]")
    ax[-1, 1].set_xlabel("scenario time [s]")
    fig.suptitle(f"A = {ra.name}   B = {rb.name}")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    p = out / "compare.png"
    fig.savefig(p, dpi=85)
    plt.close(fig)
    return p


def _shift(bag: Path, run: Run) -> float:
    """Scenario time zero on the run's series time axis [s]."""
    with BagReader(bag) as r:
        return (scenario_epoch(r) - run.t0) * 1e-9


def compare(a: Path, b: Path, out: Path, progress: bool = True) -> dict[str, Any]:
    ra, rb = load(a, progress), load(b, progress)
    ma, mb = metrics(ra), metrics(rb)
    table = delta_table(ma, mb)
    png = figure(ra, rb, _shift(a, ra), _shift(b, rb), out)
    res = {"a": str(a), "b": str(b), "metrics": table}
    (out / "compare.json").write_text(json.dumps(res, indent=2))

    def f(x: float | None, pct: bool = False) -> str:
        if x is None:
            return "-"
        return f"{100 * x:+.1f} %" if pct else f"{x:.4g}"

    rows = "".join(
        f"<tr><td>{k}</td><td>{f(v['a'])}</td><td>{f(v['b'])}</td><td>{f(v['delta'])}</td>"
        f"<td>{f(v['rel'], True)}</td></tr>"
        for k, v in table.items()
    )
    (out / "compare.html").write_text(
        "<html><head><meta charset='utf-8'><title>compare</title></head><body>"
        f"<h1>A: {a.name} &nbsp; B: {b.name}</h1><table border='1' cellpadding='3'>"
        "<tr><th>metric</th><th>A</th><th>B</th><th>B - A</th><th>rel.</th></tr>"
        f"{rows}</table><img src='{png.name}'></body></html>"
    )
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Compare two ebooster bags")
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--quiet", action="store_true")
    ns = ap.parse_args(argv)
    for bag in (ns.a, ns.b):
        why = check_bag(bag)
        if why:
            print(why, file=sys.stderr)
            return 2
    out = ns.out or Path("reports") / f"compare-{ns.a.name}-vs-{ns.b.name}"
    try:
        res = compare(ns.a, ns.b, out, not ns.quiet)
    except (OSError, ValueError) as exc:
        print(f"compare: {exc}", file=sys.stderr)
        return 2
    print(f"  {'metric':34s} {'A':>12s} {'B':>12s} {'B - A':>12s}")
    for k, v in res["metrics"].items():
        if v["a"] is not None or v["b"] is not None:
            cells = [
                f"{x:12.4g}" if x is not None else f"{'-':>12s}"
                for x in (v["a"], v["b"], v["delta"])
            ]
            print(f"  {k:34s} {' '.join(cells)}")
    print(f"  report: {out / 'compare.html'}  plot: {out / 'compare.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
