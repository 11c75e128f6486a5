"""The ACC planner, the emergency brake, the scenario format, the metrics and the scenario library.

Tiers: planner / emergency / tracker units against a point-mass ego (no plant); metrics on
synthetic arrays with hand-computed figures; every scenario of config/scenarios through the
ROS-free closed loop (offline.run: plant + controller + inverse model + ACC + AEB), failing when
one of the scenario's own limits is broken; one scenario on the real node graph.
"""

from __future__ import annotations

import math
import os
import random
import time
from pathlib import Path

import numpy as np
import pytest

from acc_planner.emergency import BRAKING, IDLE, EmergencyBrake, EmergencyParams
from acc_planner.emergency import HOLD as AEB_HOLD
from acc_planner.planner import (
    CRUISE,
    FOLLOW,
    HOLD,
    RESUME,
    STOPPING,
    AccParams,
    AccPlanner,
    Ego,
    Radar,
    envelope,
)
from conftest import CONFIG, make_scenario, run_graph
from ebooster_common import paramspec, scenario
from ebooster_common.paramspec import ConfigError
from ebooster_tools import acc_metrics, analyse, offline

DT = 0.02  # the planner's 50 Hz


@pytest.fixture(scope="module")
def acc_params() -> AccParams:
    return paramspec.load(AccParams, CONFIG / "acc_planner.yaml", "acc_planner")


@pytest.fixture(scope="module")
def aeb_params() -> EmergencyParams:
    return paramspec.load(EmergencyParams, CONFIG / "emergency_brake.yaml", "emergency_brake")


class PointMass:
    """Ego and lead as point masses; the ego follows the planner's command after a 0.2 s lag.
    Radar at 20 Hz without noise (the planner's logic, not the sensor model, is under test)."""

    def __init__(self, planner: AccPlanner, v: float, gap: float, v_lead: float) -> None:
        self.pl, self.v, self.gap, self.v_lead = planner, v, gap, v_lead
        self.a = 0.0
        self.t = 0.0
        self.a_lead = 0.0
        self.track = 1
        self.visible = True
        self.log: list[tuple[float, float, float, float, object]] = []

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds / DT)):
            k = round(self.t / DT)
            if k % 2 == 0:  # ~20 Hz radar (every 40 ms)
                self.pl.observe(
                    self.t,
                    Radar(self.visible, self.track, self.gap, self.v_lead - self.v)
                    if self.visible
                    else Radar(False, 0, 0.0, 0.0),
                )
            out = self.pl.step(self.t, DT, Ego(self.v, self.a, 0.0))
            a_cmd = out.accel_command if out.state != HOLD else -out.deceleration
            self.a += DT / 0.2 * (a_cmd - self.a)
            v_new = max(self.v + self.a * DT, 0.0)
            vl_new = max(self.v_lead + self.a_lead * DT, 0.0)
            self.gap += 0.5 * DT * ((self.v_lead + vl_new) - (self.v + v_new))
            self.v, self.v_lead = v_new, vl_new
            self.t += DT
            self.log.append((self.t, self.v, self.gap, out.accel_command, out))


# --- planner units -------------------------------------------------------------------------


def test_envelope_is_iso_linear_between_5_and_20_mps() -> None:
    assert envelope(0.0, 5.0, 3.5) == pytest.approx(5.0)
    assert envelope(5.0, 5.0, 3.5) == pytest.approx(5.0)
    assert envelope(12.5, 5.0, 3.5) == pytest.approx(4.25)
    assert envelope(20.0, 5.0, 3.5) == pytest.approx(3.5)
    assert envelope(40.0, 5.0, 2.5) == pytest.approx(2.5)


