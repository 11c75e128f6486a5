"""The plant's physics and behaviour checks (issue #3), on the plant core without ROS.

Most runs drive the plant with the test-bench ``PressureRig`` (true MC pressure, 10 kHz, see
ebooster_plant/limits.py): a plant test must not change when the product controller is retuned,
and it makes the ESC's ABS cope with a booster that keeps pushing, as the real ESC must. The
passive-boost test needs the controller's passive function and uses ``PressureController``.
(Static pressure, PV monotonicity, coast-down and the backup build are in
test_physics_and_loop.py.)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import bench_control as bench
import pytest

from conftest import make_scenario
from ebooster_common import paramspec
from ebooster_plant.hcu import NORMAL
from ebooster_plant.limits import (
    PressureRig,
    pressure_release_limit,
    pressure_step_limit,
    static_pressure_reach,
)
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import EnergyAccount, Plant

G = 9.80665


@dataclass
class Run:
    plant: Plant
    t: list[float] = field(default_factory=list)
    v: list[float] = field(default_factory=list)
    a: list[float] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    p_w: list[tuple[float, ...]] = field(default_factory=list)
    slip: list[tuple[float, ...]] = field(default_factory=list)
    abs_states: list[tuple[int, ...]] = field(default_factory=list)


#: Stopped [m/s]: with the wheels held the regularised tyre (slip floor) takes the last mm/s
#: off in ~0.5 ms time constants, so the speed decays toward 0 rather than crossing it.
STOPPED = 1e-3


def _rig_run(
    params: PlantParams,
    p_cmd: Callable[[float], float],
    t_end: float,
    until_stop: bool = False,
    **scenario: Any,
) -> Run:
    """Drive the plant with the rig to ``p_cmd(t)`` [Pa]; sample every 1 ms."""
    plant = Plant(params, make_scenario(duration=max(t_end, 0.1), **scenario))
    rig = PressureRig(plant)
    run = Run(plant)
    veh, hyd = plant.vehicle, plant.hyd
    while plant.t < t_end - 1e-9:
        p = p_cmd(plant.t)
        plant.request_pressure(p)  # the ESC sees the request too (its backup path)
        for _ in range(plant.steps_per_tick):
            rig.step(p)
        run.t.append(plant.t)
        run.v.append(veh.v)
        run.a.append(veh.a)
        run.x.append(veh.x)
        run.p_w.append(tuple(hyd.p_w))
        run.slip.append(tuple(veh.slip))
        run.abs_states.append(tuple(plant.hcu.state))
        if until_stop and veh.v <= STOPPED:
            break
    return run


def _kb_total(params: PlantParams) -> float:
    return sum(params.brakes.factor(i) for i in range(4))


def _pressure_for_decel(params: PlantParams, decel: float) -> float:
    """Wheel pressure whose brake torque alone decelerates the car at ``decel`` (eq. 10-11)."""
    vp = params.vehicle
    return decel * vp.mass * vp.wheel_radius / _kb_total(params) + params.brakes.pushout_pressure


def _balance(start: EnergyAccount, end: EnergyAccount) -> tuple[float, float]:
    """(inputs, inputs - losses - change of stored energy) between two accounts [J]."""
    d_in = end.inputs - start.inputs
    d_loss = end.losses - start.losses
    d_store = end.stored - start.stored
    return d_in, d_in - d_loss - d_store


# --- energy ---------------------------------------------------------------------------------
def test_energy_balance_over_an_active_braking_cycle(plant_params) -> None:  # type: ignore[no-untyped-def]
    """Apply 80 bar, hold, release onto the end stop: electrical energy in = losses + stored."""
    plant = Plant(plant_params, make_scenario())
    rig = PressureRig(plant)
    e0 = plant.energy_account()
    mid = None
    for k in range(9000):  # 0.9 s at 10 kHz
        rig.step(80e5 if k < 6000 else 0.0)
        if k == 5999:
            mid = plant.energy_account()
            p_hold = plant.hyd.p_mc
            caliper = sum(plant.hyd.pv[j].energy(plant.hyd.p_w[j]) for j in range(4))
    e1 = plant.energy_account()
    assert mid is not None
    assert p_hold == pytest.approx(80e5, abs=2e5)
    # Every loss path carried energy; at the hold the fluid stores the caliper work.
    assert e1.copper > 1.0 and e1.friction > 0.3 and e1.throttle > 0.1 and e1.bearing > 0.0
    assert e1.end_stop > 0.0  # released onto the rest stop
    assert mid.hydraulic > 3.0 and mid.spring > 0.0
    assert e1.electrical > 10.0
    # Within 1 % of the cycle's energy in, over the apply + hold, the release (the motor
    # regenerates: its energy in is negative there) and the whole cycle.
    for a, b in ((e0, mid), (mid, e1), (e0, e1)):
        _, residual = _balance(a, b)
        assert abs(residual) < 0.01 * e1.electrical, (a, b)
    # The calipers' closed-form energy is the integral of p dV along their PV curves (checked by
    # quadrature), and it is most of the stored energy at the hold.
    h = plant.hyd
    n = 4000
    for pv in h.pv:
        ps = [p_hold * i / n for i in range(n + 1)]
        quad = sum(
            0.5 * (ps[i] + ps[i + 1]) * (pv.volume(ps[i + 1]) - pv.volume(ps[i])) for i in range(n)
        )
        assert pv.energy(p_hold) == pytest.approx(quad, rel=1e-4)
    assert 0.9 * mid.hydraulic < caliper < mid.hydraulic  # MC and lines: the rest
    # What is left is the integrator's own dissipation (implicit Euler: 3/4 L (di)^2 in the
    # windings, m/2 (dv)^2 at the rod, per step), not a missing term: it halves with the step.
    half = paramspec.replace_flat(plant_params, {"sim.step": plant_params.sim.step / 2})
    plant2 = Plant(half, make_scenario())
    rig2 = PressureRig(plant2)
    for k in range(18000):
        rig2.step(80e5 if k < 12000 else 0.0)
    e2 = plant2.energy_account()
    assert 0.35 < e2.residual / e1.residual < 0.65


# --- discretisation ---------------------------------------------------------------------------
def test_halving_the_step_changes_a_braking_run_below_half_a_percent(plant_params) -> None:  # type: ignore[no-untyped-def]
    figures = []
    for step in (plant_params.sim.step, plant_params.sim.step / 2):
        pp = paramspec.replace_flat(plant_params, {"sim.step": step})
        r = _rig_run(pp, lambda t: 60e5, 4.0, until_stop=True, ego={"speed": 20.0})
        p_fl = [p[0] for p in r.p_w]
        plateau = sum(p_fl[500:1500]) / 1000
        figures.append((r.x[-1], max(p_fl), plateau))
        assert r.v[-1] <= STOPPED
    (d1, pk1, pl1), (d2, pk2, pl2) = figures
    assert d2 == pytest.approx(d1, rel=0.005)
    assert pk2 == pytest.approx(pk1, rel=0.005)
    assert pl2 == pytest.approx(pl1, rel=0.005)


# --- behaviour --------------------------------------------------------------------------------
def _peak_slip(params: PlantParams) -> float:
    """Slip at the magic formula's force peak (the tyre's limit), by a fine search."""
    vp = params.vehicle

    def force(k: float) -> float:
        bk = vp.tyre_b * k
        return math.sin(vp.tyre_c * math.atan(bk - vp.tyre_e * (bk - math.atan(bk))))

    return max((i * 1e-4 for i in range(1, 5000)), key=force)


def _command_for_08g(params: PlantParams) -> float:
    """Wheel pressure for 0.8 g on a level road: brakes decelerate the car and its wheels'
    inertia, rolling resistance helps (aero drag is left as a small surplus)."""
    vp = params.vehicle
    r = vp.wheel_radius
    inertia = 2.0 * (vp.front_wheel_inertia + vp.rear_wheel_inertia)
    force = 0.8 * G * (vp.mass + inertia / r**2) - vp.rolling_resistance * vp.mass * G
    return force * r / _kb_total(params) + params.brakes.pushout_pressure


def _longest_lock(run: Run, wheel: int, min_speed: float, slip_lock: float) -> float:
    """Longest time [s] the wheel's slip stayed above ``slip_lock`` with the car faster than
    ``min_speed`` (below it ABS lets the wheels lock, as every ABS does at walking pace)."""
    best = cur = 0
    for s, v in zip(run.slip, run.v):
        cur = cur + 1 if s[wheel] > slip_lock and v > min_speed else 0
        best = max(best, cur)
    return best * 1e-3


def test_dry_road_stop_at_08_g_without_wheel_lock(plant_params) -> None:  # type: ignore[no-untyped-def]
    v0 = 27.78  # 100 km/h
    p_cmd = _command_for_08g(plant_params)
    assert 60e5 < p_cmd < 75e5  # ~67 bar on this car
    r = _rig_run(plant_params, lambda t: p_cmd, 6.0, until_stop=True, ego={"speed": v0})
    assert r.v[-1] <= STOPPED
    # Mean deceleration while the speed falls from 90 % to 10 % (after the pressure build).
    dec = [-a for a, v in zip(r.a, r.v) if 0.1 * v0 < v < 0.9 * v0]
    mean_dec = sum(dec) / len(dec)
    assert 0.8 * G * 0.98 < mean_dec < 0.8 * G + 0.25  # + up to ~0.2 m/s^2 of aero drag
    # No wheel near lock: every slip stays well below the tyre's force peak, no ABS action.
    k_peak = _peak_slip(plant_params)
    assert 0.1 < k_peak < 0.3
    assert max(max(s) for s in r.slip) < 0.5 * k_peak
    assert all(st == (NORMAL,) * 4 for st in r.abs_states)
    # Stopping distance against the ideal constant-deceleration stop (ramp costs ~0.1 s).
    d_ideal = v0**2 / (2 * 0.8 * G)
    assert d_ideal < r.x[-1] < d_ideal + v0 * 0.15


def test_low_mu_abs_keeps_wheels_unlocked_and_stops_plausibly(plant_params) -> None:  # type: ignore[no-untyped-def]
    """mu = 0.3 with the 0.8 g command (about three times the lock pressure): ABS."""
    v0, mu = 27.78, 0.3
    p_cmd = _command_for_08g(plant_params)
    r = _rig_run(
        plant_params,
        lambda t: p_cmd,
        15.0,
        until_stop=True,
        ego={"speed": v0},
        road={"mu": mu, "grade": 0.0},
    )
    plant = r.plant
    assert r.v[-1] <= STOPPED
    assert any(st != (NORMAL,) * 4 for st in r.abs_states)  # ABS worked
    # No wheel past the tyre's peak into lock (slip > 0.3) for more than 150 ms above the
    # ABS cut-off speed.
    vmin = plant_params.abs.min_speed
    for j in range(4):
        assert _longest_lock(r, j, vmin, 0.3) < 0.150
    # Stopping distance bounds [m]: no car beats the adhesion limit plus rolling resistance and
    # the drag at v0 (lower); ABS must use at least 75 % of mu after a 0.3 s build (upper).
    vp = plant_params.vehicle
    a_max = (
        mu + vp.rolling_resistance
    ) * G + 0.5 * vp.air_density * vp.drag_area * v0**2 / vp.mass
    d_min = v0**2 / (2 * a_max)
    d_max = 0.3 * v0 + v0**2 / (2 * 0.75 * mu * G)
    assert d_min < r.x[-1] < d_max
    # The HCU moved fluid to the accumulators and back, and lost none: the fluid in calipers,
    # accumulators and compliances is what the piston displaced less what went to the reservoir.
    h, hp = plant.hyd, plant_params.hydraulics
    fluid = h.wheel_volume() + sum(h.v_lpa) + hp.mc_compliance * h.p_mc
    fluid += hp.line_compliance * sum(h.p_c)
    displaced = h.area * plant.booster.y - h.reservoir_volume
    assert fluid == pytest.approx(displaced + h.gas_volume, rel=1e-9, abs=1e-12)
    assert h.pump_work > 0.0


def test_passive_braking_gives_the_reaction_disc_boost_ratio(plant_params, ctrl_params) -> None:  # type: ignore[no-untyped-def]
    """Driver on the pedal, no ADAS request: output-rod force / input-rod force = 1 / the
    reaction disc's area ratio (config/plant.yaml: 0.22 -> 4.55) at every pedal force."""
    expected = 1.0 / plant_params.pedal.disc_area_ratio
    from plant_checks import boost_ratios  # (it imports this module's helpers)

    for foot in (50.0, 150.0, 300.0):  # [N] at the pedal pad
        ratios, _ = boost_ratios(plant_params, ctrl_params, foot)
        assert sum(ratios) / len(ratios) == pytest.approx(expected, rel=0.03), foot


