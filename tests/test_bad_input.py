"""Bad-input matrix (issue #7): every subscriber and every parameter of the four nodes.

Each case asserts the rejection (or the documented clamping), the diagnostic naming the input
and the reason, its count, and a safe output (the pressure stays within its bound). Most cases
run through the ROS-free cores and the nodes in-process on a private context; the flood and a
wrong message type on a topic are checked against a real inverse_model process.
The matrix with the documented reactions is in docs/reliability.md.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import random
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, get_type_hints

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

import acc_planner  # noqa: F401 - registers its nodes' parameters (paramspec.node_params)
import ebooster_plant  # noqa: F401
from conftest import CONFIG, ROOT, make_scenario
from ebooster_common import paramspec
from ebooster_control.cascade import MODE_FAULT, ControllerInput, PressureController
from ebooster_control.inverse_model import (
    REJECT_REASONS,
    SOURCE_EXTERNAL,
    BrakeRequestManager,
    pressure_for_deceleration,
)

NOW = 1_000.0  # [s] node clock of the core cases


# --- the ROS-free cores ---------------------------------------------------------------------
BAD_COMMANDS = [
    # (what, decel, stamp, source, source_id, jerk, frame, reason pattern, reason key)
    (
        "nan decel",
        math.nan,
        NOW,
        SOURCE_EXTERNAL,
        "external",
        None,
        "",
        "non-finite",
        "non_finite",
    ),
    (
        "+inf decel",
        math.inf,
        NOW,
        SOURCE_EXTERNAL,
        "external",
        None,
        "",
        "non-finite",
        "non_finite",
    ),
    (
        "-inf decel",
        -math.inf,
        NOW,
        SOURCE_EXTERNAL,
        "external",
        None,
        "",
        "non-finite",
        "non_finite",
    ),
    ("negative decel", -1.0, NOW, SOURCE_EXTERNAL, "external", None, "", "outside", "range"),
    ("absurd decel 50", 50.0, NOW, SOURCE_EXTERNAL, "external", None, "", "outside", "range"),
    ("stale stamp", 2.0, NOW - 1.0, SOURCE_EXTERNAL, "external", None, "", "stale", "stale"),
    ("future stamp", 2.0, NOW + 1.0, SOURCE_EXTERNAL, "external", None, "", "future", "future"),
    (
        "nan stamp",
        2.0,
        math.nan,
        SOURCE_EXTERNAL,
        "external",
        None,
        "",
        "non-finite stamp",
        "non_finite",
    ),
    ("wrong frame", 2.0, NOW, SOURCE_EXTERNAL, "external", None, "map", "frame", "frame"),
    ("unknown source", 2.0, NOW, 7, "external", None, "", "unknown source", "source"),
    (
        "not allow-listed",
        2.0,
        NOW,
        SOURCE_EXTERNAL,
        "intruder",
        None,
        "",
        "allow-list",
        "allow_list",
    ),
    ("nan jerk", 2.0, NOW, SOURCE_EXTERNAL, "external", math.nan, "", "jerk", "jerk"),
    ("zero jerk", 2.0, NOW, SOURCE_EXTERNAL, "external", 0.0, "", "jerk", "jerk"),
]


@pytest.mark.parametrize("case", BAD_COMMANDS, ids=[c[0] for c in BAD_COMMANDS])
def test_inverse_model_core_rejects_bad_commands(case: tuple[Any, ...], inv_params: Any) -> None:
    _, decel, stamp, source, sid, jerk, frame, pattern, reason = case
    m = BrakeRequestManager(inv_params)
    m.set_vehicle(10.0, 0.0)  # moving: no standstill hold
    assert m.submit(NOW - 0.01, NOW - 0.01, 1.0, SOURCE_EXTERNAL, "external", None) is None
    why = m.submit(NOW, stamp, decel, source, sid, jerk, frame)
    assert why is not None and pattern in why.text
    assert why.reason == reason and reason in REJECT_REASONS
    # Safe output: the earlier good request stands; the target is what 1 m/s^2 needs at most.
    p_max, _, _ = pressure_for_deceleration(inv_params.vehicle, 1.0, 10.0, 0.0)
    for k in range(50):
        out = m.step(NOW + 0.01 * k, 0.01)
        assert 0.0 <= out.pressure <= p_max + 1e-6
        assert out.deceleration_request <= 1.0


def test_inverse_model_core_zero_stamp_is_now_and_bad_vehicle_state_kept(
    inv_params: Any,
) -> None:
    m = BrakeRequestManager(inv_params)
    assert m.submit(NOW, None, 2.0, SOURCE_EXTERNAL, "external", None) is None
    m.set_vehicle(12.0, 0.0)
    m.set_vehicle(math.nan, math.nan, math.nan)
    assert m.speed == 12.0 and m.grade == 0.0


def test_pressure_controller_core_non_finite_sensor_and_clamped_target(ctrl_params: Any) -> None:
    c = PressureController(ctrl_params)
    base = ControllerInput(30e5, 1, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0)
    for field in ("mc_pressure", "motor_angle", "motor_speed", "rod_travel", "target_pressure"):
        out = c.step(1e-3, dataclasses.replace(base, **{field: math.nan}))
        assert out.mode == MODE_FAULT and out.current_ref == 0.0
        assert field in out.fault
    # Documented clamping: a target above limits.pressure_max is tracked as pressure_max.
    lim = ctrl_params.limits
    refs = [c.step(1e-3, dataclasses.replace(base, target_pressure=1e9)).pressure_ref]
    for _ in range(400):
        out = c.step(1e-3, dataclasses.replace(base, target_pressure=1e9))
        refs.append(out.pressure_ref)
        assert abs(out.current_ref) <= lim.current + 1e-9
    assert max(refs) <= 1.01 * lim.pressure_max  # (the reference passes the PV feed-forward)
    with pytest.raises(ValueError, match="dt"):
        c.step(-1e-3, base)


def test_plant_core_ignores_non_finite_commands(plant_params: Any) -> None:
    from ebooster_plant.plant import Plant

    plant = Plant(plant_params, make_scenario())
    plant.command_current(5.0)
    plant.command_current(math.nan)
    plant.request_pressure(math.inf)
    plant.request_pressure(-3e5)
    plant.command_drive(math.nan)
    assert plant.current_ref == 5.0
    assert plant.hcu.backup_request == 0.0
    with pytest.raises(ValueError, match="unknown fault"):
        plant.inject_fault("gremlins")


# --- every parameter: out of range, non-finite, wrong type ------------------------------------
NODES = ("pressure_controller", "inverse_model", "acc_planner", "emergency_brake", "plant")


def _param_classes() -> list[tuple[str, type]]:
    """Every parameter set of every node, as the packages register them."""
    return [(n, cls) for n in NODES for cls in paramspec.node_params(n).sets()]


def _leaf(cls: type, dotted: str) -> tuple[type, str]:
    """The nested parameter set that holds ``dotted`` and its prefix (cheap to rebuild)."""
    parts = dotted.split(".")
    prefix = ""
    for name in parts[:-1]:
        cls = get_type_hints(cls)[name]
        prefix += name + "."
    return cls, prefix


def test_every_parameter_out_of_range_or_invalid_is_refused_by_name(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # paramspec evaluates the type hints per field; cache them for these ~700 builds.
    monkeypatch.setattr(
        paramspec, "get_type_hints", functools.lru_cache(maxsize=None)(get_type_hints)
    )
    files = {n: paramspec.read_params_file(CONFIG / f"{n}.yaml", n) for n in NODES}
    checked = 0
    for node, cls in _param_classes():
        flat = files[node]
        for spec in paramspec.field_specs(cls):
            sub, prefix = _leaf(cls, spec.name)
            bad: list[Any] = ["not a number"] if spec.kind is not str else [3]
            if spec.kind in (float, int):
                bad.append(math.nan if spec.kind is float else 1.5)
                if math.isfinite(spec.hi):
                    bad.append(spec.hi * 10 + 1 if spec.kind is float else int(spec.hi) * 10 + 1)
                if math.isfinite(spec.lo):
                    bad.append(spec.lo - abs(spec.lo) - 1)
            if spec.kind is tuple:
                bad += [[], [math.nan]]
            for value in bad:
                trial = dict(flat)
                trial[spec.name] = value
                with pytest.raises(paramspec.ConfigError, match=spec.name.replace(".", r"\.")):
                    paramspec.from_flat(sub, trial, prefix)
                checked += 1
            trial = dict(flat)
            del trial[spec.name]
            with pytest.raises(paramspec.ConfigError, match="missing"):
                paramspec.from_flat(sub, trial, prefix)
    assert checked > 400  # every parameter of the five nodes, several bad values each


# --- nodes in-process ---------------------------------------------------------------------------
@contextmanager
def in_process(
    factory: Callable[[], Node], node_name: str, changes: dict[str, Any] | None = None
) -> Iterator[tuple[Node, Node, SingleThreadedExecutor]]:
    """One node built by its own constructor on a private context with its params file."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=random.randint(160, 200))
    flat = paramspec.read_params_file(CONFIG / f"{node_name}.yaml", node_name)
    flat.update(changes or {})
    overrides = [Parameter(k, value=v) for k, v in flat.items()]
    orig = Node.__init__

    def patched(self: Node, name: str, **kw: Any) -> None:
        kw.setdefault("context", ctx)
        if name == node_name:
            kw.setdefault("parameter_overrides", overrides)
        orig(self, name, **kw)

    Node.__init__ = patched  # type: ignore[method-assign]
    try:
        node = factory()
        helper = Node("bad_input_helper")
    except BaseException:
        Node.__init__ = orig  # type: ignore[method-assign]
        rclpy.shutdown(context=ctx)
        raise
    Node.__init__ = orig  # type: ignore[method-assign]
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(helper)
    try:
        yield node, helper, ex
    finally:
        ex.shutdown()
        node.destroy_node()
        helper.destroy_node()
        rclpy.shutdown(context=ctx)


