"""Compile the numba kernels ahead of the first run (scripts/setup.sh runs this when a source
file changed), so that no node compiles inside its loop.

numba compiles a kernel at its first call and caches the machine code in ``__pycache__``; a
node then loads it before its loop (ebooster_common.arrays.load_compiled). On a fresh clone
nothing is cached: the plant's first tick took ~20 s to compile, and in a real-time run the
controller would compile while the plant's clock runs (the drive's watchdog trips and the HCU
brakes). This calls the kernels the way the nodes and the offline runner do: the node's path
(``Plant.tick``, ``monitor.supervised_step``) for 0.3 s, and ``offline.run`` on the first
half second of every scenario of the library (a kernel only a rare path calls from Python
would still compile at its first call: there is none now).

    python -m ebooster_tools.precompile [--config config] [--verify]

``--verify``: then, in a fresh process that loads the cached code as a node does, run the
nodes' path of every scenario for 1.5 s and list any kernel that still compiled (the check
of what this covers; with ``NUMBA_CACHE_DIR=$(mktemp -d)`` from a cold cache).
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import time
from pathlib import Path

from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_control.cascade import PressureController
from ebooster_control.monitor import MonitorConfig, PlausibilityMonitor, supervised_step
from ebooster_plant.plant import Plant
from ebooster_tools import offline

#: Sim time of each scenario run [s]: long enough for every periodic step to run.
SPAN = 0.5


def node_path(config: Path, sc: scenario_mod.Scenario, ticks: int = 300) -> None:
    """The plant node's tick and the controller node's step, as the nodes call them, past the
    monitor's settling time (its pressure checks start 0.2 s in), and the monitor's PV-curve
    lookups once more directly."""
    pp, cp, *_ = offline.load_configs(config)
    mp = paramspec.load(MonitorConfig, config / "pressure_controller.yaml", "pressure_controller")
    plant, ctrl = Plant(pp, sc), PressureController(cp)
    mon = PlausibilityMonitor(mp.monitor, cp.nominal)
    period = pp.sim.state_period
    for _ in range(ticks):
        out = plant.tick()
        u = offline.controller_input(5e5, 1, out.booster)
        cmd, _ = supervised_step(ctrl, mon, period, u, out.booster.current_q, out.t)
        plant.command_current(cmd.current_ref)
    mon.pressure_for(mon.travel_for(1e5))


def verify(config: Path) -> list[str]:
    """In this process (fresh, after a precompile): load the cached kernels as a node does, run
    the nodes' path of every scenario for 1.5 s; returns the kernels that compiled meanwhile."""
    import acc_planner.emergency  # noqa: F401 - the other nodes' modules with kernels
    import acc_planner.planner  # noqa: F401
    import ebooster_control.inverse_model  # noqa: F401
    from ebooster_common import arrays

    arrays.load_compiled()
    before = {id(k): len(k.overloads) for k in arrays.KERNELS}
    for name in scenario_mod.names(config):
        node_path(config, scenario_mod.load(scenario_mod.find(name, config)), ticks=1500)
    return [k.py_func.__name__ for k in arrays.KERNELS if len(k.overloads) != before[id(k)]]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=Path("config"))
    ap.add_argument("--verify", action="store_true", help="check that nothing compiles later")
    ap.add_argument("--verify-here", action="store_true", help=argparse.SUPPRESS)
    ns = ap.parse_args(argv)
    if ns.verify_here:
        late = verify(ns.config)
        listed = ", ".join(late) or "none"
        print(f"[precompile] compiled in the nodes' path after loading: {listed}")
        return 1 if late else 0
    t0 = time.monotonic()
    names = scenario_mod.names(ns.config)
    scenarios = [scenario_mod.load(scenario_mod.find(n, ns.config)) for n in names]
    node_path(ns.config, scenarios[0])
    for sc in scenarios:
        offline.run(dataclasses.replace(sc, duration=min(sc.duration, SPAN)), ns.config)
    print(
        f"[precompile] kernels compiled or loaded from the cache in {time.monotonic() - t0:.1f} s "
        f"({len(scenarios)} scenarios and the nodes' path)"
    )
    if ns.verify:
        cmd = [sys.executable, "-m", "ebooster_tools.precompile", "--verify-here"]
        return subprocess.run([*cmd, "--config", str(ns.config)]).returncode
    return 0


if __name__ == "__main__":
    sys.exit(main())
