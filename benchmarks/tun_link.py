"""A point-to-point IP link between two TUN devices with netem-like loss and delay, in user
space (for kernels without sch_netem; see benchmarks/netem_link.sh).

Every IP packet read from one device is dropped with probability ``--loss`` (independently
per packet and direction, like netem's ``loss random``) or written to the other device
``--delay`` later (FIFO, like netem's constant ``delay``). The devices are created here; the
caller moves them into network namespaces and configures them after "ready" is printed on
stdout. Runs until SIGTERM/SIGINT; prints its packet counts at exit.

    python benchmarks/tun_link.py --dev-a eb7a0 --dev-b eb7b0 --loss 0.1 --delay 0.005
"""

from __future__ import annotations

import argparse
import collections
import fcntl
import os
import random
import select
import signal
import struct
import sys
import time

TUNSETIFF = 0x400454CA
IFF_TUN, IFF_NO_PI = 0x0001, 0x1000


def open_tun(name: str) -> int:
    fd = os.open("/dev/net/tun", os.O_RDWR | os.O_NONBLOCK)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TUN | IFF_NO_PI))
    return fd


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dev-a", required=True)
    ap.add_argument("--dev-b", required=True)
    ap.add_argument("--loss", type=float, default=0.0, help="drop probability [0-1]")
    ap.add_argument("--delay", type=float, default=0.0, help="one-way delay [s]")
    ap.add_argument("--seed", type=int, default=7)
    ns = ap.parse_args()
    if not (0.0 <= ns.loss < 1.0 and 0.0 <= ns.delay <= 1.0):
        ap.error("--loss must be in [0, 1), --delay in [0, 1] s")
    rng = random.Random(ns.seed)
    fds = {open_tun(ns.dev_a): None, open_tun(ns.dev_b): None}
    a, b = list(fds)
    peer = {a: b, b: a}
    queue: collections.deque[tuple[float, int, bytes]] = collections.deque()
    counts = {"in": 0, "dropped": 0, "out": 0}
    stop = False

    def on_signal(*_: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    print("ready", flush=True)
    while not stop:
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            _, fd, pkt = queue.popleft()
            try:
                os.write(fd, pkt)
                counts["out"] += 1
            except OSError:
                counts["dropped"] += 1  # device down or its queue full
        timeout = max(0.0, queue[0][0] - now) if queue else 0.05
        try:
            ready, _, _ = select.select([a, b], [], [], timeout)
        except InterruptedError:
            continue
        for fd in ready:
            while True:
                try:
                    pkt = os.read(fd, 65535)
                except BlockingIOError:
                    break
                except OSError:
                    stop = True
                    break
                counts["in"] += 1
                if rng.random() < ns.loss:
                    counts["dropped"] += 1
                    continue
                queue.append((time.monotonic() + ns.delay, peer[fd], pkt))
    print(
        f"tun_link: {counts['in']} packets in, {counts['dropped']} dropped "
        f"({counts['dropped'] / max(counts['in'], 1):.1%}), {counts['out']} delivered",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
