"""Fault matrix (issue #7): each injectable plant fault is detected by the plausibility monitor
within its documented time, the documented degraded mode follows, and the pressure stays in
its bound. Plus the loss of commands (inverse model: hold, then ramp out) and the loss of the
pressure controller itself (drive watchdog -> HCU backup -> restart recovers, real processes).
The table with the measured times is in docs/reliability.md (benchmarks/fault_matrix.py).
"""

from __future__ import annotations

import math
import os
import random
import signal
import subprocess
import time
import warnings
from pathlib import Path
from typing import Any

import pytest

from conftest import CONFIG, ROOT, make_scenario
from ebooster_common import paramspec
from ebooster_control.cascade import MODE_FAULT
from ebooster_control.inverse_model import (
    MODE_ACTIVE,
    MODE_FALLBACK,
    MODE_HOLD,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
)
from ebooster_control.monitor import BOOSTER_OFF, OK, PRESSURE_OFF, MonitorConfig
from fault_loop import FaultTrace, run_loop

T_FAULT = 1.0  # [s] fault injected while holding 50 bar
BAR = 1e5


def profile(t: float) -> float:
    """Hold 50 bar, fault at 1.0 s, step to 100 bar at 1.3 s, down to 30 bar at 1.7 s."""
    if t < 0.1:
        return 0.0
    if t < 1.3:
        return 50 * BAR
    if t < 1.7:
        return 100 * BAR
    return 30 * BAR


@pytest.fixture(scope="module")
def mon_params() -> Any:
    return paramspec.load(
        MonitorConfig, CONFIG / "pressure_controller.yaml", "pressure_controller"
    ).monitor


def run_fault(fault: str, plant_params: Any, ctrl_params: Any, mon_params: Any) -> FaultTrace:
    faults = [] if fault == "none" else [{"t": T_FAULT, "fault": fault}]
    sc = make_scenario(faults=faults)  # car at rest: no ABS, the hydraulics alone
    return run_loop(plant_params, ctrl_params, mon_params, sc, profile, 2.1)


def at(tr: FaultTrace, t: float) -> int:
    return min(range(len(tr.t)), key=lambda k: abs(tr.t[k] - t))


def wheels(tr: FaultTrace, t: float, skip: tuple[int, ...] = ()) -> list[float]:
    return [p for i, p in enumerate(tr.p_wheel[at(tr, t)]) if i not in skip]


# fault: (level, largest detection time [s] after the fault, after which event [s], bound)
MATRIX = {
    # Booster off: the HCU pump builds the target in place of the booster.
    "booster_failed": (BOOSTER_OFF, 0.003, T_FAULT),
    # The drive may run any answer to the samples of the last current_window (13 ms, the
    # rx-lag limit): the deficit is judged against the smallest of them, ~20 ms.
    "phase_loss": (BOOSTER_OFF, 0.025, T_FAULT),
    # A frozen reading can only be seen once the rod moves: while holding it creeps (friction,
    # the controller's trim) and moves at the latest with the next change of the request.
    "angle_sensor": (BOOSTER_OFF, 0.020, 1.3),
    "pressure_sensor_stuck": (PRESSURE_OFF, 0.020, 1.3),
    # Pressure sensor not trusted: position control on the learned PV curve.
    "pressure_sensor_dropout": (PRESSURE_OFF, 0.020, T_FAULT),
    # A drift is found when it has moved the reading 0.8 mm of travel off the PV curve:
    # at 20 bar/s about 0.4-0.5 s (detection time = band / drift rate).
    "pressure_sensor_drift": (PRESSURE_OFF, 0.600, T_FAULT),
    # A valve stuck closed while holding changes nothing until the next apply (1.3 s).
    "inlet_valve_stuck": (PRESSURE_OFF, 0.250, 1.3),
}


