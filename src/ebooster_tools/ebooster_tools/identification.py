"""Identification of the booster and the brake from what a car logs (no ROS).

Input: a ``Record`` per run, the signals of /ebooster/state (1 kHz: motor angle, measured
i_q, MC pressure, drive state, ABS and backup flags), /ebooster/motor_cmd (I*, by the sample
it answers) and /vehicle/state (100 Hz: speed, accelerometer, drive torque). Never the truth.
Each fit is a least-squares problem with its parameter covariance (the residuals' variance
times (J^T J)^-1, samples thinned to about one per correlation length of the filtered
signals); a parameter whose relative standard error exceeds ``IDENTIFIABLE`` (of its prior
value, the configured nominal) is reported as not identifiable, fixed at that prior and the
others refitted without it.

* Dead time: the lag L [samples] that best explains the measured current by I* (least squares
  of i_q[k] on I*[k - L] and a constant; the current loop settles within a sample); the dead
  time from the sample a command answers to the drive applying it is (L - 1) samples (the
  last sample of L is the tick in which the drive follows). It is the sensor delay plus the
  ECU's hop together.
* Rod mechanics (paper eq. (5)-(6) at the rod, x = motor angle / N):
      N K_t i_q = m_eq x'' + A p + F_0 + k x + sgn(x') (F_c + mu_l A p) + b x'
  over the samples that slide (|x'| above ``SLIDE_SPEED``, off the end stops), every column
  smoothed by the same Savitzky-Golay filter (x' and x'' its derivatives). A (the MC bore)
  and N (gear, screw lead) are geometry, taken from the nominal model. m_eq = m + J_m N^2 and
  b = b_rod + b_bearing N^2: only the sums act at the rod; the moving mass and the bearing's
  share are kept at the nominal model's.
* PV curve: the quasi-static samples (|x'| < ``STATIC_SPEED``, p > ``PV_MIN_PRESSURE``) fitted
  with x = x_0 + h sgn(x')/2 + a (1 - exp(-p / p_s)) + c p: port point, build-release
  hysteresis h, the calipers' take-up volume (a, p_s) and the stiff part c (calipers, hoses,
  MC, per piston area). The output is the curve as a table at the nominal model's pressures.
* Brake effectiveness: over the braking and coasting vehicle samples above ``MIN_SPEED``,
      -a_x + T_d / (r m_nom) = theta max(p(t - tau) - p_0, 0) + c_0 + c_2 v^2
  (accelerometer a_x, drive torque T_d, MC pressure p shifted by the lag tau that fits best,
  pushout p_0 nominal): theta is the deceleration per pascal, mass and pad mu together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares  # type: ignore[import-untyped]
from scipy.signal import butter, filtfilt, savgol_filter  # type: ignore[import-untyped]

Array = NDArray[np.float64]
BAR = 1e5
G = 9.80665
#: Relative standard error (of the prior) above which a parameter is not identifiable.
IDENTIFIABLE = 0.1
SLIDE_SPEED = 0.006  # [m/s] 3 x the plant class's Stribeck speed: Coulomb friction only
#: The rod fit's zero-phase low-pass (4th-order Butterworth, forward and back) on every
#: column; the speed and acceleration are differences of the filtered travel, so each term of
#: the equation sees the same filter [Hz], and its window (1.5 periods) [samples].
ROD_BANDWIDTH = 15.0
ROD_WINDOW = 101
STATIC_SPEED = 0.004  # [m/s] MC and wheels within ~0.1 bar
PV_MIN_PRESSURE = 0.3 * BAR
MIN_SPEED = 3.0  # [m/s]
WINDOW = 21  # [samples] Savitzky-Golay window of the rod fit
REST_TRAVEL = 3e-4  # [m] the rod is off its rest stop above this
#: Prior of the viscous friction at the rod, bearings included (the nominal model has none):
#: the order of a ball screw's seals and grease [N s/m].
VISCOUS_PRIOR = 250.0


@dataclass(frozen=True)
class Record:
    """One run's logged signals: booster samples (``t``, 1 kHz) and vehicle samples (``vt``)."""

    t: Array  # [s] sample time (the sample's stamp)
    angle: Array  # [rad] motor angle
    iq: Array  # [A] measured q current
    p: Array  # [Pa] MC pressure
    ok: NDArray[np.bool_]  # drive OK, no ABS, no backup
    cmd: Array  # [A] I* answering each sample (NaN: none)
    vt: Array  # [s]
    speed: Array  # [m/s]
    accel: Array  # [m/s^2] accelerometer
    drive: Array  # [N m] drive torque at the wheels

    @property
    def period(self) -> float:
        return float(np.median(np.diff(self.t))) if len(self.t) > 1 else 1e-3


