"""Bag -> metrics (JSON) and a report (HTML with PNG figures), streaming and fast.

    python -m ebooster_tools.analyse bags/<run> [--out reports/<run>] [--quiet]

Reads the message definitions from the bag itself (:class:`ebooster_tools.bag.BagReader`), so
it needs no sourced workspace and reads bags of other writers (rosbags, ``ros2 bag record``
MCAP). Messages are bulk-decoded chunk by chunk (:mod:`ebooster_tools.bulk`); memory stays
bounded: the exact extremes and the pressure-error sums are accumulated at the full rate,
while the series kept for figures and the time-based metrics are bin means of at most
``MAX_POINTS`` samples per topic (a 1 kHz topic is kept at full rate up to 6 min of bag, at
100 Hz in a 1-hour bag). The actuator figures (``ebooster_tools.actuator_metrics``: I* above
10 Hz, motor reversals, request and ego jerk, energy) need the full rate: their few columns
are kept whole as float32 (``FULL_RATE``, ~90 MB per hour of bag). Missing topics or fields
are left out of the metrics, not guessed.

Figures: ``summary.png`` (speed and gap, pressure, currents), the paper's ``fig7_pressure.png``
(pressure following: target vs wheel pressure and the error), ``fig8_step.png`` (the largest
target step: rise time, overshoot, settling), ``fig10_following.png`` (speed, acceleration and
pressure following), ``current.png`` (I* and its parts), ``modes.png`` (modes, faults, ABS,
backup). Sign conventions as in the messages: deceleration > 0 brakes, pressures gauge [Pa]
(shown in bar), currents q-axis [A].
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ebooster_tools import actuator_metrics
from ebooster_tools.bag import BagReader

MAX_POINTS = 360_000
#: The time axis of a stamped topic is its header stamp (the sample's sim time), not the
#: recorder's receive time, which bunches up when a loaded recorder falls behind.
STAMP = ("header.stamp.sec", "header.stamp.nanosec")
BAR = 1e5
#: Topics and fields the analysis reads (top-level field names; missing ones are skipped).
SPEC: dict[str, tuple[str, ...]] = {
    "/plant/truth": (
        "vehicle_speed",
        "vehicle_acceleration",
        "gap",
        "lead_speed",
        "mc_pressure",
        "wheel_pressure",
        "current_q",
        "motor_speed",
        "rod_position",
        "friction_force",
        "electrical_energy",
        "fault",
    ),
    "/ebooster/pressure_target": ("pressure", "deceleration", "mode", "source"),
    "/ebooster/motor_cmd": (
        "current_ref",
        "current_feedback",
        "current_friction",
        "current_load",
        "current_inertia",
        "position_ref",
        "mode",
        "saturated",
        "monitor_level",
    ),
    "/ebooster/decel_cmd": ("deceleration", "source"),
    "/ebooster/accel_cmd": ("accel.linear.x",),
    "/ebooster/state": ("mc_pressure", "rod_travel", "drive_state", "abs_active", "backup_active"),
    "/vehicle/state": ("speed", "acceleration"),
    "/acc/status": (
        "state",
        "acceleration_command",
        "desired_gap",
        "takeover_request",
        "set_speed",
        "time_gap",
    ),
}
#: Columns kept at the full rate for the actuator figures (topic -> fields).
FULL_RATE: dict[str, tuple[str, ...]] = {
    "/plant/truth": ("motor_speed", "vehicle_acceleration", "electrical_energy"),
    "/ebooster/motor_cmd": ("current_ref",),
    "/ebooster/pressure_target": ("pressure",),
    "/ebooster/decel_cmd": ("deceleration", "source"),
}
#: Integer/flag fields: a bin keeps its largest value (a fault or a flag is not averaged away).
DISCRETE = {
    "fault",
    "mode",
    "source",
    "saturated",
    "monitor_level",
    "drive_state",
    "abs_active",
    "backup_active",
    "state",
    "takeover_request",
}
MOTOR_MODES = ("IDLE", "ACTIVE", "PASSIVE", "BLENDED", "ABS", "HOLD", "FAULT")
TARGET_MODES = ("RELEASE", "ACTIVE", "HOLD", "FALLBACK")


class Progress:
    """One line on stderr, refreshed at most every 0.5 s (for long bags)."""

    def __init__(self, label: str, enabled: bool) -> None:
        self.label, self.enabled = label, enabled
        self.t0 = self.last = time.monotonic()

    def __call__(self, frac: float) -> None:
        now = time.monotonic()
        if self.enabled and (now - self.last > 0.5 or frac >= 1.0):
            self.last = now
            el = now - self.t0
            eta = el / frac - el if frac > 0 else 0.0
            print(
                f"\r[{self.label}] {100 * frac:5.1f} %  {el:6.1f} s  eta {eta:5.1f} s",
                end="\n" if frac >= 1.0 else "",
                file=sys.stderr,
                flush=True,
            )


@dataclass
class Binner:
    """Bin means (max for discrete fields) of ``k`` consecutive samples, streaming."""

    k: int
    t: list[np.ndarray] = field(default_factory=list)
    cols: dict[str, list[np.ndarray]] = field(default_factory=dict)
    rest_t: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    rest: dict[str, np.ndarray] = field(default_factory=dict)

    def add(self, t: np.ndarray, cols: dict[str, np.ndarray]) -> None:
        if self.rest_t.size:
            t = np.concatenate([self.rest_t, t])
            cols = {f: np.concatenate([self.rest[f], c]) for f, c in cols.items()}
        m = (len(t) // self.k) * self.k
        self.rest_t = t[m:]
        self.rest = {f: c[m:] for f, c in cols.items()}
        if not m:
            return
        if self.k == 1:
            self.t.append(t[:m])
            for f, c in cols.items():
                self.cols.setdefault(f, []).append(c[:m])
            return
        self.t.append(t[:m].reshape(-1, self.k)[:, 0])
        for f, c in cols.items():
            c = c[:m].reshape((-1, self.k) + c.shape[1:])
            r = c.max(axis=1) if f in DISCRETE else c.astype(float).mean(axis=1)
            self.cols.setdefault(f, []).append(r)

    def result(self) -> dict[str, np.ndarray]:
        self.add(np.zeros(0, np.int64), {f: v[:0] for f, v in self.rest.items()})
        t = list(self.t) + ([self.rest_t[:1]] if self.rest_t.size else [])
        out = {"t_ns": np.concatenate(t) if t else np.zeros(0, np.int64)}
        for f, parts in self.cols.items():
            extra = []
            if self.rest_t.size:
                c = self.rest[f]
                extra = [
                    c.max(axis=0, keepdims=True)
                    if f in DISCRETE
                    else c.astype(float).mean(axis=0, keepdims=True)
                ]
            out[f] = np.concatenate(parts + extra)
        for f, c in self.rest.items():
            if f not in out:
                out[f] = (
                    c.max(axis=0, keepdims=True)
                    if f in DISCRETE
                    else c.astype(float).mean(axis=0, keepdims=True)
                )
        return out


@dataclass
class Exact:
    """Full-rate accumulators (extremes, pressure error sums against the held target)."""

    n: dict[str, int] = field(default_factory=dict)
    lo: dict[str, float] = field(default_factory=dict)
    hi: dict[str, float] = field(default_factory=dict)
    sums: dict[str, float] = field(default_factory=dict)

    def extreme(self, key: str, x: np.ndarray) -> None:
        x = x[np.isfinite(x)]
        if x.size:
            self.lo[key] = min(self.lo.get(key, math.inf), float(x.min()))
            self.hi[key] = max(self.hi.get(key, -math.inf), float(x.max()))

    def add(self, key: str, value: float, n: int = 0) -> None:
        self.sums[key] = self.sums.get(key, 0.0) + value
        if n:
            self.n[key] = self.n.get(key, 0) + n


@dataclass
class Run:
    name: str
    t0: int
    series: dict[str, dict[str, np.ndarray]]
    exact: Exact
    info: dict[str, Any]
    full: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # ``FULL_RATE``

    def has(self, topic: str, *fields: str) -> bool:
        s = self.series.get(topic)
        return s is not None and len(s["t"]) > 0 and all(f in s for f in fields)


def _available(reader: BagReader, topic: str, fields: tuple[str, ...]) -> list[str]:
    mt = reader.topics[topic].msgtype
    defs = reader.typestore.fielddefs
    out = []
    for f in fields:
        typ: Any = mt
        ok = True
        for part in f.split("."):
            names = dict(defs.get(typ, ([], []))[1])
            if part not in names:
                ok = False
                break
            kind, det = names[part]
            typ = det if kind == 2 else ""
        if ok:
            out.append(f)
    return out


def load(bag: Path, progress: bool = True, max_points: int = MAX_POINTS) -> Run:
    """Stream the bag once: binned series per topic plus exact full-rate accumulators."""
    with BagReader(bag) as r:
        dur = r.duration
        avail = {t: _available(r, t, f) for t, f in SPEC.items() if t in r.topics}
        fields: dict[str, Sequence[str] | None] = {t: f for t, f in avail.items() if f}
        stamped = {t for t in fields if _available(r, t, STAMP) == list(STAMP)}
        for t in stamped:
            fields[t] = [*(fields[t] or ()), *STAMP]
        binners = {t: Binner(max(1, math.ceil(r.topics[t].count / max_points))) for t in fields}
        ex = Exact()
        full: dict[str, dict[str, list[np.ndarray]]] = {t: {} for t in FULL_RATE if t in fields}
        tgt_t: list[np.ndarray] = []
        tgt_p: list[np.ndarray] = []
        pending: list[tuple[np.ndarray, np.ndarray]] = []
        last_tgt = [-1]

        def pressure_error(t: np.ndarray, pw: np.ndarray) -> None:
            if not tgt_t:
                return
            if len(tgt_t) > 1:
                tgt_t[:] = [np.concatenate(tgt_t)]
                tgt_p[:] = [np.concatenate(tgt_p)]
            tt, pp = tgt_t[0], tgt_p[0]
            i = np.searchsorted(tt, t, side="right") - 1
            ok = i >= 0
            e = (pw[ok] - pp[i[ok]]) / BAR
            active = (pp[i[ok]] > 0.5 * BAR) | (pw[ok] > 0.5 * BAR)
            ex.add("p_err_sq", float(np.sum(e**2)), int(e.size))
            ex.add("p_err_sq_active", float(np.sum(e[active] ** 2)), int(active.sum()))
            ex.extreme("p_err", e)
            if active.any():
                ex.extreme("p_err_active", e[active])
            # later truth samples need only the target held at t[-1] and what follows
            keep = max(0, int(np.searchsorted(tt, t[-1], side="right")) - 1)
            tgt_t[0], tgt_p[0] = tt[keep:], pp[keep:]

        for b in r.batches(fields, Progress(bag.name, progress)):
            c = b.columns
            if b.topic in stamped:  # the sample's own time; log time where the stamp is zero
                st = c.pop(STAMP[0]).astype(np.int64) * 1_000_000_000 + c.pop(STAMP[1])
                b.t = np.where(st > 0, st, b.t)
            binners[b.topic].add(b.t, c)
            if b.topic in full:
                keep = full[b.topic]
                keep.setdefault("t", []).append(b.t)
                for f in FULL_RATE[b.topic]:
                    if f in c:
                        keep.setdefault(f, []).append(c[f].astype(np.float32))
                if b.topic == "/plant/truth" and "wheel_pressure" in c:
                    keep.setdefault("wheel_pressure", []).append(
                        c["wheel_pressure"][:, 0].astype(np.float32)
                    )
            if b.topic == "/plant/truth":
                for f in ("vehicle_speed", "vehicle_acceleration", "current_q", "mc_pressure"):
                    if f in c:
                        ex.extreme(f, c[f])
                if "gap" in c:
                    g = c["gap"]
                    ex.extreme("gap_valid", g[g > 0.0])
                    ex.add("collision", float(np.sum((g <= 0.05) & (g != -1.0) & (g > -1.0))))
                if "wheel_pressure" in c:
                    ex.extreme("wheel_pressure", c["wheel_pressure"].ravel())
                    pending.append((b.t, c["wheel_pressure"][:, 0]))
            elif b.topic == "/ebooster/pressure_target" and "pressure" in c:
                tgt_t.append(b.t)
                tgt_p.append(c["pressure"])
                last_tgt[0] = int(b.t[-1])
                ex.extreme("target", c["pressure"])
            elif b.topic == "/ebooster/motor_cmd":
                if "current_ref" in c:
                    ex.extreme("current_ref", c["current_ref"])
                    ex.add(
                        "current_ref_sq",
                        float(np.sum(c["current_ref"] ** 2)),
                        len(c["current_ref"]),
                    )
                if "saturated" in c:
                    ex.add("saturated", float(np.sum(c["saturated"])), len(c["saturated"]))
            while pending and int(pending[0][0][-1]) <= last_tgt[0]:
                pressure_error(*pending.pop(0))
        for p in pending:
            pressure_error(*p)
        t0 = r.start_time
        series = {}
        for topic, bn in binners.items():
            s = bn.result()
            s["t"] = (s.pop("t_ns") - t0) * 1e-9
            series[topic] = s
        info = {
            "duration": dur,
            "counts": {t: m.count for t, m in r.topics.items()},
            "rates": {t: m.count / dur for t, m in r.topics.items()} if dur > 0 else {},
            "decimation": {t: b.k for t, b in binners.items()},
            "decode": {t: dict(d.stats) for t, d in r._decoders.items()},
            "complete": r.complete,
        }
    whole = {
        topic: {
            f: (np.concatenate(v) - t0) * 1e-9 if f == "t" else np.concatenate(v)
            for f, v in cols.items()
        }
        for topic, cols in full.items()
        if cols
    }
    return Run(bag.name, t0, series, ex, info, whole)


# ---- metrics --------------------------------------------------------------------------------
def _hold(t_src: np.ndarray, v: np.ndarray, t: np.ndarray, before: float = 0.0) -> np.ndarray:
    """Zero-order hold of (t_src, v) at times t (``before`` ahead of the first sample)."""
    i = np.searchsorted(t_src, t, side="right") - 1
    out = np.where(i >= 0, v[np.clip(i, 0, None)], before)
    return out.astype(float)


def step_response(t: np.ndarray, target: np.ndarray, actual: np.ndarray) -> dict[str, float]:
    """The largest target step: 10-90 % rise time, overshoot and 2 %/0.3 bar settling time."""
    if len(t) < 3:
        return {}
    d = np.diff(target)
    k = int(np.argmax(np.abs(d)))
    if abs(d[k]) < 2.0 * BAR:
        return {}
    ts, p0, p1 = float(t[k + 1]), float(target[k]), float(target[k + 1])
    # window: until the target changes again by more than 0.1 bar (or 3 s)
    later = np.flatnonzero(np.abs(target[k + 1 :] - p1) > 0.1 * BAR)
    t_end = float(t[k + 1 + later[0]]) if later.size else float(t[-1])
    t_end = min(t_end, ts + 3.0)
    w = (t >= ts) & (t <= t_end)
    tw, aw = t[w], actual[w]
    span = p1 - p0
    sgn = 1.0 if span > 0 else -1.0
    frac = (aw - p0) / span
    out = {"step_time_s": ts, "step_from_bar": p0 / BAR, "step_to_bar": p1 / BAR}
    i10 = np.flatnonzero(frac >= 0.1)
    i90 = np.flatnonzero(frac >= 0.9)
    if i10.size and i90.size:
        out["rise_time_s"] = float(tw[i90[0]] - tw[i10[0]])
    out["overshoot_bar"] = float(max(0.0, (sgn * (aw - p1)).max())) / BAR
    tol = max(0.02 * abs(span), 0.3 * BAR)
    outside = np.flatnonzero(np.abs(aw - p1) > tol)
    if outside.size == 0:
        out["settling_time_s"] = 0.0
    elif outside[-1] + 1 < len(tw):
        out["settling_time_s"] = float(tw[outside[-1] + 1] - ts)
    return out


def reference_speed(
    t: np.ndarray, v: np.ndarray, t_cmd: np.ndarray, decel: np.ndarray
) -> np.ndarray:
    """Speed the car would have with the commanded deceleration exactly (paper Fig. 10a):
    from the first braking command on, v_ref = v(t_b) - integral of the held command."""
    ref = np.full(len(t), np.nan)
    on = np.flatnonzero(decel > 0.05)
    if not on.size or len(t) < 2:
        return ref
    tb = t_cmd[on[0]]
    a = _hold(t_cmd, decel, t)
    m = t >= tb
    idx = np.flatnonzero(m)
    if idx.size < 2:
        return ref
    dt = np.diff(t[idx], prepend=t[idx[0]])
    ref[idx] = np.maximum(0.0, v[idx[0]] - np.cumsum(a[idx] * dt))
    return ref


def metrics(run: Run, standstill_distance: float = math.nan) -> dict[str, Any]:
    s, ex, info = run.series, run.exact, run.info
    m: dict[str, Any] = {
        "duration_s": round(info["duration"], 3),
        "rates_hz": {k: round(v, 1) for k, v in info["rates"].items()},
        "bag_complete": info["complete"],
    }
    if run.has("/plant/truth", "vehicle_speed"):
        tr = s["/plant/truth"]
        v = tr["vehicle_speed"]
        m["speed_start_mps"] = float(v[0])
        m["speed_min_mps"] = ex.lo.get("vehicle_speed", float(v.min()))
        m["speed_end_mps"] = float(v[-1])
        if "vehicle_acceleration" in tr:
            a = tr["vehicle_acceleration"]
            m["max_deceleration_mps2"] = -ex.lo.get("vehicle_acceleration", float(a.min()))
            if len(a) > 10:
                dt = float(np.median(np.diff(tr["t"])))
                k = max(1, round(0.05 / dt)) if dt > 0 else len(a)  # 50 ms moving average
                a_s = np.convolve(a, np.ones(k) / k, mode="valid")
                if len(a_s) > 1 and dt > 0:
                    m["max_jerk_mps3"] = float(np.abs(np.diff(a_s)).max() / dt)
        if "gap" in tr and "gap_valid" in ex.lo:
            gap = tr["gap"]
            m["min_gap_m"] = ex.lo["gap_valid"]
            moving = (gap > 0) & (v > 1.0)
            if moving.any():
                m["min_time_gap_s"] = float((gap[moving] / v[moving]).min())
            m["collision"] = bool(ex.sums.get("collision", 0.0) > 0)
            stopped = (gap > 0) & (v < 0.05)
            if stopped.any():
                m["standstill_gap_m"] = float(gap[stopped].min())
        if "electrical_energy" in tr:
            m["electrical_energy_j"] = float(tr["electrical_energy"][-1])
        if "fault" in tr:
            f = tr["fault"].astype(int)
            m["faults"] = {
                str(c): round(float(tr["t"][np.argmax(f == c)]), 3) for c in np.unique(f) if c
            }
    if "p_err_sq" in ex.sums and ex.n.get("p_err_sq"):
        m["pressure_target_max_bar"] = ex.hi["target"] / BAR
        m["pressure_rms_error_bar"] = math.sqrt(ex.sums["p_err_sq"] / ex.n["p_err_sq"])
        m["pressure_max_abs_error_bar"] = max(abs(ex.lo["p_err"]), abs(ex.hi["p_err"]))
        if ex.n.get("p_err_sq_active"):
            m["pressure_rms_error_active_bar"] = math.sqrt(
                ex.sums["p_err_sq_active"] / ex.n["p_err_sq_active"]
            )
    if run.has("/plant/truth", "wheel_pressure") and run.has(
        "/ebooster/pressure_target", "pressure"
    ):
        tr, tg = s["/plant/truth"], s["/ebooster/pressure_target"]
        p_t = _hold(tg["t"], tg["pressure"], tr["t"])
        st = step_response(tr["t"], p_t, tr["wheel_pressure"][:, 0])
        m.update({f"step_{k}" if not k.startswith("step") else k: v for k, v in st.items()})
    if run.has("/ebooster/decel_cmd", "deceleration") and run.has("/plant/truth", "vehicle_speed"):
        tr, dc = s["/plant/truth"], s["/ebooster/decel_cmd"]
        cmd = _hold(dc["t"], dc["deceleration"], tr["t"])
        braking = cmd > 0.2
        if braking.any() and "vehicle_acceleration" in tr:
            err = -tr["vehicle_acceleration"][braking] - cmd[braking]
            m["decel_rms_error_mps2"] = float(np.sqrt(np.mean(err**2)))
        ref = reference_speed(tr["t"], tr["vehicle_speed"], dc["t"], dc["deceleration"])
        ok = np.isfinite(ref) & (ref > 0.0)
        if ok.any():
            m["speed_following_max_error_mps"] = float(
                np.abs(tr["vehicle_speed"][ok] - ref[ok]).max()
            )
    if "current_ref" in ex.hi:
        m["current_max_a"] = max(abs(ex.lo["current_ref"]), abs(ex.hi["current_ref"]))
        m["current_rms_a"] = math.sqrt(ex.sums["current_ref_sq"] / ex.n["current_ref_sq"])
    if "saturated" in ex.sums and ex.n.get("saturated"):
        m["current_saturated_fraction"] = ex.sums["saturated"] / ex.n["saturated"]
    if run.has("/ebooster/motor_cmd", "mode"):
        m["motor_mode_share"] = _shares(s["/ebooster/motor_cmd"]["mode"], MOTOR_MODES)
    if run.has("/ebooster/pressure_target", "mode"):
        m["target_mode_share"] = _shares(s["/ebooster/pressure_target"]["mode"], TARGET_MODES)
    if run.has("/ebooster/state", "abs_active"):
        bs = s["/ebooster/state"]
        dt_s = float(np.median(np.diff(bs["t"]))) if len(bs["t"]) > 1 else 0.0
        m["abs_active_s"] = float(np.sum(bs["abs_active"] > 0) * dt_s)
        m["backup_active_s"] = float(np.sum(bs["backup_active"] > 0) * dt_s)
        m["drive_not_ok_s"] = float(np.sum(bs["drive_state"] > 0) * dt_s)
    m.update(_acc_metrics(run, standstill_distance))
    m.update(actuator_figures(run))
    return m


def actuator_figures(run: Run) -> dict[str, float]:
    """``actuator_metrics.figures`` on the full-rate columns, every input held onto the
    truth's time base (requests outside the emergency source; the truth's true motor
    speed for the reversals, the truth's energy; no copper loss: the bag does not carry it)."""
    tr = run.full.get("/plant/truth")
    if tr is None or "wheel_pressure" not in tr or len(tr["t"]) < 2:
        return {}
    t = tr["t"]
    kw: dict[str, Any] = {"p_wheel": tr["wheel_pressure"].astype(float)}
    if "motor_speed" in tr:
        kw["motor_speed"] = tr["motor_speed"].astype(float)
    if "vehicle_acceleration" in tr:
        kw["accel"] = tr["vehicle_acceleration"].astype(float)
    if "electrical_energy" in tr:
        kw["electrical_energy"] = tr["electrical_energy"].astype(float)
    mc = run.full.get("/ebooster/motor_cmd")
    if mc is not None and "current_ref" in mc:
        kw["current_ref"] = _hold(mc["t"], mc["current_ref"].astype(float), t)
    tg = run.full.get("/ebooster/pressure_target")
    if tg is not None and "pressure" in tg:
        kw["p_target"] = _hold(tg["t"], tg["pressure"].astype(float), t)
    dc = run.full.get("/ebooster/decel_cmd")
    if dc is not None and "deceleration" in dc:
        d = dc["deceleration"].astype(float)
        try:  # the workspace's source numbering (absent: every request counts)
            emergency_source = importlib.import_module(
                "ebooster_control.inverse_model"
            ).SOURCE_EMERGENCY
        except ImportError:
            emergency_source = None
        if "source" in dc and emergency_source is not None:
            em = dc["source"].astype(int) == emergency_source
            emergency = _hold(dc["t"], np.where(em, d, 0.0), t)
            kw["emergency"] = emergency
            kw["decel_cmd"] = _hold(dc["t"][~em], d[~em], t)
        else:
            kw["decel_cmd"] = _hold(dc["t"], d, t)
    return {f"actuator_{k}": v for k, v in actuator_metrics.figures(t, **kw).items()}


