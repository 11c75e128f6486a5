"""Bags: writer/reader round trips, other writers' bags, bulk decode == rosbags, analysis
figures against hand-computed values, and real recorder/replayer processes (SIGTERM, SIGKILL,
replay timing)."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

import bagcheck
from ebooster_tools import analyse, bagtool, compare, mcapio, synth
from ebooster_tools.bag import (
    BagReader,
    BagWriter,
    GraphClockWriter,
    bag_files,
    qos_dict,
    recover,
    restamp,
    scenario_epoch,
)
from ebooster_tools.bulk import get_path
from ebooster_tools.typestore import msgdef, project_typestore

ROOT = Path(__file__).resolve().parents[1]


def _value(msg: Any, path: str) -> Any:
    v = get_path(msg, path)
    return v


def _assert_same(bulk: np.ndarray, ref: list[Any], what: str) -> None:
    if bulk.dtype == object:
        assert list(bulk) == ref, what
    else:
        np.testing.assert_array_equal(bulk, np.asarray(ref), err_msg=what)


def _compare_bulk_with_rosbags(bag: Path) -> int:
    """Every field of every message: BagReader's bulk columns == rosbags' deserialised objects."""
    checked = 0
    with BagReader(bag) as r, AnyReader([bag]) as ar:
        got = r.read({t: None for t in r.topics})
        for topic, (t_bulk, cols) in got.items():
            conns = [c for c in ar.connections if c.topic == topic]
            ref_t, msgs = [], []
            for conn, t, raw in ar.messages(connections=conns):
                ref_t.append(t)
                msgs.append(ar.deserialize(raw, conn.msgtype))
            np.testing.assert_array_equal(t_bulk, np.asarray(ref_t, dtype=np.int64))
            for f, col in cols.items():
                _assert_same(col, [_value(m, f) for m in msgs], f"{topic} {f}")
                checked += len(col)
    return checked


def test_round_trip_every_field_split_and_lz4(tmp_path: Path) -> None:
    ts = project_typestore()
    bag = tmp_path / "rt"
    w = BagWriter(bag, compression="lz4", chunk_size=64 * 1024, split_size=400_000)
    mt = "ebooster_msgs/msg/DecelerationCommand"
    mt2 = "geometry_msgs/msg/AccelStamped"
    a = w.add_topic("/ebooster/decel_cmd", mt, msgdef(ts, mt), "", [qos_dict(True)])
    b = w.add_topic("/ebooster/accel_cmd", mt2, msgdef(ts, mt2), "", [qos_dict(True)])
    cls, acc = ts.types[mt], ts.types[mt2]
    hdr, tm = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    vec, tw = ts.types["geometry_msgs/msg/Vector3"], ts.types["geometry_msgs/msg/Accel"]
    rng = np.random.default_rng(1)
    written: list[tuple[str, int, bytes]] = []
    for i in range(6000):
        t = 1_000_000_000 + i * 1_000_000
        h = hdr(stamp=tm(sec=i, nanosec=i * 7), frame_id="base_link" if i % 3 else "")
        m = cls(
            header=h,
            deceleration=float(rng.normal()),
            source=i % 3,
            source_id="x" * (i % 5),  # variable length strings: several layouts + fallback
            is_defined_jerk_limit=bool(i % 2),
            jerk_limit=2.5,
        )
        raw = bytes(ts.serialize_cdr(m, mt))
        w.write(a, t, raw)
        written.append(("/ebooster/decel_cmd", t, raw))
        if i % 2 == 0:
            m2 = acc(
                header=h, accel=tw(linear=vec(x=-float(i), y=0.5, z=0.0), angular=vec(0, 0, 1))
            )
            raw2 = bytes(ts.serialize_cdr(m2, mt2))
            w.write(b, t, raw2)
            written.append(("/ebooster/accel_cmd", t, raw2))
    w.close()
    files = bag_files(bag)
    assert len(files) >= 2  # split by size
    with BagReader(bag) as r:
        assert r.complete
        assert r.topics["/ebooster/decel_cmd"].count == 6000
        back = list(r.raw_messages())
    assert sorted(back) == sorted(written)  # raw bytes exactly as written
    assert _compare_bulk_with_rosbags(bag) > 6000 * 6
    with AnyReader([bag]) as ar:  # metadata and files readable by rosbags
        assert ar.message_count == 9000
        assert {c.topic for c in ar.connections} == {"/ebooster/decel_cmd", "/ebooster/accel_cmd"}


def test_every_message_decodes_with_the_standard_ros2msg_parser(tmp_path: Path) -> None:
    """Every message of every topic of a bag written by BagWriter, read with the `mcap`
    package and decoded by mcap_ros2's DecoderFactory, equals the project's decoding field by
    field; the schemas carry std_msgs/Header and builtin_interfaces/Time sections, as rosbag2
    writes them (a ROS 1 ``time stamp`` fails: "Parsing for type time is not implemented")."""
    bag = tmp_path / "std"
    synth.write_synthetic_bag(bag, 3.0)
    assert bagcheck.compare_with_project_decoder(bag) > 3000 * 60
    ts = project_typestore()
    text = msgdef(ts, "ebooster_msgs/msg/BoosterState")
    assert "\nstd_msgs/Header header\n" in text
    assert "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id" in text
    assert "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec" in text


def _log_times(path: Path) -> list[int]:
    with path.open("rb") as f:
        return [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]


def test_log_time_never_decreases_within_a_file(tmp_path: Path) -> None:
    """A message older than the file's newest (the graph's clock jumped back) starts a new
    file; nothing is lost, every file is in order, rosbags reads the whole bag."""
    ts = project_typestore()
    mt = "rosgraph_msgs/msg/Clock"
    bag = tmp_path / "jump"
    times = [10, 20, 20, 30, 5, 6, 40, 1]
    with BagWriter(bag, chunk_size=64) as w:
        tid = w.add_topic("/clock", mt, msgdef(ts, mt), "", [qos_dict(True)])
        for i, t in enumerate(times):
            w.write(tid, t, bytes([0, 1, 0, 0, i, 0, 0, 0, 0, 0, 0, 0]))
    files = bag_files(bag)
    assert [_log_times(f) for f in files] == [[10, 20, 20, 30], [5, 6, 40], [1]]
    with AnyReader([bag]) as ar:
        assert ar.message_count == len(times)
    with BagReader(bag) as r:
        assert sorted(t for _, t, _ in r.raw_messages()) == sorted(times)


def test_graph_clock_writer_holds_what_comes_before_the_first_clock(tmp_path: Path) -> None:
    """Messages taken while the node clock reads 0 (use_sim_time, no /clock yet) get the
    clock's first reading; without a clock, the hold's limit and close write them at the wall
    clock's time (a later, earlier sim time then opens a new file): none is lost."""
    ts = project_typestore()
    mt = "rosgraph_msgs/msg/Clock"
    bag = tmp_path / "gc"
    w = BagWriter(bag)
    tid = w.add_topic("/clock", mt, msgdef(ts, mt), "", [qos_dict(True)])
    wall_now = [0]
    out = GraphClockWriter(w, lambda: wall_now[0], limit=3)
    t0, wall = 1_000_000_000_000, 1_000_000_004_000  # wall 4 us ahead of sim time
    msg = [bytes([0, 1, 0, 0, i, 0, 0, 0, 0, 0, 0, 0]) for i in range(9)]
    out.write(tid, 0, msg[0])
    out.write(tid, 0, msg[1])
    assert w.message_count == 0
    out.write(tid, t0, msg[2])
    out.write(tid, t0 + 1000, msg[3])
    wall_now[0] = wall + 16
    for i in (4, 5, 6):  # the clock stops reading (a new node clock): the limit is 3
        out.write(tid, 0, msg[i])
    assert out.released_at_wall == 3
    out.write(tid, 0, msg[7])
    wall_now[0] = wall + 30
    out.close()
    assert out.released_at_wall == 4
    files = bag_files(bag)
    assert [_log_times(f) for f in files] == [
        [t0, t0, t0, t0 + 1000, wall + 16, wall + 16, wall + 16, wall + 30]
    ]
    with BagReader(bag) as r:
        assert [raw for _, _, raw in r.raw_messages()] == msg[:8]
    with pytest.raises(ValueError, match="limit must be >= 1"):
        GraphClockWriter(w, lambda: 0, limit=0)


