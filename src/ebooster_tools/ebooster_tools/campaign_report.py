"""The report of a campaign's results (ebooster_tools.campaign): ``DIR/campaign_report.html``
with its plots in ``DIR/img/``.

* pass rate per scenario entry and per limit (tables and bars);
* the figures' distributions, per entry: a histogram of each figure that varies, its limits
  drawn in;
* the worst variants: errors first, then by the number of limits failed, then by the worst
  margin (how far the figure is inside (+) or past (-) its bound, relative to the bound, at
  least 0.1 of it), each with the command that reruns it alone on the node graph and writes
  its bag (``python -m ebooster_tools.campaign rerun DIR ID``);
* pass/fail maps over two inputs (the campaign's ``report.maps``; by default each entry's
  first two sampled inputs): on a grid the share of its variants that pass in each cell (seeds
  and the other inputs pooled), otherwise a point per variant.
"""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ebooster_common import scenario as scenario_mod
from ebooster_tools.campaign_spec import Campaign, Entry, MapSpec


def _rows(t: pa.Table) -> list[dict[str, Any]]:
    return list(t.to_pylist())


def margin(row: dict[str, Any], key: str, bound: float) -> float:
    """How far a limit's figure is inside (+) or past (-) its bound, relative to the bound
    (at least 0.1); NaN where it was not measured."""
    if key == "no_collision":
        return -1.0 if row.get("f.collision") else 1.0
    fig, sense = scenario_mod.limit_figure(key)
    val = row.get(f"f.{fig}")
    if val is None:
        val = row.get(f"f.{fig}_{'min' if sense == 'min' else 'max'}")
    if val is None or (isinstance(val, float) and math.isnan(val)):
        return math.nan
    m = float(val) - bound if sense == "min" else bound - float(val)
    return m / max(abs(bound), 0.1)


def _limits(camp: Campaign) -> dict[str, dict[str, float]]:
    """Each entry's limits (from its base scenario and its ``set``), by entry name."""
    out: dict[str, dict[str, float]] = {}
    for e in camp.entries:
        lim = dict((e.base.get("limits") or {}).items())
        for path, value in e.set.items():
            if path.startswith("limits.") and not isinstance(value, str):
                lim[path.split(".", 1)[1]] = value
        out[e.name] = {str(k): float(v) for k, v in lim.items()}
    return out


def _inputs(e: Entry, camp: Campaign) -> list[str]:
    """The entry's sampled inputs that vary (column names without ``in.``)."""
    names = [d.name for d in (*e.parameters, *camp.spread, *camp.plant)]
    dims = {d.name: d for d in (*e.parameters, *camp.spread, *camp.plant)}
    out = [n for n in names if len(dims[n].values) != 1]
    if any(len(t.values) != 1 for _, t in camp.faults):
        out.append("fault_t")
    return out


def _column_of(name: str) -> str:
    return name if name in ("fault_t", "seed") else f"in.{name}"


