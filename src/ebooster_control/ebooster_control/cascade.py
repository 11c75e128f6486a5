"""Cascaded pressure-position controller of the booster (paper Fig. 4-6), one core object.

Stepped at the /ebooster/state rate (1 kHz) with the sensor sample; returns a frozen result.

    p_ref  = rate-limited target (ADAS request, driver's boost demand, hold), max of them
    y_ff   = PV^-1(p_ref + T_lead dp_ref/dt)                    PV curve feed-forward
    y_ref  = y_ff + PID_inc(p_ref - p_meas; gain kp C(p_ref))    eq. (1), scheduled by C = dy/dp
             (while the rod lags: I only, on the PV error at the measured travel)
    w_ref  = N [ k_y(p) (y_ref - y) + dy_ff/dt ]                 position P loop (+ speed ff)
    i_qref = PI_w(p)(w_ref - w)                                  speed PI loop, scheduled; w from
                                                                 the angle samples (loop_speed)
    i_qc1  = J_nom dw_ff/dt / K_t                                inertia compensation
    i_qef  = tanh(w_ref / w_eps) (F_c + mu_l p A) / (N K_t)       load-dependent friction comp.
    i_load = (p A + F_spring(y)) / (N K_t)                        hydraulic load compensation
    I*     = clamp(i_qc1 + i_qref + i_qef + i_load)

The PV curve is the nominal one (an end-of-line fit), adapted online to the car's: a scale
of the travel beyond the ports and an offset (``set_pv_model``; learned by
pv_adaptation.py in front of the cascade, monitor.supervised_step). The feed-forward leads
the reference by ``feedforward_lead`` (the sample I* waits before the drive applies it and
the rod's lag behind its reference): with an exact curve that lag is what is left of the
sine's error.

Gain scheduling: the pressure PID's output is travel, so its gain is scaled by the PV curve's
compliance dy/dp at the operating point (the hydraulic stiffness grows about tenfold from 2 to
100 bar), capped at ``max_compliance``; the position and speed loop gains follow tables over
pressure (``schedule_*``). Low-pressure chatter: near 0-3 bar the compliance is largest, so the
pressure sensor's noise and 12-bit steps (0.03 / 0.06 bar) would reach the current through the
whole cascade; the PID ignores errors within ``pressure_deadband`` (a band, not a hysteresis:
outside it the error counts from the band's edge, so there is no jump) and the compliance cap
bounds its gain there.
Every integrator has anti-windup (back-calculation in the PIs, the velocity form's clamp in the
PID). ``features`` switch each technique off for the baseline (plain cascaded PI: no
feed-forward, no friction/load/inertia compensation, no scheduling).

Modes: ABS active -> the booster holds its travel and freezes the pressure PID (the HCU
modulates; the booster must not fight it). Drive faulted -> zero current (the HCU backup
brakes). Released at rest -> a small negative current keeps the rod on its stop.

The step is compiled (cascade_kernel.py, numba: ~0.4 us; ~6 us through ``step`` from Python,
the records included; the pure-Python step it replaced took ~30 us). This module holds the
parameter sets, the input and output records and ``PressureController``, the object around
the kernel's arrays; ``interp`` is the tables' lookup on tuples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ebooster_common import tables
from ebooster_common.arrays import FloatSlot
from ebooster_common.paramspec import ConfigError, param
from ebooster_common.records import record
from ebooster_control import cascade_kernel as ck
from ebooster_control.cascade_kernel import DRIVE_FAULT as DRIVE_FAULT
from ebooster_control.cascade_kernel import DRIVE_OK as DRIVE_OK
from ebooster_control.cascade_kernel import DRIVE_WATCHDOG as DRIVE_WATCHDOG
from ebooster_control.cascade_kernel import MODE_ABS as MODE_ABS
from ebooster_control.cascade_kernel import MODE_ACTIVE as MODE_ACTIVE
from ebooster_control.cascade_kernel import MODE_BLENDED as MODE_BLENDED
from ebooster_control.cascade_kernel import MODE_FAULT as MODE_FAULT
from ebooster_control.cascade_kernel import MODE_HOLD as MODE_HOLD
from ebooster_control.cascade_kernel import MODE_IDLE as MODE_IDLE
from ebooster_control.cascade_kernel import MODE_PASSIVE as MODE_PASSIVE
from ebooster_control.cascade_kernel import TARGET_ACTIVE as TARGET_ACTIVE
from ebooster_control.cascade_kernel import TARGET_FALLBACK as TARGET_FALLBACK
from ebooster_control.cascade_kernel import TARGET_HOLD as TARGET_HOLD
from ebooster_control.cascade_kernel import TARGET_RELEASE as TARGET_RELEASE
from ebooster_control.pid import PI_INTEGRAL, PID_OUTPUT, IncrementalPid, PiController

#: Why a /ebooster/pressure_target is refused (the controller's ``rejected_target.<reason>``).
TARGET_REJECT_REASONS = ("non_finite", "negative", "mode")
#: The longest gap between two state samples that is stepped as it is [s]; a longer one, or a
#: stamp that does not advance, is stepped as one nominal sample (``sample_dt``).
MAX_SAMPLE_GAP = 0.05
NOMINAL_SAMPLE = 1e-3  # [s]


def target_rejection(pressure: float, mode: int) -> str | None:
    """Why a pressure target [Pa] with its ``mode`` is refused (one of
    ``TARGET_REJECT_REASONS``), None when it is taken (a target above ``pressure_max`` is
    taken and clamped by the step)."""
    if not math.isfinite(pressure):
        return "non_finite"
    if pressure < 0.0:
        return "negative"
    if mode not in (TARGET_RELEASE, TARGET_ACTIVE, TARGET_HOLD, TARGET_FALLBACK):
        return "mode"
    return None


def sample_dt(prev_ns: int | None, t_ns: int) -> tuple[float, bool]:
    """The step [s] for a state sample stamped ``t_ns`` after one stamped ``prev_ns`` (None:
    the first), and whether the stamps jumped (back, not at all, or by more than
    ``MAX_SAMPLE_GAP``): then one nominal sample is assumed."""
    if prev_ns is None:
        return NOMINAL_SAMPLE, False
    dt = (t_ns - prev_ns) * 1e-9
    if dt <= 0.0 or dt > MAX_SAMPLE_GAP:
        return NOMINAL_SAMPLE, True
    return dt, False


def interp(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    """Linear interpolation in the table ``xs`` -> ``ys``, held at the ends
    (``ebooster_common.tables.table``)."""
    return tables.table(np.array(xs + ys, dtype=np.float64), 0, len(xs), len(xs), x)


@dataclass(frozen=True)
class NominalModel:
    """The controller's own model of the booster (not the plant's truth)."""

    torque_constant: float = param("N m/A", "nominal K_t", 1e-3, 1.0)
    gear_ratio: float = param("-", "nominal gear ratio k_i", 1.0, 20.0)
    screw_lead: float = param("m", "nominal ball-screw lead", 1e-3, 0.05)
    rotor_inertia: float = param("kg m^2", "nominal rotor inertia", 1e-7, 1e-2)
    moving_mass: float = param("kg", "nominal moving mass", 0.0, 10.0)
    piston_area: float = param("m^2", "nominal master-cylinder piston area", 1e-5, 1e-2)
    coulomb_friction: float = param("N", "nominal load-free friction", 0.0, 500.0)
    load_friction: float = param("-", "nominal friction per N of rod load", 0.0, 0.5)
    static_friction: float = param(
        "N", "nominal load-free break-away friction (>= coulomb_friction)", 0.0, 500.0
    )
    stribeck_speed: float = param(
        "rad/s",
        "nominal Stribeck speed at the motor: below it the rod counts as at rest",
        0.1,
        100.0,
    )
    spring_rate: float = param("N/m", "nominal return-spring rate", 0.0, 1e5)
    spring_preload: float = param("N", "nominal return-spring preload", 0.0, 500.0)
    pv_travel: tuple[float, ...] = param("m", "nominal PV curve: rod travel points")
    pv_pressure: tuple[float, ...] = param("Pa", "nominal PV curve: pressure at each point")

    @property
    def ratio(self) -> float:
        return 2.0 * math.pi * self.gear_ratio / self.screw_lead

    def validate(self) -> None:
        if self.static_friction < self.coulomb_friction:
            raise ConfigError("nominal.static_friction must be >= coulomb_friction")
        if len(self.pv_travel) != len(self.pv_pressure) or len(self.pv_travel) < 3:
            raise ConfigError("nominal.pv_travel and pv_pressure need the same length, >= 3")
        if any(b <= a for a, b in zip(self.pv_pressure, self.pv_pressure[1:])) or any(
            b <= a for a, b in zip(self.pv_travel, self.pv_travel[1:])
        ):
            raise ConfigError("nominal PV curve must increase strictly in travel and pressure")


@dataclass(frozen=True)
class Gains:
    pressure_kp: float = param("-", "pressure PID gain (travel per compliance x error)", 0, 10)
    pressure_ti: float = param("s", "pressure PID integral time T_i", 1e-3, 10)
    pressure_td: float = param("s", "pressure PID derivative time T_d", 0, 1)
    pressure_trim: float = param("m", "largest travel correction of the PID", 0, 0.02)
    pressure_deadband: float = param(
        "Pa", "pressure error the PID ignores (sensor noise and quantisation)", 0, 1e5
    )
    pv_adaptation: float = param(
        "-",
        "integral gain on the PV model's error at the measured travel while the rod lags "
        "(per unit of the PID's integral gain)",
        0,
        10,
    )
    estimate_time_constant: float = param(
        "s",
        "slow time constant of the fused pressure estimate's residual (pressure_estimate.py; "
        "0: the loop feeds back the sensor alone)",
        0,
        1,
    )
    estimate_band: float = param(
        "Pa", "innovation of the fused estimate beyond which its residual follows fast", 1e2, 1e6
    )
    estimate_current_margin: float = param(
        "Pa", "the current's tolerance outside its friction band (estimate's confidence)", 0, 1e7
    )
    feedforward_lead: float = param(
        "s", "the feed-forward travel leads the pressure reference by this", 0, 0.02
    )
    max_compliance: float = param(
        "m/Pa", "cap of the scheduled compliance dy/dp (soft low-pressure end)", 1e-12, 1e-6
    )
    baseline_compliance_pressure: float = param(
        "Pa", "fixed compliance point w/o scheduling", 0, 2e7
    )
    position_kp: float = param("1/s", "position loop gain k_y", 0, 1000)
    position_band: float = param(
        "m",
        "travel error the position loop ignores while the rod is at rest (hysteresis)",
        0,
        1e-4,
    )
    speed_kp: float = param("A s/rad", "speed PI gain", 0, 10)
    speed_ki: float = param("A/rad", "speed PI integral gain", 0, 1000)
    tracking_time: float = param("s", "anti-windup tracking time of the speed PI", 1e-4, 1)
    schedule_pressure: tuple[float, ...] = param("Pa", "gain-schedule points")
    schedule_position: tuple[float, ...] = param("-", "position gain scale at each point")
    schedule_speed: tuple[float, ...] = param("-", "speed gain scale at each point")

    def validate(self) -> None:
        n = len(self.schedule_pressure)
        if len(self.schedule_position) != n or len(self.schedule_speed) != n:
            raise ConfigError("gains.schedule_* must have the same length")
        sp = self.schedule_pressure
        if any(b <= a for a, b in zip(sp, sp[1:])):
            raise ConfigError(f"gains.schedule_pressure must increase strictly, got {list(sp)}")


@dataclass(frozen=True)
class Limits:
    current: float = param("A", "I* limit (below the drive's own)", 1, 500)
    speed: float = param("rad/s", "motor speed reference limit", 1, 2000)
    acceleration: float = param(
        "rad/s^2", "motor acceleration of the feed-forward trajectory", 100, 1e6
    )
    port_travel: float = param("m", "travel until the MC compensation ports are shut", 0, 0.005)
    approach_time: float = param(
        "s",
        "the feed-forward trajectory's speed is at most abs(goal - travel) / this (0: off)",
        0,
        0.05,
    )
    approach_ramp: float = param(
        "Pa/s", "request ramps faster than this add their own speed to approach_time's", 0, 1e9
    )
    port_speed: float = param(
        "rad/s", "feed-forward speed limit until port_travel (after a take-over)", 1, 2000
    )
    build_port_speed: float = param(
        "rad/s", "feed-forward speed limit until port_travel in a build", 1, 2000
    )
    build_acceleration: float = param(
        "rad/s^2", "feed-forward trajectory speeding up to a higher pressure", 100, 1e6
    )
    port_open_travel: float = param(
        "m", "travel the ports are wide open to (fast before it, port_speed from it on)", 0, 0.005
    )
    pressure_max: float = param("Pa", "largest pressure the controller will target", 1e5, 3e7)
    pressure_rate_up: float = param("Pa/s", "pressure reference rise rate limit", 1e5, 1e9)
    pressure_rate_down: float = param("Pa/s", "pressure reference fall rate limit", 1e5, 1e9)
    rest_current: float = param("A", "current holding the rod on its rest stop", 0, 20)
    rest_travel: float = param("m", "travel below which the released rod is at rest", 0, 0.005)
    friction_speed: float = param("rad/s", "speed scale of the friction-comp sign", 0.1, 100)
    breakaway_speed: float = param(
        "rad/s", "speed-reference scale of the friction-comp sign at rest (break-away)", 0.1, 100
    )
    reference_time_constant: float = param("s", "low-pass of the pressure request", 1e-4, 1.0)
    target_hold_max: float = param(
        "s", "longest hold of the request that is extrapolated (stream period; 0: off)", 0, 0.1
    )

    def validate(self) -> None:
        if self.port_open_travel > self.port_travel:
            raise ConfigError("limits.port_open_travel must not exceed limits.port_travel")


@dataclass(frozen=True)
class Features:
    feedforward: bool = param("-", "PV-curve position feed-forward and speed feed-forward")
    friction_compensation: bool = param("-", "load-dependent friction compensation i_qef")
    load_compensation: bool = param("-", "hydraulic load compensation")
    inertia_compensation: bool = param("-", "inertia compensation i_qc1")
    gain_scheduling: bool = param("-", "gain scheduling over pressure")


@dataclass(frozen=True)
class Passive:
    """Passive braking: the booster keeps the input rod's travel relative to the servo body
    (the reaction disc's deflection) at ``relative_travel_target``; the boost ratio is then
    set by the disc's area ratio, as in an iBooster-type EBB."""

    pedal_threshold: float = param("m", "pedal travel that starts passive braking", 0, 0.02)
    relative_travel_gain: float = param(
        "Pa/m", "pressure demand per m of relative travel", 0, 1e11
    )
    relative_travel_target: float = param("m", "relative travel held while boosting", 0, 0.005)


@dataclass(frozen=True)
class ControllerParams:
    nominal: NominalModel
    gains: Gains
    limits: Limits
    features: Features
    passive: Passive


@dataclass(frozen=True)
class ControllerInput:
    target_pressure: float  # [Pa]
    target_mode: int  # PressureTarget.MODE_*
    mc_pressure: float  # sensor [Pa]
    motor_angle: float  # sensor [rad]
    motor_speed: float  # sensor [rad/s]
    pedal_travel: float  # sensor [m]
    rod_travel: float  # sensor [m]
    abs_active: bool
    drive_state: int


@dataclass(frozen=True)
class ControllerOutput:
    current_ref: float
    current_inertia: float
    current_feedback: float
    current_friction: float
    current_load: float
    pressure_ref: float
    position_ref: float
    position_ff: float
    speed_ref: float
    mode: int
    saturated: bool
    fault: str


class PressureController:
    """The cascade (module docstring) as an object: ``step`` runs the compiled
    ``cascade_kernel.controller_step`` on this object's arrays, the state ``s`` (``S_*``, the
    PID's and the speed PI's arrays inside it: ``pid``, ``speed_pi``), the parameters ``pa``
    (``P_*``, from ``configure``) and the output ``o`` (``O_*``), and returns the output as a
    ``ControllerOutput``. A compiled loop may step the same arrays (the offline runner)."""

    p_ref = FloatSlot("s", ck.S_P_REF, "rate-limited pressure reference [Pa]")
    pv_scale = FloatSlot("s", ck.S_PV_SCALE, "the PV model's travel scale [-] (set_pv_model)")
    pv_offset = FloatSlot("s", ck.S_PV_OFFSET, "the PV model's travel offset [m] (set_pv_model)")
    travel_offset = FloatSlot(
        "s",
        ck.S_TRAVEL_OFFSET,
        "travel offset of the PV curve [m], <= 0: the fluid an HCU backup phase left in the "
        "circuit (the plausibility monitor learns it after the take-over, monitor.py)",
    )

    def __init__(self, p: ControllerParams) -> None:
        self.s = np.zeros(ck.S_N)
        self.s[ck.S_PV_SCALE] = 1.0  # the nominal PV curve until set_pv_model
        self.s[ck.S_ANGLE_PREV] = math.nan  # no angle sample yet (cascade_kernel.loop_speed)
        self.o = np.zeros(ck.O_N)
        self._last: ControllerOutput | None = None
        self._last_step = 0.0  # o[O_STEP] of ``_last``
        self.configure(p)
        # Load (first time: compile) the kernels now, not at the first sample: a step and the
        # model's updates on copies of the arrays.
        s, o = self.s.copy(), self.o.copy()
        ck.controller_step(s, self.pa, 1e-3, 0.0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0, o)
        ck.set_travel_offset(s, self.pa, 0.0, False)
        ck.set_pv_model(s, self.pa, 1.0, 0.0)
        ck.travel_for(s, self.pa, 0.0)
        ck.pressure_for(s, self.pa, 0.0)

    def configure(self, p: ControllerParams) -> None:
        """Swap in a (validated) parameter set; loop states are kept."""
        self.p = p
        n, g, lim, feat, pas = p.nominal, p.gains, p.limits, p.features, p.passive
        self.n = n.ratio
        self.j_eq = n.rotor_inertia + n.moving_mass / self.n**2  # at the motor [kg m^2]
        # With feed-forward the PID only trims the travel; without (baseline) it is all of it.
        lo, hi = (
            (-g.pressure_trim, g.pressure_trim) if feat.feedforward else (0.0, n.pv_travel[-1])
        )
        s = self.s
        self.pid = IncrementalPid(
            g.pressure_kp,
            g.pressure_ti,
            g.pressure_td,
            lo,
            hi,
            output=min(max(s.item(ck.S_PID + PID_OUTPUT), lo), hi),
            array=s[ck.S_PID : ck.S_PI],
        )
        self.speed_pi = PiController(
            g.speed_kp,
            g.speed_ki,
            -lim.current,
            lim.current,
            g.tracking_time,
            integral=s.item(ck.S_PI + PI_INTEGRAL),
            array=s[ck.S_PI : ck.S_EST],
        )
        pa = np.zeros(ck.params_size(len(n.pv_travel), len(g.schedule_pressure)))
        pa[ck.P_RATIO], pa[ck.P_J_EQ], pa[ck.P_KT] = self.n, self.j_eq, n.torque_constant
        pa[ck.P_AREA], pa[ck.P_COULOMB] = n.piston_area, n.coulomb_friction
        pa[ck.P_LOAD_FRICTION], pa[ck.P_SPRING_RATE] = n.load_friction, n.spring_rate
        pa[ck.P_PRELOAD], pa[ck.P_DEADBAND] = n.spring_preload, g.pressure_deadband
        pa[ck.P_PV_ADAPTATION], pa[ck.P_MAX_COMPLIANCE] = g.pv_adaptation, g.max_compliance
        pa[ck.P_BASELINE_PT], pa[ck.P_POSITION_KP] = g.baseline_compliance_pressure, g.position_kp
        pa[ck.P_CURRENT], pa[ck.P_SPEED] = lim.current, lim.speed
        pa[ck.P_ACCELERATION], pa[ck.P_PORT_TRAVEL] = lim.acceleration, lim.port_travel
        pa[ck.P_PORT_SPEED], pa[ck.P_BUILD_ACC] = lim.port_speed, lim.build_acceleration
        pa[ck.P_PORT_OPEN], pa[ck.P_PRESSURE_MAX] = lim.port_open_travel, lim.pressure_max
        pa[ck.P_RATE_UP], pa[ck.P_RATE_DOWN] = lim.pressure_rate_up, lim.pressure_rate_down
        pa[ck.P_REST_CURRENT], pa[ck.P_REST_TRAVEL] = lim.rest_current, lim.rest_travel
        pa[ck.P_FRICTION_SPEED], pa[ck.P_REF_TAU] = lim.friction_speed, lim.reference_time_constant
        pa[ck.P_HOLD_MAX] = lim.target_hold_max
        pa[ck.P_STATIC], pa[ck.P_STRIBECK_SPEED] = n.static_friction, n.stribeck_speed
        pa[ck.P_BREAKAWAY_SPEED] = lim.breakaway_speed
        pa[ck.P_BUILD_PORT_SPEED] = lim.build_port_speed
        pa[ck.P_FEEDFORWARD], pa[ck.P_FRICTION_COMP] = feat.feedforward, feat.friction_compensation
        pa[ck.P_LOAD_COMP], pa[ck.P_INERTIA_COMP] = (
            feat.load_compensation,
            feat.inertia_compensation,
        )
        pa[ck.P_SCHEDULING] = feat.gain_scheduling
        pa[ck.P_PEDAL_THRESHOLD] = pas.pedal_threshold
        pa[ck.P_RELATIVE_GAIN] = pas.relative_travel_gain
        pa[ck.P_RELATIVE_TARGET] = pas.relative_travel_target
        pa[ck.P_FEEDFORWARD_LEAD] = g.feedforward_lead
        pa[ck.P_ESTIMATE_TAU], pa[ck.P_ESTIMATE_BAND] = g.estimate_time_constant, g.estimate_band
        pa[ck.P_ESTIMATE_MARGIN] = g.estimate_current_margin
        pa[ck.P_POSITION_BAND] = g.position_band
        pa[ck.P_APPROACH_TIME], pa[ck.P_APPROACH_RAMP] = lim.approach_time, lim.approach_ramp
        pa[ck.P_PV_N], pa[ck.P_SCHEDULE_N] = len(n.pv_travel), len(g.schedule_pressure)
        pa[ck.P_TABLES :] = (
            n.pv_travel
            + n.pv_pressure
            + g.schedule_pressure
            + g.schedule_position
            + g.schedule_speed
        )
        self.pa = pa

    # --- the PV model: the nominal curve, adapted --------------------------------------------
    def travel_for(self, pressure: float) -> float:
        """Travel [m] of the adapted PV curve at ``pressure`` [Pa] (``pv_travel``)."""
        return ck.travel_for(self.s, self.pa, float(pressure))

    def pressure_for(self, travel: float) -> float:
        """Pressure [Pa] of the adapted PV curve at ``travel`` [m] (``pv_pressure``)."""
        return ck.pressure_for(self.s, self.pa, float(travel))

    def set_pv_model(self, scale: float, offset: float) -> None:
        """Use the PV model (``scale`` [-], ``offset`` [m]) from now on, bumpless: the travel
        reference keeps its value, the model's change at the reference pressure moves from
        the trim into the feed-forward (its trajectory shifts with it)."""
        if not (math.isfinite(scale) and math.isfinite(offset)) or scale <= 0.0:
            raise ValueError(f"PV model needs a finite scale > 0 and offset: {scale}, {offset}")
        ck.set_pv_model(self.s, self.pa, float(scale), float(offset))

    # --- the step -----------------------------------------------------------------------------
    def step(self, dt: float, u: ControllerInput) -> ControllerOutput:
        if dt < 0.0:
            raise ValueError(f"dt must be >= 0, got {dt}")
        if dt == 0.0 and self._last is not None:
            return self.last_output()
        ck.controller_step(
            self.s,
            self.pa,
            float(dt),
            float(u.target_pressure),
            int(u.target_mode),
            float(u.mc_pressure),
            float(u.motor_angle),
            float(u.motor_speed),
            float(u.pedal_travel),
            float(u.rod_travel),
            bool(u.abs_active),
            int(u.drive_state),
            self.o,
        )
        return self.last_output()

    def last_output(self) -> ControllerOutput:
        """The output of the last step (``o``, whoever stepped the arrays)."""
        o = self.o.tolist()
        if self._last is None or o[ck.O_STEP] != self._last_step:
            code = int(o[ck.O_FAULT])
            why = ""
            if code == ck.FAULT_DRIVE:
                why = "motor drive faulted: HCU backup brakes"
            elif code < 0:
                bad = [k for i, k in enumerate(ck.INPUT_NAMES) if (-code - 1) >> i & 1]
                why = f"non-finite or out-of-range input: {', '.join(bad)}"
            self._last = record(
                ControllerOutput,
                current_ref=o[ck.O_CURRENT_REF],
                current_inertia=o[ck.O_CURRENT_INERTIA],
                current_feedback=o[ck.O_CURRENT_FEEDBACK],
                current_friction=o[ck.O_CURRENT_FRICTION],
                current_load=o[ck.O_CURRENT_LOAD],
                pressure_ref=o[ck.O_PRESSURE_REF],
                position_ref=o[ck.O_POSITION_REF],
                position_ff=o[ck.O_POSITION_FF],
                speed_ref=o[ck.O_SPEED_REF],
                mode=int(o[ck.O_MODE]),
                saturated=o[ck.O_SATURATED] != 0.0,
                fault=why,
            )
            self._last_step = o[ck.O_STEP]
        return self._last

    def take_over(self, pressure: float) -> None:
        """Bumpless take-over from the HCU backup, which brakes the pressure target while the
        drive is off: the reference starts where the backup holds the wheels, ``pressure``
        [Pa], instead of rising from zero (the rod would then meet wheels already at the
        target and feed-forward past it). Until the travel offset is learned
        (``set_travel_offset``) the feed-forward alone places the rod: the trim is held at
        zero (what it would learn on the way, through the ports, does not hold against wheels
        the backup filled); once the rod is on a goal with a learned offset, the PID acts
        (an offset left by an earlier hand-back may be too large for this one). While the
        drive is still off, the step starts the feed-forward trajectory at the rod's travel
        and speed and the speed PI unwound (bumpless: after a short gap the rod is still far
        forward, and a trajectory from zero travel drove it back at full speed first)."""
        p = min(max(pressure, 0.0), self.p.limits.pressure_max)
        self.s[ck.S_P_REF] = self.s[ck.S_P_FILT] = p
        self.s[ck.S_TAKEOVER] = 1.0

    def set_travel_offset(self, offset: float, learning: bool) -> None:
        """The PV curve's travel offset [m] (``travel_offset``); ``learning``: the take-over
        is still learning it. It grows after a take-over once the rod has met the wheels the
        backup filled (more fluid in the circuit than the PV curve has at that travel); a
        feed-forward trajectory then past the new goal stops at it (braking down at the
        trajectory's acceleration limit would push the pressure past the target), without an
        inertia term for the stop. When the take-over ends (``learning`` False) the
        trajectory starts at rest on the final goal and the pressure PID's first step has no
        P or D kick (cascade_kernel.set_travel_offset)."""
        ck.set_travel_offset(self.s, self.pa, float(offset), bool(learning))
