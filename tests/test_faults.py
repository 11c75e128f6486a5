"""Fault matrix (issue #7): each injectable plant fault is detected by the plausibility monitor
within its documented time, the documented degraded mode follows, and the pressure stays in
its bound. Plus the loss of commands (inverse model: hold, then ramp out) and the loss of the
pressure controller itself (drive watchdog -> HCU backup -> restart recovers, real processes).
The table with the measured times is in docs/reliability.md (benchmarks/fault_matrix.py).
"""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import fault_matrix
import pytest
from bench_control import Spread, StepTest, spread_plant

from conftest import CONFIG, make_scenario
from ebooster_common import paramspec
from ebooster_control.cascade import MODE_FAULT
from ebooster_control.inverse_model import (
    MODE_ACTIVE,
    MODE_FALLBACK,
    MODE_HOLD,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
)
from ebooster_control.monitor import (
    BOOSTER_OFF,
    FAULT_COMPONENTS,
    OK,
    PRESSURE_OFF,
    Fault,
    MonitorConfig,
)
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


# fault: (level, largest detection time [s] after the fault, after which event [s], the
# component's code)
MATRIX = {
    # Booster off: the HCU pump builds the target in place of the booster.
    "booster_failed": (BOOSTER_OFF, 0.003, T_FAULT, Fault.DRIVE),
    # The drive may run any answer to the samples of the last current_window (13 ms, the
    # rx-lag limit): the deficit is judged against the smallest of them, ~20 ms.
    "phase_loss": (BOOSTER_OFF, 0.025, T_FAULT, Fault.DRIVE_TORQUE),
    # A frozen reading can only be seen once the rod moves: while holding it creeps (friction,
    # the controller's trim) and moves at the latest with the next change of the request.
    "angle_sensor": (BOOSTER_OFF, 0.020, 1.3, Fault.ANGLE_SENSOR),
    "pressure_sensor_stuck": (PRESSURE_OFF, 0.020, 1.3, Fault.PRESSURE_SENSOR_STUCK),
    # Pressure sensor not trusted: position control on the learned PV curve.
    "pressure_sensor_dropout": (PRESSURE_OFF, 0.020, T_FAULT, Fault.PRESSURE_SENSOR_DROPOUT),
    # A drift is found when it has moved the reading monitor.pv_level_band (0.12 mm of travel)
    # off the level the rod rests at, or off the learned curve by pv_band plus its
    # uncertainty. Injected at 20 bar/s while holding 50 bar it crosses 2 bar after 0.1 s; the
    # goal is found <= 0.1 s after that (measured 0.103 s from the injection; the stiff and
    # soft corners 0.117 / 0.103 s). During a step: 0.22 s (benchmarks/fault_matrix.py).
    "pressure_sensor_drift": (PRESSURE_OFF, 0.200, T_FAULT, Fault.PRESSURE_SENSOR_DRIFT),
    # A valve stuck closed while holding changes nothing until the next apply (1.3 s); it is
    # named by its residual coming with the rod's motion; the sensor stays trusted (OK).
    "inlet_valve_stuck": (OK, 0.150, 1.3, Fault.INLET_VALVE_STUCK),
}


@pytest.mark.parametrize("fault", sorted(MATRIX))
def test_fault_is_detected_in_time_and_the_pressure_stays_bounded(
    fault: str, plant_params: Any, ctrl_params: Any, mon_params: Any
) -> None:
    level, max_detect, event, code = MATRIX[fault]
    tr = run_fault(fault, plant_params, ctrl_params, mon_params)
    assert tr.detected_at is not None, f"{fault} not detected"
    assert 0.0 < tr.detected_at - T_FAULT and tr.detected_at - event <= max_detect, tr.reasons
    assert tr.level[-1] == level  # latched
    # Named as the component it is, in the code and the text.
    assert tr.codes[-1] == code and tr.reasons[0].startswith(FAULT_COMPONENTS[code]), tr.reasons
    # Before the fault nothing tripped; the degraded mode holds to the end.
    assert all(c == Fault.NONE for t, c in zip(tr.t, tr.codes) if t < T_FAULT)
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
    elif level == OK:
        # A shut inlet valve: pressure control on the (right) sensor goes on, the other
        # wheels get the target (the inverse model's deceleration feedback makes up for the
        # lost wheel: test_a_stuck_inlet_valve_is_made_up_by_the_deceleration_feedback).
        assert not any(tr.backup)
        assert all(abs(p - 100 * BAR) <= 2 * BAR for p in wheels(tr, 1.95, skip))
        assert all(abs(p - 30 * BAR) <= 2 * BAR for p in wheels(tr, 2.35, skip))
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
    assert tr.detected_at is None and max(tr.level) == OK and not any(tr.codes)
    assert all(abs(p - 100 * BAR) <= 5 * BAR for p in wheels(tr, 1.65))
    assert all(abs(p - 30 * BAR) <= 3 * BAR for p in wheels(tr, 2.35))


