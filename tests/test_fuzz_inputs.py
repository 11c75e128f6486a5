"""Fuzzed inputs (hypothesis): random message streams on each input topic through the ROS-free
cores the nodes run them through, interleaved with the nodes' other inputs and steps.

Topics and cores: /ebooster/decel_cmd and /ebooster/accel_cmd (``BrakeRequestManager.submit``,
``inverse_model.decel_from_accel``, then its 100 Hz ``step``), /ebooster/pressure_target
(``cascade.target_rejection``, then ``monitor.supervised_step``), /ebooster/state
(``cascade.sample_dt`` and ``supervised_step``), /ebooster/motor_cmd
(``ebooster_plant.inputs.motor_command_rejection``, then the plant core). Values: NaN, +-inf,
extremes, boundaries and plausible ones; stamps: zero, past, stale, future, negative,
non-finite, backwards, jumps; wrong frames, sources and modes; floods (a message repeated
many times between two steps) and random interleavings with the other inputs.

Asserted on every message: no exception; a refusal names a reason the node counts
(``rejected_commands.<reason>``, ``rejected_target.<reason>``, ``MOTOR_CMD_KEYS``) and the
message does break that rule, and a message that breaks none is taken; on every step the
brake stays inside the envelope the accepted requests define (the jerk-limited deceleration
never above the strongest accepted request, the target pressure never above what that
request can ask for, nothing without one; the controller's current finite within its limit,
zero on a broken sample, the rod never sent past the travel the largest accepted target needs
plus the pressure loop's trim, but where it already is; the drive runs only the last
accepted command).

Budget: the suite's profile (``suite``, tests/conftest.py) runs 200 streams of at least
``STREAM`` messages per test, so every topic gets >= 10 000 messages per run (each test
asserts its count), derandomized (the same streams on every run): ~60 s for the file.
``python -m pytest tests/test_fuzz_inputs.py --hypothesis-profile=campaign`` runs 10 000
random streams per topic (0.5-1 M messages each, minutes). A failing stream hypothesis finds
is kept below as an ``@example`` (the regression cases).
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

from hypothesis import example, given
from hypothesis import strategies as st

from conftest import CONFIG, make_scenario
from ebooster_common import paramspec
from ebooster_control.cascade import (
    MODE_BLENDED,
    MODE_FAULT,
    MODE_PASSIVE,
    TARGET_REJECT_REASONS,
    ControllerInput,
    PressureController,
    sample_dt,
    target_rejection,
)
from ebooster_control.cascade_kernel import SENSOR_LIMIT
from ebooster_control.inverse_model import (
    REJECT_REASONS,
    BrakeRequestManager,
    G,
    decel_from_accel,
)
from ebooster_control.monitor import Fault, MonitorConfig, PlausibilityMonitor, supervised_step
from ebooster_plant.inputs import MOTOR_CMD_KEYS, motor_command_rejection
from ebooster_plant.plant import Plant

MESSAGES = 10_000  # per topic and run, at least
STREAM = 50  # messages per stream, at least (the suite's profile runs 200 streams)
NOW = 1.77e9  # [s] the lockstep epoch (2026): stamps carry its rounding
INTERESTING = [0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e308, -1e308, 10.0, 10.000001, 1e9]
NASTY = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, *INTERESTING]),
)


def values(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Mostly plausible values in [lo, hi], often anything at all."""
    return st.one_of(st.floats(lo, hi), NASTY)