def spin_until(ex: SingleThreadedExecutor, cond: Callable[[], bool], timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        ex.spin_once(timeout_sec=0.01)
    return cond()


def diagnostics(node: Any, helper: Node, ex: SingleThreadedExecutor) -> dict[str, str]:
    """Publish the node's /diagnostics now and return its key/values (+ level, message)."""
    from diagnostic_msgs.msg import DiagnosticArray

    got: list[Any] = []
    sub = helper.create_subscription(DiagnosticArray, "/diagnostics", got.append, 10)
    name = node.get_fully_qualified_name()
    mine = [s for a in got for s in a.status if s.name == name]
    spin_until(ex, lambda: helper.count_publishers("/diagnostics") > 0, 2.0)
    for _ in range(20):
        node.diag.publish()
        if spin_until(ex, lambda: any(s.name == name for a in got for s in a.status), 0.2):
            break
    helper.destroy_subscription(sub)
    mine = [s for a in got for s in a.status if s.name == name]
    assert mine, "no /diagnostics from the node"
    st = mine[-1]
    out = {kv.key: kv.value for kv in st.values}
    out["_level"], out["_message"] = str(int.from_bytes(st.level, "little")), st.message
    return out


def _stamp(header: Any, t: float) -> None:
    header.stamp.sec = int(t)
    header.stamp.nanosec = int(round((t - int(t)) * 1e9))


def test_inverse_model_node_rejects_counts_and_stays_released() -> None:
    from ebooster_msgs.msg import DecelerationCommand, PressureTarget
    from geometry_msgs.msg import AccelStamped

    from ebooster_common.node_tools import QOS_COMMAND
    from ebooster_control.inverse_model_node import InverseModelNode

    with in_process(InverseModelNode, "inverse_model") as (node, helper, ex):
        targets: list[PressureTarget] = []
        helper.create_subscription(PressureTarget, "/ebooster/pressure_target", targets.append, 50)
        pub = helper.create_publisher(DecelerationCommand, "/ebooster/decel_cmd", QOS_COMMAND)
        pub_a = helper.create_publisher(AccelStamped, "/ebooster/accel_cmd", QOS_COMMAND)
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 5.0)
        now = time.time()
        sent = 0
        by_reason = {r: 0 for r in REJECT_REASONS}
        for _what, decel, stamp, source, sid, jerk, frame, _, reason in BAD_COMMANDS:
            m = DecelerationCommand(deceleration=decel, source=source, source_id=sid)
            if math.isfinite(stamp):
                _stamp(m.header, now + (stamp - NOW))
            else:
                continue  # a ROS stamp is integer: it cannot be non-finite
            by_reason[reason] += 1
            m.header.frame_id = frame
            if jerk is not None:
                m.is_defined_jerk_limit, m.jerk_limit = True, jerk
            pub.publish(m)
            sent += 1
            # One at a time: the command QoS keeps the last 10 (a burst is the flood case).
            n_sent = sent
            assert spin_until(ex, lambda n=n_sent: node.diag.counts["rejected_commands"] == n, 5.0)
        a = AccelStamped()
        a.accel.linear.x = math.nan
        _stamp(a.header, now)
        pub_a.publish(a)
        sent += 1
        by_reason["non_finite"] += 1
        assert spin_until(
            ex, lambda: node.diag.counts["rejected_commands"] >= sent and len(targets) > 20, 10.0
        )
        assert node.diag.counts["rejected_commands"] == sent
        assert max(t.pressure for t in targets) == 0.0  # nothing bad ever braked
        # A zero stamp means "now": accepted and counted.
        pub.publish(DecelerationCommand(deceleration=1.0, source=0, source_id="external"))
        assert spin_until(ex, lambda: node.diag.counts["zero_stamp_as_now"] == 1, 5.0)
        d = diagnostics(node, helper, ex)
        assert d["rejected_commands"] == str(sent)
        # Each reason counted on its own, every reason listed (0: none of that kind).
        assert {r: int(d[f"rejected_commands.{r}"]) for r in REJECT_REASONS} == by_reason
        assert all(by_reason.values())  # the cases cover every reason
        assert "accel_cmd" in d["rejected_commands.last"]  # names the input and the reason
        assert "non-finite" in d["rejected_commands.last"]
        assert d["zero_stamp_as_now"] == "1"


