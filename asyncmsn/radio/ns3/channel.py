"""The asyncmsn side of the ns-3 backend: a channel whose frames go through ns-3.

``Ns3Channel`` stands where ``asyncmsn.radio.channel.Channel`` stands (robots, faults and the
simulation call the same methods). Every robot is an ns-3 node with an LR-WPAN or an 802.11g
ad hoc device (``radio.ns3.device``; ``shim``'s drivers); a beacon becomes a frame handed to
ns-3 at the same simulated time; each copy ns-3 passes up becomes a delivery at ns-3's
receive time; every other copy gets the status its ns-3 fate maps to (``shim``'s docstring,
``docs/radio.md``). ns-3 is stepped to each engine event (``sync``).

Motion. Each node has a ``ConstantAccelerationMobilityModel``. Before ns-3 runs on, every
robot whose row of the kinematics changed (a new input, a stop) gets its model reset to its
position and velocity at ns-3's now and its held input as the acceleration: exact for the
holonomic double integrator, whose input is constant between engine events. Unicycles
(``robot.unicycle``) are the same rows: their kinematics follow the point ahead of the axle,
which is where asyncmsn's radio and controller place the robot, and whose feedback-linearised
motion is that double integrator; so the node sits exactly at the point ahead (the axle is
``offset`` behind it, at the heading the unicycle integrates).

Seeds. ns-3's seed, run number and the devices' stream numbers (``AssignStreams``) are drawn
from the scenario's ``SeedSequence`` (``Component.NS3``): reruns are bit-identical, in one
process or several.
"""

from __future__ import annotations

import itertools

import numpy as np
import simpy

from asyncmsn import engine
from asyncmsn.config.ns3_models import Ns3Config
from asyncmsn.config.radio_models import FixedRssConfig
from asyncmsn.radio.channel import STATUS_NAMES, CopyStatus, PacketLog
from asyncmsn.radio.ns3 import shim
from asyncmsn.radio.ns3.sync import FAR_NS, Ns3Environment, to_ns
from asyncmsn.radio.packet import Packet, listed_bytes
from asyncmsn.robot.state import Kinematics

N_COUNTS = 4
"""Leading entries of the shim's ``Counts()``: offered, transmitted, busy, failures."""


class _LinkFaults(list):
    """``Channel.impairments`` for ns-3: a partition cuts its links in ns-3's per-link loss."""

    def __init__(self, channel: Ns3Channel):
        super().__init__()
        self.channel = channel

    def append(self, impairment) -> None:
        """Put a link fault into effect in ns-3 now."""
        self.channel.cut(impairment, +1)
        super().append(impairment)

    def remove(self, impairment) -> None:
        """End a link fault in ns-3 now."""
        self.channel.cut(impairment, -1)
        super().remove(impairment)


