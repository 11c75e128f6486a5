"""The learned PV model kept across restarts, as an ECU keeps it in non-volatile memory (no ROS).

The PV adaptation (pv_adaptation.py) learns this car's curve in its first brakes. Without a
memory every start is a first brake after a service reset: the nominal curve and the start-up
uncertainty, the largest overshoot of the control benchmark and the monitor's widest band.
``CurveStore`` writes the model and its covariance (``STORED``) when it changed and the brake
is released, and reads them at start-up:

- only while the plausibility monitor trusts booster and sensors (a model learned just before
  a detected fault is not kept);
- keyed on the nominal PV curve (``nominal_key``): a model learned against another curve (a new
  calibration, another booster variant) is refused;
- checked against the filter's own bounds and for a positive-definite covariance; anything
  refused leaves the configured start-up model (``initial_scale``, ``initial_offset``, the
  start-up sigmas) and says why (ebooster_common.nvm has the file format).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path

from ebooster_common import nvm
from ebooster_control.monitor import OK, PlausibilityMonitor
from ebooster_control.pv_adaptation import AP_TABLES, PvAdaptation

KIND = "ebooster_control/pv_model"
#: The model (scale [-], offset [m]) and its covariance (P_ss [-], P_so [m], P_oo [m^2]).
STORED = ("scale", "offset", "p_ss", "p_so", "p_oo")


def nominal_key(a: PvAdaptation) -> str:
    """What a stored model is relative to: a hash of the nominal PV curve's table."""
    return hashlib.sha256(a.pa[AP_TABLES:].tobytes()).hexdigest()[:16]


def snapshot(a: PvAdaptation) -> dict[str, float]:
    return {n: float(getattr(a, n)) for n in STORED}


def check(a: PvAdaptation, v: Mapping[str, float]) -> None:
    """ValueError unless ``v`` is a model this filter could have learned."""
    p = a.p
    if not p.scale_min <= v["scale"] <= p.scale_max:
        raise ValueError(f"scale {v['scale']:.4f} outside {p.scale_min}..{p.scale_max}")
    if abs(v["offset"]) > p.offset_max:
        raise ValueError(f"offset {v['offset'] * 1e3:.3f} mm beyond +-{p.offset_max * 1e3:.3f} mm")
    p_ss, p_so, p_oo = v["p_ss"], v["p_so"], v["p_oo"]
    if not (p_ss > 0.0 and p_oo > 0.0 and p_ss * p_oo > p_so * p_so):
        raise ValueError(f"covariance ({p_ss:.3g}, {p_so:.3g}, {p_oo:.3g}) not positive definite")


class CurveStore:
    """The monitor's PV model (the cascade follows it, monitor.supervised_step) in ``path``."""

    def __init__(self, path: Path, monitor: PlausibilityMonitor) -> None:
        self.path = path
        self.monitor = monitor
        # what the file is known to hold: nothing new at start-up (the configured model)
        self._written = snapshot(monitor.adaptation)

    def load(self) -> str:
        """Start from the stored model; the message says what was restored. StoreError or
        ValueError (the model unchanged) with the reason it was refused."""
        a = self.monitor.adaptation
        v = nvm.read_record(self.path, KIND, nominal_key(a), STORED)
        check(a, v)
        self.monitor.restore_curve(v)
        self._written = snapshot(a)
        return (
            f"PV model restored from {self.path.name}: scale {v['scale']:.4f}, offset "
            f"{v['offset'] * 1e3:+.3f} mm, sigma {v['p_ss'] ** 0.5:.4f} / "
            f"{v['p_oo'] ** 0.5 * 1e3:.3f} mm"
        )

    def due(self, released: bool) -> dict[str, float] | None:
        """The model to write now (None: nothing to write): it changed since it was last
        written or read (or since start-up), the brake is released and the monitor trusts
        booster and sensors."""
        if not released or self.monitor.level != OK:
            return None
        v = snapshot(self.monitor.adaptation)
        return None if v == self._written else v

    def write(self, v: dict[str, float]) -> None:
        """Write ``v`` (from ``due``); StoreError or OSError when it could not be."""
        nvm.write_record(self.path, KIND, nominal_key(self.monitor.adaptation), v)
        self._written = v