# --- /ebooster/decel_cmd and /ebooster/accel_cmd -> the inverse model -------------------------
# A stamp relative to now [s], or an absolute one (zero stamp: None; negative; non-finite).
STAMPS = st.one_of(
    st.none(),
    st.floats(-0.7, 0.3).map(lambda d: ("rel", d)),
    st.sampled_from([("rel", -0.5), ("rel", 0.1), ("rel", -0.5000001), ("rel", 0.1000001)]),
    st.sampled_from([("abs", -1.0), ("abs", -1e9), ("abs", 0.5), ("abs", math.nan)]),
    st.sampled_from([("abs", math.inf), ("abs", -math.inf), ("abs", 1e30)]),
)
FRAMES = st.sampled_from(["", "base_link", "map", "odom", "BASE_LINK", "base_link ", "\x00"])
SOURCE_IDS = st.sampled_from(["acc", "aeb", "external", "cli", "", "intruder", "*", "acc,aeb"])
DECEL = st.fixed_dictionaries(
    {
        "kind": st.just("decel"),
        "decel": values(-1.0, 12.0),
        "stamp": STAMPS,
        "source": st.one_of(st.integers(0, 2), st.integers(0, 255)),
        "source_id": SOURCE_IDS,
        "jerk": st.one_of(st.none(), values(-1.0, 100.0)),
        "frame": FRAMES,
        "repeat": st.one_of(st.just(1), st.integers(1, 30)),  # a flood between two steps
    }
)
ACCEL = st.fixed_dictionaries(
    {"kind": st.just("accel"), "accel": values(-12.0, 5.0), "stamp": STAMPS, "frame": FRAMES}
)
VEHICLE = st.fixed_dictionaries(
    {
        "kind": st.just("vehicle"),
        "speed": values(0.0, 40.0),
        "grade": values(-0.3, 0.3),
        "accel": values(-12.0, 5.0),
        "wheels": st.lists(values(0.0, 130.0), max_size=4),
        "torque": values(-500.0, 3000.0),
    }
)
INVERSE_OPS = st.one_of(
    DECEL,
    ACCEL,
    VEHICLE,
    st.fixed_dictionaries({"kind": st.just("booster"), "own": st.booleans()}),
    st.fixed_dictionaries({"kind": st.just("step"), "n": st.integers(1, 10)}),
)


def violations(
    m: BrakeRequestManager, now: float, stamp: float | None, decel: float, op: dict[str, Any]
) -> set[str]:
    """Every rule of the request gate this message breaks (inverse_model.REJECT_REASONS)."""
    a = m.p.arbitration
    jerk = op.get("jerk")
    bad = set()
    if op.get("source", 0) not in (0, 1, 2):
        bad.add("source")
    if not m.allowed(op.get("source_id", "accel_cmd")):
        bad.add("allow_list")
    if op["frame"] not in ("", "base_link"):
        bad.add("frame")
    if not math.isfinite(decel) or (stamp is not None and not math.isfinite(stamp)):
        bad.add("non_finite")
    if math.isfinite(decel) and not 0.0 <= decel <= a.max_deceleration:
        bad.add("range")
    if jerk is not None and not (math.isfinite(jerk) and jerk > 0.0):
        bad.add("jerk")
    if stamp is not None and math.isfinite(stamp):
        if now - stamp > a.max_age:
            bad.add("stale")
        if stamp - now > a.max_future:
            bad.add("future")
    return bad


def pressure_envelope(m: BrakeRequestManager, decel: float) -> float:
    """The largest target [Pa] a request of ``decel`` [m/s^2] can ask for: eq. 12 with the
    full feedback correction, the steepest downhill, the lowest effectiveness; or the hold."""
    v, p = m.p.vehicle, m.p
    need = v.mass * v.rotating_mass_factor * (decel + p.feedback.max_correction) + v.mass * G
    kb = 2.0 * (v.front_brake_factor + v.rear_brake_factor) * p.estimation.min_effectiveness
    top = v.pushout_pressure + need * v.wheel_radius / kb
    return max(top, p.arbitration.hold_pressure) * (1.0 + 1e-9)


