"""Cascaded pressure-position controller of the booster (paper Fig. 4-6), one core object.

Stepped at the /ebooster/state rate (1 kHz) with the sensor sample; returns a frozen result.

    p_ref  = rate-limited target (ADAS request, driver's boost demand, hold), max of them
    y_ff   = PV_nom^-1(p_ref)                                   nominal PV curve, feed-forward
    y_ref  = y_ff + PID_inc(p_ref - p_meas; gain kp C(p_ref))    eq. (1), scheduled by C = dy/dp
             (while the rod lags: I only, on the PV error at the measured travel)
    w_ref  = N [ k_y(p) (y_ref - y) + dy_ff/dt ]                 position P loop (+ speed ff)
    i_qref = PI_w(p)(w_ref - w)                                  speed PI loop, scheduled
    i_qc1  = J_nom dw_ff/dt / K_t                                inertia compensation
    i_qef  = tanh(w_ref / w_eps) (F_c + mu_l p A) / (N K_t)       load-dependent friction comp.
    i_load = (p A + F_spring(y)) / (N K_t)                        hydraulic load compensation
    I*     = clamp(i_qc1 + i_qref + i_qef + i_load)

Gain scheduling: the pressure PID's output is travel, so its gain is scaled by the nominal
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
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

from ebooster_common.paramspec import ConfigError, param
from ebooster_control.pid import IncrementalPid, PiController, profile_step, rate_limit


def interp(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    """Linear interpolation, held at the ends (scalar np.interp costs ~10x more)."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect_right(xs, x) - 1
    return ys[i] + (ys[i + 1] - ys[i]) * (x - xs[i]) / (xs[i + 1] - xs[i])


MODE_IDLE, MODE_ACTIVE, MODE_PASSIVE, MODE_BLENDED, MODE_ABS, MODE_HOLD, MODE_FAULT = range(7)
TARGET_RELEASE, TARGET_ACTIVE, TARGET_HOLD, TARGET_FALLBACK = range(4)
DRIVE_OK, DRIVE_WATCHDOG, DRIVE_FAULT = 0, 1, 2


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
    spring_rate: float = param("N/m", "nominal return-spring rate", 0.0, 1e5)
    spring_preload: float = param("N", "nominal return-spring preload", 0.0, 500.0)
    pv_travel: tuple[float, ...] = param("m", "nominal PV curve: rod travel points")
    pv_pressure: tuple[float, ...] = param("Pa", "nominal PV curve: pressure at each point")

    @property
    def ratio(self) -> float:
        return 2.0 * math.pi * self.gear_ratio / self.screw_lead

    def validate(self) -> None:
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
    max_compliance: float = param(
        "m/Pa", "cap of the scheduled compliance dy/dp (soft low-pressure end)", 1e-12, 1e-6
    )
    baseline_compliance_pressure: float = param(
        "Pa", "fixed compliance point w/o scheduling", 0, 2e7
    )
    position_kp: float = param("1/s", "position loop gain k_y", 0, 1000)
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


