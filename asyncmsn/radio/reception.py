"""SINR reception with preamble lock and the 802.15.4 error model, one receiver per robot.

``SinrMedium`` has the interface of ``mac.Medium`` (``busy``, ``transmit``, ``fates``) and
replaces its all-or-nothing rule (``radio.mac.reception: sinr``, the default for ``aloha``
and ``csma``). At every receiver j:

* **Power.** Each copy arrives at the power ``radio.mac.path_loss`` gives (or the shadowing
  loss model's own draw), in mW below. Interference at j at time t is the summed power of
  every other copy on the air at j then (the copies that exist: in range and kept by the
  loss model), whatever j does with them. The noise floor N is
  ``noise_floor_dbm``, default −106.99 dBm: thermal noise k·290 K over the 5 MHz ns-3 LR-WPAN
  integrates a channel over (noise factor 1).
* **Preamble lock.** A copy starting at s locks an idle receiver iff its SINR at s,
  P / (N + I(s)), exceeds ``lock_threshold_db`` (default −5 dB, ns-3's). The receiver is not
  idle while it is locked, while it transmits, or for ``rx_turnaround`` seconds after its
  transmission ends (TX-to-RX turnaround, default 192 µs = 12 symbols, as ns-3, whose MAC
  switches back to RX_ON after each frame). A copy that does not lock is lost and only
  interferes; there is no re-lock onto a stronger later copy.
* **Half duplex.** A receiver that starts transmitting while locked loses the locked copy
  (ns-3 cancels the reception when TX_ON is forced).
* **Error model.** The locked copy survives with probability Π_k (1 − BER(γ_k))^{b_k} over
  the chunks k of its reception between changes of interference (a copy starting or ending),
  γ_k its SINR on chunk k and b_k = duration × ``bitrate`` its bits (not rounded), BER the
  O-QPSK formula (``radio.error_model``). One uniform from the reception stream per locked
  copy decides, drawn when the copy is delivered (in delivery order, so runs repeat).
* **Sensing** (CSMA's clear channel assessment): busy while the robot transmits, is locked,
  or the power on the air at it is at least ``cca_threshold_dbm`` (default −96.58 dBm, ns-3's
  energy-detection threshold: sensitivity −106.58 dBm + 10 dB); ``None``: busy while any copy
  is on the air at it (the collision medium's rule).

A copy that fails ends ``collided`` if it overlapped another copy at its receiver or its
receiver's own transmission, else ``lost`` (too weak against noise alone).

Unlike ns-3 3.44, which evaluates a chunk at the interference present at its end (an
interferer that ends mid-reception is not counted), chunks here follow every change; with
frames of equal length the two differ only for an interferer that started before the lock.

The bookkeeping is compiled (numba): per receiver one row (``SinrMedium.rx``) holding its
transmission, its lock and the copies on the air at it, side by side because a copy touches
them all together. A receiver has at most one lock not yet accounted to its end, so the lock's
running state lives in the row too (the copy's power, the time its error was accounted to, the
log of its success probability so far, and log1p(−BER) at its SNR alone, ``_alone``, the chunk
most copies only ever see); per locked copy a record of 16 bytes (its final log and flags) waits
for the draw, in a ring that grows when full. A broadcast's copies go through one call, with
``_alone`` of each copy's power (computed per copy on the slow path, kept per pair of static
robots by ``radio.contention``: the same function of the same power either way).
"""

from __future__ import annotations

import math

import numpy as np

from asyncmsn.jit import njit
from asyncmsn.radio.error_model import _COEFFICIENTS, _EXPONENTS
from asyncmsn.radio.loss import LogDistanceShadowing
from asyncmsn.radio.propagation import LogDistance, Propagation

COLLIDED = -1
"""``transmit``'s code of a copy that cannot be received for interference or half duplex."""
WEAK = -2
"""``transmit``'s code of a copy too weak to lock against noise alone."""