@dataclass(frozen=True)
class Nominal:
    """The configured models the fit starts from (priors) and the geometry it keeps."""

    ratio: float  # [rad/m] N
    piston_area: float  # [m^2]
    torque_constant: float
    rotor_inertia: float
    moving_mass: float
    coulomb_friction: float
    load_friction: float
    viscous_friction: float  # [N s/m] at the rod, bearings included
    spring_rate: float
    spring_preload: float
    pv_travel: tuple[float, ...]
    pv_pressure: tuple[float, ...]
    effectiveness: float  # [m/s^2 per Pa]
    mass: float  # [kg] incl. the rotating parts
    wheel_radius: float
    pushout: float  # [Pa]


@dataclass(frozen=True)
class Estimate:
    name: str
    value: float
    std: float
    unit: str
    identifiable: bool
    prior: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "value": float(self.value),
            "std": float(self.std),
            "unit": self.unit,
            "identifiable": bool(self.identifiable),
            "prior": float(self.prior),
        }


@dataclass
class Result:
    estimates: dict[str, Estimate] = field(default_factory=dict)
    pv_travel: tuple[float, ...] = ()  # fitted curve at the nominal pressures [m]
    pv_pressure: tuple[float, ...] = ()
    pv_range: tuple[float, float] = (0.0, 0.0)  # [Pa] pressures the fit saw
    pv_q: Array | None = None  # the PV model's parameters (pv_model)
    samples: dict[str, int] = field(default_factory=dict)

    def get(self, name: str) -> Estimate | None:
        e = self.estimates.get(name)
        return e if e is not None and e.identifiable else None


def _covariance(jac: Array, resid: Array, thin: int) -> Array:
    """Parameter covariance of a least-squares fit, s^2 (J^T J)^-1 with s^2 the residuals'
    variance, inflated by ``thin``: neighbouring samples are correlated over that many (the
    fit has about n / thin independent ones)."""
    n, k = jac.shape
    s2 = float(resid @ resid) / max(n - k * thin, 1.0)
    return np.asarray(s2 * thin * np.linalg.pinv(jac.T @ jac))


def _linear_fit(
    x: Array, y: Array, names: list[str], priors: list[float], thin: int
) -> tuple[dict[str, float], dict[str, float], set[str]]:
    """y = x theta by least squares; parameters badly determined (relative std of the prior
    above IDENTIFIABLE) are fixed at their prior one at a time, worst first. Returns values,
    standard errors, the names fixed."""
    free = list(range(len(names)))
    fixed: set[str] = set()
    pri = np.array(priors, dtype=np.float64)
    while True:
        rhs = (
            y
            - x[:, [i for i in range(len(names)) if i not in free]]
            @ pri[[i for i in range(len(names)) if i not in free]]
        )
        xf = x[:, free]
        scale = np.maximum(np.abs(pri[free]), 1e-300)
        sol, *_ = np.linalg.lstsq(xf * scale, rhs, rcond=None)
        theta = sol * scale
        resid = rhs - xf @ theta
        # In the scaled parameters (the columns span ~10 decades: pinv would drop them).
        cov = _covariance(xf * scale, resid, thin)
        std = np.sqrt(np.maximum(np.diag(cov), 0.0)) * scale
        rel = std / scale
        worst = int(np.argmax(rel)) if len(rel) else -1
        if worst < 0 or rel[worst] <= IDENTIFIABLE:
            break
        fixed.add(names[free[worst]])
        del free[worst]
    values = {n: float(p) for n, p in zip(names, pri, strict=True)}
    stds = {n: math.nan for n in names}
    for j, i in enumerate(free):
        values[names[i]] = float(theta[j])
        stds[names[i]] = float(std[j])
    return values, stds, fixed


