"""Plausibility monitor of the booster's sensors and drive (no ROS): detection and degradation.

Stepped with every /ebooster/state sample, before the cascade. Three sensors measure one
motion (rotor angle theta, rod travel y, master-cylinder pressure p) and the drive reports
the current it delivers (i_q) for the one it was asked for (I*); the checks compare them:

    angle      |theta / N - y| > angle_travel_mismatch            for angle_debounce
               -> rotor angle sensor (the drive cannot commutate without it)      BOOSTER_OFF
    current    i_q,f < current_ratio * min |I*| over the answers to the samples of the last
               current_window (all of one sign, > current_min), |w| < static_speed (no
               back-EMF limit), drive OK                          for current_debounce
               -> torque deficit (phase loss, drive stage)                         BOOSTER_OFF
    dropout    p < dropout_pressure while PV_learned(y) > dropout_travel_pressure
                                                                  for dropout_debounce
               -> pressure sensor dropout (open circuit, reads 0)                  PRESSURE_OFF
    stuck      the quantised reading is bit-identical for stuck_samples while the rod moved
               by more than the nominal PV says is stuck_pressure_change of pressure
               -> pressure sensor stuck                                            PRESSURE_OFF
    pv         r = y - PV_ref^-1(p) leaves r_0 +- (pv_band + the curve's uncertainty), or
               the r of the level the rod rests at likewise (quasi-static, p > pv_min_pressure)
                                                                  for pv_debounce
               -> pressure reading inconsistent with the travel, named by the rod's
                  travel since the curve was learned (``_pv_trip``): a circuit gone stiffer,
                  an inlet valve stuck closed (the reading is right)                  OK
                  or a pressure sensor drift                                PRESSURE_OFF
The three pressure checks pause while the HCU's backup or ABS works the valves (and for
``ABS_SETTLE`` after), because the MC then no longer sees the whole circuit.

``r_0`` is the learned offset between the checks' PV curve and this car's (the nominal curve
is an end-of-line fit; the real one moves with temperature, wear and air): learned quickly
(``pv_learn_fast``) over the first ``pv_learn_time`` of healthy quasi-static braking, then
slowly (``pv_learn_slow``) so that a drift is not learned away. The pv check runs only once
learned; a learned offset beyond ``pv_offset_max`` is itself a fault.

The cascade's PV model is learned online (pv_adaptation.py, ``adaptation``; stepped in
``supervised_step`` with the hold rules: not under ABS, HCU backup or a take-over, nor for
``settle_time`` after them, nor once the pressure sensor or the booster is not trusted). The
checks read that adapted curve as it was when the rod was last behind the ports (between
brakes; ``ref_scale``, ``ref_offset``, r_0 zeroed then: the adapted curve holds what r_0
learned): a fault within a brake cannot be learned into their reference. The pv band is
``pv_band`` plus ``pv_model_sigmas`` sigma of that curve where the residual is judged, from
the adaptation's covariance as the curve was taken (``_model_sigma``): before the first
learned brake the checks read the nominal curve's shape with the start-up sigma, and a level
change on a circuit 15 % stiffer than it moves the residual by ~19 % of the travel between
the levels (with the fixed band this tripped the pv check on every large level change). The
check runs also against the level the rod rests at (the residual taken ``pv_level_settle``
after the rod came to rest on a constant target), where only the curve's uncertainty from
that level on counts: a drift growing while the level holds is found at ``pv_band``.

Degraded modes (latched until the node restarts, as an ECU latches until the next ignition):
  PRESSURE_OFF: the pressure reading is replaced by the learned PV curve's pressure at the
    measured travel, p_est = PV_a(y - s): the cascade then does position control on the PV
    curve; the drive stays on. PV_a is the online adaptation's curve as it was at the
    detection (it learns only from a trusted sensor, up to the last sample before: the whole
    brake so far, where the checks' reference holds only what was learned before it); for
    a drift, which leaks into the adaptation below its gate while it grows, as it was when
    the rod last came to rest at a level (the level check's reference).
  A stuck inlet valve (Fault.INLET_VALVE_STUCK) leaves the level OK: the reading is right,
    pressure control on it goes on; the PV curve checks stop (the curve is the four-wheel
    one), the level check goes on, and a pressure-sensor fault after it takes BOOSTER_OFF.
  BOOSTER_OFF: the drive is released (the controller sends MODE_FAULT, zero current, which
    does not feed the drive's watchdog) and the HCU's pump backup brakes from
    /ebooster/pressure_target.
The HCU's return pump is not observable here (it runs only in ABS and backup); its own motor
current monitoring in the ESC has to detect a pump failure.

Take-over after an HCU backup phase: the backup's pump fills the wheels with fluid drawn from
the reservoir, so when the drive is back the circuit holds more fluid than the PV curve at the
rod's travel: the same pressure needs less travel, by the surplus volume over the piston area.
While the drive is off and braking is asked for, the monitor arms a take-over (and the
cascade's reference starts at the target, ``PressureController.take_over``); once the drive is
back, it learns the surplus as the travel offset ``s`` = min(s, y - PV^-1(p) - trim) (the
cascade's adapted curve) over the samples with p above the nominal curve's first point (the HCU
keeps the USVs closed until the booster's MC pressure has come up to the wheels', hcu.py, so
the MC reaches the circuit pressure at the travel the surplus leaves), until p is within
``takeover_tolerance`` of the target. The cascade adds ``s`` to its feed-forward travel; every
check above reads the travel as y - s. ``s`` goes back towards zero only where fluid can leave,
the rod behind the ports (y < the nominal curve's zero-pressure travel): it follows the
residual up as the ports vent the surplus, and is zero once the pressure is released there.
Learned only while the pressure sensor is trusted.

With a surplus the rod brakes close to the compensation ports (11-21 bar at 1.5-1.7 mm after
a backup phase), and a release can take it to where they open: the MC vents part of the
surplus, and the pressure falls with the rod still. Where the ports may be open (the rod less
than ``port_margin`` past the nominal curve's zero-pressure travel; the ports' position is not
known better than that) no PV check runs, since any reading from the PV curve's down to zero
is consistent with the travel there. Once the rod is past them again and has rested
``pv_level_settle``, the residual that reads low for the travel is taken as vented, up to the
surplus there was (``vented``: the checks and the PV estimate read the travel as
y - min(0, s + vented); the cascade's offset stays ``s``, its pressure trim takes the rest). A
sensor drifting low by no more than the surplus during such a release is taken as venting.
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ebooster_common import tables
from ebooster_common.paramspec import ConfigError, param
from ebooster_control import cascade_kernel as ck
from ebooster_control.cascade import (
    DRIVE_FAULT,
    DRIVE_OK,
    TARGET_RELEASE,
    ControllerInput,
    ControllerOutput,
    NominalModel,
    PressureController,
)
from ebooster_control.pv_adaptation import PvAdaptation, PvAdaptationParams

OK, PRESSURE_OFF, BOOSTER_OFF = 0, 1, 2
NOMINAL_PERIOD = 1e-3  # [s] /ebooster/state period
ABS_SETTLE = 0.2  # [s] after ABS or backup the pressure checks wait this long (valves, LPA)
LEVEL_NAMES = ("ok", "pressure sensor not trusted", "booster not trusted")


class Fault(enum.IntEnum):
    """What the monitor found, by component: the one table of the machine-readable fault codes
    (``MonitorResult.code``, ``/ebooster/motor_cmd`` ``monitor_fault``, the controller's
    ``/diagnostics`` value ``monitor.fault_code``; ebooster_msgs' ``MotorCommand.FAULT_*``
    constants are these numbers). The latest detection's code is reported."""

    NONE = 0
    DRIVE = 1  # the motor drive reports DRIVE_FAULT
    ANGLE_SENSOR = 2  # rotor angle sensor disagrees with the rod-travel sensor
    DRIVE_TORQUE = 3  # torque deficit: a lost phase or the drive stage
    PRESSURE_SENSOR_DROPOUT = 4  # MC pressure sensor reads ~0 (open circuit)
    PRESSURE_SENSOR_STUCK = 5  # MC pressure sensor frozen while the rod moves
    PRESSURE_SENSOR_DRIFT = 6  # MC pressure reading moves off the PV curve while the rod rests
    INLET_VALVE_STUCK = 7  # the circuit stiffer with the rod's motion: an inlet valve shut
    PV_OFFSET = 8  # learned PV offset beyond its limit: pressure sensor offset or hydraulics


