"""The plant's parameter spread: relative changes of its true parameters, as real parts differ
from one car to the next (issue #4's box: PV stiffness +-15 %, rod friction +-30 %, pad mu
+-20 %, vehicle mass 0..+40 %), and the sensors' noise.

One definition for the control benchmarks (benchmarks/bench_control.py), the Monte-Carlo runs
and the validation campaigns (ebooster_tools.campaign).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ebooster_common import paramspec
from ebooster_plant.params import PlantParams

#: The sensors' noise levels (1 sigma) that ``Spread.sensor_noise`` scales.
NOISE_PARAMETERS = (
    "sensors.pressure_noise",
    "sensors.current_noise",
    "sensors.travel_noise",
    "sensors.wheel_speed_noise",
    "sensors.accel_noise",
    "sensors.radar_range_noise",
    "sensors.radar_rate_noise",
)


@dataclass(frozen=True)
class Spread:
    """Relative changes of the plant's true parameters (1.0 = nominal)."""

    stiffness: float = 1.0
    friction: float = 1.0
    pad_mu: float = 1.0
    mass: float = 1.0
    sensor_noise: float = 1.0

    @property
    def label(self) -> str:
        return (
            f"k{self.stiffness - 1:+.0%} f{self.friction - 1:+.0%} "
            f"mu{self.pad_mu - 1:+.0%} m{self.mass - 1:+.0%}"
        )


def changes(pp: PlantParams, s: Spread) -> dict[str, Any]:
    """The dotted-key changes that make plant ``pp`` the spread plant ``s``.

    Stiffness scales the wheel PV curves (the stiff slope and, inversely, the take-up volume) and
    the MC/line compliances; friction scales every rod friction term; sensor noise every noise
    level of ``NOISE_PARAMETERS``."""
    h, tr, b, v = pp.hydraulics, pp.transmission, pp.brakes, pp.vehicle
    ch: dict[str, Any] = {
        "hydraulics.front_pv_stiffness": h.front_pv_stiffness * s.stiffness,
        "hydraulics.rear_pv_stiffness": h.rear_pv_stiffness * s.stiffness,
        "hydraulics.front_pv_soft_volume": h.front_pv_soft_volume / s.stiffness,
        "hydraulics.rear_pv_soft_volume": h.rear_pv_soft_volume / s.stiffness,
        "hydraulics.mc_compliance": h.mc_compliance / s.stiffness,
        "hydraulics.line_compliance": h.line_compliance / s.stiffness,
        "transmission.coulomb_friction": tr.coulomb_friction * s.friction,
        "transmission.static_friction": tr.static_friction * s.friction,
        "transmission.load_friction": tr.load_friction * s.friction,
        "transmission.viscous_friction": tr.viscous_friction * s.friction,
        "brakes.front_pad_mu": b.front_pad_mu * s.pad_mu,
        "brakes.rear_pad_mu": b.rear_pad_mu * s.pad_mu,
        "vehicle.mass": v.mass * s.mass,
    }
    if s.sensor_noise != 1.0:
        flat = paramspec.to_flat(pp)
        ch.update({k: flat[k] * s.sensor_noise for k in NOISE_PARAMETERS})
    return ch


def spread_plant(pp: PlantParams, s: Spread) -> PlantParams:
    """The plant ``pp`` with the spread ``s`` applied (see :func:`changes`)."""
    return paramspec.replace_flat(pp, changes(pp, s))