def test_gap_options_and_settings_are_validated(acc_params: AccParams) -> None:
    assert min(acc_params.time_gap_options) >= 0.8
    assert any(1.5 <= t <= 2.2 for t in acc_params.time_gap_options)
    with pytest.raises(ConfigError, match="ISO 15622"):
        paramspec.replace_flat(acc_params, {"time_gap_options": (0.7, 1.8), "time_gap": 1.8})
    with pytest.raises(ConfigError, match="ISO 15622"):
        paramspec.replace_flat(acc_params, {"time_gap_options": (1.0, 1.2), "time_gap": 1.0})
    with pytest.raises(ConfigError, match="not one of"):
        paramspec.replace_flat(acc_params, {"time_gap": 1.5})
    with pytest.raises(ConfigError, match="set_speed"):
        paramspec.replace_flat(acc_params, {"set_speed": 45.0})  # > 150 km/h
    fast = paramspec.replace_flat(acc_params, {"set_speed": 41.67, "time_gap": 1.0})
    assert fast.set_speed == pytest.approx(41.67)
    with pytest.raises(ConfigError, match="standstill_distance"):
        paramspec.replace_flat(acc_params, {"standstill_distance": 1.0})  # ISO 22179: 2-5 m


def test_command_stays_in_the_envelope_and_asks_for_takeover(acc_params: AccParams) -> None:
    """A lead braking at 8 m/s^2 from 30 m/s: ACC brakes no harder than D(v), changes its
    command no faster than J(v), and raises the takeover request."""
    pm = PointMass(AccPlanner(acc_params), 30.0, 3.5 + 1.8 * 30.0, 30.0)
    pm.run(1.0)
    pm.a_lead = -8.0
    pm.run(4.0)
    prev = None
    for _, v, _, a_cmd, _ in pm.log:
        assert -a_cmd <= envelope(v, 5.0, 3.5) + 1e-9
        if prev is not None:
            assert abs(a_cmd - prev[0]) <= envelope(prev[1], 5.0, 2.5) * DT + 1e-9
        prev = (a_cmd, v)
    assert any(o.takeover_request for *_, o in pm.log)  # type: ignore[attr-defined]
    assert min(a for *_, a, _ in pm.log) < -3.0  # it did brake at the limit


def test_no_takeover_when_acc_can_manage(acc_params: AccParams) -> None:
    pm = PointMass(AccPlanner(acc_params), 25.0, 3.5 + 1.8 * 25.0, 25.0)
    pm.run(1.0)
    pm.a_lead = -2.0
    pm.run(12.0)
    assert not any(o.takeover_request for *_, o in pm.log)  # type: ignore[attr-defined]
    assert min(g for _, _, g, _, _ in pm.log) > 3.0


def test_stop_behind_a_stopped_lead_holds_and_resumes(acc_params: AccParams) -> None:
    """The stop-point law ends at d_0 in finite time (no creeping), HOLD keeps the brake, a lost
    target keeps it held, and the lead driving off resumes."""
    pl = AccPlanner(acc_params)
    pm = PointMass(pl, 3.0, 20.0, 0.0)
    pm.run(15.0)
    assert pl.state == HOLD
    assert pm.v == 0.0
    assert pm.gap == pytest.approx(acc_params.standstill_distance, abs=0.5)
    t_stop = next(t for t, v, *_ in pm.log if v == 0.0)
    assert t_stop < 12.0
    out = pm.log[-1][-1]
    assert out.deceleration == pytest.approx(acc_params.hold_deceleration)  # type: ignore[attr-defined]
    assert out.drive_torque == 0.0  # type: ignore[attr-defined]
    pm.visible = False  # the radar loses the target while holding: stay held
    pm.run(3.0)
    assert pl.state == HOLD and pm.v == 0.0
    pm.visible = True
    pm.a_lead = 1.5  # the lead drives off
    pm.run(4.0)
    states = [o.state for *_, o in pm.log[-200:]]  # type: ignore[attr-defined]
    assert RESUME in states
    t_go = pm.t - 4.0
    moved = next(t for t, v, *_ in pm.log if t > t_go and v > 0.1)
    assert moved - t_go < 2.5
    assert pm.v > 1.0


def test_stopping_state_entered_behind_a_stopped_car(acc_params: AccParams) -> None:
    pl = AccPlanner(acc_params)
    pm = PointMass(pl, 15.0, 80.0, 0.0)
    pm.run(1.0)
    assert pl.state == STOPPING
    pm.run(20.0)
    assert pl.state == HOLD
    assert pm.gap == pytest.approx(acc_params.standstill_distance, abs=0.5)


