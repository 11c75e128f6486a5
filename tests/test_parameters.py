"""Parameters as the stock ROS 2 tools see them: descriptors built from the project's param specs
(``ebooster_common.paramspec``), on the wire and through the parameter services of the real node
processes (the calls ``ros2 param list/describe/get/set`` make)."""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import rclpy
import yaml
from rcl_interfaces import srv
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from conftest import CONFIG, ROOT, graph_run
from ebooster_common import paramspec
from ebooster_common.node_tools import descriptor

# The node -> parameter classes table of the docs' generator (one list for both).
_spec = importlib.util.spec_from_file_location("param_tables", ROOT / "scripts/param_tables.py")
assert _spec is not None and _spec.loader is not None
param_tables = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(param_tables)
NODES = param_tables.NODES

TYPES = {
    (float, float): ParameterType.PARAMETER_DOUBLE,
    (int, int): ParameterType.PARAMETER_INTEGER,
    (bool, bool): ParameterType.PARAMETER_BOOL,
    (str, str): ParameterType.PARAMETER_STRING,
    (tuple, float): ParameterType.PARAMETER_DOUBLE_ARRAY,
    (tuple, str): ParameterType.PARAMETER_STRING_ARRAY,
}


def _specs(node: str) -> dict[str, paramspec.FieldSpec]:
    return {f.name: f for cls in param_tables.classes(node) for f in paramspec.field_specs(cls)}


def _check(spec: paramspec.FieldSpec, d: ParameterDescriptor) -> None:
    """``d`` (as it came back) says what ``spec`` declares: type, read-only flag, range."""
    where = spec.name
    assert d.type == TYPES[spec.kind, spec.item], where
    assert d.read_only == spec.read_only, where
    assert f"[{spec.unit}]" in d.description, where
    bounded = math.isfinite(spec.lo) and math.isfinite(spec.hi)
    if spec.kind is float and bounded:
        (r,) = d.floating_point_range
        assert isinstance(r.from_value, float) and isinstance(r.to_value, float), where
        assert (r.from_value, r.to_value) == (spec.lo, spec.hi), where
        assert not d.integer_range, where
    elif spec.kind is int and bounded:
        (i,) = d.integer_range
        assert (i.from_value, i.to_value, i.step) == (spec.lo, spec.hi, 1), where
        assert not d.floating_point_range, where
    else:
        assert not d.floating_point_range and not d.integer_range, where


def test_descriptors_carry_the_declared_ranges_through_serialisation() -> None:
    """Every node's descriptors, serialised as the parameter services send them and read back:
    a double's range in floats, an integer's in ints, equal to the declared bounds (an int
    given to a FloatingPointRange goes out as 5e-324: node_tools.descriptor)."""
    n = 0
    for node in NODES:
        for spec in _specs(node).values():
            raw = serialize_message(descriptor(spec))
            _check(spec, deserialize_message(raw, ParameterDescriptor))
            n += 1
    assert n > 300  # every node's parameters, not an empty table


def test_descriptors_build_with_ros_python_check_fields() -> None:
    """With ``ROS_PYTHON_CHECK_FIELDS=1`` the generated message classes check each field's
    type: every descriptor of every node must still build (in a fresh interpreter: the flag is
    read when the message modules are imported)."""
    code = (
        "import sys\n"
        f"sys.path.insert(0, {str(ROOT / 'scripts')!r})\n"
        "import param_tables as pt\n"
        "from ebooster_common import paramspec\n"
        "from ebooster_common.node_tools import descriptor\n"
        "from rcl_interfaces.msg import _floating_point_range as f\n"
        "assert f.ros_python_check_fields == '1'\n"
        "n = sum(1 for node in pt.NODES for c in pt.classes(node)\n"
        "        for spec in paramspec.field_specs(c) if descriptor(spec))\n"
        "print(n)\n"
    )
    env = dict(os.environ, ROS_PYTHON_CHECK_FIELDS="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) > 300


def test_integer_parameter_bounds_must_be_integers() -> None:
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Bad:
        count: int = paramspec.param("-", "a count", 0, 2.5)

    with pytest.raises(TypeError, match="integer parameter with bounds"):
        paramspec.field_specs(Bad)


def test_recorder_options_defaults_and_bad_values() -> None:
    """A tool's options (the recorder's, no params file): defaults for what is not given, each
    value checked, a clear error for a missing output or an unknown compression."""
    from ebooster_tools.recorder import RecorderOptions

    opts = paramspec.from_flat(RecorderOptions, {"output": "bags/x"})
    assert (opts.topics, opts.compression, opts.chunk_size_kb) == (("",), "zstd", 1024)
    with pytest.raises(paramspec.ConfigError, match="'output'.*required"):
        paramspec.from_flat(RecorderOptions, {})
    with pytest.raises(paramspec.ConfigError, match="compression 'gzip'"):
        paramspec.from_flat(RecorderOptions, {"output": "x", "compression": "gzip"})
    with pytest.raises(paramspec.ConfigError, match="chunk_size_kb = 0"):
        paramspec.from_flat(RecorderOptions, {"output": "x", "chunk_size_kb": 0})
    with pytest.raises(paramspec.ConfigError, match="topics: expected a list of strings"):
        paramspec.from_flat(RecorderOptions, {"output": "x", "topics": [1.0]})


def test_lean_spinner_looks_answer_parameter_services() -> None:
    """The plant's loop only looks (``poll()``, no blocking wait) at each tick, and includes
    the services in a look every ``SERVICE_PERIOD``: a ``ros2 param get`` is answered by
    those looks alone (rclpy's executor pass every ``slow_period`` is 60 s away here)."""
    from ebooster_common.node_tools import LeanSpinner

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get("EBOOSTER_GRAPH_DOMAIN") or 0) or 161)
    try:
        node = Node("lean_services", context=ctx)
        node.declare_parameter("x", 2.5)
        served = SingleThreadedExecutor(context=ctx)
        served.add_node(node)
        lean = LeanSpinner(node, served, slow_period=60.0)
        helper = Node("lean_services_client", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(helper)
        cli = helper.create_client(srv.GetParameters, "/lean_services/get_parameters")
        assert cli.wait_for_service(timeout_sec=10.0)
        lean.poll()  # the first look also runs the executor's slow pass: the next in 60 s
        future = cli.call_async(srv.GetParameters.Request(names=["x"]))
        deadline = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.0)
            lean.poll()
            time.sleep(0.001)  # a 1 kHz loop's looks
        assert future.done()
        assert _value(future.result().values[0]) == 2.5
    finally:
        rclpy.shutdown(context=ctx)


