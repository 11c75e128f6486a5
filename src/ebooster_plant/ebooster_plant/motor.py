"""PMSM in the d-q frame with its field-oriented current drive (paper eq. 2-5).

Electrical model (rotor frame, L_d = L_q = L, omega_e = p_n omega_m):
    u_d = R i_d + L di_d/dt - omega_e L i_q                       (2)
    u_q = R i_q + L di_q/dt + omega_e (L i_d + Phi_f)             (3)
    T_m = 3/2 p_n Phi_f i_q                                        (4)
The drive runs a PI loop per axis at the plant step (>= 10 kHz) with the cross-coupling and the
back-EMF fed forward, i_d* = 0, the q-axis reference clipped to the inverter's current limit, and
the voltage vector clipped to the circle the inverter can make, |u| <= m V_bus / sqrt(3) (d-axis
first). Integrators stop winding when the voltage is clipped (back-calculation with a tracking
time of one step). The resistive term is integrated implicitly, the rest explicitly.
"""

from __future__ import annotations

import math

from ebooster_plant.params import MotorParams


class MotorDrive:
    """One PMSM and its current controller; ``step`` advances both by ``dt``."""

    def __init__(self, p: MotorParams) -> None:
        self.p = p
        wc = 2.0 * math.pi * p.current_bandwidth
        self.kp = p.inductance * wc  # [V/A], places the closed-loop pole at wc
        self.ki = p.resistance * wc  # [V/(A s)], cancels the electrical pole R/L
        self.kt = p.torque_constant
        self.i_d = 0.0
        self.i_q = 0.0
        self.u_d = 0.0
        self.u_q = 0.0
        self._int_d = 0.0
        self._int_q = 0.0
        self.i_q_ref = 0.0
        self.enabled = True
        self.phase_loss = False

    def reset_integrators(self) -> None:
        self._int_d = self._int_q = 0.0

    def step(self, dt: float, i_q_ref: float, omega_m: float) -> float:
        """Advance the drive and the windings by ``dt``; returns the torque T_m [N m]."""
        p = self.p
        L, R = p.inductance, p.resistance
        we = p.pole_pairs * omega_m
        if self.enabled:
            lim = p.current_limit
            iq_ref = lim if i_q_ref > lim else (-lim if i_q_ref < -lim else i_q_ref)
            self.i_q_ref = iq_ref
            ed = -self.i_d
            eq = iq_ref - self.i_q
            vd = self.kp * ed + self._int_d - we * L * self.i_q
            vq = self.kp * eq + self._int_q + we * (L * self.i_d + p.flux_linkage)
            umax = p.modulation_limit * p.bus_voltage / math.sqrt(3.0)
            vd_s = umax if vd > umax else (-umax if vd < -umax else vd)
            vq_max = math.sqrt(max(umax * umax - vd_s * vd_s, 0.0))
            vq_s = vq_max if vq > vq_max else (-vq_max if vq < -vq_max else vq)
            self._int_d += self.ki * ed * dt + (vd_s - vd)
            self._int_q += self.ki * eq * dt + (vq_s - vq)
            self.u_d, self.u_q = vd_s, vq_s
        else:
            # Inverter off: the bridge is open; with the windings short-circuited through the
            # freewheeling diodes only above the bus voltage, model it as zero voltage demand
            # and zero current (the drive's gate driver is disabled).
            self.i_q_ref = 0.0
            self.reset_integrators()
            self.u_d = self.u_q = 0.0
            self.i_d = self.i_q = 0.0
            return 0.0
        a = 1.0 + dt * R / L
        i_d = (self.i_d + dt / L * (self.u_d + we * L * self.i_q)) / a
        i_q = (self.i_q + dt / L * (self.u_q - we * (L * self.i_d + p.flux_linkage))) / a
        if self.phase_loss:
            # One phase open: the drive can only produce a pulsating fraction of the torque;
            # on average about half of the q-axis current survives.
            i_q *= 0.5
        self.i_d, self.i_q = i_d, i_q
        return self.kt * self.i_q

    def electrical_power(self) -> float:
        """Power drawn from the inverter output, 3/2 (u_d i_d + u_q i_q) [W]."""
        return 1.5 * (self.u_d * self.i_d + self.u_q * self.i_q)

    def copper_loss(self) -> float:
        return 1.5 * self.p.resistance * (self.i_d * self.i_d + self.i_q * self.i_q)
