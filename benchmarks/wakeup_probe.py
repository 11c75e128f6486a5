"""The machine's own scheduling floor: a thread that sleeps to absolute 1 ms deadlines, at the
graph loop's scheduling, and records how late it wakes (benchmarks/bench_latency.py --probe
runs it next to the graph, so that a late answer of the graph can be told from a stall of the
machine: a stall that delays this loop, which does nothing but sleep, is none of the graph's).

    chrt -f 20 python benchmarks/wakeup_probe.py SECONDS OUT.json

Writes {"wakeups", "late_ms": {p50, p99, max}, "later_than_2ms_at_ns": [system clock of each
wake-up later than 2 ms]}.
"""

from __future__ import annotations

import json
import sys
import time

PERIOD_NS = 1_000_000
LATE_NS = 2_000_000


def main(argv: list[str]) -> int:
    seconds, out = float(argv[0]), argv[1]
    late: list[int] = []
    stalls: list[int] = []
    deadline = time.monotonic_ns()
    end = deadline + round(seconds * 1e9)
    while deadline < end:
        deadline += PERIOD_NS
        wait = deadline - time.monotonic_ns()
        if wait > 0:
            time.sleep(wait * 1e-9)  # clock_nanosleep to the absolute deadline (Python 3.11+)
        now = time.monotonic_ns()
        lag = now - deadline
        late.append(lag)
        if lag > LATE_NS:
            stalls.append(time.time_ns() - lag)
        if lag > PERIOD_NS:
            deadline = now  # a stall counts once: go on from now
    n = len(late)
    late.sort()
    stats = {
        "wakeups": n,
        "late_ms": {
            "p50": late[n // 2] * 1e-6,
            "p99": late[min(n - 1, int(0.99 * n))] * 1e-6,
            "max": late[-1] * 1e-6,
        },
        "later_than_2ms_at_ns": stalls,
    }
    with open(out, "w", encoding="utf-8") as f:
        json.dump(stats, f)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
