"""Fault matrix figures for docs/reliability.md: detection and reaction time of every
injectable plant fault, injected while holding 50 bar (rod at rest) and during a 50 -> 100 bar
apply (rod moving), through the plant core + plausibility monitor + controller core loop that
tests/test_faults.py uses; then the hand-back from the HCU backup to the booster after the
controller fell silent. Times are sim time (deterministic; wall time does not enter).

    python benchmarks/fault_matrix.py            (about 40 s of CPU; writes docs/fault_matrix.json
                                                  and docs/fault_matrix.md, the tables from it)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the shared closed loop (tests/fault_loop.py)

from ebooster_common import paramspec, scenario  # noqa: E402
from ebooster_control.cascade import ControllerParams  # noqa: E402
from ebooster_control.inverse_model import InverseModelParams  # noqa: E402
from ebooster_control.monitor import (  # noqa: E402
    FAULT_COMPONENTS,
    LEVEL_NAMES,
    OK,
    Fault,
    MonitorConfig,
)
from ebooster_plant.params import PlantParams  # noqa: E402
from ebooster_plant.plant import FAULTS  # noqa: E402
from fault_loop import FaultTrace, run_loop  # noqa: E402

BAR = 1e5
CONDITIONS = {"hold": 1.0, "apply": 1.32}  # fault time [s]: holding 50 bar / mid 100 bar step
#: (target [bar], controller silent from, to [s]); tests/test_faults.py asserts the same cases
HANDBACK_CASES = [(p, 1.0, 1.6) for p in (5.0, 12.0, 21.5, 50.0, 100.0)] + [
    (p, 1.0, 1.0 + gap)
    for p in (50.0, 100.0)
    for gap in (0.012, 0.018, 0.024, 0.030, 0.036, 0.038)
]


BASE = {"duration": 5.0, "road": {"mu": 1.0, "grade": 0.0}, "ego": {"speed": 0.0}}
MOVING = {**BASE, "ego": {"speed": 25.0}}
#: The component each injected fault must be named as.
EXPECTED = {
    "booster_failed": "DRIVE",
    "phase_loss": "DRIVE_TORQUE",
    "angle_sensor": "ANGLE_SENSOR",
    "pressure_sensor_stuck": "PRESSURE_SENSOR_STUCK",
    "pressure_sensor_dropout": "PRESSURE_SENSOR_DROPOUT",
    "pressure_sensor_drift": "PRESSURE_SENSOR_DRIFT",
    "inlet_valve_stuck": "INLET_VALVE_STUCK",
}
#: Double faults: (the first at 1.0 s, the second, when [s]).
DOUBLE = [
    ("inlet_valve_stuck", "pressure_sensor_dropout", 1.8),
    ("inlet_valve_stuck", "pressure_sensor_drift", 1.8),
    ("booster_failed", "pump_failed", 1.0),
    ("phase_loss", "pump_failed", 1.0),
]


def decel_request(t: float) -> float:
    return 0.0 if t < 0.5 else (2.0 if t < 1.5 else 4.0)


def target(t: float) -> float:
    return 0.0 if t < 0.1 else (50 * BAR if t < 1.3 else 100 * BAR)


def reaction(tr: FaultTrace, t_f: float) -> str:
    if tr.detected_at is None:
        return "-"
    bk = tr.first(tr.backup, after=t_f)
    if bk is not None:
        return f"drive off, HCU backup brakes {(bk - t_f) * 1e3:.0f} ms after the fault"
    if tr.level[-1] == OK:
        return "pressure control on the sensor goes on (the other wheels brake)"
    return "position control on the learned PV curve (same sample)"


def error_until_detected(tr: FaultTrace, healthy: FaultTrace, t_f: float) -> str:
    """Largest |wheel - the same wheel in the healthy run| from the fault to its detection
    [bar] (FL excluded: a stuck FL inlet cuts that wheel off): what the fault did to the
    braking while it was not yet known."""
    if tr.detected_at is None:
        return "-"
    err = max(
        abs(p - q) / BAR
        for k, t in enumerate(tr.t)
        if t_f <= t <= tr.detected_at
        for p, q in zip(tr.p_wheel[k][1:], healthy.p_wheel[k][1:])
    )
    return f"{err:.1f} bar"


def handback(pp: PlantParams, cp: ControllerParams, mp: MonitorConfig) -> list[dict[str, Any]]:
    """The hand-back from the HCU backup to the booster: the controller falls silent while
    holding a target (the backup brakes it) and answers again (a restarted process, or a
    starved one): when the hand-back starts after the restart (the drive qualified), how long
    it takes (the USVs open), largest overshoot and dip of the wheels."""
    rows = []
    for p_bar, t0, t1 in HANDBACK_CASES:
        sc = scenario.parse(BASE, "handback")
        tr = run_loop(
            pp,
            cp,
            mp.monitor,
            sc,
            lambda t, p_bar=p_bar: 0.0 if t < 0.1 else p_bar * BAR,
            t1 + pp.abs.qualify_time + 0.4,
            controller_alive=lambda t, t0=t0, t1=t1: not t0 <= t < t1,
        )
        k0 = next(k for k, t in enumerate(tr.t) if t >= t1)
        hb = tr.first(tr.handback, after=t1)
        opened = tr.first([not h for h in tr.handback], after=hb or t1)
        over = max(max(w) - tr.target[k] for k, w in enumerate(tr.p_wheel) if k >= k0) / BAR
        dip = max(tr.target[k] - min(w) for k, w in enumerate(tr.p_wheel) if k >= k0) / BAR
        rows.append(
            {
                "kind": "restart" if t1 - t0 > 0.1 else "starved",
                "target_bar": p_bar,
                "backup_ms": (t1 - t0) * 1e3,
                "starts_after_ms": ((hb or t1) - t1) * 1e3,
                "usvs_open_after_ms": ((opened or t1) - (hb or t1)) * 1e3,
                "overshoot_bar": round(over, 2),
                "dip_bar": round(dip, 2),
            }
        )
    return rows


def error_after(tr: FaultTrace, t0: float) -> float:
    """Largest |wheel - target| over the last 0.3 s of the run [bar] (the settled error)."""
    k0 = next(k for k, t in enumerate(tr.t) if t >= t0)
    return max(
        abs(p - tr.target[k]) / BAR for k in range(k0, len(tr.t)) for p in tr.p_wheel[k][1:]
    )


def first_effect(tr: FaultTrace, healthy: FaultTrace, t_f: float) -> float | None:
    """When the fault first moved a wheel (any of the four) 1 bar off the healthy run [s]."""
    for k, t in enumerate(tr.t):
        if t >= t_f and any(abs(p - q) >= BAR for p, q in zip(tr.p_wheel[k], healthy.p_wheel[k])):
            return t
    return None


def fault_row(
    name: str, cond: str, t_f: float, tr: FaultTrace, healthy: FaultTrace
) -> dict[str, Any]:
    det = tr.detected_at
    eff = first_effect(tr, healthy, t_f)
    row: dict[str, Any] = {
        "fault": name,
        "injected": cond,
        "detected_after_ms": None if det is None else round((det - t_f) * 1e3),
        "effect_1bar_after_ms": None if eff is None else round((eff - t_f) * 1e3),
        # detection after the fault's first 1 bar effect (negative: found before it had one)
        "detected_after_effect_ms": None
        if det is None or eff is None
        else round((det - eff) * 1e3),
        "error_until_detected_bar": error_until_detected(tr, healthy, t_f),
        "reaction": reaction(tr, t_f),
        "level": LEVEL_NAMES[tr.level[-1]],
        "code": Fault(tr.codes[-1]).name,
        "component": FAULT_COMPONENTS[Fault(tr.codes[-1])],
        "text": tr.reasons[0] if tr.reasons else "",
        "settled_error_bar": round(error_after(tr, 2.1), 2),
    }
    if name == "pressure_sensor_drift" and det is not None:
        # the injected drift is 20 bar/s: it crosses 2 bar 0.1 s after the injection
        row["detected_after_2bar_drift_ms"] = round((det - t_f - 0.1) * 1e3)
    return row


def decel_rows(
    pp: PlantParams, cp: ControllerParams, mp: MonitorConfig, ip: InverseModelParams
) -> list[dict[str, Any]]:
    """A stuck inlet valve on a moving car (25 m/s) through the inverse model (its
    effectiveness estimate and deceleration feedback): 2 m/s^2 from 0.5 s, 4 m/s^2 from 1.5 s,
    the valve stuck before the brake (0.1 s) or while holding 2 m/s^2 (1.0 s); settled
    deceleration error over 3.0-4.0 s against the request."""
    rows = []
    for t_f in (None, 0.1, 1.0):
        faults = [] if t_f is None else [{"t": t_f, "fault": "inlet_valve_stuck"}]
        sc = scenario.parse({**MOVING, "faults": faults}, "valve_moving")
        tr = run_loop(pp, cp, mp.monitor, sc, None, 4.0, decel=(ip, decel_request))
        k0 = next(k for k, t in enumerate(tr.t[::10]) if t >= 3.0)
        err = max(abs(d - r) / r for d, r in zip(tr.decel[k0:], tr.decel_request[k0:]))
        rows.append(
            {
                "fault": "none" if t_f is None else "inlet_valve_stuck",
                "injected_s": t_f,
                "detected_s": tr.detected_at,
                "code": Fault(tr.codes[-1]).name,
                "settled_decel_error_pct": round(err * 100, 2),
            }
        )
    return rows


def double_rows(
    pp: PlantParams, cp: ControllerParams, mp: MonitorConfig, healthy: FaultTrace
) -> list[dict[str, Any]]:
    """Double faults where a single fault's reaction rests on a part that fails too."""
    rows = []
    for first, second, t2 in DOUBLE:
        faults = [{"t": 1.0, "fault": first}, {"t": t2, "fault": second}]
        sc = scenario.parse({**BASE, "faults": faults}, f"{first}+{second}")
        tr = run_loop(pp, cp, mp.monitor, sc, target, 2.4)
        k2 = next(k for k, t in enumerate(tr.t) if t >= t2)
        detections = sorted({(t, c) for t, c in zip(tr.t, tr.codes) if c}, key=lambda x: x[0])
        found = []
        for t, c in detections:
            if not found or found[-1][1] != c:
                found.append((t, c))
        rows.append(
            {
                "faults": f"{first} (1.0 s) + {second} ({t2} s)",
                "found": [f"{Fault(c).name} after {(t - 1.0) * 1e3:.0f} ms" for t, c in found],
                "level": LEVEL_NAMES[tr.level[-1]],
                "backup": any(tr.backup[k2:]),
                "wheels_at_end_bar": [round(p / BAR, 1) for p in tr.p_wheel[-1]],
                "target_at_end_bar": round(tr.target[-1] / BAR, 1),
                "settled_error_bar": round(error_after(tr, 2.1), 2),
            }
        )
    return rows


