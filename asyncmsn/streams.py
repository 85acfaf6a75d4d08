"""Random streams: one root ``SeedSequence``, one independent stream per component.

Every stream is keyed by ``(component, index)`` through ``SeedSequence.spawn_key``, so robot 7's
stream is the same whether the scenario has 10 robots or 10,000, and adding a component never
shifts the numbers another component draws. Nothing in the package touches global random state.

``Streams.generators`` builds the streams of many robots at once: the same generators, their
seeds derived for all of them in a few array operations (``numpy.random.SeedSequence``'s
hashing, computed as numpy computes it) instead of some 50 µs of Python per robot, which
at 100 000 robots was about half the set-up. ``tests/test_streams.py::``
``test_the_streams_of_many_robots_are_those_of_one_at_a_time`` checks it against
``SeedSequence`` draw for draw.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Component(IntEnum):
    """Stable keys of the random streams; never renumber (results would change)."""

    PLACEMENT = 0
    ROBOT = 1
    CHANNEL_LOSS = 2
    CHANNEL_DELAY = 3
    FAULTS = 4
    CLOCK = 5
    CHANNEL_MAC = 6
    HEADING = 7
    RECEPTION = 8
    NS3 = 9


class Streams:
    """Factory of independent generators derived from one root seed.

    Args:
        seed: Root entropy of the ``numpy.random.SeedSequence``.
    """

    def __init__(self, seed: int):
        self.seed = int(seed)

    def generator(self, component: Component, index: int = 0) -> np.random.Generator:
        """A fresh PCG64 generator for ``component`` (and robot ``index`` where per robot).

        Args:
            component: Which part of the model draws from the stream.
            index: Robot id for per-robot streams, 0 otherwise.

        Returns:
            A generator whose sequence depends only on the root seed, component and index.
        """
        sequence = np.random.SeedSequence(self.seed, spawn_key=(int(component), int(index)))
        return np.random.Generator(np.random.PCG64(sequence))

    def generators(self, component: Component, count: int) -> list[np.random.Generator]:
        """``[generator(component, i) for i in range(count)]``, the seeds derived at once.

        Each generator is seeded with the very words ``SeedSequence(seed, spawn_key=(component,
        i)).generate_state(4, np.uint64)`` gives (computed by ``_seed_words``); its
        ``bit_generator.seed_seq`` spawns as that ``SeedSequence`` would.
        """
        if count == 0:
            return []
        if count > MASK32:
            return [self.generator(component, i) for i in range(count)]
        words = _seed_words(self.seed, int(component), count)
        return [
            np.random.Generator(np.random.PCG64(_Seeded(words[i], self.seed, (int(component), i))))
            for i in range(count)
        ]


# numpy.random.SeedSequence's constants (numpy/random/bit_generator.pyx), pool of 4 words.
POOL = 4
INIT_A, MULT_A = 0x43B0D7E5, 0x931E8875
INIT_B, MULT_B = 0x8B51F9DD, 0x58F38DED
MIX_MULT_L, MIX_MULT_R = 0xCA01F9DD, 0x4973F715
MASK32 = 0xFFFFFFFF


def _words(value: int) -> list[int]:
    """``value`` as 32-bit words, lowest first (0 is one word), as ``SeedSequence`` takes it."""
    out = [value & MASK32]
    value >>= 32
    while value:
        out.append(value & MASK32)
        value >>= 32
    return out


def _seed_words(seed: int, component: int, count: int) -> np.ndarray:
    """``SeedSequence(seed, spawn_key=(component, i)).generate_state(4, np.uint64)``, rows i.

    For ``i < count <= 2**32`` (every index one word). The hashing is ``SeedSequence``'s,
    word for word: its multipliers do not depend on the data, so one pass over the words
    serves every robot at once (uint32 arithmetic wraps as the C code's does).
    """
    if seed < 0:
        raise ValueError("expected non-negative seed")
    run = _words(seed)
    run += [0] * (POOL - len(run))  # a spawn key pads the run entropy to the pool
    fixed = [np.full(count, word, dtype=np.uint32) for word in [*run, *_words(component)]]
    entropy = [*fixed, np.arange(count, dtype=np.uint32)]
    hash_a = [INIT_A]

    def hashmix(value: np.ndarray) -> np.ndarray:
        value = value ^ np.uint32(hash_a[0])
        hash_a[0] = (hash_a[0] * MULT_A) & MASK32
        value = value * np.uint32(hash_a[0])
        return value ^ (value >> np.uint32(16))

    def mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        result = np.uint32(MIX_MULT_L) * x - np.uint32(MIX_MULT_R) * y
        return result ^ (result >> np.uint32(16))

    zero = np.zeros(count, dtype=np.uint32)
    pool = [hashmix(entropy[i] if i < len(entropy) else zero) for i in range(POOL)]
    for src in range(POOL):
        for dst in range(POOL):
            if src != dst:
                pool[dst] = mix(pool[dst], hashmix(pool[src]))
    for src in range(POOL, len(entropy)):
        for dst in range(POOL):
            pool[dst] = mix(pool[dst], hashmix(entropy[src]))
    hash_b = INIT_B
    state = np.empty((count, 8), dtype=np.uint32)
    for k in range(8):
        value = pool[k % POOL] ^ np.uint32(hash_b)
        hash_b = (hash_b * MULT_B) & MASK32
        value = value * np.uint32(hash_b)
        state[:, k] = value ^ (value >> np.uint32(16))
    # Pairs of words, the first the low half, as generate_state's little-endian view.
    return state.astype("<u4").view("<u8").astype(np.uint64)


class _Seeded(np.random.bit_generator.ISpawnableSeedSequence):
    """The seed words of ``SeedSequence(entropy, spawn_key=key)``, given (``_seed_words``)."""

    def __init__(self, words: np.ndarray, entropy: int, key: tuple[int, int]):
        self.words, self.entropy, self.spawn_key = words, entropy, key
        self._sequence: np.random.SeedSequence | None = None

    def generate_state(self, n_words, dtype=np.uint32):
        """The words for a PCG64 (4 uint64), else those of the ``SeedSequence`` itself."""
        if n_words == 4 and np.dtype(dtype) == np.dtype(np.uint64):
            return np.array(self.words, dtype=np.uint64)
        return self.sequence().generate_state(n_words, dtype)

    def sequence(self) -> np.random.SeedSequence:
        """The ``SeedSequence`` these words are of (one, made when first asked for)."""
        if self._sequence is None:
            self._sequence = np.random.SeedSequence(self.entropy, spawn_key=self.spawn_key)
        return self._sequence

    def spawn(self, n_children):
        """As ``SeedSequence.spawn``."""
        return self.sequence().spawn(n_children)
