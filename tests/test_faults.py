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
from bench_control import Spread, StepTest, spread_plant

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
    """Hold 50 bar, fault at 1.0 s, step to 100 bar at 1.3 s, down to 30 bar at 2.0 s (the
    100 bar held long enough for the HCU pump to build it after a fault found at the step)."""
    if t < 0.1:
        return 0.0
    if t < 1.3:
        return 50 * BAR
    if t < 2.0:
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
    return run_loop(plant_params, ctrl_params, mon_params, sc, profile, 2.4)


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
    # A drift is found when it has moved the reading monitor.pv_band (0.3 mm of travel) off
    # the level the rod rests at, or off the learned curve by the band plus its uncertainty:
    # at 20 bar/s 0.22 s while holding, 0.33 s during a step (benchmarks/fault_matrix.py).
    "pressure_sensor_drift": (PRESSURE_OFF, 0.450, T_FAULT),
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
        # The pump build: its suction comes through the MC, so it waits for the released rod
        # to retract towards the ports (~0.3 s from 10.5 mm); a frozen angle found at the
        # step (1.3 s, its latest) reaches 100 bar ~0.55 s later.
        assert all(abs(p - 100 * BAR) <= 10 * BAR for p in wheels(tr, 1.95))
        assert all(abs(p - 30 * BAR) <= 5 * BAR for p in wheels(tr, 2.35))
    else:
        # Position control on the learned PV curve: the drive stays on, no backup.
        assert not any(tr.backup)
        assert all(m != MODE_FAULT for m in tr.mode)
        assert all(60 * BAR <= p <= 135 * BAR for p in wheels(tr, 1.65, skip))
        assert all(20 * BAR <= p <= 40 * BAR for p in wheels(tr, 2.35, skip))


@pytest.mark.parametrize("fault", ["none", "pump_failed"])
def test_no_false_detection_and_pump_failure_is_not_observable_by_the_booster(
    fault: str, plant_params: Any, ctrl_params: Any, mon_params: Any
) -> None:
    """The HCU pump runs only in ABS and backup; with a healthy booster a dead pump changes
    nothing the booster's sensors see (the ESC's own pump monitoring must find it)."""
    tr = run_fault(fault, plant_params, ctrl_params, mon_params)
    assert tr.detected_at is None and max(tr.level) == OK
    assert all(abs(p - 100 * BAR) <= 5 * BAR for p in wheels(tr, 1.65))
    assert all(abs(p - 30 * BAR) <= 3 * BAR for p in wheels(tr, 2.35))


def test_no_false_detection_under_abs_on_a_low_mu_road(
    plant_params: Any, ctrl_params: Any, mon_params: Any
) -> None:
    """ABS works the valves (the MC sees a stiffer circuit); the monitor must not trip."""
    sc = make_scenario(ego={"speed": 20.0}, road={"mu": 0.3, "grade": 0.0})
    tr = run_loop(plant_params, ctrl_params, mon_params, sc, lambda t: 80 * BAR, 2.0)
    assert max(tr.level) == OK, tr.reasons


#: The spread's stiff corner (benchmarks/bench_control.py: PV stiffness +15 %, friction -30 %,
#: pad mu -20 %, mass +40 %): its circuit is 19 % off the nominal PV curve's shape, which the
#: monitor's checks read until the adaptation has learned the car's curve in a brake.
STIFF = Spread(1.15, 0.7, 0.8, 1.4)


@pytest.mark.parametrize(("p_from", "p_to"), [(80, 20), (20, 80), (10, 100), (100, 10)])
def test_first_brake_on_a_stiff_circuit_does_not_trip(
    plant_params: Any, ctrl_params: Any, mon_params: Any, p_from: float, p_to: float
) -> None:
    """The first brake after an adaptation reset on the stiff corner, held at one level and
    stepped to another: the level change moves the residual by the curve's shape error
    (80 -> 20 bar: +0.91 mm; 10 -> 100 bar: -1.49 mm), which the band allows for through the
    checks' curve uncertainty (``pv_model_sigmas``); with the fixed 0.8 mm band every one of
    these tripped "pressure reads low/high" and the HCU took over (9.4 bar overshoot)."""
    st = StepTest("level change", p_from * BAR, p_to * BAR)
    prof = st.profile()
    tr = run_loop(
        spread_plant(plant_params, STIFF),
        ctrl_params,
        mon_params,
        make_scenario(),
        lambda t: prof(t) if t >= 0.1 else 0.0,
        st.duration,
    )
    assert max(tr.level) == OK, tr.reasons
    assert not any(tr.backup)
    end = wheels(tr, st.duration - 0.01)
    assert all(abs(p - p_to * BAR) <= 2 * BAR for p in end)