def write(out: Path, camp: Campaign, table: pa.Table) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    img = out / "img"
    img.mkdir(parents=True, exist_ok=True)
    rows = _rows(table)
    limits = _limits(camp)
    parts: list[str] = []
    n = len(rows)
    n_pass = sum(bool(r["pass"]) for r in rows)
    n_err = sum(bool(r["error"]) for r in rows)
    cpu = sum(float(r["cpu_s"]) for r in rows)
    parts.append(
        f"<p>{html.escape(camp.description)}</p><p>{n} variants ({camp.method} sampling, "
        f"seeds {', '.join(map(str, camp.seeds))}): <b>{n_pass} pass</b> every limit "
        f"({100 * n_pass / max(1, n):.1f} %), {n - n_pass} fail, {n_err} could not run. "
        f"CPU time of the runs: {cpu:.0f} s.</p>"
    )

    # --- pass rates ------------------------------------------------------------------------
    by_entry: dict[str, list[dict[str, Any]]] = {e.name: [] for e in camp.entries}
    for r in rows:
        by_entry.setdefault(r["scenario"], []).append(r)
    trs = []
    labels, rates = [], []
    for name, rs in by_entry.items():
        k = sum(bool(r["pass"]) for r in rs)
        trs.append(
            f"<tr><td>{html.escape(name)}</td><td>{len(rs)}</td><td>{k}</td>"
            f"<td>{100 * k / max(1, len(rs)):.1f} %</td></tr>"
        )
        labels.append(name)
        rates.append(100 * k / max(1, len(rs)))
    parts.append(
        "<h2>Pass rate per scenario</h2><table border='1' cellpadding='3'><tr><th>scenario</th>"
        "<th>variants</th><th>pass</th><th>rate</th></tr>" + "".join(trs) + "</table>"
    )
    lim_rows, lim_labels, lim_rates = [], [], []
    for name, rs in by_entry.items():
        keys = ["no_collision", *limits.get(name, {})]
        for key in keys:
            vals = [r.get(f"ok.{key}") for r in rs]
            have = [v for v in vals if v is not None]
            if not have:
                continue
            k = sum(bool(v) for v in have)
            bound = "" if key == "no_collision" else f"{limits[name][key]:g}"
            lim_rows.append(
                f"<tr><td>{html.escape(name)}</td><td>{key}</td><td>{bound}</td>"
                f"<td>{len(have)}</td><td>{k}</td><td>{100 * k / len(have):.1f} %</td></tr>"
            )
            lim_labels.append(f"{name}: {key}" if len(by_entry) > 1 else key)
            lim_rates.append(100 * k / len(have))
    parts.append(
        "<h2>Pass rate per limit</h2><table border='1' cellpadding='3'><tr><th>scenario</th>"
        "<th>limit</th><th>bound</th><th>variants</th><th>pass</th><th>rate</th></tr>"
        + "".join(lim_rows)
        + "</table>"
    )
    fig, axes = plt.subplots(
        1, 2, figsize=(12, max(2.5, 0.35 * max(len(labels), len(lim_labels)) + 1))
    )
    for ax, lab, rate, title in (
        (axes[0], labels, rates, "pass rate per scenario"),
        (axes[1], lim_labels, lim_rates, "pass rate per limit"),
    ):
        ax.barh(
            range(len(lab)), rate, color=["tab:green" if x >= 100 else "tab:red" for x in rate]
        )
        ax.set_yticks(range(len(lab)), lab, fontsize=8)
        ax.set_xlim(0, 100)
        ax.set_xlabel("%")
        ax.set_title(title)
        ax.invert_yaxis()
    fig.tight_layout()
    fig.savefig(img / "pass_rates.png", dpi=90)
    plt.close(fig)
    parts.append("<img src='img/pass_rates.png'>")

    # --- distributions ---------------------------------------------------------------------
    parts.append("<h2>Distributions of the figures</h2>")
    for name, rs in by_entry.items():
        cols = [c for c in table.column_names if c.startswith(("f.", "a.")) and c != "f.collision"]
        shown = []
        for c in cols:
            v = np.array([r.get(c) for r in rs if isinstance(r.get(c), (int, float))], float)
            v = v[np.isfinite(v)]
            if v.size and v.max() - v.min() > 1e-9 * max(1.0, float(np.abs(v).max())):
                shown.append((c, v))
        if not shown:
            continue
        ncol = 4
        nrow = math.ceil(len(shown) / ncol)
        fig, axes_ = plt.subplots(nrow, ncol, figsize=(14, 2.4 * nrow), squeeze=False)
        for ax, (c, v) in zip(axes_.flat, shown):
            ax.hist(v, bins=30, color="tab:blue")
            ax.set_title(c[2:], fontsize=9)
            fig_name = c[2:].removesuffix("_min").removesuffix("_max")
            for key, b in limits.get(name, {}).items():
                figure, _sense = scenario_mod.limit_figure(key)
                if c.startswith("f.") and figure == fig_name:
                    ax.axvline(b, color="tab:red", ls="--", lw=1)
            ax.tick_params(labelsize=7)
        for ax in list(axes_.flat)[len(shown) :]:
            ax.axis("off")
        fig.suptitle(f"{name}: {len(rs)} variants (red: a limit)", fontsize=10)
        fig.tight_layout()
        fname = f"distributions_{name}.png"
        fig.savefig(img / fname, dpi=80)
        plt.close(fig)
        parts.append(f"<h3>{html.escape(name)}</h3><img src='img/{fname}'>")

    # --- the worst variants ----------------------------------------------------------------
    def badness(r: dict[str, Any]) -> tuple[int, int, float]:
        lim = {"no_collision": 0.0, **limits.get(r["scenario"], {})}
        ms = [margin(r, k, b) for k, b in lim.items() if r.get(f"ok.{k}") is not None]
        worst = min((m for m in ms if not math.isnan(m)), default=0.0)
        fails = sum(1 for k in lim if r.get(f"ok.{k}") is False)
        return (0 if r["error"] else 1, -fails, worst)

    ranked = sorted(rows, key=badness)[: camp.worst]
    trs = []
    for r in ranked:
        lim = {"no_collision": 0.0, **limits.get(r["scenario"], {})}
        failed = [k for k in lim if r.get(f"ok.{k}") is False]
        ins = ", ".join(
            f"{c[3:]} {r[c]:.4g}" if isinstance(r[c], float) else f"{c[3:]} {r[c]}"
            for c in table.column_names
            if c.startswith("in.")
        )
        if r["fault"] != "none":
            ins += f", {r['fault']} at {r['fault_t']:.3g} s"
        what = html.escape(r["error"]) if r["error"] else (", ".join(failed) or "passes")
        worst_m = badness(r)[2]
        cmd = f"python -m ebooster_tools.campaign rerun {out} {r['variant']}"
        trs.append(
            f"<tr><td>{r['index']}</td><td>{html.escape(r['scenario'])}</td>"
            f"<td>{html.escape(ins)}</td><td>{r['seed']}</td><td>{what}</td>"
            f"<td>{worst_m:+.2f}</td><td><code>{html.escape(cmd)}</code></td></tr>"
        )
    parts.append(
        f"<h2>The {len(ranked)} worst variants</h2><p>Margin: the worst limit's figure inside "
        "(+) or past (-) its bound, relative to the bound. The command runs the variant alone "
        "on the node graph in lockstep, records its bag (bags/) and analyses it (reports/).</p>"
        "<table border='1' cellpadding='3'><tr><th>#</th><th>scenario</th><th>inputs</th>"
        "<th>seed</th><th>failed</th><th>margin</th><th>rerun on the graph</th></tr>"
        + "".join(trs)
        + "</table>"
    )

    # --- maps --------------------------------------------------------------------------------
    maps: list[tuple[Entry, MapSpec]] = []
    for e in camp.entries:
        sampled = {*_inputs(e, camp), "seed"}
        specs = camp.maps or (
            (MapSpec(*_inputs(e, camp)[:2]),) if len(_inputs(e, camp)) >= 2 else ()
        )
        for m in specs:
            if m.scenario in ("", e.name) and {m.x, m.y, m.facet} - {""} <= sampled:
                maps.append((e, m))
    if maps:
        parts.append("<h2>Pass/fail maps</h2>")
    for i, (e, m) in enumerate(maps):
        rs = by_entry.get(e.name, [])
        fname = f"map_{i}_{e.name}.png"
        _map(plt, rs, m, camp.method == "grid", img / fname, e.name)
        what = m.limit or "every limit"
        parts.append(
            f"<h3>{html.escape(e.name)}: {m.y} over {m.x}"
            + (f", per {m.facet}" if m.facet else "")
            + f" ({what})</h3><img src='img/{fname}'>"
        )

    page = out / "campaign_report.html"
    title = f"Campaign {html.escape(camp.name)}"
    page.write_text(
        f"<html><head><meta charset='utf-8'><title>{title}</title></head><body>"
        f"<h1>{title}</h1>" + "".join(parts) + "</body></html>"
    )
    return page


