"""How the actuator works, not only where the pressure goes: chatter, reversals, request
smoothness and energy, from time series (no ROS; the offline runner, the benchmarks and the
bag analysis call the same functions).

Inputs are plain arrays on one time base ``t`` [s] (any constant spacing; a bag's topics are
put on the 1 kHz truth base first). Definitions:

* braking: the front-left wheel pressure above ``BRAKING_PRESSURE`` (1 bar);
* ``current_hf_rms_a``: RMS while braking of I* high-passed at ``CHATTER_CUTOFF`` (10 Hz,
  2nd-order Butterworth, causal, run over the whole trace so that it has settled when braking
  starts): what the ball screw and the gear hear, without the brake's own 1-10 Hz shape;
* ``reversals_per_s``: direction reversals of the motor per second of braking. A reversal is
  a crossing of the true motor speed from beyond +``REVERSAL_BAND`` to beyond
  -``REVERSAL_BAND`` or back (a Schmitt trigger: a rotor at rest, or creeping within
  +-1 rad/s = 0.3 mm/s at the rod, does not count);
* ``hold_reversals_per_s``: the same per second of holding: braking, with a target that has
  stayed within +-``HOLD_BAND`` (0.1 bar) of its present value for the last ``HOLD_SETTLE``
  (0.3 s);
* ``request_rate_max_mps3``: the largest |change| of the deceleration request over
  ``RATE_WINDOW`` (100 ms) divided by it, in both directions, outside windows in which the
  emergency source braked; ``ego_jerk_max_mps3`` the same on the ego's acceleration;
* ``electrical_energy_j``, ``copper_loss_j``: energy into the drive and dissipated in its
  windings over the trace [J] (cumulative inputs: last minus first).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import signal  # type: ignore[import-untyped]

Array = NDArray[np.float64]

BRAKING_PRESSURE = 1e5  # [Pa] wheel pressure counted as braking
CHATTER_CUTOFF = 10.0  # [Hz] high-pass corner of the I* chatter figure
REVERSAL_BAND = 1.0  # [rad/s] at the motor: the Schmitt trigger's half width
HOLD_BAND = 1e4  # [Pa] a target within +-0.1 bar of its present value ...
HOLD_SETTLE = 0.3  # [s] ... for this long is held
RATE_WINDOW = 0.1  # [s] averaging window of the request's and the ego's rates


def _dt(t: Array) -> float:
    if len(t) < 2:
        raise ValueError("need at least two samples")
    d = float(np.median(np.diff(t)))
    if not d > 0.0:
        raise ValueError("t must increase")
    return d


def highpass_rms(t: Array, x: Array, mask: NDArray[np.bool_], cutoff: float) -> float:
    """RMS over ``mask`` of ``x`` high-passed at ``cutoff`` [Hz] (NaN: an empty mask)."""
    if not mask.any():
        return math.nan
    fs = 1.0 / _dt(t)
    sos = signal.butter(2, cutoff, btype="highpass", fs=fs, output="sos")
    y = signal.sosfilt(sos, np.asarray(x, dtype=float))
    return float(np.sqrt(np.mean(y[mask] ** 2)))


def reversal_flags(w: Array, band: float = REVERSAL_BAND) -> NDArray[np.bool_]:
    """True at the samples where the Schmitt-triggered direction of ``w`` flips."""
    d = np.where(w > band, 1, np.where(w < -band, -1, 0))
    nz = np.flatnonzero(d)
    flags = np.zeros(len(w), dtype=bool)
    if nz.size > 1:
        flips = nz[1:][d[nz[1:]] != d[nz[:-1]]]
        flags[flips] = True
    return flags


def per_second(t: Array, events: NDArray[np.bool_], mask: NDArray[np.bool_]) -> float:
    """Events inside ``mask`` per second of ``mask`` (NaN: an empty mask)."""
    n = int(mask.sum())
    if n == 0:
        return math.nan
    return float(np.sum(events & mask) / (n * _dt(t)))


def held(t: Array, target: Array, band: float = HOLD_BAND, settle: float = HOLD_SETTLE) -> Any:
    """True where ``target`` stayed within +-``band`` of its present value for ``settle``."""
    k = max(1, round(settle / _dt(t)))
    n = len(target)
    out = np.zeros(n, dtype=bool)
    if n <= k:
        return out
    win = np.lib.stride_tricks.sliding_window_view(np.asarray(target, dtype=float), k + 1)
    now = win[:, -1:]
    out[k:] = np.all(np.abs(win - now) <= band, axis=1)
    return out


def rate_max(t: Array, x: Array, valid: NDArray[np.bool_], window: float = RATE_WINDOW) -> float:
    """Largest |x(t) - x(t - window)| / window over the windows wholly inside ``valid``."""
    k = max(1, round(window / _dt(t)))
    if len(x) <= k:
        return math.nan
    r = np.abs(x[k:] - x[:-k]) / (k * _dt(t))
    # a window counts when every sample in it is valid
    bad = np.concatenate(([0], np.cumsum(~valid)))
    ok = (bad[k + 1 :] - bad[: len(x) - k]) == 0
    return float(r[ok].max()) if ok.any() else math.nan


def figures(
    t: Array,
    *,
    p_wheel: Array,
    current_ref: Array | None = None,
    motor_speed: Array | None = None,
    p_target: Array | None = None,
    decel_cmd: Array | None = None,
    emergency: Array | None = None,
    accel: Array | None = None,
    electrical_energy: Array | None = None,
    copper_energy: Array | None = None,
) -> dict[str, float]:
    """The figures of the module docstring for the inputs given (arrays of ``len(t)``)."""
    t = np.asarray(t, dtype=float)
    braking = np.asarray(p_wheel) > BRAKING_PRESSURE
    out: dict[str, float] = {"braking_s": float(braking.sum() * _dt(t))}
    if current_ref is not None:
        out["current_hf_rms_a"] = highpass_rms(t, current_ref, braking, CHATTER_CUTOFF)
    if motor_speed is not None:
        flips = reversal_flags(np.asarray(motor_speed, dtype=float))
        out["reversals_per_s"] = per_second(t, flips, braking)
        if p_target is not None:
            hold = braking & held(t, np.asarray(p_target, dtype=float))
            out["hold_s"] = float(hold.sum() * _dt(t))
            out["hold_reversals_per_s"] = per_second(t, flips, hold)
    calm = np.ones(len(t), dtype=bool)
    if emergency is not None:
        calm = np.asarray(emergency) <= 0.0
    if decel_cmd is not None:
        out["request_rate_max_mps3"] = rate_max(t, np.asarray(decel_cmd, dtype=float), calm)
    if accel is not None:
        out["ego_jerk_max_mps3"] = rate_max(t, np.asarray(accel, dtype=float), calm)
    if electrical_energy is not None:
        out["electrical_energy_j"] = float(electrical_energy[-1] - electrical_energy[0])
    if copper_energy is not None:
        out["copper_loss_j"] = float(copper_energy[-1] - copper_energy[0])
    return out
