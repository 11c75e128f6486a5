"""Step cost of the plant core alone (no ROS, no controller): us per 1 ms tick, us per inner
step (``sim.step``, 10 kHz), ticks/s and the real-time factor, on standard braking runs.

Runs (config/plant.yaml, the plant's true parameters):

* ``hold 80 bar``: car at standstill, I* held at the static current for 80 bar (rod sticks);
* ``dry stop``: 100 km/h, mu = 1, I* for ~67 bar (0.8 g), until standstill;
* ``ABS stop``: the same command at mu = 0.3: ABS cycles the valves, the pumps run.

The current command is open loop (a ramp to the static current of the pressure, from the plant's
own PV curves, ``PressureRig.feedforward``), so only the plant's own cost is timed. Each run is
repeated and the fastest repeat is reported (the least disturbed by other processes); the CPU
time per tick is printed too (less sensitive to a busy machine than the wall time), and the load
average, so a run on a busy machine shows itself. The inner loop is compiled (numba,
ebooster_plant/kernels.py); its one-off compile or cache load is timed and printed apart.

Figures (2 cores, load average 3-7 from other work; CPU time per 1 ms tick, hold / dry stop /
ABS stop): pure-Python step code 451 / 460 / 500 us; compiled (numba: inner loop, vehicle and ESC
logic in one call per tick) 59.1 / 60.0 / 60.7 us, of which ~13 us are the physics and the rest
the Python-side sensor samples and truth record; with the booster sample in the same compiled
call (kernels.plant_tick, load average ~8: the previous code measured 58.7 / 59.9 / 61.1 us in
the same minutes) 44-56 us, of which the Truth record (``tick()``; ``tick_samples()`` skips
it, as the offline runner does) is ~15 us. First tick 0.5 s CPU (cache load); a cold compile
~9 s CPU.

    python benchmarks/bench_plant.py [--repeat 3] [--scale 1.0]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_plant.limits import PressureRig
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import Plant

ROOT = Path(__file__).resolve().parents[1]


def _scenario(speed: float, mu: float, duration: float) -> scenario_mod.Scenario:
    return scenario_mod.parse(
        {
            "duration": duration,
            "road": {"mu": mu, "grade": 0.0},
            "ego": {"speed": speed},
            "acc": {"enabled": False, "set_speed": 0.0, "time_gap": 1.8},
        },
        "bench_plant",
    )


def run_once(
    pp: PlantParams, speed: float, mu: float, pressure: float, seconds: float
) -> tuple[float, float, int]:
    """One run: (wall time [s], CPU time [s], ticks) of the tick loop alone."""
    plant = Plant(pp, _scenario(speed, mu, seconds + 1.0))
    i_hold = PressureRig(plant).feedforward(pressure)
    ramp = 0.05  # [s] current ramp
    n = round(seconds / pp.sim.state_period)
    ticks = 0
    c0, t0 = time.process_time(), time.perf_counter()
    for _ in range(n):
        t = plant.t
        plant.command_current(i_hold * min(1.0, t / ramp))
        plant.request_pressure(pressure)
        plant.tick()
        ticks += 1
        if speed > 0.0 and plant.vehicle.v <= 0.0:
            break
    return time.perf_counter() - t0, time.process_time() - c0, ticks


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="repeats per run (fastest reported)")
    ap.add_argument("--scale", type=float, default=1.0, help="scale the simulated durations")
    ap.add_argument("--config", type=Path, default=ROOT / "config" / "plant.yaml")
    args = ap.parse_args(argv)
    if args.repeat < 1 or not args.scale > 0.0:
        ap.error("--repeat must be >= 1 and --scale > 0")
    pp = paramspec.load(PlantParams, args.config, "plant")
    steps = round(pp.sim.state_period / pp.sim.step)
    kb = sum(pp.brakes.factor(i) for i in range(4))
    vp = pp.vehicle
    p08 = 0.8 * 9.80665 * vp.mass * vp.wheel_radius / kb + pp.brakes.pushout_pressure
    runs = [
        ("hold 80 bar", 0.0, 1.0, 80e5, 2.0),
        ("dry stop", 27.78, 1.0, p08, 5.0),
        ("ABS stop", 27.78, 0.3, p08, 6.0),
    ]
    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(
        f"machine: {platform.machine()} {cpu}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, load average {load[0]:.2f} {load[1]:.2f} "
        f"{load[2]:.2f} at start"
    )
    print(
        f"plant: sim.step {pp.sim.step * 1e6:.0f} us ({steps} inner steps per "
        f"{pp.sim.state_period * 1e3:.0f} ms tick), vehicle every "
        f"{pp.sim.vehicle_step * 1e3:.0f} ms; best of {args.repeat}"
    )
    # The compiled inner loop (ebooster_plant/kernels.py, numba, cache=True) compiles at its
    # first call in a fresh checkout and loads from __pycache__ afterwards: time it apart.
    c0, t0 = time.process_time(), time.perf_counter()
    Plant(pp, _scenario(0.0, 1.0, 1.0)).tick()
    print(
        f"first tick (numba compile, or load from its cache): {time.perf_counter() - t0:.2f} s "
        f"wall, {time.process_time() - c0:.2f} s CPU (not in the figures below)"
    )
    header = (
        f"{'run':<13} {'sim [s]':>8} {'us/tick':>9} {'us/step':>9} {'ticks/s':>9} "
        f"{'RT factor':>10} {'CPU us/tick':>12} {'CPU/wall':>9}"
    )
    print(header)
    print("-" * len(header))
    for name, speed, mu, pressure, seconds in runs:
        best = None
        for _ in range(args.repeat):
            r = run_once(pp, speed, mu, pressure, seconds * args.scale)
            if best is None or r[0] < best[0]:
                best = r
        assert best is not None
        wall, cpu_t, ticks = best
        us_tick = wall / ticks * 1e6
        rtf = ticks * pp.sim.state_period / wall
        print(
            f"{name:<13} {ticks * pp.sim.state_period:>8.2f} {us_tick:>9.1f} "
            f"{us_tick / steps:>9.2f} {ticks / wall:>9.0f} {rtf:>10.2f} "
            f"{cpu_t / ticks * 1e6:>12.1f} {cpu_t / wall:>9.2f}"
        )
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"load average at the end: {load[0]:.2f} (above ~1 on 2 cores: figures under load)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
