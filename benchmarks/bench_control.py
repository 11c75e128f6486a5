"""Benchmark of the pressure controller against the paper's tests (offline and on the graph).

Runs the controller core and the plant core in one process with the graph's timing: the
pressure target arrives at 100 Hz (zero-order hold, as /ebooster/pressure_target), the
controller answers each 1 kHz booster sample and the plant applies the answer one sample later
(the DDS hop). Every figure is measured on the plant's TRUE front-left wheel-cylinder pressure
and TRUE vehicle speed, never on a sensor.

Tests: pressure steps 0->20, 0->50, 0->80, 80->20 bar; sines 10-50 bar at 1 and 2 Hz; the
paper's Fig. 10 deceleration profiles (sinusoidal, trapezoidal) as open-loop ADAS commands
through the inverse model (``ebooster_tools.offline.run``). Each with this controller, the
baseline (the same controller with every ``features`` flag off: plain cascaded PI) and this
controller on spread plants (PV stiffness +-15 %, friction +-30 %, pad mu +-20 %, mass +40 %),
without retuning.

    python benchmarks/bench_control.py            # table -> stdout + docs/control_benchmark.md,
                                                  # plots -> docs/img/control_*.png
    python benchmarks/bench_control.py --quick    # fewer spread corners (two extremes)
    python benchmarks/bench_control.py --graph    # + this controller's tests on the running
                                                  # node graph in lockstep (column "graph")

The graph variant starts the real processes (ROS domain ``GRAPH_DOMAIN``): for the pressure
tests plant, pressure_controller, recorder and this file as a 100 Hz pressure-target source
(``--target-node``, standing in for the inverse model), for Fig. 10 the whole
``scripts/start_graph.sh SCENARIO BAG --lockstep`` graph; figures from the recorded bags.
"""

from __future__ import annotations

import argparse
import bisect
import itertools
import math
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import graph_run  # benchmarks/graph_run.py (this script's folder is on the path)
import numpy as np
import yaml

from ebooster_common import paramspec
from ebooster_common import scenario as scenario_mod
from ebooster_control.cascade import DRIVE_OK, ControllerParams, PressureController
from ebooster_control.inverse_model import G, InverseModelParams
from ebooster_control.monitor import (
    MonitorConfig,
    MonitorParams,
    PlausibilityMonitor,
    supervised_step,
)
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import Plant
from ebooster_plant.spread import Spread, spread_plant
from ebooster_tools import offline

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
BAR = 1e5
TARGET_PERIOD = 0.01  # [s] /ebooster/pressure_target rate of the inverse model node
#: The pressure tests feed the target at the controller's own 1 kHz, as the paper's rapid-
#: prototyping tests generate it on the controller; the sines are also run with the 100 Hz
#: stream of the graph (extra rows) to show what the command path's hold costs.
PRESSURE_TEST_PERIOD = 0.001  # [s]
FEATURES = (
    "feedforward",
    "friction_compensation",
    "load_compensation",
    "inertia_compensation",
    "gain_scheduling",
)


# --- parameter sets ------------------------------------------------------------------------
def load_params(config: Path = CONFIG) -> tuple[PlantParams, ControllerParams]:
    pp = paramspec.load(PlantParams, config / "plant.yaml", "plant")
    cp = paramspec.load(
        ControllerParams, config / "pressure_controller.yaml", "pressure_controller"
    )
    return pp, cp


def load_monitor(config: Path = CONFIG) -> MonitorParams:
    """The plausibility monitor's parameters (with the PV model's adaptation)."""
    path = config / "pressure_controller.yaml"
    return paramspec.load(MonitorConfig, path, "pressure_controller").monitor


#: The baseline's own pressure-PID gains: with this controller's (kp 1.0, Ti 15 ms) the plain
#: cascade overshoots a 0 -> 80 bar step by ~39 bar (no scheduling: the gain that suits the
#: soft low-pressure end is far too high at 80 bar); these were its best of the values tried.
BASELINE_GAINS = {"gains.pressure_kp": 0.6, "gains.pressure_ti": 0.03}


def baseline(cp: ControllerParams) -> ControllerParams:
    """The plain cascaded PI: the same controller with every technique switched off (and its
    own pressure-PID gains, ``BASELINE_GAINS``)."""
    return paramspec.replace_flat(
        cp, {**{f"features.{k}": False for k in FEATURES}, **BASELINE_GAINS}
    )


def spread_corners(quick: bool) -> list[Spread]:
    """All corners of the spread box (mass only ever +40 %); ``quick``: the two extremes."""
    if quick:
        return [Spread(0.85, 1.3, 0.8, 1.4), Spread(1.15, 0.7, 1.2, 1.4)]
    return [
        Spread(k, f, mu, 1.4)
        for k, f, mu in itertools.product((0.85, 1.15), (0.7, 1.3), (0.8, 1.2))
    ]


# --- the pressure loop ---------------------------------------------------------------------
@dataclass
class PressureRun:
    t: np.ndarray
    target: np.ndarray  # [Pa] as published (100 Hz hold)
    wheel: np.ndarray  # [Pa] true FL wheel pressure
    current: np.ndarray  # [A] I*
    parts: dict[str, np.ndarray] = field(default_factory=dict)
    model: tuple[float, float] = (1.0, 0.0)  # the PV model's (scale, offset [m]) at the end


def scenario_at_rest(duration: float) -> scenario_mod.Scenario:
    return scenario_mod.parse(
        {
            "duration": duration,
            "road": {"mu": 1.0, "grade": 0.0},
            "ego": {"speed": 0.0},
            "acc": {"enabled": False, "set_speed": 0.0, "time_gap": 1.8},
        },
        "pressure_bench",
    )