def test_cut_in_is_taken_at_once_a_ghost_is_not(acc_params: AccParams) -> None:
    pl = AccPlanner(acc_params)
    for k in range(10):
        pl.observe(k * 0.05, Radar(True, 1, 60.0, 0.0))
    assert pl.tracker.target(0.45).track_id == 1  # type: ignore[union-attr]
    pl.observe(0.5, Radar(True, 2, 25.0, -2.0))  # cut-in 35 m closer: at once
    tgt = pl.tracker.target(0.5)
    assert tgt is not None and tgt.track_id == 2 and tgt.range == pytest.approx(25.0)
    out = pl.step(0.5, DT, Ego(25.0, 0.0, 0.0))
    assert out.state == FOLLOW and out.accel_request < 0.0
    # A new track farther away needs confirm_samples consecutive samples.
    pl.observe(0.55, Radar(True, 3, 70.0, 0.0))
    assert pl.tracker.target(0.55).track_id == 2  # type: ignore[union-attr]
    for k in range(acc_params.tracker.confirm_samples - 1):
        pl.observe(0.6 + 0.05 * k, Radar(True, 3, 70.0, 0.0))
    assert pl.tracker.target(0.7).track_id == 3  # type: ignore[union-attr]


def test_dropouts_coast_and_a_lost_target_returns_to_cruise(acc_params: AccParams) -> None:
    pl = AccPlanner(acc_params)
    pl.observe(0.0, Radar(True, 1, 40.0, -1.0))
    pl.observe(0.05, Radar(True, 1, 39.95, -1.0))
    for k in range(4):  # 0.2 s of dropouts, non-finite and out-of-range returns
        pl.observe(0.1 + 0.05 * k, Radar(False, 1, 0.0, 0.0))
    pl.observe(0.3, Radar(True, 1, math.nan, 0.0))
    pl.observe(0.3, Radar(True, 1, 500.0, 0.0))
    tgt = pl.tracker.target(0.3)
    assert tgt is not None and tgt.range == pytest.approx(39.7, abs=0.1)  # predicted
    assert pl.tracker.rejected == 6
    out = pl.step(0.3, DT, Ego(20.0, 0.0, 0.0))
    assert out.target_valid
    out = pl.step(0.05 + acc_params.tracker.coast_time + 0.01, DT, Ego(20.0, 0.0, 0.0))
    assert not out.target_valid and out.state == CRUISE


def test_a_lost_lead_is_not_accelerated_into_then_cruise_resumes(acc_params: AccParams) -> None:
    """Following at 20 m/s below a 27.78 m/s set speed, the radar loses the lead: the planner
    coasts the track, then requests no acceleration for lost_hold_time (the lead may still be
    there), and no braking either; after that it speeds up towards the set speed. A lead that
    reappears within the time is followed again at its gap."""
    lost = acc_params.tracker.coast_time + acc_params.lost_hold_time
    pl = AccPlanner(acc_params)
    pm = PointMass(pl, 20.0, 3.5 + 1.8 * 20.0, 20.0)
    pm.run(5.0)
    assert pl.state == FOLLOW
    n0 = len(pm.log)
    pm.visible = False
    pm.run(lost - 0.1)
    blind = pm.log[n0:]
    assert all(o.accel_command <= 0.02 for *_, o in blind)  # type: ignore[attr-defined]
    assert all(o.deceleration < 0.1 for *_, o in blind)  # type: ignore[attr-defined]
    assert not blind[-1][-1].target_valid  # type: ignore[attr-defined]
    pm.visible = True  # it was there all along, at the same gap
    pm.run(5.0)
    assert pl.state == FOLLOW
    assert min(g for _, _, g, _, _ in pm.log) > 3.5 + 1.8 * 20.0 - 0.5
    # Lost for good: cruise resumes after coast_time + lost_hold_time, not before.
    n1 = len(pm.log)
    pm.visible = False
    pm.run(lost + 2.0)
    t_gone = pm.log[n1][0]
    accel = [t for t, _, _, a, _ in pm.log[n1:] if a > 0.05]
    assert accel and accel[0] == pytest.approx(t_gone + lost, abs=0.1)


def test_lead_faster_than_set_speed_is_cruise(acc_params: AccParams) -> None:
    pl = AccPlanner(paramspec.replace_flat(acc_params, {"set_speed": 20.0}))
    for k in range(5):
        pl.observe(k * 0.05, Radar(True, 1, 60.0, 8.0))
    out = pl.step(0.25, DT, Ego(20.0, 0.0, 0.0))
    assert out.state == CRUISE
    assert out.accel_command == pytest.approx(0.0, abs=0.1)


