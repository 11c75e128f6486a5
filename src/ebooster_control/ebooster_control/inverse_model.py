"""Deceleration -> target brake pressure: the paper's eq. (8)-(12) inverted, and the command
arbitration in front of it (no ROS).

Eq. (12) with deceleration d > 0 and resistances that help braking:
    m_eff d = F_b + F_roll + F_aero + m g sin(theta),   F_b = sum_i K_b,i (P - p_0) / r
so  P = p_0 + r (m_eff d - F_roll - F_aero - m g sin(theta)) / sum_i K_b,i,  P >= 0.
The adhesion limit, eq. (9) F_x,i <= F_psi,max: with the fixed front share phi_f of the brake
force and the load transfer of the deceleration itself, the front axle saturates at
F_b = mu m g l_r / (L phi_f - mu h) and the rear at F_b = mu m g l_f / (L phi_r + mu h); the
request is capped at the smaller (``adhesion_limited``).

Arbitration: every source (EXTERNAL, ACC, EMERGENCY) keeps its newest accepted request; a request
older than its source's timeout (``timeout_external``, ``source_timeout`` for ACC,
``timeout_emergency``) is dropped. The strongest deceleration wins; on a tie, the higher
priority (EMERGENCY > ACC > EXTERNAL). The winner is jerk-limited (the request's own limit if it
defines one, else the source's default). When the last source times out while braking, the
deceleration is held for ``fallback_hold_time`` and then ramped out at ``fallback_jerk``; at
standstill the brakes stay held (the car must not roll away) at no less than ``hold_pressure``,
which ramps in from the stop's pressure at ``hold_pressure_rate`` (no lurch at the stop).

Brake effectiveness estimate (``EffectivenessEstimator``; the nominal mass and pad mu are never
exact: +40 % payload and +-20 % pad mu are normal, together 0.57-1.2 x the nominal deceleration
per bar). Below the adhesion limit a wheel's brake force is its torque over the rolling radius
whatever its load, so load transfer moves the axles' adhesion, not the brake force; what the
pressure buys is
    d_brake = theta sum_i K_b,i (P_wheel - p_0) / (r m_eff),
    theta = (sum K_b,i,true / sum K_b,i,nominal) (m_eff,nominal / m_eff,true)    [-]
(K_b = 2 mu_pad r_b A_piston, eq. 10-11; m_eff = m + sum J_wheel / r^2), one number for mass
and pad mu together: the brake alone cannot tell them apart, and the inverse model needs only
their ratio. It is identified by recursive least squares with forgetting on
    y = d_meas - (F_roll + F_aero + m g sin(grade) - T_drive / r) / m_eff          [m/s^2]
    x = d_brake,nominal(P_model)                                                   [m/s^2]
P_model the published target through the brake's residual lag (``reference_lag``: the pressure
loop tracks a ramp ~30 ms late, measured; the decel follows the wheel pressure within a few ms)
and both through the same low-pass (``measurement_time_constant``). The inverse model never sees
the wheel pressure, so the lag model is the gap between target and wheels; its uncertainty
(``lag_uncertainty``) weighs samples taken while the pressure moves fast down. Samples are used
only while braking (ACTIVE or the FALLBACK ramp) at least ``onset_time`` after the application
began (the first build through the caliper clearance and soft PV range lags the model by ~0.1 s,
and a powertrain torque, 0.25 s time constant, may still be decaying), above ``min_speed``, with
a new accelerometer sample, below the adhesion limit, no wheel slipping more than
``slip_freeze`` (ABS: the road limits the deceleration, not the brake), while the pressure is
the booster's own (not in an application during which the HCU backup braked, the drive was
not OK or the controller's monitor tripped: a failed booster would otherwise pull theta to
its lower bound, and the next brake on a healthy booster would over-brake; ``set_booster``),
while the reported drive torque pushes with less than ``max_drive_deceleration`` (a torque
still decaying when the brake comes on would be taken for weak brakes; below it, y has the
reported push added back) and x above
``min_brake_deceleration`` (at lower x the road-load error, ~0.04 m/s^2 between the nominal and
a loaded car at 25 m/s, would weigh > 10 %). Otherwise the estimate holds. The prior is the
nominal model (theta = 1, variance ``prior_std``^2): the estimate moves away from it only as fast
as valid samples bring information, which is the fall-back while excitation is poor; theta is
clamped to [``min_effectiveness``, ``max_effectiveness``]; after a standstill longer than
``standstill_relearn_time`` (the load may have changed) its variance goes back to the prior,
``reset_feedback`` (a new driver, ignition) returns to the nominal model. The pressure for a
request is the eq. (12) pressure with sum K_b,i scaled by theta.

Deceleration feedback (kept with the estimate: the estimate removes the gain error, the
feedback what a gain cannot: the late first build of each application, the road-load error and
what the estimate still lags): the target pressure is computed for d_ref + c, with the
correction
    dc/dt = k_I e |e| / (|e| + e_0),   e = d_ref - d_meas,   |c| <= c_max,
e_0 = ``dead_band`` (a soft dead band: errors well above e_0 integrate at the full k_I, the
ride's noise of ~0.01 m/s^2 at a fraction, so the target does not wander on a plateau, where a
booster with high friction would have to break away for each reversal),
d_ref the jerk-limited request passed through a first-order reference model of the brake's
own build-up lag (``reference_lag``, so the nominal lag is not "corrected") and the same
low-pass as the measurement (like is compared with like), d_meas the measured kinematic
deceleration (the accelerometer minus g sin(grade), low-passed with
``measurement_time_constant``). It
integrates only while braking actively above ``min_deceleration`` and above standstill; it is
frozen when the pressure sits at zero and the error asks for less, or the adhesion limit is
reached and it asks for more (conditional integration, no wind-up), and while a wheel slips
more than ``slip_freeze`` (ABS on low mu: the missing deceleration is the road's, not the
model's; learning it would over-brake once the grip returns). Below
``full_correction_deceleration`` the correction is applied in proportion to the request (mass
and pad-mu errors scale with it). It is kept between brake applications (the vehicle's mass
does not change between two stops) and cleared by ``reset_feedback``. ``integral_gain`` = 0
switches it off (pure eq. 12 feed-forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ebooster_common.paramspec import param
from ebooster_control.pid import rate_limit

SOURCE_EXTERNAL, SOURCE_ACC, SOURCE_EMERGENCY = 0, 1, 2
SOURCE_NAMES = ("external", "acc", "emergency")
MODE_RELEASE, MODE_ACTIVE, MODE_HOLD, MODE_FALLBACK = range(4)
G = 9.80665
#: Why a request is refused, as /diagnostics counts it (``rejected_commands.<reason>``).
REJECT_REASONS = (
    "source",
    "allow_list",
    "frame",
    "non_finite",
    "range",
    "jerk",
    "stale",
    "future",
)


def decel_from_accel(accel: float) -> float:
    """The deceleration request [m/s^2] of a /ebooster/accel_cmd ``linear.x`` [m/s^2]
    (negative brakes, positive asks for no braking); a non-finite one stays non-finite, so
    ``submit`` refuses it (+inf is no "no braking": it is a broken command)."""
    return max(0.0, -accel) if math.isfinite(accel) else accel


@dataclass(frozen=True)
class VehicleModel:
    """The inverse model's nominal vehicle (not the plant's truth)."""

    mass: float = param("kg", "nominal vehicle mass", 500, 5000)
    rotating_mass_factor: float = param("-", "m_eff / m for the rotating wheels", 1.0, 1.2)
    wheel_radius: float = param("m", "tyre rolling radius", 0.2, 0.5)
    wheelbase: float = param("m", "wheelbase L", 1.5, 4.0)
    cg_to_front: float = param("m", "centre of gravity to front axle l_f", 0.5, 3.0)
    cg_height: float = param("m", "centre of gravity height h", 0.2, 1.5)
    front_brake_factor: float = param("N m/Pa", "K_b per front wheel", 1e-6, 1e-2)
    rear_brake_factor: float = param("N m/Pa", "K_b per rear wheel", 1e-6, 1e-2)
    pushout_pressure: float = param("Pa", "pressure before the pads bite", 0, 2e5)
    rolling_resistance: float = param("-", "rolling-resistance coefficient", 0, 0.05)
    drag_area: float = param("m^2", "C_d A", 0.1, 3.0)
    air_density: float = param("kg/m^3", "air density", 0.9, 1.4)
    road_mu: float = param("-", "adhesion assumed for the limit", 0.05, 1.5)


@dataclass(frozen=True)
class Arbitration:
    source_timeout: float = param("s", "an ACC request expires after this", 0.02, 5)
    timeout_external: float = param("s", "an external stack's request expires after", 0.02, 5)
    timeout_emergency: float = param("s", "an emergency request expires after this", 0.02, 5)
    max_age: float = param("s", "reject requests stamped older than this", 0.01, 5)
    max_future: float = param("s", "reject requests stamped further ahead than this", 0, 1)
    max_deceleration: float = param("m/s^2", "largest request accepted (larger: rejected)", 1, 15)
    jerk_external: float = param("m/s^3", "default jerk limit, external stacks", 0.5, 1000)
    jerk_acc: float = param("m/s^3", "default jerk limit, ACC", 0.5, 1000)
    jerk_emergency: float = param("m/s^3", "default jerk limit, emergency", 0.5, 1000)
    release_jerk: float = param("m/s^3", "rate at which braking is released", 0.5, 1000)
    command_spread_max: float = param(
        "s",
        "a request is reached over its source's command interval, at most this (0: off)",
        0,
        0.1,
    )
    fallback_hold_time: float = param("s", "hold the last request after all sources expire", 0, 10)
    fallback_jerk: float = param("m/s^3", "then ramp the deceleration out at", 0.1, 100)
    standstill_speed: float = param("m/s", "below this the car counts as stopped", 0.01, 1)
    hold_pressure: float = param("Pa", "least pressure while holding at standstill", 0, 1e7)
    hold_pressure_rate: float = param(
        "Pa/s", "the hold pressure is approached from the stop's pressure at this rate", 1e4, 1e9
    )
    shaping_time: float = param(
        "s",
        "time constant of each of the two low-pass stages that shape a comfort request "
        "(ACC, external; not emergency) before eq. (12) (0: off)",
        0,
        0.2,
    )
    allowed_sources: str = param("-", "comma-separated source_id allow-list ('*': any)")


@dataclass(frozen=True)
class DecelFeedback:
    integral_gain: float = param("1/s", "integral gain k_I of the deceleration correction", 0, 20)
    max_correction: float = param("m/s^2", "largest |correction| c_max", 0, 5)
    min_deceleration: float = param("m/s^2", "integrate only above this request", 0, 5)
    measurement_time_constant: float = param("s", "low-pass of the measured deceleration", 1e-3, 1)
    reference_lag: float = param(
        "s", "lag of the reference model d_ref is compared through (brake build-up)", 0, 1
    )
    slip_freeze: float = param(
        "-", "freeze the correction while a wheel slips more than this (ABS, low mu)", 0.01, 1
    )
    full_correction_deceleration: float = param(
        "m/s^2", "requests below this get the correction in proportion (d / d_full) c", 0.01, 10
    )
    dead_band: float = param(
        "m/s^2", "soft dead band e_0: an error e integrates at |e| / (|e| + e_0) of k_I", 0, 1
    )


@dataclass(frozen=True)
class EffectivenessEstimation:
    """Online estimate of the brake effectiveness theta (see ``EffectivenessEstimator``)."""

    enabled: bool = param("-", "estimate theta online (false: theta = 1, the nominal model)")
    prior_std: float = param(
        "-", "1-sigma of theta before any braking (the reset variance)", 0.01, 1
    )
    measurement_std: float = param(
        "m/s^2", "1-sigma of one residual sample (noise and model error)", 1e-3, 2
    )
    lag_uncertainty: float = param(
        "s", "uncertainty of the brake lag model: a sample's error grows with tau |dx/dt|", 0, 0.5
    )
    forgetting_time: float = param(
        "s", "memory of the estimate, in seconds of valid braking", 1, 1e4
    )
    min_brake_deceleration: float = param(
        "m/s^2", "learn only when the modelled brake decel exceeds this (excitation)", 0.05, 5
    )
    min_speed: float = param("m/s", "learn only above this speed", 0, 30)
    onset_time: float = param(
        "s", "learn only this long after a brake application began (clearance, soft PV)", 0, 2
    )
    max_drive_deceleration: float = param(
        "m/s^2", "learn only while the reported drive torque pushes with less than this", 0, 1
    )
    min_effectiveness: float = param("-", "lower bound of theta", 0.1, 1)
    max_effectiveness: float = param("-", "upper bound of theta", 1, 5)
    standstill_relearn_time: float = param(
        "s", "after standing this long the variance returns to the prior (load may change)", 1, 1e5
    )


@dataclass(frozen=True)
class InverseModelParams:
    vehicle: VehicleModel
    arbitration: Arbitration
    feedback: DecelFeedback
    estimation: EffectivenessEstimation
    default_grade: float = param("rad", "grade used until a vehicle state arrives", -0.3, 0.3)
    use_measured_grade: bool = param("-", "take the grade from /vehicle/state")


def road_load(v: VehicleModel, speed: float, grade: float) -> float:
    """The resistances that help braking, F_roll + F_aero + m g sin(grade) [N] (eq. 12)."""
    m = v.mass
    f_roll = v.rolling_resistance * m * G * math.cos(grade) if speed > 0.0 else 0.0
    f_aero = 0.5 * v.air_density * v.drag_area * speed * speed
    return f_roll + f_aero + m * G * math.sin(grade)


def brake_deceleration(v: VehicleModel, pressure: float) -> float:
    """The nominal model's deceleration from the brakes alone at a wheel pressure [Pa]:
    sum_i K_b,i max(0, P - p_0) / (r m_eff) [m/s^2] (eq. 10-12)."""
    kb_sum = 2.0 * (v.front_brake_factor + v.rear_brake_factor)
    f_b = kb_sum * max(0.0, pressure - v.pushout_pressure) / v.wheel_radius
    return f_b / (v.mass * v.rotating_mass_factor)


def pressure_for_deceleration(
    v: VehicleModel, decel: float, speed: float, grade: float, effectiveness: float = 1.0
) -> tuple[float, float, bool]:
    """Eq. (12) inverted. Returns (pressure [Pa], achievable decel [m/s^2], adhesion-limited).

    ``effectiveness`` theta scales the nominal deceleration per unit pressure (the estimate of
    ``EffectivenessEstimator``): the brake force the request needs is the nominal one, the
    pressure that gives it is 1/theta of the nominal."""
    m = v.mass
    f_res = road_load(v, speed, grade)
    f_need = v.mass * v.rotating_mass_factor * decel - f_res
    kb_sum = 2.0 * (v.front_brake_factor + v.rear_brake_factor) * effectiveness
    phi_f = v.front_brake_factor / (v.front_brake_factor + v.rear_brake_factor)
    L, h, mu = v.wheelbase, v.cg_height, v.road_mu
    lf = v.cg_to_front
    lr = L - lf
    fz_g = m * G * math.cos(grade)
    lim_f = mu * fz_g * lr / (L * phi_f - mu * h) if L * phi_f > mu * h else math.inf
    lim_r = mu * fz_g * lf / (L * (1.0 - phi_f) + mu * h)
    f_max = min(lim_f, lim_r)
    limited = f_need > f_max
    f_b = min(max(f_need, 0.0), f_max)
    achieved = (f_b + f_res) / (m * v.rotating_mass_factor)
    p = v.pushout_pressure + f_b * v.wheel_radius / kb_sum if f_b > 0.0 else 0.0
    return p, achieved, limited


class EffectivenessEstimator:
    """Scalar recursive least squares with exponential forgetting for theta in y = theta x.

    x [m/s^2] is the nominal model's brake deceleration at the wheel pressure the brakes are
    believed to have (``brake_deceleration``), y [m/s^2] the measured deceleration minus the
    nominal road load; theta [-] is the true deceleration per unit pressure over the nominal
    one. Per sample (Ljung & Soederstroem 1983, ch. 2; a Kalman filter of a constant whose
    covariance is divided by lambda each sample):
        K = S x / (R + x^2 S),  theta += K (y - theta x),  S = (1 - K x) S / lambda,
    R = ``measurement_std``^2, lambda = 1 - dt / ``forgetting_time``. The prior is theta = 1
    (the nominal model) with variance S_0 = ``prior_std``^2: the estimate leaves the nominal
    model only as fast as valid samples bring information (x^2 / R per sample against 1 / S_0),
    which is the fall-back when excitation is poor. The caller offers only valid samples, so
    the covariance never winds up without data; it is also capped at S_0 and theta clamped to
    [``min_effectiveness``, ``max_effectiveness``].
    """

    def __init__(self, p: EffectivenessEstimation) -> None:
        self.p = p
        self.theta = 1.0
        self.variance = p.prior_std**2
        self.samples = 0  # valid samples since the last reset [-]

    def reset(self) -> None:
        """Back to the nominal model (theta = 1, the prior variance)."""
        self.theta = 1.0
        self.variance = self.p.prior_std**2
        self.samples = 0

    def relearn(self) -> None:
        """Keep theta but trust it no more than the prior: the next brake applications
        re-learn it quickly (e.g. after a stop long enough to load or unload the car)."""
        self.variance = self.p.prior_std**2

    def update(self, x: float, y: float, dt: float, x_rate: float = 0.0) -> bool:
        """One sample taken under valid conditions: x, y [m/s^2], dt [s], x_rate dx/dt
        [m/s^3]. False (and nothing learned) when it carries too little excitation (x below
        ``min_brake_deceleration``) or is not finite.

        The sample's variance is R = ``measurement_std``^2 + (``lag_uncertainty`` dx/dt)^2: an
        error of tau in the modelled lag between pressure and deceleration misplaces x by
        tau dx/dt, so samples taken while the pressure changes fast weigh less than those of
        a steady brake application."""
        p = self.p
        if not all(math.isfinite(a) for a in (x, y, dt, x_rate)):
            return False
        if x < p.min_brake_deceleration or dt <= 0.0:
            return False
        lam = max(0.5, 1.0 - dt / p.forgetting_time)
        r = p.measurement_std**2 + (p.lag_uncertainty * x_rate) ** 2
        s = self.variance
        k = s * x / (r + x * x * s)
        theta = self.theta + k * (y - self.theta * x)
        self.theta = min(max(theta, p.min_effectiveness), p.max_effectiveness)
        self.variance = min((1.0 - k * x) * s / lam, p.prior_std**2)
        self.samples += 1
        return True


@dataclass
class _Request:
    decel: float
    jerk: float
    received: float
    spread: float = math.inf  # [m/s^3] rate that reaches it in one command interval


@dataclass(frozen=True)
class Rejection:
    """A refused request: ``reason`` one of :data:`REJECT_REASONS`, ``text`` what was wrong
    with it (value and limit)."""

    reason: str
    text: str


@dataclass(frozen=True)
class TargetOutput:
    pressure: float
    deceleration: float
    deceleration_request: float
    mode: int
    source: int
    adhesion_limited: bool
    correction: float = 0.0  # deceleration feedback c [m/s^2] included in ``pressure``
    effectiveness: float = 1.0  # brake effectiveness theta [-] used for ``pressure``


class BrakeRequestManager:
    """Accepts or rejects commands, arbitrates, limits jerk and computes the target pressure."""

    def __init__(self, p: InverseModelParams) -> None:
        self.p = p
        self._req: dict[int, _Request] = {}
        self.decel = 0.0
        self.shaped = 0.0  # the request the pressure is computed for (``_shape``) [m/s^2]
        self._shape_1 = 0.0  # the shaper's first stage [m/s^2]
        self._winner = SOURCE_EXTERNAL
        self._last_active = -math.inf
        self._last_decel_cmd = 0.0
        self.speed = 0.0
        self.grade = p.default_grade
        self.correction = 0.0
        self._d_model = 0.0  # d_ref through the brake's nominal lag [m/s^2]
        self._d_model_f = 0.0  # ... and through the measurement's low-pass [m/s^2]
        self._d_meas = math.nan
        self._slip = 0.0  # largest wheel slip seen in the vehicle state [-]
        self._fresh = False  # an accelerometer sample arrived since the last step
        self.estimator = EffectivenessEstimator(p.estimation)
        self._p_model = 0.0  # target pressure through the brake's nominal lag [Pa]
        self._x_f = 0.0  # ... as nominal brake deceleration, through the low-pass [m/s^2]
        self._stopped_since = math.inf  # sim time the car came to a stop [s]
        self._hold_floor = 0.0  # the standstill's least pressure, ramping to hold_pressure [Pa]
        self._applied_since = math.inf  # sim time the target rose above the push-out [s]
        self._drive_decel = 0.0  # the reported drive torque's push, low-passed [m/s^2]
        self._booster_own = True  # the newest booster sample: the booster alone brakes
        self._foreign = False  # this application had pressure that was not the booster's own

    def allowed(self, source_id: str) -> bool:
        allow = [s.strip() for s in self.p.arbitration.allowed_sources.split(",") if s.strip()]
        return "*" in allow or source_id in allow

    def submit(
        self,
        now: float,
        stamp: float | None,
        decel: float,
        source: int,
        source_id: str,
        jerk_limit: float | None,
        frame_id: str = "",
    ) -> Rejection | None:
        """Offer a request. Returns None when accepted, else why it was rejected.

        ``stamp`` None means a zero stamp ("now"). Times in seconds on the node's clock.
        """
        a = self.p.arbitration
        if source not in (SOURCE_EXTERNAL, SOURCE_ACC, SOURCE_EMERGENCY):
            return Rejection("source", f"unknown source {source}")
        if not self.allowed(source_id):
            return Rejection("allow_list", f"source_id {source_id!r} is not on the allow-list")
        if frame_id not in ("", "base_link"):
            return Rejection("frame", f"frame {frame_id!r} is not base_link")
        if not math.isfinite(decel):
            return Rejection("non_finite", "non-finite deceleration")
        if decel < 0.0 or decel > a.max_deceleration:
            return Rejection(
                "range", f"deceleration {decel:.3g} m/s^2 outside [0, {a.max_deceleration}]"
            )
        if jerk_limit is not None and not (math.isfinite(jerk_limit) and jerk_limit > 0.0):
            return Rejection("jerk", f"jerk limit {jerk_limit!r} must be finite and > 0")
        if stamp is not None:
            if not math.isfinite(stamp):
                return Rejection("non_finite", "non-finite stamp")
            if now - stamp > a.max_age:
                return Rejection("stale", f"stale: stamped {now - stamp:.3f} s ago")
            if stamp - now > a.max_future:
                return Rejection("future", f"stamped {stamp - now:.3f} s in the future")
        default = (a.jerk_external, a.jerk_acc, a.jerk_emergency)[source]
        # A stream of requests (the ACC's at 50 Hz) is a staircase at this node's 100 Hz: a
        # step every other tick, whose 50 Hz and harmonics the pressure loop followed as I*
        # chatter (3.1 A RMS in 40-90 Hz while the ACC brakes). Each request is reached over
        # its source's interval instead, a ramp through the steps, unless the jerk limit is
        # the slower; on average half an interval (10 ms) later. A first request, or one after
        # a pause longer than ``command_spread_max``, is not spread, nor is an emergency
        # function's: it gets no latency added (its own jerk limit shapes it).
        prev = self._req.get(source)
        spread = math.inf
        interval = now - prev.received if prev is not None else math.inf
        if source != SOURCE_EMERGENCY and 0.0 < interval <= a.command_spread_max:
            spread = abs(decel - self.decel) / interval
        self._req[source] = _Request(decel, jerk_limit or default, now, spread)
        return None

    def set_vehicle(
        self,
        speed: float,
        grade: float,
        acceleration: float = math.nan,
        dt: float = 0.01,
        wheel_speeds: tuple[float, ...] = (),
        drive_torque: float = 0.0,
    ) -> None:
        """Vehicle state: speed [m/s], grade [rad], accelerometer [m/s^2, + forward, includes
        g sin(grade)] sampled every ``dt`` [s], wheel speeds [rad/s], the drive torque at the
        wheels as the powertrain reports it [N m]; a non-finite value is ignored (the old one
        kept)."""
        if math.isfinite(speed):
            self.speed = max(speed, 0.0)
        v = self.p.vehicle
        tc = self.p.feedback.measurement_time_constant
        if math.isfinite(drive_torque) and dt > 0.0:
            push = drive_torque / (v.wheel_radius * v.mass * v.rotating_mass_factor)
            self._drive_decel += min(1.0, dt / tc) * (push - self._drive_decel)
        r = v.wheel_radius
        ws = [w * r for w in wheel_speeds if math.isfinite(w)]
        v_ref = max(ws + [self.speed])
        self._slip = max((v_ref - w) / v_ref for w in ws) if ws and v_ref > 1.0 else 0.0
        if self.p.use_measured_grade and math.isfinite(grade):
            self.grade = grade
        if math.isfinite(acceleration) and dt > 0.0:
            d = -(acceleration - G * math.sin(self.grade))
            if not math.isfinite(self._d_meas):
                self._d_meas = d
            self._d_meas += min(1.0, dt / tc) * (d - self._d_meas)
            self._fresh = True

    def set_booster(self, own_pressure: bool) -> None:
        """One booster sample's verdict: False while the brake pressure is not the booster's
        own (the HCU backup brakes, the drive is not OK: failed, released by the controller's
        monitor or its watchdog tripped; or the controller does not trust its sensors). The
        application it falls into is not learned from, from then to its end (the take-over
        back from the backup included), nor one that begins while it lasts; outside an
        application (no pressure asked for, e.g. the drive waiting for its first command)
        it does not count."""
        self._booster_own = bool(own_pressure)
        if not own_pressure and math.isfinite(self._applied_since):
            self._foreign = True

    @property
    def effectiveness(self) -> float:
        """The theta the pressure is computed with [-] (1: the nominal model)."""
        return self.estimator.theta if self.p.estimation.enabled else 1.0

    def reset_feedback(self) -> None:
        """Forget what was learned: correction and effectiveness back to the nominal model."""
        self.correction = 0.0
        self.estimator.reset()

    def step(self, now: float, dt: float) -> TargetOutput:
        a = self.p.arbitration
        timeouts = (a.timeout_external, a.source_timeout, a.timeout_emergency)
        for s in [s for s, r in self._req.items() if now - r.received > timeouts[s]]:
            del self._req[s]
        stopped = self.speed < a.standstill_speed
        if self._req:
            src, req = max(self._req.items(), key=lambda kv: (kv[1].decel, kv[0]))
            self._winner = src
            target, jerk = req.decel, min(req.jerk, req.spread)
            mode = MODE_ACTIVE
            self._last_active = now
            self._last_decel_cmd = req.decel
        else:
            since = now - self._last_active
            if self.decel > 0.0 and stopped:
                target, jerk, mode = self.decel, a.release_jerk, MODE_HOLD
            elif self.decel > 0.0 and since <= a.fallback_hold_time:
                target, jerk, mode = self.decel, a.release_jerk, MODE_FALLBACK
            elif self.decel > 0.0:
                target, jerk, mode = 0.0, a.fallback_jerk, MODE_FALLBACK
            else:
                target, jerk, mode = 0.0, a.release_jerk, MODE_RELEASE
        down = (
            jerk
            if mode == MODE_ACTIVE and target < self.decel
            else (a.fallback_jerk if mode == MODE_FALLBACK else a.release_jerk)
        )
        self.decel = rate_limit(self.decel, target, jerk, down, dt)
        self._shape(dt, mode == MODE_ACTIVE and self._winner == SOURCE_EMERGENCY)
        p, achieved, limited = self._pressure(mode, stopped, dt)
        if stopped and self.decel > 0.0:
            # The hold pressure ramps in from the pressure the car stopped with: a step to it
            # while the car still rolls below standstill_speed would end the stop in a lurch.
            mode = MODE_HOLD
            if self._hold_floor <= 0.0:
                self._hold_floor = min(p, a.hold_pressure)
            self._hold_floor = min(a.hold_pressure, self._hold_floor + a.hold_pressure_rate * dt)
            p = max(p, self._hold_floor)
        else:
            self._hold_floor = 0.0
        if self.decel <= 0.0 and mode != MODE_HOLD:
            mode = MODE_RELEASE if mode != MODE_FALLBACK else mode
        if mode == MODE_RELEASE:
            p = 0.0  # released: no pressure, also where eq. 12 would hold the car downhill
        theta = self.effectiveness
        self._learn(now, dt, p, mode, stopped, limited)
        return TargetOutput(
            p, achieved, target, mode, self._winner, limited, self.correction, theta
        )

    def _learn(
        self, now: float, dt: float, p: float, mode: int, stopped: bool, limited: bool
    ) -> None:
        """Offer the effectiveness estimator this step's sample when it is valid.

        x: the published target through the brake's residual lag (``reference_lag``: the
        pressure loop and the tyre force build-up) as the nominal brake deceleration, through
        the accelerometer's low-pass (like with like); y: the low-passed measured deceleration
        minus the nominal road load at this speed and grade and the reported drive torque's
        push (through the same low-pass). Valid: braking (ACTIVE or the
        FALLBACK ramp, not the standstill HOLD), above ``min_speed``, a new accelerometer
        sample, not adhesion-limited, no wheel slipping more than ``slip_freeze`` (ABS: the
        road limits the deceleration, not the brake), the booster alone on the brakes in this
        application (``set_booster``), the reported drive torque below
        ``max_drive_deceleration`` (it decays with the powertrain's lag after the ACC hands
        over to the brake), x above the excitation threshold."""
        fb, est, v = self.p.feedback, self.p.estimation, self.p.vehicle
        k = min(1.0, dt / fb.reference_lag) if fb.reference_lag > 0.0 else 1.0
        self._p_model += k * (p - self._p_model)
        x = brake_deceleration(v, self._p_model)
        x_old = self._x_f
        self._x_f += min(1.0, dt / fb.measurement_time_constant) * (x - self._x_f)
        fresh, self._fresh = self._fresh, False
        if p <= v.pushout_pressure:
            self._applied_since = math.inf
            self._foreign = False
        elif now < self._applied_since:
            self._applied_since = now
            self._foreign = not self._booster_own
        if not stopped:
            self._stopped_since = math.inf
        elif now < self._stopped_since:
            self._stopped_since = now
        elif now - self._stopped_since >= est.standstill_relearn_time:
            self.estimator.relearn()
        valid = (
            est.enabled
            and fresh
            and mode in (MODE_ACTIVE, MODE_FALLBACK)
            and not stopped
            and not limited
            and self.speed >= est.min_speed
            and now - self._applied_since >= est.onset_time
            and self._slip < fb.slip_freeze
            and math.isfinite(self._d_meas)
            and not self._foreign
            and abs(self._drive_decel) <= est.max_drive_deceleration
        )
        if valid:
            # The road load and what is left of the reported drive torque's push.
            d_road = road_load(v, self.speed, self.grade) / (v.mass * v.rotating_mass_factor)
            d_road -= self._drive_decel
            self.estimator.update(self._x_f, self._d_meas - d_road, dt, (self._x_f - x_old) / dt)

    def _shape(self, dt: float, emergency: bool) -> None:
        """Request shaping: the jerk-limited request through two first-order stages of
        ``shaping_time`` each (critically damped), the request the pressure is computed for.
        A comfort source's stream (the ACC's at 50 Hz, ramped through its steps by the
        command spread) carries the radar's noise, +-0.03 m/s^2 from one command to the next
        (+-0.5 bar at the wheels); followed sample by sample, each step started and stopped
        the controller's feed-forward trajectory and the motor reversed 40-70 times a second.
        Two stages make the shaped request's rate continuous as well; on the jerk-limited
        ramps the shaping costs 2 ``shaping_time`` of lag. An emergency request passes
        unshaped (no latency added), and so does the release's end: once the request is zero
        and the shaped one within 1e-4 m/s^2 of it, it is zero."""
        tau = self.p.arbitration.shaping_time
        if emergency or tau <= 0.0 or (self.decel <= 0.0 and self.shaped < 1e-4):
            self._shape_1 = self.shaped = self.decel
            return
        k = min(1.0, dt / tau)
        self._shape_1 += k * (self.decel - self._shape_1)
        self.shaped += k * (self._shape_1 - self.shaped)

    def _pressure(self, mode: int, stopped: bool, dt: float) -> tuple[float, float, bool]:
        """Eq. (12) inverted for the shaped request plus the feedback correction."""
        fb = self.p.feedback
        # Mass and pad-mu errors scale with the request: a correction learned in a firm stop
        # is applied in proportion to a light request, not in full (0.1 m/s^2 asked must not
        # brake at 1.5 m/s^2 because the last stop learned +1.4 m/s^2).
        d = self.shaped
        c = self.correction * min(1.0, max(d, 0.0) / fb.full_correction_deceleration)
        p, achieved, limited = pressure_for_deceleration(
            self.p.vehicle, max(d + c, 0.0), self.speed, self.grade, self.effectiveness
        )
        k = min(1.0, dt / fb.reference_lag) if fb.reference_lag > 0.0 else 1.0
        self._d_model += k * (d - self._d_model)
        self._d_model_f += min(1.0, dt / fb.measurement_time_constant) * (
            self._d_model - self._d_model_f
        )
        integrate = (
            fb.integral_gain > 0.0
            and mode == MODE_ACTIVE
            and not stopped
            and d >= fb.min_deceleration
            and math.isfinite(self._d_meas)
            and self._slip < fb.slip_freeze
        )
        if integrate:
            e = self._d_model_f - self._d_meas
            err = e * abs(e) / (abs(e) + fb.dead_band) if fb.dead_band > 0.0 else e
            if not ((p <= 0.0 and err < 0.0) or (limited and err > 0.0)):
                cm = fb.max_correction
                self.correction = min(max(self.correction + fb.integral_gain * err * dt, -cm), cm)
        return p, achieved - c, limited
