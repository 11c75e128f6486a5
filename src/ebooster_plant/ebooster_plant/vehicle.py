"""Longitudinal vehicle with four wheels, tyres, brakes and a simple powertrain (eq. 8-12).

    m v' = sum F_x,i - F_aero - m g sin(theta)                       (8)
    I_i w_i' = T_drive,i - T_brake,i - r F_x,i - T_roll,i
    T_brake,i = K_b,i max(0, P_i - p_pushout),  K_b = 2 mu r_b A     (10, 11)

Tyre force: magic formula F_x = mu_road F_z sin(C atan(B k - E (B k - atan(B k)))) of the slip
k = (w r - v) / max(|v|, v_floor); normal loads with the static axle split and the load
transfer of the previous step's acceleration. Rolling resistance acts at each wheel,
f_r F_z r tanh(w r / 0.05 m/s). The brake is a dry-friction torque: it can hold a stopped wheel
up to T_brake (standstill hold on a grade). Each wheel is integrated with a linearised implicit
step (the tyre is stiff at low speed), the body explicitly. Front-wheel drive with a first-order
torque lag.
"""

from __future__ import annotations

import math

from ebooster_plant.params import BrakeParams, VehicleParams

G = 9.80665


class Vehicle:
    def __init__(self, p: VehicleParams, b: BrakeParams, speed: float) -> None:
        self.p = p
        self.b = b
        self.kb = tuple(b.factor(i) for i in range(4))
        r = p.wheel_radius
        self.inertia = (p.front_wheel_inertia,) * 2 + (p.rear_wheel_inertia,) * 2
        self.v = speed
        self.x = 0.0
        self.a = 0.0
        self.w = [speed / r] * 4
        self.drive = 0.0
        self.drive_request = 0.0
        self.mu = 1.0
        self.grade = 0.0
        self.fx = [0.0] * 4
        self.tb = [0.0] * 4
        self.slip = [0.0] * 4
        self.brake_loss = 0.0

    def step(self, dt: float, wheel_pressure: list[float]) -> None:
        p, b = self.p, self.b
        r = p.wheel_radius
        cos_t, sin_t = math.cos(self.grade), math.sin(self.grade)
        m = p.mass
        lf = p.cg_to_front
        lr = p.wheelbase - lf
        transfer = m * self.a * p.cg_height / p.wheelbase
        fz_f = max(0.0, 0.5 * (m * G * cos_t * lr / p.wheelbase - transfer))
        fz_r = max(0.0, 0.5 * (m * G * cos_t * lf / p.wheelbase + transfer))
        # Powertrain: first-order lag to the clipped request, split over the front wheels.
        req = min(max(self.drive_request, 0.0), p.drive_torque_max)
        self.drive += dt / p.drive_time_constant * (req - self.drive)
        v = self.v
        den_v = max(abs(v), p.slip_speed_floor)
        bb, cc, ee = p.tyre_b, p.tyre_c, p.tyre_e
        fx_sum = 0.0
        for i in range(4):
            fz = fz_f if i < 2 else fz_r
            w = self.w[i]
            den = max(den_v, abs(w * r))
            k = (w * r - v) / den
            bk = bb * k
            phi = bk - ee * (bk - math.atan(bk))
            fmax = self.mu * fz
            fx = fmax * math.sin(cc * math.atan(phi))
            # d fx / d w for the implicit wheel step (only the stabilising part).
            dphi = bb * (1.0 - ee + ee / (1.0 + bk * bk))
            dfx_dk = fmax * math.cos(cc * math.atan(phi)) * cc / (1.0 + phi * phi) * dphi
            dfx_dw = max(dfx_dk, 0.0) * r / den
            roll = p.rolling_resistance * fz * r
            troll = roll * math.tanh(w * r / 0.05)
            droll = roll * r / 0.05 / math.cosh(min(w * r / 0.05, 50.0)) ** 2
            tdrive = 0.5 * self.drive if i < 2 else 0.0
            inertia = self.inertia[i]
            jac = (r * dfx_dw + droll) / inertia
            f = (tdrive - r * fx - troll) / inertia
            w_free = w + dt * f / (1.0 + dt * jac)
            tb = self.kb[i] * max(0.0, wheel_pressure[i] - b.pushout_pressure)
            dw_brake = dt * tb / inertia / (1.0 + dt * jac)
            if abs(w_free) <= dw_brake:
                w_new = 0.0
                self.tb[i] = (w_free / dw_brake) * tb if dw_brake > 0 else 0.0
            else:
                w_new = w_free - math.copysign(dw_brake, w_free)
                self.tb[i] = math.copysign(tb, w_free)
            self.brake_loss += abs(self.tb[i] * w_new) * dt
            self.w[i] = w_new
            self.fx[i] = fx
            self.slip[i] = -k
            fx_sum += fx
        aero = 0.5 * p.air_density * p.drag_area * v * abs(v)
        acc = (fx_sum - aero - m * G * sin_t) / m
        self.v = v + dt * acc
        self.x += dt * self.v
        self.a = acc