def test_pressure_controller_node_rejects_targets_and_faults_on_bad_samples() -> None:
    from ebooster_msgs.msg import BoosterState, MotorCommand, PressureTarget

    from ebooster_control.pressure_controller_node import PressureControllerNode

    with in_process(PressureControllerNode, "pressure_controller") as (node, helper, ex):
        cmds: list[MotorCommand] = []
        helper.create_subscription(MotorCommand, "/ebooster/motor_cmd", cmds.append, 100)
        pub_t = helper.create_publisher(PressureTarget, "/ebooster/pressure_target", 10)
        pub_s = helper.create_publisher(BoosterState, "/ebooster/state", 10)
        assert spin_until(ex, lambda: pub_t.get_subscription_count() > 0, 5.0)
        for p, mode in ((math.nan, 1), (-1e5, 1), (30e5, 9), (math.inf, 1)):
            pub_t.publish(PressureTarget(pressure=p, mode=mode))
        assert spin_until(ex, lambda: node.diag.counts["rejected_target"] == 4, 5.0)
        assert node.target.pressure == 0.0
        # A booster sample with a non-finite pressure: zero current, MODE_FAULT, counted.
        st = BoosterState(seq=1, mc_pressure=math.nan)
        _stamp(st.header, 100.0)
        pub_s.publish(st)
        assert spin_until(ex, lambda: len(cmds) >= 1, 5.0)
        assert cmds[-1].mode == MotorCommand.MODE_FAULT and cmds[-1].current_ref == 0.0
        assert "mc_pressure" in node.diag.values["faults.last"]
        # A sample from the past (time jump) and a gap in seq: counted, dt assumed 1 ms.
        st2 = BoosterState(seq=5)
        _stamp(st2.header, 99.0)
        pub_s.publish(st2)
        assert spin_until(ex, lambda: node.diag.counts["state_time_jumps"] == 1, 5.0)
        assert node.diag.counts["state_samples_missed"] == 1
        d = diagnostics(node, helper, ex)
        assert d["rejected_target"] == "4" and "pressure target" in d["rejected_target.last"]