@pytest.mark.parametrize("fault", sorted(MATRIX))
def test_fault_is_detected_in_time_and_the_pressure_stays_bounded(
    fault: str, plant_params: Any, ctrl_params: Any, mon_params: Any
) -> None:
    level, max_detect, event = MATRIX[fault]
    tr = run_fault(fault, plant_params, ctrl_params, mon_params)
    assert tr.detected_at is not None, f"{fault} not detected"
    assert 0.0 < tr.detected_at - T_FAULT and tr.detected_at - event <= max_detect, tr.reasons
    assert tr.level[-1] == level  # latched
    assert tr.reasons and tr.reasons[0]
    # Before the fault nothing tripped; the degraded mode holds to the end.
    assert all(lv == OK for t, lv in zip(tr.t, tr.level) if t < T_FAULT)
    skip = (0,) if fault == "inlet_valve_stuck" else ()  # the FL wheel is cut off
    # Bound everywhere: never above 1.3 x the target + 5 bar, nor above 160 bar.
    for k, t in enumerate(tr.t):
        if t > 0.2:
            top = max(p for i, p in enumerate(tr.p_wheel[k]) if i not in skip)
            target = max(tr.target[max(0, k - 300) : k + 1])  # the last 0.3 s (release lag)
            assert top <= 1.3 * target + 5 * BAR and top <= 160 * BAR, (t, top / BAR)
    if level == BOOSTER_OFF:
        # Drive released (MODE_FAULT, zero current), the HCU backup brakes the target.
        k = at(tr, tr.detected_at + 0.002)
        assert tr.mode[k] == MODE_FAULT and tr.current_ref[k] == 0.0
        backup = tr.first(tr.backup, after=T_FAULT)
        assert backup is not None and backup - tr.detected_at <= 0.015  # the 10 ms watchdog
        assert all(p >= 40 * BAR for p in wheels(tr, 1.25))  # the braking held (50 bar asked)
        assert all(abs(p - 100 * BAR) <= 10 * BAR for p in wheels(tr, 1.65))  # pump build
        assert all(abs(p - 30 * BAR) <= 5 * BAR for p in wheels(tr, 2.05))
    else:
        # Position control on the learned PV curve: the drive stays on, no backup.
        assert not any(tr.backup)
        assert all(m != MODE_FAULT for m in tr.mode)
        assert all(60 * BAR <= p <= 135 * BAR for p in wheels(tr, 1.65, skip))
        assert all(20 * BAR <= p <= 40 * BAR for p in wheels(tr, 2.05, skip))


@pytest.mark.parametrize("fault", ["none", "pump_failed"])
def test_no_false_detection_and_pump_failure_is_not_observable_by_the_booster(
    fault: str, plant_params: Any, ctrl_params: Any, mon_params: Any
) -> None:
    """The HCU pump runs only in ABS and backup; with a healthy booster a dead pump changes
    nothing the booster's sensors see (the ESC's own pump monitoring must find it)."""
    tr = run_fault(fault, plant_params, ctrl_params, mon_params)
    assert tr.detected_at is None and max(tr.level) == OK
    assert all(abs(p - 100 * BAR) <= 5 * BAR for p in wheels(tr, 1.65))
    assert all(abs(p - 30 * BAR) <= 3 * BAR for p in wheels(tr, 2.05))


def test_no_false_detection_under_abs_on_a_low_mu_road(
    plant_params: Any, ctrl_params: Any, mon_params: Any
) -> None:
    """ABS works the valves (the MC sees a stiffer circuit); the monitor must not trip."""
    sc = make_scenario(ego={"speed": 20.0}, road={"mu": 0.3, "grade": 0.0})
    tr = run_loop(plant_params, ctrl_params, mon_params, sc, lambda t: 80 * BAR, 2.0)
    assert max(tr.level) == OK, tr.reasons


