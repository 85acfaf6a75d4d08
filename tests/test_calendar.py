"""The arrival calendar and the draw blocks against plain-Python references."""

import numpy as np
import pytest

from asyncmsn.radio.calendar import GROUP_BITS, TOP, Calendar
from asyncmsn.radio.draws import UniformBlock


def random_broadcast(rng, step):
    """Receivers, delays (some shared, some constant) and fields of one broadcast."""
    m = int(rng.integers(1, 7))
    receivers = np.sort(rng.choice(60, m, replace=False)).astype(np.int64)
    if rng.random() < 0.4:
        delays = np.full(m, 0.5)  # constant: one group, appended to the run
    else:
        delays = rng.choice([0.05, 0.2, 0.3, 0.9], m)
    return step * 0.01, receivers, delays, rng.random(8)


def reference_groups(now, eid, receivers, delays, fields):
    """The engine events a broadcast would schedule: one per distinct delay, in delay order."""
    return [
        (now + d, (eid << GROUP_BITS) | g, receivers[delays == d].tolist(), fields)
        for g, d in enumerate(sorted(set(delays.tolist())))
    ]


def pushes_and_pops_match_a_sorted_list(rng, steps, push):
    """Random pushes (with probability ``push(step)``) and pops against a sorted list.

    Returns:
        How many pushes compacted the arena (its top went down with groups held).
    """
    calendar, reference, eid, compacted = Calendar(2), [], 0, 0
    for step in range(steps):
        if rng.random() < push(step) or not reference:
            eid += 1
            now, receivers, delays, fields = random_broadcast(rng, step)
            top = calendar.meta[TOP]
            calendar.add(now, eid, delays, receivers, fields)
            compacted += calendar.meta[TOP] < top
            reference += reference_groups(now, eid, receivers, delays, fields)
            reference.sort(key=lambda group: group[:2])
        else:
            arrival, order, fields, receivers = calendar.take_group()
            want = reference.pop(0)
            assert (arrival, order, receivers.tolist()) == tuple(want[:3])
            np.testing.assert_array_equal(fields, want[3])
        assert len(calendar) == len(reference)
        assert calendar.copies == sum(len(group[2]) for group in reference)
    return compacted


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_groups_come_out_in_engine_order_through_growth(seed):
    """Random pushes and pops from a tiny calendar (it grows) match a sorted list."""
    pushes_and_pops_match_a_sorted_list(np.random.default_rng(seed), 2000, lambda step: 0.55)


@pytest.mark.parametrize("seed", [0, 1])
def test_groups_come_out_in_engine_order_through_filling_and_draining(seed):
    """A burst of pushes grows the arena; drained, then steady, the calendar compacts it."""
    rng = np.random.default_rng(seed)
    push = lambda step: 0.9 if step < 300 else 0.1 if step < 550 else 0.33  # noqa: E731
    assert pushes_and_pops_match_a_sorted_list(rng, 5000, push)


@pytest.mark.parametrize("seed", range(6))
def test_taking_due_copies_or_those_before_an_engine_key(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        calendar, reference, eid = Calendar(2), [], 0
        for step in range(int(rng.integers(1, 50))):
            eid += 1
            now, receivers, delays, fields = random_broadcast(rng, step)
            calendar.add(now, eid, delays, receivers, fields)
            reference += reference_groups(now, eid, receivers, delays, fields)
        reference.sort(key=lambda group: group[:2])
        t = float(rng.uniform(0.0, 1.2))
        if rng.random() < 0.5:
            inclusive = bool(rng.random() < 0.5)
            if rng.random() < 0.5:
                fields, receivers, offsets = calendar.take_due(t, inclusive)
                arrivals = None
            else:
                arrivals, fields, receivers, offsets = calendar.take_due_arrivals(t, inclusive)
            due = [g for g in reference if (g[0] <= t if inclusive else g[0] < t)]
            if arrivals is not None:
                assert arrivals.tolist() == [g[0] for g in due]
            assert np.diff(offsets).tolist() == [len(g[2]) for g in due]
            assert receivers.tolist() == [r for g in due for r in g[2]]
            np.testing.assert_array_equal(fields, np.array([g[3] for g in due]).reshape(-1, 8))
        else:
            # An engine event (t, priority, eid): copies (arrival, URGENT = 0, their eid) before it.
            priority, limit = int(rng.integers(0, 2)), int(rng.integers(0, eid + 2))
            times, fields, receivers = calendar.take_before(t, priority, limit)
            due = [g for g in reference if (g[0], 0, g[1] >> GROUP_BITS) < (t, priority, limit)]
            assert receivers.tolist() == [r for g in due for r in g[2]]
            assert times.tolist() == [g[0] for g in due for _ in g[2]]
        assert len(calendar) == len(reference) - len(due)


def test_a_block_serves_the_stream_and_gives_back_what_it_did_not_use():
    seed = np.random.SeedSequence(42)
    rng = np.random.Generator(np.random.PCG64(seed))
    truth = np.random.Generator(np.random.PCG64(seed)).random(400)
    block = UniformBlock(rng, size=64)
    got = []
    for take in [3, 50, 20, 64, 1]:
        if block.position[0] + take > block.size:
            block.refill()  # keeps the unused draws, then draws after them
        start = int(block.position[0])
        got += block.values[start : start + take].tolist()
        block.position[0] += take
    assert got == truth[: len(got)].tolist()
    block.release()
    # The stream goes on right after the last draw used, for any kind of draw.
    assert rng.random(5).tolist() == truth[len(got) : len(got) + 5].tolist()
    after = np.random.Generator(np.random.PCG64(seed))
    after.random(len(got) + 5)
    assert rng.exponential(2.0, 3).tolist() == after.exponential(2.0, 3).tolist()


def test_a_uniform_is_low_plus_span_times_one_draw_as_numpy_computes_it():
    rng, same = np.random.default_rng(7), np.random.default_rng(7)
    low, high = 0.0005, 0.0015
    draws = same.random(1000)
    np.testing.assert_array_equal(rng.uniform(low, high, 1000), low + (high - low) * draws)
    period = 0.1 / (1 + 3e-5)
    assert [rng.uniform(0.0, period) for _ in range(100)] == (period * same.random(100)).tolist()
