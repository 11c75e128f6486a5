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

import numpy as np

from ebooster_plant import kernels as kn
from ebooster_plant.params import MotorParams, TransmissionParams


class Booster:
    """The rod and everything rigidly geared to it. State in the float64 array ``s`` (layout
    ``kernels.B_*``), parameters in ``bp``; the step is ``kernels.booster_step``."""

    y = kn.FloatSlot("s", kn.B_Y, "output-rod travel [m]")
    v = kn.FloatSlot("s", kn.B_V, "rod speed at the end of the last step [m/s]")
    travel_speed = kn.FloatSlot(
        "s", kn.B_TRAVEL_SPEED, "mean speed over the last step, (y' - y)/dt [m/s]"
    )
    torque = kn.FloatSlot("s", kn.B_TORQUE, "T_m of the last step [N m]")
    friction = kn.FloatSlot(
        "s", kn.B_FRICTION, "friction force of the last step (incl. viscous) [N]"
    )
    # Energy accumulators [J], each force times the new rod speed (the speed the implicit
    # step uses), so that they close the discrete energy balance (Plant.energy_account).
    stop_loss = kn.FloatSlot("s", kn.B_STOP_LOSS, "absorbed by the end stops [J]")
    friction_loss = kn.FloatSlot(
        "s", kn.B_FRICTION_LOSS, "gear, screw, seal and rod viscous friction [J]"
    )
    bearing_loss = kn.FloatSlot("s", kn.B_BEARING_LOSS, "motor-bearing viscous friction [J]")
    motor_work = kn.FloatSlot("s", kn.B_MOTOR_WORK, "done by the motor torque on the rod [J]")
    input_work = kn.FloatSlot("s", kn.B_INPUT_WORK, "done by the driver's input rod [J]")
    piston_work = kn.FloatSlot(
        "s", kn.B_PISTON_WORK, "done by the rod on the fluid, p_mc A y' dt [J]"
    )

    def __init__(self, t: TransmissionParams, m: MotorParams) -> None:
        self.t = t
        self.n = t.ratio
        self.m_eq = t.moving_mass + m.rotor_inertia * self.n * self.n
        self.b_motor = m.viscous_friction * self.n * self.n  # motor bearings at the rod [N s/m]
        self.s = np.zeros(kn.B_N)
        bp = self.bp = np.zeros(kn.BP_N)
        bp[kn.BP_N_RATIO], bp[kn.BP_M_EQ], bp[kn.BP_B_MOTOR] = self.n, self.m_eq, self.b_motor
        bp[kn.BP_PRELOAD], bp[kn.BP_RATE] = t.return_spring_preload, t.return_spring_rate
        bp[kn.BP_COULOMB], bp[kn.BP_STATIC] = t.coulomb_friction, t.static_friction
        bp[kn.BP_LOAD_FRICTION], bp[kn.BP_VISCOUS] = t.load_friction, t.viscous_friction
        bp[kn.BP_STRIBECK_V], bp[kn.BP_MAX_TRAVEL] = t.stribeck_velocity, t.max_travel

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

        Friction is set-valued: the friction that would stop the rod within this step; if the
        break-away level can supply it, the rod sticks, else it slides against the kinetic
        level. Inelastic end stop: the rod stops at it; every force works over the travel the
        rod really made, and the stop absorbs the rest of the energy balance of the step (the
        kinetic energy it had plus the net work over that travel).
        """
        kn.booster_step(
            self.s,
            self.bp,
            float(dt),
            float(motor_torque),
            float(input_force),
            float(hyd_force),
            float(torque_slope),
        )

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
