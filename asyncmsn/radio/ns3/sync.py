"""Conservative, exact synchronisation of the SimPy engine with ns-3's simulator.

ns-3 is stepped to each engine event. ``Ns3Environment.step`` first lets the radio advance
ns-3 to the time ``t`` of the engine's next event (``Ns3Radio.advance``), then runs that event.
Times cross in ns-3's resolution, integer nanoseconds: an engine time ``t`` (float seconds)
enters ns-3 as ``N(t) = ⌈t · 10⁹⌉`` ns (``to_ns``), and an ns-3 time ``r`` ns comes back as
the float nearest ``r / 10⁹``. ``N`` is monotone and ``N(t) / 10⁹ ≥ t``.

What the radio does in ``advance(t)``: set every node's mobility model to its robot's motion
from ns-3's now on (``Ns3Radio.sync_motion``), then run ns-3's events whose timestamps are
before ``N(t)`` (an ns-3 stop event at ``N(t)``; events at ``N(t)`` scheduled before it run
too). When a reception may change what ns-3 sees later (the fleet reacts to arrivals:
``on_receive`` updates change the robots' inputs, hence their positions in ns-3), ns-3 stops
instead right after the first instant ``r`` at which it delivers a copy. Every copy ns-3
delivers becomes an urgent engine event at ``r / 10⁹``, as the native channel's arrivals are.

The ordering argument. Write ``T`` for ns-3's clock and ``e`` for the engine's clock.

1. *Nothing from ns-3 arrives in the engine's past.* Between two calls of ``advance`` the
   engine processes events only up to ``T / 10⁹``: after ``advance(t)`` either ns-3 ran to
   ``T = N(t)``, and the engine's next events are at or before ``t ≤ N(t) / 10⁹``; or it
   stopped at a delivery ``T = r ≤ N(t)``, and the engine's next event is that delivery at
   ``r / 10⁹`` or an event at ``t`` inside the same nanosecond (``r = N(t)``). The next
   ``advance`` starts at that ``T``, and every event ns-3 runs in it, hence every delivery,
   has a timestamp ``≥ T``: it lands at or after the engine's clock ``e ≤ T / 10⁹``.
2. *Before the engine runs an event at t, ns-3 has run every event before t.* ``advance(t)``
   runs every ns-3 event before ``N(t) ≥ t · 10⁹``. If it stopped early at a delivery
   ``r < N(t)``, then ``r / 10⁹ < t`` and that delivery is the engine's next event; ns-3 has
   run every event before ``r``, and the following step advances from ``r`` towards ``t``
   again. If ``r = N(t)``, every event before ``N(t)`` has run.
3. *Nothing asyncmsn does reaches ns-3's past.* asyncmsn acts on ns-3 only while the engine
   runs an event at ``e``: a beacon is scheduled in ns-3 at ``N(e)`` and a fault takes effect at
   once. By 1, ``e ≤ T / 10⁹``, and ``T ≤ N(e)`` because ns-3 never runs beyond the engine's
   next event: a beacon enters ns-3 at ``max(N(e), T)``, which is ``N(e)``, and ns-3's events
   before it are already the past of both simulators. Positions ns-3 reads after ``T`` follow
   the robots' held inputs, which change only at engine events, after which ``sync_motion``
   runs before ns-3 moves on (with reacting robots ns-3 stops at every delivery, so an input
   changed at a delivery is in ns-3 before anything after it).

Within one nanosecond the two simulators may interleave either way (``r = N(t)``); that is
the resolution of ns-3's clock. The engine's own events are not changed: the same seed gives
the same engine schedule, and ns-3's draws come from streams fixed by the scenario's seed.
"""

from __future__ import annotations

import math
from typing import Protocol

import simpy

FAR_NS = 1 << 62
"""ns-3 time standing for "no engine event left" (about 146 years)."""


def to_ns(t: float) -> int:
    """``N(t) = ⌈t · 10⁹⌉``: the first ns-3 nanosecond not before engine time ``t`` (s)."""
    if t == math.inf:
        return FAR_NS
    n = math.ceil(t * 1e9)
    # t · 1e9 is rounded in floating point; make sure N(t) / 1e9 is not before t.
    while n / 1e9 < t:
        n += 1
    return n


class Ns3Radio(Protocol):
    """What the environment needs of the radio: bring ns-3 up to an engine time."""

    def advance(self, t: float) -> None:
        """Run ns-3 to the engine's next event at ``t`` seconds (see the module docstring)."""
        ...


class Ns3Environment(simpy.Environment):
    """A SimPy environment that steps an ns-3 radio to each of its events.

    Args:
        initial_time: The engine's start time in seconds. Default 0.
    """

    def __init__(self, initial_time: float = 0.0):
        super().__init__(initial_time)
        self.radio: Ns3Radio | None = None
        """The radio stepped before each event; set by the radio when it is built."""

    def step(self) -> None:
        """Advance ns-3 to the next event's time, then process the (possibly new) next event."""
        radio = self.radio
        if radio is not None:
            radio.advance(self.peek())
        super().step()
