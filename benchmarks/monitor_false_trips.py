"""False trips of the plausibility monitor on healthy spread plants (docs/reliability.md): the
pressure loop of bench_control.py (plant core + monitor + adaptation + controller core) runs
every step and sine test of that benchmark, extra level changes and the learning brake on the
six corners that act on the booster (PV stiffness -15/0/+15 %, friction -30/+30 %), each from
an adaptation reset (first brake) and after one learning brake; then six brakes in one monitor
life (the checks take the adapted curve between brakes). Any detection is a false trip.

    python benchmarks/monitor_false_trips.py                      (about 60 s of CPU)
    python benchmarks/monitor_false_trips.py --set pv_band=2e-4   (a monitor parameter changed)
"""

from __future__ import annotations

import argparse
import bisect
import sys
from collections.abc import Callable
from typing import Any

import bench_control as bench

from ebooster_common import paramspec
from ebooster_control import monitor

BAR = 1e5
#: Level changes beyond the benchmark's steps [bar]: from, to.
LEVELS = ((20, 80), (10, 100), (100, 10), (50, 100), (100, 50), (5, 60))
#: Six brakes in one monitor life: (time [s], target [bar]) points, linear between them.
BRAKES = (
    (0.2, 0), (0.2, 40), (1.2, 40), (1.2, 0), (1.6, 0), (1.6, 80), (2.6, 80), (2.6, 20),
    (3.6, 20), (3.6, 0), (4.0, 0), (4.0, 10), (5.0, 10), (5.0, 100), (6.0, 100), (6.0, 0),
    (6.4, 0), (6.4, 100), (7.4, 100), (7.4, 5), (8.4, 5), (8.4, 0), (8.8, 0), (8.8, 60),
    (9.8, 60), (11.8, 10), (12.8, 10), (12.8, 0), (13.2, 0),
)  # fmt: skip


def brakes(t: float) -> float:
    ts = [a for a, _ in BRAKES]
    i = bisect.bisect_right(ts, t)
    if i == 0 or i >= len(BRAKES):
        return 0.0
    (t0, p0), (t1, p1) = BRAKES[i - 1], BRAKES[i]
    return (p0 + (p1 - p0) * (t - t0) / (t1 - t0) if t1 > t0 else p1) * BAR


def tests() -> list[tuple[str, Callable[[float], float], float]]:
    out = [(st.name, st.profile(), st.duration) for st in bench.STEPS]
    out += [(sn.name, sn.profile(), sn.duration) for sn in bench.SINES]
    for a, b in LEVELS:
        st = bench.StepTest(f"step {a}->{b} bar", a * BAR, b * BAR)
        out.append((st.name, st.profile(), st.duration))
    out.append(("learning brake", bench.learning_brake, bench.LEARNING_BRAKE[-1][0]))
    out.append(("six brakes", brakes, BRAKES[-1][0]))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ns = ap.parse_args(argv)
    changes: dict[str, Any] = {k: float(v) for k, v in (s.split("=", 1) for s in ns.set)}
    pp, cp = bench.load_params()
    mp = paramspec.replace_flat(bench.load_monitor(), changes)
    trips: list[str] = []
    step = monitor.PlausibilityMonitor.step

    def recording(self: monitor.PlausibilityMonitor, *args: Any) -> monitor.MonitorResult:
        r = step(self, *args)
        if r.detected_now:
            trips.append(f"{args[3]:.3f} s: {r.reason}")
        return r

    monitor.PlausibilityMonitor.step = recording  # type: ignore[method-assign]
    runs = tripped = 0
    for k in (0.85, 1.0, 1.15):
        for f in (0.7, 1.3):
            plant = bench.spread_plant(pp, bench.Spread(k, f))
            for who, m in (("first", mp), ("learned", bench.learned(plant, cp, mp))):
                for name, profile, duration in tests():
                    trips.clear()
                    period = bench.PRESSURE_TEST_PERIOD
                    bench.pressure_loop(plant, cp, profile, duration, period, m)
                    runs += 1
                    if trips:
                        tripped += 1
                        print(f"TRIP k{k - 1:+.0%} f{f - 1:+.0%} {who}, {name}: {trips[0]}")
    print(f"{tripped} of {runs} runs tripped")
    return 1 if tripped else 0


if __name__ == "__main__":
    sys.exit(main())
