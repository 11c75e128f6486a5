"""Fault matrix figures for docs/reliability.md: detection and reaction time of every
injectable plant fault, injected while holding 50 bar (rod at rest) and during a 50 -> 100 bar
apply (rod moving), through the plant core + plausibility monitor + controller core loop that
tests/test_faults.py uses. Times are sim time (deterministic; wall time does not enter).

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


def target(t: float) -> float:
    return 0.0 if t < 0.1 else (50 * BAR if t < 1.3 else 100 * BAR)


def reaction(tr: FaultTrace, t_f: float) -> str:
    if tr.detected_at is None:
        return "-"
    bk = tr.first(tr.backup, after=t_f)
    if bk is not None:
        return f"drive off, HCU backup brakes {(bk - t_f) * 1e3:.0f} ms after the fault"
    return "position control on the learned PV curve (same sample)"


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
    print("| fault | injected | detected after | reaction | level | settled error |")
    print("|---|---|---|---|---|---|")
    for name in FAULTS:
        if name == "none":
            continue
        for cond, t_f in CONDITIONS.items():
            base = {"duration": 5.0, "road": {"mu": 1.0, "grade": 0.0}, "ego": {"speed": 0.0}}
            sc = scenario.parse({**base, "faults": [{"t": t_f, "fault": name}]}, name)
            tr = run_loop(pp, cp, mp.monitor, sc, target, 2.4)
            det = "-" if tr.detected_at is None else f"{(tr.detected_at - t_f) * 1e3:.0f} ms"
            print(
                f"| {name} | {cond} | {det} | {reaction(tr, t_f)} | {LEVEL_NAMES[tr.level[-1]]}"
                f" | {error_after(tr, 2.1):.1f} bar |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
