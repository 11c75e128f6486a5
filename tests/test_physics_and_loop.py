"""Plant physics checks and the closed loop (controller core + plant core, no ROS)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from conftest import CONFIG, make_scenario
from ebooster_common import scenario
from ebooster_plant.hydraulics import SUCTION_CAVITATION, Hydraulics
from ebooster_plant.plant import Plant
from ebooster_tools.offline import run


def test_pv_curve_monotonic(plant_params) -> None:  # type: ignore[no-untyped-def]
    h = Hydraulics(plant_params.hydraulics)
    ps = [i * 1e5 for i in range(0, 201)]
    for pv in h.pv:
        vols = [pv.volume(p) for p in ps]
        assert all(b > a for a, b in zip(vols, vols[1:]))
        # soft at low pressure, stiff at high: compliance falls
        assert pv.compliance(2e5) > 3 * pv.compliance(80e5)


def test_mc_cavitates_instead_of_pulling_a_deep_vacuum(plant_params) -> None:  # type: ignore[no-untyped-def]
    """USVs closed (a backup), the ports shut: a piston retracting faster than the cup seals
    refill the chambers leaves a cavity at SUCTION_CAVITATION, not a vacuum below it (it was
    -9.6 bar gauge at -94 mm/s); advancing again, the piston first fills the cavity at that
    pressure, then compresses the liquid; no fluid is made or lost."""
    hp = plant_params.hydraulics
    h = Hydraulics(hp)
    h.usv_closed[:] = True
    dt, y, v = 1e-4, 10e-3, -0.094  # [s], [m] ports shut (mc_dead_travel ~1.5 mm), [m/s]
    assert y > hp.mc_dead_travel + hp.port_close_travel

    def liquid() -> float:  # the fluid held, less the cavity, the displacement, the refill
        held = h.wheel_volume() + sum(h.v_lpa) + hp.mc_compliance * h.p_mc
        held += hp.line_compliance * sum(h.p_c)
        return held - h.gas_volume - (h.area * y - h.reservoir_volume)

    start = liquid()
    lowest = 0.0
    for _ in range(300):  # 30 ms, 2.8 mm back
        y += v * dt
        h.step(dt, y, v)
        lowest = min(lowest, h.p_mc)
    assert lowest == pytest.approx(SUCTION_CAVITATION)
    swept = hp.piston_area * 2.8e-3
    assert 0.2 * swept < h.gas_volume < swept  # the cup seals refill a part (measured 61 %)
    cavity = h.gas_volume

    before = liquid()
    assert before == pytest.approx(start, abs=1e-12)
    v = 0.05
    filled_at = None
    for k in range(400):
        y += v * dt
        h.step(dt, y, v)
        if h.gas_volume > 0.0:
            assert h.p_mc == SUCTION_CAVITATION
        elif filled_at is None:
            filled_at = k
    assert filled_at is not None and h.p_mc > 0.5e5  # liquid compressed after the cavity
    # The piston and the seals' refill (still open at the floor) fill it together, so no
    # later than the piston alone would.
    assert 0 < filled_at * dt * v * h.area <= cavity * (1.0 + 1e-6) + v * dt * h.area
    assert liquid() == pytest.approx(before, abs=1e-12)


def _hold_current(plant: Plant, i_q: float, ticks: int) -> None:
    for _ in range(ticks):
        plant.command_current(i_q)
        plant.tick()


def test_static_pressure_is_rod_force_over_area(plant_params) -> None:  # type: ignore[no-untyped-def]
    plant = Plant(plant_params, make_scenario())
    _hold_current(plant, 25.0, 600)
    b, h, tr = plant.booster, plant.hyd, plant.params.transmission
    assert abs(b.v) < 1e-6  # at rest (stuck in the friction band)
    rod_force = b.n * plant.drive.kt * plant.drive.i_q - b.spring_force(b.y) - b.friction
    assert h.p_mc * h.area == pytest.approx(rod_force, rel=2e-3)
    assert all(p == pytest.approx(h.p_mc, rel=1e-3) for p in h.p_w)
    assert tr.max_travel > b.y > 0


def test_coast_down_matches_rolling_and_drag(plant_params) -> None:  # type: ignore[no-untyped-def]
    plant = Plant(plant_params, make_scenario(ego={"speed": 30.0}, duration=3.0))
    v0 = plant.vehicle.v
    _hold_current(plant, -2.0, 1000)
    vp = plant_params.vehicle
    m_eff = vp.mass + 2 * (vp.front_wheel_inertia + vp.rear_wheel_inertia) / vp.wheel_radius**2
    v_mid = 0.5 * (v0 + plant.vehicle.v)
    f = vp.rolling_resistance * vp.mass * 9.80665 + 0.5 * vp.air_density * vp.drag_area * v_mid**2
    assert (v0 - plant.vehicle.v) / 1.0 == pytest.approx(f / m_eff, rel=0.03)


def test_booster_fault_hcu_backup_builds_pressure(plant_params) -> None:  # type: ignore[no-untyped-def]
    """Booster dead, 40 bar requested: the ESC closes the USVs, opens the HSVs and its pumps
    build the pressure from the MC/reservoir, at their displacement rate, then the closed USVs
    relieve at the request. ESP-class pumps deliver 8-14 cm^3/s per circuit (issue #3)."""
    plant = Plant(plant_params, make_scenario())
    plant.inject_fault("booster_failed")
    plant.request_pressure(40e5)
    h, hp = plant.hyd, plant_params.hydraulics
    trace = []  # (t, circuit-0 fluid volume, lowest wheel pressure, MC pressure)
    for _ in range(1000):
        plant.command_current(50.0)  # ignored: the drive is dead
        plant.tick()
        v0 = h.v_w[0] + h.v_w[3] + hp.line_compliance * h.p_c[0]
        trace.append((plant.t, v0, min(h.p_w), h.p_mc))
    assert plant.booster.y == 0.0  # the motor is dead, and the pump's suction does not
    assert min(r[3] for r in trace) > SUCTION_CAVITATION  # pull the rod in
    assert all(p == pytest.approx(40e5, abs=0.2e5) for p in h.p_w)  # relieved at the request
    # Volume rate of circuit 0 while its wheels go from 2 to 30 bar: the pump's displacement
    # rate, Q_0 (1 - p / p_stall) at most, less what sucking through the MC costs.
    a = next(r for r in trace if r[2] >= 2e5)
    b = next(r for r in trace if r[2] >= 30e5)
    rate = (b[1] - a[1]) / (b[0] - a[0])
    assert 8e-6 < rate < hp.pump_flow * (1.0 - 2e5 / hp.pump_stall_pressure)
    # The pumps' work went into the calipers and the valves (energy account closes).
    e = plant.energy_account()
    assert e.pump_work > 1.0 and e.electrical == 0.0
    assert abs(e.residual) < 0.01 * e.pump_work


# The closed-loop pressure tests (0 -> 80 bar step, baseline comparison) moved to
# tests/test_control.py, which holds the benchmark's figures (benchmarks/bench_control.py).


def test_offline_acc_follows_lead_without_collision() -> None:
    sc = scenario.load(CONFIG / "scenarios" / "smoke_follow.yaml")
    tr = run(sc, Path(CONFIG))
    assert min(tr.gap) > 5.0
    assert tr.speed[0] == pytest.approx(15.0, abs=0.1)
    assert tr.speed[-1] < 6.0  # slowed down to the lead's 5 m/s
    assert max(tr.p_target) > 10e5  # it braked through the whole chain
    assert all(math.isfinite(v) for v in tr.speed)
