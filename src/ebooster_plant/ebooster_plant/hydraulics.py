"""Tandem master cylinder, brake lines and the hydraulic control unit (HCU).

Network (gauge pressures, reservoir = 0 Pa), per circuit k (0: FL+RR, 1: FR+RL, X split):

    piston --A y'--> [MC] --USV--> [circuit k] --inlet j--> [wheel j] --outlet j--> [LPA k]
                      |   <-HSV- pump suction      ^  <-check j--                      |
                  ports to reservoir               +------------- pump k <-------------+

* The floating piston makes both MC chambers one pressure node (its spring is neglected), fed by
  the primary piston's displacement A y' once the compensation ports are closed (travel
  ``mc_dead_travel``); below that the ports connect the chambers to the reservoir, and the cup
  seals refill from it when the chambers fall below atmospheric.
* Valves are orifices, Q = C_d A sqrt(2 |dp| / rho) sign(dp), with a laminar region below
  ``laminar_pressure`` so the flow is smooth through zero. USV normally open, HSV closed,
  inlets open, outlets closed: the 12 solenoid valves of the paper's HCU.
* Wheel cylinders follow the PV curve V(p) = v_soft (1 - exp(-p/p_soft)) + p / k_stiff (soft
  while the pads take up clearance, stiff afterwards: the paper's Fig. 3). MC and lines have a
  constant compliance.
* Pumps (one DC motor, two piston pumps) deliver Q_0 (1 - p / p_stall) from their accumulator
  (ABS return to the MC side) or, with the HSV open, from the MC (backup pressure build).
* In backup the USV is closed and acts as the ESC's pressure-limiting valve: it relieves the
  circuit into the MC above ``usv_limit``.

Integration: each step solves the network with linearised backward Euler (orifice conductances
frozen at the previous pressures, pump flows explicit). The network is a tree, so the solve is a
closed-form elimination (wheels -> circuits -> MC), without a matrix.
"""

from __future__ import annotations

import math

from ebooster_plant.params import CIRCUIT_OF_WHEEL, HydraulicParams

_CIRCUIT_WHEELS = ((0, 3), (1, 2))


class PvCurve:
    """Wheel-cylinder pressure-volume relation V(p) and its compliance dV/dp."""

    def __init__(self, v_soft: float, p_soft: float, k_stiff: float) -> None:
        self.v_soft, self.p_soft, self.k = v_soft, p_soft, k_stiff

    def volume(self, p: float) -> float:
        if p <= 0.0:
            return p * self.compliance(0.0)
        return self.v_soft * (1.0 - math.exp(-p / self.p_soft)) + p / self.k

    def compliance(self, p: float) -> float:
        pe = p if p > 0.0 else 0.0
        return self.v_soft / self.p_soft * math.exp(-pe / self.p_soft) + 1.0 / self.k


