"""One replication of a validation cell in asyncmsn (SINR reception, or the ns-3 backend)."""

from __future__ import annotations

from scenarios import FRAME_BYTES, JITTER, Cell, positions

from asyncmsn.config.models import ScenarioConfig
from asyncmsn.simulation import Simulation


def path_loss(cell: Cell) -> dict:
    """The ``path_loss`` section of ``cell``'s scenario."""
    rss = cell.scenario.fixed_rss_dbm
    return {"kind": "fixed_rss", "rss_dbm": rss} if rss is not None else {"kind": "log_distance"}


def config(cell: Cell, duration: float, replication: int, reception: str = "sinr"):
    """The asyncmsn scenario of ``cell``: static nodes, every copy on the air (range 1 km)."""
    s = cell.scenario
    mac = {
        "kind": cell.mac,
        "packet_bytes": FRAME_BYTES,
        "reception": reception,
        "propagation": True,
    }
    if reception == "sinr":
        mac["path_loss"] = path_loss(cell)
    if cell.mac == "csma":
        mac.update(min_exponent=3, max_exponent=5, max_backoffs=4)
    return ScenarioConfig.model_validate(
        dict(
            seed=1000 + replication,
            duration=duration,
            robots=dict(
                count=s.n,
                placement=dict(kind="explicit", positions=positions(s, replication).tolist()),
            ),
            controller=dict(enabled=False),
            radio=dict(range=1000.0, rate=cell.rate, jitter=JITTER, latency=0.0, mac=mac),
            coverage=dict(enabled=False),
        )
    )


def backend_config(cell: Cell, duration: float, replication: int):
    """``config`` with the frames through ns-3 (``radio.backend: ns3``, same payload)."""
    radio = config(cell, duration, replication).radio.model_dump(exclude={"mac"})
    radio.update(backend="ns3", ns3=dict(mac=cell.mac, path_loss=path_loss(cell)))
    cfg = config(cell, duration, replication).model_dump()
    cfg["radio"] = radio
    return ScenarioConfig.model_validate(cfg)


def run(cell: Cell, duration: float, replication: int, reception: str = "sinr") -> dict:
    """Counts of one replication, as ``ns3_side.run``'s (``reception: backend``: through ns-3)."""
    if reception == "backend":
        cfg = backend_config(cell, duration, replication)
    else:
        cfg = config(cell, duration, replication, reception)
    summary = Simulation(cfg).run().summary
    mac = summary["mac"]
    return dict(
        offered=mac["beacons"],
        transmitted=mac["transmitted"],
        delivered=summary["packets"]["delivered"],
        busy=mac["busy"],
        failures=mac["dropped"],
    )