def _map(
    plt: Any, rows: list[dict[str, Any]], m: MapSpec, grid: bool, path: Path, name: str
) -> None:
    """One pass/fail map (see the module docstring) into ``path``."""
    ok_col = f"ok.{m.limit}" if m.limit else "pass"

    def get(r: dict[str, Any], a: str) -> Any:
        return r.get(_column_of(a))

    facets = sorted({get(r, m.facet) for r in rows}) if m.facet else [None]
    ncol = min(len(facets), 4)
    nrow = math.ceil(len(facets) / ncol)
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(3.6 * ncol + 1.2, 3.4 * nrow), squeeze=False, layout="constrained"
    )
    mesh = None
    for ax, fv in zip(axes.flat, facets):
        rs = [r for r in rows if fv is None or get(r, m.facet) == fv]
        x = np.array([get(r, m.x) for r in rs], float)
        y = np.array([get(r, m.y) for r in rs], float)
        ok = np.array([bool(r.get(ok_col)) for r in rs])
        if grid:
            xs, ys = np.unique(x), np.unique(y)
            share = np.full((ys.size, xs.size), np.nan)
            for j, yv in enumerate(ys):
                for k, xv in enumerate(xs):
                    sel = (x == xv) & (y == yv)
                    if sel.any():
                        share[j, k] = ok[sel].mean()
            mesh = ax.pcolormesh(_edges(xs), _edges(ys), share, cmap="RdYlGn", vmin=0, vmax=1)
        else:
            ax.scatter(x[ok], y[ok], s=12, c="tab:green", label="pass")
            ax.scatter(x[~ok], y[~ok], s=12, c="tab:red", marker="x", label="fail")
            ax.legend(fontsize=7, loc="best")
        ax.set_xlabel(m.x)
        ax.set_ylabel(m.y)
        if fv is not None:
            ax.set_title(f"{m.facet} = {fv:.3g}" if isinstance(fv, float) else f"{m.facet} = {fv}")
    for ax in list(axes.flat)[len(facets) :]:
        ax.axis("off")
    if mesh is not None:
        fig.colorbar(mesh, ax=axes.ravel().tolist(), label="share of variants that pass")
    fig.suptitle(f"{name}: {m.limit or 'pass (every limit)'}", fontsize=10)
    fig.savefig(path, dpi=85)
    plt.close(fig)


def _edges(v: Any) -> Any:
    """Cell edges around sorted centres ``v``."""
    v = np.asarray(v, float)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate(([2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]))