def pressure_loop(
    pp: PlantParams,
    cp: ControllerParams,
    target: Callable[[float], float],
    duration: float,
    target_period: float = TARGET_PERIOD,
    mp: MonitorParams | None = None,
    mon: PlausibilityMonitor | None = None,
) -> PressureRun:
    """Closed loop on a pressure-target profile [s -> Pa] with the graph's timing; the target
    is sampled every ``target_period`` [s] and held. The controller runs as in its node, the
    plausibility monitor and the PV model's adaptation in front (``mon``, which the run goes
    on from, e.g. one with a stored model; else a new one on ``mp``, None: the shipped
    configuration)."""
    plant = Plant(pp, scenario_at_rest(duration))
    ctrl = PressureController(cp)
    if mon is None:
        mon = PlausibilityMonitor(mp or load_monitor(), cp.nominal)
    period = pp.sim.state_period
    every = max(1, round(target_period / period))
    n = round(duration / period)
    ts, tgt, pw, cur = (np.empty(n) for _ in range(4))
    parts = {k: np.empty(n) for k in ("inertia", "feedback", "friction", "load", "trim")}
    out = plant.tick()
    pending = 0.0
    p_t = 0.0
    for k in range(n):
        plant.command_current(pending)
        if k % every == 0:
            # The target source starts once the controller drives the booster (its first
            # answers; as in the graph): a target while the drive still waits for its first
            # command would arm the monitor's take-over from an HCU backup that never braked.
            p_t = target(out.t) if out.booster.drive_state == DRIVE_OK else 0.0
        b = out.booster
        u = offline.controller_input(p_t, 1 if p_t > 0.0 else 0, b)
        o, _ = supervised_step(ctrl, mon, period, u, b.current_q, out.t)
        pending = o.current_ref
        out = plant.tick()
        ts[k] = out.t
        tgt[k] = p_t
        pw[k] = out.truth.wheel_pressure[0]
        cur[k] = o.current_ref
        parts["inertia"][k] = o.current_inertia
        parts["feedback"][k] = o.current_feedback
        parts["friction"][k] = o.current_friction
        parts["load"][k] = o.current_load
        parts["trim"][k] = o.position_ref - o.position_ff  # [m] the PID's travel correction
    return PressureRun(ts, tgt, pw, cur, parts, (mon.adaptation.scale, mon.adaptation.offset))


# --- the tests and their figures -----------------------------------------------------------
@dataclass(frozen=True)
class StepTest:
    name: str
    p_start: float  # [Pa]
    p_end: float  # [Pa]
    t_step: float = 0.2  # [s] (after 1.0 s at p_start when p_start > 0)
    length: float = 1.0  # [s] after the step

    def profile(self) -> Callable[[float], float]:
        t0 = self.step_time

        def f(t: float) -> float:
            return self.p_end if t >= t0 else self.p_start

        return f

    @property
    def step_time(self) -> float:
        return self.t_step + (1.0 if self.p_start > 0.0 else 0.0)

    @property
    def duration(self) -> float:
        return self.step_time + self.length


@dataclass(frozen=True)
class SineTest:
    name: str
    freq: float  # [Hz]
    p_lo: float = 10 * BAR
    p_hi: float = 50 * BAR
    t_start: float = 1.0  # [s] first 1 s at the mean, then the sine
    cycles_skipped: int = 1
    cycles: int = 3

    def profile(self) -> Callable[[float], float]:
        mean, amp = 0.5 * (self.p_lo + self.p_hi), 0.5 * (self.p_hi - self.p_lo)

        def f(t: float) -> float:
            if t < self.t_start:
                return mean
            return mean + amp * math.sin(2 * math.pi * self.freq * (t - self.t_start))

        return f

    @property
    def duration(self) -> float:
        return self.t_start + (self.cycles_skipped + self.cycles) / self.freq


STEPS = (
    StepTest("step 0->20 bar", 0.0, 20 * BAR),
    StepTest("step 0->50 bar", 0.0, 50 * BAR),
    StepTest("step 0->80 bar", 0.0, 80 * BAR),
    StepTest("step 80->20 bar", 80 * BAR, 20 * BAR),
)
SINES = (SineTest("sine 10-50 bar 1 Hz", 1.0), SineTest("sine 10-50 bar 2 Hz", 2.0))


def step_figures(run: PressureRun, test: StepTest) -> dict[str, float]:
    """10-90 % rise [s], the times from the step to 10 % and 90 % [s] (dead time and time to
    target), overshoot past the target [bar], 1-bar settling time [s] (after the step), steady
    error = mean |error| over the last 0.2 s [bar]."""
    t, p = run.t, run.wheel
    after = t >= test.step_time
    ta, pa = t[after] - test.step_time, p[after]
    span = test.p_end - test.p_start
    frac = (pa - test.p_start) / span
    i10 = int(np.argmax(frac >= 0.1)) if np.any(frac >= 0.1) else -1
    i90 = int(np.argmax(frac >= 0.9)) if np.any(frac >= 0.9) else -1
    rise = float(ta[i90] - ta[i10]) if i10 >= 0 and i90 >= 0 else math.inf
    sign = 1.0 if span > 0 else -1.0
    overshoot = max(0.0, float(np.max(sign * (pa - test.p_end)))) / BAR
    outside = np.abs(pa - test.p_end) > 1 * BAR
    settle = float(ta[np.nonzero(outside)[0][-1]]) if np.any(outside) else 0.0
    last = ta >= ta[-1] - 0.2
    steady = float(np.mean(np.abs(pa[last] - test.p_end))) / BAR
    t10 = float(ta[i10]) if i10 >= 0 else math.inf
    t90 = float(ta[i90]) if i90 >= 0 else math.inf
    return {
        "rise": rise,
        "t10": t10,
        "t90": t90,
        "overshoot": overshoot,
        "settle": settle,
        "steady": steady,
    }


def sine_figures(run: PressureRun, test: SineTest) -> dict[str, float]:
    """RMS error [bar] and phase lag [deg] over the last ``cycles`` whole cycles; phase and gain
    from a least-squares fit of the fundamental to the target and to the response."""
    t0 = test.t_start + test.cycles_skipped / test.freq
    sel = run.t >= t0
    t, p, r = run.t[sel], run.wheel[sel], run.target[sel]
    # The target is the continuous sine (the 100 Hz hold is the command path's own lag).
    ref = np.array([test.profile()(x) for x in t])
    rms = float(np.sqrt(np.mean((p - ref) ** 2))) / BAR
    w = 2 * math.pi * test.freq
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    cr = np.linalg.lstsq(basis, ref, rcond=None)[0]
    cp = np.linalg.lstsq(basis, p, rcond=None)[0]
    lag = math.degrees(math.atan2(cr[1], cr[0]) - math.atan2(cp[1], cp[0]))
    lag = (lag + 180.0) % 360.0 - 180.0
    gain = math.hypot(cp[0], cp[1]) / math.hypot(cr[0], cr[1])
    del r
    return {"rms": rms, "lag": lag, "gain": gain}