def goals(rows: list[dict[str, Any]], dec: list[dict[str, Any]]) -> dict[str, Any]:
    """Issue 17's goal 2, each with its figure and verdict."""
    named = {r["fault"]: r["code"] for r in rows if r["fault"] != "pump_failed"}
    wrong = {f: c for f, c in named.items() if EXPECTED[f] != c}
    valve = [d for d in dec if d["fault"] == "inlet_valve_stuck"]
    sensor = [r["settled_error_bar"] for r in rows if r["fault"].startswith("pressure_sensor")]
    drift = [
        r["detected_after_2bar_drift_ms"] for r in rows if "detected_after_2bar_drift_ms" in r
    ]
    late = [
        f"{r['fault']} ({r['injected']}) {r['detected_after_effect_ms']} ms"
        for r in rows
        if r["detected_after_effect_ms"] is not None and r["detected_after_effect_ms"] > 50
    ]
    return {
        "named_as_component": {"met": not wrong, "wrong": wrong},
        "valve_decel_error_le_10pct": {
            "met": all(d["settled_decel_error_pct"] <= 10 for d in valve),
            "figures_pct": [d["settled_decel_error_pct"] for d in valve],
        },
        "sensor_fault_settled_le_2bar": {"met": max(sensor) <= 2.0, "figures_bar": sensor},
        "drift_le_100ms_after_2bar": {"met": max(drift) <= 100, "figures_ms": drift},
        "detection_le_50ms_after_1bar_effect": {"met": not late, "late": late},
    }