def test_acc_planner_node_rejects_non_finite_sensors_and_bad_runtime_parameters() -> None:
    from ebooster_msgs.msg import RadarTarget, VehicleState
    from rcl_interfaces.msg import Parameter as ParamMsg

    from acc_planner.acc_planner_node import AccPlannerNode
    from ebooster_common.node_tools import QOS_SENSOR

    with in_process(AccPlannerNode, "acc_planner") as (node, helper, ex):
        pub_v = helper.create_publisher(VehicleState, "/vehicle/state", QOS_SENSOR)
        pub_r = helper.create_publisher(RadarTarget, "/vehicle/radar", QOS_SENSOR)
        assert spin_until(ex, lambda: pub_v.get_subscription_count() > 0, 5.0)
        pub_v.publish(VehicleState(speed=math.nan, acceleration=0.0))
        pub_r.publish(RadarTarget(valid=True, range=math.inf, range_rate=0.0))
        assert spin_until(
            ex,
            lambda: (
                node.diag.counts["rejected_vehicle_state"] == 1
                and node.diag.counts["rejected_radar"] == 1
            ),
            5.0,
        )
        assert node.ego is None  # the bad state was not used
        # Run-time parameters out of range: refused with the reason, counted, old value kept.
        old = node.params.set_speed
        res = node.set_parameters([Parameter("set_speed", value=100.0)])
        assert not res[0].successful
        res = node.set_parameters([Parameter("time_gap", value=math.nan)])
        assert not res[0].successful
        assert node.params.set_speed == old
        assert node.diag.counts["rejected_parameters"] == 2
        assert isinstance(ParamMsg(), ParamMsg)
        d = diagnostics(node, helper, ex)
        assert (
            "set_speed" in d["rejected_parameters.last"]
            or "time_gap" in d["rejected_parameters.last"]
        )