def test_no_false_detection_under_abs_on_a_low_mu_road(
    plant_params: Any, ctrl_params: Any, mon_params: Any
) -> None:
    """ABS works the valves (the MC sees a stiffer circuit); the monitor must not trip."""
    sc = make_scenario(ego={"speed": 20.0}, road={"mu": 0.3, "grade": 0.0})
    tr = run_loop(plant_params, ctrl_params, mon_params, sc, lambda t: 80 * BAR, 2.0)
    assert max(tr.level) == OK and not any(tr.codes), tr.reasons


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
    assert max(tr.level) == OK and not any(tr.codes), tr.reasons
    assert not any(tr.backup)
    end = wheels(tr, st.duration - 0.01)
    assert all(abs(p - p_to * BAR) <= 2 * BAR for p in end)


@pytest.mark.parametrize("fault", ["pressure_sensor_drift", "pressure_sensor_stuck"])
def test_a_real_fault_on_the_stiff_circuit_is_still_detected(
    plant_params: Any, ctrl_params: Any, mon_params: Any, fault: str
) -> None:
    """The same corner in its first brake with a real fault: found within the matrix's time
    (measured: drift 117 ms; stuck 6 ms after the rod moves)."""
    level, max_detect, event, _ = MATRIX[fault]
    tr = run_fault(fault, spread_plant(plant_params, STIFF), ctrl_params, mon_params)
    assert tr.detected_at is not None and 0.0 < tr.detected_at - T_FAULT, tr.reasons
    assert tr.detected_at - event <= max_detect, tr.reasons
    assert tr.level[-1] == level
    assert all(c == Fault.NONE for t, c in zip(tr.t, tr.codes) if t < T_FAULT)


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
    qualify = plant_params.abs.qualify_time
    t_ok = tr.first([d == 0 for d in tr.drive_state], after=1.6)
    assert t_ok is not None and qualify <= t_ok - 1.6 <= qualify + 0.003
    assert not any(tr.backup[at(tr, t_ok + 0.002) :])
    assert max(tr.level[: at(tr, 1.6)]) == OK  # a silent controller is not a booster fault
    check_handback(tr, 1.6, 2.0, qualify)
    # The release to 30 bar after the take-over: the surplus goes out through the ports.
    assert max(tr.level) == OK and not any(tr.codes), tr.reasons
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
#: Longest hand-back: the USVs open once the booster's MC pressure has met the wheels'
#: (measured 52-65 ms after a restart, the rod passing the compensation ports at the port
#: speed; 16-45 ms after a starved gap).
HANDBACK_TIME = 0.15


def check_handback(tr: FaultTrace, t_restart: float, t_end: float, qualify: float) -> None:
    """From ``t_restart`` (the controller answers again) to ``t_end`` (the target is steady):
    the backup holds the brake, the drive's output off, for the qualification time
    ``qualify``, then the HCU holds the wheels, hands back within HANDBACK_TIME, and the
    wheels stay within HANDBACK_OVERSHOOT above and 10 bar below the target."""
    k0, k1 = at(tr, t_restart), at(tr, t_end)
    t_hb = tr.first(tr.handback, after=t_restart)
    assert t_hb is not None and qualify <= t_hb - t_restart <= qualify + 0.003
    assert all(tr.backup[k] for k in range(k0, at(tr, t_restart + qualify)))
    # The output stays off while the backup holds (the rod may only fall back): no current.
    assert all(abs(i) < 0.5 for i in tr.current_q[k0 + 2 : at(tr, t_restart + qualify)])
    t_open = tr.first([not h for h in tr.handback], after=t_hb)
    assert t_open is not None and t_open - t_hb <= HANDBACK_TIME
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
        silent_to + 0.7,
        controller_alive=lambda t: not silent_from <= t < silent_to,
    )
    assert any(tr.backup)
    check_handback(tr, silent_to, silent_to + 0.7, plant_params.abs.qualify_time)
    assert max(tr.level) == OK and not any(tr.codes), tr.reasons