def test_bags_written_by_rosbags_and_bulk_equals_rosbags(tmp_path: Path) -> None:
    bag = tmp_path / "rb"
    topics = ("/ebooster/state", "/plant/truth", "/ebooster/pressure_target", "/diagnostics")
    synth.write_synthetic_bag(bag, 3.0, writer="rosbags", topics=topics)
    with BagReader(bag) as r:
        assert r.topics["/plant/truth"].count == 3000
    assert _compare_bulk_with_rosbags(bag) > 3000 * 40
    m = analyse.metrics(analyse.load(bag, progress=False))
    assert m["speed_start_mps"] == pytest.approx(20.0)
    assert m["pressure_target_max_bar"] == pytest.approx(50.0)


def test_analysis_against_hand_values(tmp_path: Path) -> None:
    bag = tmp_path / "syn"
    dur = 22.0
    synth.write_synthetic_bag(bag, dur)
    out = tmp_path / "rep"
    m = analyse.analyse(bag, out, progress=False)
    # by hand, from the generator's formulas (see ebooster_tools.synth)
    t = np.arange(0, round(dur * 1000)) / 1000.0
    w = 2 * math.pi / synth.PERIOD
    assert m["duration_s"] == pytest.approx(dur - 0.001, abs=1e-6)
    assert m["speed_start_mps"] == pytest.approx(20.0)
    assert m["speed_min_mps"] == pytest.approx(float((15 + 5 * np.cos(w * t)).min()), abs=1e-9)
    assert m["max_deceleration_mps2"] == pytest.approx(5 * w, rel=1e-6)
    assert m["min_gap_m"] == pytest.approx(float((30 + 10 * np.sin(2 * np.pi * t / 60)).min()))
    assert m["collision"] is False
    assert m["faults"] == {"3": pytest.approx(dur - 1.0)}
    assert m["step_rise_time_s"] == pytest.approx(synth.TAU * math.log(9), abs=1.5e-3)
    assert m["step_settling_time_s"] == pytest.approx(synth.TAU * math.log(50), abs=1.5e-3)
    assert m["step_overshoot_bar"] == pytest.approx(0.0, abs=1e-9)
    assert m["step_to_bar"] == pytest.approx(50.0)
    assert m["current_max_a"] == pytest.approx(10.0, abs=1e-6)
    i_ref = 10 * np.sin(2 * np.pi * t / 5)
    assert m["current_rms_a"] == pytest.approx(math.sqrt(float(np.mean(i_ref**2))), rel=1e-9)
    held_t = np.floor(np.round(t * 1000) / 10) / 100
    active = float(np.mean(synth.target_pressure(held_t) > 0))
    assert m["motor_mode_share"]["ACTIVE"] == pytest.approx(active, abs=5e-5)  # 4 decimals
    # pressure error: plain recursion of the 1 ms first-order lag on the 10 ms-held target
    a = math.exp(-0.001 / synth.TAU)
    held = synth.target_pressure(np.floor(np.round(t * 1000) / 10) / 100) / 1e5
    y, err = 0.0, []
    for u in held:
        y = a * y + (1 - a) * u
        err.append(y - u)
    e = np.asarray(err)
    assert m["pressure_rms_error_bar"] == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-6)
    assert m["pressure_max_abs_error_bar"] == pytest.approx(np.abs(e).max(), rel=1e-6)
    # actuator figures (full rate): the 2 m/s^2 command step is 20 m/s^3 over 100 ms, the
    # energy 10 J/s, a 0.2 Hz I* has nothing above 10 Hz, a rotor at rest never reverses
    assert m["actuator_request_rate_max_mps3"] == pytest.approx(20.0, rel=1e-6)
    assert m["actuator_electrical_energy_j"] == pytest.approx(10.0 * (dur - 0.001), rel=1e-5)
    assert m["actuator_current_hf_rms_a"] < 0.05
    assert m["actuator_reversals_per_s"] == 0.0
    assert m["actuator_ego_jerk_max_mps3"] == pytest.approx(5 * w * w, rel=0.02)
    for png in ("summary", "fig7_pressure", "fig8_step", "fig10_following", "current", "modes"):
        p = out / f"{png}.png"
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        assert f"{png}.png" in (out / "report.html").read_text()
    # bounded memory: coarse bins leave the full-rate (exact) figures unchanged
    coarse = analyse.metrics(analyse.load(bag, progress=False, max_points=2000))
    for k in ("max_deceleration_mps2", "current_rms_a", "pressure_rms_error_bar", "min_gap_m"):
        assert coarse[k] == pytest.approx(m[k], rel=1e-9), k
    # compare: a run against itself has zero deltas
    res = compare.compare(bag, bag, tmp_path / "cmp", progress=False)
    assert all(v["delta"] in (0.0, None) for v in res["metrics"].values())
    assert (tmp_path / "cmp" / "compare.png").exists()


