"""Benchmark of the identification from bags (ebooster_tools.identify, issue 20).

For the nominal plant and each spread corner (bench_control.spread_corners: PV stiffness
+-15 %, friction +-30 %, pad mu +-20 %, mass +40 %), sensor noise on: the excitation scenario
(config/scenarios/identification.yaml) runs offline (``offline.simulate``) and is written to a
bag of /ebooster/state, /ebooster/motor_cmd and /vehicle/state (``offline.write_bag``); the bag
is identified and every estimate scored against THAT plant's truth (read here only to score).
Then the controller and the inverse model configured from the overlay, with no online learning
(PV adaptation and effectiveness estimate off), run the nominal control goals on that plant:
0->80 bar step, 1 Hz 10-50 bar sine (bench_control.pressure_loop), the Fig. 10 trapezoid
(offline closed loop). Also identified: the default ACC run (full_speed_acc) alone.

    python benchmarks/bench_identify.py [--quick]   -> docs/identification_benchmark.{json,md}
    python benchmarks/bench_identify.py --markdown  (the tables again from the JSON)
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

import bench_control as bc  # benchmarks/ (this script's folder is on the path)
import numpy as np
import yaml

from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_plant.params import PlantParams
from ebooster_tools import identification as idf
from ebooster_tools import identify, offline

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
BAR = 1e5
#: Goals (issue 20): relative error of each estimate against the plant's truth.
TOLERANCE = {"friction": 0.10, "other": 0.05}
FRICTION = ("coulomb_friction", "load_friction", "viscous_friction")


def truth(pp: PlantParams) -> dict[str, float]:
    """The plant's true values of what the fit estimates (scoring only)."""
    tr, mo = pp.transmission, pp.motor
    n = tr.ratio
    return {
        "dead_time": (pp.sensors.delay_samples + 1) * pp.sim.state_period,
        "torque_constant": mo.torque_constant,
        "rotor_inertia": mo.rotor_inertia,
        "coulomb_friction": tr.coulomb_friction,
        "load_friction": tr.load_friction,
        "viscous_friction": tr.viscous_friction + mo.viscous_friction * n * n,
        "spring_preload": tr.return_spring_preload,
        "spring_rate": tr.return_spring_rate,
        "effectiveness": identify.plant_theta(pp),
    }


def pv_error(res: idf.Result, pp: PlantParams) -> tuple[float, float]:
    """The fitted PV curve against the plant's static one: (largest error of the travel from
    5 bar to each pressure over 10-80 bar, relative to the truth's 5 -> 80 bar travel; the
    offset at 40 bar [m]). The offset is not the plant's: where the rod seals the ports
    depends on how fast it passed them (the fluid they trap), which the static curve leaves
    out and the controller learns per brake."""
    if res.pv_q is None:
        return math.inf, math.nan
    p = np.concatenate([[5.0], np.linspace(10, 80, 15)]) * BAR
    x_true = identify.plant_pv(pp, p)
    x_fit = idf.pv_model(res.pv_q, p, np.zeros_like(p))
    d_true, d_fit = x_true[1:] - x_true[0], x_fit[1:] - x_fit[0]
    offset = float(np.interp(40 * BAR, p, x_fit - x_true))
    return float(np.max(np.abs(d_fit - d_true)) / d_true[-1]), offset


def score(res: idf.Result, pp: PlantParams) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, t in truth(pp).items():
        e = res.estimates.get(k)
        if e is None:
            continue
        tol = TOLERANCE["friction" if k in FRICTION else "other"]
        rel = (e.value - t) / t if t else math.nan
        out[k] = {
            "estimate": e.value,
            "std": e.std,
            "truth": t,
            "error": rel,
            "identifiable": e.identifiable,
            "goal": tol,
            "met": bool(e.identifiable and abs(rel) <= tol),
        }
    pe, offset = pv_error(res, pp)
    ok = res.get("pv_travel_10bar") is not None
    out["pv_curve"] = {
        "error": pe,
        "offset_mm": offset * 1e3,
        "identifiable": ok,
        "goal": TOLERANCE["other"],
        "met": bool(ok and pe <= TOLERANCE["other"]),
        "hysteresis_mm": res.estimates["pv_hysteresis"].value * 1e3,
        "hysteresis_std_mm": res.estimates["pv_hysteresis"].std * 1e3,
        "range_bar": [x / BAR for x in res.pv_range],
    }
    return out


