"""PMSM in the d-q frame with its field-oriented current drive (paper eq. 2-5).

Electrical model (rotor frame, L_d = L_q = L, omega_e = p_n omega_m):
    u_d = R i_d + L di_d/dt - omega_e L i_q                       (2)
    u_q = R i_q + L di_q/dt + omega_e (L i_d + Phi_f)             (3)
    T_m = 3/2 p_n Phi_f i_q                                        (4)
The drive runs a PI loop per axis at the plant step (>= 10 kHz) with the cross-coupling and the
back-EMF fed forward, i_d* = 0, the q-axis reference clipped to the inverter's current limit, and
the voltage vector clipped to the circle the inverter can make, |u| <= m V_bus / sqrt(3) (d-axis
first). Integrators stop winding when the voltage is clipped (clamping: a clipped axis does not
integrate an error that drives it further into the clip).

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

import numpy as np

from ebooster_plant import kernels as kn
from ebooster_plant.params import MotorParams


class MotorDrive:
    """One PMSM and its current controller; ``step`` advances both by ``dt``.

    The state lives in the float64 array ``s`` (layout ``kernels.M_*``), the parameters in
    ``mp``; the step itself is ``kernels.motor_prepare`` / ``kernels.motor_finish``.
    """

    i_d = kn.FloatSlot("s", kn.M_ID, "d-axis current [A]")
    i_q = kn.FloatSlot("s", kn.M_IQ, "q-axis current [A]")
    u_d = kn.FloatSlot("s", kn.M_UD, "d-axis voltage of the last step [V]")
    u_q = kn.FloatSlot("s", kn.M_UQ, "q-axis voltage of the last step [V]")
    _int_d = kn.FloatSlot("s", kn.M_INT_D, "d-axis PI integrator [V]")
    _int_q = kn.FloatSlot("s", kn.M_INT_Q, "q-axis PI integrator [V]")
    i_q_ref = kn.FloatSlot("s", kn.M_IQ_REF, "q-axis reference after the current limit [A]")
    # Energy accumulator [J], consistent with the discrete scheme (see ``finish``).
    copper_energy = kn.FloatSlot(
        "s", kn.M_COPPER, "3/2 R (i_d^2 + i_q^2) dt at the new currents [J]"
    )
    voltage_limited = kn.FlagSlot("s", kn.M_VLIM, "the last step's voltage vector was clipped")
    enabled = kn.FlagSlot("s", kn.M_ENABLED, "the inverter is on (off: no current, booster fault)")
    phase_loss = kn.FlagSlot("s", kn.M_PHASE_LOSS, "one motor phase open: about half the torque")

    def __init__(self, p: MotorParams) -> None:
        self.p = p
        wc = 2.0 * math.pi * p.current_bandwidth
        self.kp = p.inductance * wc  # [V/A], places the closed-loop pole at wc
        self.ki = p.resistance * wc  # [V/(A s)], cancels the electrical pole R/L
        self.kt = p.torque_constant
        self.mp = np.zeros(kn.MP_N)
        self.mp[kn.MP_L], self.mp[kn.MP_R] = p.inductance, p.resistance
        self.mp[kn.MP_PP], self.mp[kn.MP_FLUX] = p.pole_pairs, p.flux_linkage
        self.mp[kn.MP_KP], self.mp[kn.MP_KI], self.mp[kn.MP_KT] = self.kp, self.ki, self.kt
        self.mp[kn.MP_ILIM] = p.current_limit
        self.mp[kn.MP_MOD], self.mp[kn.MP_VBUS] = p.modulation_limit, p.bus_voltage
        # State, all zero at rest; within a step i_q' = s[M_IQ0] - s[M_IQ_SLOPE] omega_m'.
        self.s = np.zeros(kn.M_N)
        self.enabled = True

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
        T_m = T_0 - S omega_m' in the rotor's new speed omega_m'.

        Inverter off (``enabled`` False): the bridge is open; with the windings short-circuited
        through the freewheeling diodes only above the bus voltage, it is modelled as zero
        voltage demand and zero current (the drive's gate driver is disabled). One phase open
        (``phase_loss``): the drive can only produce a pulsating fraction of the torque; on
        average about half of the q-axis current survives.
        """
        t0, slope = kn.motor_prepare(self.s, self.mp, float(dt), float(i_q_ref), float(omega_m))
        return float(t0), float(slope)

    def finish(self, dt: float, omega_m: float) -> float:
        """Complete the step at the rotor's new speed ``omega_m`` [rad/s]; returns T_m [N m].

        The resistive term is implicit, so its loss is taken at the new currents: this is the
        split that closes the energy balance of the discrete windings (Plant.energy_account).
        """
        return float(kn.motor_finish(self.s, self.mp, float(dt), float(omega_m)))

    def electrical_power(self) -> float:
        """Power drawn from the inverter output, 3/2 (u_d i_d + u_q i_q) [W]."""
        return 1.5 * (self.u_d * self.i_d + self.u_q * self.i_q)

    def copper_loss(self) -> float:
        """Instantaneous copper loss 3/2 R (i_d^2 + i_q^2) [W]."""
        return 1.5 * self.p.resistance * (self.i_d * self.i_d + self.i_q * self.i_q)

    def magnetic_energy(self) -> float:
        """Energy stored in the winding inductance, 3/4 L (i_d^2 + i_q^2) [J] (L_d = L_q)."""
        return 0.75 * self.p.inductance * (self.i_d * self.i_d + self.i_q * self.i_q)