@dataclass(frozen=True)
class Limits:
    current: float = param("A", "I* limit (below the drive's own)", 1, 500)
    speed: float = param("rad/s", "motor speed reference limit", 1, 2000)
    acceleration: float = param(
        "rad/s^2", "motor acceleration of the feed-forward trajectory", 100, 1e6
    )
    port_travel: float = param("m", "travel until the MC compensation ports are shut", 0, 0.005)
    port_speed: float = param("rad/s", "feed-forward speed limit until port_travel", 1, 2000)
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
    reference_time_constant: float = param("s", "low-pass of the pressure request", 1e-4, 1.0)
    target_hold_max: float = param(
        "s", "longest hold of the request that is extrapolated (stream period; 0: off)", 0, 0.1
    )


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
    def __init__(self, p: ControllerParams) -> None:
        self.configure(p)
        self.p_ref = 0.0
        self._p_filt = 0.0
        # The request stream's last value [Pa], its last change [Pa], the time since then [s],
        # and the extrapolation (rate [Pa/s], horizon [s]) of ``_extrapolate``.
        self._req, self._req_inc, self._req_age = 0.0, 0.0, 0.0
        self._req_rate, self._req_horizon = 0.0, 0.0
        self._y_ff_prev = 0.0
        self._v_ff = 0.0  # rod speed of the feed-forward trajectory [m/s]
        self._w_ff = 0.0
        self._alpha_ff = 0.0
        self._y_hold: float | None = None
        self._last: ControllerOutput | None = None
        # Travel offset of the PV curve [m], <= 0: the fluid an HCU backup phase left in the
        # circuit (the plausibility monitor learns it after the take-over, monitor.py).
        self.travel_offset = 0.0
        self._takeover = False  # from take_over() until the travel offset is learned

    def configure(self, p: ControllerParams) -> None:
        """Swap in a (validated) parameter set; loop states are kept."""
        self.p = p
        n = p.nominal
        self.n = n.ratio
        self.j_eq = n.rotor_inertia + n.moving_mass / self.n**2  # at the motor [kg m^2]
        self._pv_y = n.pv_travel
        self._pv_p = n.pv_pressure
        g, lim = p.gains, p.limits
        old = getattr(self, "pid", None)
        old_pi = getattr(self, "speed_pi", None)
        # With feed-forward the PID only trims the travel; without (baseline) it is all of it.
        lo, hi = (
            (-g.pressure_trim, g.pressure_trim)
            if p.features.feedforward
            else (0.0, n.pv_travel[-1])
        )
        self.pid = IncrementalPid(g.pressure_kp, g.pressure_ti, g.pressure_td, lo, hi)
        self.speed_pi = PiController(
            g.speed_kp, g.speed_ki, -lim.current, lim.current, g.tracking_time
        )
        if old is not None and old_pi is not None:
            self.pid.output = min(max(old.output, lo), hi)
            self.speed_pi.integral = old_pi.integral

    # --- nominal model ------------------------------------------------------------------------
    def travel_for(self, pressure: float) -> float:
        return interp(pressure, self._pv_p, self._pv_y)

    def pressure_for(self, travel: float) -> float:
        return interp(travel, self._pv_y, self._pv_p)

    def compliance(self, pressure: float) -> float:
        """dy/dp of the nominal PV curve at ``pressure`` [m/Pa] (piecewise linear)."""
        i = min(max(bisect_right(self._pv_p, pressure) - 1, 0), len(self._pv_p) - 2)
        return (self._pv_y[i + 1] - self._pv_y[i]) / (self._pv_p[i + 1] - self._pv_p[i])

    def driver_demand(self, pedal_travel: float, rod_travel: float, p_meas: float) -> float:
        """Pressure the driver asks for through the reaction disc [Pa]."""
        pas = self.p.passive
        if pedal_travel <= pas.pedal_threshold:
            return 0.0
        rel = pedal_travel - rod_travel - pas.relative_travel_target
        return max(0.0, p_meas + pas.relative_travel_gain * rel)

    def _extrapolate(self, dt: float, p: float) -> float:
        """The ADAS request [Pa] between the samples of its stream (100 Hz from the inverse
        model, held here for 10 ms): a staircase would make the feed-forward trajectory
        start and stop every sample (I* chatter) and lags by half a period. When the request
        changes after a hold of at most ``target_hold_max`` and by at most twice its previous
        change in the same direction (a ramp or a sine, not a step), it is continued at the
        rate of that change for as long as the hold was (one first-order-hold extrapolation);
        when no change follows within 1.5 holds, the stream has stopped and the request is
        taken as it is again. Steps, the first change and slow streams pass unchanged."""
        self._req_age += dt
        if p != self._req:
            inc = p - self._req
            ramp = (
                self._req_age <= self.p.limits.target_hold_max
                and inc * self._req_inc > 0.0
                and abs(inc) <= 2.0 * abs(self._req_inc)
            )
            self._req_rate = inc / self._req_age if ramp else 0.0
            self._req_horizon = self._req_age
            self._req, self._req_inc, self._req_age = p, inc, 0.0
        if self._req_age > 1.5 * self._req_horizon:
            return p
        return max(0.0, p + self._req_rate * min(self._req_age, self._req_horizon))

    def _outside_deadband(self, e: float) -> float:
        """The pressure error beyond +-``pressure_deadband``, counted from its edge [Pa]."""
        band = self.p.gains.pressure_deadband
        return e - min(max(e, -band), band)

    def _schedule(self, pressure: float) -> tuple[float, float]:
        g = self.p.gains
        if not self.p.features.gain_scheduling:
            return 1.0, 1.0
        sp = g.schedule_pressure
        return interp(pressure, sp, g.schedule_position), interp(pressure, sp, g.schedule_speed)

    # --- the step -----------------------------------------------------------------------------
    def step(self, dt: float, u: ControllerInput) -> ControllerOutput:
        if dt < 0.0:
            raise ValueError(f"dt must be >= 0, got {dt}")
        if dt == 0.0 and self._last is not None:
            return self._last
        feat, lim, g, nom = self.p.features, self.p.limits, self.p.gains, self.p.nominal
        bad = [
            k
            for k, v in (
                ("target_pressure", u.target_pressure),
                ("mc_pressure", u.mc_pressure),
                ("motor_angle", u.motor_angle),
                ("motor_speed", u.motor_speed),
                ("pedal_travel", u.pedal_travel),
                ("rod_travel", u.rod_travel),
            )
            if not math.isfinite(v)
        ]
        if bad:
            return self._fault(f"non-finite input: {', '.join(bad)}")
        if u.drive_state == DRIVE_FAULT:
            return self._fault("motor drive faulted: HCU backup brakes")
        y = u.motor_angle / self.n
        w = u.motor_speed
        p_meas = u.mc_pressure
        # Requests: ADAS target, driver's boost demand; the stronger wins (driver override).
        p_adas = (
            0.0 if u.target_mode == TARGET_RELEASE else min(u.target_pressure, lim.pressure_max)
        )
        p_drv = min(
            self.driver_demand(u.pedal_travel, u.rod_travel, u.mc_pressure), lim.pressure_max
        )
        p_target = max(self._extrapolate(dt, p_adas), p_drv, 0.0)
        if p_drv > 0.0 and p_adas > 0.0:
            mode = MODE_BLENDED
        elif p_drv > 0.0:
            mode = MODE_PASSIVE
        elif u.target_mode == TARGET_HOLD and p_adas > 0.0:
            mode = MODE_HOLD
        elif p_adas > 0.0:
            mode = MODE_ACTIVE
        else:
            mode = MODE_IDLE
        # Optional smoothing of the request before rate limiting (``reference_time_constant``;
        # the feed-forward trajectory below already bounds speed and acceleration, so the
        # shipped configuration uses one sample: every millisecond of lag costs tracking).
        self._p_filt += min(1.0, dt / lim.reference_time_constant) * (p_target - self._p_filt)
        self.p_ref = rate_limit(
            self.p_ref, self._p_filt, lim.pressure_rate_up, lim.pressure_rate_down, dt
        )
        p_ref = self.p_ref
        if mode == MODE_IDLE and p_ref <= 0.0 and y < lim.rest_travel:
            # Released and at rest: hold the rod on its stop, keep the loops unwound.
            self.pid.reset()
            self.speed_pi.reset()
            self._y_ff_prev = self._v_ff = self._w_ff = self._alpha_ff = 0.0
            self._y_hold = None
            i = -lim.rest_current
            return self._out(i, 0.0, i, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, MODE_IDLE, False, "")
        # Pressure -> position.
        # Feed-forward travel: a trajectory the rod can follow (90 % of the speed limit, the
        # acceleration limit), so the speed feed-forward and the inertia term stay bounded.
        y_ff = 0.0
        v_new = 0.0
        if feat.feedforward:
            v_ff = 0.9 * lim.speed / self.n
            # No request: retract to the rest stop (the ports open, the wheels release).
            # With fluid left by the HCU backup (travel_offset < 0) the same pressure needs
            # less travel; never behind the ports while braking (they would vent the wheels).
            y_goal = (
                max(self.travel_for(p_ref) + self.travel_offset, self._pv_y[0])
                if p_ref > 0.0
                else 0.0
            )
            # Through the compensation ports slowly: a fast approach traps extra fluid in the
            # circuits (the ports throttle it), which then shows as overshoot.
            # Wide open (up to port_open_travel) they vent the fluid at any speed, and it flows
            # back out of the wheels once the rod slows: fast there, braking so that it is at
            # port_speed by port_open_travel.
            # Not after a take-over from the HCU backup (wheels it filled, fluid it left in the
            # circuit): the rod meets them on the way, slow (hand-back overshoot).
            fast = not self._takeover and self.travel_offset >= 0.0
            if self._y_ff_prev < lim.port_travel and y_goal > self._y_ff_prev:
                v_port = lim.port_speed / self.n
                to_window = max(lim.port_open_travel - self._y_ff_prev, 0.0) if fast else 0.0
                v_ff = min(
                    v_ff, math.sqrt(v_port**2 + 2.0 * lim.acceleration / self.n * to_window)
                )
            y_ff, v_new = profile_step(
                self._y_ff_prev,
                self._v_ff,
                y_goal,
                v_ff,
                lim.acceleration / self.n,
                dt,
                (lim.build_acceleration if fast else lim.acceleration) / self.n,
            )
            # The pressure the nominal model expects at the feed-forward travel: comparing the
            # sensor with it (not with the step) makes the PID see model error, not lag.
            if abs(y_goal - y_ff) > 1e-9:
                p_ref = self.pressure_for(y_ff - self.travel_offset)
        c_pt = p_ref if feat.gain_scheduling else g.baseline_compliance_pressure
        comp = self.compliance(c_pt)
        if u.abs_active:
            mode = MODE_ABS
            if self._y_hold is None:
                self._y_hold = y
            # Hold the travel, but follow a falling request down (release is always allowed).
            y_ref = min(self._y_hold, y_ff + self.pid.output)
            y_ff = min(y_ff, self._y_hold)
        else:
            self._y_hold = None
            # Conditional integration: while the rod lags its reference the pressure error
            # says nothing about the model, so the PID's P term is held. While the rod is
            # behind a reference it moves to (a build), the integral learns the PV curve's
            # offset where the rod really is instead: the pressure the trimmed nominal curve
            # gives at the measured travel minus the measured one (a softer or stiffer plant
            # is corrected during the build, not after it). Past its reference (overshoot,
            # release) nothing is learned.
            lag = y_ff + self.pid.output - y
            lagging = feat.feedforward and abs(lag) > 3e-4
            if self._takeover:  # the feed-forward alone places the rod (take_over)
                self.pid.output = 0.0
                lagging = True
            e_p = self._outside_deadband(p_ref - p_meas)
            e_y = 0.0
            if lagging and lag > 0.0:
                e_y = self._outside_deadband(
                    self.pressure_for(y - self.pid.output - self.travel_offset) - p_meas
                )
            # The compliance schedules the gain, not the error: in the velocity form a
            # scaled error would kick the output by (C(n) - C(n-1)) e each time the
            # operating point crosses a PV segment (a step of C, up to +0.8 mm).
            trim = self.pid.step(
                dt, e_p, min(comp, g.max_compliance), lagging, g.pv_adaptation * e_y
            )
            y_ref = y_ff + trim
        # With backup fluid in the circuit the ports vent it: not behind them while braking.
        y_min = self._pv_y[0] if self.travel_offset < 0.0 and self.p_ref > 0.0 else 0.0
        y_ref = min(max(y_ref, y_min), nom.pv_travel[-1])
        # Position -> speed (P with speed feed-forward from the feed-forward travel).
        ky_scale, kw_scale = self._schedule(p_ref)
        w_ff_new = self.n * (y_ff - self._y_ff_prev) / dt if feat.feedforward else 0.0
        self._y_ff_prev = y_ff
        self._v_ff = v_new
        a_ff = (w_ff_new - self._w_ff) / dt
        self._alpha_ff += min(1.0, dt / 0.005) * (a_ff - self._alpha_ff)
        self._w_ff = w_ff_new
        w_ref = self.n * g.position_kp * ky_scale * (y_ref - y) + w_ff_new
        w_ref = min(max(w_ref, -lim.speed), lim.speed)
        # Compensations.
        kt_n = nom.torque_constant * self.n
        load_force = max(p_meas, 0.0) * nom.piston_area
        i_load = 0.0
        if feat.load_compensation:
            i_load = (load_force + nom.spring_preload + nom.spring_rate * y) / kt_n
        i_fric = 0.0
        if feat.friction_compensation:
            i_fric = (
                math.tanh(w_ref / lim.friction_speed)
                * (nom.coulomb_friction + nom.load_friction * load_force)
                / kt_n
            )
        i_in = (
            self.j_eq * self._alpha_ff / nom.torque_constant if feat.inertia_compensation else 0.0
        )
        ff = i_load + i_fric + i_in
        # Speed -> current: the PI sees the saturation of the total I* (anti-windup).
        self.speed_pi.lo, self.speed_pi.hi = -lim.current, lim.current
        total = self.speed_pi.step(dt, w_ref - w, kw_scale, ff)
        i_fb = total - ff
        return self._out(
            total,
            i_in,
            i_fb,
            i_fric,
            i_load,
            p_ref,
            y_ref,
            y_ff,
            w_ref,
            mode,
            self.speed_pi.saturated,
            "",
        )

    def take_over(self, pressure: float) -> None:
        """Bumpless take-over from the HCU backup, which brakes the pressure target while the
        drive is off: the reference starts where the backup holds the wheels, ``pressure``
        [Pa], instead of rising from zero (the rod would then meet wheels already at the
        target and feed-forward past it). Until the travel offset is learned
        (``set_travel_offset``) the feed-forward alone places the rod: the trim is held at
        zero (what it would learn on the way, through the ports, does not hold against wheels
        the backup filled)."""
        self.p_ref = self._p_filt = min(max(pressure, 0.0), self.p.limits.pressure_max)
        self._takeover = True

    def set_travel_offset(self, offset: float, learning: bool) -> None:
        """The PV curve's travel offset [m] (``travel_offset``); ``learning``: the take-over
        is still learning it. It grows after a take-over once the rod has met the wheels the
        backup filled (more fluid in the circuit than the PV curve has at that travel); a
        feed-forward trajectory then past the new goal stops at it (braking down at the
        trajectory's acceleration limit would push the pressure past the target)."""
        grew = offset < self.travel_offset
        self.travel_offset = offset
        self._takeover = self._takeover and learning
        if grew and self.p_ref > 0.0:
            goal = max(self.travel_for(self.p_ref) + offset, self._pv_y[0])
            if self._y_ff_prev > goal:
                self._y_ff_prev, self._v_ff = goal, min(self._v_ff, 0.0)

    def _fault(self, why: str) -> ControllerOutput:
        self.pid.reset()
        self.speed_pi.reset()
        self.p_ref = self._p_filt = 0.0
        return self._out(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, MODE_FAULT, False, why)

    def _out(self, *args: object) -> ControllerOutput:
        out = ControllerOutput(*args)  # type: ignore[arg-type]
        self._last = out
        return out
