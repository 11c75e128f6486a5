"""Fused master-cylinder pressure estimate: the pressure sensor, the rod travel through the
learned PV curve and the motor current, one estimate and how far to trust it (no ROS).

The sensor is noisy (0.03 bar, 1 sigma) and quantised (12 bit, 0.061 bar); at low pressure,
where the PV curve is soft (up to 0.5 mm/bar), a loop that chases it moves the rod by tens of
micrometres a sample. The rod travel (from the motor angle: a 12-bit count is 0.5 um) through
the learned PV curve is quiet, but the curve is only right to its shape error, the fluid the
ports trap and the build/release hysteresis, all slow. So the estimate is complementary:

    r     = p_sensor - PV(y)                         the curve's residual, as the sensor sees it
    r_f  += min(1, k dt / tau) (r - r_f),   k = 1 + (z / z_band)^2,   z = r - r_f
    p_est = PV(y) + r_f

The residual's filter is slow (``tau``) for innovations of the size of the sensor's noise and
fast for large ones (``z_band``: a real change of the residual, the MC running ahead of the
wheels in a fast build, a step of the circuit's fluid, is followed within milliseconds, not
low-passed into a lag the loop would act on). While the sensor is declared invalid
(``sensor_valid`` False: a fault the caller detected) the residual is held and the estimate
runs on the travel alone.

The current gives a third view: the rod's force balance at rest,
p_I = (N K_t i - F_spring(y)) / A, holds to within the friction band +-(F_s + mu_l p A) / A (the
rod sticks anywhere in it). The confidence (0..1) is the product of the sensor's agreement (the
filtered squared innovation against the sensor's own noise) and the current's (how far the
estimate lies outside the friction band around p_I, over ``current_margin``). Transients
(the rotor accelerating) leave the band too: a caller judges the current's view only when the
rod is about at rest (``at_rest``); otherwise it counts as agreeing.

``estimate_step`` is the compiled step on a state array (``E_*``) that the cascade's kernel
calls each sample; ``PressureEstimator`` is the Python face with the PV curve and the nominal
mechanics (another user: a sensor-fault fallback reading ``pressure`` and ``confidence``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ebooster_common import tables
from ebooster_common.arrays import njit_calling

Arr = NDArray[np.float64]
njit = njit_calling(tables)

# --- state e ---------------------------------------------------------------------------------
# filtered residual r_f [Pa], the filtered squared innovation [Pa^2], the estimate [Pa], the
# confidence [-], started (0 before the first sample)
E_RESIDUAL, E_INNOVATION, E_PRESSURE, E_CONFIDENCE, E_STARTED = range(5)
E_N = 5
#: [Pa] beyond this a reading is no brake pressure (1000 bar): the estimate does not take it.
E_LIMIT = 1e8


@njit
def estimate_step(
    e: Arr,
    dt: float,
    tau: float,
    z_band: float,
    sensor_sigma: float,
    p_sensor: float,
    sensor_valid: bool,
    p_travel: float,
    p_current: float,
    current_band: float,
    current_margin: float,
) -> float:
    """One sample (module docstring): the sensor ``p_sensor`` [Pa] (ignored unless
    ``sensor_valid``), the PV curve's pressure at the rod's travel ``p_travel`` [Pa], the
    current's force-balance pressure ``p_current`` [Pa] with its friction half band
    ``current_band`` [Pa] (``current_margin`` [Pa] <= 0: the current is not judged). Returns
    the estimate [Pa]; ``e[E_CONFIDENCE]`` its confidence.

    A sample the state cannot take (a non-finite input, or magnitudes whose squares overflow)
    leaves the state as it was and returns the sensor with confidence 0 (the travel when the
    sensor is not valid), so that one bad sample never poisons the estimates after it."""
    inputs_ok = math.isfinite(p_travel) and math.isfinite(p_current)
    if sensor_valid:
        inputs_ok = inputs_ok and math.isfinite(p_sensor)
    if not inputs_ok or abs(p_travel) > E_LIMIT or (sensor_valid and abs(p_sensor) > E_LIMIT):
        e[E_CONFIDENCE] = 0.0
        fallback = p_sensor if sensor_valid else p_travel
        return float(fallback) if math.isfinite(fallback) else float(e[E_PRESSURE])
    if e[E_STARTED] == 0.0:
        e[E_RESIDUAL] = p_sensor - p_travel if sensor_valid else 0.0
        e[E_INNOVATION] = sensor_sigma * sensor_sigma
        e[E_STARTED] = 1.0
    var = sensor_sigma * sensor_sigma
    if sensor_valid:
        z = p_sensor - p_travel - e[E_RESIDUAL]
        q = z / z_band
        k = dt / tau * (1.0 + q * q) if tau > 0.0 else 1.0
        k = 1.0 if k > 1.0 else k
        e[E_RESIDUAL] += k * z
        a = dt / tau if tau > 0.0 else 1.0
        a = 1.0 if a > 1.0 else a
        e[E_INNOVATION] += a * (z * z - e[E_INNOVATION])
        c_sensor = 1.0 / (1.0 + e[E_INNOVATION] / (9.0 * var))
    else:
        c_sensor = 0.0
    p = p_travel + e[E_RESIDUAL]
    c_current = 1.0
    if current_margin > 0.0:
        off = abs(p - p_current) - current_band
        if off > 0.0:
            x = off / current_margin
            c_current = math.exp(-x * x)
    # Without the sensor the travel and the current still give the estimate its worth.
    conf = c_current * (c_sensor if sensor_valid else 0.5)
    e[E_PRESSURE] = p
    e[E_CONFIDENCE] = conf
    return float(p)


@dataclass(frozen=True)
class Estimate:
    pressure: float  # [Pa]
    confidence: float  # [-] 0..1


@dataclass(frozen=True)
class Mechanics:
    """The nominal rod mechanics the current's view needs (the controller's NominalModel)."""

    ratio: float  # N = 2 pi k_i / lead [rad/m]
    torque_constant: float  # [N m/A]
    piston_area: float  # [m^2]
    spring_preload: float  # [N]
    spring_rate: float  # [N/m]
    static_friction: float  # [N] load free, break-away
    load_friction: float  # [-] per N of rod load


class PressureEstimator:
    """The fused estimate of the module docstring around ``estimate_step``.

    ``pv_travel``/``pv_pressure``: the PV curve [m], [Pa] (strictly increasing), adapted as the
    controller's model is (``set_curve``: y_0 + offset + scale (PV^-1(p) - y_0)); ``tau`` [s]
    the residual's slow time constant, ``z_band`` [Pa] the innovation beyond which it follows
    fast, ``sensor_sigma`` [Pa] the sensor's noise (1 sigma), ``current_margin`` [Pa] the
    current's tolerance outside its friction band (0: not judged)."""

    def __init__(
        self,
        pv_travel: tuple[float, ...],
        pv_pressure: tuple[float, ...],
        mechanics: Mechanics,
        tau: float = 0.05,
        z_band: float = 1e4,
        sensor_sigma: float = 3e3,
        current_margin: float = 5e5,
    ) -> None:
        if len(pv_travel) != len(pv_pressure) or len(pv_travel) < 2:
            raise ValueError("pv_travel and pv_pressure need the same length, >= 2")
        if not (tau >= 0.0 and z_band > 0.0 and sensor_sigma > 0.0 and current_margin >= 0.0):
            raise ValueError("tau >= 0, z_band > 0, sensor_sigma > 0, current_margin >= 0")
        self.pv = np.array(tuple(pv_travel) + tuple(pv_pressure), dtype=np.float64)
        self.m = mechanics
        self.tau, self.z_band, self.sigma = tau, z_band, sensor_sigma
        self.margin = current_margin
        self.scale, self.offset = 1.0, 0.0
        self.e = np.zeros(E_N)

    def set_curve(self, scale: float, offset: float) -> None:
        """The learned PV model's travel scale [-] and offset [m] (pv_adaptation.py)."""
        if not (math.isfinite(scale) and math.isfinite(offset)) or scale <= 0.0:
            raise ValueError(f"PV model needs a finite scale > 0 and offset: {scale}, {offset}")
        self.scale, self.offset = scale, offset

    def curve_pressure(self, travel: float) -> float:
        """Pressure [Pa] of the adapted PV curve at ``travel`` [m]."""
        n = self.pv.size // 2
        y0 = self.pv[0]
        return tables.table(self.pv, 0, n, n, y0 + (travel - y0 - self.offset) / self.scale)

    def current_view(self, current: float, travel: float) -> tuple[float, float]:
        """The current's force-balance pressure [Pa] and its friction half band [Pa]."""
        m = self.m
        f = m.ratio * m.torque_constant * current - m.spring_preload - m.spring_rate * travel
        p = f / m.piston_area
        # the friction's load part grows with the pressure it holds: F_s + mu_l p A
        band = (m.static_friction + m.load_friction * max(p, 0.0) * m.piston_area) / (
            m.piston_area
        )
        return p, band

    def step(
        self,
        dt: float,
        sensor_pressure: float,
        rod_travel: float,
        motor_current: float,
        sensor_valid: bool = True,
        at_rest: bool = True,
    ) -> Estimate:
        """One sample: the sensor [Pa], the rod travel [m], the motor's q current [A]; a
        non-finite sensor reading counts as invalid, a non-finite travel or current leaves
        the estimate and lowers the confidence to 0."""
        if not (math.isfinite(rod_travel) and math.isfinite(motor_current)) or dt <= 0.0:
            self.e[E_CONFIDENCE] = 0.0
            return Estimate(float(self.e[E_PRESSURE]), 0.0)
        valid = sensor_valid and math.isfinite(sensor_pressure)
        p_i, band = self.current_view(motor_current, rod_travel)
        p = estimate_step(
            self.e,
            float(dt),
            self.tau,
            self.z_band,
            self.sigma,
            float(sensor_pressure) if valid else 0.0,
            valid,
            self.curve_pressure(rod_travel),
            p_i,
            band,
            self.margin if at_rest else 0.0,
        )
        return Estimate(p, float(self.e[E_CONFIDENCE]))
