"""Sensor noise: Gaussian draws, as the real parts have (the booster's sensors, with their
quantisation and delay, are ``kernels.booster_sense`` and ``kernels.sample_delay``).

Noise comes from one seeded generator, drawn in blocks (a call per sample would cost more than
the physics) that the compiled sample reads directly; the same seed gives the same noise.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


class NoiseSource:
    """Standard normal draws from one seeded generator, in blocks of ``block``. A block is
    generated ``chunk`` draws at a time as the draws reach it (numpy gives the same numbers
    for successive calls as for one call of their total size): a whole block at once took
    ~0.9 ms, a stall of the plant's 1 kHz tick every ~13 s; a chunk takes ~30 us."""

    def __init__(self, seed: int, block: int = 65536, chunk: int = 2048) -> None:
        self._rng = np.random.default_rng(seed)
        self._block = block
        self._chunk = chunk
        self._buf = np.zeros(0)
        self._filled = 0  # how much of _buf is generated
        self._i = 0

    def _fill(self, end: int) -> None:
        while self._filled < end:
            stop = min(self._buf.size, max(end, self._filled + self._chunk))
            self._rng.standard_normal(out=self._buf[self._filled : stop])
            self._filled = stop

    def draw(self, n: int) -> tuple[NDArray[np.float64], int]:
        """``n`` draws: (the block, where they start in it). A new block starts when the rest
        of the last one is shorter than ``n`` (the same seed and calls give the same draws)."""
        if self._i + n > self._buf.size:
            self._fill(self._buf.size)  # the unused rest too: later blocks stay the same
            self._buf = np.empty(max(self._block, n))
            self._filled = 0
            self._i = 0
        i = self._i
        self._i += n
        self._fill(self._i)
        return self._buf, i

    def reserve(self, n: int, count: int) -> tuple[NDArray[np.float64], int, int]:
        """Up to ``count`` successive ``draw(n)`` at once, as many as the block holds (at least
        one): (the block, where they start, how many)."""
        block, i = self.draw(n)
        k = min(count, 1 + (block.size - i - n) // n)
        self._i = i + k * n
        self._fill(self._i)
        return block, i, k