#: The component each code names, as the diagnostic text and ``monitor.component`` say it.
FAULT_COMPONENTS = {
    Fault.NONE: "none",
    Fault.DRIVE: "motor drive",
    Fault.ANGLE_SENSOR: "rotor angle sensor",
    Fault.DRIVE_TORQUE: "motor drive (torque deficit)",
    Fault.PRESSURE_SENSOR_DROPOUT: "pressure sensor (dropout)",
    Fault.PRESSURE_SENSOR_STUCK: "pressure sensor (stuck)",
    Fault.PRESSURE_SENSOR_DRIFT: "pressure sensor (drift)",
    Fault.INLET_VALVE_STUCK: "inlet valve (stuck closed)",
    Fault.PV_OFFSET: "pressure sensor offset or hydraulics",
}


@dataclass(frozen=True)
class MonitorParams:
    adaptation: PvAdaptationParams  # the cascade's PV model (pv_adaptation.py)
    enabled: bool = param("-", "run the plausibility checks and their degraded modes")
    angle_travel_mismatch: float = param(
        "m", "largest rotor-angle vs rod-travel disagreement", 1e-5, 5e-3
    )
    angle_debounce: float = param("s", "angle mismatch persists this long", 0.0, 0.1)
    current_ratio: float = param("-", "delivered / commanded current below this", 0.1, 0.95)
    current_min: float = param("A", "commanded current above which it is checked", 1.0, 100.0)
    current_filter: float = param("s", "low-pass of both currents", 1e-4, 0.1)
    current_debounce: float = param("s", "torque deficit persists this long", 0.0, 0.2)
    current_window: float = param(
        "s", "commands the drive may be running: answers to the samples of this window", 0.002, 0.1
    )
    static_speed: float = param("rad/s", "motor speed below which it counts as static", 1, 500)
    dropout_pressure: float = param("Pa", "reading below this is a dropout...", 0.0, 1e6)
    dropout_travel_pressure: float = param(
        "Pa", "...while the travel says more than this", 1e5, 1e7
    )
    dropout_debounce: float = param("s", "dropout persists this long", 0.0, 0.1)
    stuck_samples: int = param("-", "bit-identical pressure readings in a row", 3, 1000)
    stuck_pressure_change: float = param(
        "Pa", "pressure change the rod motion implies meanwhile", 1e4, 1e7
    )
    pv_band: float = param("m", "travel residual band around the learned PV offset", 1e-5, 0.01)
    pv_min_pressure: float = param("Pa", "PV check runs above this pressure", 0.0, 5e6)
    pv_level_band: float = param(
        "m", "travel residual band around the level the rod rests at", 1e-5, 0.01
    )
    pv_debounce: float = param("s", "PV residual out of band this long", 0.0, 1.0)
    pv_learn_time: float = param("s", "qualified time of fast PV-offset learning", 0.0, 10.0)
    pv_learn_fast: float = param("s", "time constant of the fast learning", 1e-3, 10.0)
    pv_learn_slow: float = param("s", "time constant of the slow learning", 1.0, 1e4)
    pv_offset_max: float = param("m", "largest plausible PV offset", 1e-4, 0.01)
    pv_model_sigmas: float = param(
        "-", "the PV band widens by this many sigma of the checks' curve (its covariance)", 0, 5
    )
    pv_level_settle: float = param(
        "s", "a level's residual is taken once the rod rests this long, the target constant", 0, 1
    )
    port_margin: float = param(
        "m",
        "the compensation ports may be open this far past the nominal curve's zero-pressure "
        "travel: the PV checks wait until the rod is past them, the surplus vents before",
        0,
        5e-3,
    )
    takeover_tolerance: float = param(
        "Pa",
        "take-over after a backup: offset learned until p is this close to the target",
        0,
        1e6,
    )

    def validate(self) -> None:
        if self.pv_learn_slow <= self.pv_learn_fast:
            raise ConfigError("monitor.pv_learn_slow must be longer than pv_learn_fast")


