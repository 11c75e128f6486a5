"""Online adaptation of the pressure controller's PV model (no ROS).

The cascade's feed-forward, its compliance schedule and its PV-error learning all read the
nominal PV curve (travel -> master-cylinder pressure, an end-of-line fit). The real curve
differs from car to car and over life (caliper and hose stiffness, pad clearance, air): a
circuit 15 % softer needs ~10 % more travel beyond the ports for every pressure, an error of
~1.3 mm at 80 bar that the pressure PID would otherwise correct all the time. As a production
EBB does, this estimator learns the car's curve from its own sensors and keeps it:

    y(p) = y_0 + offset + scale (PV_nom^-1(p) - y_0)        y_0 = PV_nom^-1(0), the port point

``scale`` stretches the travel beyond the compensation ports (1 / stiffness ratio), ``offset``
moves the port point (dead travel). Both are estimated with a two-state Kalman filter
(random-walk states, so it keeps adapting slowly to wear and temperature) from the measured
rod travel y and MC pressure p:

    z = y - y_0 = offset + scale x,    x = PV_nom^-1(p) - y_0

Only where that relation holds, the rod quasi-static (the fluid in the MC and in the wheels is
in equilibrium: at ``quasi_static_speed`` the valves' pressure drop is ~0.1 bar, the curve's
hysteresis between build and release), the ports shut and the take-up done
(p >= ``min_pressure``), the pressure reading trusted and the booster alone on the circuit: it
holds while ABS or the HCU backup works the valves, after a take-over from the backup (the
circuit holds the backup's fluid) and for ``settle_time`` after any of these, and while the
plausibility monitor does not trust the pressure sensor or the booster. Bounded: scale and
offset stay within ``scale_min``..``scale_max`` and +-``offset_max``. One update per
``period`` (the samples of a 1 kHz stream are not independent: the model error is slow).

Start-up: the last learned values (``initial_scale``, ``initial_offset``: what the ECU's
non-volatile memory holds; 1, 0 after an end-of-line or service reset, ``reset``), learned
quickly at first (the prior uncertainty ``scale_sigma``, ``offset_sigma``), then slowly
(``scale_drift``, ``offset_drift``: how fast the true curve may wander).

The step is compiled (``adaptation_step``, numba, on the flat arrays ``s``, ``A_*``, and
``p``, ``AP_*``, the nominal curve at the end), so that a compiled loop (the offline runner,
offline.py) steps the same filter as the node; ``PvAdaptation`` is its Python face. Without
fastmath numba keeps Python's floating-point order: it gives the bits of the pure-Python
filter it replaced (tests/test_pv_adaptation_kernel.py, recorded traces).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ebooster_common import tables
from ebooster_common.arrays import FloatSlot, njit_calling
from ebooster_common.paramspec import ConfigError, param

Arr = NDArray[np.float64]
njit = njit_calling(tables)  # the step reads the nominal curve with tables.table


@dataclass(frozen=True)
class PvAdaptationParams:
    enabled: bool = param("-", "learn the PV model online (false: the nominal curve)")
    period: float = param("s", "time between two updates", 1e-3, 1.0)
    min_pressure: float = param(
        "Pa", "updates above this pressure (ports shut, take-up done)", 0, 5e6
    )
    quasi_static_speed: float = param(
        "rad/s", "updates below this motor speed (MC and wheels in equilibrium)", 1.0, 500.0
    )
    settle_time: float = param("s", "no updates this long after ABS, backup or take-over", 0, 5)
    travel_noise: float = param(
        "m", "1 sigma of a sample's travel against the model (sensors, hysteresis)", 1e-7, 1e-3
    )
    scale_sigma: float = param("-", "1 sigma of the scale at start-up", 0, 1)
    offset_sigma: float = param("m", "1 sigma of the offset at start-up", 0, 0.005)
    offset_brake_sigma: float = param(
        "m", "1 sigma of the offset's change from one brake to the next", 0, 0.005
    )
    scale_drift: float = param("1/sqrt(s)", "random walk of the scale per qualified second", 0, 1)
    offset_drift: float = param("m/sqrt(s)", "random walk of the offset", 0, 0.001)
    gate: float = param(
        "-", "innovations beyond this many sigma are not learned (transients, faults)", 1, 100
    )
    scale_min: float = param("-", "smallest scale", 0.1, 1.0)
    scale_max: float = param("-", "largest scale", 1.0, 10.0)
    offset_max: float = param("m", "largest offset, either sign", 0, 0.005)
    initial_scale: float = param("-", "scale at start-up (stored; 1: nominal curve)", 0.1, 10)
    initial_offset: float = param(
        "m", "offset at start-up (stored; 0: nominal curve)", -0.005, 0.005
    )
    store: str = param(
        "-",
        "file keeping the learned model across restarts, the ECU's non-volatile memory "
        "(curve_store.py; read over initial_*; empty: none)",
    )

    def validate(self) -> None:
        if not self.scale_min <= self.initial_scale <= self.scale_max:
            raise ConfigError("adaptation.initial_scale must be within scale_min..scale_max")
        if abs(self.initial_offset) > self.offset_max:
            raise ConfigError("adaptation.initial_offset must be within +-offset_max")


# --- state s: the model, its covariance [[p_ss, p_so], [p_so, p_oo]], the time since the last
# update [s], since the valves were last busy [s], whether the rod was behind the ports since
# the last update (0/1), the number of updates.
A_SCALE, A_OFFSET, A_PSS, A_PSO, A_POO, A_SINCE, A_QUIET, A_VENTED, A_UPDATES = range(9)
A_N = 9

# --- parameters p (PvAdaptationParams' fields, then the nominal curve: travel, pressure).
AP_ENABLED, AP_PERIOD, AP_MIN_PRESSURE, AP_QUASI_STATIC_SPEED, AP_SETTLE_TIME = range(5)
AP_TRAVEL_NOISE, AP_SCALE_SIGMA, AP_OFFSET_SIGMA, AP_OFFSET_BRAKE_SIGMA = range(5, 9)
AP_SCALE_DRIFT, AP_OFFSET_DRIFT, AP_GATE, AP_SCALE_MIN, AP_SCALE_MAX = range(9, 14)
AP_OFFSET_MAX, AP_PV_N = 14, 15
AP_TABLES = 16  # pv_travel, pv_pressure (AP_PV_N each)


@njit
def _lower(a: float, b: float) -> float:
    """Python's ``min(a, b)``."""
    return b if b < a else a


