"""Identify the booster and the brake from bags, and check a model against a bag (no ROS).

    python -m ebooster_tools.identify BAG [BAG...] --out params.yaml [--report DIR]
    python -m ebooster_tools.identify --validate BAG --params params.yaml [--report DIR]

The fit (``identification``) reads only /ebooster/state, /ebooster/motor_cmd and
/vehicle/state. It starts from the configured models (``--config``: the controller's nominal
model in pressure_controller.yaml, the inverse model's vehicle) and writes a params overlay
(``paramspec.read_overlay``; ``scripts/start_graph.sh --params`` and
``python -m ebooster_tools.offline --params`` take it) with a section per node
(``--target``): ``pressure_controller`` (its nominal model), ``inverse_model`` (the brake
factors), ``plant`` (the simulated plant's parameters: the PV terms scaled by the fitted
stiff slope over the plant file's own, the brake by the fitted effectiveness over the plant
file's, since an MC sensor cannot tell front from rear nor a pad from a payload; not the dead
travel and the take-up on their own, since the port point and take-up a run shows include the
fluid the ports trapped, which the plant models itself). A parameter the bags do not excite
is left out of the overlay and listed as not identifiable.

``--validate`` replays the bag's I* (after the bag's dead time) and drive torque through the
plant model configured with the overlay, from the bag's first speed, and reports the RMS and
largest errors of MC pressure, rod travel and vehicle speed, with a plot.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_control.cascade import ControllerParams
from ebooster_control.inverse_model import InverseModelParams
from ebooster_plant.hydraulics import Hydraulics
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import Plant
from ebooster_tools import identification as idf
from ebooster_tools.bag import BagReader, scenario_epoch

STATE = ["seq", "motor_angle", "current_q", "mc_pressure", "drive_state"]
STATE += ["abs_active", "backup_active"]
CMD = ["state_seq", "current_ref"]
VEHICLE = ["header.stamp.sec", "header.stamp.nanosec", "speed", "acceleration", "drive_torque"]


def read_record(path: Path) -> idf.Record:
    """The signals the fit uses from a bag (``identification.Record``)."""
    with BagReader(path) as r:
        missing = [t for t in ("/ebooster/state", "/ebooster/motor_cmd") if t not in r.topics]
        if missing:
            raise ValueError(f"{path}: no {', '.join(missing)}")
        want: dict[str, Any] = {"/ebooster/state": STATE, "/ebooster/motor_cmd": CMD}
        if "/vehicle/state" in r.topics:
            want["/vehicle/state"] = VEHICLE
        data = r.read(want)
        epoch = scenario_epoch(r)
    _, st = data["/ebooster/state"]
    seq = st["seq"].astype(np.int64)
    order = np.argsort(seq, kind="stable")
    seq = seq[order]
    keep = np.concatenate([[True], np.diff(seq) > 0])
    idx = order[keep]
    seq = seq[keep]
    period = 1e-3
    t = seq * period
    _, mc = data["/ebooster/motor_cmd"]
    cmd = np.full(len(seq), np.nan)
    pos = np.searchsorted(seq, mc["state_seq"].astype(np.int64))
    hit = (pos < len(seq)) & (seq[np.minimum(pos, len(seq) - 1)] == mc["state_seq"])
    cmd[pos[hit]] = mc["current_ref"][hit]
    ok = (st["drive_state"][idx] == 0) & ~st["abs_active"][idx] & ~st["backup_active"][idx]
    if "/vehicle/state" in data:
        _, vs = data["/vehicle/state"]
        ns = vs["header.stamp.sec"].astype(np.int64) * 1_000_000_000 + vs[
            "header.stamp.nanosec"
        ].astype(np.int64)
        vt = (ns - epoch) * 1e-9
        o = np.argsort(vt)
        veh = [vt[o], vs["speed"][o], vs["acceleration"][o], vs["drive_torque"][o]]
    else:
        veh = [np.zeros(0)] * 4
    return idf.Record(
        t=t,
        angle=st["motor_angle"][idx].astype(np.float64),
        iq=st["current_q"][idx].astype(np.float64),
        p=st["mc_pressure"][idx].astype(np.float64),
        ok=np.asarray(ok, dtype=bool),
        cmd=cmd,
        vt=veh[0],
        speed=veh[1],
        accel=veh[2],
        drive=veh[3],
    )


def load_nominal(config: Path) -> tuple[idf.Nominal, ControllerParams, InverseModelParams]:
    """The configured models the fit starts from (never the plant's file)."""
    cp = paramspec.load(
        ControllerParams, config / "pressure_controller.yaml", "pressure_controller"
    )
    ip = paramspec.load(InverseModelParams, config / "inverse_model.yaml", "inverse_model")
    n, v = cp.nominal, ip.vehicle
    mass = v.mass * v.rotating_mass_factor
    theta = 2.0 * (v.front_brake_factor + v.rear_brake_factor) / (v.wheel_radius * mass)
    nom = idf.Nominal(
        ratio=n.ratio,
        piston_area=n.piston_area,
        torque_constant=n.torque_constant,
        rotor_inertia=n.rotor_inertia,
        moving_mass=n.moving_mass,
        coulomb_friction=n.coulomb_friction,
        load_friction=n.load_friction,
        viscous_friction=idf.VISCOUS_PRIOR,
        spring_rate=n.spring_rate,
        spring_preload=n.spring_preload,
        pv_travel=n.pv_travel,
        pv_pressure=n.pv_pressure,
        effectiveness=theta,
        mass=mass,
        wheel_radius=v.wheel_radius,
        pushout=v.pushout_pressure,
    )
    return nom, cp, ip


def plant_theta(pp: PlantParams) -> float:
    """Deceleration per pascal of a plant's brakes [m/s^2/Pa] (mass with the wheels')."""
    v = pp.vehicle
    kb = sum(pp.brakes.factor(i) for i in range(4))
    inertia = 2.0 * (v.front_wheel_inertia + v.rear_wheel_inertia)
    return kb / (v.wheel_radius * (v.mass + inertia / v.wheel_radius**2))


def plant_pv(pp: PlantParams, pressures: np.ndarray) -> np.ndarray:
    """A plant's static rod travel at each pressure [m] (ports shut, valves at rest)."""
    hyd = Hydraulics(pp.hydraulics)
    return np.array([hyd.static_pressure_travel(float(p)) for p in pressures])


def pv_params_of(pp: PlantParams) -> np.ndarray:
    """The PV model's parameters (``identification.pv_model``) fitted to a plant's static
    curve (for the ratios the plant overlay scales the plant file's curve by)."""
    from scipy.optimize import least_squares  # type: ignore[import-untyped]

    p = np.linspace(0.5, 150.0, 200) * idf.BAR
    x = plant_pv(pp, p)
    s = np.zeros_like(p)
    sol = least_squares(
        lambda q: idf.pv_model(q, p, s) - x,
        np.array([1.5e-3, 0.0, 0.005, 3.0, 1e-4]),
        bounds=([0.0, -1e-9, 0.0, 0.2, 0.0], [0.01, 1e-9, 0.03, 50.0, 1e-3]),
        x_scale=[1e-3, 1e-4, 1e-3, 1.0, 1e-5],
    )
    return np.asarray(sol.x)


def overlay(
    res: idf.Result,
    nom: idf.Nominal,
    cp: ControllerParams,
    ip: InverseModelParams,
    pp: PlantParams,
    targets: set[str],
) -> dict[str, Any]:
    """The params overlay of the identifiable estimates, per node in ``targets``."""
    e = res.get
    out: dict[str, Any] = {}
    if "pressure_controller" in targets:
        n: dict[str, Any] = {}
        for k in ("torque_constant", "rotor_inertia", "coulomb_friction", "load_friction"):
            if (x := e(k)) is not None:
                n[k] = x.value
        if (x := e("coulomb_friction")) is not None:
            ratio = cp.nominal.static_friction / max(cp.nominal.coulomb_friction, 1e-9)
            n["static_friction"] = x.value * ratio
        if (x := e("spring_rate")) is not None:
            n["spring_rate"] = max(x.value, 0.0)
        if (x := e("spring_preload")) is not None:
            n["spring_preload"] = max(x.value, 0.0)
        if e("pv_travel_10bar") is not None and res.pv_travel:
            n["pv_travel"] = list(res.pv_travel)
            n["pv_pressure"] = list(res.pv_pressure)
        if n:
            out["pressure_controller"] = {"ros__parameters": {"nominal": n}}
    th = e("effectiveness")
    if "inverse_model" in targets and th is not None:
        f = th.value / nom.effectiveness
        v = ip.vehicle
        out["inverse_model"] = {
            "ros__parameters": {
                "vehicle": {
                    "front_brake_factor": v.front_brake_factor * f,
                    "rear_brake_factor": v.rear_brake_factor * f,
                }
            }
        }
    if "plant" in targets:
        pl: dict[str, dict[str, Any]] = {}
        tr = pl.setdefault("transmission", {})
        mo = pl.setdefault("motor", {})
        n_ratio = pp.transmission.ratio
        if (x := e("torque_constant")) is not None:
            mo["flux_linkage"] = x.value / (1.5 * pp.motor.pole_pairs)
        if (x := e("rotor_inertia")) is not None:
            m_eq = x.value * nom.ratio**2 + nom.moving_mass
            mo["rotor_inertia"] = (m_eq - pp.transmission.moving_mass) / n_ratio**2
        if (x := e("coulomb_friction")) is not None:
            tr["coulomb_friction"] = x.value
            r = pp.transmission.static_friction / max(pp.transmission.coulomb_friction, 1e-9)
            tr["static_friction"] = x.value * r
        if (x := e("load_friction")) is not None:
            tr["load_friction"] = x.value
        if (x := e("viscous_friction")) is not None:
            bearing = pp.motor.viscous_friction * n_ratio**2
            tr["viscous_friction"] = max(x.value - bearing, 0.0)
        if (x := e("spring_rate")) is not None:
            tr["return_spring_rate"] = max(x.value, 0.0)
        if (x := e("spring_preload")) is not None:
            tr["return_spring_preload"] = max(x.value, 0.0)
        if e("pv_travel_10bar") is not None and res.pv_q is not None:
            q, qc = res.pv_q, pv_params_of(pp)
            h = pp.hydraulics
            # One compliance scale (the stiff slope's ratio, which the fluid the ports trap
            # does not touch) for every PV term, the take-up volume included: the take-up
            # the run shows is the caliper's less what the ports trapped on the way in.
            stiff = q[4] / qc[4]
            pl["hydraulics"] = {
                "front_pv_soft_volume": h.front_pv_soft_volume * stiff,
                "rear_pv_soft_volume": h.rear_pv_soft_volume * stiff,
                "front_pv_stiffness": h.front_pv_stiffness / stiff,
                "rear_pv_stiffness": h.rear_pv_stiffness / stiff,
                "mc_compliance": h.mc_compliance * stiff,
                "line_compliance": h.line_compliance * stiff,
            }
        if th is not None:
            f = th.value / plant_theta(pp)
            b = pp.brakes
            pl["brakes"] = {"front_pad_mu": b.front_pad_mu * f, "rear_pad_mu": b.rear_pad_mu * f}
        pl = {k: v for k, v in pl.items() if v}
        if pl:
            out["plant"] = {"ros__parameters": pl}
    return out


def _num(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _num(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_num(v) for v in x]
    if isinstance(x, float):
        return float(f"{x:.6g}")
    return x


def write_overlay(path: Path, ov: dict[str, Any], res: idf.Result, bags: list[Path]) -> None:
    lines = [
        "# Params overlay fitted by ebooster_tools.identify from "
        + ", ".join(b.name for b in bags),
        "# (scripts/start_graph.sh SCENARIO BAG --params FILE; "
        "python -m ebooster_tools.offline SCENARIO --params FILE).",
        "# Estimates (value +- 1 sigma); not identifiable ones are not in the overlay:",
    ]
    for k, x in res.estimates.items():
        flag = "" if x.identifiable else "  NOT IDENTIFIABLE from these bags"
        lines.append(f"#   {k}: {x.value:.5g} +- {x.std:.2g} {x.unit}{flag}")
    text = "\n".join(lines) + "\n" + yaml.safe_dump(_num(ov), sort_keys=False)
    path.write_text(text)


def summary(res: idf.Result) -> dict[str, Any]:
    return {
        "estimates": {k: x.as_dict() for k, x in res.estimates.items()},
        "pv_curve": {"travel": list(res.pv_travel), "pressure": list(res.pv_pressure)},
        "pv_range_bar": [x / idf.BAR for x in res.pv_range],
        "samples": res.samples,
    }


# --- validation ----------------------------------------------------------------------------
def validate(bag: Path, config: Path, params: Path | None, report: Path | None) -> dict[str, Any]:
    """Replay the bag's I* and drive torque through the plant model with the overlay; the
    errors of MC pressure, rod travel and speed against the bag (module docstring)."""
    from ebooster_tools import offline

    rec = read_record(bag)
    pp = offline.load_configs(config, params)[0]
    # Each I* reaches the model's drive after the bag's own dead time (the hop of the ECU that
    # ran it is not the model's).
    d, _, _ = idf.dead_time([rec])
    lag = round(d / rec.period) + 1 if math.isfinite(d) else 2
    pp = paramspec.replace_flat(pp, {"sensors.seed": 7})
    v0 = float(rec.speed[0]) if len(rec.speed) else 0.0
    sc = scenario_mod.parse(
        {
            "duration": float(rec.t[-1] - rec.t[0]) + 1.0,
            "road": {"mu": 1.0, "grade": 0.0},
            "ego": {"speed": v0},
        },
        "validate",
    )
    plant = Plant(pp, sc)
    n = len(rec.t)
    p_sim, x_sim, v_sim = np.zeros(n), np.zeros(n), np.zeros(n)
    cmd = np.nan_to_num(rec.cmd, nan=0.0)
    for k in range(n):
        j = k - lag + 1
        plant.command_current(float(cmd[j]) if j >= 0 else 0.0)
        t = rec.t[k] - rec.t[0]
        if len(rec.vt):
            plant.command_drive(float(np.interp(t, rec.vt - rec.t[0], rec.drive)))
        out = plant.tick()
        p_sim[k] = out.truth.mc_pressure
        x_sim[k] = out.truth.rod_position
        v_sim[k] = out.truth.vehicle_speed
    x_meas = rec.angle / pp.transmission.ratio
    v_meas = np.interp(rec.t, rec.vt, rec.speed) if len(rec.vt) else np.zeros(n)

    def err(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
        e = a - b
        return {"rms": float(np.sqrt(np.mean(e * e))), "max": float(np.max(np.abs(e)))}

    ep, ex, ev = err(p_sim, rec.p), err(x_sim, x_meas), err(v_sim, v_meas)
    out_d = {
        "bag": bag.name,
        "params": params.name if params is not None else None,
        "pressure_bar": {k: x / idf.BAR for k, x in ep.items()},
        "rod_travel_mm": {k: x * 1e3 for k, x in ex.items()},
        "speed_mps": ev,
    }
    if report is not None:
        report.mkdir(parents=True, exist_ok=True)
        (report / "validation.json").write_text(json.dumps(out_d, indent=2) + "\n")
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
        t = rec.t - rec.t[0]
        ax[0].plot(t, rec.p / idf.BAR, label="bag")
        ax[0].plot(t, p_sim / idf.BAR, "--", label="model")
        ax[0].set_ylabel("MC pressure [bar]")
        ax[1].plot(t, x_meas * 1e3, label="bag")
        ax[1].plot(t, x_sim * 1e3, "--", label="model")
        ax[1].set_ylabel("rod travel [mm]")
        ax[2].plot(t, v_meas, label="bag")
        ax[2].plot(t, v_sim, "--", label="model")
        ax[2].set_ylabel("speed [m/s]")
        ax[2].set_xlabel("time [s]")
        for a in ax:
            a.legend(loc="upper right")
            a.grid(alpha=0.3)
        fig.suptitle(f"{bag.name}: replay through {out_d['params'] or 'the config'}")
        fig.tight_layout()
        fig.savefig(report / "validation.png", dpi=90)
        plt.close(fig)
    return out_d


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("bags", nargs="*", type=Path)
    ap.add_argument("--out", type=Path, help="params overlay to write")
    ap.add_argument("--config", type=Path, default=Path("config"))
    ap.add_argument(
        "--target",
        default="plant,pressure_controller,inverse_model",
        help="nodes the overlay configures (comma-separated)",
    )
    ap.add_argument("--report", type=Path, help="folder for the JSON summary (and plots)")
    ap.add_argument("--validate", type=Path, help="bag to replay through --params")
    ap.add_argument("--params", type=Path, help="the overlay --validate checks")
    ns = ap.parse_args(argv)
    try:
        if ns.validate is not None:
            v = validate(ns.validate, ns.config, ns.params, ns.report)
            print(json.dumps(v, indent=2))
            return 0
        if not ns.bags or ns.out is None:
            ap.error("BAG [BAG...] --out FILE, or --validate BAG --params FILE")
        targets = set(ns.target.split(","))
        bad = targets - {"plant", "pressure_controller", "inverse_model"}
        if bad:
            ap.error(f"unknown --target {sorted(bad)}")
        nom, cp, ip = load_nominal(ns.config)
        pp = paramspec.load(PlantParams, ns.config / "plant.yaml", "plant")
        res = idf.identify([read_record(b) for b in ns.bags], nom)
        ov = overlay(res, nom, cp, ip, pp, targets)
        write_overlay(ns.out, ov, res, ns.bags)
        s = summary(res)
        if ns.report is not None:
            ns.report.mkdir(parents=True, exist_ok=True)
            (ns.report / "identification.json").write_text(json.dumps(s, indent=2) + "\n")
        for k, x in res.estimates.items():
            flag = "" if x.identifiable else "   not identifiable (not in the overlay)"
            print(f"{k:22s} {x.value:12.5g} +- {x.std:9.2g} {x.unit}{flag}")
        print(f"overlay: {ns.out}")
    except (ValueError, OSError, paramspec.ConfigError) as e:
        print(f"[identify] {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
