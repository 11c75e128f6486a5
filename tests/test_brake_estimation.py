"""The inverse model's online brake-effectiveness estimate (``EffectivenessEstimator`` in
ebooster_control/inverse_model.py): it converges on a synthetic car and on the spread plant to
the effectiveness computed by hand from the plant's parameters, it holds (learns nothing) under
ABS slip, at standstill, without excitation and on non-finite input, it stays in its bounds,
and the Fig. 10 speed following error on the worst spread corner stays within its bound
(through the ROS-free core, ``ebooster_tools.offline``)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import bench_control as bench
import pytest

from ebooster_control import inverse_model as im
from ebooster_control.inverse_model import (
    SOURCE_ACC,
    BrakeRequestManager,
    EffectivenessEstimator,
    brake_deceleration,
    road_load,
)
from ebooster_tools import offline

DT = 0.01  # [s] the inverse model's period (100 Hz), also the vehicle state's


class SyntheticCar:
    """A car with the inverse model's own structure: the wheel pressure follows the target
    through the model's lag (``reference_lag``), the brakes give ``theta`` times the nominal
    deceleration per unit pressure, the road load is the nominal one; constant speed."""

    def __init__(self, m: BrakeRequestManager, theta: float, speed: float = 20.0) -> None:
        self.m, self.theta, self.speed = m, theta, speed
        self.p_wheel = 0.0  # [Pa]
        self.t = 0.0  # [s]

    def run(
        self,
        decel: float,
        duration: float,
        wheels: tuple[float, ...] = (),
        accel: float | None = None,
    ) -> im.TargetOutput:
        m = self.m
        v = m.p.vehicle
        lag = m.p.feedback.reference_lag
        out = None
        for _ in range(round(duration / DT)):
            m.submit(self.t, None, decel, SOURCE_ACC, "acc", None)
            out = m.step(self.t, DT)
            self.p_wheel += DT / lag * (out.pressure - self.p_wheel)
            d = self.theta * brake_deceleration(v, self.p_wheel) + road_load(
                v, self.speed, 0.0
            ) / (v.mass * v.rotating_mass_factor)
            m.set_vehicle(self.speed, 0.0, -d if accel is None else accel, DT, wheels)
            self.t += DT
        assert out is not None
        return out


def test_converges_on_a_synthetic_car_and_uses_the_estimate(inv_params: Any) -> None:
    est = inv_params.estimation
    for theta in (0.57, 1.25):
        m = BrakeRequestManager(inv_params)
        car = SyntheticCar(m, theta)
        car.run(2.0, est.onset_time)  # the first build is never learned
        assert m.estimator.theta == 1.0 and m.estimator.samples == 0
        out = car.run(2.0, 1.0)
        # Measured (prior_std 0.15): within 0.4 % 0.5 s after the onset gate opened, 0.05 %
        # after 1 s (the car has the model's exact structure; what is left is the one-sample
        # delay of the accelerometer); the feedback trim that bridged the first 0.5 s
        # (-0.04 m/s^2) is gone by then.
        assert out.effectiveness == pytest.approx(theta, rel=0.005)
        # The pressure above the push-out is the nominal eq. (12) one over theta (by hand),
        # and the estimate, not the feedback trim, did the work.
        v = inv_params.vehicle
        p_nom = im.pressure_for_deceleration(v, 2.0, car.speed, 0.0)[0]
        p_est = im.pressure_for_deceleration(v, 2.0, car.speed, 0.0, out.effectiveness)[0]
        p0 = v.pushout_pressure
        assert p_est - p0 == pytest.approx((p_nom - p0) / out.effectiveness, rel=1e-12)
        assert out.pressure == pytest.approx(p_est, rel=0.005)
        assert abs(out.correction) < 0.01  # [m/s^2]


def test_holds_under_abs_slip_standstill_poor_excitation_and_bad_input(inv_params: Any) -> None:
    fb, est = inv_params.feedback, inv_params.estimation
    r = inv_params.vehicle.wheel_radius
    # A wheel slipping more than slip_freeze (ABS on low mu): nothing is learned.
    m = BrakeRequestManager(inv_params)
    w = 20.0 / r
    slipping = (w * (1.0 - 2.0 * fb.slip_freeze), w, w, w)
    SyntheticCar(m, 0.6).run(4.0, 2.0, slipping)
    assert m.estimator.samples == 0 and m.effectiveness == 1.0
    # Standstill (below min_speed) learns nothing either.
    m = BrakeRequestManager(inv_params)
    SyntheticCar(m, 0.6, speed=0.5 * est.min_speed).run(2.0, 2.0)
    assert m.estimator.samples == 0 and m.effectiveness == 1.0
    # Poor excitation: a request whose brake deceleration stays below the threshold keeps the
    # nominal model (theta 1, the prior variance), even on a car 40 % weaker.
    m = BrakeRequestManager(inv_params)
    SyntheticCar(m, 0.6).run(0.5 * est.min_brake_deceleration, 3.0)
    assert m.estimator.samples == 0 and m.effectiveness == 1.0
    assert m.estimator.variance == est.prior_std**2
    # No new accelerometer sample (the vehicle state stopped, or only non-finite values came):
    # the old sample is not learned again.
    m = BrakeRequestManager(inv_params)
    car = SyntheticCar(m, 0.6)
    car.run(2.0, 1.0)
    n, theta = m.estimator.samples, m.effectiveness
    car.run(2.0, 0.5, accel=math.nan)
    assert m.estimator.samples == n + 1  # the last valid sample only
    assert m.effectiveness == pytest.approx(theta, abs=1e-3)
    # The estimator itself refuses non-finite samples.
    e = EffectivenessEstimator(est)
    for bad in ((math.nan, 1.0), (1.0, math.inf), (2.0, -math.inf)):
        assert not e.update(*bad, DT)
    assert not e.update(2.0, 1.0, DT, math.nan)
    assert e.theta == 1.0 and e.samples == 0


def test_bounds_relearn_after_a_long_stop_and_reset(inv_params: Any) -> None:
    est = inv_params.estimation
    # A car far weaker than the bound (brake fault, hydraulics failing): theta stops at the
    # bound, the trim covers what it can.
    m = BrakeRequestManager(inv_params)
    SyntheticCar(m, 0.5 * est.min_effectiveness).run(2.0, 2.0)
    assert m.effectiveness == est.min_effectiveness
    m = BrakeRequestManager(inv_params)
    car = SyntheticCar(m, 0.6)
    car.run(2.0, 2.0)
    car.speed = 0.0
    car.run(1.0, 0.1)
    theta, var = m.effectiveness, m.estimator.variance
    assert var < 0.01 * est.prior_std**2
    # A stop longer than standstill_relearn_time: the load may have changed. theta is kept,
    # its variance returns to the prior, so the next application re-learns it quickly.
    car.run(1.0, est.standstill_relearn_time - 0.6)
    assert m.estimator.variance == var and m.effectiveness == theta
    car.run(1.0, 1.0)
    assert m.effectiveness == theta and m.estimator.variance == est.prior_std**2
    m.reset_feedback()
    assert m.effectiveness == 1.0 and m.correction == 0.0
    # Switched off: the nominal model, whatever the car does.
    off = replace(inv_params, estimation=replace(est, enabled=False))
    m = BrakeRequestManager(off)
    SyntheticCar(m, 0.6).run(2.0, 2.0)
    assert m.effectiveness == 1.0


# --- on the spread plant (offline core) -----------------------------------------------------
def true_effectiveness(s: bench.Spread) -> float:
    """theta of the spread plant by hand [-]: the plant's deceleration per unit wheel pressure
    over the inverse model's nominal one, from config/plant.yaml and config/inverse_model.yaml.
    Brake force per wheel K_b (P - p_0) / r with K_b = 2 mu r_b A (eq. 10-11) [N m/Pa];
    m_eff = m + sum_i J_i / r^2 (the wheels' inertia, [kg]) for the plant and m k_rot for the
    model, so theta = (sum K_b,plant / sum K_b,model) (m_eff,model / m_eff,plant)."""
    pp, _ = bench.load_params()
    ps = bench.spread_plant(pp, s)
    b, veh = ps.brakes, ps.vehicle
    kb_plant = 2 * (
        2 * b.front_pad_mu * b.front_effective_radius * b.front_piston_area
        + 2 * b.rear_pad_mu * b.rear_effective_radius * b.rear_piston_area
    )
    m_plant = veh.mass + 2 * (veh.front_wheel_inertia + veh.rear_wheel_inertia) / (
        veh.wheel_radius**2
    )
    v = offline.load_configs(bench.CONFIG)[2].vehicle
    kb_model = 2 * (v.front_brake_factor + v.rear_brake_factor)
    return float((kb_plant / kb_model) * (v.mass * v.rotating_mass_factor / m_plant))


#: The speed error's worst corner of the spread box (PV stiffness +15 %, friction -30 %, pad mu
#: -20 %, mass +40 %): deceleration per bar 1/1.75 of the nominal model's.
WORST = bench.Spread(1.15, 0.7, 0.8, 1.4)


def test_true_effectiveness_by_hand() -> None:
    # 1800 kg + 4.4 kg m^2 / 0.31^2 m^2 = 1845.8 kg; the model 1720 kg x 1.03 = 1771.6 kg.
    # K_b: plant 2 (2 x 0.38 x 0.125 x 2.552e-3 + 2 x 0.36 x 0.110 x 1.134e-3) = 6.645e-4,
    # model 2 (2.31e-4 + 8.98e-5) = 6.416e-4 N m/Pa.
    assert true_effectiveness(bench.Spread()) == pytest.approx(0.994, abs=0.001)
    # Pad mu -20 %, mass +40 % (2520 kg + 45.8 kg): 0.8 x 1.0357 x 1771.6 / 2565.8 = 0.572.
    assert true_effectiveness(WORST) == pytest.approx(0.572, abs=0.001)


def test_converges_on_the_spread_plant(monkeypatch: pytest.MonkeyPatch) -> None:
    """The trapezoid (3 m/s^2 after a 1 s ramp from t = 1 s) on the worst corner: the
    estimate the inverse model used, every step, against the plant's true theta."""
    seen: list[tuple[float, float]] = []

    class Recording(BrakeRequestManager):
        def step(self, now: float, dt: float) -> im.TargetOutput:
            out = super().step(now, dt)
            seen.append((now, out.effectiveness))
            return out

    monkeypatch.setattr(offline, "BrakeRequestManager", Recording)
    pp, cp = bench.load_params()
    sc = bench.fig10_scenario("trapezoid")
    bench.fig10_run(sc, bench.spread_plant(pp, WORST), cp)
    truth = true_effectiveness(WORST)
    t_brake = max(t for t, d in sc.commands if d == 0.0 and t < 2.0)  # the ramp starts [s]
    # Measured: within 6.5 % from 0.5 s after the ramp began (the first samples of the ramp,
    # whose lag is ~60 ms on this corner against the model's 30 ms, pull it low), 2.7 % from
    # 1.2 s, -1.5 % at the end of the plateau (the road load is the nominal model's: the
    # heavier car's aerodynamic deceleration is smaller, which the fit through the origin puts
    # into theta).
    late = [th for t, th in seen if t_brake + 1.2 <= t <= t_brake + 5.0]
    early = [th for t, th in seen if t_brake + 0.5 <= t <= t_brake + 5.0]
    assert all(abs(th / truth - 1) <= 0.04 for th in late)
    assert all(abs(th / truth - 1) <= 0.08 for th in early)
    assert seen[-1][1] == pytest.approx(truth, rel=0.03)


def test_fig10_speed_error_on_the_worst_spread_corner() -> None:
    """The spread goal for the Fig. 10 speed following error: <= 0.3 m/s nominal (the control
    goal) and on the corner that was the worst before the brake-effectiveness estimate, within
    2 x nominal and <= 0.3 m/s, the controller not retuned. Measured: sine 0.197 m/s nominal,
    0.258 m/s on this corner; trapezoid 0.203 / 0.239 m/s. The inverse model's request shaping
    (arbitration.shaping_time) is most of the nominal error: it trades a 60 ms lag on ramps
    for a quiet motor."""
    pp, cp = bench.load_params()
    for kind in ("sine", "trapezoid"):
        sc = bench.fig10_scenario(kind)
        nominal = bench.fig10_figures(bench.fig10_run(sc, pp, cp), sc)["speed_err"]
        spread = bench.fig10_figures(bench.fig10_run(sc, bench.spread_plant(pp, WORST), cp), sc)[
            "speed_err"
        ]
        assert nominal <= 0.3, kind
        assert spread <= min(0.3, 2.0 * nominal), kind
