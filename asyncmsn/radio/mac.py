"""Shared-medium contention: airtime, collisions, capture, half duplex, and CSMA.

Without a MAC (``radio.mac: none``) copies never interfere. With one, every transmission
occupies the air for ``airtime = (packet_bytes + listed bytes) · 8 / bitrate`` seconds, the
listed bytes being those of the neighbour list a beacon may carry (``radio.packet.listed_bytes``,
0 without mutual consistency), and:

* A copy occupies its receiver on ``[start, start + airtime)`` with ``start`` the transmit
  time plus the propagation delay (distance / c when enabled, else 0). It is handed to the
  receiver at the end of reception plus the configured ``radio.latency``, read as the
  receiver's processing time: it does not move the copy on the air, so it neither causes nor
  prevents a collision. Total latency = MAC waiting + propagation + airtime + latency; the
  packet keeps its creation timestamp, so the waiting shows up in the age.
* Interferers are the copies that exist: in range at transmit time and kept by the loss model
  (a copy the shadowing model puts below sensitivity neither interferes nor is sensed). Copies
  to a receiver that is down still occupy the air.
* Two copies whose intervals overlap at one receiver (half-open intervals: one ending exactly
  when the other starts does not overlap) collide, and both end ``collided``. With a capture
  threshold θ in dB, a copy survives iff its power exceeds the summed power of every copy
  overlapping it by θ or more (signal-to-interference ratio >= θ, noise ignored). Powers are
  the shadowing model's mean received power when that model is in use (its per-copy draw only
  decides whether the copy exists), else −10 η log10(max(d, 1 m)) (only differences matter).
* Half duplex: a robot cannot receive while it transmits; a copy overlapping its receiver's
  own transmission ends ``collided`` whatever its power, and the robot's own transmission is
  not affected. A spoiled copy ends ``collided`` even if its receiver is also down.
* A copy's outcome is final at the end of its reception, since every copy that could overlap
  it was sent before then. The delivery (eager event or deferred ``flush``) only reads it, so
  both arrival modes of the channel give the same tables.

That is the ``collision`` rule (``radio.mac.reception: collision``). The default ``sinr``
rule (``asyncmsn.radio.reception``: preamble lock, interference plus noise, the 802.15.4 error
model) keeps the access policies below and replaces only the medium.

Access policies decide when a beacon goes on the air:

* ``Aloha``: at once, when the robot creates it.
* ``Csma``: IEEE 802.15.4 unslotted CSMA-CA. With NB = 0 and BE = ``min_exponent``: wait a
  uniform number of slots in [0, 2^BE − 1], sense the sender's own receiver (busy while a copy
  is on the air at it or it transmits itself; sensing is instantaneous); if idle, transmit
  after the RX-to-TX ``turnaround``; if busy, NB += 1, BE = min(BE + 1, ``max_exponent``), and
  retry unless NB > ``max_backoffs``, in which case the beacon is dropped (counted). Two robots
  that sense within one turnaround of each other both transmit: that window, and hidden
  terminals, are where CSMA still collides. Each beacon contends on its own (no queue). A robot
  that fails while its beacon waits never sends it.

Waiting uses engine timeouts (normal priority) inside the channel; the robots do not change.
Robots that only beacon from a calendar (``robot.beacons``) run both policies under SINR
reception in compiled code instead (``radio.contention``), with the same results.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from asyncmsn.radio.packet import Packet, listed_bytes

if TYPE_CHECKING:
    import simpy

    from asyncmsn.radio.reception import SinrMedium, SinrReception


class Channel(Protocol):
    """What an access policy uses of the radio: ``radio.channel.Channel``, seen through this.

    The channel imports this module, so the policies depend on the protocol, not on it.
    """

    env: simpy.Environment
    medium: Medium | SinrMedium

    def transmit(self, packet: Packet) -> None:
        """Put ``packet`` on the air now."""

    def after(self, delay: float, callback: Callable[..., Any], *args: Any) -> None:
        """Call ``callback(*args)`` after ``delay`` seconds (a normal-priority timeout)."""


SPEED_OF_LIGHT = 299_792_458.0
"""Propagation speed of radio waves in m/s."""


class Reception:
    """One copy on the air at one receiver."""

    __slots__ = ("deaf", "end", "interference", "overlapped", "power", "start")

    def __init__(self, start: float, end: float, power: float):
        self.start = start
        """Start of reception in seconds."""
        self.end = end
        """End of reception in seconds (start + airtime)."""
        self.power = power
        """Received power in dBm (0 when capture is off)."""
        self.interference = 0.0
        """Summed power in mW of the copies overlapping this one."""
        self.overlapped = False
        """Some other copy overlapped this one at its receiver."""
        self.deaf = False
        """The receiver transmitted during the reception (half duplex)."""


class Medium:
    """What is on the air at every robot, and which receptions it spoils.

    Args:
        n: Number of robots.
        capture_threshold_db: Signal-to-interference ratio in dB at which a copy survives an
            overlap; ``None`` for no capture (every overlap loses both). Default ``None``.
    """

    def __init__(self, n: int, capture_threshold_db: float | None = None):
        self.capture_threshold_db = capture_threshold_db
        self._air: list[list[Reception]] = [[] for _ in range(n)]
        self._tx_start = [-math.inf] * n
        self._tx_end = [-math.inf] * n

    def busy(self, i: int, t: float) -> bool:
        """Whether robot ``i`` senses the medium busy at time ``t`` in seconds."""
        if self._tx_start[i] <= t < self._tx_end[i]:
            return True
        # Nothing ending by t can overlap anything sent from t on: drop it.
        air = self._air[i] = [c for c in self._air[i] if c.end > t]
        return any(c.start <= t for c in air)

    def transmit(
        self,
        src: int,
        t: float,
        airtime: float,
        receivers: list[int],
        starts: list[float],
        powers: list[float],
    ) -> list[Reception]:
        """Put a transmission of ``src`` starting at ``t`` on the air.

        Args:
            src: Sender id.
            t: Transmit time in seconds (the current time; calls come in time order).
            airtime: Duration of the transmission in seconds, > 0.
            receivers: Receivers of the copies that exist (in range, kept by the loss model).
            starts: Start of reception at each receiver in seconds, >= ``t``.
            powers: Received power at each receiver in dBm (ignored without capture).

        Returns:
            The receptions, one per receiver, whose outcome ``lost`` reads at delivery.
        """
        end = t + airtime
        for c in self._air[src]:
            if c.end > t and c.start < end:
                c.deaf = True
        if t < self._tx_end[src]:
            self._tx_end[src] = max(self._tx_end[src], end)
        else:
            self._tx_start[src], self._tx_end[src] = t, end
        capture = self.capture_threshold_db is not None
        copies = []
        tx_start, tx_end, all_air = self._tx_start, self._tx_end, self._air
        for j, s, power in zip(receivers, starts, powers, strict=True):
            e = s + airtime
            c = Reception(s, e, power)
            if tx_start[j] < e and s < tx_end[j]:
                c.deaf = True
            air = all_air[j]
            if air:
                air = all_air[j] = [o for o in air if o.end > t]
                for o in air:
                    if o.start < e and s < o.end:
                        c.overlapped = o.overlapped = True
                        if capture:
                            c.interference += 10.0 ** (o.power / 10.0)
                            o.interference += 10.0 ** (power / 10.0)
            air.append(c)
            copies.append(c)
        return copies

    def fates(self, copies: list[Reception]) -> tuple[np.ndarray, np.ndarray]:
        """Which receptions ``collided`` (``lost``) and which faded (none here), shape (m,)."""
        spoiled = self.lost(copies)
        return spoiled, np.zeros(len(spoiled), dtype=bool)

    def lost(self, copies: list[Reception]) -> np.ndarray:
        """Which receptions were spoiled (collision not captured, or half duplex), shape (m,)."""
        threshold = self.capture_threshold_db
        if threshold is None:
            return np.fromiter((c.deaf or c.overlapped for c in copies), bool, len(copies))
        return np.fromiter(
            (
                c.deaf or (c.overlapped and c.power - 10.0 * math.log10(c.interference) < threshold)
                for c in copies
            ),
            bool,
            len(copies),
        )


def path_loss_power(exponent: float) -> Callable[[np.ndarray], np.ndarray]:
    """Relative received power −10 η log10(max(d, 1 m)) in dB as a function of distance in m."""

    def power(d: np.ndarray) -> np.ndarray:
        return -10.0 * exponent * np.log10(np.maximum(d, 1.0))

    return power


def aloha_spoiled_fraction(others: int, rate: float, airtime: float) -> float:
    """Expected fraction of transmissions spoiled under pure ALOHA in a clique.

    A transmission is clean iff none of the ``others`` robots (every other robot of the clique,
    its receivers included by half duplex) starts within ±airtime of it; with independent
    random beacon phases each does so with probability 2·airtime·rate.

    Args:
        others: Number of other robots in the clique (dimensionless).
        rate: Beacons per second per robot in Hz.
        airtime: Seconds on the air per beacon.

    Returns:
        1 − (1 − 2·airtime·rate)^others.
    """
    return 1.0 - (1.0 - min(2.0 * airtime * rate, 1.0)) ** others


class Aloha:
    """Pure ALOHA on a shared medium: a beacon goes on the air the moment it is created.

    Args:
        packet_bytes: Bytes on the air per beacon, headers included, >= 1. Default 32.
        bitrate: Radio bit rate in bit/s, > 0. Default 250 000 (IEEE 802.15.4, 2.4 GHz), so
            the default airtime is 1.024 ms.
        capture_threshold_db: Signal-to-interference ratio in dB at which a copy survives an
            overlap; ``None`` for no capture. Default ``None``.
        propagation: Add the propagation delay distance / c to each copy. Default false.
        rx_power_dbm: Received power in dBm (or relative dB) as a function of distance in
            metres, used for capture. Default: ``path_loss_power(3.0)``.
        reception: SINR reception (``asyncmsn.radio.reception.SinrReception``) instead of the
            collision rule above; ``None`` for the collision rule. Default ``None``.
    """

    def __init__(
        self,
        packet_bytes: int = 32,
        bitrate: float = 250_000.0,
        capture_threshold_db: float | None = None,
        propagation: bool = False,
        rx_power_dbm: Callable[[np.ndarray], np.ndarray] | None = None,
        reception: SinrReception | None = None,
    ):
        if packet_bytes < 1 or bitrate <= 0:
            raise ValueError("need packet_bytes >= 1 and bitrate > 0")
        self.packet_bytes = int(packet_bytes)
        self.bitrate = float(bitrate)
        self.airtime = 8.0 * self.packet_bytes / self.bitrate
        """Duration in seconds of a beacon without a neighbour list."""
        self.capture_threshold_db = capture_threshold_db
        self.propagation = bool(propagation)
        self.rx_power_dbm = rx_power_dbm or path_loss_power(3.0)
        self.reception = reception
        if reception is not None and capture_threshold_db is not None:
            raise ValueError("capture applies to the collision rule only, not SINR reception")
        self.busy = 0
        """Busy channel assessments so far (CSMA only)."""
        self.dropped = 0
        """Beacons dropped after too many busy assessments so far (CSMA only)."""

    def airtime_of(self, packet: Packet) -> float:
        """Duration in seconds of ``packet`` on the air, its neighbour list included."""
        return 8.0 * (self.packet_bytes + listed_bytes(packet)) / self.bitrate

    @property
    def needs_distance(self) -> bool:
        """Whether the channel must compute sender–receiver distances for this MAC."""
        return self.propagation or self.capture_threshold_db is not None or self.sinr

    @property
    def sinr(self) -> bool:
        """Whether reception is by SINR (``radio.mac.reception: sinr``), not by collision."""
        return self.reception is not None

    def medium(self, n: int) -> Medium | SinrMedium:
        """A fresh shared medium for ``n`` robots under this MAC's reception rule."""
        if self.reception is not None:
            return self.reception.medium(n)
        return Medium(n, self.capture_threshold_db)

    def access(self, channel: Channel, packet: Packet) -> None:
        """Transmit ``packet`` now."""
        channel.transmit(packet)


