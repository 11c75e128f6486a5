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
from numpy.typing import NDArray

from ebooster_common.scenario import Scenario
from ebooster_plant import kernels as kn
from ebooster_plant.booster import Booster
from ebooster_plant.hcu import Hcu
from ebooster_plant.hydraulics import Hydraulics
from ebooster_plant.motor import MotorDrive
from ebooster_plant.params import PlantParams
from ebooster_plant.sensors import Delay, NoiseSource
from ebooster_plant.vehicle import Vehicle
from ebooster_plant.world import OtherVehicle, Profile, RadarSample, World

_R = TypeVar("_R")


def record(cls: type[_R], **values: Any) -> _R:
    """``cls(**values)`` for frozen per-tick records (dataclasses without ``__post_init__``),
    without the frozen ``__init__``'s per-field ``object.__setattr__`` (a third of a tick's
    Python time for ``Truth``). Every field must be given, in field order (checked once per
    class)."""
    if cls not in _CHECKED:
        names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
        if list(values) != names or hasattr(cls, "__post_init__"):
            raise TypeError(f"{cls.__name__}: fields {names}, got {list(values)}; no post-init")
        _CHECKED.add(cls)
    obj: _R = object.__new__(cls)  # type: ignore[call-overload]
    obj.__dict__.update(values)
    return obj


_CHECKED: set[type] = set()

