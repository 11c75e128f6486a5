"""Bag -> metrics (JSON) and figures (PNG) and a small HTML report.

Reads message definitions from the bag itself (rosbags AnyReader), so it needs no sourced
workspace and reads bags written by other writers too.

    python -m ebooster_tools.analyse bags/<run> [--out reports/<run>]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader

TOPICS = {
    "/plant/truth": (
        "vehicle_speed",
        "vehicle_acceleration",
        "gap",
        "lead_speed",
        "mc_pressure",
        "wheel_pressure",
        "fault",
    ),
    "/ebooster/pressure_target": ("pressure", "deceleration", "mode"),
    "/ebooster/motor_cmd": (
        "current_ref",
        "current_feedback",
        "current_friction",
        "current_load",
        "current_inertia",
        "mode",
    ),
    "/ebooster/decel_cmd": ("deceleration", "source"),
}


def load(bag: Path) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, Any]]:
    """Time series per topic (time in s from the first message) and per-topic rates."""
    series: dict[str, dict[str, list[Any]]] = {t: {"t": []} for t in TOPICS}
    for t, fields in TOPICS.items():
        for f in fields:
            series[t][f] = []
    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        t0 = reader.start_time
        duration = (reader.end_time - reader.start_time) * 1e-9
        for c in reader.connections:
            counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        conns = [c for c in reader.connections if c.topic in TOPICS]
        for conn, ts, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            s = series[conn.topic]
            s["t"].append((ts - t0) * 1e-9)
            for f in TOPICS[conn.topic]:
                v = getattr(msg, f)
                s[f].append(np.asarray(v, dtype=float) if isinstance(v, np.ndarray) else v)
    out = {t: {k: np.asarray(v, dtype=float) for k, v in s.items()} for t, s in series.items()}
    rates = {t: n / duration for t, n in counts.items()} if duration > 0 else {}
    return out, {"duration": duration, "counts": counts, "rates": rates}


def metrics(data: dict[str, dict[str, np.ndarray]], info: dict[str, Any]) -> dict[str, Any]:
    tr = data["/plant/truth"]
    m: dict[str, Any] = {
        "duration_s": round(info["duration"], 3),
        "rates_hz": {k: round(v, 1) for k, v in info["rates"].items()},
    }
    if len(tr["t"]) == 0:
        return m
    v = tr["vehicle_speed"]
    a = tr["vehicle_acceleration"]
    gap = tr["gap"]
    valid = gap > 0.0
    m["speed_start_mps"] = float(v[0])
    m["speed_min_mps"] = float(v.min())
    m["speed_end_mps"] = float(v[-1])
    m["max_deceleration_mps2"] = float(-a.min())
    if len(tr["t"]) > 100:
        # Jerk of the 50 ms moving average of the acceleration (the body's, not wheel hop).
        k = 50
        a_s = np.convolve(a, np.ones(k) / k, mode="valid")
        dt = float(np.median(np.diff(tr["t"])))
        m["max_jerk_mps3"] = float(np.abs(np.diff(a_s)).max() / dt)
    if valid.any():
        m["min_gap_m"] = float(gap[valid].min())
        moving = valid & (v > 1.0)
        if moving.any():
            m["min_time_gap_s"] = float((gap[moving] / v[moving]).min())
        m["collision"] = bool((gap[valid] < 0.05).any()) or bool(
            ((gap <= 0.0) & (gap != -1.0)).any()
        )
        stopped = valid & (v < 0.05)
        if stopped.any():
            m["standstill_gap_m"] = float(gap[stopped].min())
    tgt = data["/ebooster/pressure_target"]
    if len(tgt["t"]) > 1:
        pw = tr["wheel_pressure"][:, 0] if tr["wheel_pressure"].ndim == 2 else tr["mc_pressure"]
        p_t = np.interp(tr["t"], tgt["t"], tgt["pressure"])
        err = (pw - p_t) / 1e5
        m["pressure_target_max_bar"] = float(tgt["pressure"].max() / 1e5)
        m["pressure_rms_error_bar"] = float(np.sqrt(np.mean(err**2)))
    mc = data["/ebooster/motor_cmd"]
    if len(mc["t"]):
        m["current_max_a"] = float(np.abs(mc["current_ref"]).max())
    return m


def plot(data: dict[str, dict[str, np.ndarray]], out: Path, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr, tgt, mc = (
        data["/plant/truth"],
        data["/ebooster/pressure_target"],
        data["/ebooster/motor_cmd"],
    )
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    ax[0].plot(tr["t"], tr["vehicle_speed"] * 3.6, label="ego")
    if (tr["gap"] > 0).any():
        ax[0].plot(tr["t"], tr["lead_speed"] * 3.6, "--", label="lead")
    ax[0].set_ylabel("speed [km/h]")
    ax[0].legend(loc="best")
    g = np.where(tr["gap"] > 0, tr["gap"], np.nan)
    ax[1].plot(tr["t"], g, color="tab:green")
    ax[1].set_ylabel("gap [m]")
    ax2 = ax[1].twinx()
    ax2.plot(tr["t"], tr["vehicle_acceleration"], color="tab:red", lw=0.8)
    ax2.set_ylabel("accel [m/s^2]", color="tab:red")
    if len(tgt["t"]):
        ax[2].plot(tgt["t"], tgt["pressure"] / 1e5, label="target")
    if tr["wheel_pressure"].ndim == 2:
        ax[2].plot(tr["t"], tr["wheel_pressure"][:, 0] / 1e5, label="FL wheel (true)")
        ax[2].plot(tr["t"], tr["wheel_pressure"][:, 2] / 1e5, label="RL wheel (true)", lw=0.8)
    ax[2].set_ylabel("pressure [bar]")
    ax[2].legend(loc="best")
    if len(mc["t"]):
        for f, lab in (
            ("current_ref", "I*"),
            ("current_feedback", "i_qref (feedback)"),
            ("current_friction", "i_qef (friction)"),
            ("current_load", "load"),
            ("current_inertia", "i_qc1 (inertia)"),
        ):
            ax[3].plot(mc["t"], mc[f], label=lab, lw=0.8)
        ax[3].legend(loc="best", fontsize=8)
    ax[3].set_ylabel("q current [A]")
    ax[3].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "summary.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def analyse(bag: Path, out: Path) -> dict[str, Any]:
    data, info = load(bag)
    m = metrics(data, info)
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(m, indent=2, sort_keys=True))
    png = plot(data, out, bag.name)
    rows = "".join(f"<tr><td>{k}</td><td>{v}</td></tr>" for k, v in m.items() if k != "rates_hz")
    (out / "report.html").write_text(
        f"<html><body><h1>{bag.name}</h1><table>{rows}</table><img src='{png.name}'></body></html>"
    )
    return m


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Analyse an ebooster bag")
    ap.add_argument("bag", type=Path)
    ap.add_argument("--out", type=Path)
    ns = ap.parse_args(argv)
    if not (ns.bag / "metadata.yaml").exists() and not list(ns.bag.glob("*.mcap")):
        print(f"{ns.bag}: not a rosbag2 directory", file=sys.stderr)
        return 2
    out = ns.out or Path("reports") / ns.bag.name
    m = analyse(ns.bag, out)
    for k, v in m.items():
        if k != "rates_hz":
            print(f"  {k:28s} {v if not isinstance(v, float) else round(v, 3)}")
    print(f"  report: {out / 'report.html'}  plot: {out / 'summary.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
