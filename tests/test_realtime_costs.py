"""What keeps the 1 kHz loop's worst tick short (issue #8), checked through the ROS-free core:
work that used to come in one lump is spread out without changing a single result."""

from __future__ import annotations

import numpy as np

from ebooster_plant.sensors import NoiseSource


def test_noise_in_chunks_gives_the_same_draws_as_whole_blocks() -> None:
    """The plant's sensor noise is generated a chunk at a time (a whole 64 k block took ~0.9
    ms inside one tick); the draws, across block ends and through ``reserve``, are those of
    whole blocks, so every seeded run stays as it was."""
    chunked, whole = (
        NoiseSource(11, block=4096, chunk=256),
        NoiseSource(11, block=4096, chunk=4096),
    )
    for k in range(3000):
        if k % 500 == 499:
            (b1, i1, m1), (b2, i2, m2) = chunked.reserve(7, 90), whole.reserve(7, 90)
            assert m1 == m2 and i1 == i2
            assert np.array_equal(b1[i1 : i1 + 7 * m1], b2[i2 : i2 + 7 * m2])
        else:
            n = 5 if k % 3 else 11
            (b1, i1), (b2, i2) = chunked.draw(n), whole.draw(n)
            assert i1 == i2 and np.array_equal(b1[i1 : i1 + n], b2[i2 : i2 + n])
    assert chunked._filled - chunked._i < 256 + 11  # generated no further ahead than a chunk
