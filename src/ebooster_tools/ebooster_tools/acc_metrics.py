"""ACC / scenario figures from time series, and the check of a scenario's limits (no ROS).

Function API (plain numpy arrays of one length, SI units; used by the offline scenario table
and by the bag analysis alike):

    figs = figures(t, speed, gap=..., lead_speed=..., accel=..., decel_cmd=..., ...)
    verdicts = check(figs, scenario.limits, collision_matters=bool(scenario.vehicles))
    passed = all(v.ok for v in verdicts)

    figs = bag_figures(ebooster_tools.analyse.load(bag).series, standstill_distance=d_0)

:func:`bag_figures` takes a recorded run's series (topic -> field -> array) and passes
:func:`figures` the same inputs as an offline run (``ebooster_tools.offline.figures``).

Inputs of :func:`figures` (all but ``t`` and ``speed`` optional; a figure whose inputs are
missing is ``None``, "not measured", and a limit on it fails):

    t            time [s], increasing (any spacing: bags are resampled to ``dt`` internally)
    speed        ego speed [m/s]
    gap          lead rear - ego front [m]; +inf or NaN where there is no lead (a bag's
                 PlantTruth -1.0 "no lead" marker: convert with :func:`gap_from_truth`)
    lead_speed   [m/s]
    accel        ego kinematic acceleration [m/s^2, + forward]; default d(speed)/dt
    decel_cmd    the ADAS deceleration command [m/s^2, >= 0] (open-loop runs: Fig. 10)
    position     ego position [m]; default the integral of ``speed``
    takeover     ACC takeover request flags
    emergency    deceleration requested by the emergency source [m/s^2] (> 0: active)
    p_target, p_wheel   target and wheel pressure [Pa]
    set_speed, time_gap, standstill_distance   the ACC settings [m/s, s, m] for the steady
                 following / cruise errors (NaN: not computed)

Definitions (``FIGURES`` in ebooster_common.scenario lists the names a limit can use):

* accelerations are smoothed over 50 ms first (the body's motion, not wheel hop or the
  plant's tyre chatter at standstill);
* decel_2s: the 2 s (centred) average deceleration, the ISO 15622 measure; its ratio to
  D(v) = 5 m/s^2 at <= 5 m/s, 3.5 m/s^2 at >= 20 m/s, linear between (``Envelope``) is
  envelope_decel_ratio; jerk is the 1 s average rate of increase of the deceleration (ISO
  15622 counts braking onset, not release), envelope_jerk_ratio its ratio to J(v) = 5 / 2.5
  m/s^3. Both skip any window in which the emergency source braked (it may exceed them);
* time gap gap / v with v > 1 m/s; TTC gap / (v - v_lead) with a closing speed > 0.1 m/s;
* steady following: the last ``STEADY_TAIL`` (5 s) of a phase of at least ``settle_time`` (10 s)
  + 5 s in which the lead is present, slower than the set speed - 0.5 m/s, the ego above 1 m/s
  and the lead's speed within 0.3 m/s of its final value; gap_error = |gap - (d_0 + tau v)|,
  speed_error = |v - v_lead|. Steady cruise: the last 5 s of a phase of at least 15 s without a
  lead (or with one faster than set speed + 0.5 m/s and beyond the desired gap):
  speed_error = |v - v_set|;
* a standstill is ego speed < 0.05 m/s for >= 0.5 s; standstill_gap is (min, max) over the
  standstills behind a lead, each taken as the ego stops (before the lead may drive off);
  hold_drift the largest ego travel within one standstill; resume_time, for each lead
  drive-off (lead from < 0.1 m/s for >= 1 s to above) during a standstill, the time until the
  ego exceeds 0.1 m/s (inf when it never does);
* speed_tracking_error (open loop): max |v - (v_0 - integral of decel_cmd)| while commanding;
  decel_tracking_error: RMS of measured - commanded deceleration where the command > 0.2 m/s^2;
  pressure_rms_error_bar: RMS of p_wheel - p_target where the target > 1 bar.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ebooster_common.scenario import FIGURES, limit_figure
from ebooster_control.inverse_model import SOURCE_EMERGENCY, SOURCE_EXTERNAL

Array = NDArray[np.float64]
#: Steady-state errors are taken over the last STEADY_TAIL seconds of a phase [s].
STEADY_TAIL = 5.0
Figure = float | bool | tuple[float, float] | None


@dataclass(frozen=True)
class Envelope:
    """ISO 15622 / ISO 22179 limits as widely quoted, linear in speed between v_low and v_high."""

    v_low: float = 5.0  # [m/s]
    v_high: float = 20.0  # [m/s]
    decel_low: float = 5.0  # [m/s^2] at <= v_low
    decel_high: float = 3.5  # [m/s^2] at >= v_high, 2 s average
    jerk_low: float = 5.0  # [m/s^3] at <= v_low
    jerk_high: float = 2.5  # [m/s^3] at >= v_high, 1 s average

    def decel(self, v: Array) -> Array:
        return self._lin(v, self.decel_low, self.decel_high)

    def jerk(self, v: Array) -> Array:
        return self._lin(v, self.jerk_low, self.jerk_high)

    def _lin(self, v: Array, low: float, high: float) -> Array:
        f = np.clip((v - self.v_low) / (self.v_high - self.v_low), 0.0, 1.0)
        return np.asarray(low + (high - low) * f, dtype=float)


@dataclass(frozen=True)
class Verdict:
    key: str  # the limit key, e.g. "min_gap"
    figure: str  # the figure, e.g. "gap"
    sense: str  # "min" (figure >= bound) or "max" (figure <= bound)
    bound: float
    value: float | None  # the figure's value compared (None: not measured)
    ok: bool


def gap_from_truth(gap: Array) -> Array:
    """PlantTruth.gap from a bag: its exact -1.0 "no lead" marker -> +inf."""
    g = np.asarray(gap, dtype=float).copy()
    g[g == -1.0] = np.inf
    return g


def _hold(t_src: Array, v: Array, t: Array) -> Array:
    """Zero-order hold of (t_src, v) at times t; 0 before the first sample."""
    i = np.searchsorted(t_src, t, side="right") - 1
    return np.where(i >= 0, np.asarray(v, dtype=float)[np.clip(i, 0, None)], 0.0)


def bag_figures(
    series: Mapping[str, Mapping[str, Array]], standstill_distance: float = math.nan
) -> dict[str, Figure]:
    """:func:`figures` of a recorded run, with the inputs an offline run gets.

    ``series``: topic -> field -> array, each topic with its own time ``t`` [s] (as
    ``ebooster_tools.analyse.load(bag).series``). From ``/plant/truth``: speed, acceleration,
    position, and gap and lead speed unless there was no lead at all (every gap the -1.0
    marker); from ``/ebooster/decel_cmd``: the emergency source's requests and, in a run
    without ACC, the EXTERNAL source's deceleration as the open-loop command; from
    ``/acc/status``: the takeover flag, set speed and time gap; the pressure target and the
    front-left wheel pressure. ``standstill_distance``: the ACC's d_0 (not in the bag).
    """
    tr = series["/plant/truth"]
    t = np.asarray(tr["t"], dtype=float)
    kw: dict[str, Any] = {"accel": tr.get("vehicle_acceleration")}
    if "vehicle_position" in tr:
        kw["position"] = tr["vehicle_position"]
    if "gap" in tr and np.any(np.asarray(tr["gap"]) != -1.0):
        kw["gap"] = gap_from_truth(tr["gap"])
        kw["lead_speed"] = tr.get("lead_speed")
    st = series.get("/acc/status")
    acc = st is not None and len(st["t"]) > 0
    dc = series.get("/ebooster/decel_cmd")
    if dc is not None and "source" in dc:
        src = np.asarray(dc["source"])
        emg = src == SOURCE_EMERGENCY
        if emg.any():
            kw["emergency"] = _hold(dc["t"][emg], dc["deceleration"][emg], t)
        ext = src == SOURCE_EXTERNAL
        if not acc and ext.any():
            kw["decel_cmd"] = _hold(dc["t"][ext], dc["deceleration"][ext], t)
    if st is not None and acc:
        kw["takeover"] = _hold(st["t"], st["takeover_request"], t) > 0
        kw["set_speed"] = float(np.median(st["set_speed"]))
        kw["time_gap"] = float(np.median(st["time_gap"]))
        kw["standstill_distance"] = standstill_distance
    tg = series.get("/ebooster/pressure_target")
    if tg is not None and "wheel_pressure" in tr:
        kw["p_target"] = _hold(tg["t"], tg["pressure"], t)
        kw["p_wheel"] = np.asarray(tr["wheel_pressure"])[:, 0]
    return figures(t, tr["vehicle_speed"], **{k: v for k, v in kw.items() if v is not None})


def _moving_average(x: Array, n: int) -> Array:
    """Centred moving average over n samples (shrinking at the ends)."""
    if n <= 1 or len(x) == 0:
        return x.copy()
    c = np.concatenate(([0.0], np.cumsum(x)))
    i = np.arange(len(x))
    lo = np.clip(i - n // 2, 0, len(x))
    hi = np.clip(i - n // 2 + n, 0, len(x))
    return np.asarray((c[hi] - c[lo]) / (hi - lo), dtype=float)


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """[start, end) index pairs of the True runs of ``mask``."""
    m = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def _opt(x: Any, n: int, what: str) -> Array | None:
    if x is None:
        return None
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{what}: expected {n} samples, got shape {a.shape}")
    return a


def figures(
    t: Any,
    speed: Any,
    *,
    gap: Any = None,
    lead_speed: Any = None,
    accel: Any = None,
    decel_cmd: Any = None,
    position: Any = None,
    takeover: Any = None,
    emergency: Any = None,
    p_target: Any = None,
    p_wheel: Any = None,
    set_speed: float = math.nan,
    time_gap: float = math.nan,
    standstill_distance: float = math.nan,
    envelope: Envelope | None = None,
    dt: float = 0.01,
    settle_time: float = 10.0,
) -> dict[str, Figure]:
    """The figures of one run (see the module docstring); keys: ``FIGURES`` + "collision"."""
    env = envelope or Envelope()
    t_raw = np.asarray(t, dtype=float)
    n_raw = len(t_raw)
    if n_raw < 2 or t_raw.ndim != 1:
        raise ValueError("need at least two samples of t")
    if np.any(np.diff(t_raw) < 0.0) or not np.all(np.isfinite(t_raw)):
        raise ValueError("t must be finite and not decreasing")
    if dt <= 0.0:
        raise ValueError("dt must be > 0")
    # Resample everything on a uniform grid (bags come at their topics' own rates).
    tg = np.arange(t_raw[0], t_raw[-1] + 0.5 * dt, dt)

    def rs(x: Array | None) -> Array | None:
        if x is None:
            return None
        return np.asarray(np.interp(tg, t_raw, x), dtype=float)

    def rs_gap(x: Array | None) -> Array | None:
        if x is None:
            return None
        # No interpolation across "no lead": nearest-previous sample.
        idx = np.clip(np.searchsorted(t_raw, tg, side="right") - 1, 0, n_raw - 1)
        return np.where(np.isfinite(x[idx]), np.interp(tg, t_raw, np.nan_to_num(x)), np.inf)

    v_raw = _opt(speed, n_raw, "speed")
    assert v_raw is not None
    v = np.asarray(rs(v_raw))
    g = rs_gap(_opt(gap, n_raw, "gap"))
    vl = rs(_opt(lead_speed, n_raw, "lead_speed"))
    acc_raw = _opt(accel, n_raw, "accel")
    cmd = rs(_opt(decel_cmd, n_raw, "decel_cmd"))
    pos_raw = _opt(position, n_raw, "position")
    pos = (
        rs(pos_raw)
        if pos_raw is not None
        else np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)))
    )
    assert pos is not None
    tko = rs(_opt(takeover, n_raw, "takeover"))
    emg = rs(_opt(emergency, n_raw, "emergency"))
    pt = rs(_opt(p_target, n_raw, "p_target"))
    pw = rs(_opt(p_wheel, n_raw, "p_wheel"))
    n = len(tg)
    k1, k2 = max(1, round(1.0 / dt)), max(1, round(2.0 / dt))
    # 50 ms window average taken on the raw samples (exact for any spacing, and no aliasing
    # of the 1 kHz wheel/tyre chatter onto the grid): differences of the running integral.
    if acc_raw is not None:
        integ = np.concatenate(
            ([0.0], np.cumsum(0.5 * (acc_raw[1:] + acc_raw[:-1]) * np.diff(t_raw)))
        )
    else:
        integ = v_raw - v_raw[0]
    w = 0.025
    lo, hi = np.clip(tg - w, t_raw[0], t_raw[-1]), np.clip(tg + w, t_raw[0], t_raw[-1])
    span = np.maximum(hi - lo, 1e-9)
    a_s = np.asarray((np.interp(hi, t_raw, integ) - np.interp(lo, t_raw, integ)) / span)
    d_s = np.maximum(-a_s, 0.0)
    out: dict[str, Figure] = {k: None for k in FIGURES}
    out["collision"] = None
    out["decel"] = float(d_s.max())
    d2 = _moving_average(-a_s, k2)
    out["decel_2s"] = float(d2.max())
    # Windows touched by the emergency source are not the ACC's to answer for.
    if emg is not None:
        # The centred n samples of the full convolution ("same" gives the kernel's length
        # when the run is shorter than the kernel).
        full = np.convolve((emg > 0.0).astype(float), np.ones(2 * k2 + 1))
        aeb = full[k2 : k2 + n] > 0.0
    else:
        aeb = np.zeros(n, dtype=bool)
    ok = ~aeb
    out["envelope_decel_ratio"] = float((d2 / env.decel(v))[ok].max()) if ok.any() else 0.0
    jerk = np.zeros(n)
    h = k1 // 2
    if n > k1:
        jerk[h : n - (k1 - h)] = (d_s[k1:] - d_s[:-k1]) / (k1 * dt)
    out["jerk"] = float(jerk[ok].max()) if ok.any() else 0.0
    out["envelope_jerk_ratio"] = float((jerk / env.jerk(v))[ok].max()) if ok.any() else 0.0
    out["end_speed"] = float(v[-1])
    if tko is not None:
        out["takeover_time"] = float((tko > 0.5).sum() * dt)
    if emg is not None:
        out["emergency_time"] = float((emg > 0.0).sum() * dt)
    stand = v < 0.05
    stand_runs = [(i, j) for i, j in _runs(stand) if (j - i) * dt >= 0.5]
    if stand_runs:
        out["hold_drift"] = float(max(pos[i:j].max() - pos[i:j].min() for i, j in stand_runs))
    if g is not None:
        lead = np.isfinite(g)
        if lead.any():
            out["gap"] = float(g[lead].min())
            out["collision"] = bool((g[lead] <= 0.0).any())
            moving = lead & (v > 1.0)
            if moving.any():
                out["time_gap"] = float((g[moving] / v[moving]).min())
            if vl is not None:
                closing = v - vl
                c = lead & (closing > 0.1) & (np.nan_to_num(g, posinf=0.0) >= 0.0)
                out["ttc"] = float((g[c] / closing[c]).min()) if c.any() else math.inf
        else:
            out["collision"] = False
        gaps = [float(g[i]) for i, _ in stand_runs if math.isfinite(g[i])]
        if gaps:
            out["standstill_gap"] = (min(gaps), max(gaps))
        if vl is not None:
            out["resume_time"] = _resume_time(tg, v, vl, stand, dt)
            _steady(out, tg, v, g, vl, set_speed, time_gap, standstill_distance, settle_time, dt)
    elif math.isfinite(set_speed):
        _steady(out, tg, v, None, None, set_speed, time_gap, standstill_distance, settle_time, dt)
    if cmd is not None and (cmd > 0.0).any():
        on = np.flatnonzero(cmd > 0.0)
        i0, i1 = int(on[0]), int(on[-1]) + 1
        v_ref = v[i0] - np.concatenate(([0.0], np.cumsum(0.5 * (cmd[1:] + cmd[:-1]) * dt)))
        seg = slice(i0, i1)
        out["speed_tracking_error"] = float(np.abs(v[seg] - v_ref[seg]).max())
        brk = cmd > 0.2
        if brk.any():
            out["decel_tracking_error"] = float(np.sqrt(np.mean((d_s[brk] - cmd[brk]) ** 2)))
    if pt is not None and pw is not None:
        p_on = pt > 1e5
        if p_on.any():
            out["pressure_rms_error_bar"] = float(np.sqrt(np.mean(((pw - pt)[p_on] / 1e5) ** 2)))
    return out


def _resume_time(
    t: Array, v: Array, vl: Array, stand: NDArray[np.bool_], dt: float
) -> float | None:
    k1 = max(1, round(1.0 / dt))
    worst: float | None = None
    lead_stop = vl < 0.1
    for i, j in _runs(lead_stop):
        if j - i < k1 or j >= len(t) or not stand[j]:
            continue
        moved = np.flatnonzero(v[j:] > 0.1)
        r = float(t[j + moved[0]] - t[j]) if len(moved) else math.inf
        worst = r if worst is None else max(worst, r)
    return worst


def _steady(
    out: dict[str, Figure],
    t: Array,
    v: Array,
    g: Array | None,
    vl: Array | None,
    set_speed: float,
    time_gap: float,
    d0: float,
    settle: float,
    dt: float,
) -> None:
    """Gap and speed errors in steady following and steady cruise (see the docstring)."""
    if not (math.isfinite(set_speed) and math.isfinite(time_gap) and math.isfinite(d0)):
        return
    n = len(t)
    k = max(1, round(settle / dt))
    if n <= k:
        return
    gg = g if g is not None else np.full(n, np.inf)
    lead = np.isfinite(gg)
    vlead = vl if vl is not None else np.zeros(n)
    d_des = d0 + time_gap * v
    follow_now = lead & (vlead < set_speed - 0.5) & (v > 1.0)
    cruise_now = ~lead | ((vlead > set_speed + 0.5) & (gg > d_des))
    tail = max(1, round(STEADY_TAIL / dt))
    follow = np.zeros(n, dtype=bool)
    cruise = np.zeros(n, dtype=bool)
    for i0, i1 in _runs(follow_now):
        # The constant-lead-speed part at the end of this following phase.
        same = np.abs(vlead[i0:i1] - vlead[i1 - 1]) < 0.3
        start = i1 - (np.flatnonzero(~same[::-1])[0] if (~same).any() else i1 - i0)
        if i1 - start >= k + tail:
            follow[i1 - tail : i1] = True
    for i0, i1 in _runs(cruise_now):
        if i1 - i0 >= k + tail:
            cruise[i1 - tail : i1] = True
    errs: list[float] = []
    if follow.any():
        out["gap_error"] = float(np.abs(gg[follow] - d_des[follow]).max())
        errs.append(float(np.abs(v[follow] - vlead[follow]).max()))
    if cruise.any():
        errs.append(float(np.abs(v[cruise] - set_speed).max()))
    if errs:
        out["speed_error"] = max(errs)


def check(
    figs: dict[str, Figure], limits: dict[str, float], collision_matters: bool = True
) -> list[Verdict]:
    """One verdict per limit (a figure not measured fails), and "no collision" first."""
    res: list[Verdict] = []
    if collision_matters:
        c = figs.get("collision")
        res.append(Verdict("no_collision", "collision", "max", 0.0, float(bool(c)), c is False))
    for key, bound in limits.items():
        fig, sense = limit_figure(key)
        raw = figs.get(fig)
        val: float | None
        if raw is None:
            val = None
        elif isinstance(raw, tuple):
            val = raw[0] if sense == "min" else raw[1]
        else:
            val = float(raw)
        if val is None or math.isnan(val):
            ok = False
        else:
            ok = val >= bound if sense == "min" else val <= bound
        res.append(Verdict(key, fig, sense, bound, val, ok))
    return res


def format_figure(x: Figure) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, tuple):
        return f"{x[0]:.2f}-{x[1]:.2f}"
    return "inf" if math.isinf(x) else f"{x:.3g}"