def control_goals(pp: PlantParams, overlay_path: Path | None) -> dict[str, float]:
    """The nominal control goals on plant ``pp`` with the controller and the inverse model
    from the overlay (None: the config files alone), no online learning."""
    cp, ip_unused = offline.load_configs(CONFIG, overlay_path)[1:3]
    del ip_unused
    mp = paramspec.replace_flat(bc.load_monitor(), {"adaptation.enabled": False})
    step = bc.STEPS[2]
    r = bc.pressure_loop(pp, cp, step.profile(), step.duration, bc.PRESSURE_TEST_PERIOD, mp)
    f = bc.step_figures(r, step)
    lim = bc.physical_rise_limit(pp, step.p_end)
    sine = bc.SINES[0]
    rs = bc.pressure_loop(pp, cp, sine.profile(), sine.duration, bc.PRESSURE_TEST_PERIOD, mp)
    fs = bc.sine_figures(rs, sine)
    sc = bc.fig10_scenario("trapezoid")
    run = offline.simulate(sc, CONFIG, plant_params=pp, overlay=overlay_path, learning=False)
    tr = run.trace
    d, v_ref = bc.speed_reference(sc, np.asarray(tr.t), CONFIG)
    fr = bc.Fig10Run(
        np.asarray(tr.t),
        np.asarray(tr.speed),
        v_ref,
        np.asarray(tr.accel),
        d,
        np.asarray(tr.p_target),
        np.asarray(tr.p_wheel),
    )
    f10 = bc.fig10_figures(fr, sc)
    return {
        "rise_ratio": f["rise"] / lim if lim else math.nan,
        "overshoot_bar": f["overshoot"],
        "sine_rms_bar": fs["rms"],
        "sine_lag_deg": fs["lag"],
        "fig10_speed_error": f10["speed_err"],
        "fig10_plateau_rms_bar": f10["plateau_rms"],
    }


#: The nominal goals (docs/control_benchmark.md): figure -> largest value.
CONTROL_GOALS = {
    "rise_ratio": 1.25,
    "overshoot_bar": 1.0,
    "sine_rms_bar": 0.5,
    "sine_lag_deg": 10.0,
    "fig10_speed_error": 0.3,
    "fig10_plateau_rms_bar": 0.1,
}


def one(label: str, pp: PlantParams, scenario: str, work: Path, control: bool) -> dict[str, Any]:
    sc = scenario_mod.load(scenario_mod.find(scenario, CONFIG))
    bag = work / f"{scenario}-{len(list(work.iterdir()))}"
    offline.write_bag(bag, offline.simulate(sc, CONFIG, plant_params=pp))
    nom, cp, ip = identify.load_nominal(CONFIG)
    res = idf.identify([identify.read_record(bag)], nom)
    ov = identify.overlay(res, nom, cp, ip, pp, {"pressure_controller", "inverse_model"})
    path = work / f"{bag.name}.yaml"
    identify.write_overlay(path, ov, res, [bag])
    out: dict[str, Any] = {"plant": label, "scenario": scenario, "scores": score(res, pp)}
    if control:
        for key, ovl in (("control", path), ("control_without_overlay", None)):
            c = control_goals(pp, ovl)
            out[key] = {
                k: {"value": v, "goal": CONTROL_GOALS[k], "met": bool(abs(v) <= CONTROL_GOALS[k])}
                for k, v in c.items()
            }
    print(
        f"  {label} / {scenario}: "
        + ", ".join(
            f"{k} {v['error']:+.1%}{'' if v['identifiable'] else ' (n.i.)'}"
            for k, v in out["scores"].items()
        )
    )
    return out


def _fmt_err(v: dict[str, Any]) -> str:
    if not v["identifiable"]:
        return "not identifiable"
    return f"{v['error']:+.1%}" + ("" if v["met"] else " (x)")


