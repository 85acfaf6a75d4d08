"""Uniform draws taken ahead from a stream in blocks, the stream's position kept exact.

The compiled broadcast (``asyncmsn.radio.compiled``) needs one U[0, 1) draw per copy for loss
and one for a uniform delay, and the beacon calendar (``asyncmsn.robot.beacons``) one per
beacon for jitter; drawing them one call at a time costs more than the rest of the work.
``UniformBlock`` draws a block at once: numpy's ``random(size)`` (or ``random(out=...)``) gives
exactly the doubles that as many ``random()`` calls would, and a uniform on ``[low, high)`` is
``low + (high - low) u`` of one such double, as numpy computes it.

Whoever else draws from the stream must ``release`` the block first: the generator then steps
back over the draws not used (a PCG64 double is one step of its state, and ``advance`` by
``2**128 - k`` goes back ``k`` steps), so every draw, buffered or not, is the one the stream
would have given without the buffer.

Reproduces: ``rng.random()`` (and ``rng.uniform(low, high)``) one call per draw. Proved by
``tests/test_calendar.py::test_a_block_serves_the_stream_and_gives_back_what_it_did_not_use``
and ``::test_a_uniform_is_low_plus_span_times_one_draw_as_numpy_computes_it``.
"""

from __future__ import annotations

import numpy as np

PERIOD = 2**128
"""Steps of a PCG64 state before it repeats: advancing by ``PERIOD - k`` goes back ``k``."""


class UniformBlock:
    """Draws of ``rng.random()`` served from a block.

    Args:
        rng: The stream; a PCG64 generator (``buffered`` is False for any other, and the
            block must then not be used).
        size: Draws per block. Default 4096.
        values: Where to keep the block (a float array of ``size``, e.g. a row of a larger
            array); default a new one.
        position: Where to keep the position of the next draw in the block (an int array of
            one element, e.g. a view into a larger one); default a new one.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        size: int = 4096,
        values: np.ndarray | None = None,
        position: np.ndarray | None = None,
    ):
        self.rng = rng
        self.size = int(size)
        self.buffered = type(rng.bit_generator) is np.random.PCG64
        """Whether the stream's generator lets a block be given back exactly."""
        self.values = np.zeros(self.size) if values is None else values
        """The block; draws ``values[position[0]:]`` are not used yet."""
        self.position = np.zeros(1, dtype=np.int64) if position is None else position
        self.position[0] = self.size  # nothing drawn ahead

    def refill(self) -> None:
        """Draw ahead: the draws not used yet move to the front, fresh ones follow them."""
        used = int(self.position[0])
        kept = self.size - used
        if kept:
            self.values[:kept] = self.values[used:].copy()
        self.rng.random(out=self.values[kept:])
        self.position[0] = 0

    def release(self) -> None:
        """Give the unused draws back: the generator continues after the last one used."""
        unused = self.size - int(self.position[0])
        if unused:
            self.rng.bit_generator.advance(PERIOD - unused)
        self.position[0] = self.size


class BackoffBlock:
    """Draws of ``rng.integers(2**k)`` (0 <= k <= 32) served from a block of 32-bit words.

    numpy draws ``integers(2**k)`` (k >= 1) from one 32-bit word w of the stream (the
    generator's ``next_uint32``, which halves a 64-bit output and keeps the other half for
    the next call) by Lemire's method, which never rejects for a power of two: the draw is
    ``w >> (32 - k)``; ``integers(1)`` draws nothing and is 0. ``integers(0, 2**32, size,
    dtype=uint32)`` yields the very words as many calls would take, the halving included.

    The block remembers the stream's state at its first word (``bit_generator.state``), so
    giving unused words back is exact whatever the generator's halving state: restore it and
    draw again the words used (tested against ``integers`` one call at a time).

    Args:
        rng: The stream (any numpy ``Generator``).
        size: Words per block. Default 4096.
    """

    def __init__(self, rng: np.random.Generator, size: int = 4096):
        self.rng = rng
        self.size = int(size)
        self.values = np.zeros(self.size, dtype=np.int64)
        """The block; words ``values[position[0]:]`` are not used yet."""
        self.position = np.full(1, self.size, dtype=np.int64)
        self._base: dict | None = None

    def _words(self, count: int) -> np.ndarray:
        return self.rng.integers(0, 1 << 32, size=count, dtype=np.uint32)

    def _rewind(self) -> None:
        # Back to the block's first word, then forward over the words used.
        if self._base is not None:
            self.rng.bit_generator.state = self._base
            self._words(int(self.position[0]))

    def refill(self) -> None:
        """Draw ahead: a block starting at the first word not used yet."""
        self._rewind()
        self._base = self.rng.bit_generator.state
        self.values[:] = self._words(self.size)
        self.position[0] = 0

    def release(self) -> None:
        """Give the unused words back: the stream continues after the last one used."""
        self._rewind()
        self._base = None
        self.position[0] = self.size
