"""Closed loop of the plant core, the plausibility monitor and the pressure controller core,
wired as the graph wires them (used by tests/test_faults.py and benchmarks/fault_matrix.py).

Timing as in the graph: the controller answers each booster sample, the plant applies the
answer on its next tick; a MODE_FAULT answer does not refresh the drive's watchdog (as in
plant_node), and the HCU's backup path always gets the pressure target. A silent controller
(``controller_alive`` False) does not step; a starved one that answers too late for the drive
(``commands_lost`` True: the drive's rx-lag check discards the answer) steps on every sample
and sees the drive trip, but none of its answers reach the plant.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from ebooster_common.scenario import Scenario
from ebooster_control.cascade import (
    MODE_FAULT,
    ControllerParams,
    PressureController,
)
from ebooster_control.inverse_model import (
    SOURCE_EXTERNAL,
    BrakeRequestManager,
    InverseModelParams,
)
from ebooster_control.monitor import (
    MonitorParams,
    MonitorResult,
    PlausibilityMonitor,
    supervised_step,
)
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import Plant
from ebooster_tools.offline import controller_input


@dataclass
class FaultTrace:
    t: list[float] = field(default_factory=list)
    target: list[float] = field(default_factory=list)
    p_mc: list[float] = field(default_factory=list)  # truth [Pa]
    p_wheel: list[list[float]] = field(default_factory=list)  # truth [Pa]
    level: list[int] = field(default_factory=list)
    mode: list[int] = field(default_factory=list)
    backup: list[bool] = field(default_factory=list)
    handback: list[bool] = field(default_factory=list)  # HCU hand-back: USVs hold the wheels
    travel_offset: list[float] = field(default_factory=list)  # the monitor's surplus [m]
    drive_state: list[int] = field(default_factory=list)
    current_ref: list[float] = field(default_factory=list)
    current_q: list[float] = field(default_factory=list)  # the drive's q-axis current, truth [A]
    reasons: list[str] = field(default_factory=list)
    p_read: list[float] = field(default_factory=list)  # the MC pressure sensor's reading [Pa]
    p_est: list[float] = field(default_factory=list)  # the pressure the cascade got [Pa]
    rod: list[float] = field(default_factory=list)  # rod-travel sensor [m]
    speed: list[float] = field(default_factory=list)  # motor speed sensor [rad/s]
    i_meas: list[float] = field(default_factory=list)  # the drive's measured i_q [A]
    codes: list[int] = field(default_factory=list)  # the monitor's latched fault code
    decel: list[float] = field(default_factory=list)  # the car's deceleration, truth [m/s^2]
    decel_request: list[float] = field(default_factory=list)  # [m/s^2] (with ``decel``)
    detected_at: float | None = None

    def first(self, pred: object, after: float = 0.0) -> float | None:
        for t, v in zip(self.t, pred):  # type: ignore[call-overload]
            if t >= after and v:
                return t
        return None


def run_loop(
    plant_params: PlantParams,
    ctrl_params: ControllerParams,
    mon_params: MonitorParams,
    sc: Scenario,
    target: object,
    duration: float,
    controller_alive: object = None,
    commands_lost: object = None,
    answer_latency: object = None,
    controller_stalled: object = None,
    target_seen: object = None,
    decel: tuple[InverseModelParams, object] | None = None,
) -> FaultTrace:
    """``target(t)`` gives the pressure target [Pa]; ``controller_alive(t)`` False = silent;
    ``commands_lost(t)`` True = the answer the plant would apply at ``t`` is discarded;
    ``answer_latency(t)`` [s]: the answer to the sample of ``t`` reaches the plant that much
    later (rounded up to the plant's ticks; answers arrive in order, so one that overtakes a
    slower one waits for it, as a starved process answers its queue in a burst) and is
    applied there if it passes the drive's rx-lag check (it answers a sample at most the
    watchdog time old), as plant_node does; ``controller_stalled(t)`` True = the process is
    not scheduled: it takes no sample (the node's state subscription keeps only the newest)
    and, when it runs again, steps on the newest with dt = the time since its last step (the
    node's rule: 1 ms for a gap over 50 ms); ``target_seen(t)``: the pressure target the
    controller has [Pa] (default ``target``; a restarted node has none, 0, until its
    subscription has matched the publisher); ``decel`` (the inverse model's parameters and
    ``request(t)`` [m/s^2]): the pressure target is the inverse model's instead, stepped at
    100 Hz as its node is (the request submitted as an external stack's, the vehicle samples
    and the booster's verdict fed in: its effectiveness estimate and deceleration feedback
    close the loop on the car's deceleration)."""
    plant = Plant(plant_params, sc)
    ctrl = PressureController(ctrl_params)
    mon = PlausibilityMonitor(mon_params, ctrl_params.nominal)
    period = plant_params.sim.state_period
    out = plant.tick()
    pending: tuple[float, int] | None = None
    # Answers on their way: (the tick they arrive at, the tick of the sample, I*, mode, the
    # pressure target they serve, as the node states it).
    inflight: deque[tuple[int, int, float, int, float]] = deque()
    max_age = round(plant_params.motor.watchdog_time / period)
    tr = FaultTrace()
    r: MonitorResult | None = None
    last_step = out.t - period
    inv = BrakeRequestManager(decel[0]) if decel is not None else None
    p_inv = 0.0
    for k in range(round(duration / period)):
        t = out.t
        if inv is not None and decel is not None and k % 10 == 0:
            d_req = float(decel[1](t))  # type: ignore[operator]
            inv.submit(t, t, d_req, SOURCE_EXTERNAL, "external", None)
            b = out.booster
            inv.set_booster(
                b.drive_state == 0 and not b.backup_active and (r is None or r.level == 0)
            )
            p_inv = inv.step(t, 0.01).pressure
        lost = commands_lost is not None and bool(commands_lost(t))  # type: ignore[operator]
        while inflight and inflight[0][0] <= k:
            _, k_sample, i_ref, mode, p_ref = inflight.popleft()
            if mode != MODE_FAULT and not lost and k - k_sample <= max_age:
                plant.command_current(i_ref, p_ref)
        p_t = p_inv if inv is not None else float(target(t))  # type: ignore[operator]
        plant.request_pressure(p_t)
        alive = controller_alive is None or bool(controller_alive(t))  # type: ignore[operator]
        stalled = controller_stalled is not None and bool(controller_stalled(t))  # type: ignore[operator]
        b = out.booster
        if alive and pending is None and tr.t:
            # The controller comes back: a restarted process starts from a fresh state.
            ctrl = PressureController(ctrl_params)
            mon = PlausibilityMonitor(mon_params, ctrl_params.nominal)
            last_step = t - period
        if alive and not stalled:
            p_c = p_t if target_seen is None else float(target_seen(t))  # type: ignore[operator]
            u = controller_input(p_c, 1 if p_c > 0.0 else 0, b)
            dt = t - last_step if t - last_step <= 0.05 + 1e-9 else period
            last_step = t
            o, r = supervised_step(ctrl, mon, dt, u, b.current_q, t)
            pending = (o.current_ref, o.mode)
            late = 0.0 if answer_latency is None else float(answer_latency(t))  # type: ignore[operator]
            arrive = k + 1 + math.ceil(late / period - 1e-9)
            if inflight:
                arrive = max(arrive, inflight[-1][0])
            inflight.append((arrive, k, o.current_ref, o.mode, p_c if u.target_mode else 0.0))
            if r.detected_now and tr.detected_at is None:
                tr.detected_at = t
                tr.reasons.append(r.reason)
        elif not alive:
            pending = None
        out = plant.tick()
        tru = out.truth
        v = out.vehicle
        if inv is not None and v is not None:
            inv.set_vehicle(v.speed, v.grade, v.acceleration, 0.01, v.wheel_speed, v.drive_torque)
            tr.decel.append(-tru.vehicle_acceleration)
            tr.decel_request.append(float(decel[1](t)))  # type: ignore[index,operator]
        tr.t.append(t)
        tr.target.append(p_t)
        tr.p_mc.append(tru.mc_pressure)
        tr.p_wheel.append(list(tru.wheel_pressure))
        tr.level.append(r.level if r is not None else 0)
        tr.mode.append(pending[1] if pending is not None else -1)
        tr.backup.append(out.booster.backup_active)
        tr.handback.append(plant.hcu.handback)
        tr.travel_offset.append(r.travel_offset if r is not None else 0.0)
        tr.drive_state.append(out.booster.drive_state)
        tr.current_ref.append(pending[0] if pending is not None else 0.0)
        tr.current_q.append(tru.current_q)
        tr.p_read.append(b.mc_pressure)
        tr.p_est.append(r.pressure_estimate if r is not None else b.mc_pressure)
        tr.rod.append(b.rod_travel)
        tr.speed.append(b.motor_speed)
        tr.i_meas.append(b.current_q)
        tr.codes.append(getattr(r, "code", 0) if r is not None else 0)
    return tr
