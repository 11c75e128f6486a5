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
* Nor by the piston: below ``SUCTION_CAVITATION`` the MC holds a cavity (gas and vapour,
  ``gas_volume``) at that pressure, which inflow or the advancing piston fills before the
  liquid is compressed again.
* In backup and hand-back the USV is closed and acts as the ESC's pressure-limiting valve: it
  relieves the circuit into the MC above ``usv_limit``; its check valve (``check_area``, as a
  real USV has in parallel) lets the MC feed the circuit whenever the MC is above it.

Integration: each step solves the network with linearised backward Euler (orifice conductances
frozen at the previous pressures, pump flows explicit). The network is a tree, so the solve is a
closed-form elimination (wheels -> circuits -> MC), without a matrix.

State: the network's state lives in float64/bool numpy arrays (layouts ``kernels.H_*`` and
``kernels.F_*``), the step is ``kernels.hyd_step``. The per-wheel and per-circuit attributes
(``p_w``, ``v_w``, ``p_c``, ``v_lpa``, ``inlet_closed``, ...) are writable numpy VIEWS of them,
so the HCU's item assignments act on the compiled step's state; copy them (``tuple``, ``list``)
to keep a value.
"""

from __future__ import annotations

import math

import numpy as np

from ebooster_plant import kernels as kn
from ebooster_plant.params import HydraulicParams

#: Gauge pressure at which brake fluid outgasses and cavitates in a pump's suction or the MC
#: (about 0.2 bar absolute; its vapour pressure is far lower, dissolved air comes out first)
#: [Pa].
SUCTION_CAVITATION = kn.SUCTION_CAVITATION


class PvCurve:
    """Wheel-cylinder pressure-volume relation V(p) and its compliance dV/dp."""

    def __init__(self, v_soft: float, p_soft: float, k_stiff: float) -> None:
        self.v_soft, self.p_soft, self.k = v_soft, p_soft, k_stiff

    def volume(self, p: float) -> float:
        return float(kn.pv_volume(self.v_soft, self.p_soft, self.k, float(p)))

    def compliance(self, p: float) -> float:
        return float(kn.pv_compliance(self.v_soft, self.p_soft, self.k, float(p)))

    def pressure(self, v: float, guess: float) -> float:
        """Inverse of ``volume``: the pressure at which the caliper holds ``v`` [Pa].

        Newton from ``guess`` (the linearised step's pressure, already close); V(p) is
        increasing and concave for p > 0, linear below, so a few iterations suffice (a step
        that would leave the positive branch is halved instead).
        """
        return float(kn.pv_pressure(self.v_soft, self.p_soft, self.k, float(v), float(guess)))

    def energy(self, p: float) -> float:
        """Work stored in the caliper, the integral of p dV from 0 to ``p`` [J].

        For p > 0: v_soft p_soft (1 - (1 + p/p_soft) exp(-p/p_soft)) + p^2 / (2 k_stiff).
        """
        if p <= 0.0:
            return 0.5 * self.compliance(0.0) * p * p
        x = p / self.p_soft
        return self.v_soft * self.p_soft * (1.0 - (1.0 + x) * math.exp(-x)) + 0.5 * p * p / self.k


class Hydraulics:
    """MC, lines, HCU valves and pumps, calipers; see the module docstring."""

    p_mc = kn.FloatSlot("s", kn.H_PMC, "master-cylinder pressure [Pa]")
    p_c = kn.view("_p_c", "circuit (HCU side of the USVs) pressures [Pa]")
    p_w = kn.view("_p_w", "wheel-cylinder pressures [Pa]")
    v_w = kn.view("_v_w", "caliper fluid volumes [m^3], the wheels' state")
    v_lpa = kn.view("_v_lpa", "fluid in the low-pressure accumulators [m^3]")
    usv_limit = kn.view("_usv_limit", "relief pressure of a closed USV above the MC [Pa]")
    throttle_loss = kn.FloatSlot("s", kn.H_THROTTLE, "energy dissipated in orifices [J]")
    pump_work = kn.FloatSlot(
        "s", kn.H_PUMP_WORK, "work of the pumps, Q (p_out - p_suction) dt [J]"
    )
    reservoir_volume = kn.FloatSlot(
        "s", kn.H_RESERVOIR, "net fluid returned to the reservoir [m^3]"
    )
    gas_volume = kn.FloatSlot(
        "s", kn.H_GAS, "cavity in the MC where it is held at SUCTION_CAVITATION [m^3]"
    )
    # Valve and pump commands (set by the HCU logic) and faults.
    inlet_closed = kn.view("_inlet_closed", "inlet valves closed (HOLD, DUMP)")
    outlet_open = kn.view("_outlet_open", "outlet valves open (DUMP)")
    usv_closed = kn.view("_usv_closed", "USVs closed (backup)")
    hsv_open = kn.view("_hsv_open", "HSVs open (pump suction from the MC)")
    valve_stuck_closed = kn.view("_valve_stuck_closed", "inlet valve stuck closed (fault)")
    pump_on = kn.FlagSlot("f", kn.F_PUMP_ON, "return pumps running")
    pump_failed = kn.FlagSlot("f", kn.F_PUMP_FAILED, "return pumps dead (fault)")

    def __init__(self, p: HydraulicParams) -> None:
        self.p = p
        self.area = p.piston_area
        k = p.discharge_coefficient * math.sqrt(2.0 / p.fluid_density)
        front = PvCurve(p.front_pv_soft_volume, p.front_pv_soft_pressure, p.front_pv_stiffness)
        rear = PvCurve(p.rear_pv_soft_volume, p.rear_pv_soft_pressure, p.rear_pv_stiffness)
        self.pv = (front, front, rear, rear)
        hp = self.hp = np.zeros(kn.HP_N)
        hp[kn.HP_AREA] = self.area
        hp[kn.HP_G_USV], hp[kn.HP_G_IN] = k * p.usv_area, k * p.inlet_area
        hp[kn.HP_G_OUT], hp[kn.HP_G_CHK] = k * p.outlet_area, k * p.check_area
        hp[kn.HP_G_PORT], hp[kn.HP_LAMINAR] = k * p.port_area, p.laminar_pressure
        hp[kn.HP_DEAD_TRAVEL], hp[kn.HP_PORT_CLOSE] = p.mc_dead_travel, p.port_close_travel
        hp[kn.HP_MC_COMPLIANCE], hp[kn.HP_LINE_COMPLIANCE] = p.mc_compliance, p.line_compliance
        hp[kn.HP_PUMP_FLOW], hp[kn.HP_PUMP_STALL] = p.pump_flow, p.pump_stall_pressure
        hp[kn.HP_ACC_CAPACITY] = p.accumulator_capacity
        hp[kn.HP_ACC_PRESSURE] = p.accumulator_pressure
        for j, pv in enumerate(self.pv):
            hp[kn.HP_PV + 3 * j : kn.HP_PV + 3 * j + 3] = (pv.v_soft, pv.p_soft, pv.k)
        self.s = np.zeros(kn.H_N)
        self.f = np.zeros(kn.F_N, dtype=np.bool_)
        self.work = np.zeros(kn.HW_N)  # the step's scratch (kernels.hyd_step)
        # the per-wheel / per-circuit attributes: views into s and f
        self._p_c = self.s[kn.H_PC : kn.H_PC + 2]
        self._p_w = self.s[kn.H_PW : kn.H_PW + 4]
        self._v_w = self.s[kn.H_VW : kn.H_VW + 4]
        self._v_lpa = self.s[kn.H_VLPA : kn.H_VLPA + 2]
        self._usv_limit = self.s[kn.H_USV_LIMIT : kn.H_USV_LIMIT + 2]
        self._inlet_closed = self.f[kn.F_INLET_CLOSED : kn.F_INLET_CLOSED + 4]
        self._outlet_open = self.f[kn.F_OUTLET_OPEN : kn.F_OUTLET_OPEN + 4]
        self._usv_closed = self.f[kn.F_USV_CLOSED : kn.F_USV_CLOSED + 2]
        self._hsv_open = self.f[kn.F_HSV_OPEN : kn.F_HSV_OPEN + 2]
        self._valve_stuck_closed = self.f[kn.F_STUCK_CLOSED : kn.F_STUCK_CLOSED + 4]

    def pump_flow(self, k: int) -> float:
        """Delivery of pump ``k`` [m^3/s]: Q_0 (1 - p_c / p_stall), from the accumulator while
        it holds fluid, or through the MC with the HSV open: below atmospheric the pump's
        chambers fill less and less as the suction nears outgassing, and not at all beyond it
        (volumetric efficiency 1 - (p / p_cav)^2, an estimate)."""
        return float(kn.pump_flow(self.s, self.f, self.hp, int(k)))

    def step(self, dt: float, rod_travel: float, rod_speed: float) -> None:
        """Advance the network by ``dt`` (kernels.hyd_step).

        Linearised backward Euler with orifice conductances at the previous pressures, pumps
        explicit (limited to the accumulator's contents), the accumulator pressure frozen
        within the step. Calipers integrate their VOLUME, the flow the linear solve let through
        (compliance at the old pressure), and read the pressure back from the PV curve, so no
        fluid is made or lost however fast the pressure moves along it. Energy: a volume Q dt
        moved in a step between two nodes whose pressures went from p to p' dissipates Q dt
        (mean upstream - mean downstream pressure), the mean over the step of each node; that
        closes the nodes' energy (a node of compliance C takes (p + p')/2 C (p' - p)), where
        the end-of-step pressures alone would miss the loss of a valve that equalises two
        nodes within one step. A relieving USV drops the whole p_c - p_m; pump work is
        Q (p_out - p_suction).
        """
        kn.hyd_step(
            self.s, self.f, self.hp, self.work, float(dt), float(rod_travel), float(rod_speed)
        )

    def lpa_pressure(self, k: int) -> float:
        return float(kn.lpa_pressure(self.s, self.hp, int(k)))

    def lpa_energy(self, k: int) -> float:
        """Energy stored in accumulator ``k``, the integral of p_lpa dV [J]."""
        p = self.p
        v, cap, p0 = float(self.v_lpa[k]), p.accumulator_capacity, p.accumulator_pressure
        if v <= cap:
            return p0 * (v + 0.5 * v * v / cap)
        over = v - cap
        return p0 * 1.5 * cap + 2.0 * p0 * over + 0.5e8 * over * over / cap

    def stored_energy(self) -> float:
        """Pressure energy in MC, lines and calipers (their compliances and PV curves) [J]."""
        p = self.p
        e = 0.5 * p.mc_compliance * self.p_mc * self.p_mc
        pc0, pc1 = float(self.p_c[0]), float(self.p_c[1])
        e += 0.5 * p.line_compliance * (pc0**2 + pc1**2)
        return e + sum(self.pv[j].energy(float(self.p_w[j])) for j in range(4))

    def wheel_volume(self) -> float:
        """Fluid in the four calipers [m^3]."""
        return float(sum(self.v_w.tolist()))

    def static_pressure_travel(self, pressure: float) -> float:
        """Rod travel at which the MC reaches ``pressure`` in equilibrium (valves at rest)."""
        p = self.p
        v = sum(pv.volume(pressure) for pv in self.pv)
        v += (p.mc_compliance + 2.0 * p.line_compliance) * pressure
        return p.mc_dead_travel + v / self.area