def dead_time(records: list[Record], max_lag: int = 10) -> tuple[float, float, int]:
    """(dead time [s], its standard error [s], samples used): see the module docstring."""
    best: tuple[float, int, int] | None = None
    for lag in range(1, max_lag + 1):
        rss = 0.0
        used = 0
        for r in records:
            k = np.arange(lag, len(r.t))
            ok = r.ok[k] & r.ok[k - lag] & np.isfinite(r.cmd[k - lag])
            ok &= np.abs(r.cmd[k - lag]) > 1.0
            k = k[ok]
            if len(k) < 50:
                continue
            x = np.column_stack([r.cmd[k - lag], np.ones(len(k))])
            sol, *_ = np.linalg.lstsq(x, r.iq[k], rcond=None)
            e = r.iq[k] - x @ sol
            rss += float(e @ e) / len(k)
            used += len(k)
        if used and (best is None or rss < best[0]):
            best = (rss, lag, used)
    if best is None:
        return math.nan, math.nan, 0
    period = records[0].period
    return (best[1] - 1) * period, 0.5 * period, best[2]


def fit_rod(records: list[Record], nom: Nominal) -> tuple[dict[str, Estimate], int]:
    """The rod mechanics (module docstring); estimates and the samples used."""
    rows: list[Array] = []
    rhs: list[Array] = []
    for r in records:
        dt = r.period
        b, a_ = butter(4, 2.0 * ROD_BANDWIDTH * dt)
        pad = 3 * max(len(a_), len(b))
        if len(r.t) <= 3 * pad + ROD_WINDOW:
            continue

        def f(z: Array, b: Array = b, a_: Array = a_) -> Array:
            return np.asarray(filtfilt(b, a_, z))

        x = r.angle / nom.ratio
        xs = f(x)
        v = np.gradient(xs, dt)
        a = np.gradient(v, dt)
        sg = np.sign(v)
        ap = nom.piston_area * r.p
        # Sliding over the whole filter window: the raw speed of the same sign, above half
        # the threshold, at every sample of it (friction is Coulomb's, not the stick band).
        raw_v = np.gradient(x, dt)
        slides = ((np.sign(raw_v) == sg) & (np.abs(raw_v) > 0.5 * SLIDE_SPEED)).astype(float)
        win = np.ones(ROD_WINDOW)
        ok = (np.abs(v) > SLIDE_SPEED) & (np.convolve(slides, win, "same") > ROD_WINDOW - 0.5)
        ok &= np.convolve(r.ok.astype(float), win, "same") > ROD_WINDOW - 0.5
        ok &= xs > REST_TRAVEL
        ok[:ROD_WINDOW] = False
        ok[-ROD_WINDOW:] = False
        idx = np.flatnonzero(ok)
        if not len(idx):
            continue
        cols = np.column_stack(
            [nom.ratio * f(r.iq), -a, -np.ones_like(x), -xs, -f(sg), -f(sg * ap), -v]
        )
        rows.append(cols[idx])
        rhs.append(f(ap)[idx])
    names = ["torque_constant", "inertia", "spring_preload", "spring_rate"]
    names += ["coulomb_friction", "load_friction", "viscous_friction"]
    m_eq = nom.moving_mass + nom.rotor_inertia * nom.ratio**2
    priors = [nom.torque_constant, m_eq, nom.spring_preload, nom.spring_rate]
    priors += [nom.coulomb_friction, nom.load_friction, nom.viscous_friction]
    units = ["N m/A", "kg", "N", "N/m", "N", "-", "N s/m"]
    if not rows:
        return {
            n: Estimate(n, p, math.nan, u, False, p)
            for n, p, u in zip(names, priors, units, strict=True)
        }, 0
    xm, ym = np.concatenate(rows), np.concatenate(rhs)
    values, stds, fixed = _linear_fit(xm, ym, names, priors, ROD_WINDOW)
    out = {
        n: Estimate(n, values[n], stds[n], u, n not in fixed, p)
        for n, p, u in zip(names, priors, units, strict=True)
    }
    # The rotor's share of the inertia (the moving mass kept at the nominal model's).
    e = out.pop("inertia")
    out["rotor_inertia"] = Estimate(
        "rotor_inertia",
        (e.value - nom.moving_mass) / nom.ratio**2,
        e.std / nom.ratio**2,
        "kg m^2",
        e.identifiable,
        nom.rotor_inertia,
    )
    return out, len(ym)


