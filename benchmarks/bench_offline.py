"""Offline runner speed (issue #8): sim time per CPU second for library scenarios, and where
the CPU time of a 1 ms tick goes.

For each scenario, after a short warm-up run (numba's kernels load from their cache):

* ``ratio``: sim time / process CPU time of one ``ebooster_tools.offline.run`` call (configs,
  set-up, the loop, the trace), the best of ``--repeat`` runs; ``loop ratio``: the same
  without the one-off set-up (the CPU time of a 2-tick run, measured apart); ``us/tick``: the
  loop's CPU time per 1 ms tick (50 x real time is 20 us);
* the breakdown: one more run under a CPU-time sampling profiler (SIGPROF every
  ``--interval`` of process CPU time; each sample goes to the innermost part on the Python
  stack, or to the offline loop) gives each part's share of the loop's CPU time, shown in us
  per tick: the compiled ticks between two events (``offline.run_ticks``: controller step,
  plant tick with the booster sample and the other cars, trace row; numba's unboxing of its
  arguments included), the plant's Python wrapper (block bookkeeping, faults, commands), the
  vehicle and radar samples and the noise draws, the pressure controller's Python face (only
  its construction: offline it is stepped in ``run_ticks``), the inverse model, the ACC and
  the emergency brake, the trace's columns, the rest of the offline loop. CPU time, not wall
  time: other processes on the machine do not count (the load average is printed all the
  same; a loaded machine still slows the compiled code by ~10-20 %, caches and the shared
  cores).

Figures (2 cores, CPU us per 1 ms tick of the loop, ``full_speed_acc``). Session 1, before
(booster sample, noise draws and truth record in Python every tick; 20 s of the scenario): 107
us, 9.4 x real time without set-up. Session 2 (one compiled call per tick with the booster
sample, no Truth offline): 68 us, 13.9 x (14.7 x without set-up): kernel 16, plant wrapper
11, sensors 10, controller 22-30 (pure Python, ~18 us a step), inverse model 3, ACC 1,
trace 3, loop 3. Now (the controller compiled, cascade_kernel.py; the ticks between two
events, at most 10, in one compiled call with the other cars, the sensors' delay and the
trace row; the pedal travel, the vehicle sample in the kernels; volume and compliance of the
PV curves' Newton inverse sharing one exponential), load average 5-6: 15.8 us, 63 x without
set-up: compiled ticks 8.6 (plant ~7.5 of it, controller ~0.4), sensors 2.0, inverse model
3.2, ACC 1.3, wrapper and loop 0.6. Per call with set-up 51 x on ``full_speed_acc``, 37-39 x
on the three shorter scenarios: the set-up is 0.19-0.22 s CPU, 0.17 s of it parsing the five
parameter files (pure-Python YAML and ``typing.get_type_hints`` per parameter class in
paramspec); with libyaml's loader and the field specs cached it is 0.016 s and the ratio 53-63
x on all four. The trace is bit for bit the one of the tick-by-tick loop before
(tests/test_offline_blocks.py; all 13 library scenarios compared in full). With the PV-model
adaptation stepped in the compiled ticks as the node's ``supervised_step`` steps it
(pv_adaptation.py compiled: ~40-50 ns a tick with the model's hand-over to the cascade), load
average 2.3-3.2, runs alternated with the tree before it: ``full_speed_acc`` 16.3-16.5 us,
60.7-61.2 x without set-up, 59.7-60.0 x per call (before: 16.2-16.3 us, 61.2-61.7 x,
60.2-60.7 x), the three shorter scenarios 57-62 x per call (before 57-63): the same within the
noise; the set-up stays 0.016 s (the controller's file read once for both parameter sets).

    python benchmarks/bench_offline.py [--scenarios NAME ...] [--seconds S] [--repeat N]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from types import CodeType, FrameType, FunctionType
from typing import Any

from acc_planner.emergency import EmergencyBrake
from acc_planner.planner import AccPlanner
from ebooster_common import scenario as scenario_mod
from ebooster_control.cascade import PressureController
from ebooster_control.inverse_model import BrakeRequestManager
from ebooster_plant.plant import Plant
from ebooster_plant.sensors import NoiseSource
from ebooster_plant.world import World
from ebooster_tools import offline

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("full_speed_acc", "lead_brake_100kph", "low_mu", "fig10_sine")
LOOP = "offline loop (rest)"

#: part -> its functions (owner, attribute name); what they call counts to the part, unless
#: it is another part's function.
PARTS: dict[str, list[tuple[Any, str]]] = {
    "ticks (compiled)": [(offline, "run_ticks")],
    "plant wrapper": [
        (Plant, "tick_samples"),
        (Plant, "_tick"),
        (Plant, "_advance"),
        (Plant, "advanced"),
        (Plant, "inject_due_faults"),
        (Plant, "pedal_forces"),
        (Plant, "command_current"),
        (Plant, "command_drive"),
        (Plant, "request_pressure"),
    ],
    "sensors": [
        (Plant, "booster_sample"),
        (Plant, "samples_due"),
        (Plant, "_vehicle_sample"),
        (World, "radar"),
        (NoiseSource, "draw"),
        (NoiseSource, "reserve"),
    ],
    "controller (Python face)": [(PressureController, "step")],
    "inverse model": [
        (BrakeRequestManager, "step"),
        (BrakeRequestManager, "submit"),
        (BrakeRequestManager, "set_vehicle"),
    ],
    "ACC + AEB": [
        (AccPlanner, "step"),
        (AccPlanner, "observe"),
        (EmergencyBrake, "step"),
        (EmergencyBrake, "observe"),
    ],
    "trace": [(offline.Trace, "from_table")],
}


class Sampler:
    """Counts SIGPROF samples (every ``interval`` s of process CPU time) by part: the innermost
    frame on the stack whose code is a part's function. A compiled function (no Python code of
    its own) is called through a one-line Python function while installed, so that its time,
    booked when the signal handler runs right after the call returns, lands on its part."""

    def __init__(self, parts: dict[str, list[tuple[Any, str]]], interval: float) -> None:
        self.parts = parts
        self.interval = interval
        self.counts: Counter[str] = Counter()
        self._code: dict[CodeType, str] = {}
        self._saved: list[tuple[Any, str, Any]] = []

    def _on_sample(self, _sig: int, frame: FrameType | None) -> None:
        code = self._code
        while frame is not None:
            part = code.get(frame.f_code)
            if part is not None:
                self.counts[part] += 1
                return
            frame = frame.f_back
        self.counts[LOOP] += 1

    def __enter__(self) -> Sampler:
        for part, funcs in self.parts.items():
            for owner, name in funcs:
                fn = owner.__dict__[name]
                py = fn.__func__ if isinstance(fn, classmethod) else fn
                if not isinstance(py, FunctionType):
                    self._saved.append((owner, name, fn))
                    py = _python_call(fn)
                    setattr(owner, name, py)
                self._code[py.__code__] = part
        signal.signal(signal.SIGPROF, self._on_sample)
        signal.setitimer(signal.ITIMER_PROF, self.interval, self.interval)
        return self

    def __exit__(self, *_exc: object) -> None:
        signal.setitimer(signal.ITIMER_PROF, 0.0, 0.0)
        signal.signal(signal.SIGPROF, signal.SIG_DFL)
        for owner, name, fn in reversed(self._saved):
            setattr(owner, name, fn)
        self._saved.clear()


def _python_call(fn: Callable[..., Any]) -> Callable[..., Any]:
    def call(*args: Any) -> Any:
        return fn(*args)

    return call


def run_cpu(sc: scenario_mod.Scenario, config: Path) -> float:
    """CPU time [s] of one offline run."""
    c0 = time.process_time()
    offline.run(sc, config)
    return time.process_time() - c0


def shares(sc: scenario_mod.Scenario, config: Path, interval: float) -> dict[str, float]:
    """Each part's share of the loop's CPU time, from one sampled run (set-up excluded: its
    samples, from a 2-tick run, are taken off the offline loop's)."""
    with Sampler(PARTS, interval) as setup:
        offline.run(dataclasses.replace(sc, duration=0.002), config)
    with Sampler(PARTS, interval) as run:
        offline.run(sc, config)
    counts = run.counts
    counts[LOOP] = max(0, counts[LOOP] - setup.counts[LOOP])
    n = sum(counts.values())
    return {part: counts[part] / n for part in [*PARTS, LOOP]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="*", default=list(SCENARIOS))
    ap.add_argument("--seconds", type=float, default=0.0, help="cap each scenario's duration")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per scenario (best kept)")
    ap.add_argument("--interval", type=float, default=2e-4, help="profiler's CPU period [s]")
    ap.add_argument("--config", type=Path, default=ROOT / "config")
    args = ap.parse_args(argv)
    if args.repeat < 1 or not args.interval > 0.0:
        ap.error("--repeat must be >= 1 and --interval > 0")
    load = os.getloadavg()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )
    rows = []
    for name in args.scenarios:
        sc = scenario_mod.load(scenario_mod.find(name, args.config))
        if args.seconds > 0.0:
            sc = dataclasses.replace(sc, duration=min(sc.duration, args.seconds))
        short = dataclasses.replace(sc, duration=0.002)
        first = run_cpu(short, args.config)  # warm-up: the kernels load
        setup = min(run_cpu(short, args.config) for _ in range(3))
        cpu = min(run_cpu(sc, args.config) for _ in range(args.repeat))
        loop_us = (cpu - setup) / (sc.duration * 1e3) * 1e6
        part_us = {k: v * loop_us for k, v in shares(sc, args.config, args.interval).items()}
        rows.append((name, sc.duration, cpu, setup, first, loop_us, part_us))
    print()
    print(
        f"{'scenario':<20} {'sim [s]':>7} {'CPU [s]':>8} {'ratio':>6} {'set-up [s]':>10} "
        f"{'loop ratio':>10} {'us/tick':>8}"
    )
    for name, dur, cpu, setup, _first, loop_us, _ in rows:
        print(
            f"{name:<20} {dur:>7.1f} {cpu:>8.2f} {dur / cpu:>6.1f} {setup:>10.3f} "
            f"{1e3 / loop_us:>10.1f} {loop_us:>8.1f}"
        )
    print()
    print(f"{'CPU per 1 ms tick [us]':<24}" + "".join(f"{r[0][:18]:>19}" for r in rows))
    for part in rows[0][6]:
        print(f"  {part:<22}" + "".join(f"{r[6][part]:>19.1f}" for r in rows))
    print(f"  {'total':<22}" + "".join(f"{r[5]:>19.1f}" for r in rows))
    load = os.getloadavg()
    print(
        f"load average at the end: {load[0]:.2f}; first run of the process (kernels load from "
        f"numba's cache): {rows[0][4]:.2f} s CPU"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
