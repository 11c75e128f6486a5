"""Monte-Carlo runs of the control benchmarks over the plant's parameter spread (issue #8).

Each sample draws the plant's true parameters from the spread of issue #4 (uniform: PV
stiffness +-15 %, rod friction +-30 %, pad mu +-20 %, vehicle mass 0..+40 %) and a new sensor
noise seed, then runs offline (the ROS-free cores, no DDS) the 0->80 bar step, the 1 Hz
10-50 bar sine (both with the target as the graph sends it, bench_control's default) and the
Fig. 10 trapezoid, with the controller's nominal model untouched (not retuned). The pressure
tests run as bench_control's *this controller* column: with the monitor and the PV model's
adaptation, which starts from what it learned on that plant in one earlier brake
(``bench_control.learned``). The samples run on the campaign engine
(``ebooster_tools.campaign.execute``): a Dask LocalCluster of ``--workers`` processes, or the
cluster at ``--scheduler`` (whose workers need this folder on their PYTHONPATH). Prints the
distribution of each figure.

    python benchmarks/monte_carlo.py [--samples 16] [--workers N] [--seed 1]
                                     [--scheduler tcp://HOST:8786]
"""

from __future__ import annotations

import argparse
import math
import os
import random
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import bench_control as bc  # noqa: E402  (the figures of issue #4, one definition)

from ebooster_common import paramspec  # noqa: E402
from ebooster_common import scenario as scenario_mod  # noqa: E402
from ebooster_tools import campaign  # noqa: E402

#: Units of the figures bench_control computes, by the last word of their name.
UNITS = {
    "rise": "s",
    "t10": "s",
    "t90": "s",
    "overshoot": "bar",
    "settle": "s",
    "steady": "bar",
    "rms": "bar",
    "lag": "deg",
    "gain": "-",
    "speed_err": "m/s",
    "p_rms": "bar",
    "plateau_rms": "bar",
    "plateau_max": "bar",
}
STEP = bc.STEPS[2]  # 0 -> 80 bar
SINE = bc.SINES[0]  # 10-50 bar at 1 Hz


def draw(rng: random.Random) -> tuple[bc.Spread, int]:
    spread = bc.Spread(
        stiffness=rng.uniform(0.85, 1.15),
        friction=rng.uniform(0.7, 1.3),
        pad_mu=rng.uniform(0.8, 1.2),
        mass=rng.uniform(1.0, 1.4),
    )
    return spread, rng.randrange(1, 2**31)


def sample(args: tuple[bc.Spread, int]) -> dict[str, float]:
    spread, seed = args
    pp0, cp = bc.load_params()
    pp = paramspec.replace_flat(bc.spread_plant(pp0, spread), {"sensors.seed": seed})
    mp = bc.learned(pp, cp, bc.load_monitor())
    step = bc.step_figures(
        bc.pressure_loop(pp, cp, STEP.profile(), STEP.duration, bc.TARGET_PERIOD, mp), STEP
    )
    sine = bc.sine_figures(
        bc.pressure_loop(pp, cp, SINE.profile(), SINE.duration, bc.TARGET_PERIOD, mp), SINE
    )
    sc = scenario_mod.load(scenario_mod.find("fig10_trapezoid", bc.CONFIG))
    fig = bc.fig10_figures(bc.fig10_run(sc, pp, cp), sc)
    out = {f"step {k}": v for k, v in step.items()}
    out.update({f"sine {k}": v for k, v in sine.items()})
    out.update({f"trapezoid {k}": v for k, v in fig.items()})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scheduler", help="a Dask scheduler (default: a LocalCluster here)")
    ns = ap.parse_args(argv)
    rng = random.Random(ns.seed)
    draws = [draw(rng) for _ in range(ns.samples)]
    t0 = time.monotonic()
    # The LocalCluster's worker processes import this script's modules from its folder.
    os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE), os.getenv("PYTHONPATH")]))
    done = campaign.execute(sample, draws, scheduler=ns.scheduler, workers=ns.workers)
    results = [r for _, r in sorted(done, key=lambda x: x[0])]
    wall = time.monotonic() - t0
    where = ns.scheduler or f"{ns.workers} workers"
    print(f"{ns.samples} samples on {where} in {wall:.1f} s (seed {ns.seed})")
    print()
    print("| figure | mean | p5 | p50 | p95 | max |")
    print("|---|---|---|---|---|---|")
    for key in results[0]:
        vals = np.array([r[key] for r in results if key in r and math.isfinite(r[key])])
        if vals.size == 0:
            continue
        p5, p50, p95 = np.percentile(vals, [5, 50, 95])
        name = f"{key} [{UNITS.get(key.split()[-1], '-')}]"
        print(
            f"| {name} | {vals.mean():.3f} | {p5:.3f} | {p50:.3f} | {p95:.3f} | {vals.max():.3f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
