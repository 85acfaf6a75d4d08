"""Random streams: the streams of many robots built at once are those built one at a time."""

import numpy as np
import pytest

from asyncmsn.streams import Component, Streams, _seed_words

SEEDS = [0, 1, 42, 2**32 - 1, 2**32, 2**64 + 9, 2**127 + 3, 2**128 + 5, 2**200 + 11]


@pytest.mark.parametrize("seed", SEEDS)
def test_seed_words_are_those_of_seed_sequence(seed):
    """``_seed_words`` against ``SeedSequence.generate_state``, seeds of 1 to 7 words."""
    for component in (Component.ROBOT, Component.FAULTS):
        words = _seed_words(seed, int(component), 2000)
        for i in [0, 1, 2, 3, 255, 256, 1999]:
            sequence = np.random.SeedSequence(seed, spawn_key=(int(component), i))
            np.testing.assert_array_equal(words[i], sequence.generate_state(4, np.uint64))


def test_the_streams_of_many_robots_are_those_of_one_at_a_time():
    streams = Streams(7)
    many = streams.generators(Component.ROBOT, 300)
    assert len(many) == 300 and streams.generators(Component.ROBOT, 0) == []
    for i in [0, 1, 150, 299]:
        one = streams.generator(Component.ROBOT, i)
        assert type(many[i].bit_generator) is type(one.bit_generator)
        assert many[i].bit_generator.state == one.bit_generator.state
        np.testing.assert_array_equal(many[i].random(50), one.random(50))
        np.testing.assert_array_equal(
            many[i].integers(0, 1 << 40, 20), one.integers(0, 1 << 40, 20)
        )
    # What the seed sequence is asked for besides a PCG64's words, and spawning, as numpy.
    seeded = many[5].bit_generator.seed_seq
    reference = np.random.SeedSequence(7, spawn_key=(int(Component.ROBOT), 5))
    np.testing.assert_array_equal(seeded.generate_state(3), reference.generate_state(3))
    for _ in range(2):  # spawning goes on from the children spawned before
        child, expected = seeded.spawn(1)[0], reference.spawn(1)[0]
        np.testing.assert_array_equal(child.generate_state(4), expected.generate_state(4))


def test_negative_seeds_are_refused_as_numpy_refuses_them():
    with pytest.raises(ValueError):
        _seed_words(-1, 1, 3)
    with pytest.raises(ValueError):
        np.random.SeedSequence(-1)