def test_torn_file_is_read_and_recovered(tmp_path: Path) -> None:
    bag = tmp_path / "torn"
    synth.write_synthetic_bag(bag, 4.0, topics=("/ebooster/state", "/ebooster/decel_cmd"))
    f = bag_files(bag)[0]
    with mcapio.McapReader(f) as r:
        chunks = r.chunk_infos()
    assert len(chunks) >= 3
    last = chunks[-1]
    cut = last.chunk_start_offset + last.chunk_length // 2  # killed while writing the last chunk
    f.write_bytes(f.read_bytes()[:cut])
    with BagReader(bag) as r:
        assert not r.complete
        n = r.message_count
    assert 0 < n < 4000 + 200  # the torn chunk's messages are gone, the others are there
    assert "NOT closed" in bagtool.info(bag)
    lines = recover(bag)
    assert any("recovered" in x for x in lines)
    with AnyReader([bag]) as ar:
        assert ar.message_count == n
    assert not (tmp_path / "nothing").exists()
    assert bagtool.main(["info", str(tmp_path / "nothing")]) == 2
    assert analyse.main([str(tmp_path / "nothing")]) == 2


def test_restamp_and_epoch(tmp_path: Path) -> None:
    ts = project_typestore()
    mt = "ebooster_msgs/msg/DecelerationCommand"
    cls = ts.types[mt]
    hdr, tm = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    m = cls(
        header=hdr(stamp=tm(sec=10, nanosec=900_000_000), frame_id="base_link"),
        deceleration=1.5,
        source=0,
        source_id="a",
        is_defined_jerk_limit=False,
        jerk_limit=0.0,
    )
    raw = bytes(ts.serialize_cdr(m, mt))
    back = ts.deserialize_cdr(restamp(raw, 250_000_000), mt)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (11, 150_000_000)
    assert back.deceleration == 1.5 and back.source_id == "a"
    m.header.stamp = tm(sec=0, nanosec=0)
    zero = bytes(ts.serialize_cdr(m, mt))
    assert restamp(zero, 5) == zero  # a zero stamp means "now" and stays so
    bag = tmp_path / "ep"
    synth.write_synthetic_bag(bag, 1.0, topics=("/ebooster/state",))
    with BagReader(bag) as r:
        assert scenario_epoch(r) == synth.T0_NS


