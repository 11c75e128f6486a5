"""The figures behind the plant's physics and behaviour checks (src/ebooster_plant/README.md).

Runs the same experiments as tests/test_plant_physics.py (it reuses their helpers) and prints
the measured figures the tests only bound: energy account of the braking cycle, the step-halving
differences, the 0.8 g dry stop, the mu = 0.3 ABS stop, the passive boost ratio, the HCU backup
build rate and the physical step limits.

    python benchmarks/plant_checks.py
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import make_scenario  # noqa: E402
from ebooster_common import paramspec  # noqa: E402
from ebooster_control.cascade import (  # noqa: E402
    TARGET_RELEASE,
    ControllerParams,
    PressureController,
)
from ebooster_plant.limits import PressureRig, pressure_step_limit  # noqa: E402
from ebooster_plant.params import PlantParams  # noqa: E402
from ebooster_plant.plant import Plant  # noqa: E402
from ebooster_tools.offline import controller_input  # noqa: E402
from test_plant_physics import (  # noqa: E402
    G,
    _command_for_08g,
    _longest_lock,
    _peak_slip,
    _rig_run,
)


def energy(pp: PlantParams) -> None:
    print("== energy account: rig, 80 bar for 0.6 s, release for 0.3 s ==")
    for div in (1, 2):
        q = paramspec.replace_flat(pp, {"sim.step": pp.sim.step / div})
        plant = Plant(q, make_scenario())
        rig = PressureRig(plant)
        n = round(0.9 / q.sim.step)
        for k in range(n):
            rig.step(80e5 if k < 2 * n // 3 else 0.0)
        e = plant.energy_account()
        print(
            f"step {q.sim.step * 1e6:.0f} us: in {e.electrical:.3f} J = copper {e.copper:.3f}"
            f" + friction {e.friction:.3f} + bearing {e.bearing:.4f} + end stop"
            f" {e.end_stop:.3f} + throttle {e.throttle:.3f} + stored {e.stored:.2e}"
            f" + residual {e.residual:.4f} J ({100 * e.residual / e.electrical:.3f} %)"
        )


def halving(pp: PlantParams) -> None:
    print("== halving sim.step: 20 m/s, 60 bar, dry ==")
    out = []
    for div in (1, 2):
        q = paramspec.replace_flat(pp, {"sim.step": pp.sim.step / div})
        r = _rig_run(q, lambda t: 60e5, 4.0, until_stop=True, ego={"speed": 20.0})
        p_fl = [p[0] for p in r.p_w]
        out.append((r.x[-1], max(p_fl), sum(p_fl[500:1500]) / 1000))
    (d1, k1, l1), (d2, k2, l2) = out
    print(
        f"distance {d1:.4f} / {d2:.4f} m ({100 * (d2 / d1 - 1):+.4f} %), peak "
        f"{k1 / 1e5:.3f} / {k2 / 1e5:.3f} bar ({100 * (k2 / k1 - 1):+.4f} %), plateau "
        f"{l1 / 1e5:.3f} / {l2 / 1e5:.3f} bar ({100 * (l2 / l1 - 1):+.4f} %)"
    )


def stops(pp: PlantParams) -> None:
    v0 = 27.78
    p_cmd = _command_for_08g(pp)
    print(f"== stops from 100 km/h, command {p_cmd / 1e5:.2f} bar (0.8 g on a level road) ==")
    print(f"tyre force peak at slip {_peak_slip(pp):.3f}")
    for mu in (1.0, 0.3):
        r = _rig_run(
            pp,
            lambda t: p_cmd,
            15.0,
            until_stop=True,
            ego={"speed": v0},
            road={"mu": mu, "grade": 0.0},
        )
        dec = [-a for a, v in zip(r.a, r.v) if 0.1 * v0 < v < 0.9 * v0]
        vmin = pp.abs.min_speed
        fast = [s for s, v in zip(r.slip, r.v) if v > vmin]
        locks = [_longest_lock(r, j, vmin, 0.3) for j in range(4)]
        abs_ms = sum(1 for st in r.abs_states if any(st))
        print(
            f"mu {mu}: stop {r.t[-1]:.2f} s, {r.x[-1]:.2f} m (v^2/(2 mu g) = "
            f"{v0**2 / (2 * mu * G):.2f} m; ideal 0.8 g: {v0**2 / (2 * 0.8 * G):.2f} m), "
            f"mean decel 90->10 % {sum(dec) / len(dec):.3f} m/s^2 ({sum(dec) / len(dec) / G:.3f}"
            f" g), max slip above {vmin} m/s {max(max(s) for s in fast):.3f}, longest slip>0.3 "
            f"{max(locks) * 1e3:.0f} ms, ABS active {abs_ms} ms, pump work "
            f"{r.plant.hyd.pump_work:.1f} J"
        )


def boost_ratios(pp: PlantParams, cp: ControllerParams, foot: float) -> tuple[list[float], float]:
    """Passive braking at a pedal force ``foot`` [N], the controller in passive mode: output-rod
    force / input-rod force over 0.6-0.9 s, and the MC pressure at the end [Pa]."""
    plant = Plant(pp, make_scenario(pedal=[[0.0, 0.0], [0.1, foot], [10.0, foot]]))
    ctrl = PressureController(cp)
    out = plant.tick()
    ratios = []
    for k in range(900):
        b = out.booster
        o = ctrl.step(
            1e-3,
            controller_input(0.0, TARGET_RELEASE, b),
        )
        plant.command_current(o.current_ref)
        out = plant.tick()
        if k >= 600:
            ratios.append(plant.hyd.p_mc * plant.hyd.area / (foot * pp.pedal.pedal_ratio))
    return ratios, plant.hyd.p_mc


def boost(pp: PlantParams, cp: ControllerParams) -> None:
    print("== passive braking: output-rod force / input-rod force (controller, passive mode) ==")
    for foot in (50.0, 100.0, 150.0, 200.0, 300.0):
        ratios, p_mc = boost_ratios(pp, cp, foot)
        print(
            f"foot {foot:5.0f} N (input rod {foot * pp.pedal.pedal_ratio:5.0f} N): MC "
            f"{p_mc / 1e5:6.1f} bar, ratio {sum(ratios) / len(ratios):.3f} "
            f"(1/disc_area_ratio = {1 / pp.pedal.disc_area_ratio:.3f})"
        )


def backup(pp: PlantParams) -> None:
    print("== booster failed, 40 bar requested: HCU backup ==")
    plant = Plant(pp, make_scenario())
    plant.inject_fault("booster_failed")
    plant.request_pressure(40e5)
    h, hp = plant.hyd, pp.hydraulics
    tr = []
    for _ in range(1000):
        plant.tick()
        tr.append((plant.t, h.v_w[0] + h.v_w[3] + hp.line_compliance * h.p_c[0], min(h.p_w)))
    a = next(r for r in tr if r[2] >= 2e5)
    b = next(r for r in tr if r[2] >= 30e5)
    t35 = next(r[0] for r in tr if r[2] >= 35e5)
    print(
        f"circuit volume rate 2->30 bar {1e6 * (b[1] - a[1]) / (b[0] - a[0]):.2f} cm^3/s "
        f"(free delivery {hp.pump_flow * 1e6:.0f}); 35 bar after {t35:.3f} s; settles at "
        f"{min(h.p_w) / 1e5:.2f} bar"
    )


def limits(pp: PlantParams) -> None:
    print("== physical limit of a pressure step (I* = current limit) ==")
    for p0, p1 in (
        (0.0, 20e5),
        (0.0, 50e5),
        (0.0, 80e5),
        (0.0, 120e5),
        (0.0, 160e5),
        (20e5, 80e5),
    ):
        r = pressure_step_limit(pp, p1, p0)
        print(
            f"{p0 / 1e5:4.0f} -> {p1 / 1e5:4.0f} bar: wheel 10-90 {r.t_10_90 * 1e3:6.1f} ms, to "
            f"target {r.t_to_target * 1e3:6.1f} ms; MC 10-90 {r.mc_t_10_90 * 1e3:6.1f} ms; peak "
            f"{r.peak_current:5.1f} A, {r.peak_speed:5.0f} rad/s, voltage limited "
            f"{r.voltage_limited}"
        )


def main() -> int:
    pp = paramspec.load(PlantParams, ROOT / "config" / "plant.yaml", "plant")
    cp = paramspec.load(
        ControllerParams, ROOT / "config" / "pressure_controller.yaml", "pressure_controller"
    )
    energy(pp)
    halving(pp)
    stops(pp)
    boost(pp, cp)
    backup(pp)
    limits(pp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