def test_read_only_parameters_refuse_run_time_changes() -> None:
    from ebooster_control.pressure_controller_node import PressureControllerNode

    with in_process(PressureControllerNode, "pressure_controller") as (node, _, _):
        kp = node.params.gains.position_kp
        for name, value in (("gains.position_kp", 5000.0), ("monitor.enabled", False)):
            res = node.set_parameters([Parameter(name, value=value)])
            assert not res[0].successful and res[0].reason
        assert node.params.gains.position_kp == kp and node.monitor.p.enabled
        assert node.diag.counts["rejected_parameters"] == 2
        assert "read-only" in node.diag.values["rejected_parameters.last"]


@pytest.mark.parametrize(
    "node_name,changes",
    [
        ("pressure_controller", {"gains.position_kp": 5000.0}),
        ("pressure_controller", {"monitor.pv_band": -1.0}),
        ("inverse_model", {"arbitration.max_deceleration": 50.0}),
        ("acc_planner", {"time_gap": 0.1}),
    ],
)
def test_out_of_range_at_start_up_stops_the_node(node_name: str, changes: dict[str, Any]) -> None:
    from acc_planner.acc_planner_node import AccPlannerNode
    from ebooster_control.inverse_model_node import InverseModelNode
    from ebooster_control.pressure_controller_node import PressureControllerNode

    factory = {
        "pressure_controller": PressureControllerNode,
        "inverse_model": InverseModelNode,
        "acc_planner": AccPlannerNode,
    }[node_name]
    with pytest.raises(SystemExit) as exc:
        with in_process(factory, node_name, changes):
            pass
    assert exc.value.code == 2


def test_plant_node_rejects_bad_commands(monkeypatch: pytest.MonkeyPatch) -> None:
    from ebooster_msgs.msg import DriveCommand, MotorCommand, PressureTarget

    from ebooster_common.node_tools import QOS_COMMAND
    from ebooster_plant.plant_node import PlantNode

    monkeypatch.setenv("EBOOSTER_CONFIG", str(CONFIG))
    with in_process(PlantNode, "plant", {"scenario": "smoke_follow"}) as (node, helper, ex):
        pub_m = helper.create_publisher(MotorCommand, "/ebooster/motor_cmd", 10)
        pub_d = helper.create_publisher(DriveCommand, "/vehicle/drive_cmd", QOS_COMMAND)
        pub_t = helper.create_publisher(PressureTarget, "/ebooster/pressure_target", QOS_COMMAND)
        assert spin_until(ex, lambda: pub_m.get_subscription_count() > 0, 5.0)
        pub_m.publish(MotorCommand(current_ref=math.nan))
        pub_m.publish(MotorCommand(current_ref=50.0, mode=MotorCommand.MODE_FAULT))
        pub_d.publish(DriveCommand(torque=-100.0))
        pub_t.publish(PressureTarget(pressure=math.nan))
        assert spin_until(
            ex,
            lambda: (
                node.diag.counts["rejected_motor_cmd"] == 1
                and node.diag.counts["motor_cmd_fault_mode"] == 1
                and node.diag.counts["rejected_drive_cmd"] == 1
                and node.diag.counts["rejected_pressure_target"] == 1
            ),
            5.0,
        )
        plant = node.plant
        assert plant.current_ref == 0.0  # neither the NaN nor the fault-mode command drove
        assert plant.hcu.backup_request == 0.0
        assert plant.vehicle.drive_request >= 0.0


def test_wrong_message_type_on_a_topic_is_reported() -> None:
    """A publisher of std_msgs/Float64 on /ebooster/decel_cmd (another participant): DDS never
    delivers it; the node's type guard reports it and the node keeps working."""
    from ebooster_msgs.msg import PressureTarget
    from std_msgs.msg import Float64

    from ebooster_control.inverse_model_node import InverseModelNode

    with in_process(InverseModelNode, "inverse_model") as (node, helper, ex):
        other = Context()
        rclpy.init(context=other, domain_id=node.context.get_domain_id())
        try:
            intruder = Node("intruder", context=other)
            pub = intruder.create_publisher(Float64, "/ebooster/decel_cmd", 10)
            targets: list[PressureTarget] = []
            helper.create_subscription(
                PressureTarget, "/ebooster/pressure_target", targets.append, 10
            )
            found: list[str] = []

            def seen() -> bool:
                pub.publish(Float64(data=9.0))
                found[:] = node.type_guard.check()
                return bool(found)

            assert spin_until(ex, seen, 10.0)
            assert "/ebooster/decel_cmd" in found[0] and "std_msgs/msg/Float64" in found[0]
            assert node.diag.counts["wrong_type_publishers"] == 1
            n0 = len(targets)
            assert spin_until(ex, lambda: len(targets) > n0 + 3, 5.0)
            assert targets[-1].pressure == 0.0  # the foreign data never braked
            d = diagnostics(node, helper, ex)
            assert "Float64" in d["wrong_type_publishers.last"]
            intruder.destroy_node()
        finally:
            rclpy.shutdown(context=other)