def test_command_loss_holds_then_ramps_out(inv_params: Any) -> None:
    """ADAS commands stop while braking: the last request is held for fallback_hold_time
    after the source expired (its timeout), then ramped out at fallback_jerk; at standstill
    the brakes stay applied."""
    a = inv_params.arbitration
    m = BrakeRequestManager(inv_params)
    dt, t = 0.01, 0.0
    m.set_vehicle(20.0, 0.0)
    for _ in range(100):  # 1 s of 3 m/s^2 requests at 100 Hz
        assert m.submit(t, t, 3.0, SOURCE_EXTERNAL, "external", None) == ""
        out = m.step(t, dt)
        t += dt
    assert out.mode == MODE_ACTIVE and out.deceleration_request == pytest.approx(3.0)
    t_last = t - dt
    trace = []
    while t < t_last + 3.0:
        out = m.step(t, dt)
        trace.append((t - t_last, m.decel, out.mode))
        t += dt
    expire = a.timeout_external  # the source of these requests
    held = [d for s, d, _ in trace if s < expire + a.fallback_hold_time - dt]
    assert min(held) == pytest.approx(3.0, abs=1e-9)  # held for timeout + hold time
    assert all(mode == MODE_FALLBACK for s, _, mode in trace if expire + dt < s < 2.0)
    ramp_end = expire + a.fallback_hold_time + 3.0 / a.fallback_jerk
    mid = expire + a.fallback_hold_time + 0.5 * 3.0 / a.fallback_jerk
    d_mid = next(d for s, d, _ in trace if s >= mid)
    assert d_mid == pytest.approx(1.5, abs=0.1)  # ramping at fallback_jerk
    assert all(d == 0.0 for s, d, _ in trace if s > ramp_end + 0.05)
    # At standstill the brakes stay applied (the car must not roll away).
    m2 = BrakeRequestManager(inv_params)
    m2.set_vehicle(0.0, 0.0)
    m2.submit(0.0, 0.0, 2.0, SOURCE_EXTERNAL, "external", None)
    for k in range(500):
        out = m2.step(k * dt, dt)
    assert out.mode == MODE_HOLD and out.pressure >= a.hold_pressure


def test_controller_silent_drive_watchdog_then_hcu_backup_then_recovery(
    plant_params: Any, ctrl_params: Any, mon_params: Any
) -> None:
    """The controller's commands stop at 1.0 s (while holding 50 bar) and a fresh controller
    starts at 1.6 s: the drive's watchdog trips after watchdog_time, the HCU backup holds and
    follows the target (100 bar from 1.3 s), and the booster takes over again."""
    wd = plant_params.motor.watchdog_time
    tr = run_loop(
        plant_params,
        ctrl_params,
        mon_params,
        make_scenario(),
        profile,
        2.1,
        controller_alive=lambda t: not 1.0 <= t < 1.6,
    )
    t_wd = tr.first([d == 1 for d in tr.drive_state], after=1.0)
    assert t_wd is not None and wd <= t_wd - 1.0 <= wd + 0.002
    t_bk = tr.first(tr.backup, after=1.0)
    assert t_bk is not None and t_bk - t_wd <= 0.002
    assert all(p >= 45 * BAR for k in range(at(tr, 1.05), at(tr, 1.3)) for p in tr.p_wheel[k])
    # The pump builds the 100 bar step more slowly than the booster would (~170 bar/s here).
    assert all(p >= 90 * BAR for p in wheels(tr, 1.6))
    assert all(p <= 105 * BAR for k in range(at(tr, 1.0), at(tr, 1.6)) for p in tr.p_wheel[k])
    t_ok = tr.first([d == 0 for d in tr.drive_state], after=1.6)
    assert t_ok is not None and t_ok - 1.6 <= 0.003
    assert not any(tr.backup[at(tr, 1.65) :])
    assert max(tr.level[: at(tr, 1.6)]) == OK  # a silent controller is not a booster fault
    # Known limit (docs/reliability.md): the hand-back from the backup while braking leaves
    # the fluid the pump drew from the reservoir in the circuit; the booster's travel trim
    # cannot absorb it, so the pressure overshoots after the take-over. Not asserted here.


# --- real processes: the pressure controller dies and comes back --------------------------------
SCENARIO = """
name: controller_loss
description: brake at 2.5 m/s^2 from 25 m/s; the test kills and restarts the controller
duration: 40.0
road: {mu: 1.0, grade: 0.0}
ego: {speed: 25.0}
acc: {enabled: false, set_speed: 0.0, time_gap: 1.8}
"""


@pytest.mark.graph
def test_controller_death_trips_the_watchdog_backup_holds_and_restart_recovers(
    tmp_path: Path,
) -> None:
    """Real processes in real time on two shared cores: the timing bounds below hold in about
    7 runs of 8 here (one in 8 misses one by a scheduling hiccup of the test's own observer).
    One retry, on a fresh graph, keeps that from failing the suite; two misses fail it."""
    try:
        _controller_death_once(tmp_path / "try1")
    except AssertionError as first:
        warnings.warn(f"controller-death run 1 missed a bound ({first}); again", stacklevel=1)
        _controller_death_once(tmp_path / "try2")