#: The band the wheel pressure stays in around the target from a controller's death to 3 s
#: after its restart (issue 17), however the restarted process is starved.
RESTART_BAND = 5 * BAR


def _retrip_windows(seed: int) -> list[tuple[float, float]]:
    """Runs of late answers after a restart at 1.6 s: 12-30 ms each, 10-60 ms apart, to 2.2 s."""
    rng = random.Random(seed)
    windows, t = [], 1.6 + rng.uniform(0.03, 0.08)
    while t < 2.2:
        gap = rng.uniform(0.012, 0.03)
        windows.append((t, t + gap))
        t += gap + rng.uniform(0.01, 0.06)
    return windows


def check_restart_band(tr: FaultTrace, t_kill: float, t_end: float) -> tuple[float, float]:
    """The wheels within RESTART_BAND of the target from ``t_kill`` to ``t_end``, no monitor
    trip; returns the largest excursion (over, under) [Pa]."""
    k0, k1 = at(tr, t_kill), at(tr, t_end)
    over = max(max(tr.p_wheel[k]) - tr.target[k] for k in range(k0, k1))
    under = max(tr.target[k] - min(tr.p_wheel[k]) for k in range(k0, k1))
    assert over <= RESTART_BAND, f"{over / BAR:+.2f} bar over the target"
    assert under <= RESTART_BAND, f"{under / BAR:.2f} bar under the target"
    assert max(tr.level) == OK and not any(tr.codes), tr.reasons
    return over, under


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("pressure", [12.0, 21.5])
def test_a_starved_restart_gets_the_brake_back_only_once_it_answers_on_time(
    plant_params: Any, ctrl_params: Any, mon_params: Any, pressure: float, seed: int
) -> None:
    """Holding a target, the controller dies (1.0 s) and restarts (1.6 s), then loses its
    answers in runs (``_retrip_windows``): the backup keeps the brake, the drive's output
    off, through every run, and hands it back only qualify_time after the last one; the
    wheels stay within RESTART_BAND, the monitor does not trip."""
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
    # The qualification counts from the last answer older than qualify_gap.
    qualify, gap = plant_params.abs.qualify_time, plant_params.abs.qualify_gap
    t_hb = tr.first(tr.handback, after=1.6)
    assert t_hb is not None and qualify - gap <= t_hb - windows[-1][1] <= qualify + 0.004
    assert all(tr.backup[at(tr, 1.02) : at(tr, t_hb)])
    check_restart_band(tr, 1.0, 3.6)
    assert all(abs(p - pressure * BAR) <= 2 * BAR for p in wheels(tr, 3.55))


@pytest.mark.parametrize("blind", [0.1, 0.5])
@pytest.mark.parametrize("pressure", [5.0, 21.5, 64.0, 100.0])
def test_a_restarted_controller_without_a_target_yet_gets_no_brake(
    plant_params: Any, ctrl_params: Any, mon_params: Any, pressure: float, blind: float
) -> None:
    """A restarted node answers before its target subscription has matched (``blind`` s,
    target 0): its commands serve no brake, so the backup keeps it (the drive's output off)
    until they have served the HCU's request for qualify_time; then the take-over is the
    armed one. Handing the brake to it at once (no qualification) made the cascade step from
    rest to the target with the USVs holding wheels the backup filled: +62.7 to +101.9 bar
    over 21.5 / 64 bar and a false "PV curve offset -4.0x mm" trip, the failure of the
    real-process runs (docs/reliability.md)."""
    t_re = 1.6
    target = pressure * BAR
    tr = hold_loop(
        plant_params,
        ctrl_params,
        mon_params,
        pressure,
        t_re + 3.0 + blind,
        controller_alive=lambda t: not 1.0 <= t < t_re,
        target_seen=lambda t: 0.0 if t < 0.1 or t_re <= t < t_re + blind else target,
    )
    qualify = plant_params.abs.qualify_time
    t_hb = tr.first(tr.handback, after=t_re)
    assert t_hb is not None and qualify - 0.002 <= t_hb - (t_re + blind) <= qualify + 0.004
    check_restart_band(tr, 1.0, t_re + 3.0 + blind)


