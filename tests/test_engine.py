"""The engine contract (asyncmsn.engine) on the installed SimPy, with the real Environment.

If any of these fails, the fast paths (radio calendar, beacon calendar) no longer reproduce
the process path: do not widen the SimPy pin in pyproject.toml until they pass.
"""

from __future__ import annotations

import itertools
import math
import random
from importlib import metadata

import pytest
import simpy

from asyncmsn import engine
from asyncmsn.engine import NORMAL, URGENT, Keys


def idle():
    return
    yield


def entries(env: simpy.Environment) -> list[tuple]:
    return sorted(entry[:3] for entry in env._queue)


def test_priorities_are_the_numbers_compiled_code_uses():
    # radio.calendar._precedes and robot.beacons.run_beacons compare these as numbers.
    assert (URGENT, NORMAL) == (0, 1)
    assert simpy.core.URGENT == URGENT and simpy.core.NORMAL == NORMAL
    assert engine.NO_EVENT == (math.inf, URGENT, 0)


def test_same_time_events_run_by_priority_then_scheduling_order():
    env = simpy.Environment()
    ran = []
    rng = random.Random(3)
    plan = [(rng.choice([0.0, 1.0, 2.0]), rng.choice([URGENT, NORMAL])) for _ in range(60)]
    keys = []
    for label, (at, priority) in enumerate(plan):
        event = env.event()
        event._ok, event._value = True, label
        event.callbacks.append(lambda e: ran.append((env.now, e.value)))
        env.schedule(event, priority, at)
        keys.append((at, priority, max(entry[2] for entry in env._queue)))
    env.run()
    expected = sorted(range(len(plan)), key=lambda k: keys[k])
    assert [label for _, label in ran] == expected
    assert [t for t, _ in ran] == sorted(at for at, _ in plan)
    # Priority mattered: by time then scheduling order alone the order would differ.
    assert expected != sorted(range(len(plan)), key=lambda k: plan[k][0])


def test_ids_are_taken_once_per_schedule_in_order():
    env = simpy.Environment()
    keys = Keys(env)
    first = keys.take()
    assert first == 0  # the counter starts at 0 (fresh environment)
    env.timeout(1.0)
    assert entries(env) == [(1.0, NORMAL, first + 1)]
    env.process(idle())  # a process's start: one urgent event now
    assert entries(env)[0] == (0.0, URGENT, first + 2)
    event = env.event()
    assert len(env._queue) == 2  # creating an event takes no id...
    event.succeed()
    assert (0.0, NORMAL, first + 3) in entries(env)  # ...triggering it does
    assert keys.take() == first + 4
    keys.skip(5)
    env.timeout(0.5)
    assert (0.5, NORMAL, first + 10) in entries(env)
    keys.skip(0)
    keys.skip(-3)  # nothing taken
    assert keys.take() == first + 11
    # Processing an event takes none; a process ending schedules its own event: one.
    env.run()
    assert keys.take() == first + 13
    env.timeout(1.0)
    env.run()
    assert keys.take() == first + 15


def test_next_key_head_and_pop():
    env = simpy.Environment()
    keys = Keys(env)
    assert keys.next_key() == engine.NO_EVENT and keys.head() is None
    late = env.timeout(2.0)
    early = env.timeout(1.0)
    urgent = env.event()
    env.schedule(engine.triggered(urgent), URGENT, 1.0)
    assert keys.next_key() == (1.0, URGENT, 2)
    assert keys.head() is urgent
    assert keys.pop() is urgent
    assert keys.next_key() == (1.0, NORMAL, 1) and keys.head() is early
    env.run()
    assert env.now == 2.0 and late.processed and early.processed
    assert not urgent.processed  # popped: never run