def _controller_death_once(tmp_path: Path) -> None:
    tmp_path.mkdir(parents=True)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from ebooster_msgs.msg import BoosterState, MotorCommand, PlantTruth, PressureTarget
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from ebooster_common.node_tools import QOS_SENSOR

    domain = random.randint(60, 100)  # not 42 (the project's default); other tests: 102-230
    run = tmp_path / "run"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), EBOOSTER_RUN_DIR=str(run))
    (tmp_path / "controller_loss.yaml").write_text(SCENARIO)
    start = [str(ROOT / "scripts/start_node.sh")]

    def sh(*args: str) -> None:
        subprocess.run([*start, *args], check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    states: list[tuple[float, int, bool]] = []
    truth: list[tuple[float, float]] = []
    diags: list[tuple[float, int, str]] = []
    answered: list[float] = []  # state stamps the controller answered
    targets: list[tuple[float, float]] = []  # (stamp, pressure) as the plant's HCU gets them
    try:
        n = Node("fault_watch", context=ctx, parameter_overrides=[])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(n)

        def sim(stamp: Any) -> float:
            return stamp.sec + stamp.nanosec * 1e-9

        n.create_subscription(
            BoosterState,
            "/ebooster/state",
            lambda m: states.append((sim(m.header.stamp), m.drive_state, m.backup_active)),
            QOS_SENSOR,
        )
        n.create_subscription(
            PlantTruth,
            "/plant/truth",
            lambda m: truth.append((sim(m.header.stamp), min(m.wheel_pressure))),
            QOS_SENSOR,
        )
        n.create_subscription(
            PressureTarget,
            "/ebooster/pressure_target",
            lambda m: targets.append((sim(m.header.stamp), m.pressure)),
            50,
        )
        n.create_subscription(
            MotorCommand,
            "/ebooster/motor_cmd",
            lambda m: answered.append(sim(m.state_stamp)),
            10,
        )
        n.create_subscription(
            DiagnosticArray,
            "/diagnostics",
            lambda a: diags.extend(
                (sim(a.header.stamp), int.from_bytes(s.level, "little"), s.message)
                for s in a.status
                if s.name == "/plant"
            ),
            50,
        )
        sh("pressure_controller")
        sh("inverse_model")
        time.sleep(2.0)
        sh("plant", "--ros-args", "-p", f"plant:scenario:={tmp_path / 'controller_loss.yaml'}")

        def spin_for(cond: Any, timeout: float) -> bool:
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                if cond():
                    return True
                ex.spin_once(timeout_sec=0.01)
            return bool(cond())

        assert spin_for(lambda: len(states) > 200, 40.0), "the graph did not start"
        t_begin = states[0][0]
        sh(
            "command_player",
            "--decel",
            "2.5",
            "--duration",
            "30",
            "--ros-args",
            "-p",
            "use_sim_time:=true",
        )

        def sim_now() -> float:
            return states[-1][0] - t_begin if states else 0.0

        # Kill once the braking has settled: 1.5 s of sim time after the target passed 3 bar.
        def braking_for() -> float:
            on = [t for t, q in targets if q > 3 * BAR]
            return sim_now() - (on[0] - t_begin) if on else 0.0

        assert spin_for(lambda: braking_for() > 1.5, 90.0), "no braking request arrived"
        recent = [q for t, q in targets if t >= targets[-1][0] - 0.2]
        p_before = max(recent)  # the commanded braking at the kill
        assert p_before > 1 * BAR, f"not braking before the kill: {[q / BAR for q in recent]}"
        pid = int((run / "pressure_controller.pid").read_text())
        os.kill(pid, signal.SIGKILL)
        t_kill = sim_now()
        assert spin_for(lambda: sim_now() > t_kill + 3.0, 60.0)
        # From the last answered sample on, the drive stays in its watchdog (10 ms) and the
        # HCU backup brakes, until the restart. (Under CPU starvation the watchdog also trips
        # now and then while the controller lives: answers later than 10 ms; counted by the
        # plant as drive_watchdog_trips, see docs/reliability.md.)
        t_last = max(answered) - t_begin
        # Bound: watchdog 10 ms from the last command APPLIED, which is the last answer's
        # arrival (its latency, up to a few ms in real time) at the plant's next tick, plus one
        # sample of sensor delay: 20 ms after the last answered sample.
        after = [(t, d, bk) for t, d, bk in states if t - t_begin > t_last + 0.020]

        def target_at(t: float) -> float:
            before = [q for s, q in targets if s <= t - 0.02]
            return before[-1] if before else 0.0

        assert after and all(d == BoosterState.DRIVE_WATCHDOG for _, d, _ in after)
        assert all(bk for t, _, bk in after if target_at(t) > 1 * BAR)  # backup brakes it
        t_wd = next(
            t - t_begin
            for t, d, _ in states
            if t - t_begin > t_last and d == BoosterState.DRIVE_WATCHDOG
        )
        t_bk = next(t - t_begin for t, _, bk in states if t - t_begin > t_last and bk)
        assert t_wd - t_last <= 0.020 and t_bk - t_last <= 0.020
        alive = [d for t, d, _ in states if t_kill - 3.0 < t - t_begin < t_kill]
        ok_share = sum(d == BoosterState.DRIVE_OK for d in alive) / max(len(alive), 1)

        # The backup brakes what is commanded: the wheels follow the pressure target.
        def error(t0: float, t1: float) -> tuple[float, float]:
            worst, n_cmp = 0.0, 0
            for t, p in truth:
                if t0 < t - t_begin < t1:
                    before = [q for s, q in targets if s <= t - 0.05]  # the pump's lag
                    if before:
                        worst = max(worst, abs(p - before[-1]) - 0.3 * before[-1])
                        n_cmp += 1
            return worst, n_cmp

        worst, n_cmp = error(t_kill + 0.3, t_kill + 3.0)
        assert n_cmp > 100 and worst <= 3 * BAR, f"backup off the target by {worst / BAR} bar"
        held = [p for t, p in truth if t_kill + 0.3 < t - t_begin < t_kill + 3.0]
        assert any(lv == 2 and "watchdog" in msg for t, lv, msg in diags)  # graph reports it
        # Restart: the drive follows again, the backup lets go, the braking goes on.
        (run / "pressure_controller.pid").unlink()
        sh("pressure_controller")
        t_restart = sim_now()
        assert spin_for(
            lambda: states[-1][1] == BoosterState.DRIVE_OK and not states[-1][2], 60.0
        ), "the restarted controller did not take over"
        t_ok = sim_now()
        assert spin_for(lambda: sim_now() > t_ok + 2.0, 60.0)
        # Braking is not lost after the restart. (Its hand-back overshoots: a known limit, see
        # docs/reliability.md; the figure is printed, not asserted.)
        late = [
            (p, [q for s, q in targets if s <= t - 0.05][-1])
            for t, p in truth
            if t_ok + 1.0 < t - t_begin < t_ok + 2.0
        ]
        # (On average: under CPU load the restarted loop chatters, see known limits.)
        mean_p = sum(p for p, _ in late) / max(len(late), 1)
        mean_q = sum(q for _, q in late) / max(len(late), 1)
        assert len(late) > 100 and mean_p >= 0.5 * mean_q - 1 * BAR, (mean_p, mean_q)
        worst_after = max(p - q for p, q in late)
        print(
            f"last answer at {t_last:.3f} s: watchdog +{(t_wd - t_last) * 1e3:.0f} ms, backup "
            f"+{(t_bk - t_last) * 1e3:.0f} ms, held {min(held) / BAR:.1f}-{max(held) / BAR:.1f} "
            f"bar (target {p_before / BAR:.1f}), off the target by <= 30 % + "
            f"{max(worst, 0.0) / BAR:.1f} bar; restart took over {t_ok - t_restart:.2f} s sim "
            f"later, then at most {worst_after / BAR:+.1f} bar off the target; drive OK in "
            f"{ok_share:.0%} of the samples before the kill"
        )
        n.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
        for node in ("command_player", "plant", "inverse_model", "pressure_controller"):
            subprocess.run(
                [str(ROOT / "scripts/stop_node.sh"), node],
                env=env,
                cwd=ROOT,
                stdout=subprocess.DEVNULL,
            )
    assert math.isfinite(p_before)