def test_step_dt_semantics(acc_params: AccParams) -> None:
    pl = AccPlanner(acc_params)
    first = pl.step(0.0, DT, Ego(10.0, 0.0, 0.0))
    assert pl.step(0.0, 0.0, Ego(30.0, 0.0, 0.0)) is first
    with pytest.raises(ValueError, match="dt"):
        pl.step(0.0, -0.01, Ego(10.0, 0.0, 0.0))
    out = pl.step(0.02, DT, Ego(math.nan, math.nan, 0.0))  # bad input: no crash, no NaN out
    assert math.isfinite(out.deceleration) and math.isfinite(out.drive_torque)


# --- emergency brake units -----------------------------------------------------------------


def _aeb_feed(aeb: EmergencyBrake, t: float, rng: float, rate: float) -> None:
    aeb.observe(t, True, 7, rng, rate)


def test_emergency_brakes_when_acc_cannot_and_not_before(aeb_params: EmergencyParams) -> None:
    aeb = EmergencyBrake(aeb_params)
    # Closing at 2 m/s from 10 m (TTC 5 s): nothing.
    for k in range(3):
        _aeb_feed(aeb, k * 0.05, 10.0 - 0.1 * k, -2.0)
    assert aeb.step(0.1, 0.02, 20.0).stage == IDLE
    # A stopped car 30 m ahead at 20 m/s: TTC 1.5 s, a_need ~7 m/s^2 > trigger: brake.
    aeb2 = EmergencyBrake(aeb_params)
    for k in range(3):
        _aeb_feed(aeb2, k * 0.05, 31.0 - k, -20.0)
    out = aeb2.step(0.1, 0.02, 20.0)
    assert out.stage == BRAKING and out.publish
    assert out.deceleration > 5.0 and out.warning
    assert out.deceleration <= aeb_params.full_decel
    # Standstill: held for standstill_hold_time, then released with a zero request.
    out = aeb2.step(0.2, 0.02, 0.0)
    assert out.stage == AEB_HOLD and out.deceleration > 5.0
    out = aeb2.step(0.2 + aeb_params.standstill_hold_time + 0.1, 0.02, 0.0)
    assert out.publish and out.deceleration == 0.0
    out = aeb2.step(0.2 + aeb_params.standstill_hold_time + 0.5, 0.02, 0.0)
    assert not out.publish


def test_emergency_full_braking_below_ttc_full(aeb_params: EmergencyParams) -> None:
    aeb = EmergencyBrake(aeb_params)
    for k in range(3):
        _aeb_feed(aeb, k * 0.05, 4.0, -5.0)  # TTC 0.8 s
    out = aeb.step(0.1, 0.02, 10.0)
    assert out.stage == BRAKING and out.deceleration == pytest.approx(aeb_params.full_decel)


def test_emergency_params_are_checked(aeb_params: EmergencyParams) -> None:
    with pytest.raises(ConfigError, match="ttc_full"):
        paramspec.replace_flat(aeb_params, {"ttc_full": 2.0, "ttc_brake": 1.0})
    with pytest.raises(ConfigError, match="partial_decel"):
        paramspec.replace_flat(aeb_params, {"partial_decel": 9.5, "full_decel": 8.0})


# --- scenario format -----------------------------------------------------------------------


