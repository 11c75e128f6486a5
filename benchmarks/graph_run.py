"""Run a scenario on the real node graph: the one helper the graph tests and the graph
benchmarks share (scripts/start_graph.sh, wait for the plant to finish, scripts/stop_graph.sh).

Each run gets its own ROS domain (unless one is given) so that parallel runs do not cross.
"""

from __future__ import annotations

import os
import random
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: [% of one CPU] the plant's SCHED_FIFO threads may take for a real-time run's timing to be
#: judged. On the reference machine they take 40-41 % (docs/visitors_benchmark.md); on a
#: machine (or a host sharing it) half as fast again they took 63-68 %, the 1 kHz pair and
#: their receptions then ~75-80 % of each CPU, and every start of a Python process (a visitor,
#: the hog) pushed a CPU past the kernel's real-time budget: the loop was held 40-53 ms at
#: once, about once a second, and the drive's watchdog tripped (the watchdog doing its job).
#: Above this share the graph tests still check what they check but the trip counts, which
#: then measure the machine, are reported as an expected failure with the figure.
SLOW_LOOP_SHARE = 55.0


def graph_env(run_dir: Path, domain: int = 0) -> dict[str, str]:
    """The environment of a graph run: its run directory (PID files, logs) and a ROS domain
    (``domain``, else ``EBOOSTER_GRAPH_DOMAIN`` if set, else a random one in 102-119)."""
    env = dict(os.environ)
    domain = domain or int(os.environ.get("EBOOSTER_GRAPH_DOMAIN") or 0)
    env["ROS_DOMAIN_ID"] = str(domain or random.randint(102, 119))
    env["EBOOSTER_RUN_DIR"] = str(run_dir)
    return env


def fifo_cpu_seconds(pid: int) -> float:
    """[s] of CPU the SCHED_FIFO threads of process ``pid`` have run so far (0 when gone)."""
    from ebooster_common.realtime import thread_scheduling

    return sum(t.cpu_time for t in thread_scheduling(pid) if t.policy == os.SCHED_FIFO)


def too_slow(plant_fifo_share: float) -> str | None:
    """The reason a run's trip counts measure the machine (``SLOW_LOOP_SHARE``), or None."""
    if plant_fifo_share <= SLOW_LOOP_SHARE:
        return None
    return (
        f"the plant's loop took {plant_fifo_share:.0f} % of its CPU (reference machine 40-41 %,"
        f" judged up to {SLOW_LOOP_SHARE:.0f} %): this machine is too slow for the real-time"
        " graph's timing, and its trip counts measure the machine"
    )


def log_times(log: Path, text: str) -> list[float]:
    """The wall times [s since the epoch] of the lines of a node's log holding ``text``
    (rclpy's ``[LEVEL] [time] [node]: ...`` format; NaN where a line has no time)."""
    out = []
    if not log.exists():
        return out
    for line in log.read_text(errors="replace").splitlines():
        if text in line:
            try:
                out.append(float(line.split("[", 2)[2].split("]", 1)[0]))
            except (IndexError, ValueError):
                out.append(float("nan"))
    return out


def wait_for_exit(pid: int, timeout: float, poll: float = 0.2) -> bool:
    """Wait until process ``pid`` has exited; False if it still runs after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(poll)
    return False


def run_graph(
    scenario_ref: str,
    bag: Path,
    run_dir: Path,
    timeout: float,
    *extra: str,
    domain: int = 0,
    env: dict[str, str] | None = None,
) -> dict[str, str]:
    """Start the graph on ``scenario_ref`` (a library name or a YAML path) recording to ``bag``
    (``extra``: start_graph.sh options, e.g. ``--lockstep``), wait for the plant to finish the
    scenario, stop the graph. Returns the environment used. Raises TimeoutError when the plant
    has not finished within ``timeout`` [s] of wall time, RuntimeError when it did not reach
    the scenario's end (its log says why); the graph is stopped in every case."""
    env = env or graph_env(run_dir, domain)
    env["EBOOSTER_RUN_DIR"] = str(run_dir)
    start = [str(ROOT / "scripts/start_graph.sh"), scenario_ref, str(bag), *extra]
    try:
        # inside the try: a start that fails half-way stops the nodes it did start (they would
        # otherwise stay on the domain and answer in the next run)
        subprocess.run(start, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
        pid = int((run_dir / "plant.pid").read_text())
        if not wait_for_exit(pid, timeout):
            raise TimeoutError(f"the plant did not finish {scenario_ref} within {timeout:.0f} s")
    finally:
        stop = [str(ROOT / "scripts/stop_graph.sh")]
        subprocess.run(stop, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
    log = run_dir / "logs" / "plant.log"
    if log.exists() and "scenario done" not in log.read_text(errors="replace"):
        raise RuntimeError(f"{scenario_ref}: the plant stopped before the end (see {log})")
    return env