def _stall_windows(seed: int) -> list[tuple[float, float]]:
    """A restarted process not scheduled in runs of 5-40 ms, 5-80 ms apart, 1.6-2.6 s."""
    rng = random.Random(seed)
    windows, t = [], 1.6 + rng.uniform(0.0, 0.05)
    while t < 2.6:
        d = rng.uniform(0.005, 0.04)
        windows.append((t, t + d))
        t += d + rng.uniform(0.005, 0.08)
    return windows


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("pressure", [21.5, 64.0])
def test_a_restarted_controller_that_stalls_keeps_the_wheels_in_the_band(
    plant_params: Any, ctrl_params: Any, mon_params: Any, pressure: float, seed: int
) -> None:
    """The restarted process is not scheduled in runs (``_stall_windows``): it takes no
    sample then and steps on the newest with the whole gap as dt, as the node does; the
    stalls over the watchdog time trip the drive while qualifying or after the hand-back.
    From the death to 3 s after the restart the wheels stay within RESTART_BAND, no monitor
    trip, and the booster has the brake at the end."""
    windows = _stall_windows(seed)
    tr = hold_loop(
        plant_params,
        ctrl_params,
        mon_params,
        pressure,
        4.6,
        controller_alive=lambda t: not 1.0 <= t < 1.6,
        controller_stalled=lambda t: any(a <= t < b for a, b in windows),
    )
    check_restart_band(tr, 1.0, 4.6)
    assert not any(tr.backup[at(tr, 4.5) :])


@pytest.mark.parametrize("stall_at", [0.005, 0.02, 0.04, 0.2])
@pytest.mark.parametrize("pressure", [7.5, 21.5, 64.0])
def test_a_stall_in_the_probation_puts_the_brake_back_with_the_backup(
    plant_params: Any, ctrl_params: Any, mon_params: Any, pressure: float, stall_at: float
) -> None:
    """The restarted controller qualifies, then is not scheduled for 1 ms over probation_gap
    (under the 10 ms watchdog) ``stall_at`` s into the hand-back: a gap over probation_gap
    puts the brake back with the backup at once (the drive would otherwise hold its last
    current, the rod in its approach); the backup holds, the drive qualifies again and the
    hand-back follows; the wheels within RESTART_BAND throughout, no monitor trip."""
    qualify = plant_params.abs.qualify_time
    gap = plant_params.abs.probation_gap
    stall = gap + 0.001
    assert stall < plant_params.motor.watchdog_time  # the watchdog alone would not see it
    t_stall = 1.6 + qualify + stall_at
    tr = hold_loop(
        plant_params,
        ctrl_params,
        mon_params,
        pressure,
        t_stall + qualify + 0.8,
        controller_alive=lambda t: not 1.0 <= t < 1.6,
        controller_stalled=lambda t: t_stall <= t < t_stall + stall,
    )
    t_bk = tr.first(tr.backup, after=t_stall)
    assert t_bk is not None and t_bk - t_stall <= gap + 0.003
    assert tr.first(tr.handback, after=t_bk) is not None
    check_restart_band(tr, 1.0, t_stall + qualify + 0.8)
    assert not any(tr.backup[at(tr, t_stall + qualify + 0.7) :])


def _first_brake_after_backup(lo: float, hi: float) -> Any:
    """The soak's first brake (benchmarks/soak.py, seed 1): the drive has had no command yet
    (the controller's first answer comes 1.8 s in), so the HCU backup fills the wheels for a
    16 bar target from the reservoir; the booster takes over and raises it to 21 bar, releases
    to ``lo`` bar and, after 1.8 s there, applies ``hi`` bar [Pa]."""

    def target(t: float) -> float:
        if t < 0.05:
            return 0.0
        if t < 1.8:
            return 16 * BAR
        if t < 4.3:
            return (16 + 5 * (t - 1.8) / 2.5) * BAR
        if t < 5.1:
            return 21 * BAR
        if t < 5.7:
            return (21 - (21 - lo) * (t - 5.1) / 0.6) * BAR
        if t < 7.5:
            return lo * BAR
        if t < 8.0:
            return (lo + (hi - lo) * (t - 7.5) / 0.5) * BAR
        return hi * BAR

    return target