def run_inverse_stream(inv_params: Any, ops: list[dict[str, Any]], counted: Counter[str]) -> None:
    m = BrakeRequestManager(inv_params)
    now = NOW
    strongest = -math.inf  # the strongest accepted request so far [m/s^2]
    for op in ops:
        kind = op["kind"]
        if kind in ("decel", "accel"):
            s = op["stamp"]
            stamp = None if s is None else (now + s[1] if s[0] == "rel" else s[1])
            if kind == "decel":
                decel, src, sid, jerk = op["decel"], op["source"], op["source_id"], op["jerk"]
            else:
                decel, src, sid, jerk = decel_from_accel(op["accel"]), 0, "accel_cmd", None
            bad = violations(m, now, stamp, decel, op)
            for _ in range(op.get("repeat", 1)):
                counted["messages"] += 1
                why = m.submit(now, stamp, decel, src, sid, jerk, op["frame"])
                if why is None:
                    assert not bad, (op, bad)
                    strongest = max(strongest, decel)
                else:
                    assert why.reason in REJECT_REASONS and why.reason in bad, (op, why, bad)
                    assert why.text
                    counted[f"rejected_commands.{why.reason}"] += 1
        elif kind == "vehicle":
            m.set_vehicle(op["speed"], op["grade"], op["accel"], 0.01, tuple(op["wheels"]),
                          op["torque"])  # fmt: skip
        elif kind == "booster":
            m.set_booster(op["own"])
        else:
            for _ in range(op["n"]):
                now += 0.01
                out = m.step(now, 0.01)
                assert math.isfinite(out.pressure) and out.pressure >= 0.0, out
                if strongest == -math.inf:
                    assert out.pressure == 0.0 and out.deceleration_request == 0.0, out
                else:
                    assert out.deceleration_request <= strongest + 1e-9, (out, strongest)
                    assert out.pressure <= pressure_envelope(m, strongest), (out, strongest)


INVERSE_STREAMS = st.lists(INVERSE_OPS, min_size=STREAM, max_size=2 * STREAM)


def test_decel_and_accel_streams_stay_in_the_envelope(inv_params: Any) -> None:
    counted: Counter[str] = Counter()

    @given(ops=INVERSE_STREAMS)
    # Found by this test: an accel_cmd of +inf was taken as "no braking" (a deceleration of
    # 0) instead of refused as non-finite.
    @example(
        ops=[{"kind": "accel", "accel": math.inf, "stamp": None, "frame": ""}]
        + [{"kind": "step", "n": 1}] * STREAM
    )
    # Found by this test: released (no request ever taken) on a downhill grade, the target
    # was eq. 12's pressure that holds the car's speed against the slope (mode RELEASE).
    @example(
        ops=[{"kind": "vehicle", "speed": 10.0, "grade": -0.1, "accel": 0.0, "wheels": [],
              "torque": 0.0}]
        + [{"kind": "step", "n": 1}] * STREAM
    )  # fmt: skip
    def check(ops: list[dict[str, Any]]) -> None:
        run_inverse_stream(inv_params, ops, counted)

    check()
    assert counted["messages"] >= MESSAGES, counted
    assert all(counted[f"rejected_commands.{r}"] > 0 for r in REJECT_REASONS), counted


# --- /ebooster/pressure_target and /ebooster/state -> the pressure controller ----------------
TARGET = st.fixed_dictionaries(
    {
        "kind": st.just("target"),
        "pressure": values(-1e5, 2.5e7),
        "mode": st.one_of(st.integers(0, 3), st.integers(0, 255)),
        "repeat": st.one_of(st.just(1), st.integers(1, 20)),
    }
)


def booster_sample(healthy: bool) -> st.SearchStrategy[dict[str, Any]]:
    """A /ebooster/state sample: plausible sensors (``healthy``) or anything, with a stamp
    step [ns] that is nominal, zero, backwards, a jump, or lands on a negative / zero stamp."""
    v = st.floats if healthy else values
    return st.fixed_dictionaries(
        {
            "kind": st.just("state"),
            "mc_pressure": v(0.0, 2e7),
            "motor_angle": v(0.0, 80.0),
            "motor_speed": v(-330.0, 330.0),
            "pedal_travel": v(0.0, 0.05),
            "rod_travel": v(0.0, 0.025),
            "current_q": v(-90.0, 90.0),
            "abs_active": st.booleans(),
            "drive_state": st.sampled_from([0, 0, 0, 1, 2]) if healthy else st.integers(0, 255),
            "step_ns": st.one_of(
                st.just(1_000_000),
                st.sampled_from([0, -1_000_000, 50_000_000, 50_000_001, 10**12]),
                st.sampled_from(["zero", "negative"]),
                st.integers(-(10**10), 10**10),
            ),
        }
    )


