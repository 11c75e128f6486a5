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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ebooster_common.records import record
from ebooster_common.scenario import Scenario
from ebooster_plant import kernels as kn
from ebooster_plant.booster import Booster
from ebooster_plant.hcu import Hcu
from ebooster_plant.hydraulics import Hydraulics
from ebooster_plant.motor import MotorDrive
from ebooster_plant.params import PlantParams
from ebooster_plant.sensors import NoiseSource
from ebooster_plant.vehicle import Vehicle
from ebooster_plant.world import OtherVehicle, Profile, RadarSample, World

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


#: The faults of the booster's sensors (kernels.booster_sense): one at a time.
SENSOR_FAULTS = (
    kn.FAULT_PRESSURE_STUCK,
    kn.FAULT_PRESSURE_DROPOUT,
    kn.FAULT_PRESSURE_DRIFT,
    kn.FAULT_ANGLE,
)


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
        self.booster = Booster(params.transmission, params.motor)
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
        self.active_faults: set[str] = set()
        self.t = 0.0
        self.ticks = 0
        self._steps = 0
        self.current_ref = 0.0
        self._last_cmd_t = -math.inf
        self._acc = np.zeros(1)  # [electrical energy in, J] (kernels.plant_run)
        self._no_pedal = np.zeros(0)
        self.noise = NoiseSource(params.sensors.seed)
        s, ped = params.sensors, params.pedal
        self._ss = np.zeros(kn.SS_N)  # sensor states (kernels.booster_sense)
        sp = self._sp = np.zeros(kn.SP_N)
        sp[kn.SP_ANGLE_STEP] = 2.0 * math.pi / s.angle_counts_per_rev
        sp[kn.SP_PERIOD] = sim.state_period
        sp[kn.SP_P_NOISE], sp[kn.SP_P_RES] = s.pressure_noise, s.pressure_resolution
        sp[kn.SP_I_NOISE], sp[kn.SP_I_RES] = s.current_noise, s.current_resolution
        sp[kn.SP_TRAVEL_NOISE] = s.travel_noise
        sp[kn.SP_P_OFFSET], sp[kn.SP_TRAVEL_OFFSET] = s.pressure_offset, s.travel_offset
        sp[kn.SP_DISC_RATIO], sp[kn.SP_DISC_STIFFNESS] = ped.disc_area_ratio, ped.disc_stiffness
        sp[kn.SP_MAX_RELATIVE] = ped.max_relative_travel
        sp[kn.SP_WHEEL_NOISE], sp[kn.SP_ACCEL_NOISE] = s.wheel_speed_noise, s.accel_noise
        self._vo = np.zeros(kn.VO_N)  # the vehicle sample (kernels.vehicle_sense)
        self._so = np.zeros(kn.SO_N)  # the booster sample of the last tick
        # The sensors' delay (kernels.sample_delay): its ring, then the sample delivered.
        self.delivered = np.zeros((s.delay_samples + 2, kn.SO_N))
        # The kernels' arguments that are the same at every call (kernels.plant_advance).
        d, b, h, v, c, w = self.drive, self.booster, self.hyd, self.vehicle, self.hcu, self.world
        self.kernel_args = (
            self.dt,
            params.motor.watchdog_time,
            self._veh_every,
            self._abs_every,
            params.abs.period,
            self._acc,
            *(d.s, d.mp, b.s, b.bp, h.s, h.f, h.hp, h.work, v.s, v.vp, c.s, c.si, c.cp, w.x, w.wp),
        )
        self.sense_args = (self._ss, self._sp, self._so, self.delivered)

    # --- inputs -------------------------------------------------------------------------------
    def command_current(self, i_ref: float, target: float = math.nan) -> None:
        """q-axis current reference I* [A] from the pressure controller (feeds the watchdog),
        with the pressure target [Pa] it serves (the HCU's qualification before a hand-back
        compares it with its request; NaN: a rig that commands a current without one, which
        the qualification then does not check)."""
        if math.isfinite(i_ref):
            self.current_ref = i_ref
            self._last_cmd_t = self.t
            self.hcu.command_pressure = target if math.isfinite(target) and target >= 0 else -1.0

    def command_drive(self, torque: float) -> None:
        if math.isfinite(torque):
            self.vehicle.drive_request = torque

    def request_pressure(self, pressure: float) -> None:
        """The brake request the ESC receives (used by its backup path) [Pa]."""
        if math.isfinite(pressure):
            self.hcu.backup_request = max(0.0, pressure)

    def inject_fault(self, name: str) -> None:
        """Inject a fault on top of those already in (a double fault: two injections);
        ``none`` clears them all. The sensor faults replace one another (one sensor kernel
        fault at a time); ``fault`` is the latest."""
        if name not in FAULTS:
            raise ValueError(f"unknown fault {name!r}; known: {', '.join(FAULTS)}")
        self.fault = FAULTS[name]
        on = self.active_faults
        if name == "none":
            on.clear()
        on.add(name)
        self.drive.enabled = "booster_failed" not in on
        self.drive.phase_loss = "phase_loss" in on
        self.hyd.pump_failed = "pump_failed" in on
        self.hyd.valve_stuck_closed[0] = "inlet_valve_stuck" in on
        ss = self._ss
        if self.fault in SENSOR_FAULTS or name == "none":
            ss[kn.SS_FAULT] = self.fault
            ss[kn.SS_P_HOLD] = self.hyd.p_mc
            ss[kn.SS_ANGLE_HOLD] = self.booster.motor_angle

    # --- dynamics -----------------------------------------------------------------------------
    def pedal_force(self, t: float) -> float:
        return max(0.0, self.pedal(t)) if self.pedal is not None else 0.0

    @property
    def steps(self) -> int:
        """Plant steps (``sim.step``) done since the start."""
        return self._steps

    @property
    def last_command_time(self) -> float:
        """When the current command in force was given [s] (the watchdog's reference)."""
        return self._last_cmd_t

    @property
    def energy_in(self) -> float:
        """Electrical energy in at the inverter output since the start [J]."""
        return float(self._acc[0])

    def step(self) -> None:
        """Advance one plant step (``sim.step``), with the 1 kHz events if they are due."""
        self._advance(1, None)

    def pedal_forces(self, first: int, count: int) -> NDArray[np.float64]:
        """The input-rod force [N] at the start of the steps ``first .. first + count - 1``
        (empty without a driver)."""
        if self.pedal is None:
            return self._no_pedal
        ratio, dt = self.params.pedal.pedal_ratio, self.dt
        return np.array([self.pedal_force((first + k) * dt) * ratio for k in range(count)])

    def _advance(self, n: int, noise: tuple[NDArray[np.float64], int] | None) -> None:
        """Advance ``n`` plant steps in one compiled call (kernels.plant_advance: drive, rod,
        hydraulics, the watchdog, the vehicle, the other cars and the ESC logic when due).
        With ``noise`` (normal draws: the array and where to start) the same call takes the
        booster sample at the end and delivers the delayed one (kernels.plant_tick)."""
        s0 = self._steps
        i_ref, cmd_t = float(self.current_ref), float(self._last_cmd_t)
        if noise is None:
            pedal = self.pedal_forces(s0, n)
            kn.plant_advance(n, s0, i_ref, cmd_t, pedal, *self.kernel_args)
        else:
            pedal = self.pedal_forces(s0, n + 1)  # and the force the sample sees
            block, i = noise
            kn.plant_tick(
                n,
                s0,
                i_ref,
                cmd_t,
                pedal,
                block,
                i,
                self.ticks,
                *self.kernel_args,
                *self.sense_args,
            )
        self._steps = s0 + n
        self.t = self._steps * self.dt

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
        self.inject_due_faults()
        noise = self.noise.draw(kn.SAMPLE_NOISE)
        self._advance(self.steps_per_tick, noise)
        self.ticks += 1
        return self.t, self.booster_sample(), *self.samples_due()

    def inject_due_faults(self) -> None:
        """Inject the scenario's faults due by now (what a tick does first)."""
        while self._faults and self._faults[0][0] <= self.t:
            self.inject_fault(self._faults.pop(0)[1])

    @property
    def next_fault_time(self) -> float:
        """When the next of the scenario's faults is due [s] (inf: none left)."""
        return self._faults[0][0] if self._faults else math.inf

    def samples_due(self) -> tuple[VehicleSample | None, RadarSample | None]:
        """The vehicle and radar samples due at the end of this tick (None: not due)."""
        vehicle = self._vehicle_sample() if self.ticks % self._vehicle_every == 0 else None
        radar = None
        if self.ticks % self._radar_every == 0:
            radar = self.world.radar(self.t, self.vehicle.x, self.vehicle.v)
        return vehicle, radar

    def advanced(self, ticks: int, current_ref: float, last_cmd_t: float) -> None:
        """Book ``ticks`` sensor periods that a caller's compiled loop ran with
        ``kernels.plant_tick`` on this plant's arrays (``kernel_args``, ``sense_args``, the
        draws of ``noise``), and the last current command it gave and when [A, s]."""
        self._steps += ticks * self.steps_per_tick
        self.t = self._steps * self.dt
        self.ticks += ticks
        self.current_ref, self._last_cmd_t = current_ref, last_cmd_t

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
    def booster_sample(self) -> BoosterSample:
        """The booster sample delivered at the end of this tick (the kernel's, through the
        sensors' delay: ``delivered``)."""
        so = self.delivered[-1].tolist()
        return record(
            BoosterSample,
            seq=int(so[kn.SO_SEQ]),
            motor_angle=so[kn.SO_ANGLE],
            motor_speed=so[kn.SO_SPEED],
            current_q=so[kn.SO_IQ],
            current_d=so[kn.SO_ID],
            rod_travel=so[kn.SO_ROD],
            pedal_travel=so[kn.SO_PEDAL],
            mc_pressure=so[kn.SO_P],
            bus_voltage=self.params.motor.bus_voltage,
            drive_state=int(so[kn.SO_DRIVE_STATE]),
            abs_active=so[kn.SO_ABS] != 0.0,
            backup_active=so[kn.SO_BACKUP] != 0.0,
        )

    def _vehicle_sample(self) -> VehicleSample:
        block, i = self.noise.draw(kn.VEHICLE_NOISE)
        veh, vo = self.vehicle, self._vo
        kn.vehicle_sense(veh.s, veh.vp, self._sp, block, i, vo)
        v = vo.tolist()
        return record(
            VehicleSample,
            speed=v[kn.VO_SPEED],
            acceleration=v[kn.VO_ACCEL],
            grade=veh.grade,
            wheel_speed=tuple(v[kn.VO_W : kn.VO_W + 4]),
            drive_torque=veh.drive,
            standstill=v[kn.VO_STANDSTILL] != 0.0,
        )

    def truth(self) -> Truth:
        """The true state now (read from the kernels' state arrays in one copy each)."""
        veh, hyd, b, drv = self.vehicle, self.hyd, self.booster, self.drive
        k = self.world.lead(self.t, veh.x)
        lead_x = self.world.x.item(k) if k >= 0 else math.inf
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
            lead_position=lead_x,
            lead_speed=self.world.vehicles[k].speed(self.t) if k >= 0 else 0.0,
            gap=lead_x - veh.x,
            road_mu=vs[kn.V_MU],
            grade=vs[kn.V_GRADE],
            electrical_energy=self._acc.item(0),
            fault=self.fault,
        )