@pytest.mark.parametrize(("lo", "hi"), [(11.0, 11.0), (5.0, 30.0)])
def test_a_release_behind_the_ports_after_a_backup_is_no_sensor_fault(
    plant_params: Any, ctrl_params: Any, mon_params: Any, lo: float, hi: float
) -> None:
    """After a backup phase the circuit holds the fluid the pump drew from the reservoir: the
    rod stands at 1.5-1.7 mm with 11-21 bar, where the compensation ports are about to open,
    and a release vents part of that fluid back. The PV checks pause there and the surplus
    follows the venting (monitor.port_margin). Checking the PV curve there latched a false
    "pressure sensor (drift): reads low for the travel" in the soak, and the position control
    on the PV estimate then vented the brake to 0 bar against an 11 bar target (a 30 bar one
    after a release to 5 bar)."""
    target = _first_brake_after_backup(lo, hi)
    tr = run_loop(
        plant_params,
        ctrl_params,
        mon_params,
        make_scenario(),
        target,
        9.5,
        controller_alive=lambda t: t >= 1.8,
    )
    assert tr.detected_at is None, tr.reasons
    for t_hold, p in ((7.4, lo), (9.4, hi)):
        assert all(abs(w - p * BAR) <= 1.0 * BAR for w in wheels(tr, t_hold)), (t_hold, p)


# --- real processes: the pressure controller dies and comes back --------------------------------
#: Kill-and-restart runs of benchmarks/restart_series.py in the suite (its 30-run series is
#: in docs/reliability.md): each with a CPU hog, a target of 5-100 bar and a random restart.
RESTART_RUNS = 2


@pytest.mark.graph
def test_controller_death_and_restart_keep_the_wheels_in_the_band(tmp_path: Path) -> None:
    """Real processes in real time on two shared cores, one of them kept busy by a hog: the
    pressure controller is killed while braking (a target of 5-100 bar, the car at rest) and
    started again after a random wait. In every run: the drive's watchdog trips and the HCU
    backup brakes (the plant reports it on /diagnostics), the wheels stay within +-5 bar of the
    target from the kill until 3 s after the restart, the restarted controller's monitor does
    not trip, no node crashes, and the booster has the brake back within the window. (A false
    trip of the first process in the brake before the kill is the starved loop's, not the
    restart's: reported by the benchmark as monitor_level_before_kill.) Every figure is on
    sim time from the plant's stamps. No retry: a run off the band fails."""
    from restart_series import BAND, one_run

    domain = int(os.environ.get("ROS_DOMAIN_ID", "42"))
    if domain == 42:  # the project's default: a graph may run there
        domain = random.randint(60, 100)
    rng = random.Random()
    for k in range(RESTART_RUNS):
        f = one_run(tmp_path / f"run{k}", rng, domain)
        print(f"restart run {k}: {f}")
        assert not f["crashed"], f
        assert f["backup_after_kill_s"] is not None and f["plant_reported_watchdog"], f
        assert f["over_bar"] <= BAND / BAR and f["under_bar"] <= BAND / BAR, f
        assert f["monitor_level"] == 0, f
        # The booster had the brake back within the window (the qualification's timing is
        # the core loop's to assert: this observer sees the restart only after discovery).
        assert f["handback_after_restart_s"] is not None, f


def test_a_stuck_inlet_valve_is_made_up_by_the_deceleration_feedback(
    plant_params: Any, ctrl_params: Any, mon_params: Any, inv_params: Any
) -> None:
    """A moving car (25 m/s), the FL inlet valve stuck closed while holding 2 m/s^2, then
    4 m/s^2 asked: the valve is named (the sensor stays trusted), the three other wheels
    and the inverse model's deceleration feedback make up the lost one: the settled
    deceleration within 10 % of the request (measured ~1 %, benchmarks/fault_matrix.py).
    Taken for a pressure sensor fault (the monitor's text said "pressure sensor not
    trusted"), PV position control put the three wheels ~29 % above the target."""
    sc = make_scenario(ego={"speed": 25.0}, faults=[{"t": 1.0, "fault": "inlet_valve_stuck"}])
    req = fault_matrix.decel_request
    tr = run_loop(plant_params, ctrl_params, mon_params, sc, None, 4.0, decel=(inv_params, req))
    assert tr.codes[-1] == Fault.INLET_VALVE_STUCK and tr.level[-1] == OK, tr.reasons
    assert tr.reasons[0].startswith("inlet valve"), tr.reasons
    late = [(d, r) for t, d, r in zip(tr.t[::10], tr.decel, tr.decel_request) if t >= 3.0]
    assert late and all(abs(d - r) <= 0.1 * r for d, r in late), late[:3]


