"""The pressure controller killed during a brake and restarted, on real processes with one CPU
core kept busy (issue 17, goal 1): the series of runs and the one run the suite shares.

One run: the plant (real time, the car at rest) and the pressure controller as processes
(scripts/start_node.sh), an observer node that publishes a constant pressure target (5-100
bar, drawn per run) at 100 Hz and records what the plant publishes; a busy-loop process (the
hog) keeps one of the cores busy from before the graph starts to the end. 1.5 s (sim) into the
brake the controller is sent SIGKILL; after a random wait (0.2-1.5 s wall) it is started
again. Figures, all on sim time from the stamps the plant published:

- ``over`` / ``under``: the largest wheel pressure above / below the target from the kill
  (the last sample the old process answered) to 3 s after the restart (the first sample the
  new process answered, or the drive fed again if this observer saw that first) [bar]; the
  band is +-5 bar;
- ``backup_after_kill``: from the last answer to the first sample with the HCU backup on [s];
- ``handback_after_restart``: from the first answer of the new process to the first sample
  with the drive OK and the backup off [s] (the qualification and the hand-back; waited for
  up to ``HANDBACK_WAIT`` after the window, None if it did not come);
- ``trips_after_restart``: watchdog trips of the drive after the restart (starved answers);
- ``booster_share``: the share of the samples after the restart with the booster driving;
- ``monitor_level``: the highest plausibility-monitor level the restarted controller
  reported (0 = OK; no fault is injected, so anything else is a false trip);
  ``monitor_level_before_kill`` the same for the first process, during the brake before the
  kill (a false trip there is the starved loop's, not the restart's);
- ``crashed``: a node process that is not alive at the end, or a Traceback in its log
  before it is stopped (``traceback_at_stop``: the nodes that log one while stopping).

    python benchmarks/restart_series.py [--runs 30] [--seed 1] [--out FILE.json]

Writes the runs and a summary as JSON (default ``docs/restart_series.json``)
and prints one line per run. About 40-60 s per run on two loaded cores.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BAR = 1e5
#: The band the wheel pressure has to stay in, from the kill to WINDOW after the restart.
BAND = 5 * BAR
WINDOW = 3.0  # [s]
KILL_AFTER = 1.5  # [s] sim time of braking before the kill
#: [s of wall time] after the window, the longest wait for the hand-back (the restarted
#: process's discovery by the observer and the plant can take seconds on a hogged core)
HANDBACK_WAIT = 10.0
SCENARIO = """
name: controller_restart
description: the car at rest; the test brakes by pressure target, kills and restarts the controller
duration: 600.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 0.0}
acc: {enabled: false, set_speed: 0.0, time_gap: 1.8}
"""


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def start_hog() -> subprocess.Popen[bytes]:
    """A busy loop that keeps one core busy until it is ended by its PID."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def one_run(
    work: Path,
    rng: random.Random,
    domain: int,
    trace: Path | None = None,
    priority: int = 20,
) -> dict[str, Any]:
    """One kill and restart (module docstring) in ``work``; returns its figures (and writes
    the samples to ``trace`` as JSON if given). ``priority``: the nodes' loop threads under
    SCHED_FIFO at it, as ``scripts/start_graph.sh`` starts a real-time graph (0: normal
    scheduling, the loops then share the hogged cores with everything else)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from ebooster_msgs.msg import BoosterState, MotorCommand, PlantTruth, PressureTarget
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile

    from ebooster_common.node_tools import QOS_COMMAND, QOS_SENSOR

    target = rng.uniform(5.0, 100.0) * BAR
    restart_wait = rng.uniform(0.2, 1.5)
    work.mkdir(parents=True, exist_ok=True)
    run = work / "run"
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain),
        EBOOSTER_RUN_DIR=str(run),
        EBOOSTER_RT_PRIORITY=str(priority),
    )
    (work / "scenario.yaml").write_text(SCENARIO)

    def sh(*args: str) -> None:
        subprocess.run(
            [str(ROOT / "scripts/start_node.sh"), *args],
            check=True,
            env=env,
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
        )

    # Best effort at 1 kHz: a deep queue, so that a hiccup of this observer loses few samples.
    qos_deep = QoSProfile(
        history=QOS_SENSOR.history,
        depth=5000,
        reliability=QOS_SENSOR.reliability,
        durability=QOS_SENSOR.durability,
    )
    states: list[tuple[float, int, bool]] = []
    truth: list[tuple[float, float, float]] = []
    answers: list[tuple[float, int]] = []  # (answered sample's stamp, monitor level)
    plant_diag: list[str] = []
    hog = start_hog()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    figures: dict[str, Any] = {"target_bar": target / BAR, "restart_wait_s": restart_wait}
    try:
        n = Node("restart_watch", context=ctx, parameter_overrides=[])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(n)

        def sim(stamp: Any) -> float:
            return float(stamp.sec + stamp.nanosec * 1e-9)

        n.create_subscription(
            BoosterState,
            "/ebooster/state",
            lambda m: states.append((sim(m.header.stamp), m.drive_state, m.backup_active)),
            qos_deep,
        )
        n.create_subscription(
            PlantTruth,
            "/plant/truth",
            lambda m: truth.append(
                (sim(m.header.stamp), max(m.wheel_pressure), min(m.wheel_pressure))
            ),
            qos_deep,
        )
        n.create_subscription(
            MotorCommand,
            "/ebooster/motor_cmd",
            lambda m: answers.append((sim(m.state_stamp), m.monitor_level)),
            QoSProfile(depth=1000, reliability=QOS_COMMAND.reliability),
        )
        n.create_subscription(
            DiagnosticArray,
            "/diagnostics",
            lambda a: plant_diag.extend(s.message for s in a.status if s.name == "/plant"),
            50,
        )
        pub = n.create_publisher(PressureTarget, "/ebooster/pressure_target", QOS_COMMAND)
        msg = PressureTarget()
        msg.pressure, msg.mode = 0.0, PressureTarget.MODE_RELEASE
        last_pub = [0.0]

        def spin_for(cond: Callable[[], bool], timeout: float) -> bool:
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                if cond():
                    return True
                if time.monotonic() - last_pub[0] >= 0.01:  # the target at 100 Hz
                    last_pub[0] = time.monotonic()
                    if states:
                        stamp = states[-1][0]
                        msg.header.stamp.sec = int(stamp)
                        msg.header.stamp.nanosec = int((stamp % 1.0) * 1e9)
                    pub.publish(msg)
                ex.spin_once(timeout_sec=0.002)
            return bool(cond())

        sh("pressure_controller")
        sh("plant", "--ros-args", "-p", f"plant:scenario:={work / 'scenario.yaml'}")
        if not spin_for(lambda: len(answers) > 500 and len(states) > 100, 90.0):
            raise RuntimeError(f"the graph did not start ({len(states)} samples seen)")
        msg.pressure, msg.mode = target, PressureTarget.MODE_ACTIVE
        t_brake = states[-1][0]
        if not spin_for(lambda: states[-1][0] > t_brake + KILL_AFTER, 60.0):
            raise RuntimeError("sim time does not advance")
        os.kill(int((run / "pressure_controller.pid").read_text()), signal.SIGKILL)
        (run / "pressure_controller.pid").unlink()
        spin_for(lambda: False, restart_wait)
        n_old = len(answers)
        sh("pressure_controller")
        if not spin_for(lambda: len(answers) > n_old + 100, 90.0):
            raise RuntimeError("the restarted controller does not answer")
        t_new = max(t for t, _ in answers)  # after the restart: the window ends before this
        spin_for(lambda: states[-1][0] > t_new + WINDOW + 0.1, 60.0)
        # the hand-back may come after the window (the HCU holds the brake meanwhile): wait
        # for it up to HANDBACK_WAIT more, so that a booster that never qualifies shows
        spin_for(
            lambda: any(
                d == BoosterState.DRIVE_OK and not bk for t, d, bk in states[-200:] if t > t_new
            ),
            HANDBACK_WAIT,
        )
        spin_for(lambda: False, 0.5)  # drain the queues
        # The kill and the restart from the answered stamps (a loaded observer drains the dead
        # process's last answers late): the longest gap between answered samples of the
        # brake, which the new process's start (seconds) makes longer than any trip.
        stamps = sorted(t for t, _ in answers if t >= t_brake)
        k = max(range(len(stamps) - 1), key=lambda j: stamps[j + 1] - stamps[j])
        t_kill = stamps[k]  # the last sample the old process answered
        # The restart: the new process's first answer this observer got, or the drive fed
        # again if that was earlier (it matches the new publisher only after discovery; the
        # old process's commands lapse 10 ms after its last answer).
        back = [t for t, d, bk in states if t > t_kill + 0.02 and d == BoosterState.DRIVE_OK]
        t_restart = min([stamps[k + 1], *back[:1]])
        old_levels = [lv for t, lv in answers if t <= t_kill]
        new_levels = [lv for t, lv in answers if t >= stamps[k + 1]]
        window = [(t, hi, lo) for t, hi, lo in truth if t_kill <= t <= t_restart + WINDOW]
        after = [(t, d, bk) for t, d, bk in states if t_restart <= t <= t_restart + WINDOW]
        ok_at = [
            t for t, d, bk in states if t >= t_restart and d == BoosterState.DRIVE_OK and not bk
        ]
        trips = sum(
            1
            for (_, d0, _), (_, d1, _) in zip(after, after[1:])
            if d0 == BoosterState.DRIVE_OK and d1 != BoosterState.DRIVE_OK
        )
        backup_on = [t for t, _, bk in states if t >= t_kill and bk]
        figures.update(
            over_bar=max(hi - target for _, hi, _ in window) / BAR,
            under_bar=max(target - lo for _, _, lo in window) / BAR,
            samples=len(window),
            backup_after_kill_s=(backup_on[0] - t_kill) if backup_on else None,
            restart_after_kill_s=t_restart - t_kill,
            handback_after_restart_s=(ok_at[0] - t_restart) if ok_at else None,
            booster_at_end=bool(after) and after[-1][1] == BoosterState.DRIVE_OK,
            booster_share=sum(d == BoosterState.DRIVE_OK for _, d, _ in after)
            / max(len(after), 1),
            trips_after_restart=trips,
            monitor_level=max(new_levels, default=0),
            monitor_level_before_kill=max(old_levels, default=0),
            plant_reported_watchdog=any("watchdog" in m for m in plant_diag),
        )
        if trace is not None:
            trace.write_text(json.dumps({"states": states, "truth": truth, "answers": answers}))
        n.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
        crashed, at_stop = [], []
        for node in ("plant", "pressure_controller"):
            pidf, log = run / f"{node}.pid", run / "logs" / f"{node}.log"
            if not pidf.exists() or not alive(int(pidf.read_text())):
                crashed.append(node)
            if log.exists() and "Traceback" in log.read_text(errors="replace"):
                crashed.append(f"{node} (Traceback in its log)")
            size = log.stat().st_size if log.exists() else 0
            subprocess.run(
                [str(ROOT / "scripts/stop_node.sh"), node],
                env=env,
                cwd=ROOT,
                stdout=subprocess.DEVNULL,
            )
            # What a node logs while it is stopped (SIGINT) is reported, not a crash.
            if log.exists() and "Traceback" in log.read_text(errors="replace")[size:]:
                at_stop.append(node)
            if trace is not None and log.exists():
                trace.with_suffix(f".{node}.log").write_text(log.read_text(errors="replace"))
        hog.kill()
        hog.wait()
    figures["crashed"] = crashed
    figures["traceback_at_stop"] = at_stop
    return figures


def in_band(f: dict[str, Any]) -> bool:
    """The run met the goal: within the band, no monitor trip, no crash."""
    return bool(
        f["over_bar"] <= BAND / BAR
        and f["under_bar"] <= BAND / BAR
        and f["monitor_level"] == 0
        and not f["crashed"]
    )


def summary(runs: list[dict[str, Any]], seed: int, wall: float) -> dict[str, Any]:
    good = [f for f in runs if "error" not in f]
    return {
        "runs": len(runs),
        "in_band": sum(in_band(f) for f in good),
        "max_over_bar": max((f["over_bar"] for f in good), default=None),
        "max_under_bar": max((f["under_bar"] for f in good), default=None),
        "monitor_trips": sum(f["monitor_level"] != 0 for f in good),
        "monitor_trips_before_kill": sum(f.get("monitor_level_before_kill", 0) != 0 for f in good),
        "crashes": sum(bool(f["crashed"]) for f in runs),
        "handback_after_restart_s": sorted(
            f["handback_after_restart_s"] for f in good if f["handback_after_restart_s"]
        ),
        "no_handback": sum(f["handback_after_restart_s"] is None for f in good),
        "tracebacks_at_stop": sum(bool(f["traceback_at_stop"]) for f in good),
        "wall_s": wall,
        "load_average": os.getloadavg(),
        "cpus": os.cpu_count(),
        "machine": platform.machine(),
        "seed": seed,
        "command": " ".join(["python", "benchmarks/restart_series.py", *sys.argv[1:]]),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=ROOT / "docs/restart_series.json")
    ap.add_argument("--traces", type=Path, help="keep each run's samples here (JSON per run)")
    ap.add_argument(
        "--priority",
        type=int,
        default=20,
        help="SCHED_FIFO priority of the nodes' loops, as start_graph.sh (0: normal scheduling)",
    )
    ns = ap.parse_args()
    rng = random.Random(ns.seed)
    domain = int(os.environ.get("EBOOSTER_GRAPH_DOMAIN") or os.environ.get("ROS_DOMAIN_ID") or 0)
    domain = domain if domain and domain != 42 else rng.randint(120, 140)
    runs: list[dict[str, Any]] = []
    t0 = time.monotonic()
    ns.out.parent.mkdir(parents=True, exist_ok=True)
    if ns.traces:
        ns.traces.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as d:
        for k in range(ns.runs):
            trace = ns.traces / f"run{k}.json" if ns.traces else None
            try:
                f = one_run(Path(d) / f"run{k}", rng, domain, trace, ns.priority)
            except RuntimeError as exc:
                f = {"error": str(exc), "crashed": ["graph"]}
            runs.append(f)
            print(json.dumps({"run": k, **f}), flush=True)
            # After every run: a series stopped early keeps what it has.
            s = summary(runs, ns.seed, time.monotonic() - t0)
            ns.out.write_text(json.dumps({"summary": s, "runs": runs}, indent=1) + "\n")
    print(json.dumps(s))
    return 0 if s["in_band"] == len(runs) else 1


if __name__ == "__main__":
    raise SystemExit(main())
