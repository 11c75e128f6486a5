"""Actuator benchmark: how fast a command becomes pressure against the plant's physical limit,
and how quietly, smoothly and economically the actuator brakes in the ACC scenarios.

    python benchmarks/bench_actuator.py [--quick] [--only response|quiet] [--no-write]

Writes ``docs/actuator_benchmark.json`` (every figure) and ``docs/actuator_benchmark.md`` (the
tables, made from that file: ``--from-json`` re-renders them without running).

Response: the pressure steps of ``STEPS`` through bench_control.py's closed loop (controller
with the plausibility monitor and the PV adaptation in front, the graph's timing, the true
front-left wheel pressure), on the nominal plant and on the spread corners that act on the
booster (stiffness, friction), each after its own learning brake (bench_control
``LEARNING_BRAKE``) and as the first brake after an adaptation reset. t10 / t90: from the
step to 10 % / 90 % of the step; each is divided by the same time of that plant's physical
limit (``ebooster_plant.limits``: full current from the first step, up or down, stopped at
that level), so a softer plant is judged against its own, slower limit. The release's is the
full-reverse-current release, not a strict bound (``pressure_release_limit``).

Quiet: each ACC scenario of config/scenarios/ (``acc.enabled``) run offline
(``ebooster_tools.offline``), its ``actuator_metrics`` figures (I* above 10 Hz, reversals
while braking and while holding, the request's and the ego's 100 ms rates outside emergency
braking, electrical energy and copper loss) and its own limits' verdict.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_control as bc  # noqa: E402

from ebooster_common import scenario as scenario_mod  # noqa: E402
from ebooster_plant.limits import pressure_release_limit, pressure_step_limit  # noqa: E402
from ebooster_plant.params import PlantParams  # noqa: E402
from ebooster_tools import acc_metrics, offline  # noqa: E402

ROOT = bc.ROOT
BAR = bc.BAR
#: (start, end) [bar] of the response steps.
STEPS = ((0, 5), (0, 10), (0, 20), (0, 50), (0, 80), (0, 120), (20, 80), (80, 20))
#: Goals (issue 16): t90 / limit, t10 / limit on the nominal plant; the spread corners' and
#: the first brake's ratios; overshoot [bar] at least 0.5 bar, else 1 % of the target.
GOAL_T90, GOAL_T10, GOAL_SPREAD = 1.15, 1.2, 1.3
#: The long drive (>= 10 min) besides the library's ACC scenarios.
LONG_DRIVE = "urban_highway_drive"


def overshoot_goal(p_end: float) -> float:
    """[bar]: max(0.5 bar, 1 % of the target)."""
    return max(0.5, 0.01 * p_end)


def limit_times(pp: PlantParams, p_start: float, p_end: float) -> tuple[float, float]:
    """The physical limit's times [s] from the step to 10 % and to 90 % of it (pressures in
    Pa)."""
    levels = [p_start + f * (p_end - p_start) for f in (0.1, 0.9)]
    if p_end > p_start:
        t = [pressure_step_limit(pp, lv, p_start).t_to_target for lv in levels]
    else:
        t = [pressure_release_limit(pp, lv, p_start) for lv in levels]
    return t[0], t[1]


def step_run(pp: PlantParams, cp: Any, mp: Any, a: float, b: float) -> dict[str, float]:
    st = bc.StepTest(f"step {a:g}->{b:g} bar", a * BAR, b * BAR)
    r = bc.pressure_loop(pp, cp, st.profile(), st.duration, bc.PRESSURE_TEST_PERIOD, mp)
    f = bc.step_figures(r, st)
    return {k: f[k] for k in ("t10", "t90", "overshoot", "steady")}


def response(quick: bool, log: Any = print) -> dict[str, Any]:
    pp, cp = bc.load_params()
    mp = bc.load_monitor()
    corners = bc.spread_corners(quick)
    first = corners[0]
    plants = [("nominal", pp)] + [
        (
            f"k{s.stiffness - 1:+.0%} f{s.friction - 1:+.0%}",
            bc.spread_plant(pp, s),
        )
        for s in corners
        if (s.pad_mu, s.mass) == (first.pad_mu, first.mass)
    ]
    out: dict[str, Any] = {}
    for name, plant in plants:
        learned = bc.learned(plant, cp, mp)
        for a, b in STEPS:
            lim10, lim90 = limit_times(plant, a * BAR, b * BAR)
            for who, m in (("learned", learned), ("first", mp)):
                f = step_run(plant, cp, m, a, b)
                f.update(
                    limit_t10=lim10,
                    limit_t90=lim90,
                    t10_ratio=f["t10"] / lim10,
                    t90_ratio=f["t90"] / lim90,
                )
                out.setdefault(f"{a}->{b}", {}).setdefault(name, {})[who] = f
            log(f"  {name} {a}->{b} bar: {out[f'{a}->{b}'][name]}")
    return out


def acc_scenarios() -> list[str]:
    names = []
    for path in sorted((ROOT / "config" / "scenarios").glob("*.yaml")):
        sc = scenario_mod.load(path)
        if sc.acc_enabled:
            names.append(sc.name)
    return names


def quiet(log: Any = print) -> dict[str, Any]:
    config = ROOT / "config"
    out: dict[str, Any] = {}
    for name in acc_scenarios():
        sc = scenario_mod.load(scenario_mod.find(name, config))
        tr = offline.run(sc, config)
        figs = offline.actuator_figures(sc, tr)
        verdicts = acc_metrics.check(offline.figures(sc, tr, config), sc.limits, bool(sc.vehicles))
        figs["limits_pass"] = float(all(v.ok for v in verdicts))
        figs["duration_s"] = sc.duration
        out[name] = figs
        log(f"  {name}: {figs}")
    return out


# --- the tables ------------------------------------------------------------------------------
def _f(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def response_table(res: dict[str, Any]) -> list[str]:
    rows = [
        "| step | limit t10 / t90 | t10 (ratio) | t90 (ratio) | overshoot | first brake t10 / t90"
        " ratio | spread worst t10 / t90 ratio | spread first brake worst | goals met |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for step in [f"{a}->{b}" for a, b in STEPS if f"{a}->{b}" in res]:
        plants = res[step]
        a, b = (float(x) for x in step.split("->"))
        nom = plants["nominal"]["learned"]
        fb = plants["nominal"]["first"]
        others = [v for k, v in plants.items() if k != "nominal"]

        def worst(who: str, key: str, others: list[Any] = others) -> float:
            return max((o[who][key] for o in others), default=math.nan)

        sw10, sw90 = worst("learned", "t10_ratio"), worst("learned", "t90_ratio")
        sf10, sf90 = worst("first", "t10_ratio"), worst("first", "t90_ratio")
        os_all = max(
            [nom["overshoot"], fb["overshoot"]]
            + [o[w]["overshoot"] for o in others for w in ("learned", "first")]
        )
        ok = (
            nom["t90_ratio"] <= GOAL_T90
            and nom["t10_ratio"] <= GOAL_T10
            and os_all <= overshoot_goal(max(a, b))
            and max(fb["t90_ratio"], sw90, sf90) <= GOAL_SPREAD
        )
        rows.append(
            f"| {step} bar | {_f(nom['limit_t10'])} / {_f(nom['limit_t90'])} s"
            f" | {_f(nom['t10'])} s ({_f(nom['t10_ratio'])}) | {_f(nom['t90'])} s"
            f" ({_f(nom['t90_ratio'])}) | {_f(nom['overshoot'])} bar (all: {_f(os_all)})"
            f" | {_f(fb['t10_ratio'])} / {_f(fb['t90_ratio'])} | {_f(sw10)} / {_f(sw90)}"
            f" | {_f(sf10)} / {_f(sf90)} | {'yes' if ok else 'no'} |"
        )
    return rows


QUIET_COLUMNS = (
    ("current_hf_rms_a", "I* > 10 Hz RMS [A]"),
    ("reversals_per_s", "reversals [1/s]"),
    ("hold_reversals_per_s", "holding: reversals [1/s]"),
    ("hold_s", "holding [s]"),
    ("braking_s", "braking [s]"),
    ("request_rate_max_mps3", "request rate max [m/s^3]"),
    ("ego_jerk_max_mps3", "ego jerk max [m/s^3]"),
    ("electrical_energy_j", "electrical energy [J]"),
    ("copper_loss_j", "copper loss [J]"),
)


def quiet_table(res: dict[str, Any]) -> list[str]:
    rows = [
        "| scenario | " + " | ".join(h for _, h in QUIET_COLUMNS) + " | limits |",
        "|---|" + "---|" * (len(QUIET_COLUMNS) + 1),
    ]
    for name, f in res.items():
        cells = " | ".join(_f(f.get(k)) for k, _ in QUIET_COLUMNS)
        rows.append(f"| {name} | {cells} | {'pass' if f['limits_pass'] else 'FAIL'} |")
    return rows


def markdown(data: dict[str, Any]) -> str:
    lines = [
        "# Actuator benchmark: response against the physical limit, quietness, smoothness, energy",
        "",
        f"Made by `{data['command']}` from `docs/actuator_benchmark.json` (definitions in the"
        " script's and `ebooster_tools.actuator_metrics`' docstrings).",
        "",
    ]
    if "response" in data:
        lines += [
            "## Response",
            "",
            "Times from the step to 10 % and 90 % of it on the true front-left wheel pressure;"
            " ratios against the same time of the plant's physical limit"
            " (`ebooster_plant.limits`, full current up or down; down, not a strict bound)."
            " *This controller* after a"
            " learning brake, *first brake* after an adaptation reset; *spread*: the corners"
            " acting on the booster (stiffness +-15 %, friction +-30 %), each against its own"
            f" limit. Goals: t90 ratio <= {GOAL_T90}, t10 ratio <= {GOAL_T10}, overshoot <="
            f" max(0.5 bar, 1 %) on every plant, the first brake and the spread <="
            f" {GOAL_SPREAD} (t90).",
            "",
            *response_table(data["response"]),
            "",
        ]
    if "quiet" in data:
        lines += [
            "## Quiet, smooth, economical: the ACC scenarios offline",
            "",
            "While braking (wheel > 1 bar); holding: braking with the target within +-0.1 bar"
            " for 0.3 s; rates over 100 ms, outside emergency braking; energy over the whole"
            " run. Goals: I* > 10 Hz <= 1.5 A, reversals <= 2 /s, holding <= 0.5 /s, request"
            " and ego rates <= 2.5 m/s^3.",
            "",
            *quiet_table(data["quiet"]),
            "",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="two spread corners instead of eight")
    ap.add_argument("--only", choices=("response", "quiet"))
    ap.add_argument("--no-write", action="store_true", help="print only")
    ap.add_argument("--from-json", action="store_true", help="render the tables only")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "actuator_benchmark.md")
    ns = ap.parse_args(argv)
    js = ns.out.with_suffix(".json")
    if ns.from_json:
        data = json.loads(js.read_text())
    else:
        t0 = time.monotonic()
        cmd = "python benchmarks/bench_actuator.py" + (" --quick" if ns.quick else "")
        cmd += f" --only {ns.only}" if ns.only else ""
        data = {"command": cmd}
        if ns.only and js.exists():  # one part again: keep the other one
            data = {**json.loads(js.read_text()), **data}
        if ns.only in (None, "response"):
            data["response"] = response(ns.quick)
        if ns.only in (None, "quiet"):
            data["quiet"] = quiet()
        print(f"  ({time.monotonic() - t0:.0f} s)")
    md = markdown(data)
    print(md)
    if not ns.no_write:
        if not ns.from_json:
            js.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        ns.out.write_text(md + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
