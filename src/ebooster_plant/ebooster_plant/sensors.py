"""Sensor models: Gaussian noise and a sample delay, as the real parts have (the booster's
sensors, with their quantisation, are ``kernels.booster_sense``).

Noise comes from one seeded generator, drawn in blocks (a call per sample would cost more than
the physics) that the compiled sample reads directly; the same seed gives the same noise.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray


class NoiseSource:
    """Standard normal draws from one seeded generator, made in blocks of ``block``."""

    def __init__(self, seed: int, block: int = 65536) -> None:
        self._rng = np.random.default_rng(seed)
        self._block = block
        self._buf = np.zeros(0)
        self._i = 0

    def draw(self, n: int) -> tuple[NDArray[np.float64], int]:
        """``n`` draws: (the block, where they start in it). A new block starts when the rest
        of the last one is shorter than ``n`` (the same seed and calls give the same draws)."""
        if self._i + n > self._buf.size:
            self._buf = self._rng.standard_normal(max(self._block, n))
            self._i = 0
        i = self._i
        self._i += n
        return self._buf, i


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
