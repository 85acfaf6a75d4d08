"""The engine contract: every SimPy internal asyncmsn relies on, and nothing else, is here.

The fast paths keep events outside SimPy's queue (copies in flight in ``radio.calendar``,
beacon instants in ``robot.beacons``) and run each exactly when SimPy would have run the
event it stands for. That rests on what SimPy's ``Environment`` does without promising it:

* **Order.** Scheduled events wait in the binary heap ``env._queue`` as entries
  ``(time, priority, eid, event)``; ``env.step`` pops the smallest, so events run by time,
  then priority (``URGENT`` = 0 before ``NORMAL`` = 1), then ``eid``.
* **Ids.** ``eid`` is ``next(env._eid)``, one counter per environment (``itertools.count``
  from 0), taken once by every ``env.schedule``: when an event is triggered (``succeed``),
  a timeout created or a process started, never when an event is processed. So of two
  events at one time and priority the one scheduled first runs first, and an id taken
  here (:meth:`Keys.take`) is one no other event will get.
* **Entries.** An entry pushed onto the heap by hand (:meth:`Keys.push`), of an event
  marked triggered without being scheduled (:func:`triggered`, what ``succeed`` sets), runs
  exactly as ``env.schedule`` would have run it under the same key.
* **Stop.** ``simpy.core.StopSimulation.callback`` on an event (:func:`stop_at`) ends
  ``env.run`` when that event is processed.
* The heap and the counter are the same objects for the environment's life (:class:`Keys`
  holds them).

A fast path takes the ids the process path's events would take, at the same moments, keeps
its events by their keys, compares them with the key of the engine's next event
(:meth:`Keys.next_key`) and holds one wake in the queue under the key of its first.

``tests/test_engine.py`` checks every point above on the installed SimPy with the real
``Environment``; ``pyproject.toml`` pins SimPy to the releases it has passed on. The priority
values are also compiled into ``robot.beacons`` and ``radio.calendar`` (which the test
checks too).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections import deque
from typing import Any

import simpy
from simpy.core import StopSimulation

__all__ = ["NORMAL", "NO_EVENT", "URGENT", "Keys", "has_keys", "stop_at", "triggered"]

URGENT: int = int(simpy.core.URGENT)
"""Priority of urgent events (process starts, arrivals): 0, before normal ones at one time."""
NORMAL: int = int(simpy.core.NORMAL)
"""Priority of normal events (timeouts, ``succeed``): 1."""
NO_EVENT = (math.inf, URGENT, 0)
"""The key :meth:`Keys.next_key` gives for an empty queue: after every event."""


def has_keys(env: simpy.Environment) -> bool:
    """Whether ``env`` has the queue and id counter of the contract (else: no fast paths)."""
    return hasattr(env, "_eid") and hasattr(env, "_queue")


class Keys:
    """The event keys of one environment: its id counter and its queue.

    Args:
        env: A SimPy environment with :func:`has_keys`.
    """

    def __init__(self, env: simpy.Environment):
        self._queue: list = env._queue
        self._ids: itertools.count = env._eid
        self.take = self._ids.__next__
        """``take()``: the next engine id, as the next ``env.schedule`` would take it."""

    def skip(self, count: int) -> None:
        """Take ``count`` ids at once (those a fast path has used in compiled code)."""
        if count > 0:
            deque(itertools.islice(self._ids, count), maxlen=0)

    def next_key(self) -> tuple[float, int, int]:
        """``(time, priority, eid)`` of the engine's next event, ``NO_EVENT`` if none."""
        queue = self._queue
        return queue[0][:3] if queue else NO_EVENT

    def head(self) -> simpy.Event | None:
        """The engine's next event (None if the queue is empty)."""
        queue = self._queue
        return queue[0][3] if queue else None

    def pop(self) -> simpy.Event:
        """Take the engine's next event out of its queue (it will not be processed)."""
        return heapq.heappop(self._queue)[3]

    def push(self, time: float, priority: int, eid: int, event: simpy.Event) -> None:
        """Queue ``event`` (already :func:`triggered`) under the key ``(time, priority, eid)``.

        Args:
            time: Simulated time it runs at, seconds, not before the environment's ``now``.
            priority: ``URGENT`` or ``NORMAL``.
            eid: An id from :meth:`take` (each key once).
            event: The event; its callbacks run when the engine reaches the key.
        """
        heapq.heappush(self._queue, (time, priority, eid, event))


def triggered(event: simpy.Event, value: Any = None) -> simpy.Event:
    """Mark ``event`` succeeded with ``value`` without scheduling it (``succeed`` unscheduled).

    Its ``value`` reads back ``value``; queue it with :meth:`Keys.push` or ``env.schedule``.
    """
    event._ok = True
    event._value = value
    return event


def stop_at(event: simpy.Event) -> None:
    """End ``env.run`` when ``event`` is processed, as ``env.run(until=...)`` does itself."""
    event.callbacks.append(StopSimulation.callback)