class Ns3Channel:
    """Broadcasts through ns-3, stepped by an ``Ns3Environment``.

    Args:
        env: The engine; it must be an ``Ns3Environment`` (it steps this radio).
        kin: The robots' kinematics (positions follow them in ns-3).
        settings: ``radio.ns3``.
        rng: The ``Component.NS3`` stream: ns-3's seed, run and stream numbers.
        log: Optional per-copy log; ``None`` keeps only the counts.
    """

    mac = None
    _fast = None
    """No native MAC and no compiled broadcast (``robot.beacons`` then runs per robot)."""

    def __init__(
        self,
        env: Ns3Environment,
        kin: Kinematics,
        settings: Ns3Config,
        rng: np.random.Generator,
        log: PacketLog | None = None,
    ):
        if not isinstance(env, Ns3Environment):
            raise TypeError("the ns-3 backend needs an Ns3Environment")
        self.env, self.kin, self.settings, self.log = env, kin, settings, log
        self.n = n = len(kin)
        self.ns3 = shim.load()
        self.device = shim.device(settings.device)
        for status in CopyStatus:
            assert int(getattr(self.ns3, status.name)) == int(status), status
        seed, run = (int(x) for x in rng.integers(1, 2**31 - 1, size=2))
        stream_base = int(rng.integers(0, 2**40))
        loss = settings.path_loss
        if isinstance(loss, FixedRssConfig):
            params = (loss.rss_dbm, 0.0, 0.0)
        else:
            params = (loss.exponent, loss.reference_distance, loss.reference_loss_db)
        self.device.Setup(
            n, settings.mac == "aloha", isinstance(loss, FixedRssConfig), *params,
            settings.payload_bytes, settings.min_exponent, settings.max_exponent,
            settings.max_backoffs, seed, run, stream_base, log is not None,
        )  # fmt: skip
        self._synced = None
        self._now_ns = 0
        self.sync_motion()
        self.frames: list[Packet] = []
        """Every beacon handed to ns-3, by frame id."""
        self.sink = lambda packet, receivers: None
        self.deferred = False
        self.delivered = 0
        self.beacons = 0
        self.listening = np.ones(n, dtype=bool)
        self.impairments = _LinkFaults(self)
        self.extra_delay = 0.0
        """Latency spikes are not modelled under ns-3 (the config refuses them)."""
        self._keys = engine.Keys(env)
        env.radio = self

    # --- what robots, faults and the simulation call ------------------------------------

    def attach(self, sink, deferred: bool = False, sink_many=None, sink_batch=None) -> None:
        """Register ``sink(packet, receivers)``, called at every delivery instant.

        Args:
            sink: Receives each packet with the receivers ns-3 passed it up to at one instant.
            deferred: The sink only stores what it gets: ns-3 then runs to each engine event
                without stopping at its deliveries. Default False.
            sink_many: Unused (deliveries are engine events).
            sink_batch: Unused.
        """
        self.sink = sink
        self.deferred = deferred

    def flush(self, t: float, inclusive: bool = True) -> None:
        """Nothing to do: ns-3's deliveries are engine events, in by the time anyone reads."""

    def broadcast(self, packet: Packet) -> None:
        """Hand ``packet`` to its sender's ns-3 device, at the engine's time."""
        frame = len(self.frames)
        self.frames.append(packet)
        self.beacons += 1
        self.device.Send(packet.src, frame, to_ns(self.env.now), listed_bytes(packet))

    def set_listening(self, robot_id: int, listening: bool) -> None:
        """Switch robot ``robot_id``'s receiver on or off in ns-3 (crashes, deaf robots)."""
        self.listening[robot_id] = listening
        self.device.SetListening(int(robot_id), bool(listening))

    def cut(self, impairment, delta: int) -> None:
        """Cut (``delta`` +1) or restore (−1) the links a partition blocks, in ns-3 now."""
        side = getattr(impairment, "side", None)
        if side is None:
            raise NotImplementedError(
                f"{type(impairment).__name__} is not modelled under radio.backend ns3"
            )
        a, b = np.flatnonzero(side == 1), np.flatnonzero(side == 2)
        pairs = np.stack(np.meshgrid(a, b, indexing="ij"), axis=-1).reshape(-1, 2)
        pairs = np.ascontiguousarray(pairs, dtype=np.int32)
        self.ns3.CutLinks(pairs, len(pairs), int(delta))

    # --- stepping (sync) ------------------------------------------------------------------

    def now(self) -> float:
        """ns-3's clock in seconds."""
        return self._now_ns / 1e9

    def sync_motion(self) -> None:
        """Reset the mobility of every robot whose motion changed, from ns-3's now on."""
        kin = self.kin
        t = self._now_ns / 1e9
        if self._synced is None:
            changed = np.arange(self.n)
            self._synced = (kin.t.copy(), kin.v.copy(), kin.u.copy())
        else:
            st, sv, su = self._synced
            moved = kin.t != st
            moved |= (kin.u != su).any(axis=1)
            moved |= (kin.v != sv).any(axis=1)
            changed = np.flatnonzero(moved)
            if len(changed) == 0:
                return
            st[changed], sv[changed], su[changed] = kin.t[changed], kin.v[changed], kin.u[changed]
        accel = kin.u[changed]
        rows = np.empty((len(changed), 7))
        rows[:, 0] = changed
        rows[:, 1:3] = kin.positions_at(t, changed)
        rows[:, 3:5] = kin.velocities_at(t, changed)
        rows[:, 5:7] = accel
        self.ns3.SetMotion(rows, len(rows))

    def advance(self, t: float) -> None:
        """Run ns-3 up to the engine's next event at ``t`` (``sync``) and take its fates."""
        until = to_ns(t)
        if until <= self._now_ns:
            return
        self.sync_motion()
        self._now_ns = int(self.ns3.Advance(min(until, FAR_NS), not self.deferred))
        ns3 = self.ns3
        size = ns3.outTime.size()
        if size == 0:
            return
        times = np.frombuffer(ns3.outTime.data(), dtype=np.int64, count=size).copy()
        frames = np.frombuffer(ns3.outFrame.data(), dtype=np.int32, count=size).astype(np.int64)
        receivers = np.frombuffer(ns3.outReceiver.data(), dtype=np.int32, count=size)
        receivers = receivers.astype(np.int64)
        statuses = np.frombuffer(ns3.outStatus.data(), dtype=np.int32, count=size).astype(np.int64)
        ns3.ClearOut()
        self._take(times, frames, receivers, statuses)

    def _take(self, times, frames, receivers, statuses) -> None:
        """Deliveries become urgent engine events, grouped by (instant, frame)."""
        log = self.log
        if log is not None:
            gone = statuses != CopyStatus.DELIVERED
            # Copies out of range are counted, not logged, as natively.
            for k in np.flatnonzero(gone & (statuses != CopyStatus.OUT_OF_RANGE)):
                packet = self.frames[frames[k]]
                log.add(packet.t_send, [times[k] / 1e9], packet.src, receivers[k : k + 1],
                        int(statuses[k]))  # fmt: skip
            keep = ~gone
            times, frames, receivers = times[keep], frames[keep], receivers[keep]
        if len(times) == 0:
            return
        # Copies come out in time order; group consecutive ones of one frame at one instant.
        if len(times) == 1:
            bounds = [(0, 1)]
        else:
            cut = np.flatnonzero((times[1:] != times[:-1]) | (frames[1:] != frames[:-1])) + 1
            edges = [0, *cut.tolist(), len(times)]
            bounds = list(itertools.pairwise(edges))
        env, keys = self.env, self._keys
        for start, stop in bounds:
            at = max(int(times[start]) / 1e9, env.now)
            packet = self.frames[frames[start]]
            event = engine.triggered(simpy.Event(env), (packet, receivers[start:stop]))
            event.callbacks.append(self._arrive)
            keys.push(at, engine.URGENT, keys.take(), event)

    def _arrive(self, event: simpy.Event) -> None:
        packet, receivers = event._value
        self.delivered += len(receivers)
        if self.log is not None:
            now = np.full(len(receivers), self.env.now)
            self.log.add(packet.t_send, now, packet.src, receivers, CopyStatus.DELIVERED)
        self.sink(packet, receivers)

    # --- counts ---------------------------------------------------------------------------

    def _counts(self) -> list[float]:
        return list(self.ns3.Counts())

    @property
    def broadcasts(self) -> int:
        """Frames ns-3 put on the air."""
        return int(self._counts()[1])

    def status_counts(self) -> dict[str, int]:
        """Copies by status; they add up to ``broadcasts × (n − 1)``.

        ``delivered`` counts the copies the engine has handed over; copies ns-3 passed up
        whose engine event had not come by the end are ``in_flight``, as natively.
        """
        raw = self._counts()
        fates = [int(x) for x in raw[N_COUNTS:]]
        fates[CopyStatus.DELIVERED] = self.delivered
        fates[CopyStatus.IN_FLIGHT] = 0
        fates[CopyStatus.IN_FLIGHT] = int(raw[1]) * (self.n - 1) - sum(fates)
        return dict(zip(STATUS_NAMES, fates, strict=True))

    def mac_counts(self) -> dict[str, int]:
        """Beacons by fate at ns-3's MAC, and busy channel assessments (as ``Channel``'s)."""
        _, transmitted, busy, failures = (int(x) for x in self._counts()[:N_COUNTS])
        return dict(
            beacons=self.beacons,
            transmitted=transmitted,
            dropped=failures,
            abandoned=0,
            waiting=self.beacons - transmitted - failures,
            busy=busy,
        )