# --- real process: a 10 kHz flood against the inverse model ------------------------------------
def test_flood_of_10khz_commands_does_not_starve_the_inverse_model(tmp_path: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from ebooster_msgs.msg import DecelerationCommand, PressureTarget
    from rclpy.qos import QoSProfile

    # a user's own domain if set (as the graph tests do), else a random one of this test's
    domain = int(os.environ.get("EBOOSTER_GRAPH_DOMAIN") or 0) or random.randint(201, 230)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), EBOOSTER_RUN_DIR=str(tmp_path / "run"))
    subprocess.run(
        [
            str(ROOT / "scripts/start_node.sh"),
            "inverse_model",
            "--ros-args",
            "-p",
            "use_sim_time:=false",
        ],
        check=True,
        env=env,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
    )
    pid = int((tmp_path / "run" / "inverse_model.pid").read_text())
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        n = Node("flooder", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(n)
        targets: list[tuple[float, float]] = []
        diags: list[DiagnosticArray] = []
        # This process spins only now and then during the flood (one callback per 10 ms at
        # best, fewer on a loaded machine): a queue of 100 overflowed (keep last), and the
        # targets it dropped showed up as gaps of up to 0.42 s in the node's 100 Hz output
        # (measured with two CPU hogs) that the node never had. 2000 hold the whole test
        # (30 s at most before the flood, but those are taken as they come; 5 s after it).
        n.create_subscription(
            PressureTarget,
            "/ebooster/pressure_target",
            lambda m: targets.append(
                (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.pressure)
            ),
            2000,
        )
        n.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
        pub = n.create_publisher(DecelerationCommand, "/ebooster/decel_cmd", QoSProfile(depth=10))
        assert spin_until(ex, lambda: len(targets) > 10, 30.0), "inverse_model did not start"
        msg = DecelerationCommand(deceleration=2.0, source=0, source_id="external")
        msg.header.frame_id = "base_link"
        t0 = time.time()
        sent = 0
        spun = t0
        while time.time() - t0 < 3.0:  # 10 kHz: 10 messages per ms, paced
            now = time.time()
            due = int((now - t0) * 10_000)
            _stamp(msg.header, now)  # one stamp per batch: the sender must keep up
            while sent < due:
                pub.publish(msg)
                sent += 1
            if now - spun > 0.01:  # take the targets now and then, not per message
                ex.spin_once(timeout_sec=0.0)
                spun = now
        t1 = time.time()
        spin_until(ex, lambda: False, 2.0)  # the queued targets, one more diagnostics period
        rate_sent = sent / (t1 - t0)
        # The node's own stamps (its clock is the system clock here) show whether its 100 Hz
        # tick kept running during the flood; the receiving test process lags behind.
        during = [p for t, p in targets if t0 + 1.0 <= t <= t1]
        stamps = sorted(t for t, _ in targets if t0 + 1.0 <= t <= t1)
        gap = max((b - a for a, b in zip(stamps, stamps[1:])), default=math.inf)
        os.kill(pid, 0)  # still alive
        # Paced at 10 kHz; a loaded machine may let the sender reach less: 2.5 kHz is still 25x
        # the highest documented command rate and above the flood threshold (20 per 10 ms).
        assert rate_sent > 2_500, f"the test could only send {rate_sent:.0f} Hz"
        # Not starved: the targets keep coming. On a loaded machine the 100 Hz tick may slip
        # (measured up to 0.27 s once, with other graphs on the two cores); the pressure
        # controller holds its last target over such a gap (target_timeouts).
        assert len(during) / (t1 - t0 - 1.0) > 20.0, f"{len(during)} targets in the flood"
        assert gap < 0.5, f"a {gap:.3f} s gap in the targets during the flood"
        assert during[-1] > 0.0 and max(p for _, p in targets) < 60e5  # 2 m/s^2, bounded
        status = [s for a in diags for s in a.status if s.name == "/inverse_model"]
        flood = [kv.value for s in status for kv in s.values if kv.key == "command_flood"]
        assert flood and int(flood[-1]) >= 1
        n.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
        subprocess.run(
            [str(ROOT / "scripts/stop_node.sh"), "inverse_model"],
            env=env,
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
        )


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--bogus"], "unknown option '--bogus'"),
        (["full_speed_acc", "cut_in"], "one scenario only"),
        (["no_such_scenario", "--real-time"], "no scenario 'no_such_scenario'"),
    ],
)
def test_run_sh_refuses_bad_arguments_before_it_starts(args: list[str], says: str) -> None:
    """./run.sh takes --real-time anywhere and one scenario; anything else is an error (exit
    2, the reason said) before it sets up or starts a node (it once ran lockstep silently when
    --real-time came after the scenario)."""
    r = subprocess.run(
        [str(ROOT / "run.sh"), *args], cwd=ROOT, capture_output=True, text=True, timeout=30
    )
    assert r.returncode == 2
    assert says in r.stdout + r.stderr
    assert "[setup]" not in r.stdout + r.stderr