# Columns of a receiver's row ``rx`` (float; LOCK .. COUNT hold integers): its transmission,
# the end of its lock, the lock's record (-1: none), the lock's slot among the copies on the air
# at it, how many of those slots are in use; the lock while it is on (a receiver has at most
# one lock not yet accounted to its end): the copy's power, the time its error was accounted
# to, the log of its success probability so far, log1p(-BER) at its SNR alone (``_alone``),
# its record's tag (R_TAG); then the slots from AIR on, A_WIDTH each.
TX_START, TX_END, LOCK_END, LOCK, LOCK_SLOT, COUNT = 0, 1, 2, 3, 4, 5
L_POWER, L_TIME, L_LOG, L_ALONE, L_TAG, AIR = 6, 7, 8, 9, 10, 11
# Fields of a copy on the air at a receiver (slot k at AIR + A_WIDTH k), side by side.
A_START, A_END, A_POWER, A_WIDTH = 0, 1, 2, 3
# Columns of the lock records ``rec`` (float): the log of the copy's success probability once
# accounted to its end (F_FINAL), and its flags plus its receiver times F_RX (as the lock
# started, then as it ended: the flags in between are the row's).
R_LOG, R_TAG = 0, 1
F_LIVE, F_DEAF, F_OVERLAP, F_FINAL, F_RX = 1, 2, 4, 8, 16


MEMO = 1 << 14
"""Rows of the medium's memo of ``_ber`` (``_ber_memo``): 256 kB. With lone chunks out of it
(``_alone``), 4 times as many rows spare a fifth of the BER evaluations on the radio workload
but miss the cache at every look-up."""
ALL_ZERO = 75.0
"""Linear SINR above which every term of the BER sum underflows to exactly 0 (the largest
exponent is −10 γ, and exp(x) is 0 in double precision below x = −745.13)."""


@njit(cache=True)
def _ber(sinr):  # pragma: no cover - compiled
    if sinr > ALL_ZERO:
        return 0.0  # what the sum gives: every exp is 0
    total = 0.0
    for k in range(_COEFFICIENTS.shape[0]):
        total += _COEFFICIENTS[k] * math.exp(_EXPONENTS[k] * sinr)
    ber = total * (8.0 / 15.0 / 16.0)
    return min(max(ber, 0.0), 0.5)


@njit(cache=True)
def _ber_memo(sinr, memo):  # pragma: no cover - compiled
    """``_ber(sinr)`` through a direct-mapped memo (rows ``(sinr, ber)``, NaN when empty).

    BER is a pure function of the double ``sinr``, so a hit is the very value: with robots
    that do not move, a receiver's lone chunks repeat the same SINR at every beacon.
    """
    if sinr > ALL_ZERO:
        return 0.0
    row = int(sinr * 1e6) & (memo.shape[0] - 1)
    if memo[row, 0] == sinr:
        return memo[row, 1]
    ber = _ber(sinr)
    memo[row, 0] = sinr
    memo[row, 1] = ber
    return ber


@njit(cache=True)
def _alone(p, noise, threshold, memo):  # pragma: no cover - compiled
    """``(gain, locks)`` of a copy at ``p`` mW with no other copy on the air at its receiver.

    ``gain`` is the log of the chance that a bit survives at its SNR, log1p(−BER) (0 when BER
    is 0), and ``locks`` whether that SNR clears ``threshold`` dB. Both are what ``_advance``
    and ``_put`` compute for an interference of exactly 0 (``noise + 0.0`` is ``noise``), so a
    caller may compute them once per power: robots that do not move send every beacon to the
    same receivers at the same powers (``radio.contention`` keeps them per pair).
    """
    ber = _ber_memo(p / noise, memo)
    gain = math.log1p(-ber) if ber > 0.0 else 0.0
    return gain, 10.0 * math.log10(p / noise) > threshold


@njit(cache=True, inline="always")
def _interference(j, t, skip, rx):  # pragma: no cover - compiled
    """Power in mW on the air at receiver ``j`` at ``t`` (half-open), slot ``skip`` aside."""
    total = 0.0
    for k in range(int(rx[j, COUNT])):
        a = AIR + A_WIDTH * k
        if k != skip and rx[j, a + A_START] <= t < rx[j, a + A_END]:
            total += rx[j, a + A_POWER]
    return total


