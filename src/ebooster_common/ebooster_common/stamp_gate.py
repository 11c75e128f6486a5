"""One sample of transport between two nodes, without ROS: an input is used from the consumer's
first step after the input's stamp.

This is the rule of the lockstep graph (``lockstep.LockstepPeer.gate`` keeps its inputs here)
and of the offline runner, which wires the same cores in one process: a message published at
sim time t (stamped t) reaches a node's periodic step at its first tick later than t, never the
step at t itself, whatever order the deliveries take. On a real ECU it is the sample of bus
transport per hop (a 100 Hz CAN frame sent at t is read at the receiver's next 10 ms task).
Inputs with the same stamp are applied in ``key`` order, then in the order they were put.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterator
from typing import Any


class StampGate:
    """A consumer's inputs waiting for its next step (stamps in any unit, e.g. ns or ticks)."""

    def __init__(self) -> None:
        self._q: list[tuple[Any, str, int, Callable[..., object]]] = []
        self._order = 0

    def put(self, stamp: Any, key: str, fn: Callable[..., object]) -> None:
        """Hold ``fn`` (the input's effect on the consumer) until a step after ``stamp``."""
        heapq.heappush(self._q, (stamp, key, self._order, fn))
        self._order += 1

    def due(self, now: Any) -> Iterator[Callable[..., object]]:
        """The held inputs stamped before ``now``, removed, in (stamp, key, arrival) order."""
        q = self._q
        while q and q[0][0] < now:
            yield heapq.heappop(q)[3]

    def __len__(self) -> int:
        return len(self._q)