# --- unknown and misspelt parameters ------------------------------------------------------------
def _params_file(tmp_path: Path, node: str, rename: dict[str, str]) -> Path:
    """``config/<node>.yaml`` with dotted keys renamed (``{"a.b": "a.c"}``) or, from "", added."""
    import yaml

    data = yaml.safe_load((CONFIG / f"{node}.yaml").read_text())
    params = data[node]["ros__parameters"]
    for old, new in rename.items():
        value: Any = 1.0
        if old:
            *path, leaf = old.split(".")
            section = params
            for p in path:
                section = section[p]
            value = section.pop(leaf)
        *path, leaf = new.split(".")
        section = params
        for p in path:
            section = section.setdefault(p, {})
        section[leaf] = value
    out = tmp_path / f"{node}.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def _factory(node_name: str) -> Callable[[], Node]:
    from acc_planner.acc_planner_node import AccPlannerNode
    from acc_planner.emergency_brake_node import EmergencyBrakeNode
    from ebooster_control.inverse_model_node import InverseModelNode
    from ebooster_control.pressure_controller_node import PressureControllerNode
    from ebooster_plant.plant_node import PlantNode

    return {  # type: ignore[return-value]
        "pressure_controller": PressureControllerNode,
        "inverse_model": InverseModelNode,
        "acc_planner": AccPlannerNode,
        "emergency_brake": EmergencyBrakeNode,
        "plant": PlantNode,
    }[node_name]


@pytest.mark.parametrize("node_name", NODES)
def test_the_params_files_hold_every_parameter_and_no_unknown_key(node_name: str) -> None:
    flat = paramspec.read_node_params(CONFIG / f"{node_name}.yaml", node_name)
    sets = paramspec.node_params(node_name).sets()
    assert {s.name for cls in sets for s in paramspec.field_specs(cls)} <= set(flat)


@pytest.mark.parametrize(
    ("node_name", "cls_name", "key", "typo"),
    [
        ("pressure_controller", "ControllerParams", "gains.pressure_ti", "gains.pressure_tii"),
        ("pressure_controller", "MonitorConfig", "gains.pressure_ti", "gains.presure_ti"),
        ("acc_planner", "AccParams", "set_speed", "set_sped"),
        ("plant", "PlantParams", "sim.state_period", "sim.state_periode"),
        ("inverse_model", "InverseModelParams", "arbitration.max_age", "arbitration.maxage"),
    ],
)
def test_a_misspelt_key_is_refused_offline_naming_key_file_and_suggestion(
    tmp_path: Path, node_name: str, cls_name: str, key: str, typo: str
) -> None:
    """paramspec.load refuses the whole file, whichever of the node's sets is read from it."""
    cls = next(c for c in paramspec.node_params(node_name).sets() if c.__name__ == cls_name)
    path = _params_file(tmp_path, node_name, {key: typo})
    want = f"unknown parameter(s) in {path}: '{typo}' (did you mean '{key}'?)"
    with pytest.raises(paramspec.ConfigError) as exc:
        paramspec.load(cls, path, node_name)
    assert str(exc.value) == want


def test_a_foreign_key_is_refused_without_a_guess(tmp_path: Path) -> None:
    path = _params_file(tmp_path, "emergency_brake", {"": "wheelbarrow.colour"})
    with pytest.raises(paramspec.ConfigError, match=r": 'wheelbarrow\.colour'$"):
        paramspec.load(paramspec.node_params("emergency_brake").sets()[0], path, "emergency_brake")


def test_an_unregistered_node_is_refused_not_read_leniently(tmp_path: Path) -> None:
    """A section for a node no package registers (a misspelt node name) cannot be checked."""
    path = tmp_path / "planer.yaml"
    path.write_text("planer:\n  ros__parameters:\n    set_speed: 20.0\n")
    with pytest.raises(paramspec.ConfigError, match="no parameters registered for node 'planer'"):
        paramspec.load(paramspec.node_params("acc_planner").sets()[0], path, "planer")


