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
        self.travel_speed = 0.0
        self.torque = 0.0
        self.friction = 0.0
        # Energy accumulators [J], each force times the new rod speed (the speed the implicit
        # step uses), so that they close the discrete energy balance (Plant.energy_account).
        self.stop_loss = 0.0  # absorbed by the end stops
        self.friction_loss = 0.0  # gear, screw and seal friction incl. rod viscous friction
        self.bearing_loss = 0.0  # motor-bearing viscous friction
        self.motor_work = 0.0  # done by the motor torque on the rod
        self.input_work = 0.0  # done by the driver's input rod
        self.piston_work = 0.0  # done by the rod on the fluid, p_mc A y' dt

    def spring_force(self, y: float) -> float:
        t = self.t
        return t.return_spring_preload + t.return_spring_rate * y

    def step(
        self,
        dt: float,
        motor_torque: float,
        input_force: float,
        hyd_force: float,
        torque_slope: float = 0.0,
    ) -> None:
        """Advance the rod by ``dt`` under the given forces [N m, N, N].

        The motor torque is T_0 - S omega_m' (``motor_torque`` = T_0, ``torque_slope`` = S
        [N m s/rad], from MotorDrive.prepare): the back-EMF's damping at the new speed, solved
        together with the rod so the drive and the rod exchange exactly the same power.
        """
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
            b_emf = torque_slope * self.n * self.n
            v_new = (v + dt / m * (drive - f)) / (1.0 + dt * (b + b_emf) / m)
            self.friction = f + b * v_new
        y_new = self.y + dt * v_new
        v_end = v_new
        if y_new < 0.0 or y_new > t.max_travel:
            # Inelastic end stop: the rod stops at it. Every force works over the travel the
            # rod really made, and the stop absorbs the rest of the energy balance of the step
            # (the kinetic energy it had plus the net work over that travel).
            y_new = 0.0 if y_new < 0.0 else t.max_travel
            v_end = 0.0
            v_work = (y_new - self.y) / dt
        else:
            v_work = v_new
        bearing = self.b_motor * v_new
        w_fric = (self.friction - bearing) * v_work * dt
        w_bear = bearing * v_work * dt
        self.torque = motor_torque - torque_slope * self.n * v_work  # T_m of the step [N m]
        w_motor = self.n * self.torque * v_work * dt
        w_in = input_force * v_work * dt
        w_hyd = hyd_force * v_work * dt
        self.friction_loss += w_fric
        self.bearing_loss += w_bear
        self.motor_work += w_motor
        self.input_work += w_in
        self.piston_work += w_hyd
        if v_end != v_new:
            w_spring = self.spring_force(self.y) * v_work * dt
            net = w_motor + w_in - w_hyd - w_spring - w_fric - w_bear
            self.stop_loss += 0.5 * m * v * v + net
        self.y, self.v = y_new, v_end
        self.travel_speed = v_work  # mean speed over the step, (y' - y) / dt [m/s]

    def spring_energy(self) -> float:
        """Work stored in the return springs since rest, F_0 y + k y^2 / 2 [J]."""
        t = self.t
        return t.return_spring_preload * self.y + 0.5 * t.return_spring_rate * self.y * self.y

    def kinetic_energy(self) -> float:
        """Kinetic energy of rod, servo body and rotor, m_eq v^2 / 2 [J]."""
        return 0.5 * self.m_eq * self.v * self.v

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
