"""The lockstep graph (issue #8): two runs give the same bag, and a graph run agrees with the
offline runner (the same cores in one process, no DDS).

Both runs use the real node processes (scripts/start_graph.sh --lockstep) on a short open-loop
braking scenario: command_player -> inverse_model -> pressure_controller -> plant, recorded.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

import bagcheck
from conftest import CONFIG, run_graph
from ebooster_common import scenario as scenario_mod
from ebooster_tools import offline

#: Lockstep runs start at 2026-01-01T00:00:00Z (scripts/start_graph.sh --lockstep).
EPOCH_S = 1767225600
#: Protocol and wall-clock traffic: not part of the run's result.
NOT_COMPARED = {"/diagnostics", "/lockstep/ack", "/rosout"}

SCENARIO: dict[str, Any] = {
    "name": "lockstep_brake",
    "description": "open-loop 3 m/s^2 brake pulse from 15 m/s (test of the lockstep graph)",
    "duration": 3.0,
    "road": {"mu": 1.0, "grade": 0.0},
    "ego": {"speed": 15.0},
    "acc": {"enabled": False, "set_speed": 0.0, "time_gap": 1.8},
    "commands": [[0.0, 0.0], [0.3, 0.0], [0.8, 3.0], [2.2, 3.0], [2.6, 0.0], [3.0, 0.0]],
}


def _messages(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic not in NOT_COMPARED:
                out.setdefault(conn.topic, []).append(bytes(raw))
    return out


def _truth(bag: Path) -> dict[str, np.ndarray]:
    t, v, p = [], [], []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/plant/truth"]
        for conn, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            t.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
            v.append(m.vehicle_speed)
            p.append(m.wheel_pressure[0])
    t0 = t[0] - 1e-3  # the first sample is one tick after the start
    return {"t": np.array(t) - t0, "speed": np.array(v), "p": np.array(p)}


@pytest.fixture(scope="module")
def lockstep_bags(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    tmp = tmp_path_factory.mktemp("lockstep")
    sc_file = tmp / "lockstep_brake.yaml"
    sc_file.write_text(yaml.safe_dump(SCENARIO))
    bags = []
    for run in ("a", "b"):
        bag = tmp / f"bag_{run}"
        run_graph(str(sc_file), bag, tmp / f"run_{run}", 240.0, "--lockstep")
        bags.append(bag)
    return bags[0], bags[1], sc_file


@pytest.mark.graph
def test_two_lockstep_runs_give_identical_bags(lockstep_bags: tuple[Path, Path, Path]) -> None:
    """Strict equality of every message (the start-up hand-shake leaves no race: see
    lockstep.py, "Start"), from the start tick on: the command player's profile starts there."""
    _assert_identical(lockstep_bags[0], lockstep_bags[1])
    with AnyReader([lockstep_bags[0]]) as reader:
        conns = [c for c in reader.connections if c.topic == "/ebooster/decel_cmd"]
        conn, _, raw = next(reader.messages(connections=conns))
        first = reader.deserialize(raw, conn.msgtype).header.stamp
    assert (first.sec, first.nanosec) == (EPOCH_S, 0), "the profile starts at the start tick"


def _assert_identical(bag_a: Path, bag_b: Path) -> None:
    a, b = _messages(bag_a), _messages(bag_b)
    assert set(a) == set(b)
    for topic in ("/ebooster/state", "/ebooster/motor_cmd", "/plant/truth"):
        assert len(a[topic]) >= 2999, f"{topic}: {len(a[topic])} messages for 3 s at 1 kHz"
    assert len(a["/clock"]) >= 300  # at the clock-driven nodes' ticks (100 Hz and slower)
    assert len(a["/ebooster/pressure_target"]) >= 300
    assert len(a["/ebooster/decel_cmd"]) >= 140
    for topic in sorted(a):
        assert len(a[topic]) == len(b[topic]), topic
        diff = next((i for i, (x, y) in enumerate(zip(a[topic], b[topic])) if x != y), None)
        assert diff is None, f"{topic}: runs differ from message {diff} on"


@pytest.mark.graph
def test_lockstep_bag_decodes_with_the_standard_ros2msg_parser(
    lockstep_bags: tuple[Path, Path, Path],
) -> None:
    """Every message of every topic of a lockstep graph bag, read with the `mcap` package and
    decoded by mcap_ros2's DecoderFactory, equals the project's decoding field by field, and
    log_time never decreases in a file (tests/bagcheck.py)."""
    bag = lockstep_bags[0]
    assert bagcheck.compare_with_project_decoder(bag) > 3000 * 3 * 10
    assert len(list(bag.glob("*.mcap"))) == 1  # no jump back of the clock opened a second file


@pytest.mark.graph
def test_lockstep_graph_agrees_with_offline_run(lockstep_bags: tuple[Path, Path, Path]) -> None:
    """Offline and graph wire the same cores with the same transport on the 10 ms hops (an input
    is used from the tick after its stamp, ebooster_common.stamp_gate); on the 1 kHz hop the
    graph's plant runs its next tick on the controller's answer, offline one tick later
    (offline.py). Tolerances: wheel pressure within 1.0 bar RMS (peak ~25 bar), speed within
    0.03 m/s at every sample and 0.015 m/s at the end, ~2.5 x what that 1 ms leaves (measured:
    0.42 bar, 0.014 and 0.005 m/s; 0.39 bar, 0.015 and 0.015 m/s when offline also took every
    10 ms input at its stamp's own tick)."""
    g = _truth(lockstep_bags[0])
    sc = scenario_mod.load(lockstep_bags[2])
    tr = offline.run(sc, CONFIG)
    t_off = np.array(tr.t)
    p_off = np.interp(g["t"], t_off, np.array(tr.p_wheel))
    v_off = np.interp(g["t"], t_off, np.array(tr.speed))
    assert g["p"].max() > 15e5, "the brake pulse must build pressure in the graph"
    rms = math.sqrt(float(np.mean((g["p"] - p_off) ** 2)))
    assert rms < 1.0e5, f"pressure RMS difference {rms / 1e5:.2f} bar"
    assert float(np.max(np.abs(g["speed"] - v_off))) < 0.03
    assert abs(g["speed"][-1] - v_off[-1]) < 0.015
    assert g["speed"][-1] < 15.0 - 1.5  # ~1.4 s at ~3 m/s^2 took more than 1.5 m/s off