@njit
def _higher(a: float, b: float) -> float:
    """Python's ``max(a, b)``."""
    return b if b > a else a


@njit
def adaptation_reset(s: Arr, p: Arr) -> None:
    """PvAdaptation.reset on the arrays."""
    s[A_SCALE], s[A_OFFSET] = 1.0, 0.0
    s[A_PSS], s[A_PSO], s[A_POO] = p[AP_SCALE_SIGMA] ** 2, 0.0, p[AP_OFFSET_SIGMA] ** 2
    s[A_UPDATES] = 0.0


@njit
def adaptation_step(
    s: Arr,
    p: Arr,
    dt: float,
    rod_travel: float,
    pressure: float,
    motor_speed: float,
    valves_busy: bool,
    trusted: bool,
) -> bool:
    """PvAdaptation.step on the arrays."""
    s[A_QUIET] = 0.0 if valves_busy else s[A_QUIET] + dt
    s[A_SINCE] += dt
    y0 = p[AP_TABLES]
    if rod_travel < y0:
        s[A_VENTED] = 1.0
    period = p[AP_PERIOD]
    if p[AP_ENABLED] == 0.0 or s[A_SINCE] < period - 1e-9:
        return False
    finite = math.isfinite(rod_travel) and math.isfinite(pressure) and math.isfinite(motor_speed)
    if not (
        finite
        and trusted
        and s[A_QUIET] >= p[AP_SETTLE_TIME]
        and pressure >= p[AP_MIN_PRESSURE]
        and abs(motor_speed) < p[AP_QUASI_STATIC_SPEED]
    ):
        return False
    s[A_SINCE] = 0.0
    n = int(p[AP_PV_N])
    x = tables.table(p, AP_TABLES + n, AP_TABLES, n, pressure) - y0
    z = rod_travel - y0
    # Predict: a random walk over one period, and a new brake's offset (the fluid the ports
    # trapped on the way in), the uncertainty never above start-up's.
    q_o = p[AP_OFFSET_DRIFT] ** 2 * period + (
        p[AP_OFFSET_BRAKE_SIGMA] ** 2 if s[A_VENTED] != 0.0 else 0.0
    )
    s[A_VENTED] = 0.0
    pss = _lower(s[A_PSS] + p[AP_SCALE_DRIFT] ** 2 * period, p[AP_SCALE_SIGMA] ** 2)
    poo = _lower(s[A_POO] + q_o, p[AP_OFFSET_SIGMA] ** 2)
    lim = math.sqrt(pss * poo)
    pso = _lower(_higher(s[A_PSO], -lim), lim)
    # Update with H = (x, 1).
    ph_s, ph_o = pss * x + pso, pso * x + poo  # P H^T
    sv = x * ph_s + ph_o + p[AP_TRAVEL_NOISE] ** 2
    k_s, k_o = ph_s / sv, ph_o / sv
    nu = z - (s[A_OFFSET] + s[A_SCALE] * x)
    if nu * nu > p[AP_GATE] ** 2 * sv:  # not the curve: a transient or a fault (the monitor's)
        s[A_PSS], s[A_PSO], s[A_POO] = pss, pso, poo
        return False
    s[A_PSS], s[A_PSO], s[A_POO] = pss - k_s * ph_s, pso - k_s * ph_o, poo - k_o * ph_o
    scale = s[A_SCALE] + k_s * nu
    bounded = _lower(_higher(scale, p[AP_SCALE_MIN]), p[AP_SCALE_MAX])
    # A bounded scale takes the offset that fits the data best with it (the estimate's mean
    # given the scale), not the one that went with the unbounded scale.
    offset = s[A_OFFSET] + k_o * nu + s[A_PSO] / s[A_PSS] * (bounded - scale)
    s[A_SCALE] = bounded
    s[A_OFFSET] = _lower(_higher(offset, -p[AP_OFFSET_MAX]), p[AP_OFFSET_MAX])
    s[A_UPDATES] += 1.0
    return True


