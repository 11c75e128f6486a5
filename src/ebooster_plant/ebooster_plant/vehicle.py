"""Longitudinal vehicle with four wheels, tyres, brakes and a simple powertrain (eq. 8-12).

    m v' = sum F_x,i - F_aero - m g sin(theta)                       (8)
    I_i w_i' = T_drive,i - T_brake,i - r F_x,i - T_roll,i
    T_brake,i = K_b,i max(0, P_i - p_pushout),  K_b = 2 mu r_b A     (10, 11)

Tyre force: magic formula F_x = mu_road F_z sin(C atan(B k - E (B k - atan(B k)))) of the slip
k = (w r - v) / max(|v|, v_floor); normal loads with the static axle split and the load
transfer of the previous step's acceleration. Rolling resistance acts at each wheel,
f_r F_z r tanh(w r / 0.05 m/s). The brake is a dry-friction torque: it can hold a stopped wheel
up to T_brake (standstill hold on a grade). The wheels and the body are integrated with
linearised implicit steps (the tyre is stiff at low speed: d F_x / d v ~ B C mu F_z / v_floor).
Front-wheel drive with a first-order torque lag.
"""

from __future__ import annotations

import numpy as np

from ebooster_plant import kernels as kn
from ebooster_plant.params import BrakeParams, VehicleParams

G = 9.80665


class Vehicle:
    """Car body, wheels, tyres and brakes. State in the float64 array ``s`` (layout
    ``kernels.V_*``); ``w``, ``fx``, ``tb``, ``slip`` are writable numpy views of it (copy them
    to keep a value). The step is ``kernels.vehicle_step``."""

    v = kn.FloatSlot("s", kn.V_V, "body speed [m/s]")
    x = kn.FloatSlot("s", kn.V_X, "travelled distance [m]")
    a = kn.FloatSlot("s", kn.V_A, "body acceleration of the last step [m/s^2]")
    drive = kn.FloatSlot("s", kn.V_DRIVE, "powertrain torque at the front axle [N m]")
    drive_request = kn.FloatSlot("s", kn.V_DRIVE_REQ, "powertrain torque request [N m]")
    mu = kn.FloatSlot("s", kn.V_MU, "road friction coefficient [-]")
    grade = kn.FloatSlot("s", kn.V_GRADE, "road grade [rad], + uphill")
    brake_loss = kn.FloatSlot("s", kn.V_BRAKE_LOSS, "energy dissipated by the pads [J]")
    w = kn.view("_w", "wheel speeds [rad/s]")
    fx = kn.view("_fx", "tyre forces [N]")
    tb = kn.view("_tb", "brake torques [N m]")
    slip = kn.view("_slip", "tyre slip (v - w r) / max(|v|, v_floor) [-]")

    def __init__(self, p: VehicleParams, b: BrakeParams, speed: float) -> None:
        self.p = p
        self.b = b
        self.kb = tuple(b.factor(i) for i in range(4))
        r = p.wheel_radius
        self.inertia = (p.front_wheel_inertia,) * 2 + (p.rear_wheel_inertia,) * 2
        vp = self.vp = np.zeros(kn.VP_N)
        vp[kn.VP_MASS], vp[kn.VP_CG_FRONT] = p.mass, p.cg_to_front
        vp[kn.VP_WHEELBASE], vp[kn.VP_CG_HEIGHT] = p.wheelbase, p.cg_height
        vp[kn.VP_DRIVE_MAX], vp[kn.VP_DRIVE_TAU] = p.drive_torque_max, p.drive_time_constant
        vp[kn.VP_SLIP_FLOOR], vp[kn.VP_TYRE_B] = p.slip_speed_floor, p.tyre_b
        vp[kn.VP_TYRE_C], vp[kn.VP_TYRE_E] = p.tyre_c, p.tyre_e
        vp[kn.VP_ROLLING], vp[kn.VP_RADIUS] = p.rolling_resistance, r
        vp[kn.VP_AIR_DENSITY], vp[kn.VP_DRAG_AREA] = p.air_density, p.drag_area
        vp[kn.VP_PUSHOUT], vp[kn.VP_G] = b.pushout_pressure, G
        vp[kn.VP_KB : kn.VP_KB + 4] = self.kb
        vp[kn.VP_INERTIA : kn.VP_INERTIA + 4] = self.inertia
        self.s = np.zeros(kn.V_N)
        self._w = self.s[kn.V_W : kn.V_W + 4]
        self._fx = self.s[kn.V_FX : kn.V_FX + 4]
        self._tb = self.s[kn.V_TB : kn.V_TB + 4]
        self._slip = self.s[kn.V_SLIP : kn.V_SLIP + 4]
        self.v = speed
        self._w[:] = speed / r
        self.mu = 1.0

    def step(self, dt: float, wheel_pressure: list[float]) -> None:
        """Advance by ``dt`` with the wheel-cylinder pressures ``wheel_pressure`` [Pa].

        Normal loads: static axle split plus the load transfer of the last step's acceleration;
        powertrain: first-order lag to the clipped request, split over the front wheels; the
        implicit wheel step uses d fx / d w (only its stabilising part); the brake holds a
        stopped wheel up to T_brake (dry friction).
        """
        pw = np.asarray(wheel_pressure, dtype=np.float64)
        if pw.shape != (4,):  # the kernel does not bounds-check
            raise ValueError(f"wheel_pressure: expected 4 values, got shape {pw.shape}")
        kn.vehicle_step(self.s, self.vp, float(dt), pw)