class Csma(Aloha):
    """Unslotted CSMA-CA with binary exponential backoff (IEEE 802.15.4 style).

    Args:
        rng: Stream of the backoff draws.
        slot: Unit backoff period in seconds, > 0. Default 320e-6 (20 symbols of 16 µs).
        min_exponent: Initial backoff exponent BE (macMinBE), >= 0; 0 senses at once.
            Default 3.
        max_exponent: Largest backoff exponent (macMaxBE), >= ``min_exponent``. Default 5.
        max_backoffs: Busy channel assessments tolerated before the beacon is dropped
            (macMaxCSMABackoffs), >= 0. Default 4.
        turnaround: RX-to-TX turnaround in seconds between an idle assessment and the start of
            transmission, >= 0. Default 192e-6 (12 symbols).
        **shared: The ``Aloha`` arguments (airtime, capture, propagation, power).
    """

    def __init__(
        self,
        rng: np.random.Generator,
        slot: float = 320e-6,
        min_exponent: int = 3,
        max_exponent: int = 5,
        max_backoffs: int = 4,
        turnaround: float = 192e-6,
        **shared,
    ):
        super().__init__(**shared)
        if slot <= 0 or turnaround < 0 or not 0 <= min_exponent <= max_exponent:
            raise ValueError("need slot > 0, turnaround >= 0, 0 <= min_exponent <= max_exponent")
        if max_backoffs < 0:
            raise ValueError(f"max_backoffs must be >= 0, got {max_backoffs}")
        self.rng = rng
        self.slot = float(slot)
        self.min_exponent, self.max_exponent = int(min_exponent), int(max_exponent)
        self.max_backoffs = int(max_backoffs)
        self.turnaround = float(turnaround)

    def access(self, channel: Channel, packet: Packet) -> None:
        """Start the backoff of ``packet``: NB = 0, BE = ``min_exponent``."""
        self._backoff(channel, packet, 0)

    def _backoff(self, channel: Channel, packet: Packet, nb: int) -> None:
        exponent = min(self.min_exponent + nb, self.max_exponent)
        slots = int(self.rng.integers(1 << exponent))
        if slots:
            channel.after(slots * self.slot, self._assess, channel, packet, nb)
        else:
            self._assess(channel, packet, nb)

    def _assess(self, channel: Channel, packet: Packet, nb: int) -> None:
        if channel.medium.busy(packet.src, channel.env.now):
            self.busy += 1
            if nb >= self.max_backoffs:
                self.dropped += 1
                return
            self._backoff(channel, packet, nb + 1)
        elif self.turnaround > 0:
            channel.after(self.turnaround, channel.transmit, packet)
        else:
            channel.transmit(packet)
