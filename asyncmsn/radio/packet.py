"""The beacon a robot broadcasts: one immutable record per broadcast, shared by every copy."""

from __future__ import annotations

from typing import NamedTuple


class Packet(NamedTuple):
    """A timestamped position beacon.

    Attributes:
        src: Sender id.
        seq: Sender's sequence number, from 0.
        t_send: True send time (simulation time), seconds.
        x: Sender's x at send time, metres.
        y: Sender's y at send time, metres.
        vx: Sender's x velocity at send time, m/s.
        vy: Sender's y velocity at send time, m/s.
        stamp: Send time as the sender's own clock reads it, seconds; receivers compute ages
            from it with their own clocks (equal to ``t_send`` with ideal clocks).
    """

    src: int
    seq: int
    t_send: float
    x: float
    y: float
    vx: float
    vy: float
    stamp: float