# --- physical limit of a pressure step --------------------------------------------------------
def test_step_limit_grows_with_the_step_and_bounds_the_controller(
    plant_params,  # type: ignore[no-untyped-def]
    ctrl_params,
) -> None:
    l50 = pressure_step_limit(plant_params, 50e5)
    l80 = pressure_step_limit(plant_params, 80e5)
    l120 = pressure_step_limit(plant_params, 120e5)
    assert l50.t_to_target < l80.t_to_target < l120.t_to_target
    assert l80.t_10_90 < l120.t_10_90
    for lim in (l50, l80, l120):
        assert 0.01 < lim.t_10_90 < lim.t_to_target < 0.5
        assert lim.peak_current <= plant_params.motor.current_limit + 1e-9
        assert lim.peak_speed > 100.0
    # At 12 V the back-EMF caps the speed: the drive is voltage limited, and its current falls
    # short of the limit once the motor runs.
    assert l80.voltage_limited
    umax = plant_params.motor.modulation_limit * plant_params.motor.bus_voltage / math.sqrt(3)
    m = plant_params.motor
    assert l80.peak_speed < 1.1 * umax / (m.pole_pairs * m.flux_linkage)  # no-load speed
    # A step from a held pressure is shorter than from rest (no clearance to take up).
    l_20_80 = pressure_step_limit(plant_params, 80e5, 20e5)
    assert l_20_80.p_settled == pytest.approx(20e5, abs=0.5e5)
    assert l_20_80.t_to_target < l80.t_to_target
    # The full controller cannot beat the limit (same signal: front-left wheel pressure).
    run = bench.pressure_loop(plant_params, ctrl_params, lambda t: 80e5, 0.4)
    ts, ps = list(run.t), list(run.wheel)
    t10 = next(t for t, p in zip(ts, ps) if p >= 8e5)
    t90 = next(t for t, p in zip(ts, ps) if p >= 72e5)
    assert t90 - t10 >= l80.t_10_90 - 1e-3  # the controller samples at 1 ms