@pytest.mark.parametrize("fault", ["pressure_sensor_drift", "pressure_sensor_stuck"])
def test_a_real_fault_on_the_stiff_circuit_is_still_detected(
    plant_params: Any, ctrl_params: Any, mon_params: Any, fault: str
) -> None:
    """The same corner in its first brake with a real fault: found within the matrix's time
    (measured: drift 248 ms, 388 ms with the fixed band; stuck 6 ms after the rod moves)."""
    level, max_detect, event = MATRIX[fault]
    tr = run_fault(fault, spread_plant(plant_params, STIFF), ctrl_params, mon_params)
    assert tr.detected_at is not None and 0.0 < tr.detected_at - T_FAULT, tr.reasons
    assert tr.detected_at - event <= max_detect, tr.reasons
    assert tr.level[-1] == level
    assert all(lv == OK for t, lv in zip(tr.t, tr.level) if t < T_FAULT)


def test_command_loss_holds_then_ramps_out(inv_params: Any) -> None:
    """ADAS commands stop while braking: the last request is held for fallback_hold_time
    after the source expired (its timeout), then ramped out at fallback_jerk; at standstill
    the brakes stay applied."""
    a = inv_params.arbitration
    m = BrakeRequestManager(inv_params)
    dt, t = 0.01, 0.0
    m.set_vehicle(20.0, 0.0)
    for _ in range(100):  # 1 s of 3 m/s^2 requests at 100 Hz
        assert m.submit(t, t, 3.0, SOURCE_EXTERNAL, "external", None) is None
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
    follows the target (100 bar from 1.3 s), and the booster takes over again: the HCU holds
    the wheels until the booster's MC pressure has come up to them (hand-back), the cascade
    re-learns its travel offset, the pressure stays within HANDBACK_OVERSHOOT of the target."""
    wd = plant_params.motor.watchdog_time
    tr = run_loop(
        plant_params,
        ctrl_params,
        mon_params,
        make_scenario(),
        profile,
        2.4,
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
    check_handback(tr, 1.6, 1.7)
    # The release to 30 bar after the take-over: the surplus goes out through the ports.
    assert max(tr.level) == OK, tr.reasons
    assert all(abs(p - 30 * BAR) <= 3 * BAR for p in wheels(tr, 2.35))


#: Largest wheel pressure above the target while the booster takes back over from the HCU
#: backup (docs/reliability.md, hand-back table): after a restart measured +0.6 to +1.5 bar;
#: after a starved controller's gap of 12-38 ms (the rod still far forward when the drive is
#: back, the take-over's trajectory starting at the rod) +0.6 to +1.7 bar at 50 bar and +0.2 to
#: +4.3 bar at 100 bar over every 1 ms gap: the rod, retracting while the drive was off, leaves
#: a cavity in the MC (the closed USVs hold the wheels), fills it at no pressure when the drive
#: is back and meets the wheels at up to ~35 mm/s. Before the trajectory started at the rod,
#: the take-over drove the rod back at full speed first and the loop rang: +0.2 to +7.0 bar.
HANDBACK_OVERSHOOT = 5 * BAR
#: The same in real processes on two cores loaded by other work, as a share of the target
#: plus an allowance: the restarted Python process is starved in its first 100 ms (measured
#: +2.7, +7.4, +8.1, +14.4 and once +52 bar over a ~21 bar target; docs/reliability.md).
HANDBACK_REAL_TIME_SHARE, HANDBACK_REAL_TIME_ALLOWANCE = 0.5, 5 * BAR
#: Longest hand-back: the USVs open once the booster's MC pressure has met the wheels'
#: (measured 52-65 ms after a restart, the rod passing the compensation ports at the port
#: speed; 16-45 ms after a starved gap).
HANDBACK_TIME = 0.15


def check_handback(tr: FaultTrace, t_restart: float, t_end: float) -> None:
    """From ``t_restart`` (the controller answers again) to ``t_end`` (the target is steady):
    the HCU holds the wheels, hands back within HANDBACK_TIME, and the wheels stay within
    HANDBACK_OVERSHOOT above and 10 bar below the target."""
    k0, k1 = at(tr, t_restart), at(tr, t_end)
    t_hb = tr.first(tr.handback, after=t_restart)
    assert t_hb is not None and t_hb - t_restart <= 0.003
    t_open = tr.first([not h for h in tr.handback], after=t_hb)
    assert t_open is not None and t_open - t_restart <= HANDBACK_TIME
    over = max(max(tr.p_wheel[k]) - tr.target[k] for k in range(k0, k1))
    under = max(tr.target[k] - min(tr.p_wheel[k]) for k in range(k0, k1))
    assert over <= HANDBACK_OVERSHOOT, f"hand-back overshoot {over / BAR:.2f} bar"
    assert under <= 10 * BAR, f"hand-back dip {under / BAR:.2f} bar"
    assert min(tr.travel_offset[k0:k1]) < 0.0  # the surplus the backup left was learned


def hold_loop(
    plant_params: Any,
    ctrl_params: Any,
    mon_params: Any,
    pressure: float,
    duration: float,
    **timing: Any,
) -> FaultTrace:
    """The core loop holding ``pressure`` [bar] from 0.1 s on, the car at rest; ``timing``:
    run_loop's controller_alive / commands_lost."""
    target = pressure * BAR
    return run_loop(
        plant_params,
        ctrl_params,
        mon_params,
        make_scenario(),
        lambda t: 0.0 if t < 0.1 else target,
        duration,
        **timing,
    )