# ---- real processes ----------------------------------------------------------------------------
def _env(tmp_path: Path) -> dict[str, str]:
    """The real-process tests' environment: their own ROS domain (``EBOOSTER_GRAPH_DOMAIN``
    if set, a user's own, else 56) and run directory."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = os.environ.get("EBOOSTER_GRAPH_DOMAIN") or "56"
    env["EBOOSTER_RUN_DIR"] = str(tmp_path / "run")
    return env


def _recorder(
    out: Path, env: dict[str, str], *extra: str, topics: str = "['/ebooster/decel_cmd']"
) -> subprocess.Popen[bytes]:
    exe = ROOT / "install/ebooster_tools/lib/ebooster_tools/recorder"
    return subprocess.Popen(
        [
            str(exe),
            "--ros-args",
            "-p",
            f"output:={out}",
            "-p",
            "chunk_interval_s:=0.2",
            "-p",
            f"topics:={topics}",
            *extra,
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


@pytest.mark.graph
def test_recorder_sigterm_sigkill_and_replay_timing(tmp_path: Path) -> None:
    """Replay a bag (50 Hz commands) into two recorders: one stopped by SIGTERM
    (everything there, the commands' timing as recorded), one killed by SIGKILL mid-run
    (readable up to its last chunk, then recovered for rosbags)."""
    src = tmp_path / "src"
    synth.write_synthetic_bag(src, 6.0, topics=("/ebooster/decel_cmd",))
    env = _env(tmp_path)
    good, killed = tmp_path / "good", tmp_path / "killed"
    rec1 = _recorder(good, env, "-p", "compression:=lz4")
    rec2 = _recorder(killed, env)
    try:
        time.sleep(3.0)  # recorder start-up and discovery
        play = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "ebooster_tools.replay",
                str(src),
                "--quiet",
                "--delay",
                "20",
                "--subscribers",
                "2",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:  # SIGKILL once two seconds of commands are on disk
            time.sleep(0.2)
            try:
                with BagReader(killed) as r:
                    if r.message_count >= 100:
                        break
            except (FileNotFoundError, KeyError, mcapio.McapError):
                continue
        rec2.send_signal(signal.SIGKILL)
        rec2.wait(timeout=10)
        assert play.wait(timeout=60) == 0, play.stderr.read() if play.stderr else ""
        time.sleep(1.0)
        rec1.send_signal(signal.SIGTERM)
        assert rec1.wait(timeout=20) == 0
    finally:
        for p in (rec1, rec2):
            if p.poll() is None:
                p.kill()
                p.wait()
    with BagReader(src) as r:
        orig = r.read({"/ebooster/decel_cmd": ["deceleration"]})["/ebooster/decel_cmd"][0]
        orig_raw = [raw for _, _, raw in r.raw_messages(["/ebooster/decel_cmd"])]
    with BagReader(good) as r:
        assert r.complete
        rec_t = r.read({"/ebooster/decel_cmd": ["deceleration"]})["/ebooster/decel_cmd"][0]
        rec_raw = [raw for _, _, raw in r.raw_messages(["/ebooster/decel_cmd"])]
    # reliable commands: all from the moment the recorder matched the publisher (discovery
    # takes a moment on a loaded machine, as with ros2 bag), in order, byte for byte
    k = len(orig_raw) - len(rec_raw)
    have = set(rec_raw)
    missing = [i for i, raw in enumerate(orig_raw) if raw not in have]
    assert 0 <= k <= 25 and rec_raw == orig_raw[k:], f"missing {missing} of {len(orig_raw)}"
    orig = orig[k:]
    jitter = (rec_t - rec_t[0]) - (orig - orig[0])
    # wall-clock timing, seen through a second Python process (the recorder's receive time):
    # well under a millisecond per command on a quiet machine, but a loaded 2-core machine
    # (load average 8 while this was written) delays either process by 10-100 ms now and then.
    # So: median and end (no drift: the schedule is absolute, a stalled replayer catches up)
    # within 0.1 s, nothing beyond 1 s. The sim-time check of the commands-only test below is
    # the tight one.
    err = np.abs(jitter) * 1e-9
    assert np.median(err) < 0.1, f"median timing error {np.median(err) * 1e3:.1f} ms"
    tail = err[-len(err) // 5 :]
    assert np.median(tail) < 0.1, f"drift: {np.median(tail) * 1e3:.1f} ms at the end"
    assert err.max() < 1.0, f"largest timing error {err.max() * 1e3:.0f} ms"
    # the killed recorder: readable as is, up to its last chunk
    with BagReader(killed) as r:
        assert not r.complete
        n_killed = r.topics["/ebooster/decel_cmd"].count
        got = [raw for _, _, raw in r.raw_messages(["/ebooster/decel_cmd"])]
    assert 50 < n_killed < len(orig_raw)
    j = orig_raw.index(got[0])
    assert got == orig_raw[j : j + len(got)]  # a run of what was sent, nothing garbled
    recover(killed)
    with AnyReader([killed]) as ar:
        assert (
            sum(c.msgcount for c in ar.connections if c.topic == "/ebooster/decel_cmd") == n_killed
        )


@pytest.mark.graph
def test_recorder_log_time_on_the_graph_clock_from_before_the_first_clock(tmp_path: Path) -> None:
    """A recorder on sim time hears commands before any /clock, then a /clock that runs 1 s
    behind the wall clock (sim time trails the wall in a real-time run, by a few ms there).
    log_time is on the graph's clock and never decreases in the one file: the early commands
    are written at the clock's first reading, not at their wall-clock receive time (which
    lies ahead of the sim time that follows: the start of a real-time bag went back in time)."""
    import rclpy
    from ebooster_msgs.msg import DecelerationCommand
    from rclpy.context import Context
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    env = _env(tmp_path)
    bag = tmp_path / "clocked"
    rec = _recorder(
        bag,
        env,
        "-p",
        "use_sim_time:=true",
        topics="['/ebooster/decel_cmd', '/clock']",
    )
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("clock_test_publisher", context=ctx)
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    cmd_pub = node.create_publisher(DecelerationCommand, "/ebooster/decel_cmd", reliable)
    clock_pub = node.create_publisher(Clock, "/clock", reliable)
    sent_clock: list[int] = []
    try:
        deadline = time.monotonic() + 30.0
        while cmd_pub.get_subscription_count() == 0 or clock_pub.get_subscription_count() < 2:
            assert time.monotonic() < deadline, "the recorder did not subscribe"
            time.sleep(0.1)  # the recorder's /clock topic and its node clock's time source
        time.sleep(0.5)
        for i in range(100):
            if i >= 50:  # from here on, a graph clock 1 s behind the wall clock
                t = time.time_ns() - 1_000_000_000
                sent_clock.append(t)
                c = Clock()
                c.clock.sec, c.clock.nanosec = divmod(t, 1_000_000_000)
                clock_pub.publish(c)
            m = DecelerationCommand()
            m.deceleration = float(i)
            cmd_pub.publish(m)
            time.sleep(0.01)
        time.sleep(1.0)
        rec.send_signal(signal.SIGINT)
        assert rec.wait(timeout=20) == 0
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        if rec.poll() is None:
            rec.kill()
            rec.wait()
    files = bag_files(bag)
    assert len(files) == 1
    with files[0].open("rb") as f:
        got = [
            (c.topic, m.log_time, m.data)
            for _, c, m in make_reader(f).iter_messages(log_time_order=False)
        ]
    times = [t for _, t, _ in got]
    assert times == sorted(times), "log_time went back within the file"
    cmds = [(t, raw) for topic, t, raw in got if topic == "/ebooster/decel_cmd"]
    assert len(cmds) == 100  # reliable: none lost, the held ones included
    assert min(times) >= sent_clock[0] and max(times) <= sent_clock[-1]
    assert cmds[0][0] == cmds[49][0]  # the 50 held: one stamp, the clock's first reading


def test_bag_of_the_mcap_library_layout(tmp_path: Path) -> None:
    """ros2 bag record's layout (the C++ mcap writer): schemas and channels inside the chunks,
    no metadata.yaml next to a bare file; also torn, then recovered and reindexed."""
    from mcap.writer import CompressionType, Writer

    ts = project_typestore()
    mt = "ebooster_msgs/msg/BoosterState"
    bag = tmp_path / "lib"
    bag.mkdir()
    f = bag / "lib_0.mcap"
    src = tmp_path / "src"
    synth.write_synthetic_bag(src, 3.0, topics=("/ebooster/state",))
    with BagReader(src) as r:
        msgs = list(r.raw_messages())
    with f.open("wb") as fh:
        w = Writer(fh, chunk_size=20_000, compression=CompressionType.LZ4)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(mt, "ros2msg", msgdef(ts, mt).encode())
        cid = w.register_channel("/ebooster/state", "cdr", sid, {"offered_qos_profiles": ""})
        for i, (_, t, raw) in enumerate(msgs):
            w.add_message(cid, log_time=t, data=raw, publish_time=t, sequence=i)
        w.finish()
    with BagReader(f) as r:  # one bare file
        assert r.topics["/ebooster/state"].count == 3000
        t, cols = r.read({"/ebooster/state": ["seq", "mc_pressure"]})["/ebooster/state"]
    np.testing.assert_array_equal(cols["seq"], np.arange(3000))
    bagtool.main(["reindex", str(bag)])
    assert _compare_bulk_with_rosbags(bag) >= 3000 * 15
    data = f.read_bytes()
    f.write_bytes(data[: len(data) * 2 // 3])  # torn: no summary, channels only in chunks
    with BagReader(bag) as r:
        n = r.topics["/ebooster/state"].count
    assert 1000 < n < 3000
    recover(bag)
    with AnyReader([bag]) as ar:
        assert ar.message_count == n


@pytest.mark.graph
def test_commands_only_replay_drives_a_new_run(tmp_path: Path) -> None:
    """Regression replay: a recorded run's commands go into a new plant run at the same
    scenario times, re-stamped into the new run's time; a recorder on sim time checks it."""
    full, src = tmp_path / "full", tmp_path / "old"
    synth.write_synthetic_bag(full, 5.0, topics=("/ebooster/state", "/ebooster/decel_cmd"))
    # the old run: its state samples, and commands from 3 s on (the new plant's first samples
    # reach the replayer after DDS discovery, which takes up to a second or two under load)
    with BagReader(full) as r, BagWriter(src) as w:
        ids = {t: w.add_topic(t, m.msgtype, m.msgdef, "", m.qos) for t, m in r.topics.items()}
        for topic, t, raw in r.raw_messages():
            if topic == "/ebooster/state" or t >= synth.T0_NS + 3_000_000_000:
                w.write(ids[topic], t, raw)
    env = _env(tmp_path)
    new, states = tmp_path / "new", tmp_path / "states"
    # two recorders, so that the 1 kHz state stream does not delay the commands' receive times
    rec = _recorder(new, env, "-p", "use_sim_time:=true")
    rec_s = _recorder(states, env, "-p", "topics:=['/ebooster/state']")
    rep = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ebooster_tools.replay",
            str(src),
            "--commands-only",
            "--quiet",
            "--commands",
            "/ebooster/decel_cmd",
            "--delay",
            "20",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        assert rep.stderr is not None
        line = rep.stderr.readline()  # subscribers matched (or --delay passed): plant may start
        assert b"waiting for the plant" in line, line
        subprocess.run(
            [
                str(ROOT / "scripts/start_node.sh"),
                "plant",
                "--ros-args",
                "-p",
                "plant:scenario:=smoke_follow",
            ],
            check=True,
            env=env,
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
        )
        assert rep.wait(timeout=90) == 0, rep.stderr.read() if rep.stderr else ""
        time.sleep(1.0)
    finally:
        subprocess.run(
            [str(ROOT / "scripts/stop_node.sh"), "plant"],
            env=env,
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
        )
        if rep.poll() is None:
            rep.kill()
            rep.wait()
        for p in (rec, rec_s):
            p.send_signal(signal.SIGINT)
        for p in (rec, rec_s):
            p.wait(timeout=20)
    with BagReader(src) as r:
        epoch_old = scenario_epoch(r)
        old = r.read({"/ebooster/decel_cmd": ["header.stamp.sec", "header.stamp.nanosec"]})
    with BagReader(states) as r:
        epoch_new = scenario_epoch(r)
    with BagReader(new) as r:
        got = r.read({"/ebooster/decel_cmd": ["header.stamp.sec", "header.stamp.nanosec"]})
    t_old, c_old = old["/ebooster/decel_cmd"]
    t_new, c_new = got["/ebooster/decel_cmd"]

    def stamps(c: dict[str, np.ndarray]) -> np.ndarray:
        return c["header.stamp.sec"].astype(np.int64) * 10**9 + c["header.stamp.nanosec"]

    # every command, none from anywhere else (the replayer waits for the recorder's acks before
    # it exits, so the last one is not lost in the send queue)
    sent = set((stamps(c_old) - epoch_old).tolist())
    heard = set((stamps(c_new) - epoch_new).tolist())
    missing = sorted(x * 1e-9 for x in sent - heard)
    assert len(t_old) == 100 and len(t_new) == 100, f"missing at scenario s {missing}"

    np.testing.assert_array_equal(stamps(c_new) - (epoch_new - epoch_old), stamps(c_old))
    # scenario-time error of each command. The replayer learns the new run's time zero from
    # the plant's first samples, after DDS discovery (up to a second or more on a loaded
    # machine): commands due before that follow at once, late, never early (beyond the few ms
    # by which the recorder's own sim clock may lag /clock).
    signed = ((t_new - epoch_new) - (t_old - epoch_old)) * 1e-9
    assert signed.min() > -0.02, f"a command {-signed.min() * 1e3:.1f} ms early"
    err = np.abs(signed)
    assert np.median(err) < 0.02, f"median {np.median(err) * 1e3:.1f} ms"
    # a loaded 2-core machine also stalls the replayer now and then (sim time is paced to the
    # wall clock): no drift, the last fifth is on time
    tail = err[-len(err) // 5 :]
    assert np.median(tail) < 0.02, f"drift: {np.median(tail) * 1e3:.1f} ms at the end"