def _shares(mode: np.ndarray, names: tuple[str, ...]) -> dict[str, float]:
    vals, counts = np.unique(mode.astype(int), return_counts=True)
    total = counts.sum()
    return {
        (names[v] if 0 <= v < len(names) else str(v)): round(float(c / total), 4)
        for v, c in zip(vals, counts, strict=True)
    }


def _acc_metrics(run: Run, standstill_distance: float) -> dict[str, Any]:
    """The ACC figures of ``ebooster_tools.acc_metrics.bag_figures`` (the inputs an offline run
    gets: emergency requests, the open-loop command only without ACC, ...), prefixed ``acc_``;
    skipped when that module is absent. ``standstill_distance``: the ACC's d_0 [m] (not in
    the bag; NaN leaves out the figures that need it)."""
    try:
        mod = importlib.import_module("ebooster_tools.acc_metrics")
    except ImportError:
        return {}
    if not run.has("/plant/truth", "vehicle_speed") or len(run.series["/plant/truth"]["t"]) < 2:
        return {}
    try:
        figs = mod.bag_figures(run.series, standstill_distance=standstill_distance)
    except (TypeError, ValueError, KeyError) as exc:  # a refused input must not stop the report
        return {"acc_metrics_error": str(exc)}
    out: dict[str, Any] = {}
    for k, v in figs.items():
        if v is None:
            continue
        if isinstance(v, tuple):
            v = [float(x) for x in v]
        elif isinstance(v, float) and not math.isfinite(v):
            v = str(v)
        out[f"acc_{k}"] = v
    return out