def pv_model(q: Array, p: Array, s: Array) -> Array:
    """Travel [m] of the PV model at pressure ``p`` [Pa], direction ``s`` (+1 build, -1
    release, 0 at rest): q = (x_0, h, a, p_s [bar], c [m/bar])."""
    x0, h, a, ps, c = q
    pb = p / BAR
    return np.asarray(x0 + 0.5 * h * s + a * (1.0 - np.exp(-pb / ps)) + c * pb)


def fit_pv(records: list[Record], nom: Nominal) -> tuple[dict[str, Estimate], Array, int, Array]:
    """The PV curve (module docstring): estimates (x_0, hysteresis, and the curve's travel
    beyond the port point at 10 and 80 bar), the parameters q, the samples used and their
    pressure range."""
    xs_, ps_, ss_ = [], [], []
    for r in records:
        if len(r.t) < 3 * WINDOW:
            continue
        x = r.angle / nom.ratio
        v = savgol_filter(x, WINDOW, 2, deriv=1, delta=r.period)
        ok = r.ok & (np.abs(v) < STATIC_SPEED) & (r.p > PV_MIN_PRESSURE)
        ok &= np.convolve(r.ok.astype(float), np.ones(WINDOW) / WINDOW, "same") > 0.999
        s = np.where(v > 0.2 * STATIC_SPEED, 1.0, np.where(v < -0.2 * STATIC_SPEED, -1.0, 0.0))
        idx = np.flatnonzero(ok)[::5]
        xs_.append(savgol_filter(x, WINDOW, 2)[idx])
        ps_.append(r.p[idx])
        ss_.append(s[idx])
    names = ["pv_port_travel", "pv_hysteresis", "pv_travel_10bar", "pv_travel_80bar"]
    units = ["m", "m", "m", "m"]
    ty, tp = np.array(nom.pv_travel), np.array(nom.pv_pressure)
    priors = [ty[0], 0.0, float(np.interp(10 * BAR, tp, ty) - ty[0])]
    priors.append(float(np.interp(80 * BAR, tp, ty) - ty[0]))
    if not xs_ or sum(len(z) for z in xs_) < 50:
        return (
            {
                n: Estimate(n, p, math.nan, u, False, p)
                for n, p, u in zip(names, priors, units, strict=True)
            },
            np.zeros(5),
            0,
            np.zeros(2),
        )
    x, p, s = np.concatenate(xs_), np.concatenate(ps_), np.concatenate(ss_)
    q0 = np.array([ty[0], 0.0, 0.005, 3.0, 1e-4])
    sol = least_squares(
        lambda q: pv_model(q, p, s) - x,
        q0,
        bounds=([0.0, -0.002, 0.0, 0.2, 0.0], [0.01, 0.002, 0.03, 50.0, 1e-3]),
        x_scale=[1e-3, 1e-4, 1e-3, 1.0, 1e-5],
    )
    q = np.asarray(sol.x)
    qs = np.array([1e-3, 1e-4, 1e-3, 1.0, 1e-5])
    cov = _covariance(sol.jac * qs, sol.fun, 5) * np.outer(qs, qs)

    # Derived quantities and their standard errors (the Jacobian of each in q).
    def lin(fun: Any) -> tuple[float, float]:
        v0 = float(fun(q))
        g = np.zeros(5)
        for i in range(5):
            dq = np.zeros(5)
            dq[i] = 1e-6 * max(abs(q[i]), 1e-6)
            g[i] = (float(fun(q + dq)) - v0) / dq[i]
        return v0, float(math.sqrt(max(g @ cov @ g, 0.0)))

    zero = np.zeros(1)
    vals = [
        lin(lambda z: z[0]),
        lin(lambda z: z[1]),
        lin(lambda z: pv_model(z, np.array([10 * BAR]), zero)[0] - z[0]),
        lin(lambda z: pv_model(z, np.array([80 * BAR]), zero)[0] - z[0]),
    ]
    out: dict[str, Estimate] = {}
    p_hi = float(np.percentile(p, 99.5))
    for n, (val, sd), u, pr in zip(names, vals, units, priors, strict=True):
        ok = sd <= IDENTIFIABLE * max(abs(pr), 1e-4)
        if n == "pv_travel_80bar":
            ok = ok and p_hi >= 70 * BAR
        out[n] = Estimate(n, val, sd, u, bool(ok), pr)
    return out, q, len(x), np.array([float(np.min(p)), p_hi])