@pytest.mark.parametrize(
    ("first", "second", "t2"),
    fault_matrix.DOUBLE,
    ids=[f"{a}+{b}" for a, b, _ in fault_matrix.DOUBLE],
)
def test_double_faults_are_each_named_and_end_in_the_stated_reaction(
    plant_params: Any, ctrl_params: Any, mon_params: Any, first: str, second: str, t2: float
) -> None:
    """A sensor fault after a stuck valve: the PV estimate is wrong too (the curve is the
    four-wheel one), so the drive is released to the HCU backup (BOOSTER_OFF), which builds
    the request on the three working wheels. A drive fault with the HCU pump dead too: the
    drive is released (named), the backup cannot build: the USVs hold what the wheels had
    (50 bar of the 100 asked) and the booster cannot see the pump (the ESC's own monitoring
    must: docs/reliability.md)."""
    faults = [{"t": 1.0, "fault": first}, {"t": t2, "fault": second}]
    tr = run_loop(plant_params, ctrl_params, mon_params, make_scenario(faults=faults),
                  fault_matrix.target, 2.4)  # fmt: skip
    assert tr.level[-1] == BOOSTER_OFF and any(tr.backup), tr.reasons
    codes = [c for i, c in enumerate(tr.codes) if c and (i == 0 or c != tr.codes[i - 1])]
    end = wheels(tr, 2.35, (0,))
    if first == "inlet_valve_stuck":
        assert codes == [Fault.INLET_VALVE_STUCK, Fault[fault_matrix.EXPECTED[second]]], codes
        assert all(90 * BAR <= p <= 105 * BAR for p in end), end  # no over-braking
    else:
        assert codes == [Fault[fault_matrix.EXPECTED[first]]], codes
        assert all(40 * BAR <= p <= 55 * BAR for p in end), end  # held, not built


@pytest.mark.parametrize("cond", sorted(fault_matrix.CONDITIONS))
@pytest.mark.parametrize("fault", ["pressure_sensor_dropout", "pressure_sensor_stuck"])
def test_a_pressure_sensor_fault_is_handled_on_the_pv_estimate(
    plant_params: Any, ctrl_params: Any, mon_params: Any, fault: str, cond: str
) -> None:
    """Dropout or stuck reading while holding 50 bar or in the 50 -> 100 bar step: position
    control on the adapted PV curve as it was at the detection keeps the settled wheels within
    2.5 bar of the 100 bar target (measured 2.25-2.32 bar; on the checks' reference curve,
    learned before the brake, 3.6 bar). The issue's goal is 2 bar: see the test below."""
    assert _sensor_fault_error(plant_params, ctrl_params, mon_params, fault, cond) <= 2.5


@pytest.mark.xfail(
    strict=True,
    reason="goal not met: 2.25-2.32 bar. The fused pressure estimate moves where the rod rests "
    "at 50 bar by ~40 um, and the PV adaptation reads part of that offset as slope (0.893 "
    "against 0.919); stretched to 100 bar the curve is ~2.2 bar off (0.9 bar without the "
    "estimate)",
)
@pytest.mark.parametrize("cond", sorted(fault_matrix.CONDITIONS))
@pytest.mark.parametrize("fault", ["pressure_sensor_dropout", "pressure_sensor_stuck"])
def test_a_pressure_sensor_fault_is_handled_within_2_bar_on_the_pv_estimate(
    plant_params: Any, ctrl_params: Any, mon_params: Any, fault: str, cond: str
) -> None:
    """The goal of the case above: within 2 bar."""
    assert _sensor_fault_error(plant_params, ctrl_params, mon_params, fault, cond) <= 2.0


def _sensor_fault_error(
    plant_params: Any, ctrl_params: Any, mon_params: Any, fault: str, cond: str
) -> float:
    """[bar] the settled error after ``fault`` injected at ``cond``; asserts the fallback."""
    t_f = fault_matrix.CONDITIONS[cond]
    sc = make_scenario(faults=[{"t": t_f, "fault": fault}])
    tr = run_loop(plant_params, ctrl_params, mon_params, sc, fault_matrix.target, 2.4)
    assert tr.level[-1] == PRESSURE_OFF, tr.reasons
    return float(fault_matrix.error_after(tr, 2.1))