@pytest.mark.parametrize(
    ("pressure", "silent_from", "silent_to"),
    [(p, 1.0, 1.6) for p in (5.0, 12.0, 21.5, 50.0, 100.0)]
    + [
        (p, 1.0, 1.0 + gap)
        for p in (50.0, 100.0)
        for gap in (0.012, 0.018, 0.024, 0.030, 0.036, 0.038)
    ],
)
def test_handback_from_the_backup_is_bumpless(
    plant_params: Any,
    ctrl_params: Any,
    mon_params: Any,
    pressure: float,
    silent_from: float,
    silent_to: float,
) -> None:
    """Holding a target, the controller falls silent (restart after 0.6 s, or a 12-38 ms
    gap of a starved process): hand-back within HANDBACK_TIME and HANDBACK_OVERSHOOT."""
    tr = hold_loop(
        plant_params,
        ctrl_params,
        mon_params,
        pressure,
        silent_to + 0.4,
        controller_alive=lambda t: not silent_from <= t < silent_to,
    )
    assert any(tr.backup)
    check_handback(tr, silent_to, silent_to + 0.4)
    assert max(tr.level) == OK, tr.reasons


#: A restarted controller on loaded cores (the real-process test below) is starved in its
#: first few hundred ms: it answers every sample, but some answers come too late for the drive
#: (its rx-lag check), in runs of 12-30 ms, each a watchdog trip, a backup phase and a
#: hand-back to a controller that kept its state. Largest wheel pressure above the target over
#: the 2 s after the restart (measured over the patterns below +0.8 to +6.7 bar; before the
#: take-over started from the rod and let the PID act on a learned offset's goal, +1.6 to
#: +12.3 bar, the monitor tripped on 6 of the 24, a false sensor dropout or PV offset, and 3
#: lost the braking: docs/reliability.md, hand-back).
RETRIP_OVERSHOOT = 8 * BAR