@dataclass(frozen=True)
class MonitorConfig:
    """Root of the monitor's parameters (ROS names ``monitor.*``)."""

    monitor: MonitorParams


@dataclass(frozen=True)
class MonitorResult:
    level: int  # OK / PRESSURE_OFF / BOOSTER_OFF (latched): what is still trusted
    reason: str  # what tripped, with the figures ("" while nothing did)
    detected_now: bool  # true on the sample a new fault was detected
    pressure_estimate: float  # pressure the cascade gets [Pa] (the sensor, or the PV estimate)
    pv_residual: float  # r - r_0 [m]
    pv_offset: float  # learned r_0 [m]
    pv_learned: bool
    travel_offset: float  # surplus travel offset s after an HCU backup phase [m], <= 0
    takeover: bool  # take-over armed (drive off while braking is asked for) or learning
    code: Fault = Fault.NONE  # the latest detection's component (latched)


class PvModel(Protocol):
    """A PV curve the checks read: the cascade's (adapted) one, ``PressureController``."""

    def travel_for(self, pressure: float) -> float: ...

    def pressure_for(self, travel: float) -> float: ...


class _Debounce:
    """A condition that must hold for ``time`` before it counts."""

    def __init__(self) -> None:
        self.t = 0.0

    def update(self, cond: bool, dt: float, time: float) -> bool:
        self.t = self.t + dt if cond else 0.0
        return cond and self.t >= time - 1e-12


