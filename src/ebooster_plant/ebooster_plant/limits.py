"""The plant's physical limit for a pressure step, and the test-bench pressure rig it uses.

``pressure_step_limit(params, p_target, p_start)`` answers: how fast can this actuator, with its
drive's current limit and 12 V voltage circle, possibly take the brakes from ``p_start`` to
``p_target``? It runs the plant core itself (the same model every controller figure is measured
against), first settled at ``p_start`` by the test-bench rig below, then with the largest effort
the drive allows: I* = +current_limit from the first step on, so that the drive's current loop,
its voltage clipping and the back-EMF decide what the motor really does. The run ends when the
front-left wheel pressure reaches ``p_target``. Reported (pressures in Pa, times from the start of
the step):

* ``t_10_90``: 10 % -> 90 % rise of the step p_start -> p_target, front-left wheel pressure
  (the caliper with the most volume behind the longest orifice path: the slowest wheel);
* ``t_to_target``: until that wheel reaches p_target;
* ``mc_t_10_90``, ``mc_t_to_target``: the same on the master-cylinder pressure (what the
  booster's own sensor sees; it leads the wheels by the inlet valves' orifice lag);
* ``peak_current`` [A] (|i_q|), ``peak_speed`` [rad/s] (motor), ``voltage_limited``: whether the
  voltage vector was clipped to the inverter's circle at any step of the rise (the back-EMF, not
  the current limit, then bounds the speed).

No controller beats it: any other I* trajectory is within the same limits, and full current from
the first step is the fastest way to accelerate the rod (overshoot is not counted: the run stops
at the target). Crossing times are interpolated linearly within the 10 kHz plant step.

``PressureRig`` is what a hydraulic test bench would do to hold a pressure: it reads the TRUE
master-cylinder pressure and motor speed of the plant (it is part of the plant's test tooling,
never a product controller, which must not read the truth) and commands
    I* = I_ff(p_ref) + k_p (p_ref - p_mc) - k_d omega_m,
with the static feed-forward I_ff = (p_ref A + F_spring(y(p_ref))) / (N K_t) from the plant's
own PV curves. The rod then sticks within its friction band, a fraction of a bar off p_ref.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ebooster_common import scenario as scenario_mod
from ebooster_plant.params import PlantParams
from ebooster_plant.plant import Plant

#: Longest a rise may take before the limit is declared unreachable [s].
_RISE_TIMEOUT = 2.0
#: Settling at p_start: at most this long [s], done once the rod has been still this long [s].
_SETTLE_TIMEOUT = 1.0
_SETTLE_STILL = 0.03


@dataclass(frozen=True)
class StepLimit:
    """The fastest possible pressure step of the plant (see the module docstring)."""

    t_10_90: float  # [s] 10-90 % rise, front-left wheel pressure
    t_to_target: float  # [s] until the front-left wheel pressure reaches p_target
    peak_current: float  # [A] largest |i_q| during the rise
    peak_speed: float  # [rad/s] largest motor speed during the rise
    voltage_limited: bool  # the voltage circle clipped the drive during the rise
    mc_t_10_90: float  # [s] 10-90 % rise of the master-cylinder pressure
    mc_t_to_target: float  # [s] until the master-cylinder pressure reaches p_target
    p_settled: float  # [Pa] front-left wheel pressure the step really started from


class PressureRig:
    """Test-bench pressure hold on the plant's true states (see the module docstring)."""

    def __init__(self, plant: Plant, kp: float = 5e-5, kd: float = 0.2) -> None:
        """``kp`` [A/Pa], ``kd`` [A/(rad/s)]: stiff enough to stick within ~1 bar at 80 bar,
        damped for the rod on the hydraulic stiffness (the rod alone is damped ~1 %)."""
        self.plant = plant
        self.kp = kp
        self.kd = kd
        b = plant.booster
        self._force_per_amp = b.n * plant.drive.kt  # [N/A] at the rod

    def feedforward(self, p_ref: float) -> float:
        """Static current for ``p_ref`` [Pa] without friction [A]."""
        plant = self.plant
        hyd, b = plant.hyd, plant.booster
        if p_ref <= 0.0:
            return 0.0
        y = hyd.static_pressure_travel(p_ref)
        return (p_ref * hyd.area + b.spring_force(y)) / self._force_per_amp

    def current(self, p_ref: float) -> float:
        """I* [A] for the reference ``p_ref`` [Pa] at the plant's present state."""
        plant = self.plant
        i = self.feedforward(p_ref) + self.kp * (p_ref - plant.hyd.p_mc)
        i -= self.kd * plant.booster.motor_speed
        if p_ref <= 0.0:
            i = min(i, 0.0)
        lim = plant.params.motor.current_limit
        return max(-lim, min(lim, i))

    def step(self, p_ref: float) -> None:
        """One plant step (``sim.step``) under the rig's current command."""
        self.plant.command_current(self.current(p_ref))
        self.plant.step()