class Hydraulics:
    def __init__(self, p: HydraulicParams) -> None:
        self.p = p
        self.area = p.piston_area
        k = p.discharge_coefficient * math.sqrt(2.0 / p.fluid_density)
        self._g_usv = k * p.usv_area
        self._g_in = k * p.inlet_area
        self._g_out = k * p.outlet_area
        self._g_chk = k * p.check_area
        self._g_port = k * p.port_area
        front = PvCurve(p.front_pv_soft_volume, p.front_pv_soft_pressure, p.front_pv_stiffness)
        rear = PvCurve(p.rear_pv_soft_volume, p.rear_pv_soft_pressure, p.rear_pv_stiffness)
        self.pv = (front, front, rear, rear)
        self.p_mc = 0.0
        self.p_c = [0.0, 0.0]
        self.p_w = [0.0, 0.0, 0.0, 0.0]
        self.v_lpa = [0.0, 0.0]
        # Valve and pump commands (set by the HCU logic).
        self.inlet_closed = [False] * 4
        self.outlet_open = [False] * 4
        self.usv_closed = [False, False]
        self.hsv_open = [False, False]
        self.usv_limit = [0.0, 0.0]  # relief pressure of a closed USV above the MC [Pa]
        self.pump_on = False
        self.pump_failed = False
        self.valve_stuck_closed = [False] * 4  # inlet valve stuck closed (fault)
        self.throttle_loss = 0.0  # energy dissipated in orifices [J]
        self.pump_work = 0.0  # hydraulic work done by the pumps [J]

    def _g(self, gmax: float, dp: float) -> float:
        """Linearised orifice conductance Q/dp [m^3/(s Pa)] at pressure drop dp."""
        return gmax / math.sqrt(abs(dp) + self.p.laminar_pressure)

    def pump_flow(self, k: int) -> float:
        if not self.pump_on or self.pump_failed:
            return 0.0
        p = self.p
        q = p.pump_flow * max(0.0, 1.0 - self.p_c[k] / p.pump_stall_pressure)
        if self.hsv_open[k]:
            return q
        return q if self.v_lpa[k] > 0.0 else 0.0

    def step(self, dt: float, rod_travel: float, rod_speed: float) -> None:
        p = self.p
        pm0, pc0, pw0 = self.p_mc, self.p_c, self.p_w
        g_lam = p.laminar_pressure
        # Reservoir connection of the MC: open ports below the dead travel, seal refill below 0.
        open_frac = (p.mc_dead_travel - rod_travel) / p.port_close_travel
        open_frac = 0.0 if open_frac < 0.0 else (1.0 if open_frac > 1.0 else open_frac)
        g_port = self._g_port * open_frac / math.sqrt(abs(pm0) + g_lam)
        if pm0 < 0.0:
            g_port += self._g_port / math.sqrt(abs(pm0) + g_lam)
        q_piston = self.area * rod_speed
        a_m = p.mc_compliance / dt
        lhs_m = a_m + g_port
        rhs_m = a_m * pm0 + q_piston
        alpha = [0.0, 0.0]
        beta = [0.0, 0.0]
        g_usv = [0.0, 0.0]
        wheel_coef: list[tuple[float, float, float, float]] = [(0.0, 0.0, 0.0, 0.0)] * 4
        q_pump = [self.pump_flow(0), self.pump_flow(1)]
        q_relief = [0.0, 0.0]
        for k in (0, 1):
            a_c = p.line_compliance / dt
            lhs_c = a_c
            rhs_c = a_c * pc0[k] + q_pump[k]
            if self.usv_closed[k]:
                excess = pc0[k] - pm0 - self.usv_limit[k]
                gu = self._g(self._g_usv, excess) if excess > 0.0 else 0.0
                # Relief flow (c -> m) = gu (p_c - p_m - limit): linear in p_c and p_m.
                q_relief[k] = gu
                g_usv[k] = gu
                rhs_c -= gu * self.usv_limit[k]
            else:
                gu = self._g(self._g_usv, pc0[k] - pm0)
                g_usv[k] = gu
            lhs_c += g_usv[k]
            for j in _CIRCUIT_WHEELS[k]:
                a_w = self.pv[j].compliance(pw0[j]) / dt
                dp = pc0[k] - pw0[j]
                g_in = 0.0
                if not self.inlet_closed[j] and not self.valve_stuck_closed[j]:
                    g_in = self._g(self._g_in, dp)
                if dp < 0.0:
                    g_in += self._g(self._g_chk, dp)  # check valve lets the wheel release
                p_lpa = self.lpa_pressure(k)
                g_out = self._g(self._g_out, pw0[j] - p_lpa) if self.outlet_open[j] else 0.0
                d = a_w + g_in + g_out
                e = (a_w * pw0[j] + g_out * p_lpa) / d
                f = g_in / d
                wheel_coef[j] = (e, f, g_in, g_out)
                lhs_c += g_in * (1.0 - f)
                rhs_c += g_in * e
            # p_c' = alpha + beta p_m'
            alpha[k] = rhs_c / lhs_c
            beta[k] = g_usv[k] / lhs_c
            lhs_m += g_usv[k] * (1.0 - beta[k])
            rhs_m += g_usv[k] * alpha[k]
            if self.hsv_open[k]:
                rhs_m -= q_pump[k]
        if self.usv_closed[0] or self.usv_closed[1]:
            # Relief valves: the limit offset enters the MC balance with the opposite sign.
            for k in (0, 1):
                if self.usv_closed[k]:
                    rhs_m += g_usv[k] * self.usv_limit[k]
        pm = rhs_m / lhs_m
        pc = [alpha[0] + beta[0] * pm, alpha[1] + beta[1] * pm]
        pw = [0.0, 0.0, 0.0, 0.0]
        loss = 0.0
        for j in range(4):
            e, f, g_in, g_out = wheel_coef[j]
            k = CIRCUIT_OF_WHEEL[j]
            pw[j] = e + f * pc[k]
            if g_out:
                p_lpa = self.lpa_pressure(k)
                q_out = g_out * (pw[j] - p_lpa)
                self.v_lpa[k] += q_out * dt
                loss += q_out * (pw[j] - p_lpa) * dt
            dpi = pc[k] - pw[j]
            loss += g_in * dpi * dpi * dt
        for k in (0, 1):
            if q_pump[k] > 0.0:
                if not self.hsv_open[k]:
                    self.v_lpa[k] = max(0.0, self.v_lpa[k] - q_pump[k] * dt)
                self.pump_work += q_pump[k] * pc[k] * dt
            dpu = pc[k] - pm - (self.usv_limit[k] if self.usv_closed[k] else 0.0)
            loss += g_usv[k] * dpu * dpu * dt
        loss += g_port * pm * pm * dt
        self.throttle_loss += loss
        self.p_mc, self.p_c, self.p_w = pm, pc, pw

    def lpa_pressure(self, k: int) -> float:
        p = self.p
        fill = self.v_lpa[k] / p.accumulator_capacity
        if fill <= 1.0:
            return p.accumulator_pressure * (1.0 + fill)
        return p.accumulator_pressure * 2.0 + (fill - 1.0) * 1e8  # accumulator bottomed out

    def wheel_volume(self) -> float:
        return sum(self.pv[j].volume(self.p_w[j]) for j in range(4))

    def static_pressure_travel(self, pressure: float) -> float:
        """Rod travel at which the MC reaches ``pressure`` in equilibrium (valves at rest)."""
        p = self.p
        v = sum(pv.volume(pressure) for pv in self.pv)
        v += (p.mc_compliance + 2.0 * p.line_compliance) * pressure
        return p.mc_dead_travel + v / self.area
