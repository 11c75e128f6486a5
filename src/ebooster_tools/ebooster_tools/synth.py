"""Synthetic ebooster bags with known, analytic signals (tests and the analysis benchmark).

The signals repeat every ``PERIOD`` = 20 s (t = time since the start of the bag [s]):

* pressure target (100 Hz): 50 bar for t mod 20 in [2, 8), 30 + 20 sin(2 pi (t mod 20 - 10)/4)
  bar in [10, 18), else 0; the true wheel pressures follow it as a first-order lag with
  ``TAU`` = 50 ms (exact discrete solution per 1 ms sample), so the 0 -> 50 bar step has a
  10-90 % rise time of TAU ln 9 and settles within 1 bar (2 %) after TAU ln 50;
* deceleration command (50 Hz): 2 m/s^2 for t mod 20 in [2, 8), else 0;
* vehicle speed 15 + 5 cos(2 pi t / 20) m/s, its derivative as the acceleration (largest
  deceleration 5 pi / 10 m/s^2), gap 30 + 10 sin(2 pi t / 60) m;
* I* = 10 sin(2 pi t / 5) A (rms 10 / sqrt 2), split 0.5 / 0.3 / 0.1 / 0.1 into feedback,
  friction, load and inertia; motor mode ACTIVE while the target is > 0, else IDLE;
* fault code 3 from ``duration - 1`` s on (truth.fault);
* 1 kHz: /ebooster/state, /ebooster/motor_cmd, /plant/truth, /clock; 100 Hz /vehicle/state and
  /ebooster/pressure_target; 50 Hz /ebooster/decel_cmd; 1 Hz /diagnostics (variable layout).

Messages are built in bulk as numpy structured arrays (the layout :mod:`bulk` computes from the
definition) and written one second at a time in log-time order.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import lfilter  # type: ignore[import-untyped]

from ebooster_tools.bag import BagWriter, qos_dict
from ebooster_tools.bulk import compile_layout
from ebooster_tools.typestore import msgdef, project_typestore

PERIOD = 20.0
TAU = 0.05
T0_NS = 1_765_000_000_000_000_000  # bag start (a wall-clock epoch, as the graph's sim time)
BAR = 1e5

TOPICS = {
    "/ebooster/state": ("ebooster_msgs/msg/BoosterState", 1000, False),
    "/ebooster/motor_cmd": ("ebooster_msgs/msg/MotorCommand", 1000, True),
    "/plant/truth": ("ebooster_msgs/msg/PlantTruth", 1000, False),
    "/clock": ("rosgraph_msgs/msg/Clock", 1000, True),
    "/vehicle/state": ("ebooster_msgs/msg/VehicleState", 100, False),
    "/ebooster/pressure_target": ("ebooster_msgs/msg/PressureTarget", 100, True),
    "/ebooster/decel_cmd": ("ebooster_msgs/msg/DecelerationCommand", 50, True),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", 1, True),
}


def target_pressure(t: np.ndarray) -> np.ndarray:
    ph = np.mod(t, PERIOD)
    p = np.where((ph >= 2.0) & (ph < 8.0), 50.0, 0.0)
    sine = (ph >= 10.0) & (ph < 18.0)
    p = np.where(sine, 30.0 + 20.0 * np.sin(2 * np.pi * (ph - 10.0) / 4.0), p)
    return p * BAR


def decel_command(t: np.ndarray) -> np.ndarray:
    ph = np.mod(t, PERIOD)
    return np.where((ph >= 2.0) & (ph < 8.0), 2.0, 0.0)


class Lag:
    """Exact first-order lag of the 100 Hz held target, sampled at 1 kHz (streaming)."""

    def __init__(self) -> None:
        self.y = 0.0

    def run(self, t: np.ndarray) -> np.ndarray:
        # the target seen at 1 kHz is the 100 Hz sample held: value at floor(t, 10 ms)
        u = target_pressure(np.floor(np.round(t * 1000.0) / 10.0) / 100.0)
        a = math.exp(-0.001 / TAU)
        # y[k] = a y[k-1] + (1 - a) u[k], the exact zero-order-hold solution per 1 ms sample
        out, _ = lfilter([1.0 - a], [1.0, -a], u, zi=[a * self.y])
        self.y = float(out[-1])
        return np.asarray(out)


def template(ts: Any, msgtype: str) -> tuple[np.ndarray, Any]:
    cls = ts.types[msgtype]
    msg = _default(ts, msgtype, cls)
    raw = bytes(ts.serialize_cdr(msg, msgtype))
    layout = compile_layout(ts.fielddefs, msgtype, raw)
    return np.frombuffer(raw, dtype=np.uint8), layout


def _default(ts: Any, msgtype: str, cls: Any) -> Any:
    """A message with frame_id 'base_link' and zero numbers (strings empty otherwise)."""
    _, fields = ts.fielddefs[msgtype]
    kw: dict[str, Any] = {}
    for name, (kind, det) in fields:
        if kind == 2:
            kw[name] = _default(ts, det, ts.types[det])
            if det == "std_msgs/msg/Header":
                kw[name].frame_id = "base_link"
        elif kind == 1:
            kw[name] = "" if det[0] == "string" else (False if det[0] == "bool" else 0)
        elif kind == 3:
            sub = det[0]
            code = {"float64": np.float64, "bool": np.bool_, "uint8": np.uint8}[sub[1][0]]
            kw[name] = np.zeros(det[1], dtype=code)
        else:
            kw[name] = np.zeros(0, dtype=np.uint8) if det[0][0] == 1 else []
    return cls(**kw)


def block_rows(tpl: np.ndarray, layout: Any, n: int, values: dict[str, Any]) -> np.ndarray:
    rows = np.tile(tpl, (n, 1))
    arr = rows.view(layout.dtype)[:, 0]
    for k, v in values.items():
        arr[k] = v
    return rows


def stamp_columns(values: dict[str, Any], t_ns: np.ndarray, prefix: str = "header.stamp") -> None:
    values[f"{prefix}.sec"] = t_ns // 1_000_000_000
    values[f"{prefix}.nanosec"] = t_ns % 1_000_000_000


def signals(
    topic: str, t: np.ndarray, t_ns: np.ndarray, duration: float, lag: Lag
) -> dict[str, Any]:
    v: dict[str, Any] = {}
    if topic == "/clock":
        stamp_columns(v, t_ns, "clock")
        return v
    if topic != "/diagnostics":
        stamp_columns(v, t_ns)
    w = 2 * np.pi / PERIOD
    if topic == "/plant/truth":
        pw = lag.run(t)
        v["wheel_pressure"] = np.repeat(pw[:, None], 4, axis=1)
        v["mc_pressure"] = pw
        v["vehicle_speed"] = 15.0 + 5.0 * np.cos(w * t)
        v["vehicle_acceleration"] = -5.0 * w * np.sin(w * t)
        v["gap"] = 30.0 + 10.0 * np.sin(2 * np.pi * t / 60.0)
        v["lead_speed"] = 15.0
        v["current_q"] = 10.0 * np.sin(2 * np.pi * t / 5.0)
        v["road_mu"] = 1.0
        v["electrical_energy"] = 10.0 * t
        v["fault"] = np.where(t >= duration - 1.0, 3, 0)
    elif topic == "/ebooster/state":
        v["seq"] = np.round(t * 1000).astype(np.int64)
        v["mc_pressure"] = target_pressure(t)
        v["bus_voltage"] = 12.0
    elif topic == "/ebooster/motor_cmd":
        i = 10.0 * np.sin(2 * np.pi * t / 5.0)
        v["current_ref"] = i
        v["current_feedback"] = 0.5 * i
        v["current_friction"] = 0.3 * i
        v["current_load"] = 0.1 * i
        v["current_inertia"] = 0.1 * i
        v["mode"] = np.where(target_pressure(np.floor(np.round(t * 1000) / 10) / 100) > 0, 1, 0)
    elif topic == "/vehicle/state":
        v["speed"] = 15.0 + 5.0 * np.cos(w * t)
        v["acceleration"] = -5.0 * w * np.sin(w * t)
    elif topic == "/ebooster/pressure_target":
        p = target_pressure(t)
        v["pressure"] = p
        v["mode"] = np.where(p > 0, 1, 0)
    elif topic == "/ebooster/decel_cmd":
        v["deceleration"] = decel_command(t)
    return v


def write_synthetic_bag(
    path: Path,
    duration: float,
    compression: str = "zstd",
    writer: str = "ours",
    topics: tuple[str, ...] = tuple(TOPICS),
    progress: Callable[[float], None] | None = None,
) -> dict[str, int]:
    """Write the bag; returns the message count per topic. ``writer``: ours | rosbags."""
    ts = project_typestore()
    tpls = {tp: template(ts, TOPICS[tp][0]) for tp in topics}
    counts = {tp: 0 for tp in topics}
    lag = Lag()
    diag_cls = ts.types["diagnostic_msgs/msg/DiagnosticArray"]
    st_cls = ts.types["diagnostic_msgs/msg/DiagnosticStatus"]
    kv_cls = ts.types["diagnostic_msgs/msg/KeyValue"]
    hdr = ts.types["std_msgs/msg/Header"]
    tm = ts.types["builtin_interfaces/msg/Time"]

    def diag(t_ns: int, k: int) -> bytes:
        st = st_cls(
            level=0,
            name="/plant",
            message="ok",
            hardware_id="synth",
            values=[kv_cls(key="sim_time", value=f"{k:.1f}")],
        )
        m = diag_cls(
            header=hdr(stamp=tm(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id=""), status=[st]
        )
        return bytes(ts.serialize_cdr(m, "diagnostic_msgs/msg/DiagnosticArray"))

    if writer == "ours":
        bw = BagWriter(path, compression=compression, custom_data={"generator": "synth"})
        ids = {
            tp: bw.add_topic(
                tp,
                TOPICS[tp][0],
                msgdef(ts, TOPICS[tp][0]),
                ts.hash_rihs01(TOPICS[tp][0]),
                [qos_dict(TOPICS[tp][2])],
            )
            for tp in topics
        }

        def emit(tp: str, t_ns: int, raw: bytes) -> None:
            bw.write(ids[tp], t_ns, raw)

        close = bw.close
    elif writer == "rosbags":
        from rosbags.rosbag2 import StoragePlugin, Writer

        rw = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        rw.open()
        conns = {tp: rw.add_connection(tp, TOPICS[tp][0], typestore=ts) for tp in topics}

        def emit(tp: str, t_ns: int, raw: bytes) -> None:
            rw.write(conns[tp], t_ns, raw)

        close = rw.close
    else:
        raise ValueError(f"writer must be ours or rosbags, not {writer!r}")
    n_ms = round(duration * 1000)
    for s0 in range(0, n_ms, 1000):  # one second per block, written in log-time order
        block: list[tuple[int, int, str, bytes]] = []
        for order, tp in enumerate(topics):
            rate = TOPICS[tp][1]
            step = 1000 // rate
            k = np.arange(s0, min(s0 + 1000, n_ms), step, dtype=np.int64)
            k = k[k % step == 0]
            if not len(k):
                continue
            t_ns = T0_NS + k * 1_000_000
            t = k / 1000.0
            if tp == "/diagnostics":
                raws = [
                    diag(tn, kk / 1000.0) for kk, tn in zip(k.tolist(), t_ns.tolist(), strict=True)
                ]
            else:
                tpl, layout = tpls[tp]
                rows = block_rows(tpl, layout, len(k), signals(tp, t, t_ns, duration, lag))
                raws = [r.tobytes() for r in rows]
            block += [(tn, order, tp, raw) for tn, raw in zip(t_ns.tolist(), raws, strict=True)]
            counts[tp] += len(k)
        block.sort(key=lambda m: (m[0], m[1]))
        for tn, _, tp, raw in block:
            emit(tp, tn, raw)
        if progress is not None:
            progress(min(1.0, (s0 + 1000) / n_ms))
    close()
    return counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Write a synthetic ebooster bag")
    ap.add_argument("bag", type=Path)
    ap.add_argument("--duration", type=float, default=60.0, help="[s]")
    ap.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"))
    ap.add_argument("--writer", default="ours", choices=("ours", "rosbags"))
    ns = ap.parse_args(argv)
    comp = "" if ns.compression == "none" else ns.compression
    counts = write_synthetic_bag(ns.bag, ns.duration, comp, ns.writer)
    print(f"{ns.bag}: {sum(counts.values())} messages")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