@njit(cache=True, inline="always")
def _advance(j, t, rx, noise, bitrate, memo):  # pragma: no cover - compiled
    """Account the lock at ``j`` from its time up to ``t``, chunk by chunk."""
    u = rx[j, L_TIME]
    if t <= u:
        return
    own = int(rx[j, LOCK_SLOT])
    signal = rx[j, L_POWER]
    count = int(rx[j, COUNT])
    while u < t:
        # The next change of interference after u: a start or an end of another copy.
        nxt = t
        for k in range(count):
            if k == own:
                continue
            a = AIR + A_WIDTH * k
            if u < rx[j, a + A_START] < nxt:
                nxt = rx[j, a + A_START]
            if u < rx[j, a + A_END] < nxt:
                nxt = rx[j, a + A_END]
        interference = _interference(j, u, own, rx)
        if interference == 0.0:
            # A lone chunk: the copy's own SNR, whose log1p(-BER) its record keeps (_alone).
            gain = rx[j, L_ALONE]
        else:
            ber = _ber_memo(signal / (noise + interference), memo)
            gain = math.log1p(-ber) if ber > 0.0 else 0.0
        if gain != 0.0:  # log1p(-BER) < 0 for every BER > 0
            rx[j, L_LOG] += (nxt - u) * bitrate * gain
        u = nxt
    rx[j, L_TIME] = t


@njit(cache=True, inline="always")
def _finish(j, r, rec, rx, flags):  # pragma: no cover - compiled
    """Record ``r``, the lock at ``j`` accounted to its end: its log and ``flags`` besides."""
    rec[r, R_LOG] = rx[j, L_LOG]
    rec[r, R_TAG] = float(int(rx[j, L_TAG]) | flags | F_FINAL)
    rx[j, LOCK] = -1.0


@njit(cache=True)
def _transmit(
    src, t, airtime, receivers, arrive, powers, codes, rx, rec, rec_next, noise, threshold,
    turnaround, bitrate, memo,
):  # pragma: no cover - compiled  # fmt: skip
    """Put one broadcast on the air; ``codes[k]`` gets the record of copy k or a failure code.

    Returns -1 when done, else the receiver whose table is full (the caller grows it and
    calls again: nothing was changed) or -2 when the record ring needs to grow.
    """
    # Check room first, so that a retry after growth sees an untouched state.
    m = receivers.shape[0]
    full = _room(receivers, arrive, m, rx, rec, rec_next)
    if full != -1:
        return full
    gains = np.empty(m)
    locks = np.empty(m, dtype=np.bool_)
    for k in range(m):
        gains[k], locks[k] = _alone(powers[k], noise, threshold, memo)
    _put(
        src, t, airtime, receivers, arrive, powers, gains, locks, codes, m, rx, rec, rec_next,
        noise, threshold, turnaround, bitrate, memo,
    )  # fmt: skip
    return -1


@njit(cache=True)
def _room(receivers, arrive, m, rx, rec, rec_next):  # pragma: no cover
    """Whether the copies ``receivers[:m]`` starting at ``arrive[:m]`` fit (``_transmit``'s codes).

    Returns -1 if they do, else the receiver whose table is full, or -2 when the ring of
    lock records is.
    """
    capacity = rec.shape[0]
    width = (rx.shape[1] - AIR) // A_WIDTH
    for k in range(m):
        j = receivers[k]
        count = int(rx[j, COUNT])
        # The tag (always >= 0) is read only to fetch the row's second cache line (the lock's
        # log, the first copies on the air), which _put needs next: here the misses of all
        # the receivers' rows overlap. Either way the test below is a sufficient one.
        if count < width and rx[j, L_TAG] >= 0.0:
            continue  # the copies still in its table include the live ones
        live = 0
        for q in range(count):
            if rx[j, AIR + A_WIDTH * q + A_END] > arrive[k]:
                live += 1
        if live + 1 > width:
            return j
    if m > capacity:
        return -2
    r = rec_next[0]
    for _ in range(m):
        if int(rec[r, R_TAG]) & F_LIVE:
            return -2
        r = r + 1 if r + 1 < capacity else 0
    return -1