# --- Fig. 10 -------------------------------------------------------------------------------
def fig10_scenario(kind: str) -> scenario_mod.Scenario:
    """The scenario file if the scenario library has it, else this benchmark's own profile.

    Own profiles (the paper shows them only as plots; shapes as in its Fig. 10): from 20 m/s,
    sinusoidal: d(t) = 1.5 + 1.0 sin(2 pi 0.2 (t - 1)) m/s^2 for 1 < t < 6 s; trapezoidal:
    ramp to 3 m/s^2 in 1 s, hold 3 s, ramp out in 1 s."""
    path = CONFIG / "scenarios" / f"fig10_{kind}.yaml"
    if path.exists():
        return scenario_mod.load(path)
    if kind == "sine":
        cmds = [[1.0, 0.0]] + [
            [1.0 + 0.05 * i, 1.5 + 1.0 * math.sin(2 * math.pi * 0.2 * 0.05 * i)]
            for i in range(0, 101)
        ]
        cmds += [[6.05, 0.0]]
    else:
        cmds = [[0.0, 0.0], [1.0, 0.0], [2.0, 3.0], [5.0, 3.0], [6.0, 0.0]]
    return scenario_mod.parse(
        {
            "duration": 8.0,
            "road": {"mu": 1.0, "grade": 0.0},
            "ego": {"speed": 20.0},
            "acc": {"enabled": False, "set_speed": 0.0, "time_gap": 1.8},
            "commands": cmds,
        },
        f"fig10_{kind}",
    )


@dataclass
class Fig10Run:
    t: np.ndarray
    speed: np.ndarray
    speed_ref: np.ndarray
    accel: np.ndarray
    decel_cmd: np.ndarray
    target: np.ndarray
    wheel: np.ndarray


def fig10_run(
    sc: scenario_mod.Scenario, pp: PlantParams, cp: ControllerParams, config: Path = CONFIG
) -> Fig10Run:
    tr = offline.run(sc, config, plant_params=pp, ctrl_params=cp)
    t = np.asarray(tr.t)
    d, v_ref = speed_reference(sc, t, config)
    return Fig10Run(
        t,
        np.asarray(tr.speed),
        v_ref,
        np.asarray(tr.accel),
        d,
        np.asarray(tr.p_target),
        np.asarray(tr.p_wheel),
    )


def speed_reference(
    sc: scenario_mod.Scenario, t: np.ndarray, config: Path = CONFIG
) -> tuple[np.ndarray, np.ndarray]:
    """The commanded deceleration [m/s^2] and the speed it asks for [m/s] at the times ``t``
    [s of scenario time]: the initial speed minus the integral of the commanded deceleration,
    but never less than the car's own coast-down (rolling resistance and drag of the NOMINAL
    vehicle, config/inverse_model.yaml): a brake cannot push, and with no drive torque in these
    open-loop tests a command below the coast-down is not reachable."""
    prof = scenario_mod_profile(sc)
    ip = paramspec.load(InverseModelParams, config / "inverse_model.yaml", "inverse_model")
    veh = ip.vehicle
    d = np.array([max(0.0, prof(x)) for x in t])
    v_ref = np.empty_like(t)
    v = sc.ego_speed
    t_prev = 0.0
    for k, (tk, dk) in enumerate(zip(t, d)):
        coast = (
            veh.rolling_resistance * veh.mass * G + 0.5 * veh.air_density * veh.drag_area * v * v
        ) / (veh.mass * veh.rotating_mass_factor)
        v = max(v - max(dk, coast if v > 0.0 else 0.0) * (tk - t_prev), 0.0)
        t_prev = tk
        v_ref[k] = v
    return d, v_ref


def scenario_mod_profile(sc: scenario_mod.Scenario) -> Callable[[float], float]:
    from ebooster_plant.world import Profile

    prof = Profile(sc.commands)
    t_end = sc.commands[-1][0]

    def f(t: float) -> float:
        return prof(t) if t <= t_end else 0.0

    return f


def plateau_window(sc: scenario_mod.Scenario, settle: float = 0.5) -> tuple[float, float]:
    """The longest span over which the command is constant and > 0, minus ``settle`` at its
    start (the pressure's transient) [s]."""
    best = (0.0, 0.0)
    for (ta, da), (tb, db) in zip(sc.commands, sc.commands[1:]):
        if da == db and da > 0 and tb - ta > best[1] - best[0]:
            best = (ta, tb)
    return best[0] + settle, best[1]


def fig10_figures(run: Fig10Run, sc: scenario_mod.Scenario) -> dict[str, float]:
    """Speed following error max |v - v_ref| [m/s] while braking (until 0.5 s after the last
    command); pressure error RMS [bar] over the whole braking; for the trapezoid, the plateau
    error RMS [bar] (true wheel pressure against the published target, plateau minus 0.5 s)."""
    t_end = sc.commands[-1][0] + 0.5
    sel = run.t <= t_end
    f = {"speed_err": float(np.max(np.abs(run.speed[sel] - run.speed_ref[sel])))}
    braking = sel & (run.target > 1 * BAR)
    if np.any(braking):
        e = run.wheel[braking] - run.target[braking]
        f["p_rms"] = float(np.sqrt(np.mean(e**2))) / BAR
    t0, t1 = plateau_window(sc)
    if t1 > t0:
        pl = (run.t >= t0) & (run.t <= t1)
        e = run.wheel[pl] - run.target[pl]
        f["plateau_rms"] = float(np.sqrt(np.mean(e**2))) / BAR
        f["plateau_max"] = float(np.max(np.abs(e))) / BAR
    return f


# --- the physical limit --------------------------------------------------------------------
def physical_limit(pp: PlantParams, p_target: float) -> tuple[float, float] | None:
    """The plant's physical (10-90 % rise, time to target) [s] of a step from 0, if
    ``ebooster_plant.limits`` exists."""
    try:
        from ebooster_plant.limits import pressure_step_limit
    except ImportError:
        return None
    lim = pressure_step_limit(pp, p_target, p_start=0.0)
    return float(lim.t_10_90), float(lim.t_to_target)


def physical_times(pp: PlantParams, p_target: float) -> tuple[float, float] | None:
    """The plant's physical times from a step 0 -> ``p_target`` to 10 % and to 90 % [s] (the
    benchmark's t10 / t90 definitions): the fastest step stopped at 10 % / 90 % of the target
    (full current up to there, so the same run as the whole step's)."""
    lo, hi = physical_limit(pp, 0.1 * p_target), physical_limit(pp, 0.9 * p_target)
    return None if lo is None or hi is None else (lo[1], hi[1])


def physical_rise_limit(pp: PlantParams, p_target: float) -> float | None:
    """The plant's physical 10-90 % rise limit [s] of a step from 0 (None: not available)."""
    lim = physical_limit(pp, p_target)
    return None if lim is None else lim[0]