def _figure(v: Any) -> str:
    """A goal's figures as the table shows them (the same from the run and from its JSON)."""
    if isinstance(v, dict):
        return ", ".join(f"{a} {_figure(b)}" for a, b in v.items()) or "none"
    if isinstance(v, (list, tuple)):
        return ", ".join(_figure(x) for x in v) or "none"
    return str(v)


def markdown(data: dict[str, Any]) -> str:
    """The tables of docs/fault_matrix.md, from the JSON."""
    out = [
        "# Fault matrix (generated)",
        "",
        "Written by `python benchmarks/fault_matrix.py` from `docs/fault_matrix.json` (sim time,",
        "deterministic); what the columns mean and how the monitor decides: docs/reliability.md,",
        '"Fault matrix".',
        "",
        "| fault | injected | detected after | 1 bar effect after | detected after the effect "
        "| error until detected | component (code) | level | reaction | settled error |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    ms = lambda v: "-" if v is None else f"{v} ms"  # noqa: E731
    for r in data["single"]:
        out.append(
            f"| {r['fault']} | {r['injected']} | {ms(r['detected_after_ms'])} | "
            f"{ms(r['effect_1bar_after_ms'])} | {ms(r['detected_after_effect_ms'])} | "
            f"{r['error_until_detected_bar']} | {r['component']} ({r['code']}) | {r['level']} | "
            f"{r['reaction']} | {r['settled_error_bar']:.1f} bar |"
        )
    out += [
        "",
        "Stuck inlet valve on a moving car (25 m/s; 2 m/s^2 from 0.5 s, 4 m/s^2 from 1.5 s),",
        "the inverse model in the loop; settled deceleration error over 3-4 s:",
        "",
        "| fault | injected | detected | code | settled decel error |",
        "|---|---|---|---|---|",
    ]
    for d in data["moving"]:
        t = lambda v: "-" if v is None else f"{v:.3f} s"  # noqa: E731
        out.append(
            f"| {d['fault']} | {t(d['injected_s'])} | {t(d['detected_s'])} | {d['code']} | "
            f"{d['settled_decel_error_pct']:.2f} % |"
        )
    out += [
        "",
        "Double faults (the hold / 50 -> 100 bar profile of the single faults):",
        "",
        "| faults | found | level | HCU backup after the second | wheels at the end | target "
        "| settled error (FR, RL, RR) |",
        "|---|---|---|---|---|---|---|",
    ]
    for d in data["double"]:
        out.append(
            f"| {d['faults']} | {'; '.join(d['found']) or '-'} | {d['level']} | "
            f"{'yes' if d['backup'] else 'no'} | {d['wheels_at_end_bar']} bar | "
            f"{d['target_at_end_bar']} bar | {d['settled_error_bar']:.1f} bar |"
        )
    out += ["", "Goals (issue 17, goal 2):", "", "| goal | met | figures |", "|---|---|---|"]
    for k, g in data["goals"].items():
        figs = "; ".join(f"{a}: {_figure(b)}" for a, b in g.items() if a != "met")
        out.append(f"| {k} | {'yes' if g['met'] else 'no'} | {figs} |")
    out += ["", "| hand-back case | target | backup for | hand-back starts after "
            "| USVs open after | overshoot | dip |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for h in data["handback"]:
        out.append(
            f"| controller {h['kind']} | {h['target_bar']:.0f} bar | {h['backup_ms']:.0f} ms | "
            f"{h['starts_after_ms']:.0f} ms | {h['usvs_open_after_ms']:.0f} ms | "
            f"{h['overshoot_bar']:+.1f} bar | {h['dip_bar']:.1f} bar |"
        )
    return "\n".join(out) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs", help="JSON and md go here")
    args = ap.parse_args()
    cfg = ROOT / "config"
    pp = paramspec.load(PlantParams, cfg / "plant.yaml", "plant")
    cp = paramspec.load(ControllerParams, cfg / "pressure_controller.yaml", "pressure_controller")
    mp = paramspec.load(MonitorConfig, cfg / "pressure_controller.yaml", "pressure_controller")
    ip = paramspec.load(InverseModelParams, cfg / "inverse_model.yaml", "inverse_model")
    healthy = run_loop(pp, cp, mp.monitor, scenario.parse(BASE, "none"), target, 2.4)
    rows = []
    for name in FAULTS:
        if name == "none":
            continue
        for cond, t_f in CONDITIONS.items():
            sc = scenario.parse({**BASE, "faults": [{"t": t_f, "fault": name}]}, name)
            rows.append(
                fault_row(name, cond, t_f, run_loop(pp, cp, mp.monitor, sc, target, 2.4), healthy)
            )
    dec = decel_rows(pp, cp, mp, ip)
    data = {
        "single": rows,
        "moving": dec,
        "double": double_rows(pp, cp, mp, healthy),
        "goals": goals(rows, dec),
        "handback": handback(pp, cp, mp),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "fault_matrix.json").write_text(json.dumps(data, indent=1) + "\n")
    md = markdown(data)
    (args.out / "fault_matrix.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
