"""Sensor models: Gaussian noise, quantisation and a sample delay, as the real parts have.

Noise comes from one seeded generator, drawn in blocks (a call per sample would cost more than
the physics); the same seed gives the same noise.
"""

from __future__ import annotations

from collections import deque

import numpy as np


class NoiseSource:
    def __init__(self, seed: int, block: int = 65536) -> None:
        self._rng = np.random.default_rng(seed)
        self._block = block
        self._buf: list[float] = []
        self._i = 0

    def normal(self) -> float:
        if self._i >= len(self._buf):
            self._buf = self._rng.standard_normal(self._block).tolist()
            self._i = 0
        v = self._buf[self._i]
        self._i += 1
        return v  # type: ignore[no-any-return]


def quantise(value: float, step: float) -> float:
    return round(value / step) * step if step > 0.0 else value


class Delay:
    """A FIFO of ``n`` samples: ``push`` returns the sample from ``n`` pushes ago."""

    def __init__(self, n: int) -> None:
        self._q: deque[object] = deque()
        self._n = n

    def push(self, sample: object) -> object:
        self._q.append(sample)
        if len(self._q) > self._n:
            return self._q.popleft()
        return self._q[0]
