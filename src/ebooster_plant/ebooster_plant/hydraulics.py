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
  (ABS return to the MC side) or, with the HSV open, from the MC (backup pressure build); in
  the latter their delivery falls as the suction drops below atmospheric, to zero where the
  fluid cavitates (``SUCTION_CAVITATION``), so the MC cannot be pulled below it.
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
#: Gauge pressure at which brake fluid outgasses and cavitates in a pump's suction (about
#: 0.2 bar absolute; its vapour pressure is far lower, dissolved air comes out first) [Pa].
SUCTION_CAVITATION = -0.8e5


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

    def pressure(self, v: float, guess: float) -> float:
        """Inverse of ``volume``: the pressure at which the caliper holds ``v`` [Pa].

        Newton from ``guess`` (the linearised step's pressure, already close); V(p) is
        increasing and concave for p > 0, linear below, so a few iterations suffice.
        """
        c0 = self.compliance(0.0)
        if v <= 0.0:
            return v / c0
        p = guess if guess > 0.0 else v / c0
        for _ in range(8):
            dp = (self.volume(p) - v) / self.compliance(p)
            p -= dp
            if p <= 0.0:
                p = 0.5 * (p + dp)  # stay in the branch the volume belongs to
            if abs(dp) < 1e-3:
                break
        return p

    def energy(self, p: float) -> float:
        """Work stored in the caliper, the integral of p dV from 0 to ``p`` [J].

        For p > 0: v_soft p_soft (1 - (1 + p/p_soft) exp(-p/p_soft)) + p^2 / (2 k_stiff).
        """
        if p <= 0.0:
            return 0.5 * self.compliance(0.0) * p * p
        x = p / self.p_soft
        return self.v_soft * self.p_soft * (1.0 - (1.0 + x) * math.exp(-x)) + 0.5 * p * p / self.k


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
        self.v_w = [0.0, 0.0, 0.0, 0.0]  # caliper fluid volumes [m^3], the wheels' state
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
        self.pump_work = 0.0  # work of the pumps, Q (p_out - p_suction) dt [J]
        self.reservoir_volume = 0.0  # net fluid volume returned to the reservoir [m^3]

    def _g(self, gmax: float, dp: float) -> float:
        """Linearised orifice conductance Q/dp [m^3/(s Pa)] at pressure drop dp."""
        return gmax / math.sqrt(abs(dp) + self.p.laminar_pressure)

    def pump_flow(self, k: int) -> float:
        if not self.pump_on or self.pump_failed:
            return 0.0
        p = self.p
        q = p.pump_flow * max(0.0, 1.0 - self.p_c[k] / p.pump_stall_pressure)
        if self.hsv_open[k]:
            # Sucking through the MC from the reservoir: below atmospheric the pump's chambers
            # fill less and less as the suction nears outgassing, and not at all beyond it
            # (volumetric efficiency 1 - (p / p_cav)^2, an estimate).
            if self.p_mc < 0.0:
                x = self.p_mc / SUCTION_CAVITATION
                q *= max(0.0, 1.0 - x * x)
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
        p_lpa = [self.lpa_pressure(0), self.lpa_pressure(1)]  # explicit within the step
        for k in (0, 1):
            if not self.hsv_open[k]:
                # The pump cannot deliver more than its accumulator holds (volume balance).
                q_pump[k] = min(q_pump[k], self.v_lpa[k] / dt)
        for k in (0, 1):
            a_c = p.line_compliance / dt
            lhs_c = a_c
            rhs_c = a_c * pc0[k] + q_pump[k]
            if self.usv_closed[k]:
                excess = pc0[k] - pm0 - self.usv_limit[k]
                gu = self._g(self._g_usv, excess) if excess > 0.0 else 0.0
                # Relief flow (c -> m) = gu (p_c - p_m - limit): linear in p_c and p_m; its
                # constant part, -gu limit, leaves the circuit balance as +gu limit on the right.
                g_usv[k] = gu
                rhs_c += gu * self.usv_limit[k]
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
                pl = p_lpa[k]
                g_out = self._g(self._g_out, pw0[j] - pl) if self.outlet_open[j] else 0.0
                d = a_w + g_in + g_out
                e = (a_w * pw0[j] + g_out * pl) / d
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
            # Relief valves: the MC receives gu (p_c - p_m - limit); p_c = alpha + beta p_m
            # carries +gu limit / lhs_c in alpha, and the offset itself enters with -gu limit.
            for k in (0, 1):
                if self.usv_closed[k]:
                    rhs_m -= g_usv[k] * self.usv_limit[k]
        pm = rhs_m / lhs_m
        pc = [alpha[0] + beta[0] * pm, alpha[1] + beta[1] * pm]
        pw = [0.0, 0.0, 0.0, 0.0]
        q_in = [0.0, 0.0, 0.0, 0.0]  # inlet + check valve, circuit -> wheel [m^3/s]
        q_out = [0.0, 0.0, 0.0, 0.0]  # outlet valve, wheel -> LPA [m^3/s]
        for j in range(4):
            e, f, g_in, g_out = wheel_coef[j]
            k = CIRCUIT_OF_WHEEL[j]
            pw[j] = e + f * pc[k]
            q_in[j] = g_in * (pc[k] - pw[j])
            q_out[j] = g_out * (pw[j] - p_lpa[k])
            self.v_lpa[k] += q_out[j] * dt
            # Volume is the caliper's state: it takes exactly the flow the linear solve let
            # through (compliance at the old pressure), and the pressure is read back from the
            # PV curve, so no fluid is made or lost however fast the pressure moves along it.
            self.v_w[j] += (q_in[j] - q_out[j]) * dt
            pw[j] = self.pv[j].pressure(self.v_w[j], pw[j])
        q_usv = [0.0, 0.0]  # circuit -> MC through the USV (open, or relieving) [m^3/s]
        for k in (0, 1):
            limit = self.usv_limit[k] if self.usv_closed[k] else 0.0
            q_usv[k] = g_usv[k] * (pc[k] - pm - limit)
            if q_pump[k] > 0.0 and not self.hsv_open[k]:
                self.v_lpa[k] = max(0.0, self.v_lpa[k] - q_pump[k] * dt)
        q_port = g_port * pm  # MC -> reservoir [m^3/s]
        self.reservoir_volume += q_port * dt
        # Energy: a volume Q dt moved in a step between two nodes whose pressures went from p
        # to p' dissipates Q dt (mean upstream - mean downstream pressure), the mean over the
        # step of each node. That is what closes the nodes' energy (a node of compliance C
        # takes (p + p')/2 C (p' - p) = C/2 (p'^2 - p^2)); the implicit end-of-step pressures
        # alone would miss the loss of a valve that equalises two nodes within one step.
        mm = 0.5 * (pm0 + pm)
        mc = (0.5 * (pc0[0] + pc[0]), 0.5 * (pc0[1] + pc[1]))
        ml = (0.5 * (p_lpa[0] + self.lpa_pressure(0)), 0.5 * (p_lpa[1] + self.lpa_pressure(1)))
        loss = q_port * mm
        for j in range(4):
            k = CIRCUIT_OF_WHEEL[j]
            mw = 0.5 * (pw0[j] + pw[j])
            loss += q_in[j] * (mc[k] - mw) + q_out[j] * (mw - ml[k])
        for k in (0, 1):
            loss += q_usv[k] * (mc[k] - mm)  # a relieving USV drops the whole p_c - p_m
            if q_pump[k] > 0.0:
                suction = mm if self.hsv_open[k] else ml[k]
                self.pump_work += q_pump[k] * (mc[k] - suction) * dt
        self.throttle_loss += loss * dt
        self.p_mc, self.p_c, self.p_w = pm, pc, pw

    def lpa_pressure(self, k: int) -> float:
        p = self.p
        fill = self.v_lpa[k] / p.accumulator_capacity
        if fill <= 1.0:
            return p.accumulator_pressure * (1.0 + fill)
        return p.accumulator_pressure * 2.0 + (fill - 1.0) * 1e8  # accumulator bottomed out

    def lpa_energy(self, k: int) -> float:
        """Energy stored in accumulator ``k``, the integral of p_lpa dV [J]."""
        p = self.p
        v, cap, p0 = self.v_lpa[k], p.accumulator_capacity, p.accumulator_pressure
        if v <= cap:
            return p0 * (v + 0.5 * v * v / cap)
        over = v - cap
        return p0 * 1.5 * cap + 2.0 * p0 * over + 0.5e8 * over * over / cap

    def stored_energy(self) -> float:
        """Pressure energy in MC, lines and calipers (their compliances and PV curves) [J]."""
        p = self.p
        e = 0.5 * p.mc_compliance * self.p_mc * self.p_mc
        e += 0.5 * p.line_compliance * (self.p_c[0] ** 2 + self.p_c[1] ** 2)
        return e + sum(self.pv[j].energy(self.p_w[j]) for j in range(4))

    def wheel_volume(self) -> float:
        """Fluid in the four calipers [m^3]."""
        return sum(self.v_w)

    def static_pressure_travel(self, pressure: float) -> float:
        """Rod travel at which the MC reaches ``pressure`` in equilibrium (valves at rest)."""
        p = self.p
        v = sum(pv.volume(pressure) for pv in self.pv)
        v += (p.mc_compliance + 2.0 * p.line_compliance) * pressure
        return p.mc_dead_travel + v / self.area