# --- the whole benchmark -------------------------------------------------------------------
@dataclass
class Results:
    figures: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    runs: dict[str, dict[str, Any]] = field(default_factory=dict)
    floors: dict[str, float] = field(default_factory=dict)  # ``noise_floors``
    learned: dict[str, float] = field(default_factory=dict)  # plant -> learned PV scale
    model: tuple[float, float] = (1.0, 0.0)  # the PV model learned on the nominal plant

    def put(self, test: str, who: str, figs: dict[str, float], run: Any = None) -> None:
        self.figures.setdefault(test, {})[who] = figs
        if run is not None:
            self.runs.setdefault(test, {})[who] = run


def worst(old: dict[str, float] | None, new: dict[str, float]) -> dict[str, float]:
    """Figure-wise worst of two figure sets (larger is worse; for the gain, farther from 1)."""
    if old is None:
        return dict(new)
    out = {}
    for k, v in new.items():
        o = old.get(k, v)
        if k == "gain":
            out[k] = v if abs(v - 1) > abs(o - 1) else o
        elif k == "lag":
            out[k] = v if abs(v) > abs(o) else o
        else:
            out[k] = max(v, o)
    return out


#: The brake the car made before a test, which the PV model's adaptation learns from (what the
#: ECU then stores and reads at the next start): (time [s], pressure [Pa]) points, linear
#: between them: 40 bar held, up to 70 bar and down to 15 bar at 40 bar/s, released. It
#: starts in the middle (the plausibility monitor learns its offset there first: from an
#: adaptation reset its check reads the nominal curve's shape, and on a circuit 15 % stiffer
#: a level change of more than ~4 mm of travel from where it learned trips it falsely).
LEARNING_BRAKE = (
    (0.2, 0.0),
    (0.2, 40 * BAR),
    (0.7, 40 * BAR),
    (1.45, 70 * BAR),
    (1.75, 70 * BAR),
    (3.1, 15 * BAR),
    (3.4, 15 * BAR),
    (3.4, 0.0),
    (3.8, 0.0),
)


def learning_brake(t: float) -> float:
    ts, ps = zip(*LEARNING_BRAKE)
    i = bisect.bisect_right(ts, t)
    if i == 0 or i == len(ts):
        return 0.0
    (t0, p0), (t1, p1) = LEARNING_BRAKE[i - 1], LEARNING_BRAKE[i]
    return p0 + (p1 - p0) * (t - t0) / (t1 - t0)


def learned(pp: PlantParams, cp: ControllerParams, mp: MonitorParams) -> MonitorParams:
    """``mp`` starting with the PV model that the adaptation learned on plant ``pp`` in one
    learning brake (``LEARNING_BRAKE``)."""
    r = pressure_loop(pp, cp, learning_brake, LEARNING_BRAKE[-1][0], PRESSURE_TEST_PERIOD, mp)
    scale, offset = r.model
    return paramspec.replace_flat(
        mp, {"adaptation.initial_scale": scale, "adaptation.initial_offset": offset}
    )


def run_all(corners: Sequence[Spread], log: Callable[[str], None] = print) -> Results:
    """Every test: this controller after a learning brake (``this``; ``spread``: the worst of
    the spread plants, each after its own) and in the first brake after an adaptation reset
    (``first``, ``spread_first``), and the baseline (adaptation off: the plain cascade)."""
    pp, cp = load_params()
    mp = load_monitor()
    cb = baseline(cp)
    mb = paramspec.replace_flat(mp, {"adaptation.enabled": False})
    res = Results()
    res.floors = noise_floors(pp)
    plants = [(s, spread_plant(pp, s)) for s in corners]
    # Pad mu and mass do not act on the booster at rest: the pressure tests run on the
    # stiffness and friction corners only.
    booster = [
        (s, ps) for s, ps in plants if (s.pad_mu, s.mass) == (corners[0].pad_mu, corners[0].mass)
    ]
    mp_this = learned(pp, cp, mp)
    mp_spread = [learned(ps, cp, mp) for _, ps in booster]
    res.learned = {"nominal": mp_this.adaptation.initial_scale}
    res.model = (mp_this.adaptation.initial_scale, mp_this.adaptation.initial_offset)
    res.learned.update(
        {
            f"k{s.stiffness - 1:+.0%} f{s.friction - 1:+.0%}": m.adaptation.initial_scale
            for (s, _), m in zip(booster, mp_spread)
        }
    )
    log(f"  learned PV scales: {res.learned}")
    own = {"this": (cp, mp_this), "first": (cp, mp), "baseline": (cb, mb)}
    spread = {"spread": mp_spread, "spread_first": [mp] * len(booster)}

    def pressure_test(
        name: str,
        figures: Callable[[PressureRun, PlantParams], dict[str, float]],
        prof: Callable[[float], float],
        duration: float,
    ) -> None:
        for who, (c, m) in own.items():
            r = pressure_loop(pp, c, prof, duration, PRESSURE_TEST_PERIOD, m)
            res.put(name, who, figures(r, pp), r)
        for who, mps in spread.items():
            w: dict[str, float] | None = None
            for (_, ps), m in zip(booster, mps):
                w = worst(
                    w, figures(pressure_loop(ps, cp, prof, duration, PRESSURE_TEST_PERIOD, m), ps)
                )
            res.put(name, who, w or {})
        log(f"  {name}: {res.figures[name]}")

    for st in STEPS:

        def step_figs(r: PressureRun, plant: PlantParams, st: StepTest = st) -> dict[str, float]:
            f = step_figures(r, st)
            if st.p_start == 0.0 and (lim := physical_rise_limit(plant, st.p_end)) is not None:
                f["rise_ratio"] = f["rise"] / lim  # against that plant's own limit
            return f

        pressure_test(st.name, step_figs, st.profile(), st.duration)
    for sn in SINES:

        def sine_figs(r: PressureRun, _: PlantParams, sn: SineTest = sn) -> dict[str, float]:
            return sine_figures(r, sn)

        pressure_test(sn.name, sine_figs, sn.profile(), sn.duration)
        for who, (c, m) in own.items():
            r100 = pressure_loop(pp, c, sn.profile(), sn.duration, TARGET_PERIOD, m)
            res.put(sn.name + " (100 Hz target)", who, sine_figures(r100, sn))
    for kind in ("sine", "trapezoid"):
        sc = fig10_scenario(kind)
        name = f"Fig. 10 {kind}"
        for who, c in (("this", cp), ("baseline", cb)):
            r10 = fig10_run(sc, pp, c)
            res.put(name, who, fig10_figures(r10, sc), r10)
        w = None
        for _, ps in plants:
            w = worst(w, fig10_figures(fig10_run(sc, ps, cp), sc))
        res.put(name, "spread", w or {})
        log(f"  {name}: {res.figures[name]}")
    for st in STEPS:
        if st.p_start == 0.0 and (both := physical_limit(pp, st.p_end)) is not None:
            res.figures[st.name]["limit"] = {"rise": both[0], "t_to_target": both[1]}
            if (t1090 := physical_times(pp, st.p_end)) is not None:
                res.figures[st.name]["limit"].update(t10=t1090[0], t90=t1090[1])
    return res