def _still_plant(params: PlantParams) -> Plant:
    """The plant core on a car at standstill, no driver, no other traffic."""
    sc = scenario_mod.parse(
        {
            "duration": 10.0,
            "road": {"mu": 1.0, "grade": 0.0},
            "ego": {"speed": 0.0},
            "acc": {"enabled": False, "set_speed": 0.0, "time_gap": 1.8},
        },
        "pressure_step_limit",
    )
    return Plant(params, sc)


def static_pressure_reach(params: PlantParams) -> float:
    """Highest MC pressure the current limit can hold against spring and sliding friction [Pa].

    Force balance of a rod moving forward at full current: N K_t I_max = p A (1 + load_friction)
    + F_spring(y) + F_coulomb (the spring is taken at full travel, so the figure is safe).
    """
    m, t = params.motor, params.transmission
    area = params.hydraulics.piston_area
    push = t.ratio * m.torque_constant * m.current_limit
    spring = t.return_spring_preload + t.return_spring_rate * t.max_travel
    return (push - spring - t.coulomb_friction) / (area * (1.0 + t.load_friction))


def _crossing(ts: list[float], ps: list[float], level: float) -> float:
    """First time the sampled trace reaches ``level``, interpolated linearly [s]."""
    for k in range(1, len(ps)):
        if ps[k] >= level:
            p0, p1 = ps[k - 1], ps[k]
            frac = 0.0 if p1 == p0 else (level - p0) / (p1 - p0)
            return ts[k - 1] + min(max(frac, 0.0), 1.0) * (ts[k] - ts[k - 1])
    return math.nan


def _settled_plant(params: PlantParams, p_start: float) -> Plant:
    """The still plant, held at ``p_start`` [Pa] by the rig until its rod stands still."""
    plant = _still_plant(params)
    if p_start > 0.0:
        rig = PressureRig(plant)
        still = 0.0
        for _ in range(round(_SETTLE_TIMEOUT / plant.dt)):
            rig.step(p_start)
            still = still + plant.dt if plant.booster.v == 0.0 else 0.0
            if still >= _SETTLE_STILL and plant.t > 0.1:
                break
        else:
            raise RuntimeError(f"the plant did not settle at {p_start / 1e5:.1f} bar")
    return plant