HEALTHY_SAMPLE = {
    "kind": "state",
    "mc_pressure": 3e6,
    "motor_angle": 31.4,
    "motor_speed": 0.0,
    "pedal_travel": 0.0,
    "rod_travel": 0.01,
    "current_q": 20.0,
    "abs_active": False,
    "drive_state": 0,
    "step_ns": 1_000_000,
}
# Each state sample, with the targets that came before it (none, one, a flood).
CONTROLLER_STREAMS = st.lists(
    st.tuples(
        st.one_of(st.none(), TARGET), st.one_of(booster_sample(True), booster_sample(False))
    ),
    min_size=STREAM,
    max_size=2 * STREAM,
).map(lambda pairs: [op for pair in pairs for op in pair if op is not None])


def run_controller_stream(
    ctrl_params: Any, mon_params: Any, ops: list[dict[str, Any]], counted: Counter[str]
) -> None:
    ctrl = PressureController(ctrl_params)
    mon = PlausibilityMonitor(mon_params, ctrl_params.nominal)
    lim = ctrl_params.limits
    target, mode = 0.0, 0
    largest = 0.0  # the largest accepted target, clamped as the controller clamps it [Pa]
    far = 0.0  # the farthest finite travel a sample gave (rod sensor or motor angle) [m]
    t_ns = round(NOW * 1e9)
    last_ns: int | None = None
    for op in ops:
        if op["kind"] == "target":
            for _ in range(op["repeat"]):
                counted["targets"] += 1
                why = target_rejection(op["pressure"], op["mode"])
                p = op["pressure"]
                bad = set()
                if not math.isfinite(p):
                    bad.add("non_finite")
                elif p < 0.0:
                    bad.add("negative")
                if op["mode"] not in range(4):
                    bad.add("mode")
                if why is None:
                    assert not bad, op
                    target, mode = p, op["mode"]
                    largest = max(largest, min(p, lim.pressure_max))
                else:
                    assert why in TARGET_REJECT_REASONS and why in bad, (op, why)
                    counted[f"rejected_target.{why}"] += 1
            continue
        counted["states"] += 1
        step = op["step_ns"]
        t_ns = 0 if step == "zero" else (-5 * 10**9 if step == "negative" else t_ns + step)
        dt, jumped = sample_dt(last_ns, t_ns)
        raw = None if last_ns is None else (t_ns - last_ns) * 1e-9
        assert 0.0 < dt <= 0.05 and jumped == (raw is not None and not 0.0 < raw <= 0.05)
        last_ns = t_ns
        u = ControllerInput(
            target_pressure=target,
            target_mode=mode,
            mc_pressure=op["mc_pressure"],
            motor_angle=op["motor_angle"],
            motor_speed=op["motor_speed"],
            pedal_travel=op["pedal_travel"],
            rod_travel=op["rod_travel"],
            abs_active=op["abs_active"],
            drive_state=op["drive_state"],
        )
        out, r = supervised_step(ctrl, mon, dt, u, op["current_q"], t_ns * 1e-9)
        assert math.isfinite(out.current_ref) and abs(out.current_ref) <= lim.current + 1e-9, out
        # The rod is never sent past the travel the largest accepted target needs (the
        # driver's demand: up to pressure_max) plus the pressure loop's trim, but where it
        # already is (ABS holds it there; the ends of a hold and of a backup start from it).
        for y in (op["rod_travel"], op["motor_angle"] / ctrl_params.nominal.ratio):
            if math.isfinite(y):
                far = max(far, y)
        top = lim.pressure_max if out.mode in (MODE_PASSIVE, MODE_BLENDED) else largest
        reach = ctrl.travel_for(top) + ctrl_params.gains.pressure_trim
        assert out.position_ref <= max(reach, far) + 1e-9, (out, reach, far)
        # A broken sensor value the cascade gets (the monitor may have replaced the reading
        # by its estimate) gives MODE_FAULT and zero current for that sample.
        got = mon.degrade(u, r)
        sensors = (got.mc_pressure, got.motor_angle, got.motor_speed, got.rod_travel)
        if not all(math.isfinite(x) and abs(x) <= SENSOR_LIMIT for x in sensors):
            assert out.mode == MODE_FAULT and out.current_ref == 0.0, out
        assert r.code in Fault


