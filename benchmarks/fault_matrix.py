"""Fault matrix figures for docs/reliability.md: detection and reaction time of every
injectable plant fault, injected while holding 50 bar (rod at rest) and during a 50 -> 100 bar
apply (rod moving), through the plant core + plausibility monitor + controller core loop that
tests/test_faults.py uses; then the hand-back from the HCU backup to the booster after the
controller fell silent. Times are sim time (deterministic; wall time does not enter).

    python benchmarks/fault_matrix.py            (about 20 s of CPU)
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the shared closed loop (tests/fault_loop.py)

from ebooster_common import paramspec, scenario  # noqa: E402
from ebooster_control.cascade import ControllerParams  # noqa: E402
from ebooster_control.monitor import LEVEL_NAMES, MonitorConfig  # noqa: E402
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


def target(t: float) -> float:
    return 0.0 if t < 0.1 else (50 * BAR if t < 1.3 else 100 * BAR)


def reaction(tr: FaultTrace, t_f: float) -> str:
    if tr.detected_at is None:
        return "-"
    bk = tr.first(tr.backup, after=t_f)
    if bk is not None:
        return f"drive off, HCU backup brakes {(bk - t_f) * 1e3:.0f} ms after the fault"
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


def handback(pp: PlantParams, cp: ControllerParams, mp: MonitorConfig) -> None:
    """The hand-back from the HCU backup to the booster: the controller falls silent while
    holding a target (the backup brakes it) and answers again (a restarted process, or a
    starved one): when the hand-back starts after the restart (the drive qualified), how long
    it takes (the USVs open), largest overshoot and dip of the wheels."""
    print()
    print(
        "| hand-back case | target | backup for | hand-back starts after | USVs open after "
        "| overshoot | dip |"
    )
    print("|---|---|---|---|---|---|---|")
    for p_bar, t0, t1 in HANDBACK_CASES:
        base = {"duration": 5.0, "road": {"mu": 1.0, "grade": 0.0}, "ego": {"speed": 0.0}}
        sc = scenario.parse(base, "handback")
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
        kind = "restart" if t1 - t0 > 0.1 else "starved"
        print(
            f"| controller {kind} | {p_bar:.0f} bar | {(t1 - t0) * 1e3:.0f} ms | "
            f"{((hb or t1) - t1) * 1e3:.0f} ms | {((opened or t1) - (hb or t1)) * 1e3:.0f} ms | "
            f"{over:+.1f} bar | {dip:.1f} bar |"
        )


def error_after(tr: FaultTrace, t0: float) -> float:
    """Largest |wheel - target| over the last 0.3 s of the run [bar] (the settled error)."""
    k0 = next(k for k, t in enumerate(tr.t) if t >= t0)
    return max(
        abs(p - tr.target[k]) / BAR for k in range(k0, len(tr.t)) for p in tr.p_wheel[k][1:]
    )


def main() -> int:
    cfg = ROOT / "config"
    pp = paramspec.load(PlantParams, cfg / "plant.yaml", "plant")
    cp = paramspec.load(ControllerParams, cfg / "pressure_controller.yaml", "pressure_controller")
    mp = paramspec.load(MonitorConfig, cfg / "pressure_controller.yaml", "pressure_controller")
    print(
        "| fault | injected | detected after | error until detected | reaction | level "
        "| settled error |"
    )
    print("|---|---|---|---|---|---|---|")
    base = {"duration": 5.0, "road": {"mu": 1.0, "grade": 0.0}, "ego": {"speed": 0.0}}
    healthy = run_loop(pp, cp, mp.monitor, scenario.parse(base, "none"), target, 2.4)
    for name in FAULTS:
        if name == "none":
            continue
        for cond, t_f in CONDITIONS.items():
            sc = scenario.parse({**base, "faults": [{"t": t_f, "fault": name}]}, name)
            tr = run_loop(pp, cp, mp.monitor, sc, target, 2.4)
            det = "-" if tr.detected_at is None else f"{(tr.detected_at - t_f) * 1e3:.0f} ms"
            print(
                f"| {name} | {cond} | {det} | {error_until_detected(tr, healthy, t_f)} | "
                f"{reaction(tr, t_f)} | {LEVEL_NAMES[tr.level[-1]]} | "
                f"{error_after(tr, 2.1):.1f} bar |"
            )
    handback(pp, cp, mp)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
