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
"""

from __future__ import annotations

from ebooster_plant.hydraulics import Hydraulics
from ebooster_plant.params import AbsParams

NORMAL, HOLD, DUMP, REAPPLY = 0, 1, 2, 3


class Hcu:
    def __init__(self, p: AbsParams, hyd: Hydraulics, wheel_radius: float) -> None:
        self.p = p
        self.hyd = hyd
        self.r = wheel_radius
        self.state = [NORMAL] * 4
        self._pulse_t = [0.0] * 4
        self._pulses = [0] * 4
        self._w_prev = [0.0] * 4
        self.v_ref = 0.0
        self._pump_timer = 0.0
        self.backup = False
        self.backup_request = 0.0

    @property
    def abs_active(self) -> bool:
        return any(s != NORMAL for s in self.state)

    def update(
        self, dt: float, wheel_speeds: list[float], booster_ok: bool, accel: float = 0.0
    ) -> None:
        """Run the ESC logic once; ``dt`` is the logic period [s], ``wheel_speeds`` [rad/s],
        ``accel`` the body's longitudinal acceleration [m/s^2] (the ESC's inertial sensor)."""
        p, hyd, r = self.p, self.hyd, self.r
        vmax = max(wheel_speeds) * r
        self.v_ref = max(vmax, self.v_ref + min(0.0, max(accel, -1.2 * 9.81)) * dt)
        v_ref = self.v_ref
        for i, w in enumerate(wheel_speeds):
            rim_acc = (w - self._w_prev[i]) * r / dt
            self._w_prev[i] = w
            if v_ref < p.min_speed:
                self.state[i] = NORMAL
            else:
                slip = (v_ref - w * r) / v_ref
                self._abs_step(i, slip, rim_acc, dt)
            s = self.state[i]
            if s == NORMAL:
                hyd.inlet_closed[i], hyd.outlet_open[i] = False, False
            elif s == HOLD:
                hyd.inlet_closed[i], hyd.outlet_open[i] = True, False
            elif s == DUMP:
                hyd.inlet_closed[i], hyd.outlet_open[i] = True, True
            else:
                cycle = p.reapply_open_time + p.reapply_closed_time
                hyd.inlet_closed[i] = self._pulse_t[i] % cycle >= p.reapply_open_time
                hyd.outlet_open[i] = False
        # Backup pressure build when the booster cannot.
        self.backup = (not booster_ok) and self.backup_request > 0.0
        for k in (0, 1):
            hyd.usv_closed[k] = self.backup
            hyd.hsv_open[k] = self.backup and hyd.p_c[k] < self.backup_request
            hyd.usv_limit[k] = self.backup_request if self.backup else 0.0
        if self.abs_active or any(v > 0.0 for v in hyd.v_lpa):
            self._pump_timer = p.pump_run_on
        else:
            self._pump_timer = max(0.0, self._pump_timer - dt)
        hyd.pump_on = self._pump_timer > 0.0 or any(hyd.hsv_open)

    def _abs_step(self, i: int, slip: float, rim_acc: float, dt: float) -> None:
        p = self.p
        s = self.state[i]
        if s == NORMAL:
            if slip > p.slip_hold or (rim_acc < -p.wheel_decel_hold and slip > p.slip_reapply):
                s = HOLD
        elif s == HOLD:
            if slip > p.slip_dump:
                s = DUMP
            elif slip < p.slip_reapply:
                s = REAPPLY
                self._pulse_t[i] = 0.0
                self._pulses[i] = 0
        elif s == DUMP:
            if slip < p.slip_hold and rim_acc > 0.0:
                s = HOLD
        else:
            cycle = p.reapply_open_time + p.reapply_closed_time
            before = int(self._pulse_t[i] // cycle)
            self._pulse_t[i] += dt
            self._pulses[i] += int(self._pulse_t[i] // cycle) - before
            if slip > p.slip_dump:
                s = DUMP
            elif slip > p.slip_hold:
                s = HOLD
            elif self._pulses[i] >= p.reapply_pulses:
                s = NORMAL
        self.state[i] = s
