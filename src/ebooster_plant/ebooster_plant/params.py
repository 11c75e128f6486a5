"""The plant's true physical parameters (config/plant.yaml). Units are SI unless named."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ebooster_common.paramspec import ConfigError, param

WHEELS = ("FL", "FR", "RL", "RR")
#: Diagonal (X) split: circuit 0 feeds FL and RR, circuit 1 feeds FR and RL.
CIRCUIT_OF_WHEEL = (0, 1, 1, 0)


@dataclass(frozen=True)
class MotorParams:
    """Surface-mounted PMSM and its field-oriented drive (paper eq. 2-5)."""

    pole_pairs: int = param("-", "pole pairs p_n", 1, 20)
    flux_linkage: float = param("Wb", "permanent-magnet flux linkage Phi_f", 1e-4, 0.1)
    resistance: float = param("Ohm", "phase resistance R", 1e-4, 1.0)
    inductance: float = param("H", "d/q inductance L_d = L_q", 1e-6, 1e-2)
    rotor_inertia: float = param("kg m^2", "rotor inertia J_m", 1e-7, 1e-2)
    viscous_friction: float = param("N m s/rad", "bearing viscous friction", 0.0, 1e-2)
    bus_voltage: float = param("V", "supply voltage at the inverter", 6.0, 60.0)
    modulation_limit: float = param("-", "usable fraction of V_bus/sqrt(3) (SVPWM)", 0.5, 1.0)
    current_limit: float = param("A", "q-axis current limit of the inverter", 1.0, 500.0)
    current_bandwidth: float = param("Hz", "bandwidth of the d-q current PI loops", 50, 3000)
    watchdog_time: float = param("s", "no motor command for this long: zero current", 1e-3, 1.0)

    @property
    def torque_constant(self) -> float:
        """K_t = 3/2 p_n Phi_f [N m/A] (eq. 4)."""
        return 1.5 * self.pole_pairs * self.flux_linkage


@dataclass(frozen=True)
class TransmissionParams:
    """Pinion/gear and ball screw between motor and servo body (paper eq. 6-7)."""

    gear_ratio: float = param("-", "pinion-to-gear ratio k_i", 1.0, 20.0)
    screw_lead: float = param("m", "ball-screw lead s", 1e-3, 0.05)
    moving_mass: float = param("kg", "servo body, rods and piston mass m", 0.05, 10.0)
    max_travel: float = param("m", "output-rod end stop", 0.01, 0.06)
    return_spring_rate: float = param("N/m", "master-cylinder + booster return springs", 0, 1e5)
    return_spring_preload: float = param("N", "return-spring preload at rest", 0, 500)
    coulomb_friction: float = param("N", "load-free Coulomb friction at the rod", 0, 500)
    static_friction: float = param("N", "load-free break-away friction (Stribeck)", 0, 800)
    stribeck_velocity: float = param("m/s", "Stribeck velocity", 1e-5, 0.1)
    load_friction: float = param("-", "friction growth per newton of rod load", 0, 0.5)
    viscous_friction: float = param("N s/m", "viscous friction at the rod", 0, 1e4)

    @property
    def ratio(self) -> float:
        """Motor angle per rod travel, 2 pi k_i / s [rad/m] (eq. 7)."""
        return 2.0 * math.pi * self.gear_ratio / self.screw_lead

    def validate(self) -> None:
        if self.static_friction < self.coulomb_friction:
            raise ConfigError("transmission.static_friction must be >= coulomb_friction")


@dataclass(frozen=True)
class PedalParams:
    """Brake pedal, input rod and reaction disc (passive braking)."""

    pedal_ratio: float = param("-", "pedal lever ratio (input-rod force / foot force)", 1, 8)
    disc_area_ratio: float = param("-", "input-rod area / reaction-disc area", 0.05, 1.0)
    disc_stiffness: float = param("N/m", "reaction-disc stiffness between rods", 1e4, 1e8)
    max_relative_travel: float = param("m", "input-rod travel past the servo body", 1e-4, 0.01)


@dataclass(frozen=True)
class HydraulicParams:
    """Tandem master cylinder, lines, HCU valves, pumps and accumulators."""

    fluid_density: float = param("kg/m^3", "brake fluid density (DOT 4)", 700, 1200)
    mc_bore: float = param("m", "master-cylinder bore", 0.015, 0.035)
    mc_dead_travel: float = param("m", "travel to close the compensation ports", 0, 0.005)
    port_close_travel: float = param("m", "travel over which the ports close", 1e-5, 2e-3)
    port_area: float = param("m^2", "compensation-port flow area", 1e-8, 1e-5)
    mc_compliance: float = param("m^3/Pa", "master-cylinder chambers and seals", 1e-16, 1e-12)
    line_compliance: float = param("m^3/Pa", "lines per circuit", 1e-16, 1e-12)
    discharge_coefficient: float = param("-", "orifice discharge coefficient C_d", 0.3, 1.0)
    laminar_pressure: float = param(
        "Pa", "pressure drop below which orifice flow is laminar", 10, 1e5
    )
    usv_area: float = param("m^2", "change-over valve (USV) flow area", 1e-8, 1e-5)
    inlet_area: float = param("m^2", "inlet valve flow area", 1e-8, 1e-5)
    outlet_area: float = param("m^2", "outlet valve flow area", 1e-8, 1e-5)
    check_area: float = param("m^2", "check valve flow area (inlet valves, USVs)", 1e-9, 1e-5)
    pump_flow: float = param("m^3/s", "return-pump free delivery per circuit", 1e-7, 1e-4)
    pump_stall_pressure: float = param("Pa", "pump delivery reaches zero at", 1e6, 4e7)
    accumulator_pressure: float = param("Pa", "low-pressure accumulator spring pressure", 0, 1e6)
    accumulator_capacity: float = param("m^3", "low-pressure accumulator volume", 1e-7, 1e-5)
    # Wheel-cylinder PV curve V(p) = v_soft (1 - exp(-p / p_soft)) + p / k_stiff, front / rear.
    front_pv_soft_volume: float = param("m^3", "front caliper clearance take-up volume", 0, 5e-6)
    front_pv_soft_pressure: float = param("Pa", "front caliper take-up pressure scale", 1e4, 5e6)
    front_pv_stiffness: float = param("Pa/m^3", "front caliper + hose stiffness", 1e12, 1e15)
    rear_pv_soft_volume: float = param("m^3", "rear caliper clearance take-up volume", 0, 5e-6)
    rear_pv_soft_pressure: float = param("Pa", "rear caliper take-up pressure scale", 1e4, 5e6)
    rear_pv_stiffness: float = param("Pa/m^3", "rear caliper + hose stiffness", 1e12, 1e15)

    @property
    def piston_area(self) -> float:
        return math.pi * self.mc_bore**2 / 4.0


@dataclass(frozen=True)
class BrakeParams:
    """Disc brakes: K_b = 2 mu r A (paper eq. 10-11)."""

    front_pad_mu: float = param("-", "front pad friction coefficient", 0.1, 0.7)
    rear_pad_mu: float = param("-", "rear pad friction coefficient", 0.1, 0.7)
    front_effective_radius: float = param("m", "front effective disc radius", 0.05, 0.25)
    rear_effective_radius: float = param("m", "rear effective disc radius", 0.05, 0.25)
    front_piston_area: float = param("m^2", "front caliper piston area", 1e-4, 1e-2)
    rear_piston_area: float = param("m^2", "rear caliper piston area", 1e-4, 1e-2)
    pushout_pressure: float = param("Pa", "pressure to overcome seal roll-back", 0, 2e5)

    def factor(self, wheel: int) -> float:
        """K_b [N m/Pa] of a wheel."""
        if wheel < 2:
            return 2 * self.front_pad_mu * self.front_effective_radius * self.front_piston_area
        return 2 * self.rear_pad_mu * self.rear_effective_radius * self.rear_piston_area


@dataclass(frozen=True)
class VehicleParams:
    """Longitudinal vehicle, wheels, tyres and powertrain (paper eq. 8-12)."""

    mass: float = param("kg", "vehicle mass", 500, 5000)
    wheelbase: float = param("m", "wheelbase", 1.5, 4.0)
    cg_to_front: float = param("m", "centre of gravity to front axle", 0.5, 3.0)
    cg_height: float = param("m", "centre of gravity height", 0.2, 1.5)
    wheel_radius: float = param("m", "tyre rolling radius", 0.2, 0.5)
    front_wheel_inertia: float = param("kg m^2", "front wheel + driveline inertia", 0.1, 5)
    rear_wheel_inertia: float = param("kg m^2", "rear wheel inertia", 0.1, 5)
    rolling_resistance: float = param("-", "rolling-resistance coefficient f_r", 0, 0.05)
    drag_area: float = param("m^2", "drag coefficient x frontal area, C_d A", 0.1, 3.0)
    air_density: float = param("kg/m^3", "air density", 0.9, 1.4)
    tyre_b: float = param("-", "magic formula stiffness factor B", 1, 30)
    tyre_c: float = param("-", "magic formula shape factor C", 1, 2.5)
    tyre_e: float = param("-", "magic formula curvature factor E", -2, 1)
    slip_speed_floor: float = param("m/s", "speed floor in the slip definition", 0.01, 2)
    drive_torque_max: float = param("N m", "largest drive torque at the wheels", 0, 1e4)
    drive_time_constant: float = param("s", "powertrain torque lag", 0.01, 2.0)
    length: float = param("m", "vehicle length (for the lead's rear)", 2.0, 20.0)

    def validate(self) -> None:
        if not 0 < self.cg_to_front < self.wheelbase:
            raise ConfigError("vehicle.cg_to_front must lie within the wheelbase")


@dataclass(frozen=True)
class AbsParams:
    """ABS logic of the ESC unit in the HCU."""

    period: float = param("s", "ABS logic period", 1e-4, 0.02)
    min_speed: float = param("m/s", "ABS inactive below this reference speed", 0.5, 10)
    slip_hold: float = param("-", "slip to hold pressure", 0.01, 0.5)
    slip_dump: float = param("-", "slip to dump pressure", 0.02, 0.6)
    slip_reapply: float = param("-", "slip below which pressure is re-applied", 0.0, 0.3)
    wheel_decel_hold: float = param("m/s^2", "wheel deceleration (at the rim) to hold", 5, 100)
    reapply_open_time: float = param("s", "inlet-open time per re-apply pulse", 1e-3, 0.05)
    reapply_closed_time: float = param("s", "inlet-closed time per re-apply pulse", 1e-3, 0.1)
    reapply_pulses: int = param("-", "re-apply pulses before normal braking resumes", 1, 100)
    pump_run_on: float = param("s", "pump keeps running after ABS ends", 0, 5)
    handback_tolerance: float = param(
        "Pa", "hand-back: a USV opens once the MC is this close to its circuit", 0, 1e6
    )
    qualify_time: float = param(
        "s", "the backup holds until the drive's commands have qualified for this long", 0, 2
    )
    qualify_gap: float = param(
        "s", "qualification: the longest time without a command that still counts", 1e-3, 0.01
    )
    qualify_tolerance: float = param(
        "Pa", "qualification: the commands' pressure target within this of the request", 0, 1e6
    )
    probation_time: float = param(
        "s", "after a qualification: a command gap over probation_gap is a trip", 0, 5
    )
    probation_gap: float = param(
        "s", "probation: the longest time without a command that is not a trip", 1e-3, 0.01
    )

    def validate(self) -> None:
        if not self.slip_reapply < self.slip_hold < self.slip_dump:
            raise ConfigError("abs: need slip_reapply < slip_hold < slip_dump")


@dataclass(frozen=True)
class SensorParams:
    """Sensor models: noise (1 sigma), resolution, sample delay."""

    seed: int = param("-", "random seed of all sensor noise", 0, 2**31 - 1)
    pressure_noise: float = param("Pa", "master-cylinder pressure sensor noise", 0, 1e5)
    pressure_resolution: float = param("Pa", "pressure sensor quantisation step", 0, 1e5)
    angle_counts_per_rev: int = param("-", "motor angle sensor counts per revolution", 64, 2**20)
    current_noise: float = param("A", "phase-current measurement noise", 0, 10)
    current_resolution: float = param("A", "current quantisation step", 0, 1)
    travel_noise: float = param("m", "rod/pedal travel sensor noise", 0, 1e-3)
    pressure_offset: float = param("Pa", "master-cylinder pressure sensor offset", -5e5, 5e5)
    travel_offset: float = param("m", "rod travel sensor offset", -1e-3, 1e-3)
    wheel_speed_noise: float = param("rad/s", "wheel-speed sensor noise", 0, 1)
    accel_noise: float = param("m/s^2", "accelerometer noise", 0, 1)
    delay_samples: int = param("-", "booster sensor delay in 1 ms samples", 0, 10)
    radar_max_range: float = param("m", "radar maximum range", 20, 400)
    radar_range_noise: float = param("m", "radar range noise", 0, 5)
    radar_rate_noise: float = param("m/s", "radar range-rate noise", 0, 2)
    radar_dropout: float = param("-", "probability that a radar sample is missing", 0, 0.9)


@dataclass(frozen=True)
class SimParams:
    """Integrator and publishing rates."""

    step: float = param("s", "fixed step of drive, rod and hydraulics", 1e-6, 1e-3)
    vehicle_step: float = param(
        "s", "step of the vehicle/tyres (a whole number of steps)", 1e-6, 1e-2
    )
    state_period: float = param("s", "period of /ebooster/state, /plant/truth, /clock", 1e-4, 0.01)
    vehicle_period: float = param("s", "period of /vehicle/state", 1e-3, 0.1)
    radar_period: float = param("s", "period of /vehicle/radar", 1e-2, 0.5)

    def validate(self) -> None:
        for name in ("vehicle_step", "state_period", "vehicle_period", "radar_period"):
            n = getattr(self, name) / self.step
            if abs(n - round(n)) > 1e-6:
                raise ConfigError(f"sim.{name} must be a whole number of sim.step")


@dataclass(frozen=True)
class PlantParams:
    motor: MotorParams
    transmission: TransmissionParams
    pedal: PedalParams
    hydraulics: HydraulicParams
    brakes: BrakeParams
    vehicle: VehicleParams
    abs: AbsParams
    sensors: SensorParams
    sim: SimParams


@dataclass(frozen=True)
class PlantNodeOptions:
    """How the plant node runs a scenario (run mode, pacing, sim-time origin, outputs)."""

    scenario: str = param("-", "scenario name in config/scenarios, or a YAML path")
    real_time: bool = param("-", "pace sim time to the wall clock")
    real_time_factor: float = param("-", "sim seconds per wall second", 0.01, 100.0)
    exit_at_end: bool = param("-", "exit when the scenario's duration is reached")
    epoch: float = param(
        "s", "sim-time origin after the Unix epoch; 0: the wall clock at start", 0.0, 4.0e9
    )
    clock_period: float = param(
        "s",
        "real-time runs: /clock every this much sim time (lockstep: also when a peer is due)",
        1e-3,
        0.1,
    )
    stats_file: str = param(
        "-", "write the run's timing figures (state->command latency, late ticks) to this JSON"
    )
    lockstep_timeout: float = param(
        "s", "lockstep: wall time to wait for a peer before the run goes on without it", 0.1, 600.0
    )