def test_scenario_format_errors_are_clear() -> None:
    with pytest.raises(scenario.ScenarioError, match="unknown key"):
        make_scenario(lead={"gap": 3})
    with pytest.raises(scenario.ScenarioError, match="limits.max_gapp"):
        make_scenario(limits={"max_gapp": 1.0})
    with pytest.raises(scenario.ScenarioError, match="finite number"):
        make_scenario(limits={"min_gap": "big"})
    with pytest.raises(scenario.ScenarioError, match="shape"):
        make_scenario(commands={"shape": "square"})
    with pytest.raises(scenario.ScenarioError, match="amplitude"):
        make_scenario(
            commands={
                "shape": "sine",
                "t_start": 0,
                "t_end": 4,
                "mean": 1,
                "amplitude": 2,
                "period": 4,
                "step": 0.05,
            }
        )
    with pytest.raises(scenario.ScenarioError, match="unique"):
        make_scenario(vehicles=[{"id": 1, "gap": 5, "speed": [[0, 1]]}] * 2)
    with pytest.raises(scenario.ScenarioError, match="speeds must be"):
        make_scenario(vehicles=[{"gap": 5, "speed": [[0, -1]]}])
    with pytest.raises(scenario.ScenarioError, match="decelerations"):
        make_scenario(commands=[[0, 1], [1, 20]])
    with pytest.raises(scenario.ScenarioError, match=r"vehicles\[0\]: unknown key"):
        make_scenario(vehicles=[{"gap": 5, "speed": [[0, 1]], "radar_hiden": [[1, 2]]}])
    with pytest.raises(scenario.ScenarioError, match="radar_hidden: t_from"):
        make_scenario(vehicles=[{"gap": 5, "speed": [[0, 1]], "radar_hidden": [[2, 1]]}])


def test_radar_does_not_see_a_hidden_lead_the_truth_does() -> None:
    from ebooster_plant.params import PlantParams
    from ebooster_plant.plant import Plant

    pp = paramspec.load(PlantParams, CONFIG / "plant.yaml", "plant")
    pp = paramspec.replace_flat(pp, {"sensors.radar_dropout": 0.0})
    sc = make_scenario(
        duration=2.0,
        ego={"speed": 10.0},
        vehicles=[{"gap": 30, "speed": [[0, 10.0]], "radar_hidden": [[0.5, 1.0]]}],
    )
    plant = Plant(pp, sc)
    seen: list[tuple[float, bool, float]] = []
    while plant.t < 1.5:
        out = plant.tick()
        if out.radar is not None:
            seen.append((out.t, out.radar.valid, out.truth.gap))
    assert all(valid == (not 0.5 <= t < 1.0) for t, valid, _ in seen)
    assert all(gap == pytest.approx(30.0, abs=0.5) for *_, gap in seen)


def test_generated_command_shapes() -> None:
    sine = make_scenario(
        commands={
            "shape": "sine",
            "t_start": 1.0,
            "t_end": 5.0,
            "mean": 1.5,
            "amplitude": 1.5,
            "period": 4.0,
            "step": 0.05,
        }
    ).commands
    assert sine[0] == (0.0, 0.0) and sine[-1] == (5.0, 0.0)
    mid = min(sine, key=lambda p: abs(p[0] - 3.0))
    assert mid[1] == pytest.approx(3.0, abs=1e-6)  # the peak, half a period in
    trap = make_scenario(
        commands={
            "shape": "trapezoid",
            "t_start": 1.0,
            "level": 3.0,
            "ramp_up": 1.0,
            "hold": 4.0,
            "ramp_down": 1.0,
        }
    ).commands
    assert trap == ((0.0, 0.0), (1.0, 0.0), (2.0, 3.0), (6.0, 3.0), (7.0, 0.0))


# --- metrics on synthetic arrays -----------------------------------------------------------


