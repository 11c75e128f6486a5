"""Servo body, transmission, friction and reaction disc of the booster (paper eq. 6-7).

One translational degree of freedom, the output-rod travel y (0 at rest, + towards the master
cylinder). The motor is rigidly geared to it, theta_m = N y with N = 2 pi k_i / s (eq. 7), so
the rotor inertia appears at the rod as J_m N^2. Forces on the rod (eq. 6, with the driver):

    m_eq y'' = N T_m + F_in - F_hyd - F_spring - F_f,     m_eq = m + J_m N^2

F_in is the input-rod force the driver puts through the reaction disc, F_hyd = p_mc A the
master-cylinder load, F_spring the return springs. The friction F_f of gear, ball screw and
seals grows with the load (Coulomb + Stribeck + viscous, plus ``load_friction`` times the rod
load), which is what makes the paper's position loop hard. Friction is integrated as a
set-valued (stick/slip) force: when friction can stop the rod within a step the rod sticks and
the friction force is whatever holds it, up to the break-away level. End stops at 0 and
``max_travel`` are inelastic.
"""

from __future__ import annotations

import math

from ebooster_plant.params import MotorParams, PedalParams, TransmissionParams


class Booster:
    def __init__(self, t: TransmissionParams, m: MotorParams, ped: PedalParams) -> None:
        self.t = t
        self.ped = ped
        self.n = t.ratio
        self.m_eq = t.moving_mass + m.rotor_inertia * self.n * self.n
        self.b_motor = m.viscous_friction * self.n * self.n  # motor bearings at the rod [N s/m]
        self.y = 0.0
        self.v = 0.0
        self.friction = 0.0
        self.stop_loss = 0.0  # energy absorbed by the end stops [J]
        self.friction_loss = 0.0  # energy dissipated by friction [J]

    def spring_force(self, y: float) -> float:
        t = self.t
        return t.return_spring_preload + t.return_spring_rate * y

    def step(self, dt: float, motor_torque: float, input_force: float, hyd_force: float) -> None:
        """Advance the rod by ``dt`` under the given forces [N m, N, N]."""
        t = self.t
        drive = self.n * motor_torque + input_force - hyd_force - self.spring_force(self.y)
        load = abs(hyd_force)
        f_c = t.coulomb_friction + t.load_friction * load
        f_s = t.static_friction + t.load_friction * load
        b = t.viscous_friction + self.b_motor
        m = self.m_eq
        v = self.v
        # Friction that would stop the rod within this step; if the break-away level can
        # supply it, the rod sticks, else it slides against the kinetic level.
        f_stop = drive + m * v / dt
        if abs(f_stop) <= f_s:
            v_new = 0.0
            self.friction = f_stop
        else:
            stribeck = (f_s - f_c) * math.exp(-((v / t.stribeck_velocity) ** 2))
            f = math.copysign(f_c + stribeck, f_stop)
            v_new = (v + dt / m * (drive - f)) / (1.0 + dt * b / m)
            self.friction = f + b * v_new
        self.friction_loss += self.friction * v_new * dt
        y_new = self.y + dt * v_new
        if y_new < 0.0:
            self.stop_loss += 0.5 * m * v_new * v_new
            y_new, v_new = 0.0, 0.0
        elif y_new > t.max_travel:
            self.stop_loss += 0.5 * m * v_new * v_new
            y_new, v_new = t.max_travel, 0.0
        self.y, self.v = y_new, v_new

    @property
    def motor_angle(self) -> float:
        return self.n * self.y

    @property
    def motor_speed(self) -> float:
        return self.n * self.v

    def input_rod_travel(self, input_force: float, output_force: float) -> float:
        """Input-rod travel: rod travel plus the reaction disc's deflection between the rods.

        The disc is incompressible rubber: its pressure is output_force / A_disc, so the input
        rod is pushed back with disc_area_ratio * output_force; the difference compresses it.
        """
        p = self.ped
        rel = (input_force - p.disc_area_ratio * output_force) / p.disc_stiffness
        rel = max(-p.max_relative_travel, min(p.max_relative_travel, rel))
        if input_force <= 0.0:
            return 0.0
        return max(0.0, self.y + rel)