def pressure_release_limit(params: PlantParams, p_target: float, p_start: float) -> float:
    """The plant's release p_start -> p_target at full reverse current (Pa, p_target <
    p_start): the time [s] until the front-left wheel pressure falls to ``p_target`` with
    I* = -current_limit from the first step on. Unlike the rise this is not a strict bound:
    the wheels drain through the inlet valves and the USVs into the MC, and a rod that
    retracts faster than they drain leaves the MC at its cavitation floor, so that the
    orifices, not the drive, set the pace (measured: 80 -> 26 bar 44 ms at 90 A, 40 ms at
    30 A). ValueError for non-finite pressures, p_target < 0 or p_target >= p_start;
    RuntimeError when the wheel does not get there."""
    if not (math.isfinite(p_target) and math.isfinite(p_start)):
        raise ValueError(f"pressures must be finite (p_target={p_target}, p_start={p_start})")
    if not 0.0 <= p_target < p_start:
        raise ValueError(f"need 0 <= p_target = {p_target} Pa < p_start = {p_start} Pa")
    plant = _settled_plant(params, p_start)
    t0 = plant.t
    i_max = params.motor.current_limit
    p_prev, t_prev = plant.hyd.p_w[0], 0.0
    for _ in range(round(_RISE_TIMEOUT / plant.dt)):
        plant.command_current(-i_max)
        plant.step()
        p_w, t = plant.hyd.p_w[0], plant.t - t0
        if p_w <= p_target:
            frac = 1.0 if p_prev == p_w else (p_prev - p_target) / (p_prev - p_w)
            return t_prev + frac * (t - t_prev)
        p_prev, t_prev = p_w, t
    raise RuntimeError(f"the plant did not release to {p_target / 1e5:.1f} bar")


def pressure_step_limit(params: PlantParams, p_target: float, p_start: float = 0.0) -> StepLimit:
    """The plant's fastest p_start -> p_target step at the drive's limits (pressures in Pa).

    Raises ValueError for non-finite pressures, p_target <= p_start, p_start < 0, or a target
    the current limit cannot hold (``static_pressure_reach``); RuntimeError if the plant does
    not settle at p_start or reach p_target in time (a plant that cannot, say so loudly).
    """
    if not (math.isfinite(p_target) and math.isfinite(p_start)):
        raise ValueError(f"pressures must be finite (p_target={p_target}, p_start={p_start})")
    if p_start < 0.0:
        raise ValueError(f"p_start = {p_start} Pa must be >= 0 (gauge)")
    if p_target <= p_start:
        raise ValueError(f"p_target = {p_target} Pa must be above p_start = {p_start} Pa")
    reach = 0.97 * static_pressure_reach(params)
    if p_target > reach:
        raise ValueError(
            f"p_target = {p_target / 1e5:.1f} bar is beyond what the {params.motor.current_limit}"
            f" A current limit can hold ({reach / 1e5:.1f} bar with margin)"
        )
    plant = _settled_plant(params, p_start)
    dt = plant.dt
    p0_w, p0_m = plant.hyd.p_w[0], plant.hyd.p_mc
    t0 = plant.t
    i_max = params.motor.current_limit
    ts, pw, pm = [0.0], [p0_w], [p0_m]
    peak_i = peak_w = 0.0
    v_lim = False
    for _ in range(round(_RISE_TIMEOUT / dt)):
        plant.command_current(i_max)
        plant.step()
        drv = plant.drive
        peak_i = max(peak_i, abs(drv.i_q))
        peak_w = max(peak_w, plant.booster.motor_speed)
        v_lim = v_lim or drv.voltage_limited
        ts.append(plant.t - t0)
        pw.append(plant.hyd.p_w[0])
        pm.append(plant.hyd.p_mc)
        if pw[-1] >= p_target:
            break
    else:
        raise RuntimeError(
            f"the plant did not reach {p_target / 1e5:.1f} bar within {_RISE_TIMEOUT} s"
        )
    dp_w, dp_m = p_target - p0_w, p_target - p0_m

    def rise(ps: list[float], p0: float, dp: float) -> tuple[float, float]:
        t10 = _crossing(ts, ps, p0 + 0.1 * dp)
        t90 = _crossing(ts, ps, p0 + 0.9 * dp)
        return t90 - t10, _crossing(ts, ps, p_target)

    w_rise, w_target = rise(pw, p0_w, dp_w)
    m_rise, m_target = rise(pm, p0_m, dp_m)
    return StepLimit(
        t_10_90=w_rise,
        t_to_target=w_target,
        peak_current=peak_i,
        peak_speed=peak_w,
        voltage_limited=v_lim,
        mc_t_10_90=m_rise,
        mc_t_to_target=m_target,
        p_settled=p0_w,
    )