# --- the real processes ----------------------------------------------------------------------
#: Every node of the graph: ACC and the emergency brake on, an open-loop command profile of
#: zero deceleration for the whole run (the command player stays up). Long enough for every
#: check here on a slow host (the module's tests took over 120 s there; the fixture stops the
#: graph when they are done).
SCENARIO = {
    "name": "parameters",
    "description": "every node up, for the parameter services test",
    "duration": 600.0,
    "road": {"mu": 1.0, "grade": 0.0},
    "ego": {"speed": 15.0},
    "vehicles": [{"id": 1, "gap": 40.0, "speed": [[0, 15.0], [600, 15.0]]}],
    "acc": {"enabled": True, "set_speed": 20.0, "time_gap": 1.8},  # 1.8: a time_gap option
    "emergency": {"enabled": True},
    "commands": [[0.0, 0.0], [600.0, 0.0]],
}
GRAPH_NODES = (*NODES, "command_player")
#: rclpy's own parameters, and the ones the nodes declare outside the specs (lockstep wiring)
ROS_OWN = {"use_sim_time", "start_type_description_service"}
WIRING = {"lockstep", "lockstep_peers", "start_after_subscribed", "start_after_commanding"}
#: Parameters rclpy applies at run time itself.
RCLPY_LIVE = {"use_sim_time"}


SERVICES = {
    "list_parameters": srv.ListParameters,
    "describe_parameters": srv.DescribeParameters,
    "get_parameters": srv.GetParameters,
    "set_parameters": srv.SetParameters,
}


class Client:
    """The service calls of ``ros2 param``, from a node of the test process."""

    def __init__(self, domain: int) -> None:
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = Node("param_test_client", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self._clients: dict[tuple[str, str], Any] = {}

    def call(self, node: str, service: str, timeout: float = 60.0, **request: Any) -> Any:
        """Call ``/<node>/<service>`` with a request of these fields; its response."""
        srv_type = SERVICES[service]
        key = (node, service)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, f"/{node}/{service}")
        cli = self._clients[key]
        deadline = time.monotonic() + timeout
        while not cli.service_is_ready():
            assert time.monotonic() < deadline, f"/{node}/{service} not served"
            self.ex.spin_once(timeout_sec=0.1)
        future = cli.call_async(srv_type.Request(**request))
        self.ex.spin_until_future_complete(
            future, timeout_sec=max(0.1, deadline - time.monotonic())
        )
        assert future.done(), f"/{node}/{service}: no answer within {timeout} s"
        return future.result()

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def _value(v: Any) -> Any:
    """The Python value of an rcl_interfaces ParameterValue."""
    from rclpy.parameter import parameter_value_to_python

    return parameter_value_to_python(v)


def _set(client: Client, node: str, name: str, value: Any) -> Any:
    from rclpy.parameter import Parameter

    p = Parameter(name, value=value).to_parameter_msg()
    (res,) = client.call(node, "set_parameters", parameters=[p]).results
    return res


