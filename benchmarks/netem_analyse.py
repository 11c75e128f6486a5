"""Figures of a benchmarks/netem_link.sh run, from its bag (recorded on the plant's side).

    python benchmarks/netem_analyse.py BAG [--label TEXT]

Steady braking window: from 1.5 s after the first non-zero pressure target to the last one
(minus 0.5 s). Reported: the pressure target as the plant received it vs the front-left
wheel pressure (mean and largest |error|, the error's standard deviation), the peak-to-peak
error in the last 3 s of the window (a sustained oscillation shows here), the share of
booster samples with the drive's watchdog tripped and with the HCU backup braking, and the
motor command's age when the plant logged it (state stamp -> log time, the loop's round trip).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag", type=Path)
    ap.add_argument("--label", default="")
    ns = ap.parse_args(argv)
    if not ns.bag.exists():
        print(f"no bag at {ns.bag}", file=sys.stderr)
        return 2
    target: list[tuple[float, float]] = []
    wheel: list[tuple[float, float]] = []
    state: list[tuple[float, int, bool]] = []
    age: list[float] = []
    topics = {
        "/ebooster/pressure_target",
        "/plant/truth",
        "/ebooster/state",
        "/ebooster/motor_cmd",
    }
    with AnyReader([ns.bag]) as r:
        conns = [c for c in r.connections if c.topic in topics]
        for conn, t_log, raw in r.messages(connections=conns):
            m = r.deserialize(raw, conn.msgtype)
            t = t_log * 1e-9
            if conn.topic == "/ebooster/pressure_target":
                target.append((t, m.pressure))
            elif conn.topic == "/plant/truth":
                stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                wheel.append((stamp, m.wheel_pressure[0]))
            elif conn.topic == "/ebooster/state":
                stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                state.append((stamp, m.drive_state, m.backup_active))
            else:
                age.append(t - (m.state_stamp.sec + m.state_stamp.nanosec * 1e-9))
    on = [t for t, p in target if p > 0.0]
    if not on or not wheel:
        print("no braking in the bag (did the graph discover itself over the link?)")
        return 1
    t0, t1 = on[0] + 1.5, on[-1] - 0.5
    errs = []
    k = 0
    for t, p in wheel:
        if not t0 <= t <= t1:
            continue
        while k + 1 < len(target) and target[k + 1][0] <= t:
            k += 1
        errs.append(p - target[k][1])
    last = errs[-min(len(errs), 3000) :]  # the last 3 s of 1 kHz samples
    win = [s for s in state if t0 <= s[0] <= t1]
    wd = sum(1 for s in win if s[1] != 0) / max(len(win), 1)
    bk = sum(1 for s in win if s[2]) / max(len(win), 1)
    age.sort()
    bar = 1e5
    print(f"netem run ({ns.label}): steady window {t1 - t0:.1f} s of sim time")
    print(
        f"  pressure error vs target: mean |e| {statistics.fmean(abs(e) for e in errs) / bar:.2f}"
        f" bar, max |e| {max(abs(e) for e in errs) / bar:.2f} bar, std "
        f"{statistics.pstdev(errs) / bar:.2f} bar (target {target[-1][1] / bar:.1f} bar at end)"
    )
    print(f"  error peak-to-peak over the last 3 s: {(max(last) - min(last)) / bar:.2f} bar")
    print(f"  drive watchdog tripped in {wd:.1%} of the samples, HCU backup in {bk:.1%}")
    if age:
        print(
            f"  motor command age at the plant: median {age[len(age) // 2] * 1e3:.1f} ms, "
            f"p99 {age[int(len(age) * 0.99)] * 1e3:.1f} ms ({len(age)} commands)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