def scripted(by_hand: bool) -> list[tuple]:
    """A run mixing timeouts, processes and events queued by hand or by env.schedule."""
    env = simpy.Environment()
    keys = Keys(env)
    log = []

    def worker(name: str, period: float):
        for _ in range(4):
            yield env.timeout(period)
            log.append((env.now, name))

    def queue(at: float, priority: int, label: str) -> None:
        event = engine.triggered(env.event(), label)
        event.callbacks.append(lambda e: log.append((env.now, e.value)))
        if by_hand:
            keys.push(env.now + at, priority, keys.take(), event)
        else:
            env.schedule(event, priority, at)

    def driver():
        for step in range(6):
            queue(0.5, URGENT, f"urgent {step}")
            queue(0.5, NORMAL, f"normal {step}")
            queue(0.0, NORMAL, f"now {step}")
            yield env.timeout(0.25)

    env.process(worker("a", 0.5))
    env.process(driver())
    env.process(worker("b", 0.25))
    env.run()
    return [*log, ("ids", keys.take())]


def test_pushing_by_hand_runs_as_env_schedule_would():
    by_hand, scheduled = scripted(True), scripted(False)
    assert by_hand == scheduled
    assert len(by_hand) > 20
    # Same-time events of both kinds interleave in the log (the keys decided the order).
    times = [t for t, _ in by_hand[:-1]]
    assert len(times) > len(set(times))


def test_triggered_event_reads_back_its_value_and_runs_once():
    env = simpy.Environment()
    keys = Keys(env)
    seen = []
    event = engine.triggered(simpy.Event(env), ("payload", 3))
    assert event.triggered and event.ok and event.value == ("payload", 3)
    event.callbacks.append(seen.append)
    keys.push(1.5, URGENT, keys.take(), event)
    env.run()
    assert seen == [event] and event.processed and env.now == 1.5
    assert engine.triggered(simpy.Event(env)).value is None


def test_stop_at_ends_the_run_at_that_event():
    env = simpy.Environment()
    ran = []
    for at in (1.0, 2.0, 3.0):
        env.timeout(at).callbacks.append(lambda e: ran.append(env.now))
    halt = env.event()
    engine.stop_at(halt)
    env.schedule(engine.triggered(halt), NORMAL, 2.0)  # after the 2.0 timeout (its id is later)
    env.run(until=10.0)
    assert ran == [1.0, 2.0] and env.now == 2.0


def test_queue_and_counter_stay_the_same_objects():
    env = simpy.Environment()
    queue, ids = env._queue, env._eid
    assert isinstance(ids, itertools.count)
    env.process(idle())
    for at in range(50):
        env.timeout(at)
    env.run(until=20)
    env.run()
    assert env._queue is queue and env._eid is ids


def test_has_keys():
    assert engine.has_keys(simpy.Environment())
    assert not engine.has_keys(object())


def test_the_pin_covers_the_installed_simpy():
    # pyproject pins simpy to the releases this file has passed on.
    from packaging.specifiers import SpecifierSet

    requirement = next(
        r for r in metadata.requires("asyncmsn") if r.replace(" ", "").startswith("simpy")
    )
    spec = SpecifierSet(requirement.replace(" ", "")[len("simpy") :].split(";")[0])
    assert metadata.version("simpy") in spec, (requirement, metadata.version("simpy"))


@pytest.mark.parametrize("seed", [1, 2])
def test_fuzzed_keys_match_the_engine(seed):
    # Random keys pushed by hand interleave with scheduled ones exactly by (time, priority, eid).
    env = simpy.Environment()
    keys = Keys(env)
    rng = random.Random(seed)
    order = []
    expected = []
    for label in range(200):
        at = rng.choice([0.0, 0.5, 1.0])
        priority = rng.choice([URGENT, NORMAL])
        event = engine.triggered(env.event(), label)
        event.callbacks.append(lambda e: order.append(e.value))
        if rng.random() < 0.5:
            eid = keys.take()
            keys.push(at, priority, eid, event)
        else:
            env.schedule(event, priority, at)
            eid = max(entry[2] for entry in env._queue)
        expected.append(((at, priority, eid), label))
    env.run()
    assert order == [label for _, label in sorted(expected)]