def test_metrics_hand_computed() -> None:
    """Ego at 10 m/s brakes at 2 m/s^2 (jerk 4 m/s^3) to a stop behind a stopped lead, waits,
    the lead drives off at t = 12 s and the ego follows 1.5 s later."""
    t = np.arange(0.0, 20.0, 0.001)
    a = np.where(t < 1.0, 0.0, np.where(t < 1.5, -4.0 * (t - 1.0), -2.0))
    v = np.maximum(10.0 + np.cumsum(a) * 0.001, 0.0)
    a = np.where(v > 0.0, a, 0.0)
    go = t >= 13.5
    v = np.where(go, np.minimum((t - 13.5) * 1.0, 5.0), v)
    a = np.where(go & (v < 5.0), 1.0, a)
    x = np.cumsum(v) * 0.001
    lead_v = np.where(t >= 12.0, np.minimum(t - 12.0, 5.0), 0.0)
    lead_x = 45.0 + np.cumsum(lead_v) * 0.001
    gap = lead_x - x
    f = acc_metrics.figures(t, v, gap=gap, lead_speed=lead_v, accel=a, position=x)
    assert f["collision"] is False
    assert f["decel"] == pytest.approx(2.0, abs=0.01)
    assert f["decel_2s"] == pytest.approx(2.0, abs=0.05)
    assert f["jerk"] == pytest.approx(2.0, abs=0.05)  # 1 s average of a 0.5 s ramp at 4 m/s^3
    # D(v) = 5 - 0.1 (v - 5): the 2 s average reaches 2.0 at v ~ 7 (D = 4.8), starts at D(10)
    ratio = f["envelope_decel_ratio"]
    assert isinstance(ratio, float) and 2.0 / 4.8 - 0.02 < ratio < 2.0 / 4.5
    stop_x = 10.0 * 1.0 + (10.0 * 0.5 - 4.0 * 0.5**3 / 6.0) + (9.5**2) / 4.0
    sg = f["standstill_gap"]
    assert isinstance(sg, tuple) and sg[0] == pytest.approx(45.0 - stop_x, abs=0.05)
    # Both cross 0.1 m/s: the lead at 12.1 s, the ego at 13.6 s.
    assert f["resume_time"] == pytest.approx(1.5, abs=0.02)
    # The standstill (< 0.05 m/s) includes the last and first ~1 mm of rolling.
    assert f["hold_drift"] == pytest.approx(0.0, abs=0.003)
    assert f["gap"] == pytest.approx(45.0 - stop_x, abs=0.05)
    verdicts = acc_metrics.check(f, {"min_gap": 2.0, "max_resume_time": 1.0, "max_ttc": 1.0})
    assert [v.ok for v in verdicts] == [True, True, False, False]


def test_metrics_collision_and_missing_figures() -> None:
    t = np.linspace(0.0, 5.0, 501)
    v = np.full_like(t, 10.0)
    gap = 20.0 - 10.0 * t  # hits at t = 2 s
    f = acc_metrics.figures(t, v, gap=gap, lead_speed=np.zeros_like(t))
    assert f["collision"] is True
    assert f["ttc"] == pytest.approx(0.0, abs=0.02)
    verdicts = acc_metrics.check(f, {"max_resume_time": 2.0})
    assert not verdicts[0].ok  # no_collision
    assert not verdicts[1].ok and verdicts[1].value is None  # not measured fails
    with pytest.raises(ValueError, match="samples"):
        acc_metrics.figures(t, v[:-1])
    g = acc_metrics.gap_from_truth(np.array([5.0, -1.0, -0.5]))
    assert g[1] == math.inf and g[2] == -0.5


def test_bag_figures_take_the_offline_inputs_from_the_series() -> None:
    """bag_figures on hand-made series: the emergency source's requests only (not the ACC's) as
    the emergency input, the EXTERNAL commands as the open-loop profile of a run without ACC,
    "no lead" markers, the ACC's settings and d_0 for the steady-following errors."""
    t = np.arange(0.0, 20.0, 0.001)
    v = np.full_like(t, 20.0)
    truth = {
        "t": t,
        "vehicle_speed": v,
        "vehicle_acceleration": np.zeros_like(t),
        "gap": np.full_like(t, 3.5 + 1.8 * 20.0 + 0.4),
        "lead_speed": v.copy(),
        "wheel_pressure": np.zeros((len(t), 4)),
    }
    tc = np.arange(0.0, 20.0, 0.02)
    # EMERGENCY brakes for 2 s, then releases with 0.2 s of zeros, among the ACC's commands
    src = np.where((tc >= 5.0) & (tc < 7.2), 2, 1)
    dc = {"t": tc, "deceleration": np.where((src == 2) & (tc < 7.0), 6.0, 0.5), "source": src}
    dc["deceleration"][(src == 2) & (tc >= 7.0)] = 0.0
    status = {
        "t": tc,
        "takeover_request": (tc >= 4.0) & (tc < 5.0),
        "set_speed": np.full_like(tc, 27.78),
        "time_gap": np.full_like(tc, 1.8),
    }
    series = {"/plant/truth": truth, "/ebooster/decel_cmd": dc, "/acc/status": status}
    f = acc_metrics.bag_figures(series, standstill_distance=3.5)
    assert f["emergency_time"] == pytest.approx(2.0, abs=0.03)
    assert f["takeover_time"] == pytest.approx(1.0, abs=0.03)
    assert f["gap_error"] == pytest.approx(0.4, abs=1e-6)
    assert f["speed_tracking_error"] is None  # ACC commands are no open-loop profile
    # No ACC, no lead: the EXTERNAL commands are the profile; the -1.0 marker is no lead.
    truth["gap"] = np.full_like(t, -1.0)
    dc["source"] = np.zeros_like(src)
    f = acc_metrics.bag_figures({"/plant/truth": truth, "/ebooster/decel_cmd": dc})
    assert f["collision"] is None and f["gap"] is None
    assert f["speed_tracking_error"] is not None and f["takeover_time"] is None