@pytest.mark.parametrize("node_name", NODES)
def test_each_node_declares_exactly_its_registered_parameters(
    node_name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The registry the offline loader checks against is what the node declares (its sets
    and its own declare_parameter calls, rclpy's included)."""
    monkeypatch.setenv("EBOOSTER_CONFIG", str(CONFIG))
    changes = {"scenario": "smoke_follow"} if node_name == "plant" else None
    with in_process(_factory(node_name), node_name, changes) as (node, _, _):
        declared = set(node._parameters)  # noqa: SLF001
    assert declared == paramspec.node_params(node_name).names()


def test_an_unknown_override_stops_a_node_in_process() -> None:
    with pytest.raises(SystemExit) as exc:
        with in_process(_factory("inverse_model"), "inverse_model", {"arbitration.max_agee": 1.0}):
            pass
    assert exc.value.code == 2


@pytest.mark.parametrize("where", ["file", "command line"])
def test_a_misspelt_key_stops_the_node_at_start_up(tmp_path: Path, where: str) -> None:
    """The real entry point (spin_node): exit 2, the log names the key, where it came from and
    the nearest known name; the node never spins."""
    if where == "file":
        params = _params_file(tmp_path, "acc_planner", {"k_speed": "k_sped"})
        extra: list[str] = []
        source = str(params)
    else:
        params = CONFIG / "acc_planner.yaml"
        extra = ["-p", "acc_planner:k_sped:=0.5"]
        source = "the command line"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "acc_planner.acc_planner_node",
            "--ros-args",
            "--params-file",
            str(params),
            *extra,
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2, r.stderr[-2000:]
    assert f"unknown parameter(s) in {source}: 'k_sped' (did you mean 'k_speed'?)" in r.stderr


@pytest.mark.parametrize(("timeout", "expected"), [(None, 0), (0.05, 1), (0.03, 3)])
def test_target_timeout_is_the_controller_parameter(timeout: float | None, expected: int) -> None:
    """100 state samples (1 ms apart by their stamps) after one target: the hold is reported
    once per ``target_timeout`` of missing targets (0.2 s by the params file: none)."""
    from ebooster_msgs.msg import BoosterState, PressureTarget

    from ebooster_control.pressure_controller_node import PressureControllerNode

    changes = {} if timeout is None else {"target_timeout": timeout}
    with in_process(PressureControllerNode, "pressure_controller", changes) as (node, _, _):
        for k in range(101):
            msg = BoosterState(seq=k)
            msg.header.stamp.sec, msg.header.stamp.nanosec = 1000, k * 1_000_000
            node._on_state(msg)  # noqa: SLF001
            if k == 0:
                node._on_target(PressureTarget(pressure=10e5))  # noqa: SLF001
        assert node.diag.counts["target_timeouts"] == expected


def test_target_timeout_out_of_range_stops_the_controller() -> None:
    from ebooster_control.pressure_controller_node import PressureControllerNode

    with pytest.raises(SystemExit) as exc:
        with in_process(PressureControllerNode, "pressure_controller", {"target_timeout": 0.0}):
            pass
    assert exc.value.code == 2


@pytest.mark.parametrize(
    ("changes", "says"),
    [
        (
            {"gains.schedule_pressure": [0.0, 3.0e6, 1.0e6, 8.0e6, 1.5e7]},
            r"gains\.schedule_pressure must increase strictly",
        ),
        ({"limits.port_open_travel": 0.002}, r"port_open_travel must not exceed .*port_travel"),
    ],
)
def test_controller_tables_and_travels_must_be_ordered(changes: dict[str, Any], says: str) -> None:
    from ebooster_control.cascade import ControllerParams

    flat = paramspec.read_params_file(CONFIG / "pressure_controller.yaml", "pressure_controller")
    paramspec.from_flat(ControllerParams, flat)  # the params file as it is: valid
    with pytest.raises(paramspec.ConfigError, match=says):
        paramspec.from_flat(ControllerParams, {**flat, **changes})


def test_a_misspelt_recorder_option_stops_it_at_start_up(tmp_path: Path) -> None:
    """A node without a params file (its parameters declared in recorder.py): spin_node checks
    the overrides against what the node declared."""
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "ebooster_tools.recorder",
            "--ros-args",
            "-p",
            f"recorder:output:={tmp_path / 'bag'}",
            "-p",
            "recorder:compresion:=none",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2, r.stderr[-2000:]
    said = "unknown parameter(s) in the command line: 'compresion' (did you mean 'compression'?)"
    assert said in r.stderr
