"""One replication of a validation cell in asyncmsn (SINR reception)."""

from __future__ import annotations

from scenarios import FRAME_BYTES, JITTER, Cell, positions

from asyncmsn.config.models import ScenarioConfig
from asyncmsn.simulation import Simulation


def config(cell: Cell, duration: float, replication: int, reception: str = "sinr"):
    """The asyncmsn scenario of ``cell``: static nodes, every copy on the air (range 1 km)."""
    s = cell.scenario
    path_loss = (
        {"kind": "fixed_rss", "rss_dbm": s.fixed_rss_dbm}
        if s.fixed_rss_dbm is not None
        else {"kind": "log_distance"}
    )
    mac = {
        "kind": cell.mac,
        "packet_bytes": FRAME_BYTES,
        "reception": reception,
        "propagation": True,
    }
    if reception == "sinr":
        mac["path_loss"] = path_loss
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


def run(cell: Cell, duration: float, replication: int, reception: str = "sinr") -> dict:
    """Counts of one replication, as ``ns3_side.run``'s."""
    summary = Simulation(config(cell, duration, replication, reception)).run().summary
    mac = summary["mac"]
    return dict(
        offered=mac["beacons"],
        transmitted=mac["transmitted"],
        delivered=summary["packets"]["delivered"],
        busy=mac["busy"],
        failures=mac["dropped"],
    )
