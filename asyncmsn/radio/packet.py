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
        listed: The sender's candidate neighbours, sent only under mutual consistency
            (``robot.neighbourhood.MutualConsistency``); empty otherwise.
    """

    src: int
    seq: int
    t_send: float
    x: float
    y: float
    vx: float
    vy: float
    stamp: float
    listed: tuple[int, ...] = ()


STORED = 8
"""The leading fields a neighbour table keeps (``src`` .. ``stamp``): what the compiled
kernels take."""

LISTED_BYTES_PER_ID = 4
"""Bytes per id of ``listed`` on the air (32-bit robot ids); one more byte holds its length."""


def listed_bytes(packet: Packet) -> int:
    """Extra bytes on the air for the neighbour list ``packet`` carries (0 when none)."""
    return 1 + LISTED_BYTES_PER_ID * len(packet.listed) if packet.listed else 0