@njit(cache=True)
def _put(
    src, t, airtime, receivers, arrive, powers, gains, locks, codes, m, rx, rec, rec_next, noise,
    threshold, turnaround, bitrate, memo,
):  # pragma: no cover - compiled  # fmt: skip
    """``_transmit`` of the copies ``[:m]`` once ``_room`` has found room for them.

    ``gains[k]`` and ``locks[k]`` are ``_alone`` of copy k's power.
    """
    capacity = rec.shape[0]
    end = t + airtime
    # The sender's own transmission: a copy it is locked on is lost (half duplex).
    r = int(rx[src, LOCK])
    if r >= 0 and rx[src, LOCK_END] > t:
        _advance(src, t, rx, noise, bitrate, memo)
        _finish(src, r, rec, rx, F_DEAF)
    if t < rx[src, TX_END]:
        rx[src, TX_END] = max(rx[src, TX_END], end)
    else:
        rx[src, TX_START] = t
        rx[src, TX_END] = end
    for k in range(m):
        j = receivers[k]
        s = arrive[k]
        e = s + airtime
        p = powers[k]
        r = int(rx[j, LOCK])
        if r >= 0:
            # A lock that ended before this copy is accounted to its end and frees the
            # receiver; one still on is accounted up to here. (One call site: it is inlined.)
            ended = rx[j, LOCK_END] <= s
            until = rx[j, LOCK_END] if ended else s
            _advance(j, until, rx, noise, bitrate, memo)
            if ended:
                _finish(j, r, rec, rx, 0)
                r = -1
            else:
                rx[j, L_TAG] = float(int(rx[j, L_TAG]) | F_OVERLAP)
        # Drop the copies over at j by s, keeping the locked one's slot index current.
        n_live = 0
        for q in range(int(rx[j, COUNT])):
            a = AIR + A_WIDTH * q
            if rx[j, a + A_END] > s:
                if r >= 0 and q == int(rx[j, LOCK_SLOT]):
                    rx[j, LOCK_SLOT] = n_live
                b = AIR + A_WIDTH * n_live
                rx[j, b + A_START] = rx[j, a + A_START]
                rx[j, b + A_END] = rx[j, a + A_END]
                rx[j, b + A_POWER] = rx[j, a + A_POWER]
                n_live += 1
        rx[j, COUNT] = n_live
        interference = _interference(j, s, -1, rx)
        overlapped = interference > 0.0 or n_live > 0
        deaf = rx[j, TX_START] < e and s < rx[j, TX_END] + turnaround
        if r >= 0 or deaf:
            codes[k] = COLLIDED
        elif (
            locks[k]
            if interference == 0.0
            else 10.0 * math.log10(p / (noise + interference)) > threshold
        ):
            r = rec_next[0]
            rec_next[0] = r + 1 if r + 1 < capacity else 0
            rec[r, R_LOG] = 0.0
            rec[r, R_TAG] = float(F_RX * j + F_LIVE + (F_OVERLAP if overlapped else 0))
            rx[j, L_TAG] = rec[r, R_TAG]
            rx[j, L_POWER] = p
            rx[j, L_TIME] = s
            rx[j, L_LOG] = 0.0
            rx[j, L_ALONE] = gains[k]
            rx[j, LOCK] = r
            rx[j, LOCK_SLOT] = n_live
            rx[j, LOCK_END] = e
            codes[k] = r
        else:
            # Too weak against noise alone: 10 log10(p / noise) <= threshold.
            codes[k] = COLLIDED if locks[k] else WEAK
        b = AIR + A_WIDTH * n_live
        rx[j, b + A_START] = s
        rx[j, b + A_END] = e
        rx[j, b + A_POWER] = p
        rx[j, COUNT] = n_live + 1


SURE = 2.0**-40
"""Margin of ``_survives``' bounds: about 9e-13, thousands of times the error of the C
library's ``exp`` on (0, 1] (glibc's is below one unit in the last place, at most 2^-52)."""


@njit(cache=True, inline="always")
def _survives(u, log):  # pragma: no cover - compiled
    """``u < exp(log)`` for ``log <= 0`` (a locked copy's draw against its success probability).

    For x <= 0, exp(x) lies in [1 + x, 1 + x + x²/2] (the Taylor series alternates), so a draw
    below 1 + x − ``SURE`` is below the library's exp(x) and one at or above
    1 + x + x²/2 + ``SURE`` is not, whatever the last bits of that exp and of the rounding of
    the bounds; ``exp`` decides only between the two, as ``u < exp(log)`` did. Most copies are
    nearly sure (log about −1e-10): exp was most of a flush's compiled time.
    ``tests/test_reception.py::test_the_survival_bounds_decide_as_exp_does`` checks draws at and
    next to exp(x) itself.
    """
    low = 1.0 + log
    if u < low - SURE:
        return True
    if u >= low + 0.5 * log * log + SURE:
        return False
    return u < math.exp(log)