class PvAdaptation:
    """The estimator of the module docstring; ``scale`` [-] and ``offset`` [m] are its model.
    ``step`` runs the compiled ``adaptation_step`` on this object's arrays, the state ``s``
    (``A_*``) and the parameters ``pa`` (``AP_*``); a compiled loop may step the same arrays
    (the offline runner)."""

    scale = FloatSlot("s", A_SCALE, "the PV model's travel scale [-]")
    offset = FloatSlot("s", A_OFFSET, "the PV model's travel offset [m]")
    p_ss = FloatSlot("s", A_PSS, "variance of the scale [-]")
    p_so = FloatSlot("s", A_PSO, "covariance of scale and offset [m]")
    p_oo = FloatSlot("s", A_POO, "variance of the offset [m^2]")

    def __init__(
        self, p: PvAdaptationParams, pv_travel: tuple[float, ...], pv_pressure: tuple[float, ...]
    ) -> None:
        self.p = p
        n = len(pv_travel)
        pa = np.zeros(AP_TABLES + 2 * n)
        pa[AP_ENABLED], pa[AP_PERIOD], pa[AP_MIN_PRESSURE] = p.enabled, p.period, p.min_pressure
        pa[AP_QUASI_STATIC_SPEED], pa[AP_SETTLE_TIME] = p.quasi_static_speed, p.settle_time
        pa[AP_TRAVEL_NOISE], pa[AP_SCALE_SIGMA] = p.travel_noise, p.scale_sigma
        pa[AP_OFFSET_SIGMA], pa[AP_OFFSET_BRAKE_SIGMA] = p.offset_sigma, p.offset_brake_sigma
        pa[AP_SCALE_DRIFT], pa[AP_OFFSET_DRIFT], pa[AP_GATE] = (
            p.scale_drift,
            p.offset_drift,
            p.gate,
        )
        pa[AP_SCALE_MIN], pa[AP_SCALE_MAX], pa[AP_OFFSET_MAX] = (
            p.scale_min,
            p.scale_max,
            p.offset_max,
        )
        pa[AP_PV_N] = n
        pa[AP_TABLES:] = pv_travel + pv_pressure
        self.pa = pa
        self.s = np.zeros(A_N)
        adaptation_reset(self.s, pa)
        if p.enabled:
            self.scale, self.offset = p.initial_scale, p.initial_offset
        self.s[A_QUIET] = p.settle_time  # as if the valves had been quiet long enough
        adaptation_step(self.s.copy(), pa, 0.0, 0.0, 0.0, 0.0, False, True)  # load the kernel

    @property
    def updates(self) -> int:
        """The number of updates since start-up or ``reset``."""
        return int(self.s[A_UPDATES])

    def reset(self) -> None:
        """Back to the nominal curve with the start-up uncertainty (service, new calipers)."""
        adaptation_reset(self.s, self.pa)

    def step(
        self,
        dt: float,
        rod_travel: float,
        pressure: float,
        motor_speed: float,
        valves_busy: bool,
        trusted: bool,
    ) -> bool:
        """One sample: ``valves_busy`` while ABS, the HCU backup or a take-over acts on the
        circuit; ``trusted``: the monitor trusts the pressure and the booster. True when the
        model changed."""
        return bool(
            adaptation_step(
                self.s,
                self.pa,
                float(dt),
                float(rod_travel),
                float(pressure),
                float(motor_speed),
                bool(valves_busy),
                bool(trusted),
            )
        )