# --- the same tests on the running node graph (lockstep) -----------------------------------
#: Sim time of a lockstep run starts here (scripts/start_graph.sh: 2026-01-01T00:00:00Z) [s].
LOCKSTEP_EPOCH = 1767225600.0
#: The graph runs' own ROS domain (apart from other graphs on the machine).
GRAPH_DOMAIN = 61
TARGET_NODE = "bench_target"
STAMP = ["header.stamp.sec", "header.stamp.nanosec"]


def target_node(test_name: str) -> int:
    """The pressure-target source of a graph pressure test (a lockstep peer, 100 Hz, like the
    inverse model it stands in for): publishes the test's profile on /ebooster/pressure_target
    from its first tick on, then leaves the run."""
    import rclpy
    from ebooster_msgs.msg import PressureTarget
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from ebooster_common.lockstep import LockstepPeer
    from ebooster_common.node_tools import QOS_COMMAND

    test = next(x for x in (*STEPS, *SINES) if x.name == test_name)
    prof = test.profile()
    rclpy.init()
    node = Node(TARGET_NODE)
    pub = node.create_publisher(PressureTarget, "/ebooster/pressure_target", QOS_COMMAND)
    peer = LockstepPeer(node, every_tick=False)
    t0: list[float] = []

    def tick() -> None:
        now = node.get_clock().now()
        if now.nanoseconds == 0 or peer.pre_roll():
            return
        t = now.nanoseconds * 1e-9
        t0 or t0.append(t)
        m = PressureTarget()
        m.header.stamp = now.to_msg()
        m.pressure = prof(t - t0[0])
        m.mode = PressureTarget.MODE_ACTIVE if m.pressure > 0.0 else PressureTarget.MODE_RELEASE
        m.source = 1  # EXTERNAL
        pub.publish(m)

    peer.create_timer(TARGET_PERIOD, tick)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        peer.spin(
            ex,
            until=lambda: (
                bool(t0) and node.get_clock().now().nanoseconds * 1e-9 - t0[0] > test.duration
            ),
        )
        peer.leave()
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _read_bag(bag: Path, fields: dict[str, list[str]]) -> dict[str, dict[str, np.ndarray]]:
    """Topic -> columns with ``t``: the messages' stamps [s of sim time since the epoch]."""
    from ebooster_tools.bag import BagReader

    with BagReader(bag) as r:
        data = r.read({k: [*v, *STAMP] for k, v in fields.items()})
    out = {}
    for topic, (_, c) in data.items():
        st = c.pop(STAMP[0]).astype(np.int64) * 1_000_000_000 + c.pop(STAMP[1])
        out[topic] = {**c, "t": (st - round(LOCKSTEP_EPOCH * 1e9)) * 1e-9}
    return out


def source_start(
    stamps: np.ndarray, pressure: np.ndarray, prof: Callable[[float], float]
) -> float:
    """The target source's first tick [s of sim time]: the first recorded target's stamp,
    unless the recorder matched the source late (DDS discovery under load) and missed its first
    messages. The start is then ``k`` periods earlier, ``k`` the one whose profile fits the
    recorded targets (a step edge or a sine fixes it); among equal fits the earliest start
    (the source is a lockstep peer: it ticks from the sim's start on, ~0.01 s)."""
    best_k, best_err = 0, math.inf
    for k in range(round(stamps[0] / TARGET_PERIOD) + 1):  # starts at or after t = 0
        start = stamps[0] - k * TARGET_PERIOD
        err = float(np.max(np.abs(pressure - np.array([prof(t - start) for t in stamps]))))
        if err <= best_err + 1.0:  # [Pa]: equal fits -> the earliest start
            best_k, best_err = k, min(err, best_err)
    return float(stamps[0] - best_k * TARGET_PERIOD)