@njit(cache=True)
def _outcomes(codes, draws, rec, out):  # pragma: no cover - compiled
    """``out[k]``: 0 received, 1 collided, 2 lost, for settled ``codes``; frees their records.

    ``draws`` holds one uniform per locked copy, in order.
    """
    used = 0
    for k in range(codes.shape[0]):
        out[k] = _outcome(codes[k], draws, used, rec)
        if codes[k] >= 0:
            used += 1


@njit(cache=True, inline="always")
def _outcome(r, draws, used, rec):  # pragma: no cover - compiled
    """The outcome (0 received, 1 collided, 2 lost) of settled code ``r``; frees its record.

    A locked copy takes the draw ``draws[used]``.
    """
    if r == COLLIDED:
        return 1
    if r == WEAK:
        return 2
    flags = int(rec[r, R_TAG])
    ok = _survives(draws[used], rec[r, R_LOG]) and not flags & F_DEAF
    rec[r, R_TAG] = 0.0
    return 0 if ok else (1 if flags & (F_OVERLAP | F_DEAF) else 2)


@njit(cache=True)
def _settle(codes, rec, rx, noise, bitrate, memo):  # pragma: no cover - compiled
    """Account every locked copy among ``codes`` to its end (all its interferers are known).

    Returns:
        How many of ``codes`` locked: the draws their outcomes take.
    """
    locked = 0
    for k in range(codes.shape[0]):
        r = codes[k]
        if r < 0:
            continue
        locked += 1
        if int(rec[r, R_TAG]) & F_FINAL:
            continue
        j = int(rec[r, R_TAG]) // F_RX
        _advance(j, rx[j, LOCK_END], rx, noise, bitrate, memo)
        _finish(j, r, rec, rx, 0)
    return locked


@njit(cache=True)
def _deliveries(
    codes, draws, rec, receivers, sizes, listening, everyone, kept, offsets, counts
):  # pragma: no cover - compiled  # fmt: skip
    """The outcomes of settled groups of copies, and the receivers of those delivered.

    Group g holds the next ``sizes[g]`` (>= 1) copies: ``receivers`` and medium ``codes``.
    A received copy is delivered if its receiver listens (``everyone``, or ``listening`` of
    it); those receivers go to ``kept[offsets[g]:offsets[g + 1]]``, group by group.
    ``counts`` gets ``(collided, lost, receiver down, delivered)``. The outcomes are
    ``_outcomes``' with ``draws`` (one uniform per locked copy, in order), whose records it
    frees.

    Returns:
        The number of receivers delivered to.
    """
    collided = lost = down = 0
    used = 0
    q = 0
    n = 0
    offsets[0] = 0
    for g in range(sizes.shape[0]):
        for _ in range(sizes[g]):
            r = codes[q]
            outcome = _outcome(r, draws, used, rec)
            if r >= 0:
                used += 1
            if outcome == 1:
                collided += 1
            elif outcome == 2:
                lost += 1
            elif everyone or listening[receivers[q]]:
                kept[n] = receivers[q]
                n += 1
            else:
                down += 1
            q += 1
        offsets[g + 1] = n
    counts[0] = collided
    counts[1] = lost
    counts[2] = down
    counts[3] = n
    return n


@njit(cache=True, inline="always")
def _busy(i, t, rx, cca):  # pragma: no cover - compiled
    # Inlined: the compiled MAC senses at every backoff's end (radio.contention._contend).
    if rx[i, TX_START] <= t < rx[i, TX_END]:
        return True
    if rx[i, LOCK] >= 0.0 and rx[i, LOCK_END] > t:
        return True
    total = 0.0
    for k in range(int(rx[i, COUNT])):
        a = AIR + A_WIDTH * k
        if rx[i, a + A_START] <= t < rx[i, a + A_END]:
            if cca < 0.0:
                return True
            total += rx[i, a + A_POWER]
    return cca >= 0.0 and total >= cca


