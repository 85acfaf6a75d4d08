"""The validation scenarios, described once and built by both simulators.

A ``Cell`` is one scenario at one beacon rate under one MAC. ``positions`` and ``beacon_times``
give a replication's node positions (shared by both simulators) and, for ns-3, beacon times
drawn by asyncmsn's law (``radio.jitter``: the first beacon uniform in [0, 1/rate), each
period stretched by a uniform factor in [−jitter/2, jitter/2]); asyncmsn draws its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FRAME_BYTES = 32
"""Bytes on the air per beacon (1.024 ms at 250 kbit/s)."""
JITTER = 0.5
"""``radio.jitter`` of the beacons (dimensionless)."""
RATES = (2.0, 8.0, 20.0, 50.0)
"""Beacon rates in Hz."""
MACS = ("csma", "aloha")


@dataclass(frozen=True)
class Scenario:
    """Nodes uniform in a square, all copies on one channel.

    Attributes:
        name: Short name for the tables.
        n: Number of nodes.
        side: Side of the square in metres.
        fixed_rss_dbm: Received power of every copy in dBm (ns-3 FixedRss); ``None`` for
            log-distance path loss with ns-3's defaults.
    """

    name: str
    n: int
    side: float
    fixed_rss_dbm: float | None


SCENARIOS = (
    Scenario("clique, equal power", 20, 10.0, -60.0),
    Scenario("clique, log-distance", 20, 10.0, None),
    Scenario("field 300 m, log-distance", 50, 300.0, None),
)


@dataclass(frozen=True)
class Cell:
    """One scenario at one rate under one MAC."""

    scenario: Scenario
    rate: float
    mac: str


def cells(scenarios=SCENARIOS, rates=RATES, macs=MACS) -> list[Cell]:
    """Every combination, scenario-major."""
    return [Cell(s, r, m) for s in scenarios for m in macs for r in rates]


def positions(scenario: Scenario, replication: int) -> np.ndarray:
    """Node positions of one replication in metres, shape (n, 2)."""
    rng = np.random.default_rng([7, replication])
    return rng.uniform(0.0, scenario.side, (scenario.n, 2))


def beacon_times(n: int, rate: float, duration: float, replication: int):
    """Beacon times (sorted) and their senders for ns-3, by asyncmsn's jittered law."""
    rng = np.random.default_rng([11, replication])
    period = 1.0 / rate
    times, senders = [], []
    for i in range(n):
        t = rng.uniform(0.0, period)
        while t < duration:
            times.append(t)
            senders.append(i)
            t += period * (1.0 + JITTER * (rng.random() - 0.5))
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], np.asarray(senders)[order]