def test_target_and_state_streams_stay_in_the_envelope(ctrl_params: Any) -> None:
    counted: Counter[str] = Counter()
    mon_params = paramspec.load(
        MonitorConfig, CONFIG / "pressure_controller.yaml", "pressure_controller"
    ).monitor

    @given(ops=CONTROLLER_STREAMS)
    # Found by this test: a pressure reading far beyond the PV curve (1e88 Pa, finite) raised
    # ZeroDivisionError in the monitor's stuck check (the curve's slope taken over a step
    # that does not resolve at that magnitude): the controller node would have died.
    @example(ops=[{**HEALTHY_SAMPLE, "mc_pressure": 1.0985613415291639e88}] * STREAM)
    # Found by this test (the campaign's random streams): a finite motor angle of 1e308 under
    # ABS overflowed the cascade's loops to inf, whose PI raised ValueError (the node's
    # death); a sensor beyond SENSOR_LIMIT is now a bad input (MODE_FAULT for the sample).
    @example(
        ops=[{"kind": "target", "pressure": 0.95, "mode": 1, "repeat": 1}]
        + [{**HEALTHY_SAMPLE, "motor_angle": 1e308, "abs_active": True}] * STREAM
    )
    # Found by this test: a finite motor angle of -1e308 rad under ABS with the drive off went
    # into the take-over's trajectory start and the ABS hold, and the next sample's
    # trajectory speed overflowed (ValueError "non-finite controller input" in the speed PI).
    @example(
        ops=[{"kind": "target", "pressure": 5e6, "mode": 1, "repeat": 1}]
        + [HEALTHY_SAMPLE] * 5
        + [{**HEALTHY_SAMPLE, "motor_angle": -1e308, "abs_active": True, "drive_state": 1}]
        + [{**HEALTHY_SAMPLE, "abs_active": True, "drive_state": 1}] * STREAM
    )
    def check(ops: list[dict[str, Any]]) -> None:
        run_controller_stream(ctrl_params, mon_params, ops, counted)

    check()
    assert counted["targets"] >= MESSAGES and counted["states"] >= MESSAGES, counted
    assert all(counted[f"rejected_target.{r}"] > 0 for r in TARGET_REJECT_REASONS), counted


# --- /ebooster/motor_cmd -> the plant ---------------------------------------------------------
MOTOR = st.fixed_dictionaries(
    {
        "kind": st.just("cmd"),
        "current": values(-100.0, 100.0),
        "mode": st.one_of(st.integers(0, 6), st.integers(0, 255)),
        # the age of the state sample it answers [ns]: fresh, late, stale, from the future,
        # the zero stamp (the plant's whole time), a negative stamp
        "age_ns": st.one_of(
            st.integers(0, 2_000_000),
            st.sampled_from([10_000_000, 10_000_001, -1, -1_000_000, 10**18, 2**62]),
            st.integers(-(10**12), 10**12),
        ),
        "target": values(0.0, 2e7),
        "repeat": st.one_of(st.just(1), st.integers(1, 40)),
    }
)
PLANT_OPS = st.one_of(MOTOR, st.fixed_dictionaries({"kind": st.just("tick")}))
PLANT_STREAMS = st.lists(PLANT_OPS, min_size=STREAM, max_size=2 * STREAM)