class PlausibilityMonitor:
    def __init__(self, p: MonitorParams, nominal: NominalModel) -> None:
        self.p = p
        self.nominal = nominal
        # The nominal PV curve as the kernels' table: the travel points, then the pressures.
        self._pv = np.array(nominal.pv_travel + nominal.pv_pressure)
        self._n = nominal.ratio
        self.level = OK
        self.reason = ""
        self.code = Fault.NONE
        # A stuck inlet valve (latched): the reading is right, the PV curve no longer is.
        self.valve_fault = False
        # The travel r_0 was learned at [m] (low-passed as r_0 is): a residual that grew as
        # the rod advanced from there is a stiffer circuit (``_pv_trip``).
        self._y_learned = math.nan
        self.offset = 0.0
        self._learned_t = 0.0
        self._db = {k: _Debounce() for k in ("angle", "current", "dropout", "pv")}
        self._cmds: collections.deque[tuple[float, float]] = collections.deque()
        self._i_q_f = 0.0
        self._p_last = math.nan
        self._frozen = 0
        self._y_frozen = 0.0
        self._abs_quiet = ABS_SETTLE
        self.surplus = 0.0
        # What of the surplus the checks found vented where the ports may be open [m], >= 0
        # (``_check_pressure``); the cascade's offset stays ``surplus`` (its trim takes it).
        self.vented = 0.0
        self._vent_zone = False  # pressure held there since the checks last ran
        self._vent_t = 0.0  # [s] at rest past the ports since
        self._takeover = False
        self._last: MonitorResult | None = None
        self.adaptation = PvAdaptation(p.adaptation, nominal.pv_travel, nominal.pv_pressure)
        # The checks' PV curve: the adapted one as it was when the rod was last behind the
        # ports (between brakes; module docstring), with its covariance (scale-scale,
        # scale-offset, offset-offset) for the band's model uncertainty.
        self.ref_scale, self.ref_offset = self.adaptation.scale, self.adaptation.offset
        self._ref_cov = self._adaptation_cov()
        # The PV estimate's curve once the sensor is not trusted (``_trip``): the adapted
        # curve as it was at the detection, or, for a drift (which leaks into the adaptation
        # below its gate), as it was when the rod last came to rest at a level.
        self._curve_at_level = (self.adaptation.scale, self.adaptation.offset)
        self._estimate_curve = self._curve_at_level
        # Where r_0 was learned against this curve: the nominal regressor x (pv_adaptation.py)
        # low-passed as r_0 is; None once r_0 was zeroed by a new curve (no anchor).
        self._anchor: float | None = 0.0
        # The residual r and regressors (reading's, travel's) of the level the rod rests at,
        # taken once it has rested ``pv_level_settle`` with the target unchanged (None: the
        # rod moving, the target changing, or not settled yet), then following r with
        # ``pv_learn_slow`` (a long hold's slow changes, not a drift).
        self._level: tuple[float, float, float] | None = None
        self._static_t = 0.0
        self._level_target = math.nan

    def restore_curve(self, v: Mapping[str, float]) -> None:
        """Start from a stored PV model (curve_store.py: scale, offset and the covariance
        p_ss, p_so, p_oo): the adaptation and the checks' curve take it, as at start-up with
        ``initial_scale`` and ``initial_offset``, but with the covariance it was learned to."""
        a = self.adaptation
        a.scale, a.offset = v["scale"], v["offset"]
        a.p_ss, a.p_so, a.p_oo = v["p_ss"], v["p_so"], v["p_oo"]
        self.ref_scale, self.ref_offset = a.scale, a.offset
        self._ref_cov = self._adaptation_cov()
        self._curve_at_level = self._estimate_curve = (a.scale, a.offset)

    def _adaptation_cov(self) -> tuple[float, float, float]:
        a = self.adaptation
        return a.p_ss, a.p_so, a.p_oo

    @property
    def learned(self) -> bool:
        return self._learned_t >= self.p.pv_learn_time

    def travel_for(self, pressure: float) -> float:
        return ck.pv_travel(self._pv, self.ref_scale, self.ref_offset, pressure)

    def pressure_for(self, travel: float) -> float:
        return ck.pv_pressure(self._pv, self.ref_scale, self.ref_offset, travel)

    def _compliance(self, pressure: float) -> float:
        """dy/dp of the checks' PV curve near ``pressure`` [m/Pa] (at its last points above
        them: a reading far beyond the curve has no slope there, nor a step that resolves)."""
        dp = 1e5
        y = self.travel_for
        lo, hi = max(pressure - dp, 0.0), pressure + dp
        top = self.nominal.pv_pressure[-1]
        if hi > top:
            lo, hi = top - 2.0 * dp, top
        return (y(hi) - y(lo)) / (hi - lo)

    def _trip(self, level: int, code: Fault, why: str) -> bool:
        """Latch a fault: the level it leaves (what is still trusted) and its component. A
        fault that lowers no trust is latched only as the stuck inlet valve, once."""
        if code == Fault.INLET_VALVE_STUCK:
            if self.valve_fault:
                return False
            self.valve_fault = True
        elif level <= self.level:
            return False
        if self.level < PRESSURE_OFF <= level:
            a = self.adaptation
            drifting = code == Fault.PRESSURE_SENSOR_DRIFT
            self._estimate_curve = self._curve_at_level if drifting else (a.scale, a.offset)
        self.level = max(level, self.level)
        self.code = code
        self.reason = f"{FAULT_COMPONENTS[code]}: {why}"
        return True

    def record_command(self, t: float, current_ref: float) -> None:
        """The I* [A] sent in answer to the sample stamped ``t`` [s]."""
        self._cmds.append((t, current_ref))
        while self._cmds[0][0] < t - self.p.current_window:
            self._cmds.popleft()

    def step(
        self,
        dt: float,
        u: ControllerInput,
        current_q: float,
        t: float,
        trim: float = 0.0,
        model: PvModel | None = None,
    ) -> MonitorResult:
        """Check one sample stamped ``t`` [s] (the plant's time) with its measured i_q [A];
        ``trim`` [m] is the cascade's travel correction on top of its feed-forward and
        ``model`` its PV curve, which the take-over learning reads (None: the checks')."""
        p = self.p
        if dt < 0.0:
            raise ValueError(f"dt must be >= 0, got {dt}")
        a = self.adaptation
        if u.rod_travel < self.nominal.pv_travel[0] and (a.scale, a.offset) != (
            self.ref_scale,
            self.ref_offset,
        ):
            # Between brakes the checks take the adapted curve, which holds what r_0 learned.
            self.ref_scale, self.ref_offset, self.offset = a.scale, a.offset, 0.0
            self._ref_cov, self._anchor = self._adaptation_cov(), None
        self._learn_takeover(u, trim, self if model is None else model)
        if not p.enabled:
            return self._result(False, u.mc_pressure, 0.0)
        new = False
        y = u.rod_travel
        finite = all(
            math.isfinite(v) for v in (u.motor_angle, u.rod_travel, u.mc_pressure, current_q)
        )
        static = math.isfinite(u.motor_speed) and abs(u.motor_speed) < p.static_speed
        drive_on = u.drive_state == DRIVE_OK and self.level < BOOSTER_OFF
        if u.drive_state == DRIVE_FAULT:
            new |= self._trip(BOOSTER_OFF, Fault.DRIVE, "the drive reports DRIVE_FAULT")
        if finite and drive_on:
            new |= self._check_drive(dt, u, current_q, t, static)
        else:
            self._db["current"].update(False, dt, 0.0)
        residual = 0.0
        # The PV relation holds only while the booster alone drives the MC: not in HCU backup,
        # not while ABS closes inlet valves (the circuit is stiffer then), nor just after.
        valves_busy = u.abs_active or u.drive_state != DRIVE_OK
        self._abs_quiet = 0.0 if valves_busy else self._abs_quiet + dt
        hydraulics_normal = self._abs_quiet >= ABS_SETTLE
        if finite and self.level == OK and hydraulics_normal:
            residual, tripped = self._check_pressure(dt, u, static)
            new |= tripped
        if self.level >= PRESSURE_OFF and math.isfinite(y):
            scale, off = self._estimate_curve
            p_est = ck.pv_pressure(self._pv, scale, off, y - self._surplus_left())
        else:
            p_est = u.mc_pressure
        return self._result(new, p_est, residual)

    def _learn_takeover(self, u: ControllerInput, trim: float, model: PvModel) -> None:
        """Arm the take-over while the HCU backup brakes; learn the surplus travel offset
        after it (module docstring) against the cascade's PV curve ``model``, beside its
        ``trim``: its feed-forward plus trim then puts the rod where the MC pressure is the
        target."""
        p = self.p
        y, pm, w = u.rod_travel, u.mc_pressure, u.motor_speed
        braking = u.target_mode != TARGET_RELEASE and u.target_pressure > 0.0
        if u.drive_state != DRIVE_OK:
            self._takeover = self._takeover or braking
            return
        if self.level != OK:
            self._takeover = False  # the reading is not trusted: keep what was learned
            return
        if u.abs_active or not (math.isfinite(y) and math.isfinite(pm) and math.isfinite(w)):
            return
        first, ports = self.nominal.pv_pressure[1], self.nominal.pv_travel[0]
        if not self._takeover and y >= ports:
            return  # nothing to learn or to vent: the common case of every sample
        r = y - model.travel_for(pm) - trim
        if self._takeover:
            if not braking or self._abs_quiet >= ABS_SETTLE:
                self._takeover = False  # at the latest when the pressure checks resume
            elif y >= ports and pm > first:
                # Approach (the ports shut, the MC meets the wheels): the offset only grows,
                # so the feed-forward never pushes the rod past where the MC met them.
                self.surplus, self.vented = min(self.surplus, r), 0.0
                if abs(w) < p.static_speed and pm >= u.target_pressure - p.takeover_tolerance:
                    self.surplus = min(0.0, r)  # settled at the target: the static residual
                    self._takeover = False
        elif y < ports:
            # Behind the ports: the surplus vents to the reservoir.
            self.surplus = 0.0 if pm < first else min(0.0, max(self.surplus, r))
            self.vented = 0.0

    def _check_drive(
        self, dt: float, u: ControllerInput, i_q: float, t: float, static: bool
    ) -> bool:
        p = self.p
        new = False
        mismatch = u.motor_angle / self._n - u.rod_travel
        if self._db["angle"].update(abs(mismatch) > p.angle_travel_mismatch, dt, p.angle_debounce):
            new |= self._trip(
                BOOSTER_OFF,
                Fault.ANGLE_SENSOR,
                f"angle says {u.motor_angle / self._n * 1e3:.2f} mm, rod "
                f"travel sensor {u.rod_travel * 1e3:.2f} mm",
            )
        a = min(1.0, dt / p.current_filter) if dt > 0.0 else 0.0
        self._i_q_f += a * (i_q - self._i_q_f)
        # Which command the drive runs depends on the transport, but the drive applies only
        # commands that answer a sample at most watchdog_time old (its rx-lag check) and is in
        # DRIVE_OK only if it got one: so it runs one of the answers to the samples of the
        # last ``current_window``. A deficit against the smallest of them is a real one.
        cmds = self._cmds
        while cmds and cmds[0][0] < t - p.current_window:
            cmds.popleft()
        window = [i for s, i in cmds if s < t]
        full = bool(cmds) and cmds[0][0] <= t - p.current_window + 2.0 * NOMINAL_PERIOD
        same_sign = bool(window) and (min(window) > 0.0 or max(window) < 0.0)
        ref = min(window, key=abs) if same_sign else 0.0
        deficit = (
            static
            and full
            and same_sign
            and abs(ref) > p.current_min
            and self._i_q_f * math.copysign(1.0, ref) < p.current_ratio * abs(ref)
        )
        if self._db["current"].update(deficit, dt, p.current_debounce):
            new |= self._trip(
                BOOSTER_OFF,
                Fault.DRIVE_TORQUE,
                f"the drive delivers {self._i_q_f:.1f} A, at least "
                f"{ref:.1f} A commanded (phase loss or drive stage fault)",
            )
        return new

    def _check_pressure(self, dt: float, u: ControllerInput, static: bool) -> tuple[float, bool]:
        p = self.p
        y, pm = u.rod_travel, u.mc_pressure
        y_pv = y - self._surplus_left()  # the travel without the fluid a backup phase left
        new = False
        # Dropout: the sensor reads (about) nothing while the travel says there is pressure.
        p_travel = self.pressure_for(y_pv - self.offset)
        dropout = pm < p.dropout_pressure and p_travel > p.dropout_travel_pressure
        if self._db["dropout"].update(dropout, dt, p.dropout_debounce):
            new |= self._trip(
                self._sensor_level(),
                Fault.PRESSURE_SENSOR_DROPOUT,
                f"reads {pm / 1e5:.2f} bar, travel {y * 1e3:.2f} mm says {p_travel / 1e5:.1f} bar",
            )
        # Stuck: a live sensor's quantised reading flickers with its noise, and it must change
        # when the rod moves. Exact equality is deliberate: a frozen value repeats bit for bit.
        if pm == self._p_last:
            self._frozen += 1
        else:
            self._frozen, self._y_frozen = 0, y
        self._p_last = pm
        implied = abs(y - self._y_frozen) / self._compliance(max(pm, 0.0))
        stuck = self._frozen >= p.stuck_samples and pm > p.pv_min_pressure
        if stuck and implied > p.stuck_pressure_change:
            new |= self._trip(
                self._sensor_level(),
                Fault.PRESSURE_SENSOR_STUCK,
                f"frozen at {pm / 1e5:.2f} bar for {self._frozen} samples while "
                f"the rod moved {(y - self._y_frozen) * 1e3:.3f} mm",
            )
        # PV consistency, quasi-static only (in fast transients the MC pressure leads the
        # wheels and the static PV curve does not hold).
        residual = 0.0
        if u.target_pressure != self._level_target:
            self._level, self._static_t = None, 0.0
            self._level_target = u.target_pressure
        # Only past the compensation ports: behind them (where the rod stands with pressure
        # only on the fluid a backup phase left) the MC vents to the reservoir, and any
        # reading from there down to zero is consistent with the travel.
        past_ports = y >= self.nominal.pv_travel[0] + p.port_margin
        if not past_ports and pm > self.nominal.pv_pressure[1] and self._surplus_left() < 0.0:
            self._vent_zone = True
        if static and past_ports and pm > p.pv_min_pressure and self.level == OK:
            r = y_pv - self.travel_for(pm)
            if self._vent_zone:
                # Past the ports again after pressure was held where they may be open: what
                # vented meanwhile is taken as vented (the travel reading more for the
                # pressure, up to the surplus there was) once the rod has rested.
                self._vent_t += dt
                if self._vent_t < p.pv_level_settle:
                    self._db["pv"].update(False, dt, p.pv_debounce)
                    return 0.0, new
                vented = min(max(self.vented + r - self.offset, 0.0), -self.surplus)
                r -= vented - self.vented
                y_pv -= vented - self.vented
                self.vented, self._vent_zone, self._vent_t = vented, False, 0.0
            residual = r - self.offset
            if not self.learned:
                tc = p.pv_learn_fast
                self._learned_t += dt
            else:
                tc = p.pv_learn_slow
            n = self.nominal
            y0 = n.pv_travel[0]
            m = len(n.pv_travel)
            x_p = tables.table(self._pv, m, 0, m, pm) - y0  # the reading's regressor [m]
            x_y = (y_pv - self.offset - y0 - self.ref_offset) / self.ref_scale  # the travel's
            k = p.pv_model_sigmas
            a = self._anchor
            band = p.pv_band + k * self._model_sigma(x_p, x_y, None if a is None else (a, a))
            # With a shut inlet valve the curve is not this circuit's: only the level check.
            out = self.learned and not self.valve_fault and abs(residual) > band
            what = "of the learned PV curve"
            # The same check against the level the rod rests at (a constant target): a drift
            # that grows while the level holds is judged without the curve's uncertainty
            # between the levels.
            self._static_t += dt
            if self._level is None and self._static_t >= p.pv_level_settle:
                self._level = (r, x_p, x_y)
                self._curve_at_level = (self.adaptation.scale, self.adaptation.offset)
            if self.learned and not out and self._level is not None:
                r_l, xp_l, xy_l = self._level
                band_l = p.pv_level_band + k * self._model_sigma(x_p, x_y, (xp_l, xy_l))
                if abs(r - r_l) > band_l:
                    out, residual, band = True, r - r_l, band_l
                    what = "since the rod came to rest at this level"
            if self._db["pv"].update(out, dt, p.pv_debounce):
                new |= self._pv_trip(residual, band, what, y_pv)
            elif not out and not self.valve_fault:
                g = min(1.0, dt / tc)
                self.offset += g * (r - self.offset)
                y_l = self._y_learned
                self._y_learned = y_pv if not math.isfinite(y_l) else y_l + g * (y_pv - y_l)
                if self._anchor is not None:
                    self._anchor += g * (x_p - self._anchor)
                if self._level is not None:  # follows as slowly as r_0 once learned
                    r_l, xp_l, xy_l = self._level
                    self._level = (r_l + min(1.0, dt / p.pv_learn_slow) * (r - r_l), xp_l, xy_l)
            if abs(self.offset) > p.pv_offset_max and not self.valve_fault:
                new |= self._trip(
                    PRESSURE_OFF,
                    Fault.PV_OFFSET,
                    f"PV curve offset {self.offset * 1e3:.2f} mm beyond "
                    f"+-{p.pv_offset_max * 1e3:.2f} mm",
                )
        else:
            self._db["pv"].update(False, dt, p.pv_debounce)
            self._level, self._static_t, self._vent_t = None, 0.0, 0.0
        return residual, new

    def _surplus_left(self) -> float:
        """The surplus travel offset [m], <= 0, less what the checks found vented."""
        return min(0.0, self.surplus + self.vented)

    def _sensor_level(self) -> int:
        """The level a pressure-sensor fault takes: the PV estimate (PRESSURE_OFF), unless a
        shut inlet valve has made the PV curve wrong too: then nothing measures the pressure
        and the drive is released to the HCU backup (BOOSTER_OFF)."""
        return BOOSTER_OFF if self.valve_fault else PRESSURE_OFF

    def _pv_trip(self, residual: float, band: float, what: str, y: float) -> bool:
        """The PV check tripped at travel ``y`` [m]: name the part. A circuit gone stiffer, a
        shut inlet valve, reads high for the travel by a share of how far the rod advanced
        since r_0 was learned (the shut wheel's share of the compliance: ~0.56 of the travel
        for a front wheel, less for a rear one) and the reading is right: the pressure loop
        keeps it and the other wheels brake (the inverse model's deceleration feedback makes
        up for the lost one). A drifting reading moves off the travel with time: held at the
        target by the cascade, it pulls the rod back (reads high) or pushes it on (reads low)
        by the residual itself, or trips the check against the level the rod rests at: a
        pressure sensor fault."""
        side = "high" if residual < 0.0 else "low"
        figures = (
            f"pressure reads {side} for the travel: residual {residual * 1e3:+.2f} mm beyond "
            f"+-{band * 1e3:.2f} mm {what}"
        )
        advanced = y - self._y_learned if math.isfinite(self._y_learned) else 0.0
        where = f", the rod {advanced * 1e3:+.2f} mm from where the curve was learned"
        if (
            not self.valve_fault
            and residual < 0.0
            and what.startswith("of the")
            and advanced > self.p.pv_band
            and -residual < advanced
        ):
            self._level, self._static_t = None, 0.0  # the level check starts at this level
            return self._trip(
                OK,
                Fault.INLET_VALVE_STUCK,
                f"{figures}{where}: the circuit is stiffer; pressure control on the sensor "
                "goes on",
            )
        return self._trip(self._sensor_level(), Fault.PRESSURE_SENSOR_DRIFT, figures + where)

    def _model_sigma(self, x_p: float, x_y: float, a: tuple[float, float] | None) -> float:
        """1 sigma [m] of the checks' curve where the residual is judged, from the covariance
        of the adapted curve it was taken from (pv_adaptation.py: travel = y_0 + offset +
        scale x). Against a residual taken at regressors ``a`` (the reading's and the travel's:
        where r_0 was learned, or the level the rod rests at) only the scale's share of the
        travel from there is uncertain, var = P_ss (x - a)^2; with r_0 zeroed by a new curve
        (``a`` None), the curve's own and this brake's offset (the fluid the ports
        trapped), var = P_ss x^2 + 2 P_so x + P_oo + ``offset_brake_sigma``^2. Judged at the
        smaller of the reading's regressor ``x_p`` and the travel's ``x_y``: a healthy brake
        moves both, a drifting reading moves one of them (the reading, the travel staying;
        or the travel, when the cascade holds the drifted reading at the target), so a fault
        does not widen its own band."""
        p_ss, p_so, p_oo = self._ref_cov
        if a is not None:
            return math.sqrt(p_ss) * min(abs(x_p - a[0]), abs(x_y - a[1]))
        var = min(p_ss * x * x + 2.0 * p_so * x + p_oo for x in (x_p, x_y))
        return math.sqrt(max(var, 0.0) + self.p.adaptation.offset_brake_sigma**2)

    def degrade(self, u: ControllerInput, r: MonitorResult) -> ControllerInput:
        """The cascade's input in the current degraded mode."""
        if r.level >= BOOSTER_OFF:
            return dataclasses.replace(u, drive_state=DRIVE_FAULT)
        if r.level >= PRESSURE_OFF:
            return dataclasses.replace(u, mc_pressure=r.pressure_estimate)
        return u

    def _result(self, new: bool, p_est: float, residual: float) -> MonitorResult:
        out = MonitorResult(
            self.level,
            self.reason,
            new,
            p_est,
            residual,
            self.offset,
            self.learned,
            self.surplus,
            self._takeover,
            self.code,
        )
        self._last = out
        return out