def fit_brake(records: list[Record], nom: Nominal) -> tuple[dict[str, Estimate], int]:
    """The brake effectiveness (module docstring), the lag tau searched over 0-100 ms."""
    names = ["effectiveness", "road_load_c0", "road_load_c2", "brake_lag"]
    priors = [nom.effectiveness, 0.1, 4e-4, 0.03]
    units = ["m/s^2/Pa", "m/s^2", "1/m", "s"]
    best: tuple[float, float, dict[str, float], dict[str, float], set[str], int] | None = None
    for tau in np.arange(0.0, 0.101, 0.01):
        xs, ys = [], []
        for r in records:
            if len(r.vt) < 10:
                continue
            pt = np.interp(r.vt - tau, r.t, r.p)
            okt = np.interp(r.vt - tau, r.t, r.ok.astype(float)) > 0.999
            sel = okt & (r.speed > MIN_SPEED)
            pe = np.maximum(pt - nom.pushout, 0.0)
            y = -r.accel + r.drive / (nom.wheel_radius * nom.mass)
            xs.append(np.column_stack([pe, np.ones_like(pe), r.speed**2])[sel])
            ys.append(y[sel])
        if not xs:
            continue
        x, y = np.concatenate(xs), np.concatenate(ys)
        if len(y) < 20 or not np.any(x[:, 0] > 5 * BAR):
            continue
        values, stds, fixed = _linear_fit(x, y, names[:3], priors[:3], 3)
        resid = y - x @ np.array([values[n] for n in names[:3]])
        rss = float(resid @ resid)
        if best is None or rss < best[0]:
            best = (rss, float(tau), values, stds, fixed, len(y))
    if best is None:
        return {
            n: Estimate(n, p, math.nan, u, False, p)
            for n, p, u in zip(names, priors, units, strict=True)
        }, 0
    _, tau, values, stds, fixed, n_used = best
    out = {
        n: Estimate(n, values[n], stds[n], u, n not in fixed, p)
        for n, p, u in zip(names[:3], priors[:3], units[:3], strict=True)
    }
    out["brake_lag"] = Estimate("brake_lag", tau, 0.005, "s", True, priors[3])
    return out, n_used


def identify(records: list[Record], nom: Nominal) -> Result:
    """Every fit on the records."""
    res = Result()
    d, d_std, n_d = dead_time(records)
    res.estimates["dead_time"] = Estimate("dead_time", d, d_std, "s", n_d > 0, 0.0015)
    res.samples["dead_time"] = n_d
    rod, n_rod = fit_rod(records, nom)
    res.estimates.update(rod)
    res.samples["rod"] = n_rod
    pv, q, n_pv, prange = fit_pv(records, nom)
    res.estimates.update(pv)
    res.samples["pv"] = n_pv
    if n_pv:
        pp = np.array(nom.pv_pressure)
        ys = pv_model(q, pp, np.zeros_like(pp))
        ys[0] = q[0]
        res.pv_travel = tuple(float(y) for y in ys)
        res.pv_pressure = tuple(float(p) for p in pp)
        res.pv_range = (float(prange[0]), float(prange[1]))
        res.pv_q = q
    br, n_br = fit_brake(records, nom)
    res.estimates.update(br)
    res.samples["brake"] = n_br
    return res