#: Injectable faults (PlantTruth.fault codes).
FAULTS = {
    "none": 0,
    "booster_failed": 1,  # motor drive dead: no boost, the HCU backup must brake
    "pressure_sensor_stuck": kn.FAULT_PRESSURE_STUCK,  # MC pressure sensor frozen at last value
    "pressure_sensor_dropout": kn.FAULT_PRESSURE_DROPOUT,  # MC pressure sensor reads 0
    "pressure_sensor_drift": kn.FAULT_PRESSURE_DRIFT,  # MC pressure sensor drifts +20 bar/s
    "angle_sensor": kn.FAULT_ANGLE,  # rotor angle sensor frozen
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
class Samples:
    """What the sensors report at the end of a tick (``Plant.tick_samples``)."""

    t: float
    booster: BoosterSample
    vehicle: VehicleSample | None
    radar: RadarSample | None


@dataclass(frozen=True)
class TickOutput(Samples):
    """The samples and the truth at the end of a tick (``Plant.tick``)."""

    truth: Truth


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
            OtherVehicle(v.id, v.gap, Profile(v.speed), v.in_lane[0], v.in_lane[1], v.radar_hidden)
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
        s = params.sensors
        self._ss = np.zeros(kn.SS_N)  # sensor states (kernels.booster_sense)
        sp = self._sp = np.zeros(kn.SP_N)
        sp[kn.SP_ANGLE_STEP] = 2.0 * math.pi / s.angle_counts_per_rev
        sp[kn.SP_PERIOD] = sim.state_period
        sp[kn.SP_P_NOISE], sp[kn.SP_P_RES] = s.pressure_noise, s.pressure_resolution
        sp[kn.SP_I_NOISE], sp[kn.SP_I_RES] = s.current_noise, s.current_resolution
        sp[kn.SP_TRAVEL_NOISE] = s.travel_noise
        self._so = np.zeros(kn.SO_N)  # the booster sample of the last tick
        # The kernels' arguments that are the same at every call (kernels.plant_advance).
        d, b, h, v, c = self.drive, self.booster, self.hyd, self.vehicle, self.hcu
        self._kernel_args = (
            self.dt,
            params.motor.watchdog_time,
            self._veh_every,
            self._abs_every,
            params.abs.period,
            self._acc,
            *(d.s, d.mp, b.s, b.bp, h.s, h.f, h.hp, h.work, v.s, v.vp, c.s, c.si, c.cp),
        )
        self._sense_args = (self._ss, self._sp, self._so)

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
        ss = self._ss
        ss[kn.SS_FAULT] = self.fault
        ss[kn.SS_P_HOLD] = self.hyd.p_mc
        ss[kn.SS_ANGLE_HOLD] = self.booster.motor_angle

    # --- dynamics -----------------------------------------------------------------------------
    def pedal_force(self, t: float) -> float:
        return max(0.0, self.pedal(t)) if self.pedal is not None else 0.0

    @property
    def energy_in(self) -> float:
        """Electrical energy in at the inverter output since the start [J]."""
        return float(self._acc[0])

    def step(self) -> None:
        """Advance one plant step (``sim.step``), with the 1 kHz events if they are due."""
        self._advance(1, None)

    def _advance(self, n: int, noise: tuple[NDArray[np.float64], int] | None) -> None:
        """Advance ``n`` plant steps in one compiled call (kernels.plant_advance: drive, rod,
        hydraulics, the watchdog, the vehicle and the ESC logic when due), then the other cars
        after each vehicle step. With ``noise`` (normal draws: the array and where to start)
        the same call takes the booster sample at the end (kernels.plant_tick)."""
        dt, s0 = self.dt, self._steps
        pedal = self._no_pedal
        if self.pedal is not None:
            ratio = self.params.pedal.pedal_ratio
            pedal = np.array([self.pedal_force((s0 + k) * dt) * ratio for k in range(n)])
        i_ref, cmd_t = float(self.current_ref), float(self._last_cmd_t)
        if noise is None:
            kn.plant_advance(n, s0, i_ref, cmd_t, pedal, *self._kernel_args)
        else:
            block, i = noise
            kn.plant_tick(
                n, s0, i_ref, cmd_t, pedal, block, i, *self._kernel_args, *self._sense_args
            )
        self._steps = s0 + n
        self.t = self._steps * dt
        # The car and tyres are slow against the drive and hydraulics: a whole multiple of the
        # step (implicit wheels keep it stable), with the newest wheel pressures; the kernel
        # stepped the car after the step it was due at; here the other cars follow.
        every = self._veh_every
        vdt = dt * every
        for due in range((s0 // every + 1) * every, self._steps + 1, every):
            t_last = (due - 1) * dt  # the time at the start of the vehicle's last step
            self.world.step(vdt, t_last - vdt + dt)

    def tick(self) -> TickOutput:
        """Advance one sensor period; return the sensor samples due and the truth."""
        t, booster, vehicle, radar = self._tick()
        return record(
            TickOutput, t=t, booster=booster, vehicle=vehicle, radar=radar, truth=self.truth()
        )

    def tick_samples(self) -> Samples:
        """``tick`` without the truth record (for a caller that reads only the samples)."""
        t, booster, vehicle, radar = self._tick()
        return record(Samples, t=t, booster=booster, vehicle=vehicle, radar=radar)

    def _tick(self) -> tuple[float, BoosterSample, VehicleSample | None, RadarSample | None]:
        while self._faults and self._faults[0][0] <= self.t:
            self.inject_fault(self._faults.pop(0)[1])
        noise = self._noise.draw(kn.SAMPLE_NOISE)
        self._advance(self.steps_per_tick, noise)
        self.ticks += 1
        booster = self._booster_sample(noise)
        vehicle = self._vehicle_sample() if self.ticks % self._vehicle_every == 0 else None
        radar = None
        if self.ticks % self._radar_every == 0:
            radar = self.world.radar(self.t, self.vehicle.x, self.vehicle.v)
        return self.t, booster, vehicle, radar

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
    def _booster_sample(self, noise: tuple[NDArray[np.float64], int]) -> BoosterSample:
        """The booster sample the kernel took (``_so``, with the draws ``noise``) with the
        pedal travel, through the sensors' delay."""
        so = self._so.tolist()
        pedal = 0.0
        if self.pedal is not None:
            b, p_mc = self.booster, self.hyd.p_mc
            f_in = self.pedal_force(self.t) * self.params.pedal.pedal_ratio
            pedal = b.input_rod_travel(f_in, p_mc * self.hyd.area)
            if pedal > 0.0:
                draw = noise[0].item(noise[1] + kn.SAMPLE_NOISE - 1)
                pedal += self.params.sensors.travel_noise * draw
        sample = record(
            BoosterSample,
            seq=self.ticks,
            motor_angle=so[kn.SO_ANGLE],
            motor_speed=so[kn.SO_SPEED],
            current_q=so[kn.SO_IQ],
            current_d=so[kn.SO_ID],
            rod_travel=so[kn.SO_ROD],
            pedal_travel=pedal,
            mc_pressure=so[kn.SO_P],
            bus_voltage=self.params.motor.bus_voltage,
            drive_state=int(so[kn.SO_DRIVE_STATE]),
            abs_active=so[kn.SO_ABS] != 0.0,
            backup_active=so[kn.SO_BACKUP] != 0.0,
        )
        return self._delay.push(sample)  # type: ignore[return-value]

    def _vehicle_sample(self) -> VehicleSample:
        s = self.params.sensors
        block, i = self._noise.draw(5)  # 4 wheels, the accelerometer
        noise = block[i : i + 5].tolist()
        veh = self.vehicle
        ws = tuple(
            max(0.0, w + s.wheel_speed_noise * e) if w > 0.05 else max(w, 0.0)
            for w, e in zip(veh.w.tolist(), noise)
        )
        r = self.params.vehicle.wheel_radius
        speed = sum(ws) / 4.0 * r
        acc = veh.a + 9.80665 * math.sin(veh.grade) + s.accel_noise * noise[4]
        return record(
            VehicleSample,
            speed=speed,
            acceleration=acc,
            grade=veh.grade,
            wheel_speed=ws,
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
        return record(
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