def test_step_limit_follows_the_drive_limits(plant_params) -> None:  # type: ignore[no-untyped-def]
    """At 12 V the rise is speed (back-EMF) limited: the current limit only shortens the first
    milliseconds of acceleration, a higher bus voltage shortens the whole rise."""
    base = pressure_step_limit(plant_params, 70e5)
    low_i = paramspec.replace_flat(plant_params, {"motor.current_limit": 40.0})
    slow = pressure_step_limit(low_i, 70e5)
    assert slow.peak_current == pytest.approx(40.0, abs=0.5)
    assert slow.t_to_target > base.t_to_target + 1e-3
    assert slow.t_10_90 >= base.t_10_90 - 1e-6
    base = pressure_step_limit(plant_params, 50e5)
    high_v = paramspec.replace_flat(plant_params, {"motor.bus_voltage": 24.0})
    fast = pressure_step_limit(high_v, 50e5)
    assert fast.t_to_target < 0.8 * base.t_to_target
    assert fast.peak_speed > 1.3 * base.peak_speed


def test_step_limit_rejects_bad_requests(plant_params) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="finite"):
        pressure_step_limit(plant_params, math.nan)
    with pytest.raises(ValueError, match="above p_start"):
        pressure_step_limit(plant_params, 20e5, 30e5)
    with pytest.raises(ValueError, match=">= 0"):
        pressure_step_limit(plant_params, 20e5, -1e5)
    reach = static_pressure_reach(plant_params)
    assert 150e5 < reach < 250e5
    with pytest.raises(ValueError, match="current limit can hold"):
        pressure_step_limit(plant_params, reach)


def test_release_limit_is_fast_and_ordered(plant_params) -> None:  # type: ignore[no-untyped-def]
    """The 80 -> 20 bar release at full reverse current: the wheel falls through 74 bar (10 %
    of the step) before 26 bar (90 %), both within tens of milliseconds."""
    t10 = pressure_release_limit(plant_params, 74e5, 80e5)
    t90 = pressure_release_limit(plant_params, 26e5, 80e5)
    assert 0.0 < t10 < t90 < 0.1
    with pytest.raises(ValueError, match="p_target"):
        pressure_release_limit(plant_params, 30e5, 20e5)
    with pytest.raises(ValueError, match="finite"):
        pressure_release_limit(plant_params, math.nan, 20e5)
