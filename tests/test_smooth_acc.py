"""A smooth ACC: the request's and the ego's 100 ms rates of change stay within the 2.5 m/s^3
comfort bound in both directions, also as the car comes to a stop behind a stopped lead
(closed loop offline through the ROS-free cores), and the inverse model's standstill hold
pressure ramps in instead of stepping."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from conftest import CONFIG
from ebooster_common import scenario as scenario_mod
from ebooster_control.inverse_model import SOURCE_ACC, BrakeRequestManager
from ebooster_tools import actuator_metrics, offline

COMFORT_JERK = 2.5  # [m/s^3] the goal for the request and the ego


@pytest.fixture(scope="module")
def full_speed_acc() -> offline.Trace:
    sc = scenario_mod.load(scenario_mod.find("full_speed_acc", CONFIG))
    return offline.run(sc, CONFIG)


def test_acc_request_rate_within_the_comfort_bound(full_speed_acc: offline.Trace) -> None:
    """The whole run, both directions: the lead braking, the switch to the stop-point law
    (the lead stops at 21.3 s), the stop, the hold and the drive-off. The request ramps at
    the planner's jerk limit (2.2 m/s^3 at every speed; 4.4 m/s^3 below 5 m/s gave 4.4 at
    the stop-point switch and at the hold)."""
    tr = full_speed_acc
    ok = np.ones(tr.t.size, dtype=bool)
    assert actuator_metrics.rate_max(tr.t, tr.decel_cmd, ok) <= 0.92 * COMFORT_JERK


def test_the_stop_behind_a_stopped_lead_ends_without_a_lurch(
    full_speed_acc: offline.Trace,
) -> None:
    """The ego's acceleration over the final stop (the lead stopped at 21.3 s, the ego stands
    from ~27.5 s): within the comfort bound over every 100 ms. Braking at the stop-point
    law's constant deceleration to standstill (and the hold pressure stepping in below
    0.1 m/s) made the deceleration vanish at the stop within one window: 6.2 m/s^3."""
    tr = full_speed_acc
    stop = (tr.t > 25.0) & (tr.t < 30.0)
    assert tr.speed[stop].min() < 0.01  # it does stop in the window
    assert actuator_metrics.rate_max(tr.t, tr.accel, stop) <= 0.9 * COMFORT_JERK
    # and the stop point is still held: ISO 22179 2-5 m behind the lead
    stopped = stop & (tr.speed < 0.01)
    assert 2.0 <= float(tr.gap[stopped].min()) <= 5.0


def test_the_hold_pressure_ramps_in_from_the_stop(inv_params: Any) -> None:
    """At standstill the target rises from the pressure the car stopped with to
    ``hold_pressure`` at ``hold_pressure_rate``, not in one step."""
    a = inv_params.arbitration
    m = BrakeRequestManager(inv_params)
    dt, t = 0.01, 0.0
    m.set_vehicle(3.0, 0.0)
    out = None
    for _ in range(100):  # 1 s of a light 0.4 m/s^2 request while rolling
        m.submit(t, None, 0.4, SOURCE_ACC, "acc", None)
        out = m.step(t, dt)
        t += dt
    assert out is not None
    p_rolling = out.pressure
    assert 0.0 < p_rolling < 0.5 * a.hold_pressure
    m.set_vehicle(0.0, 0.0)
    ps = [p_rolling]
    for _ in range(400):
        m.submit(t, None, 0.4, SOURCE_ACC, "acc", None)
        ps.append(m.step(t, dt).pressure)
        t += dt
    # the first stopped step: the deceleration's own pressure at standstill (no road load
    # to subtract), not the hold pressure; then the ramp
    assert ps[1] < 0.5 * a.hold_pressure
    rises = np.diff(ps[1:])
    assert rises.max() <= a.hold_pressure_rate * dt * 1.001
    assert ps[-1] >= a.hold_pressure