def _rows(n: int, width: int) -> np.ndarray:
    """Fresh rows of ``n`` receivers with room for ``width`` copies or more, 64-byte aligned.

    Idle: no transmission or lock (-inf), no record, no copy. Each row starts a cache line (its
    size rounded up to 8 doubles).
    """
    size = (AIR + A_WIDTH * width + 7) // 8 * 8
    flat = np.zeros(n * size + 8)
    skip = (-flat.ctypes.data % 64) // 8
    rows = flat[skip : skip + n * size].reshape(n, size)
    rows[:, TX_START] = rows[:, TX_END] = rows[:, LOCK_END] = -np.inf
    rows[:, LOCK] = -1.0
    return rows


def dbm_to_mw(dbm: np.ndarray | float) -> np.ndarray:
    """Power in mW of ``dbm`` dBm."""
    return 10.0 ** (np.asarray(dbm, dtype=float) / 10.0)


class SinrMedium:
    """The air at every robot under SINR reception (module docstring).

    Args:
        n: Number of robots.
        rng: Stream of the error-model draws (one per locked copy delivered).
        bitrate: Bits per second on the air, > 0; sets the bits of a chunk. Default 250 000.
        noise_floor_dbm: Noise power N in dBm. Default −106.99.
        lock_threshold_db: SINR in dB a copy must exceed at its start to lock. Default −5.
        cca_threshold_dbm: Energy on the air in dBm at which sensing reports busy; ``None``:
            any copy on the air. Default −96.58.
        rx_turnaround: Seconds after its own transmission during which a robot cannot lock,
            >= 0. Default 192e-6.
    """

    def __init__(
        self,
        n: int,
        rng: np.random.Generator,
        bitrate: float = 250_000.0,
        noise_floor_dbm: float = -106.99,
        lock_threshold_db: float = -5.0,
        cca_threshold_dbm: float | None = -96.58,
        rx_turnaround: float = 192e-6,
    ):
        if bitrate <= 0 or rx_turnaround < 0:
            raise ValueError("need bitrate > 0 and rx_turnaround >= 0")
        self.rng = rng
        self.bitrate = float(bitrate)
        self.noise = float(dbm_to_mw(noise_floor_dbm))
        self.lock_threshold_db = float(lock_threshold_db)
        self.cca = -1.0 if cca_threshold_dbm is None else float(dbm_to_mw(cca_threshold_dbm))
        self.rx_turnaround = float(rx_turnaround)
        self.rx = _rows(n, 8)
        """One row per robot (``TX_START`` .. ``L_ALONE``), then the copies on the air at it,
        up to ``width`` of them: start, end and power in mW (``A_*``), ``COUNT`` in use."""
        self.rec = np.zeros((1024, 2))
        self.rec_next = np.zeros(1, dtype=np.int64)
        self.memo = np.full((MEMO, 2), np.nan)
        """Memo of BER by SINR (``_ber_memo``): speed only, the values are ``_ber``'s."""

    @property
    def width(self) -> int:
        """Copies on the air a receiver's row has room for."""
        return (self.rx.shape[1] - AIR) // A_WIDTH

    def _widen(self) -> None:
        """Double the room for copies on the air at one receiver."""
        old = self.rx
        self.rx = _rows(len(old), 2 * self.width)
        self.rx[:, : old.shape[1]] = old

    def _grow_records(self) -> None:
        """Double the ring of lock records; live records keep their index."""
        old = self.rec
        self.rec = np.zeros((2 * len(old), old.shape[1]))
        self.rec[: len(old)] = old
        self.rec_next[0] = len(old)

    def busy(self, i: int, t: float) -> bool:
        """Whether robot ``i`` senses the medium busy at time ``t`` in seconds."""
        return bool(_busy(i, t, self.rx, self.cca))

    def transmit(
        self,
        src: int,
        t: float,
        airtime: float,
        receivers: list[int],
        starts: list[float],
        powers: list[float],
    ) -> np.ndarray:
        """Put a transmission of ``src`` starting at ``t`` on the air.

        Args:
            src: Sender id.
            t: Transmit time in seconds (calls come in time order).
            airtime: Duration of the transmission in seconds, > 0.
            receivers: Receivers of the copies that exist, shape (m,).
            starts: Start of reception at each receiver in seconds, >= ``t``.
            powers: Received power at each receiver in dBm.

        Returns:
            One code per copy (a lock record, ``COLLIDED`` or ``WEAK``) for ``fates``.
        """
        receivers = np.asarray(receivers, dtype=np.int64)
        arrive = np.asarray(starts, dtype=float)
        mw = dbm_to_mw(powers) if len(receivers) else np.zeros(0)
        codes = np.empty(len(receivers), dtype=np.int64)
        while True:
            code = _transmit(
                src, t, airtime, receivers, arrive, mw, codes, self.rx, self.rec, self.rec_next,
                self.noise, self.lock_threshold_db, self.rx_turnaround, self.bitrate, self.memo,
            )  # fmt: skip
            if code == -1:
                return codes
            if code == -2:
                self._grow_records()
            else:
                self._widen()

    def success_probability(self, copies) -> np.ndarray:
        """Probability that each copy is received, shape (m,): 0 for a copy that did not lock.

        Copies must have ended at their receivers (every copy overlapping them is known).
        """
        codes = np.asarray(copies, dtype=np.int64)
        _settle(codes, self.rec, self.rx, self.noise, self.bitrate, self.memo)
        prob = np.zeros(len(codes))
        locked = codes >= 0
        rows = self.rec[codes[locked]]
        deaf = (rows[:, R_TAG].astype(np.int64) & F_DEAF) != 0
        prob[locked] = np.where(deaf, 0.0, np.exp(rows[:, R_LOG]))
        return prob

    def fates(self, copies) -> tuple[np.ndarray, np.ndarray]:
        """Which delivered copies ``collided`` and which were ``lost`` (masks, shape (m,)).

        Draws one uniform per copy that locked its receiver, in order, and frees its record.
        """
        codes = np.asarray(copies, dtype=np.int64)
        locked = _settle(codes, self.rec, self.rx, self.noise, self.bitrate, self.memo)
        draws = self.rng.random(locked)
        out = np.empty(len(codes), dtype=np.int64)
        _outcomes(codes, draws, self.rec, out)
        return out == 1, out == 2

    def deliveries(
        self,
        codes: np.ndarray,
        receivers: np.ndarray,
        sizes: np.ndarray,
        listening: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``fates`` of groups of copies, and the receivers each group is delivered to.

        Args:
            codes: Medium codes of the copies (``transmit``'s), every one ended.
            receivers: Their receivers, group after group.
            sizes: Copies per group, each >= 1.
            listening: Which robots listen; ``None``: all of them.

        Returns:
            ``(kept, offsets, counts)``: group g's receivers that take their copy,
            ``kept[offsets[g]:offsets[g + 1]]`` in order; ``counts`` of copies collided,
            lost, to a robot not listening and delivered. The same draws and outcomes as
            ``fates(codes)`` (``tests/test_reception.py::test_deliveries_are_the_fates_masks``).
        """
        locked = _settle(codes, self.rec, self.rx, self.noise, self.bitrate, self.memo)
        draws = self.rng.random(locked)
        kept = np.empty(len(codes), dtype=np.int64)
        offsets = np.empty(len(sizes) + 1, dtype=np.int64)
        counts = np.zeros(4, dtype=np.int64)
        everyone = listening is None
        listening = np.zeros(0, dtype=np.bool_) if everyone else listening
        n = _deliveries(
            codes, draws, self.rec, receivers, sizes, listening, everyone, kept, offsets, counts
        )
        return kept[:n], offsets, counts


class SinrReception:
    """What a MAC needs to put its copies on a ``SinrMedium``: powers and the medium's settings.

    Args:
        rng: Stream of the error-model draws.
        path_loss: Mean received power model (``radio.mac.path_loss``). Default
            ``LogDistance()``.
        shadowing: A ``LogDistanceShadowing`` loss model whose per-copy draw decides both
            whether a copy exists and its power (then ``path_loss`` is unused); ``None`` for
            none. Default ``None``.
        **medium: ``SinrMedium``'s settings (bitrate, noise floor, thresholds, turnaround).
    """

    def __init__(
        self,
        rng: np.random.Generator,
        path_loss: Propagation | None = None,
        shadowing: LogDistanceShadowing | None = None,
        **medium,
    ):
        self.rng = rng
        self.path_loss = path_loss or LogDistance()
        self.shadowing = shadowing
        self.settings = medium

    def medium(self, n: int) -> SinrMedium:
        """A fresh medium for ``n`` robots."""
        return SinrMedium(n, self.rng, **self.settings)
