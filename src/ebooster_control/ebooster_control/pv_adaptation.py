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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ebooster_common.paramspec import ConfigError, param
from ebooster_control.cascade import interp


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

    def validate(self) -> None:
        if not self.scale_min <= self.initial_scale <= self.scale_max:
            raise ConfigError("adaptation.initial_scale must be within scale_min..scale_max")
        if abs(self.initial_offset) > self.offset_max:
            raise ConfigError("adaptation.initial_offset must be within +-offset_max")


class PvAdaptation:
    """The estimator of the module docstring; ``scale`` [-] and ``offset`` [m] are its model."""

    def __init__(
        self, p: PvAdaptationParams, pv_travel: tuple[float, ...], pv_pressure: tuple[float, ...]
    ) -> None:
        self.p = p
        self._pv_y, self._pv_p = pv_travel, pv_pressure
        self.scale, self.offset = (p.initial_scale, p.initial_offset) if p.enabled else (1.0, 0.0)
        # Covariance of (scale, offset): [[p_ss, p_so], [p_so, p_oo]].
        self.p_ss, self.p_so, self.p_oo = p.scale_sigma**2, 0.0, p.offset_sigma**2
        self._since = 0.0  # time since the last update [s]
        self._quiet = p.settle_time  # time since the valves were last busy [s]
        self._vented = False  # the rod was behind the ports since the last update
        self.updates = 0

    def reset(self) -> None:
        """Back to the nominal curve with the start-up uncertainty (service, new calipers)."""
        self.scale, self.offset = 1.0, 0.0
        self.p_ss, self.p_so, self.p_oo = self.p.scale_sigma**2, 0.0, self.p.offset_sigma**2
        self.updates = 0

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
        p = self.p
        self._quiet = 0.0 if valves_busy else self._quiet + dt
        self._since += dt
        y0 = self._pv_y[0]
        self._vented = self._vented or rod_travel < y0
        if not p.enabled or self._since < p.period - 1e-9:
            return False
        finite = all(math.isfinite(v) for v in (rod_travel, pressure, motor_speed))
        if not (
            finite
            and trusted
            and self._quiet >= p.settle_time
            and pressure >= p.min_pressure
            and abs(motor_speed) < p.quasi_static_speed
        ):
            return False
        self._since = 0.0
        x = interp(pressure, self._pv_p, self._pv_y) - y0
        z = rod_travel - y0
        # Predict: a random walk over one period, and a new brake's offset (the fluid the
        # ports trapped on the way in), the uncertainty never above start-up's.
        q_o = p.offset_drift**2 * p.period + (p.offset_brake_sigma**2 if self._vented else 0.0)
        self._vented = False
        pss = min(self.p_ss + p.scale_drift**2 * p.period, p.scale_sigma**2)
        poo = min(self.p_oo + q_o, p.offset_sigma**2)
        lim = math.sqrt(pss * poo)
        pso = min(max(self.p_so, -lim), lim)
        # Update with H = (x, 1).
        ph_s, ph_o = pss * x + pso, pso * x + poo  # P H^T
        s = x * ph_s + ph_o + p.travel_noise**2
        k_s, k_o = ph_s / s, ph_o / s
        nu = z - (self.offset + self.scale * x)
        if nu * nu > p.gate**2 * s:  # not the curve: a transient or a fault (the monitor's)
            self.p_ss, self.p_so, self.p_oo = pss, pso, poo
            return False
        self.p_ss, self.p_so, self.p_oo = pss - k_s * ph_s, pso - k_s * ph_o, poo - k_o * ph_o
        scale = self.scale + k_s * nu
        bounded = min(max(scale, p.scale_min), p.scale_max)
        # A bounded scale takes the offset that fits the data best with it (the estimate's
        # mean given the scale), not the one that went with the unbounded scale.
        offset = self.offset + k_o * nu + self.p_so / self.p_ss * (bounded - scale)
        self.scale, self.offset = bounded, min(max(offset, -p.offset_max), p.offset_max)
        self.updates += 1
        return True