@pytest.fixture(scope="module")
def graph(
    tmp_path_factory: pytest.TempPathFactory,
) -> Iterator[tuple[Client, Path, dict[str, str]]]:
    """One real-time graph of every node, the recorder included (start_graph.sh), for every
    check here; then stopped as a user stops it (SIGINT to each node, stop_graph.sh)."""
    tmp = tmp_path_factory.mktemp("params")
    sc = tmp / "parameters.yaml"
    sc.write_text(yaml.safe_dump(SCENARIO))
    run = tmp / "run"
    env = graph_run.graph_env(run)
    client = Client(int(env["ROS_DOMAIN_ID"]))
    try:
        subprocess.run(
            [str(ROOT / "scripts/start_graph.sh"), str(sc), str(tmp / "bag")],
            check=True,
            env=env,
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
        )
        yield client, run, env
    finally:
        client.close()
        subprocess.run([str(ROOT / "scripts/stop_graph.sh")], env=env, cwd=ROOT, check=False)


@pytest.mark.graph
def test_every_node_serves_its_declared_descriptors(graph: tuple[Any, ...]) -> None:
    """``ros2 param list`` + ``describe`` + ``get`` on every node, the plant included: each
    parameter of the node's specs is served with its declared type, range and read-only flag,
    its value of that type, and nothing the node would accept and then ignore is writable."""
    client = graph[0]
    for node in GRAPH_NODES:
        listed = client.call(node, "list_parameters")
        names = sorted(listed.result.names)
        specs = _specs(node) if node in NODES else {}
        assert set(specs) <= set(names), f"{node}: {set(specs) - set(names)} not served"
        assert set(names) - set(specs) <= ROS_OWN | WIRING, f"{node}: undeclared {names}"
        descs = client.call(node, "describe_parameters", names=names).descriptors
        values = client.call(node, "get_parameters", names=names)
        for name, d, v in zip(names, descs, values.values, strict=True):
            assert d.name == name
            if name in specs:
                _check(specs[name], d)
                assert v.type == d.type, f"{node} {name}: value of type {v.type}"
            elif not d.read_only:
                assert name in RCLPY_LIVE, f"{node} {name}: writable, and nothing applies it"


@pytest.mark.graph
def test_parameter_sets_through_the_service(graph: tuple[Any, ...]) -> None:
    """``ros2 param set``: a read-only parameter is refused with the reason (the recorder's
    compression, a controller gain, a plant parameter), an out-of-range value is refused and
    the old one kept, an in-range change of a live parameter (the ACC's time gap) is applied
    and the ACC then works with it (/acc/status)."""
    from ebooster_msgs.msg import AccStatus

    client = graph[0]
    for node, name, value in (
        ("recorder", "compression", "lz4"),
        ("pressure_controller", "gains.pressure_kp", 1.0),
        ("plant", "real_time_factor", 2.0),
        ("inverse_model", "arbitration.max_deceleration", 5.0),
    ):
        res = _set(client, node, name, value)
        assert not res.successful and "read-only" in res.reason, (node, name, res.reason)
    old = _value(client.call("acc_planner", "get_parameters", names=["set_speed"]).values[0])
    res = _set(client, "acc_planner", "set_speed", 100.0)
    assert not res.successful and "set_speed" in res.reason
    got = client.call("acc_planner", "get_parameters", names=["set_speed"])
    assert _value(got.values[0]) == old
    gaps = yaml.safe_load((CONFIG / "acc_planner.yaml").read_text())
    options = gaps["acc_planner"]["ros__parameters"]["time_gap_options"]
    new = float(next(g for g in options if g != 1.8))  # another option than the scenario's
    res = _set(client, "acc_planner", "time_gap", new)
    assert res.successful, res.reason
    got = client.call("acc_planner", "get_parameters", names=["time_gap"])
    assert _value(got.values[0]) == new
    seen: list[float] = []
    client.node.create_subscription(
        AccStatus, "/acc/status", lambda m: seen.append(m.time_gap), 10
    )
    deadline = time.monotonic() + 20.0
    while new not in seen and time.monotonic() < deadline:
        client.ex.spin_once(timeout_sec=0.1)
    assert new in seen, f"/acc/status time_gap {seen[-3:]}, set {new}"


@pytest.mark.graph
def test_graph_nodes_stop_on_sigint_without_a_traceback(graph: tuple[Any, ...]) -> None:
    """Stopped as a user stops the graph (stop_graph.sh: SIGINT to each node, SIGTERM and
    SIGKILL only for one that does not stop within 5 s), after the calls above: every node
    stops on the SIGINT and its log holds no traceback."""
    _, run, env = graph
    out = subprocess.run(
        [str(ROOT / "scripts/stop_graph.sh")], env=env, cwd=ROOT, capture_output=True, text=True
    )
    assert "did not stop" not in out.stdout, out.stdout
    logs = {p.stem: p.read_text(errors="replace") for p in (run / "logs").glob("*.log")}
    assert set(GRAPH_NODES) <= set(logs)
    for node, text in logs.items():
        assert "Traceback" not in text, f"{node}:\n{text[-2000:]}"
