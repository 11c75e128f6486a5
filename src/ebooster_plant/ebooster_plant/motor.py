"""PMSM in the d-q frame with its field-oriented current drive (paper eq. 2-5).

Electrical model (rotor frame, L_d = L_q = L, omega_e = p_n omega_m):
    u_d = R i_d + L di_d/dt - omega_e L i_q                       (2)
    u_q = R i_q + L di_q/dt + omega_e (L i_d + Phi_f)             (3)
    T_m = 3/2 p_n Phi_f i_q                                        (4)
The drive runs a PI loop per axis at the plant step (>= 10 kHz) with the cross-coupling and the
back-EMF fed forward, i_d* = 0, the q-axis reference clipped to the inverter's current limit, and
the voltage vector clipped to the circle the inverter can make, |u| <= m V_bus / sqrt(3) (d-axis
first). Integrators stop winding when the voltage is clipped (back-calculation with a tracking
time of one step).

Windings and rotor are integrated together (``prepare`` -> rod step -> ``finish``): the resistive
term and the back-EMF are implicit, the latter at the new speed, so that the q-axis current and
the rod speed come out of one linear solve. ``prepare`` returns the torque as an affine function
of the new speed, T_m = T_0 - S omega_m'; the rod step solves for omega_m' with it; ``finish``
sets i_q' = (T_0 - S omega_m') / K_t. With the back-EMF at the speed the rotor really turns,
the electrical power converted, 3/2 omega_e' Phi_f i_q', is exactly the mechanical power T_m
omega_m', and the energy account closes (Plant.energy_account). The d-axis cross-coupling is
explicit (it carries no energy on average and i_d stays near 0).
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
        # Energy accumulators [J], consistent with the discrete scheme (see ``step``).
        self.copper_energy = 0.0  # 3/2 R (i_d^2 + i_q^2) dt at the new currents
        self.voltage_limited = False  # the last step's voltage vector was clipped to the circle
        self._iq0 = 0.0  # i_q' = _iq0 - _iq_slope omega_m' within a step (prepare -> finish)
        self._iq_slope = 0.0

    def reset_integrators(self) -> None:
        self._int_d = self._int_q = 0.0

    def step(self, dt: float, i_q_ref: float, omega_m: float) -> float:
        """Advance drive and windings by ``dt`` at a fixed speed ``omega_m`` (rotor held or
        driven, e.g. in a unit test); returns the torque T_m [N m]."""
        self.prepare(dt, i_q_ref, omega_m)
        return self.finish(dt, omega_m)

    def prepare(self, dt: float, i_q_ref: float, omega_m: float) -> tuple[float, float]:
        """Run the current controller (on the last speed ``omega_m`` [rad/s], as a drive that
        samples it) and the d-axis; return (T_0 [N m], S [N m s/rad]) with the step's torque
        T_m = T_0 - S omega_m' in the rotor's new speed omega_m'."""
        p = self.p
        L, R = p.inductance, p.resistance
        we = p.pole_pairs * omega_m
        if not self.enabled:
            # Inverter off: the bridge is open; with the windings short-circuited through the
            # freewheeling diodes only above the bus voltage, model it as zero voltage demand
            # and zero current (the drive's gate driver is disabled).
            self.i_q_ref = 0.0
            self.reset_integrators()
            self.u_d = self.u_q = 0.0
            self.i_d = self.i_q = 0.0
            self.voltage_limited = False
            self._iq0 = self._iq_slope = 0.0
            return 0.0, 0.0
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
        self.voltage_limited = vd_s != vd or vq_s != vq
        a = 1.0 + dt * R / L
        i_d = (self.i_d + dt / L * (self.u_d + we * L * self.i_q)) / a
        self.i_d = i_d
        # i_q' = iq0 - slope omega_m'  (eq. 3, implicit in R and in the back-EMF)
        k = 0.5 if self.phase_loss else 1.0
        # One phase open: the drive can only produce a pulsating fraction of the torque; on
        # average about half of the q-axis current survives.
        self._iq0 = k * (self.i_q + dt / L * self.u_q) / a
        self._iq_slope = k * dt / L * p.pole_pairs * (L * i_d + p.flux_linkage) / a
        return self.kt * self._iq0, self.kt * self._iq_slope

    def finish(self, dt: float, omega_m: float) -> float:
        """Complete the step at the rotor's new speed ``omega_m`` [rad/s]; returns T_m [N m]."""
        if not self.enabled:
            return 0.0
        i_q = self._iq0 - self._iq_slope * omega_m
        self.i_q = i_q
        # The resistive term is implicit, so its loss is taken at the new currents: this is the
        # split that closes the energy balance of the discrete windings (see Plant.energy_account).
        R = self.p.resistance
        self.copper_energy += 1.5 * R * (self.i_d * self.i_d + i_q * i_q) * dt
        return self.kt * i_q

    def electrical_power(self) -> float:
        """Power drawn from the inverter output, 3/2 (u_d i_d + u_q i_q) [W]."""
        return 1.5 * (self.u_d * self.i_d + self.u_q * self.i_q)

    def copper_loss(self) -> float:
        """Instantaneous copper loss 3/2 R (i_d^2 + i_q^2) [W]."""
        return 1.5 * self.p.resistance * (self.i_d * self.i_d + self.i_q * self.i_q)

    def magnetic_energy(self) -> float:
        """Energy stored in the winding inductance, 3/4 L (i_d^2 + i_q^2) [J] (L_d = L_q)."""
        return 0.75 * self.p.inductance * (self.i_d * self.i_d + self.i_q * self.i_q)