# --- the scenario library through the ROS-free closed loop ---------------------------------

SCENARIOS = scenario.names(CONFIG)


def test_library_has_the_issue_scenarios() -> None:
    need = {
        "lead_brake_100kph",
        "stop_and_go",
        "cut_in",
        "lead_accelerates_away",
        "lead_lost",
        "approach_slow_lead",
        "low_mu",
        "downhill_stop_hold",
        "fig10_sine",
        "fig10_trapezoid",
    }
    assert need <= set(SCENARIOS)
    for name in SCENARIOS:
        sc = scenario.load(scenario.find(name, CONFIG))
        assert sc.limits, f"{name} states no pass/fail limits"


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_meets_its_limits(name: str) -> None:
    sc = scenario.load(scenario.find(name, CONFIG))
    tr = offline.run(sc, CONFIG)
    figs = offline.figures(sc, tr, CONFIG)
    verdicts = acc_metrics.check(figs, sc.limits, bool(sc.vehicles))
    broken = [f"{v.key}: {v.value} vs {v.sense} {v.bound}" for v in verdicts if not v.ok]
    assert not broken, f"{name}: " + "; ".join(broken)
    assert all(math.isfinite(x) for x in tr.speed)


def test_cut_out_collides_without_the_emergency_brake() -> None:
    """The same stopped car with ACC alone: its 3.5 m/s^2 cannot stop the car (the emergency
    source is what saves the scenario, not slack in it)."""
    sc = scenario.load(scenario.find("cut_out_stopped_car", CONFIG))
    data = {
        "duration": 7.0,
        "road": {"mu": sc.road_mu, "grade": sc.road_grade},
        "ego": {"speed": sc.ego_speed},
        "vehicles": [
            {
                "id": v.id,
                "gap": v.gap,
                "speed": [list(p) for p in v.speed],
                "in_lane": list(v.in_lane),
            }
            for v in sc.vehicles
        ],
        "acc": {"enabled": True, "set_speed": sc.set_speed, "time_gap": sc.time_gap},
    }
    tr = offline.run(scenario.parse(data, "no_aeb"), CONFIG)
    figs = offline.figures(scenario.parse(data, "no_aeb"), tr, CONFIG)
    assert figs["collision"] is True
    assert (figs["takeover_time"] or 0.0) > 0.5


# --- the node graph: one scenario on the real processes ------------------------------------


@pytest.mark.graph
def test_graph_emergency_scenario_meets_its_limits(tmp_path: Path) -> None:
    """cut_out_stopped_car on the real processes in lockstep (acc_planner + emergency_brake +
    the rest), recorded: the figures from its bag (as ``benchmarks/scenario_table.py --graph``
    computes them) meet the scenario's limits: the ACC asks for a takeover, the emergency
    source brakes, the car stops short of the stopped car."""
    sc = scenario.load(scenario.find("cut_out_stopped_car", CONFIG))
    bag = tmp_path / "bag"
    domain = int(os.environ.get("EBOOSTER_GRAPH_DOMAIN", "0"))
    run_graph(sc.name, bag, tmp_path / "run", 240.0, "--lockstep", domain=domain)
    d_0 = paramspec.load(AccParams, CONFIG / "acc_planner.yaml", "acc_planner")
    figs = acc_metrics.bag_figures(
        analyse.load(bag, progress=False).series, standstill_distance=d_0.standstill_distance
    )
    verdicts = acc_metrics.check(figs, sc.limits, bool(sc.vehicles))
    broken = [f"{v.key}: {v.value} vs {v.sense} {v.bound}" for v in verdicts if not v.ok]
    assert not broken, "; ".join(broken)
    assert {"min_takeover_time", "min_emergency_time"} <= set(sc.limits)
    assert figs["end_speed"] == pytest.approx(0.0, abs=0.05)