def run_plant_stream(plant: Plant, ops: list[dict[str, Any]], counted: Counter[str]) -> None:
    watchdog = plant.params.motor.watchdog_time * 1e9
    applied = plant.current_ref
    for op in ops:
        if op["kind"] == "tick":
            tru = plant.tick().truth
            assert math.isfinite(tru.current_q)
            # The drive clamps its reference at current_limit; its current loop overshoots
            # a stream of full reversals (+-90 A from one sample to the next) by up to ~26 %.
            assert abs(tru.current_q) <= plant.params.motor.current_limit * 1.5, tru.current_q
            assert all(-1e5 <= p < 2.5e7 for p in tru.wheel_pressure), tru.wheel_pressure
            continue
        for _ in range(op["repeat"]):
            counted["commands"] += 1
            i, fault, age = op["current"], op["mode"] == 6, op["age_ns"]
            why = motor_command_rejection(i, fault, age, watchdog)
            if why is None:
                assert math.isfinite(i) and not fault and 0 <= age <= watchdog, op
                plant.command_current(i, op["target"])
                applied = i
            else:
                reason, text = why
                assert reason in MOTOR_CMD_KEYS and text, why
                assert {
                    "non_finite": not math.isfinite(i),
                    "fault_mode": fault,
                    "stale": age > watchdog,
                    "future": age < 0,
                }[reason], (op, why)
                counted[MOTOR_CMD_KEYS[reason]] += 1
            assert plant.current_ref == applied  # the drive runs the last accepted command


def test_motor_command_streams_drive_only_accepted_commands(plant_params: Any) -> None:
    counted: Counter[str] = Counter()
    sc = make_scenario()

    @given(ops=PLANT_STREAMS)
    # Found by this test: a command answering a sample stamped after the plant's time (one
    # the plant never published) was applied: the rx-lag check looked only at old ones.
    @example(
        ops=[{"kind": "cmd", "current": 40.0, "mode": 1, "age_ns": -1, "target": 0.0, "repeat": 1}]
        + [{"kind": "tick"}] * STREAM
    )
    # Found by this test: the rotor running back at the back-EMF limit under -90 A, then 0 A
    # for a tick and +90 A: the drive's integrator, wound against the clipped voltage, sent the
    # current to 110 A.
    @example(
        ops=[{"kind": "cmd", "current": 1e308, "mode": 1, "age_ns": 0, "target": 0.0, "repeat": 1}]
        + [{"kind": "tick"}] * 20
        + [{"kind": "cmd", "current": -1e308, "mode": 1, "age_ns": 0, "target": 0.0, "repeat": 1}]
        + [{"kind": "tick"}] * 10
        + [{"kind": "cmd", "current": 0.0, "mode": 1, "age_ns": 0, "target": 0.0, "repeat": 1}]
        + [{"kind": "tick"}]
        + [{"kind": "cmd", "current": 1e308, "mode": 1, "age_ns": 0, "target": 0.0, "repeat": 1}]
        + [{"kind": "tick"}] * STREAM
    )  # fmt: skip
    def check(ops: list[dict[str, Any]]) -> None:
        run_plant_stream(Plant(plant_params, sc), ops, counted)

    check()
    assert counted["commands"] >= MESSAGES, counted
    assert all(counted[k] > 0 for k in MOTOR_CMD_KEYS.values()), counted


def test_a_flood_of_one_accepted_request_brakes_no_more_than_it(inv_params: Any) -> None:
    """The deterministic flood: 10 000 copies of one request in one tick, then silence."""
    m = BrakeRequestManager(inv_params)
    m.set_vehicle(20.0, 0.0)
    for _ in range(MESSAGES):
        assert m.submit(NOW, NOW, 3.0, 0, "external", None) is None
    outs = [m.step(NOW + 0.01 * k, 0.01) for k in range(1, 300)]
    assert max(o.deceleration_request for o in outs) <= 3.0 + 1e-9
    assert max(o.pressure for o in outs) <= pressure_envelope(m, 3.0)


def test_sample_dt_steps_a_stamp_that_jumps_as_one_nominal_sample() -> None:
    assert sample_dt(None, 5) == (1e-3, False)
    assert sample_dt(0, 2_000_000) == (2e-3, False)
    assert sample_dt(0, 0) == sample_dt(5, 0) == sample_dt(0, 50_000_001) == (1e-3, True)