def markdown(res: dict[str, Any]) -> str:
    runs = res["runs"]
    keys = list(runs[0]["scores"])
    lines = [
        "# Identification benchmark (ebooster_tools.identify)",
        "",
        f"Made by `{res['command']}`. Each plant records `config/scenarios/identification.yaml`"
        " offline with the sensor noise on, to a bag of /ebooster/state, /ebooster/motor_cmd"
        " and /vehicle/state only; the bag is identified and each estimate compared with THAT"
        " plant's truth (relative error; goal 5 %, friction 10 %; (x): goal missed). PV curve:"
        " largest error of the fitted travel beyond the port point over 10-80 bar."
        " Effectiveness: deceleration per pascal, mass and pad mu together (the plant's"
        " brake factors over its wheel radius and its mass with the wheels'). Dead time: from"
        " the sample a command answers to the drive applying it (sensor delay + the offline"
        " runner's 1-sample hop).",
        "",
        "| plant | " + " | ".join(keys) + " |",
        "|---|" + "---|" * len(keys),
    ]
    for r in runs:
        s = r["scores"]
        lines.append(
            f"| {r['plant']} ({r['scenario']}) | "
            + " | ".join(_fmt_err(s[k]) for k in keys)
            + " |"
        )
    lines += [
        "",
        "PV curve details (build-release hysteresis h of the fit, 1 sigma; the fitted curve's"
        " offset from the plant's static curve at 40 bar: the fluid the ports trap, which the"
        " static curve leaves out):",
        "",
        "| plant | hysteresis | offset at 40 bar | pressures seen |",
        "|---|---|---|---|",
    ]
    for r in runs:
        pv = r["scores"]["pv_curve"]
        lines.append(
            f"| {r['plant']} ({r['scenario']}) | {pv['hysteresis_mm'] * 1e3:.1f} +- "
            f"{pv['hysteresis_std_mm'] * 1e3:.1f} um | {pv['offset_mm']:+.2f} mm | "
            f"{pv['range_bar'][0]:.1f}-{pv['range_bar'][1]:.0f} bar |"
        )
    lines += [
        "",
        "Controller and inverse model configured from each overlay, online learning off (PV"
        " adaptation, effectiveness estimate), on the plant the overlay was fitted on: the"
        " nominal control goals (docs/control_benchmark.md); *config alone*: the same without"
        " the overlay (the shipped nominal models, learning off), for comparison.",
        "",
        "| plant | " + " | ".join(f"{k} (<= {g:g})" for k, g in CONTROL_GOALS.items()) + " |",
        "|---|" + "---|" * len(CONTROL_GOALS),
    ]
    for key, what in (("control", "overlay"), ("control_without_overlay", "config alone")):
        for r in runs:
            if key not in r:
                continue
            c = r[key]
            lines.append(
                f"| {r['plant']}, {what} | "
                + " | ".join(
                    f"{c[k]['value']:.3g}" + ("" if c[k]["met"] else " (x)") for k in CONTROL_GOALS
                )
                + " |"
            )
    lines += [
        "",
        "Reading the tables. *Not identifiable*: the parameter's standard error over the run"
        " exceeds 10 % of its prior (`identification.IDENTIFIABLE`); it is fixed at the prior"
        " (the configured nominal model) for the other fits and left out of the overlay; the"
        " error column then has no estimate to score. The viscous friction and the spring rate"
        " are so on every plant: at the sliding speeds the excitation reaches with the"
        " controller's own limits the viscous force is a few to ~20 N beside the Coulomb level"
        " and the loads' hundreds, and the spring's rate over the few millimetres of travel"
        " with pressure is nearly collinear with its preload and the load. Kept at the prior,"
        " their error moves into the Coulomb level, which on the friction -30 % plants also"
        " carries a few newtons that the rod equation leaves out (the size of the hydraulic"
        " force's change over a fraction of a millisecond while the rod slides): there the"
        " Coulomb friction misses its 10 %. Effectiveness"
        " is mass and pad mu together (a pad 20 % weaker and a car 40 % heavier brake alike on"
        " the pressure and the accelerometer). The PV curve's offset and its low end are not"
        " the plant's static ones: the fluid the compensation ports trap as the rod passes"
        " them moves the curve by the same ~0.7 mm on every plant; the fitted curve is the one"
        " the controller meets, its shape (the score) the plant's. The build-release"
        " hysteresis comes out at a few micrometres: the plant's quasi-static curve has none"
        " (its hysteresis is the valves' flow, which the quasi-static samples leave out). The"
        " default ACC run brakes smoothly to at most the pressures in its row: it shows the"
        " torque constant, the effectiveness and the curve up to there (the 80 bar score"
        " extrapolates), but the rod never slides long enough at load for the friction and"
        " the inertia.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="two spread corners instead of eight")
    ap.add_argument(
        "--markdown", action="store_true", help="only the tables, from the JSON of the last run"
    )
    ns = ap.parse_args(argv)
    docs = ROOT / "docs"
    if ns.markdown:
        res = json.loads((docs / "identification_benchmark.json").read_text())
        (docs / "identification_benchmark.md").write_text(markdown(res))
        return 0
    pp = bc.load_params()[0]
    corners = bc.spread_corners(ns.quick)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        runs.append(one("nominal", pp, "identification", work, True))
        for s in corners:
            runs.append(one(s.label, bc.spread_plant(pp, s), "identification", work, True))
        runs.append(one("nominal", pp, "full_speed_acc", work, False))
    cmd = "python benchmarks/bench_identify.py" + (" --quick" if ns.quick else "")
    res = {"command": cmd, "runs": runs}
    (docs / "identification_benchmark.json").write_text(json.dumps(res, indent=2) + "\n")
    (docs / "identification_benchmark.md").write_text(markdown(res))
    print(
        yaml.safe_dump(
            {"written": ["docs/identification_benchmark.json", "docs/identification_benchmark.md"]}
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
