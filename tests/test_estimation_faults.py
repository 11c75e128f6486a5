"""The brake-effectiveness estimate fails safe (``EffectivenessEstimator`` and its gate in
``BrakeRequestManager``, ebooster_control/inverse_model.py): a booster that fails in the
middle of a brake, and the HCU backup that then brakes, leave theta where it was; so does a
controller whose monitor stops trusting the booster. A drive torque still decaying when the
brake comes on is not taken for weak brakes.

The closed loop is the graph's cores with the graph's timing: the plant core, the pressure
controller behind its plausibility monitor (``monitor.supervised_step``, answering each 1 kHz
sample, a MODE_FAULT answer not feeding the drive's watchdog, as tests/fault_loop.py wires
them), and the inverse model at 100 Hz on the vehicle samples and on every booster sample's
verdict (``set_booster``), as its node gets them from /vehicle/state and /ebooster/state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import pytest

from conftest import CONFIG, make_scenario
from ebooster_common import paramspec
from ebooster_control.cascade import DRIVE_OK, MODE_FAULT, PressureController
from ebooster_control.inverse_model import (
    SOURCE_EXTERNAL,
    BrakeRequestManager,
    brake_deceleration,
    road_load,
)
from ebooster_control.monitor import OK, MonitorConfig, PlausibilityMonitor, supervised_step
from ebooster_plant.plant import Plant
from ebooster_tools.offline import controller_input
from test_brake_estimation import DT, SyntheticCar

T_FAULT = 2.0  # [s] the booster fails this far into the brake (theta has converged)


def request(t: float) -> float:
    """The deceleration request [m/s^2]: 2 from 0.1 s, 8 from 2.2 s (after the failure: the
    backup's pump builds it far more slowly than the booster would)."""
    return 0.0 if t < 0.1 else 2.0 if t < T_FAULT + 0.2 else 8.0


#: Largest change of theta from the failure to the end of the run [-]. Measured 0.0000
#: (booster_failed, with and without the backup) and 0.0002 (angle_sensor: the samples until
#: the monitor finds the frozen angle, 4 ms, and the watchdog, 10 ms); the gate before
#: set_booster: -0.0085, -0.017 and -0.0060 within these 2 s (the RLS memory is 30 s of
#: braking: a longer failure moves theta further, towards its 0.4 bound without a backup).
THETA_HOLD = 0.002


@dataclass
class Run:
    t: list[float] = field(default_factory=list)
    theta: list[float] = field(default_factory=list)
    level: list[int] = field(default_factory=list)  # the monitor's
    backup: list[bool] = field(default_factory=list)

    def theta_at(self, t: float) -> float:
        return self.theta[min(range(len(self.t)), key=lambda k: abs(self.t[k] - t))]


def braking_run(
    plant_params: Any,
    ctrl_params: Any,
    inv_params: Any,
    faults: list[dict[str, Any]],
    end: float,
    backup_from: float = math.inf,
) -> Run:
    """A brake from 25 m/s (``request``) with the scenario's ``faults``, ``end`` seconds; the
    HCU's backup path gets the pressure target until ``backup_from`` [s] (then nothing: a
    backup that does not brake either, the target's link to the ESC lost)."""
    mon_params = paramspec.load(
        MonitorConfig, CONFIG / "pressure_controller.yaml", "pressure_controller"
    ).monitor
    plant = Plant(plant_params, make_scenario(ego={"speed": 25.0}, faults=faults))
    ctrl = PressureController(ctrl_params)
    mon = PlausibilityMonitor(mon_params, ctrl_params.nominal)
    inv = BrakeRequestManager(inv_params)
    period = plant_params.sim.state_period
    inv_every = round(DT / period)
    run = Run()
    out = plant.tick()
    pending = (0.0, 0)
    p_t, mode = 0.0, 0
    for k in range(round(end / period)):
        t = out.t
        if pending[1] != MODE_FAULT:
            plant.command_current(pending[0])
        v = out.vehicle
        if v is not None:
            inv.set_vehicle(v.speed, v.grade, v.acceleration, DT, v.wheel_speed, v.drive_torque)
        b = out.booster
        inv.set_booster(b.drive_state == DRIVE_OK and not b.backup_active and mon.level == OK)
        if k % inv_every == 0:
            if t >= 0.1:
                inv.submit(t, t, request(t), SOURCE_EXTERNAL, "scenario", 50.0)
            target = inv.step(t, DT)
            p_t, mode = target.pressure, target.mode
            plant.request_pressure(p_t if mode and t < backup_from else 0.0)
            run.t.append(t)
            run.theta.append(target.effectiveness)
            run.level.append(mon.level)
            run.backup.append(b.backup_active)
        o, _ = supervised_step(ctrl, mon, period, controller_input(p_t, mode, b), b.current_q, t)
        pending = (o.current_ref, o.mode)
        out = plant.tick()
    return run


@pytest.mark.parametrize(
    ("fault", "backup"),
    [("booster_failed", True), ("booster_failed", False), ("angle_sensor", True)],
)
def test_a_booster_failing_mid_brake_leaves_theta_where_it_was(
    plant_params: Any, ctrl_params: Any, inv_params: Any, fault: str, backup: bool
) -> None:
    """``booster_failed``: the drive reports DRIVE_FAULT and the HCU backup brakes the target
    (slower: its pump), or nothing brakes (``backup`` False); ``angle_sensor``: the monitor
    finds the frozen rotor angle and releases the drive (BOOSTER_OFF, the watchdog, the
    backup). Theta stays within THETA_HOLD of its value at the failure."""
    end = 4.0
    healthy = braking_run(plant_params, ctrl_params, inv_params, [], end)
    run = braking_run(
        plant_params,
        ctrl_params,
        inv_params,
        [{"t": T_FAULT, "fault": fault}],
        end,
        math.inf if backup else T_FAULT,
    )
    assert any(run.backup) == backup and not any(healthy.backup)
    if fault == "angle_sensor":
        assert run.level[-1] != OK  # the monitor released the drive
    before = run.theta_at(T_FAULT)
    # Learned by then: the healthy run has the same estimate at the failure and moves it by
    # +0.009 over the rest of its brake (the 8 m/s^2 part; the plant's theta is 0.994,
    # tests/test_brake_estimation.py).
    assert before == pytest.approx(healthy.theta_at(T_FAULT), abs=1e-9)
    assert abs(healthy.theta_at(end) - before) < 0.02
    after = [th for t, th in zip(run.t, run.theta) if t >= T_FAULT]
    assert max(abs(th - before) for th in after) <= THETA_HOLD, (before, min(after))


def test_a_decaying_drive_torque_is_not_learned(inv_params: Any) -> None:
    """The ACC hands over from the drive to the brake: the powertrain's torque decays with
    its lag (0.25 s, config/plant.yaml) while the brake builds. The synthetic car (exact model
    structure) reports it; the estimate learns only once its push is below
    ``max_drive_deceleration`` (and adds the rest back), and ends where the torque-free car's
    does."""
    est = inv_params.estimation
    v = inv_params.vehicle
    m_eff = v.mass * v.rotating_mass_factor
    tau, torque0 = 0.25, 600.0  # [s], [N m] at the wheels: 1.1 m/s^2 of push at first

    class DrivenCar(SyntheticCar):
        """The synthetic car with the decaying drive torque pushing against its brakes."""

        def run_driven(self, decel: float, duration: float) -> int:
            """Brake; returns how many samples were learned while the torque pushed."""
            m = self.m
            lag = m.p.feedback.reference_lag
            pushing, push = 0, 0.0
            for _ in range(round(duration / DT)):
                m.submit(self.t, None, decel, SOURCE_EXTERNAL, "scenario", None)
                n = m.estimator.samples
                out = m.step(self.t, DT)
                if push > est.max_drive_deceleration:
                    pushing += m.estimator.samples - n
                self.p_wheel += DT / lag * (out.pressure - self.p_wheel)
                torque = torque0 * math.exp(-self.t / tau)
                push = torque / (v.wheel_radius * m_eff)  # [m/s^2]
                d = self.theta * brake_deceleration(v, self.p_wheel) - push
                d += road_load(v, self.speed, 0.0) / m_eff
                m.set_vehicle(self.speed, 0.0, -d, DT, (), torque)
                self.t += DT
            return pushing

    theta = 0.7
    plain = BrakeRequestManager(inv_params)
    SyntheticCar(plain, theta).run(2.0, 1.5)
    driven = BrakeRequestManager(inv_params)
    assert DrivenCar(driven, theta).run_driven(2.0, 1.5) == 0  # nothing learned while pushed
    # Measured: 0.7010 with the gate and the push added back (the torque-free car: 0.7004);
    # the gate before: 0.6863 (-2.0 %: 54 samples learned while the torque pushed, the push
    # taken for weak brakes).
    assert driven.effectiveness == pytest.approx(theta, rel=0.005)
    assert driven.effectiveness == pytest.approx(plain.effectiveness, rel=0.005)


def test_the_node_feeds_the_gate_from_the_booster_state_and_the_monitor_level() -> None:
    """The inverse model node in-process: a /ebooster/state sample with DRIVE_FAULT or the
    backup flag, or a /ebooster/motor_cmd whose monitor level is not MONITOR_OK, reach the
    core's gate (``set_booster``) at the next 100 Hz tick, and a healthy sample after them
    does not undo a distrusting monitor."""
    from ebooster_msgs.msg import BoosterState, MotorCommand

    from ebooster_control.inverse_model_node import QOS_BOOSTER, InverseModelNode
    from test_bad_input import in_process, spin_until

    with in_process(InverseModelNode, "inverse_model") as (node, helper, ex):
        core = node.core
        state = helper.create_publisher(BoosterState, "/ebooster/state", QOS_BOOSTER)
        motor = helper.create_publisher(MotorCommand, "/ebooster/motor_cmd", 10)
        pubs = (state, motor)
        assert spin_until(ex, lambda: all(p.get_subscription_count() > 0 for p in pubs), 5.0)

        def verdict(*msgs: BoosterState | MotorCommand) -> bool:
            """The core's verdict once the node's tick has taken ``msgs``."""
            core._booster_own = None  # noqa: SLF001 - set again by the node's next tick
            for m in msgs:
                (state if isinstance(m, BoosterState) else motor).publish(m)
            assert spin_until(ex, lambda: core._booster_own is not None, 2.0)  # noqa: SLF001
            return bool(core._booster_own)  # noqa: SLF001

        ok = BoosterState(drive_state=BoosterState.DRIVE_OK)
        assert verdict(ok)
        assert not verdict(BoosterState(drive_state=BoosterState.DRIVE_FAULT))
        assert not verdict(BoosterState(drive_state=BoosterState.DRIVE_OK, backup_active=True))
        assert verdict(ok)
        assert verdict(MotorCommand(monitor_level=MotorCommand.MONITOR_OK))
        # the monitor's verdict alone, at the next tick (no booster sample needed)
        assert not verdict(MotorCommand(monitor_level=MotorCommand.MONITOR_PRESSURE_OFF))
        assert not verdict(ok)  # a healthy drive does not make the sensors trusted again
        assert not verdict(MotorCommand(monitor_level=MotorCommand.MONITOR_BOOSTER_OFF), ok)
        # a restarted controller trusts its sensors again
        assert verdict(MotorCommand(monitor_level=MotorCommand.MONITOR_OK))
        assert verdict(ok)


def test_the_monitor_levels_on_the_wire_are_the_monitors() -> None:
    """MotorCommand.MONITOR_* carry monitor.py's levels, in the same order as its names."""
    from ebooster_msgs.msg import MotorCommand

    from ebooster_control import monitor

    assert (MotorCommand.MONITOR_OK, MotorCommand.MONITOR_PRESSURE_OFF) == (
        monitor.OK,
        monitor.PRESSURE_OFF,
    )
    assert MotorCommand.MONITOR_BOOSTER_OFF == monitor.BOOSTER_OFF == len(monitor.LEVEL_NAMES) - 1