def supervised_step(
    ctrl: PressureController,
    mon: PlausibilityMonitor,
    dt: float,
    u: ControllerInput,
    current_q: float,
    t: float,
) -> tuple[ControllerOutput, MonitorResult]:
    """The pressure controller's step with the monitor in front (what the node runs).

    In BOOSTER_OFF the cascade sees a faulted drive and answers MODE_FAULT with zero current;
    the plant does not count a MODE_FAULT command as a watchdog refresh, so the drive's
    watchdog trips and the HCU backup brakes. Take-over after a backup phase (module
    docstring): while the drive is off and braking is asked for, the cascade's reference
    starts at the target; the monitor's surplus travel offset goes into its feed-forward.
    """
    r = mon.step(dt, u, current_q, t, ctrl.pid.output, ctrl)
    if r.takeover and u.drive_state != DRIVE_OK and r.level < BOOSTER_OFF:
        ctrl.take_over(u.target_pressure)
    ctrl.set_travel_offset(r.travel_offset, r.takeover)
    # The PV model (pv_adaptation.py): learned where only the booster drives a trusted MC.
    a = mon.adaptation
    busy = u.abs_active or u.drive_state != DRIVE_OK or r.takeover or r.travel_offset != 0.0
    a.step(dt, u.rod_travel, u.mc_pressure, u.motor_speed, busy, r.level == OK)
    if (a.scale, a.offset) != (ctrl.pv_scale, ctrl.pv_offset):
        ctrl.set_pv_model(a.scale, a.offset)
    out = ctrl.step(dt, mon.degrade(u, r))
    mon.record_command(t, out.current_ref)
    return out, r
