"""The ESC unit's logic in the HCU: ABS per wheel, pump control and the booster backup.

ABS (per wheel, every ``abs.period``), on the slip against a reference speed the ESC builds from
the wheel speeds and its longitudinal accelerometer: the fastest wheel, or, while every wheel
slips (all four braked hard on a low-mu road), the last reference carried on with the measured
body deceleration (at most 1.2 g). A reference from the wheels alone would follow the least
slipping wheel down and hide the slip of all of them.

    NORMAL --slip > slip_hold, or rim decel > wheel_decel_hold with slip > slip_reapply-->
        HOLD (inlet closed)
    HOLD --slip > slip_dump--> DUMP (inlet closed, outlet open; pump returns the fluid)
    DUMP --slip < slip_hold and the wheel re-accelerates--> HOLD
    HOLD --slip < slip_reapply--> REAPPLY (inlet pulsed open/closed)
    REAPPLY --slip > slip_hold--> HOLD;  after reapply_pulses pulses --> NORMAL
Below ``abs.min_speed`` every wheel is NORMAL. The rim-deceleration trigger needs some slip too:
a fast apply on a dry road decelerates the rim briefly beyond the threshold while the tyre builds
its slip, and that is no reason to hold the pressure.

Backup: when the booster cannot build pressure (drive faulted or its watchdog tripped) and a
brake request is present, the ESC closes both USVs (this also traps the pressure already in the
wheels), opens the HSVs and runs the pump; the closed USV relieves into the MC above the
requested pressure, so the wheels settle at the request. ESP-class pumps deliver 8-14 cm^3/s per
circuit, so backup builds pressure several times slower than the booster.

Qualification, while the backup holds: the drive's output stays off (zero current, whatever
it is sent; the sample reports DRIVE_WATCHDOG) until its commands have come without a gap over
``qualify_gap`` and served a pressure target (MotorCommand.target_pressure) within
``qualify_tolerance`` of the request for ``qualify_time`` on end; a trip or a gap starts it
over. A restarted controller that answers before it has the target (it then serves 0), or one
that the machine starves, does not get the brake, and a drive that trips again cannot add
pressure while the backup holds. Probation, for ``probation_time`` from the qualification on
(the hand-back included): a command gap over ``probation_gap`` puts the brake back with the
backup at once, instead of letting the drive hold a stale current into the approach until its
watchdog (10 ms). The state machine: ebooster_control/README.md, "Who has the brake".

Hand-back, when the drive has qualified while a request is present: the pump drew the
wheels' fluid from the reservoir, so the circuit holds more fluid than the PV curve at the rod's
travel, and the MC (rod at rest, compensation ports open) is at zero. Opening the USVs then
would vent the wheels through the ports, or, once the rod has advanced, add its displacement to
the pumped fluid (overshoot). So the pump stops, the HSVs close and each USV stays closed,
holding its circuit, until the booster's MC pressure has come up to within
``handback_tolerance`` of the circuit pressure; then it opens. Meanwhile the booster can raise
the wheels through the USV's check valve, and the closed USV relieves the circuit into the MC
above the request (limit request - p_mc), so a falling request is followed down. The circuit
pressure is an ESC's model estimate in a real unit (its MC pressure sensor and valve model);
here the hydraulic state. The booster's controller re-learns its travel offset meanwhile
(ebooster_control/cascade.py, take-over).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ebooster_plant import kernels as kn
from ebooster_plant.hydraulics import Hydraulics
from ebooster_plant.params import AbsParams

NORMAL, HOLD, DUMP, REAPPLY = kn.NORMAL, kn.HOLD, kn.DUMP, kn.REAPPLY


class Hcu:
    """The ESC logic. State in ``s`` (float64, layout ``kernels.C_*``) and ``si`` (int64,
    ``kernels.CI_*``); ``state`` (the ABS state per wheel) is a writable numpy view of ``si``.
    The logic is ``kernels.hcu_update`` (Plant runs it inside ``kernels.plant_run``)."""

    v_ref = kn.FloatSlot("s", kn.C_VREF, "ABS reference speed [m/s]")
    _pump_timer = kn.FloatSlot("s", kn.C_PUMP_TIMER, "pump run-on left [s]")
    backup = kn.FlagSlot("s", kn.C_BACKUP, "backup pressure build active")
    handback = kn.FlagSlot("s", kn.C_HANDBACK, "hand-back: USVs hold until the MC catches up")
    backup_request = kn.FloatSlot("s", kn.C_BACKUP_REQ, "brake request for the backup [Pa]")
    qualified = kn.FloatSlot("s", kn.C_QUALIFIED, "the drive qualified so far, backup holding [s]")
    probation = kn.FloatSlot("s", kn.C_PROBATION, "probation after a qualification, left [s]")
    command_pressure = kn.FloatSlot(
        "s", kn.C_CMD_PRESSURE, "pressure target the drive's command serves [Pa] (-1: none)"
    )
    state = kn.view("_state", "ABS state per wheel (NORMAL, HOLD, DUMP, REAPPLY)")

    def __init__(self, p: AbsParams, hyd: Hydraulics, wheel_radius: float) -> None:
        self.p = p
        self.hyd = hyd
        self.r = wheel_radius
        cp = self.cp = np.zeros(kn.CP_N)
        cp[kn.CP_MIN_SPEED], cp[kn.CP_SLIP_HOLD] = p.min_speed, p.slip_hold
        cp[kn.CP_SLIP_DUMP], cp[kn.CP_SLIP_REAPPLY] = p.slip_dump, p.slip_reapply
        cp[kn.CP_DECEL_HOLD] = p.wheel_decel_hold
        cp[kn.CP_OPEN_TIME], cp[kn.CP_CLOSED_TIME] = p.reapply_open_time, p.reapply_closed_time
        cp[kn.CP_PULSES], cp[kn.CP_RUN_ON] = p.reapply_pulses, p.pump_run_on
        cp[kn.CP_RADIUS], cp[kn.CP_HANDBACK_TOL] = wheel_radius, p.handback_tolerance
        cp[kn.CP_QUALIFY_TIME], cp[kn.CP_QUALIFY_GAP] = p.qualify_time, p.qualify_gap
        cp[kn.CP_QUALIFY_TOL] = p.qualify_tolerance
        cp[kn.CP_PROBATION_TIME], cp[kn.CP_PROBATION_GAP] = p.probation_time, p.probation_gap
        self.s = np.zeros(kn.C_N)
        self.s[kn.C_CMD_PRESSURE] = -1.0
        self.si = np.zeros(kn.CI_N, dtype=np.int64)
        self._state = self.si[kn.CI_STATE : kn.CI_STATE + 4]

    @property
    def abs_active(self) -> bool:
        return bool(self._state.any())  # NORMAL == 0

    def update(
        self,
        dt: float,
        wheel_speeds: Sequence[float],
        booster_ok: bool,
        accel: float = 0.0,
        cmd_age: float = 0.0,
    ) -> None:
        """Run the ESC logic once; ``dt`` is the logic period [s], ``wheel_speeds`` [rad/s],
        ``accel`` the body's longitudinal acceleration [m/s^2] (the ESC's inertial sensor),
        ``cmd_age`` the age of the drive's command in force [s] (the qualification's gap).

        The reference speed is the fastest wheel, or the last reference carried on with the
        body deceleration (at most 1.2 g) while that is higher; the state machine per wheel is
        the module docstring's; in REAPPLY the inlet is open for ``reapply_open_time`` of each
        pulse cycle.
        """
        w = np.asarray(wheel_speeds, dtype=np.float64)
        if w.shape != (4,):
            raise ValueError(f"wheel_speeds: expected 4 values, got shape {w.shape}")
        hyd = self.hyd
        kn.hcu_update(
            self.s,
            self.si,
            self.cp,
            hyd.s,
            hyd.f,
            float(dt),
            w,
            bool(booster_ok),
            float(accel),
            float(cmd_age),
        )