# ---- figures --------------------------------------------------------------------------------
def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _thin(*arrays: np.ndarray, n: int = 20_000) -> list[np.ndarray]:
    """Every k-th sample, at most ~n per line (a 900 px wide axis shows no more)."""
    step = max(1, len(arrays[0]) // n)
    return [a[::step] for a in arrays]


def _changes(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples where a discrete signal changes (plus the last): exact for a step plot."""
    if len(y) < 2:
        return t, y
    i = np.concatenate([[0], np.flatnonzero(np.diff(y) != 0) + 1, [len(y) - 1]])
    return t[i], y[i]


def figures(run: Run, out: Path) -> list[Path]:
    plt = _plt()
    s = run.series
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    tr = s.get("/plant/truth", {})
    tg = s.get("/ebooster/pressure_target", {})
    mc = s.get("/ebooster/motor_cmd", {})
    has_tr = run.has("/plant/truth", "vehicle_speed")
    has_tg = run.has("/ebooster/pressure_target", "pressure")
    has_pw = run.has("/plant/truth", "wheel_pressure")
    has_mc = run.has("/ebooster/motor_cmd", "current_ref")

    def save(fig: Any, name: str) -> None:
        fig.suptitle(run.name)
        fig.tight_layout()
        p = out / name
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)

    # summary
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    if has_tr:
        t, v = _thin(tr["t"], tr["vehicle_speed"])
        ax[0].plot(t, v * 3.6, label="ego")
        if "gap" in tr and (tr["gap"] > 0).any():
            t, lv, g = _thin(tr["t"], tr["lead_speed"], tr["gap"])
            ax[0].plot(t, lv * 3.6, "--", label="lead")
            ax[1].plot(t, np.where(g > 0, g, np.nan), color="tab:green")
        if "vehicle_acceleration" in tr:
            t, a = _thin(tr["t"], tr["vehicle_acceleration"])
            ax2 = ax[1].twinx()
            ax2.plot(t, a, color="tab:red", lw=0.8)
            ax2.set_ylabel("accel [m/s^2]", color="tab:red")
        ax[0].legend(loc="best")
    ax[0].set_ylabel("speed [km/h]")
    ax[1].set_ylabel("gap [m]")
    if has_tg:
        ax[2].step(*_thin(tg["t"], tg["pressure"] / BAR), where="post", label="target")
    if has_pw:
        t, pw = _thin(tr["t"], tr["wheel_pressure"])
        ax[2].plot(t, pw[:, 0] / BAR, label="FL wheel (true)")
        ax[2].plot(t, pw[:, 2] / BAR, label="RL wheel (true)", lw=0.8)
    ax[2].set_ylabel("pressure [bar]")
    if has_tg or has_pw:
        ax[2].legend(loc="best")
    if has_mc:
        t, i = _thin(mc["t"], mc["current_ref"])
        ax[3].plot(t, i, lw=0.8, label="I*")
        ax[3].legend(loc="best")
    ax[3].set_ylabel("q current [A]")
    ax[3].set_xlabel("time [s]")
    save(fig, "summary.png")

    # Fig. 7 style: pressure following and its error
    if has_tg and has_pw:
        fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
        t, pw = _thin(tr["t"], tr["wheel_pressure"])
        p_t = _hold(tg["t"], tg["pressure"], t)
        ax[0].plot(t, p_t / BAR, label="target")
        ax[0].plot(t, pw[:, 0] / BAR, label="FL wheel (true)")
        ax[0].set_ylabel("pressure [bar]")
        ax[0].legend(loc="best")
        ax[1].plot(t, (pw[:, 0] - p_t) / BAR, color="tab:red", lw=0.8)
        ax[1].set_ylabel("error [bar]")
        ax[1].set_xlabel("time [s]")
        ax[0].set_title("Fig. 7 style: pressure following")
        save(fig, "fig7_pressure.png")
        # Fig. 8 style: the largest step
        p_full = _hold(tg["t"], tg["pressure"], tr["t"])
        st = step_response(tr["t"], p_full, tr["wheel_pressure"][:, 0])
        if st:
            ts = st["step_time_s"]
            w = (tr["t"] >= ts - 0.2) & (tr["t"] <= ts + 1.5)
            fig, ax = plt.subplots(1, 1, figsize=(8, 5))
            ax.plot(tr["t"][w] - ts, p_full[w] / BAR, label="target")
            ax.plot(tr["t"][w] - ts, tr["wheel_pressure"][w, 0] / BAR, label="FL wheel (true)")
            if run.has("/ebooster/state", "mc_pressure"):
                bs = s["/ebooster/state"]
                wb = (bs["t"] >= ts - 0.2) & (bs["t"] <= ts + 1.5)
                ax.plot(bs["t"][wb] - ts, bs["mc_pressure"][wb] / BAR, lw=0.8, label="MC sensor")
            txt = ", ".join(
                f"{k.replace('_', ' ')} {st[k]:.3f}"
                for k in ("rise_time_s", "overshoot_bar", "settling_time_s")
                if k in st
            )
            ax.set_title(
                f"Fig. 8 style: step {st['step_from_bar']:.1f} -> "
                f"{st['step_to_bar']:.1f} bar; {txt}",
                fontsize=9,
            )
            ax.set_xlabel("time from step [s]")
            ax.set_ylabel("pressure [bar]")
            ax.legend(loc="best")
            save(fig, "fig8_step.png")
    # Fig. 10 style: speed, acceleration, pressure following
    if has_tr and run.has("/ebooster/decel_cmd", "deceleration"):
        dc = s["/ebooster/decel_cmd"]
        fig, ax = plt.subplots(3, 1, figsize=(10, 10), sharex=True)
        ref = reference_speed(tr["t"], tr["vehicle_speed"], dc["t"], dc["deceleration"])
        t, v, r = _thin(tr["t"], tr["vehicle_speed"], ref)
        ax[0].plot(t, v, label="actual")
        ax[0].plot(t, r, "--", label="reference (integrated command)")
        ax[0].set_ylabel("(a) speed [m/s]")
        ax[0].legend(loc="best")
        ax[1].step(*_thin(dc["t"], -dc["deceleration"]), where="post", label="command")
        if "vehicle_acceleration" in tr:
            t, a = _thin(tr["t"], tr["vehicle_acceleration"])
            ax[1].plot(t, a, lw=0.8, label="actual")
        ax[1].set_ylabel("(b) acceleration [m/s^2]")
        ax[1].legend(loc="best")
        if has_tg:
            ax[2].step(*_thin(tg["t"], tg["pressure"] / BAR), where="post", label="target")
        if has_pw:
            t, pw = _thin(tr["t"], tr["wheel_pressure"])
            ax[2].plot(t, pw[:, 0] / BAR, label="FL wheel (true)")
        ax[2].set_ylabel("(c) pressure [bar]")
        ax[2].set_xlabel("time [s]")
        ax[2].legend(loc="best")
        ax[0].set_title("Fig. 10 style: speed, acceleration and pressure following")
        save(fig, "fig10_following.png")
    # current and its parts
    if has_mc:
        fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
        for f, lab in (
            ("current_ref", "I*"),
            ("current_feedback", "i_qref (feedback)"),
            ("current_friction", "i_qef (friction)"),
            ("current_load", "load"),
            ("current_inertia", "i_qc1 (inertia)"),
        ):
            if f in mc:
                t, c = _thin(mc["t"], mc[f])
                ax[0].plot(t, c, label=lab, lw=0.8)
        if has_tr and "current_q" in tr:
            t, c = _thin(tr["t"], tr["current_q"])
            ax[0].plot(t, c, "k", lw=0.5, label="i_q (true)")
        ax[0].set_ylabel("q current [A]")
        ax[0].legend(loc="best", fontsize=8)
        if "saturated" in mc:
            ax[1].step(*_changes(mc["t"], mc["saturated"]), where="post", label="saturated")
        if has_tr and "motor_speed" in tr:
            ax3 = ax[1].twinx()
            t, w = _thin(tr["t"], tr["motor_speed"])
            ax3.plot(t, w, color="tab:purple", lw=0.8)
            ax3.set_ylabel("motor speed [rad/s]", color="tab:purple")
        ax[1].set_ylabel("current limit hit [-]")
        ax[1].set_xlabel("time [s]")
        save(fig, "current.png")
    # modes and faults
    rows = [
        ("/ebooster/motor_cmd", "mode", "motor_cmd mode"),
        ("/ebooster/motor_cmd", "monitor_level", "monitor level"),
        ("/ebooster/pressure_target", "mode", "target mode"),
        ("/plant/truth", "fault", "fault code"),
        ("/ebooster/state", "drive_state", "drive state"),
        ("/ebooster/state", "abs_active", "ABS"),
        ("/ebooster/state", "backup_active", "HCU backup"),
    ]
    rows = [r for r in rows if run.has(r[0], r[1])]
    if rows:
        fig, ax = plt.subplots(len(rows), 1, figsize=(10, 1.6 * len(rows) + 1), sharex=True)
        ax = np.atleast_1d(ax)
        for a, (topic, f, lab) in zip(ax, rows, strict=True):
            a.step(*_changes(s[topic]["t"], s[topic][f]), where="post")
            a.set_ylabel(lab, fontsize=8)
        ax[-1].set_xlabel("time [s]")
        save(fig, "modes.png")
    return paths


def write_report(out: Path, title: str, m: dict[str, Any], pngs: list[Path]) -> Path:
    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        if isinstance(v, dict):
            return ", ".join(f"{k}: {fmt(x)}" for k, x in v.items())
        return str(v)

    rows = "".join(f"<tr><td>{k}</td><td>{fmt(v)}</td></tr>" for k, v in m.items())
    imgs = "".join(f"<h2>{p.stem}</h2><img src='{p.name}'>" for p in pngs)
    html = (
        f"<html><head><meta charset='utf-8'><title>{title}</title></head><body>"
        f"<h1>{title}</h1><table border='1' cellpadding='3'>{rows}</table>{imgs}</body></html>"
    )
    path = out / "report.html"
    path.write_text(html)
    return path


def analyse(
    bag: Path, out: Path, progress: bool = True, standstill_distance: float = math.nan
) -> dict[str, Any]:
    run = load(bag, progress)
    m = metrics(run, standstill_distance)
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(m, indent=2, sort_keys=True))
    pngs = figures(run, out)
    write_report(out, bag.name, m, pngs)
    return m


def check_bag(bag: Path) -> str:
    """'' when ``bag`` looks like a bag, else the reason."""
    if bag.is_file() and bag.suffix == ".mcap":
        return ""
    if not bag.is_dir():
        return f"{bag}: no such bag directory"
    if not (bag / "metadata.yaml").exists() and not list(bag.glob("*.mcap")):
        return f"{bag}: not a rosbag2 directory (no metadata.yaml, no .mcap)"
    return ""


def _standstill_distance(given: float | None) -> float:
    """d_0 [m]: as given, else the ACC's configuration (``$EBOOSTER_CONFIG`` or ``config/``)."""
    if given is not None:
        return given
    cfg = Path(os.environ.get("EBOOSTER_CONFIG", "config")) / "acc_planner.yaml"
    try:
        params = yaml.safe_load(cfg.read_text())["acc_planner"]["ros__parameters"]
        return float(params["standstill_distance"])
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError):
        return math.nan


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Analyse an ebooster bag")
    ap.add_argument("bag", type=Path)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--quiet", action="store_true", help="no progress line")
    ap.add_argument(
        "--standstill-distance",
        type=float,
        help="the ACC's d_0 [m] for the gap figures (default: config/acc_planner.yaml's)",
    )
    ns = ap.parse_args(argv)
    why = check_bag(ns.bag)
    if why:
        print(why, file=sys.stderr)
        return 2
    out = ns.out or Path("reports") / ns.bag.name
    try:
        m = analyse(ns.bag, out, not ns.quiet, _standstill_distance(ns.standstill_distance))
    except (OSError, ValueError) as exc:
        print(f"analyse: {ns.bag}: {exc}", file=sys.stderr)
        return 2
    for k, v in m.items():
        if k not in ("rates_hz",):
            print(f"  {k:32s} {round(v, 3) if isinstance(v, float) else v}")
    print(f"  report: {out / 'report.html'}  plots: {out}/*.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
