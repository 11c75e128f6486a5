"""Benchmark of bag analysis: bulk decoding vs rosbags' per-message deserialiser; a 1-hour bag.

Part 1 (same bag, side by side): a synthetic bag (``ebooster_tools.synth``: BoosterState,
MotorCommand, PlantTruth and /clock at 1 kHz, pressure target and vehicle state at 100 Hz,
decel commands at 50 Hz, diagnostics at 1 Hz, zstd chunks) of ``--short`` seconds is read

* ``rosbags``: AnyReader.messages + deserialize of every message of the analysed topics, the
  analysed fields pulled into lists (what the analysis did before this tool existed);
* ``bulk decode``: ebooster_tools.bag.BagReader.batches, the same topics and fields as numpy
  columns;
* ``analyse (load)``: the whole streaming load of ebooster_tools.analyse (decode + exact
  accumulators + binned series), without figures;
* before any decoding, every message of every topic taken out of the file: the ``mcap``
  package's ``iter_messages`` (file order, log time and payload of each message into lists)
  against ``ebooster_tools.mcapio`` (each chunk decompressed with its message indexes as numpy
  arrays, payload offsets and lengths), the reason for mcapio's own chunk reader.

Part 2: a 1-hour bag of the same kind is analysed end to end (``python -m
ebooster_tools.analyse``: metrics + figures + report) in a child process; wall time and the
child's CPU time and peak RSS are reported (goal: < 60 s, < 1 GB).

    python benchmarks/bench_analyse.py [--short 120] [--long 3600] [--keep DIR]
                                       [--skip-long] [--skip-short]

Timings taken while other jobs run are marked "under load" by the caller; rerun on a quiet
machine for the README figures.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ebooster_tools.analyse import SPEC, load
from ebooster_tools.bag import BagReader, bag_files
from ebooster_tools.mcapio import McapReader, message_lengths, payload_offset
from ebooster_tools.synth import write_synthetic_bag


def bench_rosbags(bag: Path) -> tuple[float, float, int]:
    from rosbags.highlevel import AnyReader

    c0, t0 = time.process_time(), time.perf_counter()
    n = 0
    cols: dict[str, dict[str, list[object]]] = {}
    with AnyReader([bag]) as r:
        conns = [c for c in r.connections if c.topic in SPEC]
        for conn, _, raw in r.messages(connections=conns):
            msg = r.deserialize(raw, conn.msgtype)
            d = cols.setdefault(conn.topic, {})
            for f in SPEC[conn.topic]:
                obj = msg
                for part in f.split("."):
                    obj = getattr(obj, part, None)
                d.setdefault(f, []).append(obj)
            n += 1
    return time.perf_counter() - t0, time.process_time() - c0, n


def bench_bulk(bag: Path) -> tuple[float, float, int]:
    c0, t0 = time.process_time(), time.perf_counter()
    n = 0
    with BagReader(bag) as r:
        from ebooster_tools.analyse import _available

        fields = {t: _available(r, t, f) for t, f in SPEC.items() if t in r.topics}
        for b in r.batches(fields):
            n += len(b.t)
    return time.perf_counter() - t0, time.process_time() - c0, n


def bench_mcap_package(bag: Path) -> tuple[float, float, int]:
    from mcap.reader import make_reader

    c0, t0 = time.process_time(), time.perf_counter()
    n = 0
    for path in bag_files(bag):
        out: dict[int, tuple[list[int], list[bytes]]] = {}
        with path.open("rb") as f:
            for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
                ts, data = out.setdefault(channel.id, ([], []))
                ts.append(message.log_time)
                data.append(message.data)
                n += 1
    return time.perf_counter() - t0, time.process_time() - c0, n


def bench_mcapio(bag: Path) -> tuple[float, float, int]:
    c0, t0 = time.process_time(), time.perf_counter()
    n = 0
    for path in bag_files(bag):
        with McapReader(path) as r:
            for chunk in r.chunks():
                for idx in chunk.index.values():
                    payload_offset(idx["off"])
                    message_lengths(chunk, idx["off"])
                    n += len(idx)
    return time.perf_counter() - t0, time.process_time() - c0, n


def bench_load(bag: Path) -> tuple[float, float]:
    c0, t0 = time.process_time(), time.perf_counter()
    load(bag, progress=False)
    return time.perf_counter() - t0, time.process_time() - c0


def part1(short: Path, seconds: float) -> None:
    size = sum(p.stat().st_size for p in short.glob("*.mcap")) / 1e6
    t_rb, c_rb, n_rb = bench_rosbags(short)
    t_bulk, c_bulk, n_bulk = bench_bulk(short)
    t_load, c_load = bench_load(short)
    print(
        f"\nPart 1: {seconds:.0f} s synthetic bag, {size:.0f} MB zstd, "
        f"{n_rb} messages of the analysed topics"
    )
    print(
        f"| {'reader':28s} | {'wall [s]':>8s} | {'cpu [s]':>8s} | {'msgs/s (cpu)':>12s} "
        f"| {'x rosbags (cpu)':>15s} |"
    )
    print(f"|{'-' * 30}|{'-' * 10}|{'-' * 10}|{'-' * 14}|{'-' * 17}|")
    for name, t, c, n in (
        ("rosbags deserialize", t_rb, c_rb, n_rb),
        ("bulk decode (BagReader)", t_bulk, c_bulk, n_bulk),
        ("analyse load (bulk+metrics)", t_load, c_load, n_rb),
    ):
        print(f"| {name:28s} | {t:8.2f} | {c:8.2f} | {n / c:12.0f} | {c_rb / c:15.1f} |")
    t_pkg, c_pkg, n_pkg = bench_mcap_package(short)
    t_io, c_io, n_io = bench_mcapio(short)
    print(f"\nEvery message of every topic ({n_pkg}), before decoding:")
    print(f"| {'reader':28s} | {'wall [s]':>8s} | {'cpu [s]':>8s} | {'msgs/s (cpu)':>12s} |")
    print(f"|{'-' * 30}|{'-' * 10}|{'-' * 10}|{'-' * 14}|")
    for name, t, c, n in (
        ("mcap iter_messages", t_pkg, c_pkg, n_pkg),
        ("mcapio chunks + indexes", t_io, c_io, n_io),
    ):
        print(f"| {name:28s} | {t:8.2f} | {c:8.2f} | {n / c:12.0f} |")
    print(f"mcapio: {c_pkg / c_io:.0f} x fewer CPU seconds")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--short", type=float, default=120.0, help="[s] of the side-by-side bag")
    ap.add_argument("--long", type=float, default=3600.0, help="[s] of the long bag")
    ap.add_argument("--skip-long", action="store_true")
    ap.add_argument("--skip-short", action="store_true")
    ap.add_argument("--keep", type=Path, help="keep the bags in this directory")
    ns = ap.parse_args(argv)
    work = ns.keep or Path(tempfile.mkdtemp(prefix="bench_analyse_"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        short = work / "short"
        if not short.exists():
            t0 = time.perf_counter()
            write_synthetic_bag(short, ns.short)
            print(f"wrote {short} ({ns.short:.0f} s) in {time.perf_counter() - t0:.1f} s")
        if not ns.skip_short:
            part1(short, ns.short)
        if ns.skip_long:
            return 0
        long = work / "long"
        if not long.exists():
            t0 = time.perf_counter()
            write_synthetic_bag(long, ns.long)
            print(f"\nwrote {long} ({ns.long:.0f} s) in {time.perf_counter() - t0:.1f} s")
        with BagReader(long) as r:
            n_long, dur = r.message_count, r.duration
        size = sum(p.stat().st_size for p in long.glob("*.mcap")) / 1e6
        t0 = time.perf_counter()
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        before = ru0.ru_maxrss
        subprocess.run(
            [
                sys.executable,
                "-m",
                "ebooster_tools.analyse",
                str(long),
                "--out",
                str(work / "long_report"),
                "--quiet",
            ],
            check=True,
            stdout=subprocess.DEVNULL,
            env=dict(os.environ),
        )
        wall = time.perf_counter() - t0
        ru = resource.getrusage(resource.RUSAGE_CHILDREN)
        rss = ru.ru_maxrss
        cpu = ru.ru_utime + ru.ru_stime - ru0.ru_utime - ru0.ru_stime
        print(f"\nPart 2: {dur:.0f} s bag at 1 kHz, {n_long} messages, {size:.0f} MB zstd")
        name = "python -m ebooster_tools.analyse"
        print(
            f"| {'analyse (metrics+figures)':32s} | {'wall [s]':>8s} | {'cpu [s]':>8s} | "
            f"{'peak RSS [MB]':>13s} |"
        )
        print(f"|{'-' * 34}|{'-' * 10}|{'-' * 10}|{'-' * 15}|")
        print(f"| {name:32s} | {wall:8.1f} | {cpu:8.1f} | {max(rss, before) / 1024:13.0f} |")
        met = wall < 60 and max(rss, before) / 1024 < 1024
        print(f"goal: < 60 s and < 1024 MB: {'met' if met else 'NOT met'}")
    finally:
        if ns.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