def _retrip_windows(seed: int) -> list[tuple[float, float]]:
    """Runs of late answers after a restart at 1.6 s: 12-30 ms each, 10-60 ms apart, to 2.2 s."""
    rng = random.Random(seed)
    windows, t = [], 1.6 + rng.uniform(0.03, 0.08)
    while t < 2.2:
        gap = rng.uniform(0.012, 0.03)
        windows.append((t, t + gap))
        t += gap + rng.uniform(0.01, 0.06)
    return windows


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("pressure", [12.0, 21.5])
def test_a_starved_restart_trips_and_hands_back_again_without_a_false_fault(
    plant_params: Any, ctrl_params: Any, mon_params: Any, pressure: float, seed: int
) -> None:
    """Holding a target, the controller dies (1.0 s) and restarts (1.6 s), then loses its
    answers in runs (``_retrip_windows``): every trip is held by the backup and handed back
    within RETRIP_OVERSHOOT, and the monitor does not mistake the hand-backs for a fault."""
    windows = _retrip_windows(seed)
    tr = hold_loop(
        plant_params,
        ctrl_params,
        mon_params,
        pressure,
        3.6,
        controller_alive=lambda t: not 1.0 <= t < 1.6,
        commands_lost=lambda t: any(a <= t < b for a, b in windows),
    )
    k0 = at(tr, 1.6)
    trips = sum(1 for k in range(k0, len(tr.t)) if tr.backup[k] and not tr.backup[k - 1])
    assert trips >= len(windows) // 2  # the lost answers did trip the drive
    over = max(max(tr.p_wheel[k]) - tr.target[k] for k in range(k0, len(tr.t)))
    assert over <= RETRIP_OVERSHOOT, f"overshoot {over / BAR:.2f} bar"
    assert max(tr.level) == OK, tr.reasons
    assert all(abs(p - pressure * BAR) <= 2 * BAR for p in wheels(tr, 3.55))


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
    """Real processes in real time on two shared cores. Every bound is on sim time, from the
    stamps of what the plant published (not the wall clock), and tolerates samples the test's
    own observer missed under load; one retry on a fresh graph stays for a graph that does not
    start or a run starved beyond the bounds (two misses fail the suite)."""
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
    from rclpy.qos import QoSProfile

    from ebooster_common.node_tools import QOS_SENSOR

    # The plant's samples are best effort at 1 kHz: a deep queue, so that a scheduling hiccup
    # of this observer loses none of them (the bounds below still tolerate gaps).
    qos_deep = QoSProfile(
        history=QOS_SENSOR.history,
        depth=5000,
        reliability=QOS_SENSOR.reliability,
        durability=QOS_SENSOR.durability,
    )

    # A domain of its own: the one exported for this run if it is not the project's default
    # (42, a graph may be running there), else a random one (other tests: 102-230). Another
    # graph on the same domain would answer for the killed controller.
    domain = int(os.environ.get("ROS_DOMAIN_ID", "42"))
    if domain == 42:
        domain = random.randint(60, 100)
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
        # The kill in sim time: the last sample the controller answered (this observer may
        # lag behind the graph under load; it drains its queues in order).
        assert spin_for(lambda: sim_now() > max(answered) - t_begin + 3.0, 90.0)
        spin_for(lambda: False, 1.0)  # drain what is still queued (answers among it)
        t_last = max(answered) - t_begin
        # From the last answered sample on, the drive stays in its watchdog (10 ms) and the
        # HCU backup brakes, until the restart. (Under CPU starvation the watchdog also trips
        # now and then while the controller lives: answers later than 10 ms; counted by the
        # plant as drive_watchdog_trips, see docs/reliability.md.)
        # Bound: the drive applies an answer at most watchdog_time old (its rx-lag check), so the
        # last one is applied at most 10 ms after the last answered sample, at the plant's next
        # tick (1 ms); the watchdog trips 10 ms later; the sample saying so is one sample late
        # (sensor delay): the drive is off at the latest 22 ms after the last answered sample.
        bound = 0.022
        window = [
            (t - t_begin, d, bk) for t, d, bk in states if t_last < t - t_begin < t_last + 3.0
        ]
        # Best effort: under load the observer gets about half of them (measured 54 %); the
        # checks below hold on every sample it got, so it needs enough of them to mean anything.
        assert len(window) >= 0.3 * 3.0 / 1e-3, f"observer got {len(window)} samples of 3000"
        after = [(t, d, bk) for t, d, bk in window if t > t_last + bound]

        def target_at(t: float) -> float:
            before = [q for s, q in targets if s <= t - 0.02]
            return before[-1] if before else 0.0

        assert after and all(d == BoosterState.DRIVE_WATCHDOG for _, d, _ in after)
        # The HCU backup brakes from the watchdog on (its 1 ms logic, one sample late), on
        # every sample received (the first watchdog sample received may follow a gap: its
        # time is reported, not bounded).
        t_wd = next(t for t, d, _ in window if d == BoosterState.DRIVE_WATCHDOG)
        ok_last = max((t for t, d, _ in window if d == BoosterState.DRIVE_OK), default=t_last)
        assert all(
            bk for t, _, bk in window if t > ok_last + 0.003 and target_at(t + t_begin) > BAR
        )
        t_bk = next(t for t, _, bk in window if bk)
        alive = [d for t, d, _ in states if t_last - 3.0 < t - t_begin < t_last]
        ok_share = sum(d == BoosterState.DRIVE_OK for d in alive) / max(len(alive), 1)

        # The backup brakes what is commanded: the wheels follow the pressure target.
        def error(t0: float, t1: float) -> tuple[float, float]:
            worst, n_cmp = 0.0, 0
            for t, _, p in truth:
                if t0 < t - t_begin < t1:
                    before = [q for s, q in targets if s <= t - 0.05]  # the pump's lag
                    if before:
                        worst = max(worst, abs(p - before[-1]) - 0.3 * before[-1])
                        n_cmp += 1
            return worst, n_cmp

        worst, n_cmp = error(t_last + 0.3, t_last + 3.0)
        assert n_cmp > 100 and worst <= 3 * BAR, f"backup off the target by {worst / BAR} bar"
        held = [p for t, _, p in truth if t_last + 0.3 < t - t_begin < t_last + 3.0]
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
        # Hand-back (the HCU holds the wheels until the booster's MC pressure has met them,
        # the cascade re-learns its travel offset), up to the first watchdog trip after it:
        # under CPU starvation the restarted process answers late now and then, the drive
        # trips again and the backup takes over once more (docs/reliability.md, known limits).
        retrip = next(
            (t - t_begin for t, d, _ in states if t - t_begin > t_ok and d != 0), t_ok + 0.5
        )

        def target_before(t: float) -> float:
            return [q for s, q in targets if s <= t - 0.05][-1]

        handback = [
            (hi - target_before(t), target_before(t) - lo)
            for t, hi, lo in truth
            if t_restart < t - t_begin < min(retrip, t_ok + 0.5)
        ]
        assert handback, "no sample of the hand-back"
        over = max(o for o, _ in handback)
        limit = HANDBACK_REAL_TIME_SHARE * p_before + HANDBACK_REAL_TIME_ALLOWANCE
        assert over <= limit, f"hand-back overshoot {over / BAR} bar, limit {limit / BAR} bar"
        # Braking is not lost after the restart (on average: the starved loop chatters).
        late = [
            (lo, target_before(t)) for t, _, lo in truth if t_restart < t - t_begin < t_ok + 2.0
        ]
        mean_p = sum(p for p, _ in late) / max(len(late), 1)
        mean_q = sum(q for _, q in late) / max(len(late), 1)
        assert len(late) > 1000 and mean_p >= 0.5 * mean_q - 1 * BAR, (mean_p, mean_q)
        worst_after = max(
            hi - target_before(t) for t, hi, _ in truth if t_restart < t - t_begin < t_ok + 2.0
        )
        print(
            f"last answer at {t_last:.3f} s: watchdog +{(t_wd - t_last) * 1e3:.0f} ms, backup "
            f"+{(t_bk - t_last) * 1e3:.0f} ms, held {min(held) / BAR:.1f}-{max(held) / BAR:.1f} "
            f"bar (target {p_before / BAR:.1f}), off the target by <= 30 % + "
            f"{max(worst, 0.0) / BAR:.1f} bar; restart took over {t_ok - t_restart:.2f} s sim "
            f"later, hand-back overshoot {over / BAR:+.1f} bar (until the first trip after it, "
            f"{(retrip - t_ok) * 1e3:.0f} ms), at most {worst_after / BAR:+.1f} bar over the "
            f"target in the 2 s after; drive OK in "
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
