"""The whole plant in one fixed-step integrator: drive + PMSM, booster, hydraulics/HCU,
vehicle and world. ``tick()`` advances one sensor period and returns what the sensors saw and
the truth; inputs are the motor drive's current reference, the powertrain's torque request and
the ESC's brake request (its backup path).

Order within a step (dt = ``sim.step``, 10 kHz): motor drive and windings (with the rod speed of
the last step), rod mechanics (with the MC pressure of the last step), hydraulic network (with
the new rod speed, implicit). Every ``sim.vehicle_step`` (a whole number of steps, 1 kHz by
default) the vehicle and the other cars advance with the newest wheel pressures; the ESC logic
runs every ``abs.period``. It is one fixed-step scheme with an integer rate divider. Sim time
``t`` counts from 0 at the start; the node adds its epoch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, TypeVar

import numpy as np

from ebooster_common.scenario import Scenario
from ebooster_plant import kernels as kn
from ebooster_plant.booster import Booster
from ebooster_plant.hcu import Hcu
from ebooster_plant.hydraulics import Hydraulics
from ebooster_plant.motor import MotorDrive
from ebooster_plant.params import PlantParams
from ebooster_plant.sensors import Delay, NoiseSource, quantise
from ebooster_plant.vehicle import Vehicle
from ebooster_plant.world import OtherVehicle, Profile, RadarSample, World

DRIVE_OK, DRIVE_WATCHDOG, DRIVE_FAULT = 0, 1, 2
_R = TypeVar("_R")


def _record(cls: type[_R], **values: Any) -> _R:
    """``cls(**values)`` for the frozen per-tick records, without the frozen ``__init__``'s
    per-field ``object.__setattr__`` (a third of a tick's Python time for ``Truth``). Every field
    must be given, in field order (checked once per class)."""
    if cls not in _CHECKED:
        names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
        if list(values) != names:
            raise TypeError(f"{cls.__name__}: fields {names}, got {list(values)}")
        _CHECKED.add(cls)
    obj: _R = object.__new__(cls)  # type: ignore[call-overload]
    obj.__dict__.update(values)
    return obj


_CHECKED: set[type] = set()

#: Injectable faults (PlantTruth.fault codes).
FAULTS = {
    "none": 0,
    "booster_failed": 1,  # motor drive dead: no boost, the HCU backup must brake
    "pressure_sensor_stuck": 2,  # MC pressure sensor frozen at its last value
    "pressure_sensor_dropout": 3,  # MC pressure sensor reads 0
    "pressure_sensor_drift": 4,  # MC pressure sensor drifts +20 bar/s
    "angle_sensor": 5,  # rotor angle sensor frozen
    "phase_loss": 6,  # one motor phase open: about half the torque
    "inlet_valve_stuck": 7,  # FL inlet valve stuck closed
    "pump_failed": 8,  # HCU return pump dead
}


@dataclass(frozen=True)
class BoosterSample:
    seq: int
    motor_angle: float
    motor_speed: float
    current_q: float
    current_d: float
    rod_travel: float
    pedal_travel: float
    mc_pressure: float
    bus_voltage: float
    drive_state: int
    abs_active: bool
    backup_active: bool


@dataclass(frozen=True)
class VehicleSample:
    speed: float
    acceleration: float
    grade: float
    wheel_speed: tuple[float, float, float, float]
    drive_torque: float
    standstill: bool


@dataclass(frozen=True)
class Truth:
    wheel_pressure: tuple[float, ...]
    mc_pressure: float
    circuit_pressure: tuple[float, float]
    rod_position: float
    rod_speed: float
    motor_speed: float
    current_q: float
    current_d: float
    voltage_q: float
    voltage_d: float
    motor_torque: float
    friction_force: float
    hydraulic_force: float
    pedal_force: float
    wheel_slip: tuple[float, ...]
    brake_torque: tuple[float, ...]
    tyre_force: tuple[float, ...]
    inlet_closed: tuple[bool, ...]
    outlet_open: tuple[bool, ...]
    accumulator_volume: tuple[float, float]
    pump_on: bool
    vehicle_speed: float
    vehicle_acceleration: float
    vehicle_position: float
    lead_position: float
    lead_speed: float
    gap: float
    road_mu: float
    grade: float
    electrical_energy: float
    fault: int


@dataclass(frozen=True)
class EnergyAccount:
    """The actuator's energy account since the plant was built [J].

    Balance of motor + drive + rod mechanics + hydraulics (checked in tests/test_plant_physics.py):

        electrical + pedal_work + pump_work
            = copper + bearing + friction + end_stop + throttle + stored

    ``electrical`` is the integral of 3/2 (u_d i_d + u_q i_q) at the inverter output. Every term
    is accumulated at the new (implicit) state of its step, which is what makes the discrete
    balance close; what is left (``residual``) is the integrator's own O(dt) dissipation.
    ``brake`` (pad dissipation) is drawn from the car's kinetic energy, not the actuator: the
    calipers do no work on the discs, so it is reported but not part of the balance.
    """

    electrical: float  # energy in at the inverter output
    pedal_work: float  # work of the driver's input rod
    pump_work: float  # work of the HCU return pumps (their own DC motor)
    copper: float  # winding resistance
    bearing: float  # motor-bearing viscous friction
    friction: float  # gear, ball screw, seals (Coulomb, Stribeck, load, viscous)
    end_stop: float  # inelastic rod end stops
    throttle: float  # orifices: USVs, inlet/outlet/check valves, compensation ports
    brake: float  # pad friction at the discs (from the vehicle, outside the balance)
    magnetic: float  # stored: 3/4 L (i_d^2 + i_q^2)
    kinetic: float  # stored: rotor + rod, m_eq v^2 / 2
    spring: float  # stored: return springs
    hydraulic: float  # stored: MC and line compliance, caliper PV curves
    accumulator: float  # stored: low-pressure accumulators

    @property
    def inputs(self) -> float:
        return self.electrical + self.pedal_work + self.pump_work

    @property
    def losses(self) -> float:
        return self.copper + self.bearing + self.friction + self.end_stop + self.throttle

    @property
    def stored(self) -> float:
        return self.magnetic + self.kinetic + self.spring + self.hydraulic + self.accumulator

    @property
    def residual(self) -> float:
        """inputs - losses - stored: zero for an exact balance (from rest)."""
        return self.inputs - self.losses - self.stored


@dataclass(frozen=True)
class TickOutput:
    t: float
    booster: BoosterSample
    truth: Truth
    vehicle: VehicleSample | None
    radar: RadarSample | None


class Plant:
    def __init__(self, params: PlantParams, scenario: Scenario) -> None:
        self.params = params
        self.scenario = scenario
        sim = params.sim
        self.dt = sim.step
        self.steps_per_tick = round(sim.state_period / sim.step)
        self._vehicle_every = round(sim.vehicle_period / sim.state_period)
        self._radar_every = round(sim.radar_period / sim.state_period)
        self._abs_every = max(1, round(params.abs.period / sim.step))
        self._veh_every = max(1, round(sim.vehicle_step / sim.step))
        self.drive = MotorDrive(params.motor)
        self.booster = Booster(params.transmission, params.motor, params.pedal)
        self.hyd = Hydraulics(params.hydraulics)
        self.vehicle = Vehicle(params.vehicle, params.brakes, scenario.ego_speed)
        self.vehicle.mu = scenario.road_mu
        self.vehicle.grade = scenario.road_grade
        self.hcu = Hcu(params.abs, self.hyd, params.vehicle.wheel_radius)
        others = [
            OtherVehicle(v.id, v.gap, Profile(v.speed), v.in_lane[0], v.in_lane[1])
            for v in scenario.vehicles
        ]
        self.world = World(others, params.sensors)
        self.pedal = Profile(scenario.pedal) if scenario.pedal else None
        self._faults = sorted(scenario.faults)
        self.fault = 0
        self.t = 0.0
        self.ticks = 0
        self._steps = 0
        self.current_ref = 0.0
        self._last_cmd_t = -math.inf
        self._acc = np.zeros(1)  # [electrical energy in, J] (kernels.plant_run)
        self._no_pedal = np.zeros(0)
        self._noise = NoiseSource(params.sensors.seed)
        self._delay = Delay(params.sensors.delay_samples)
        self._angle_prev = 0.0
        self._speed_filt = 0.0
        self._p_sensor_hold = 0.0
        self._p_drift = 0.0
        self._angle_hold = 0.0

    # --- inputs -------------------------------------------------------------------------------
    def command_current(self, i_ref: float) -> None:
        """q-axis current reference I* [A] from the pressure controller (feeds the watchdog)."""
        if math.isfinite(i_ref):
            self.current_ref = i_ref
            self._last_cmd_t = self.t

    def command_drive(self, torque: float) -> None:
        if math.isfinite(torque):
            self.vehicle.drive_request = torque

    def request_pressure(self, pressure: float) -> None:
        """The brake request the ESC receives (used by its backup path) [Pa]."""
        if math.isfinite(pressure):
            self.hcu.backup_request = max(0.0, pressure)

    def inject_fault(self, name: str) -> None:
        if name not in FAULTS:
            raise ValueError(f"unknown fault {name!r}; known: {', '.join(FAULTS)}")
        self.fault = FAULTS[name]
        self.drive.enabled = self.fault != FAULTS["booster_failed"]
        self.drive.phase_loss = self.fault == FAULTS["phase_loss"]
        self.hyd.pump_failed = self.fault == FAULTS["pump_failed"]
        self.hyd.valve_stuck_closed[0] = self.fault == FAULTS["inlet_valve_stuck"]
        self._p_sensor_hold = self.hyd.p_mc
        self._angle_hold = self.booster.motor_angle

    # --- dynamics -----------------------------------------------------------------------------
    @property
    def drive_state(self) -> int:
        if not self.drive.enabled:
            return DRIVE_FAULT
        if self.t - self._last_cmd_t > self.params.motor.watchdog_time:
            return DRIVE_WATCHDOG
        return DRIVE_OK

    def pedal_force(self, t: float) -> float:
        return max(0.0, self.pedal(t)) if self.pedal is not None else 0.0

    @property
    def energy_in(self) -> float:
        """Electrical energy in at the inverter output since the start [J]."""
        return float(self._acc[0])

    def step(self) -> None:
        """Advance one plant step (``sim.step``), with the 1 kHz events if they are due."""
        self._advance(1)

    def _advance(self, n: int) -> None:
        """Advance ``n`` plant steps. The inner steps between two events (vehicle, ESC logic)
        run in one compiled call (kernels.plant_run: drive, rod, hydraulics, the watchdog),
        followed by the events due after the last of them (vehicle, ESC logic; the other
        cars here)."""
        dt = self.dt
        drive, booster, hyd, veh, hcu = self.drive, self.booster, self.hyd, self.vehicle, self.hcu
        watchdog, abs_period = self.params.motor.watchdog_time, self.params.abs.period
        while n > 0:
            s0 = self._steps
            m = min(
                n, self._veh_every - s0 % self._veh_every, self._abs_every - s0 % self._abs_every
            )
            pedal = self._no_pedal
            if self.pedal is not None:
                ratio = self.params.pedal.pedal_ratio
                pedal = np.array([self.pedal_force((s0 + k) * dt) * ratio for k in range(m)])
            veh_due = (s0 + m) % self._veh_every == 0
            abs_due = (s0 + m) % self._abs_every == 0
            vdt = dt * self._veh_every
            kn.plant_run(
                m,
                s0,
                dt,
                float(self.current_ref),
                float(self._last_cmd_t),
                watchdog,
                pedal,
                self._acc,
                drive.s,
                drive.mp,
                booster.s,
                booster.bp,
                hyd.s,
                hyd.f,
                hyd.hp,
                hyd.work,
                vdt if veh_due else 0.0,
                veh.s,
                veh.vp,
                abs_period if abs_due else 0.0,
                hcu.s,
                hcu.si,
                hcu.cp,
            )
            n -= m
            self._steps = s0 + m
            if veh_due:
                # The car and tyres are slow against the drive and hydraulics: a whole multiple
                # of the step (implicit wheels keep it stable), with the newest wheel pressures;
                # plant_run stepped the car after the last step (then the ESC logic, if due,
                # on the drive state of that step); here the other cars follow.
                t_last = (self._steps - 1) * dt  # the time at the start of the last step
                self.world.step(vdt, t_last - vdt + dt)
            self.t = self._steps * dt

    def tick(self) -> TickOutput:
        """Advance one sensor period; return the sensor samples due and the truth."""
        while self._faults and self._faults[0][0] <= self.t:
            self.inject_fault(self._faults.pop(0)[1])
        self._advance(self.steps_per_tick)
        self.ticks += 1
        booster = self._booster_sample()
        vehicle = self._vehicle_sample() if self.ticks % self._vehicle_every == 0 else None
        radar = None
        if self.ticks % self._radar_every == 0:
            radar = self.world.radar(self.t, self.vehicle.x, self.vehicle.v)
        return TickOutput(self.t, booster, self.truth(), vehicle, radar)

    def energy_account(self) -> EnergyAccount:
        """Every energy term of the actuator since the start [J] (see EnergyAccount)."""
        b, hyd = self.booster, self.hyd
        return EnergyAccount(
            electrical=self.energy_in,
            pedal_work=b.input_work,
            pump_work=hyd.pump_work,
            copper=self.drive.copper_energy,
            bearing=b.bearing_loss,
            friction=b.friction_loss,
            end_stop=b.stop_loss,
            throttle=hyd.throttle_loss,
            brake=self.vehicle.brake_loss,
            magnetic=self.drive.magnetic_energy(),
            kinetic=b.kinetic_energy(),
            spring=b.spring_energy(),
            hydraulic=hyd.stored_energy(),
            accumulator=hyd.lpa_energy(0) + hyd.lpa_energy(1),
        )

    # --- sensors ------------------------------------------------------------------------------
    def _booster_sample(self) -> BoosterSample:
        s = self.params.sensors
        n = self._noise.normal
        b, hyd, drv = self.booster, self.hyd, self.drive
        y, p_mc = b.s.item(kn.B_Y), hyd.s.item(kn.H_PMC)
        step = 2.0 * math.pi / s.angle_counts_per_rev
        angle = quantise(b.n * y, step)  # the motor angle
        if self.fault == FAULTS["angle_sensor"]:
            angle = self._angle_hold
        period = self.params.sim.state_period
        raw_speed = (angle - self._angle_prev) / period
        self._angle_prev = angle
        self._speed_filt += 0.5 * (raw_speed - self._speed_filt)
        p = p_mc + s.pressure_noise * n()
        if self.fault == FAULTS["pressure_sensor_stuck"]:
            p = self._p_sensor_hold
        elif self.fault == FAULTS["pressure_sensor_dropout"]:
            p = 0.0
        elif self.fault == FAULTS["pressure_sensor_drift"]:
            self._p_drift += 20e5 * period
            p += self._p_drift
        p = min(max(quantise(p, s.pressure_resolution), -1e5), 250e5)
        f_in = self.pedal_force(self.t) * self.params.pedal.pedal_ratio
        pedal = b.input_rod_travel(f_in, p_mc * hyd.area)
        if pedal > 0.0:
            pedal += s.travel_noise * n()
        sample = _record(
            BoosterSample,
            seq=self.ticks,
            motor_angle=angle,
            motor_speed=self._speed_filt,
            current_q=quantise(drv.s.item(kn.M_IQ) + s.current_noise * n(), s.current_resolution),
            current_d=quantise(drv.s.item(kn.M_ID) + s.current_noise * n(), s.current_resolution),
            rod_travel=y + s.travel_noise * n(),
            pedal_travel=pedal,
            mc_pressure=p,
            bus_voltage=self.params.motor.bus_voltage,
            drive_state=self.drive_state,
            abs_active=self.hcu.abs_active,
            backup_active=self.hcu.backup,
        )
        return self._delay.push(sample)  # type: ignore[return-value]

    def _vehicle_sample(self) -> VehicleSample:
        s = self.params.sensors
        n = self._noise.normal
        veh = self.vehicle
        ws = tuple(
            max(0.0, w + s.wheel_speed_noise * n()) if w > 0.05 else max(w, 0.0)
            for w in veh.w.tolist()
        )
        r = self.params.vehicle.wheel_radius
        speed = sum(ws) / 4.0 * r
        acc = veh.a + 9.80665 * math.sin(veh.grade) + s.accel_noise * n()
        return VehicleSample(
            speed=speed,
            acceleration=acc,
            grade=veh.grade,
            wheel_speed=ws,  # type: ignore[arg-type]
            drive_torque=veh.drive,
            standstill=all(w == 0.0 for w in ws),
        )

    def truth(self) -> Truth:
        """The true state now (read from the kernels' state arrays in one copy each)."""
        veh, hyd, b, drv = self.vehicle, self.hyd, self.booster, self.drive
        lead = self.world.lead(self.t, veh.x)
        hs, hf, bs, ms = hyd.s.tolist(), hyd.f.tolist(), b.s.tolist(), drv.s.tolist()
        vs = veh.s.tolist()
        p_mc, i_q, v = hs[kn.H_PMC], ms[kn.M_IQ], bs[kn.B_V]
        return _record(
            Truth,
            wheel_pressure=tuple(hs[kn.H_PW : kn.H_PW + 4]),
            mc_pressure=p_mc,
            circuit_pressure=(hs[kn.H_PC], hs[kn.H_PC + 1]),
            rod_position=bs[kn.B_Y],
            rod_speed=v,
            motor_speed=b.n * v,
            current_q=i_q,
            current_d=ms[kn.M_ID],
            voltage_q=ms[kn.M_UQ],
            voltage_d=ms[kn.M_UD],
            motor_torque=drv.kt * i_q,
            friction_force=bs[kn.B_FRICTION],
            hydraulic_force=p_mc * hyd.area,
            pedal_force=self.pedal_force(self.t),
            wheel_slip=tuple(vs[kn.V_SLIP : kn.V_SLIP + 4]),
            brake_torque=tuple(vs[kn.V_TB : kn.V_TB + 4]),
            tyre_force=tuple(vs[kn.V_FX : kn.V_FX + 4]),
            inlet_closed=tuple(hf[kn.F_INLET_CLOSED : kn.F_INLET_CLOSED + 4]),
            outlet_open=tuple(hf[kn.F_OUTLET_OPEN : kn.F_OUTLET_OPEN + 4]),
            accumulator_volume=(hs[kn.H_VLPA], hs[kn.H_VLPA + 1]),
            pump_on=hf[kn.F_PUMP_ON],
            vehicle_speed=vs[kn.V_V],
            vehicle_acceleration=vs[kn.V_A],
            vehicle_position=vs[kn.V_X],
            lead_position=lead.position if lead else math.inf,
            lead_speed=lead.speed(self.t) if lead else 0.0,
            gap=lead.position - veh.x if lead else math.inf,
            road_mu=vs[kn.V_MU],
            grade=vs[kn.V_GRADE],
            electrical_energy=self._acc.item(0),
            fault=self.fault,
        )