def graph_pressure_run(
    test: StepTest | SineTest, work: Path, model: tuple[float, float] = (1.0, 0.0)
) -> PressureRun:
    """One pressure test on the real processes in lockstep: plant, pressure_controller,
    recorder and the test's target source (``target_node``, 100 Hz); figures from the bag
    (true FL wheel pressure from /plant/truth, time from the first target's stamp). The
    controller starts with the PV ``model`` (scale, offset [m]) as its stored values."""
    run_dir, bag = work / "run", work / "bag"
    run_dir.mkdir(parents=True)
    scen = work / "scenario.yaml"
    scen.write_text(
        yaml.safe_dump(
            {
                "name": "bench_" + test.name.replace(" ", "_").replace(">", ""),
                "duration": round(test.duration + 0.1, 3),
                "road": {"mu": 1.0, "grade": 0.0},
                "ego": {"speed": 0.0},
                "acc": {"enabled": False, "set_speed": 0.0, "time_gap": 1.8},
            }
        )
    )
    env = graph_run.graph_env(run_dir, GRAPH_DOMAIN)
    node_sh = str(ROOT / "scripts/start_node.sh")
    topics = "['/plant/truth','/ebooster/pressure_target','/ebooster/motor_cmd']"

    def start(node: str, *args: str) -> None:
        cmd = [node_sh, node, "--ros-args", "-p", f"{node}:lockstep:=true", *args]
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)

    src = None
    try:
        start("recorder", "-p", f"recorder:output:={bag}", "-p", f"recorder:topics:={topics}")
        start(
            "pressure_controller",
            "-p",
            f"pressure_controller:monitor.adaptation.initial_scale:={model[0]!r}",
            "-p",
            f"pressure_controller:monitor.adaptation.initial_offset:={model[1]!r}",
        )
        src = subprocess.Popen(
            [
                sys.executable,
                __file__,
                "--target-node",
                test.name,
                "--ros-args",
                "-p",
                "use_sim_time:=true",
                "-p",
                "lockstep:=true",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
        )
        start(
            "plant",
            "-p",
            f"plant:scenario:={scen}",
            "-p",
            f"plant:lockstep_peers:=recorder,pressure_controller,{TARGET_NODE}",
            "-p",
            "plant:real_time:=false",
            "-p",
            f"plant:epoch:={LOCKSTEP_EPOCH}",
        )
        pid = int((run_dir / "plant.pid").read_text())
        if not graph_run.wait_for_exit(pid, 120.0 + 20.0 * test.duration):
            raise TimeoutError(f"{test.name}: the plant did not finish")
    finally:
        subprocess.run([str(ROOT / "scripts/stop_graph.sh")], env=env, stdout=subprocess.DEVNULL)
        if src is not None and src.poll() is None:
            src.terminate()
            src.wait(10)
    d = _read_bag(
        bag,
        {
            "/plant/truth": ["wheel_pressure"],
            "/ebooster/pressure_target": ["pressure"],
            "/ebooster/motor_cmd": ["current_ref"],
        },
    )
    tr, tg, mc = d["/plant/truth"], d["/ebooster/pressure_target"], d["/ebooster/motor_cmd"]
    t0 = source_start(tg["t"], tg["pressure"], test.profile())
    t = tr["t"] - t0
    keep = (t >= 0.0) & (t <= test.duration)  # the plant runs 0.1 s longer than the source
    held = np.searchsorted(tg["t"] - t0, t[keep], side="right") - 1
    cur = np.interp(t[keep], mc["t"] - t0, mc["current_ref"])
    return PressureRun(
        t[keep], tg["pressure"][np.maximum(held, 0)], tr["wheel_pressure"][keep, 0], cur
    )


def graph_fig10_run(sc: scenario_mod.Scenario, work: Path) -> Fig10Run:
    """A Fig. 10 scenario on the whole graph in lockstep (``scripts/start_graph.sh --lockstep``:
    command_player -> inverse_model -> pressure_controller -> plant, recorded)."""
    run_dir, bag = work / "run", work / "bag"
    run_dir.mkdir(parents=True)
    graph_run.run_graph(
        sc.name, bag, run_dir, 120.0 + 20.0 * sc.duration, "--lockstep", domain=GRAPH_DOMAIN
    )
    d = _read_bag(
        bag,
        {
            "/plant/truth": ["wheel_pressure", "vehicle_speed", "vehicle_acceleration"],
            "/ebooster/pressure_target": ["pressure"],
        },
    )
    tr, tg = d["/plant/truth"], d["/ebooster/pressure_target"]
    t = tr["t"]
    held = np.maximum(np.searchsorted(tg["t"], t, side="right") - 1, 0)
    dcmd, v_ref = speed_reference(sc, t)
    return Fig10Run(
        t,
        tr["vehicle_speed"],
        v_ref,
        tr["vehicle_acceleration"],
        dcmd,
        np.where(t >= tg["t"][0], tg["pressure"][held], 0.0),
        tr["wheel_pressure"][:, 0],
    )


def run_graph(res: Results, log: Callable[[str], None] = print) -> None:
    """This controller's tests on the node graph in lockstep, into ``res`` as ``graph``; the
    pressure tests with the graph's 100 Hz target stream, the controller starting with the PV
    model learned on the nominal plant (``res.model``, the *this controller* column's)."""
    with tempfile.TemporaryDirectory(prefix="bench_graph_") as tmp:
        for i, test in enumerate((*STEPS, *SINES)):
            r = graph_pressure_run(test, Path(tmp) / str(i), res.model)
            if isinstance(test, StepTest):
                name, figs = test.name, step_figures(r, test)
                lim = res.figures[name].get("limit", {}).get("rise")
                if lim:
                    figs["rise_ratio"] = figs["rise"] / lim
            else:
                name, figs = test.name + " (100 Hz target)", sine_figures(r, test)
            res.put(name, "graph", figs, r)
            log(f"  graph {name}: {figs}")
        for kind in ("sine", "trapezoid"):
            sc = fig10_scenario(kind)
            r10 = graph_fig10_run(sc, Path(tmp) / kind)
            res.put(f"Fig. 10 {kind}", "graph", fig10_figures(r10, sc), r10)
            log(f"  graph Fig. 10 {kind}: {res.figures[f'Fig. 10 {kind}']['graph']}")


# --- the report ----------------------------------------------------------------------------
def _fmt(v: float | None, unit: str) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return "not reached"
    return f"{v:.3g} {unit}".strip()


Row = tuple[
    str,
    str,
    str,
    float | None,
    float | None,
    float | None,
    float | None,
    float | None,
    float | None,
    str,
    bool | None,
    bool | None,
]
#: Columns of a row's figures (``Results.figures`` keys), in table order.
COLUMNS = ("this", "first", "baseline", "spread", "spread_first", "graph")
#: Figures [bar] judged against the pressure sensor's floor, [s] against one sample.
PRESSURE_FIGURES = ("overshoot", "steady", "rms", "p_rms", "plateau_rms", "plateau_max")
TIME_FIGURES = ("rise", "t10", "t90", "settle")


def noise_floors(pp: PlantParams) -> dict[str, float]:
    """What the controller cannot resolve, from the plant's sensors: ``pressure`` [bar] 3 sigma
    of one pressure reading (noise and the 12-bit step's quantisation, step / sqrt(12)), and
    ``time`` [s] one controller sample. "Within 2 x nominal" is judged against at least these
    (a nominal figure at the sensor's noise doubles with the noise's next draw)."""
    s = pp.sensors
    sigma = math.hypot(s.pressure_noise, s.pressure_resolution / math.sqrt(12.0))
    return {"pressure": 3.0 * sigma / BAR, "time": pp.sim.state_period}


def table_rows(
    res: Results,
) -> list[Row]:
    """(figure, paper, goal, this, first brake, baseline, spread worst, spread worst first
    brake, graph, unit, goal met, spread within 2 x max(nominal, floor))."""
    F = res.figures
    rows: list[Row] = []
    fl = res.floors

    def g(test: str, who: str, key: str) -> float | None:
        return F.get(test, {}).get(who, {}).get(key)

    def add(
        test: str,
        key: str,
        label: str,
        paper: str,
        goal: str,
        unit: str,
        ok: Callable[[float, float | None], bool] | None = None,
        floor: float | None = None,
    ) -> None:
        this, first, base, spr, spr1, graph = (g(test, who, key) for who in COLUMNS)
        if floor is None:
            floor = fl.get("pressure" if key in PRESSURE_FIGURES else "time", 0.0)
            floor = floor if key in PRESSURE_FIGURES or key in TIME_FIGURES else 0.0
        met = spread_ok = None
        if ok is not None and this is not None:
            met = ok(this, spr)
            spread_ok = within2(this, spr, floor, key == "lag")
        rows.append(
            (
                f"{test}: {label}",
                paper,
                goal,
                this,
                first,
                base,
                spr,
                spr1,
                graph,
                unit,
                met,
                spread_ok,
            )
        )

    def within2(nom: float, spr: float | None, floor: float, absval: bool = False) -> bool:
        if spr is None:
            return True
        v, n = (abs(spr), abs(nom)) if absval else (spr, nom)
        return v <= 2 * max(n, floor, 1e-9)

    lim = g("step 0->80 bar", "limit", "rise")
    for st in STEPS:
        if st.name == "step 0->80 bar":

            def rise_ok(v: float, s: float | None) -> bool:
                return lim is not None and v <= 1.25 * lim

            goal = "<= 1.25 x limit" + (f" = {1.25 * lim:.3g} s" if lim else " (limit n/a)")
            add(st.name, "rise", "10-90 % rise", "-", goal, "s", rise_ok)
            add(
                st.name,
                "rise_ratio",
                "rise / the plant's physical limit",
                "-",
                "<= 1.25",
                "",
                lambda v, s: v <= 1.25,
            )
            add(
                st.name,
                "overshoot",
                "overshoot",
                "-",
                "<= 1 bar",
                "bar",
                lambda v, s: v <= 1.0,
            )
        else:
            add(st.name, "rise", "10-90 % rise", "-", "-", "s")
            if st.p_start == 0.0:
                add(st.name, "rise_ratio", "rise / the plant's physical limit", "-", "-", "")
            add(st.name, "overshoot", "overshoot", "-", "-", "bar")
        t10_lim = g(st.name, "limit", "t10")
        info10 = f"(plant's limit: {t10_lim:.3g} s)" if t10_lim is not None else "-"
        add(st.name, "t10", "step to 10 % (dead time)", "-", info10, "s")
        tt, t90_lim = g(st.name, "limit", "t_to_target"), g(st.name, "limit", "t90")
        info = "-"
        if tt is not None and t90_lim is not None:
            info = f"(plant's limit: {t90_lim:.3g} s; to target {tt:.3g} s)"
        add(st.name, "t90", "step to 90 %", "-", info, "s")
        add(st.name, "settle", "settling (+-1 bar)", "-", "-", "s")
        add(st.name, "steady", "steady error", "-", "-", "bar")
    for sn in SINES:
        goal_rms = "<= 0.5 bar" if sn.freq == 1.0 else "-"
        goal_lag = "<= 10 deg" if sn.freq == 1.0 else "-"
        if sn.freq == 1.0:
            add(
                sn.name,
                "rms",
                "RMS error",
                "-",
                goal_rms,
                "bar",
                lambda v, s: v <= 0.5,
            )
            add(
                sn.name,
                "lag",
                "phase lag",
                "-",
                goal_lag,
                "deg",
                lambda v, s: abs(v) <= 10.0,
                floor=360.0 * sn.freq * fl.get("time", 0.0),  # one sample's phase
            )
        else:
            add(sn.name, "rms", "RMS error", "-", goal_rms, "bar")
            add(sn.name, "lag", "phase lag", "-", goal_lag, "deg")
        add(sn.name, "gain", "amplitude ratio", "-", "-", "")
        slow = sn.name + " (100 Hz target)"
        add(slow, "rms", "RMS error", "-", "-", "bar")
        add(slow, "lag", "phase lag", "-", "-", "deg")
    for kind in ("sine", "trapezoid"):
        name = f"Fig. 10 {kind}"
        add(
            name,
            "speed_err",
            "speed following error (max)",
            "within 1.5 m/s",
            "<= 0.3 m/s",
            "m/s",
            lambda v, s: v <= 0.3,
        )
        add(name, "p_rms", "pressure error RMS while braking", "-", "-", "bar")
        if kind == "trapezoid":
            add(
                name,
                "plateau_rms",
                "plateau pressure error RMS",
                "within 0.5 bar",
                "<= 0.1 bar",
                "bar",
                lambda v, s: v <= 0.1,
            )
            add(name, "plateau_max", "plateau pressure error max", "within 0.5 bar", "-", "bar")
    return rows


def markdown(res: Results, corners: Sequence[Spread], command: str) -> str:
    lines = [
        "# Pressure controller benchmark (offline and on the node graph, true pressure and speed)",
        "",
        f"Made by `{command}`. Controller core + plant core in one process with the graph's "
        "timing (one 1 ms sample of transport delay); the pressure tests feed the target at "
        "the controller's 1 kHz (rows marked *100 Hz target*: the graph's 100 Hz stream, held), "
        "the Fig. 10 tests send the scenario's commands at 50 Hz through the inverse model "
        "(100 Hz). Figures on the plant's true FL wheel pressure and true vehicle speed. "
        "*Baseline*: the same controller "
        "with every `features` flag off (plain cascaded PI, no feed-forward, compensation or "
        "scheduling) and its own pressure-PID gains (kp 0.6, Ti 30 ms; with this controller's "
        "it overshoots 0->80 bar by ~39 bar). *Spread worst*: this controller, not retuned, "
        "on the worst of "
        f"{len(corners)} spread plants ({', '.join(s.label for s in corners)}); the pressure "
        "tests use only the corners that act on the booster (stiffness, friction). The rise "
        "of a spread plant is judged by its ratio to THAT plant's own physical limit "
        "(`ebooster_plant.limits.pressure_step_limit` on the spread plant: a softer PV curve "
        "needs more travel and is physically slower); the absolute rise is tabled too. "
        "*Graph, lockstep*: this controller on the real node processes (`--graph`; empty "
        "without it) in lockstep, deterministic, figures from the recorded bag: for the "
        "pressure tests plant + pressure_controller + recorder + a 100 Hz pressure-target "
        "source standing in for the inverse model (so the sines sit on the *100 Hz target* "
        "rows), for Fig. 10 the whole `scripts/start_graph.sh SCENARIO BAG --lockstep` graph "
        "(command_player -> inverse_model -> pressure_controller -> plant). Real-time timing "
        "on the 2 shared cores is issue #8's latency benchmark, not this table.",
        "",
        "PV model adaptation (`ebooster_control/pv_adaptation.py`, run by "
        "`monitor.supervised_step` as in the node): the pressure tests run the controller with "
        "the plausibility monitor and the adaptation in front. *This controller* and *spread "
        "worst* start with the PV model the adaptation learned on THAT plant in one earlier "
        "brake (`LEARNING_BRAKE`: 40 bar held, up to 70 bar and down to 15 bar at 40 bar/s, "
        "released; what the ECU stores and reads at the next start; the graph column's "
        "controller starts with the nominal plant's): "
        + ", ".join(f"{k} scale {v:.4f}" for k, v in res.learned.items())
        + ". *First brake*: the first brake after an adaptation reset (the nominal curve, "
        "learned during the test). The baseline runs without the adaptation. The Fig. 10 rows "
        "run `ebooster_tools.offline.run`, which learns the PV model during the run from the "
        "nominal curve as the node does (compiled with the cascade; no monitor: sensors "
        "trusted), and the inverse model's brake-effectiveness estimate from theta = 1. "
        "Floors of the spread check (`noise_floors`, from config/plant.yaml's sensors): "
        "a pressure figure is judged "
        f"against at least {res.floors.get('pressure', 0.0):.3f} bar (3 sigma of one reading: "
        "noise and 12-bit quantisation), a time against one sample, a phase against one "
        "sample's phase (0.36 deg at 1 Hz): spread <= 2 x max(nominal, floor).",
        "",
        "| figure | paper | goal | this controller | first brake | baseline | spread worst | "
        "spread worst, first brake | graph, lockstep | goal met | spread <= 2 x nominal |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for fig, paper, goal, *vals, unit, met, sp_ok in table_rows(res):
        mark = "-" if met is None else ("yes" if met else "**no**")
        mark += " | " + ("-" if sp_ok is None else ("yes" if sp_ok else "**no**"))
        cells = " | ".join(_fmt(v, unit) for v in vals)
        lines.append(f"| {fig} | {paper} | {goal} | {cells} | {mark} |")
    lines += [
        "",
        "Definitions: rise = 10-90 % of the step; overshoot past the target; settling = last "
        "time outside +-1 bar after the step; steady error = mean |error| over the last 0.2 s; "
        "sine RMS and phase over 3 cycles after 1 skipped cycle, phase and amplitude from a "
        "least-squares fit of the fundamental; speed following error = max |v - v_ref| until "
        "0.5 s after the last command, v_ref the initial speed minus the integral of the "
        "commanded deceleration or of the nominal coast-down (rolling resistance + drag, "
        "config/inverse_model.yaml) where that is larger (no drive torque here); plateau "
        "error = RMS of true wheel pressure minus the published target over the trapezoid's "
        "plateau after 0.5 s of transient. Spread goal: the spread worst within 2 x the "
        "nominal figure (or 2 x its floor, above).",
        "",
        "Plots: `docs/img/control_steps.png`, `docs/img/control_sines.png`, "
        "`docs/img/control_fig10_sine.png`, `docs/img/control_fig10_trapezoid.png`.",
        "",
    ]
    return "\n".join(lines)


def plots(res: Results, out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    groups: tuple[tuple[str, Sequence[StepTest | SineTest], str], ...] = (
        ("steps", STEPS, "control_steps.png"),
        ("sines", SINES, "control_sines.png"),
    )
    for group, tests, fname in groups:
        fig, axes = plt.subplots(len(tests), 1, figsize=(8, 2.4 * len(tests)), squeeze=False)
        for ax, test in zip(axes[:, 0], tests):
            runs = res.runs[test.name]
            ax.plot(runs["this"].t, runs["this"].target / BAR, "k--", lw=1, label="target")
            ax.plot(runs["this"].t, runs["this"].wheel / BAR, "C0", lw=1.2, label="this")
            ax.plot(
                runs["baseline"].t, runs["baseline"].wheel / BAR, "C3", lw=0.9, label="baseline"
            )
            graph = res.runs.get(test.name + ("" if test in STEPS else " (100 Hz target)"), {})
            if "graph" in graph:
                g = graph["graph"]
                ax.plot(g.t, g.wheel / BAR, "C2", lw=0.8, ls=":", label="graph, lockstep")
            ax.set_ylabel("pressure [bar]")
            ax.set_title(test.name, fontsize=9)
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8, loc="best")
        axes[-1, 0].set_xlabel("time [s]")
        fig.suptitle(f"Pressure {group}: target vs true FL wheel pressure", fontsize=10)
        fig.tight_layout()
        p = out_dir / fname
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    for kind in ("sine", "trapezoid"):
        runs = res.runs[f"Fig. 10 {kind}"]
        fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
        r, b = runs["this"], runs["baseline"]
        axes[0].plot(r.t, r.speed_ref, "k--", lw=1, label="target speed")
        axes[0].plot(r.t, r.speed, "C0", label="this")
        axes[0].plot(b.t, b.speed, "C3", lw=0.9, label="baseline")
        axes[0].set_ylabel("(a) speed [m/s]")
        axes[1].plot(r.t, -r.decel_cmd, "k--", lw=1, label="commanded")
        axes[1].plot(r.t, r.accel, "C0", lw=0.8, label="this")
        axes[1].plot(b.t, b.accel, "C3", lw=0.6, label="baseline")
        axes[1].set_ylabel("(b) acceleration [m/s^2]")
        axes[2].plot(r.t, r.target / BAR, "k--", lw=1, label="target")
        axes[2].plot(r.t, r.wheel / BAR, "C0", label="this")
        axes[2].plot(b.t, b.wheel / BAR, "C3", lw=0.9, label="baseline")
        if "graph" in runs:
            axes[0].plot(runs["graph"].t, runs["graph"].speed, "C2", lw=0.8, ls=":", label="graph")
            axes[2].plot(
                runs["graph"].t, runs["graph"].wheel / BAR, "C2", lw=0.8, ls=":", label="graph"
            )
        axes[2].set_ylabel("(c) pressure [bar]")
        axes[2].set_xlabel("time [s]")
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="best")
        fig.suptitle(f"Fig. 10 {kind}: speed, acceleration and pressure following", fontsize=10)
        fig.tight_layout()
        p = out_dir / f"control_fig10_{kind}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="two spread corners instead of eight")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "control_benchmark.md")
    ap.add_argument("--img", type=Path, default=ROOT / "docs" / "img")
    ap.add_argument("--no-write", action="store_true", help="print only")
    ap.add_argument(
        "--graph", action="store_true", help="also run this controller's tests on the node graph"
    )
    ap.add_argument("--target-node", metavar="TEST", help=argparse.SUPPRESS)  # graph's source
    ns, _ = ap.parse_known_args(argv)  # --ros-args ... of --target-node are rclpy's
    if ns.target_node:
        return target_node(ns.target_node)
    corners = spread_corners(ns.quick)
    res = run_all(corners)
    if ns.graph:
        run_graph(res)
    cmd = "python benchmarks/bench_control.py" + (" --quick" if ns.quick else "")
    cmd += " --graph" if ns.graph else ""
    md = markdown(res, corners, cmd)
    print(md)
    if not ns.no_write:
        ns.out.parent.mkdir(parents=True, exist_ok=True)
        ns.out.write_text(md)
        for p in plots(res, ns.img):
            print(f"wrote {p.relative_to(ROOT) if p.is_relative_to(ROOT) else p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