# --- the two nodes in-process ----------------------------------------------------------------


def _node_in_context(ctx: object, factory: object, params_file: Path, name: str) -> object:
    """Build a node through its normal constructor, on a private context with its params."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    flat = paramspec.read_params_file(params_file, name)
    overrides = [
        Parameter(k, value=list(v) if isinstance(v, list) else v) for k, v in flat.items()
    ]
    orig = Node.__init__

    def patched(self, node_name, **kw):  # type: ignore[no-untyped-def]
        kw.setdefault("context", ctx)
        kw.setdefault("parameter_overrides", overrides)
        orig(self, node_name, **kw)

    Node.__init__ = patched  # type: ignore[method-assign]
    try:
        return factory()  # type: ignore[operator]
    finally:
        Node.__init__ = orig  # type: ignore[method-assign]


def test_acc_and_emergency_nodes_publish_and_validate_parameters() -> None:
    import rclpy
    from ebooster_msgs.msg import AccStatus, DecelerationCommand, RadarTarget, VehicleState
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from acc_planner.acc_planner_node import AccPlannerNode
    from acc_planner.emergency_brake_node import EmergencyBrakeNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=random.randint(141, 160))
    try:
        acc = _node_in_context(ctx, AccPlannerNode, CONFIG / "acc_planner.yaml", "acc_planner")
        aeb = _node_in_context(
            ctx, EmergencyBrakeNode, CONFIG / "emergency_brake.yaml", "emergency_brake"
        )
        helper = Node("helper", context=ctx)
        cmds: list[DecelerationCommand] = []
        status: list[AccStatus] = []
        helper.create_subscription(DecelerationCommand, "/ebooster/decel_cmd", cmds.append, 50)
        helper.create_subscription(AccStatus, "/acc/status", status.append, 50)
        pub_v = helper.create_publisher(VehicleState, "/vehicle/state", 10)
        pub_r = helper.create_publisher(RadarTarget, "/vehicle/radar", 10)
        ex = SingleThreadedExecutor(context=ctx)
        for n in (acc, aeb, helper):
            ex.add_node(n)  # type: ignore[arg-type]
        deadline = time.monotonic() + 10.0
        rng = 26.0
        while time.monotonic() < deadline:
            pub_v.publish(VehicleState(speed=20.0))
            pub_r.publish(RadarTarget(valid=True, track_id=4, range=rng, range_rate=-20.0))
            rng = max(rng - 0.5, 5.0)  # a stopped car, closing at 20 m/s
            for _ in range(3):
                ex.spin_once(timeout_sec=0.01)
            srcs = {c.source for c in cmds}
            if {DecelerationCommand.SOURCE_EMERGENCY, DecelerationCommand.SOURCE_ACC} <= srcs:
                if any(s.takeover_request for s in status):
                    break
        emergency = [c for c in cmds if c.source == DecelerationCommand.SOURCE_EMERGENCY]
        assert emergency, "the emergency brake did not brake for a stopped car at TTC < 1.3 s"
        assert emergency[-1].deceleration > 5.0 and emergency[-1].is_defined_jerk_limit
        assert emergency[-1].source_id == "aeb"
        assert any(c.source == DecelerationCommand.SOURCE_ACC for c in cmds)
        assert any(s.takeover_request for s in status)
        # Run-time settings: checked as a whole set, refused with the reason.
        bad = acc.set_parameters([Parameter("time_gap", value=1.5)])[0]  # type: ignore[attr-defined]
        assert not bad.successful and "not one of" in bad.reason
        ok = acc.set_parameters([Parameter("time_gap", value=1.4)])[0]  # type: ignore[attr-defined]
        assert ok.successful and acc.core.p.time_gap == 1.4  # type: ignore[attr-defined]
        too_fast = acc.set_parameters([Parameter("set_speed", value=50.0)])[0]  # type: ignore[attr-defined]
        assert not too_fast.successful
        for n in (acc, aeb, helper):
            n.destroy_node()  # type: ignore[attr-defined]
    finally:
        rclpy.shutdown(context=ctx)
