"""How much work a scenario asks for, estimated from its settings before anything runs.

``rate: 1e12`` or ``duration: 1e308`` validate, then run with no output until killed. The
command line refuses a scenario whose estimate is above ``MAX_EVENTS`` engine events or
``MAX_STATE_ROWS`` rows of the states table, with the estimate and how to allow it
(``--allow-long``). The estimate counts the events that scale with the settings: beacons
(robots × rate × duration), the inner loop of the ``neighbours``/``predict`` holds and
``periodic`` updates (robots × control_rate × duration), obstacle sensing (robots ×
sensing_rate × duration), the unicycles' heading substeps (robots × duration /
heading_step); and the state samples (robots × duration / logging.interval). Packet copies are
left out: how many robots are in range is not known before the run.
"""

from __future__ import annotations

from dataclasses import dataclass

from asyncmsn.config.models import ScenarioConfig

__all__ = ["MAX_EVENTS", "MAX_STATE_ROWS", "Work", "estimate", "refusal"]

MAX_EVENTS = 2e7
"""Most estimated engine events a run may take without ``--allow-long``. The default scenario
takes 3e4 (30 000 beacons, 19 s); at that rate 2e7 is hours."""
MAX_STATE_ROWS = 2e7
"""Most estimated rows of ``states.parquet`` (about 100 bytes each in memory: 2 GB)."""


@dataclass(frozen=True)
class Work:
    """The estimate; every count is a float, as the inputs may be astronomically large.

    Attributes:
        beacons: Beacon instants, robots × rate × duration.
        control_ticks: Own-state control updates, robots × control_rate × duration (only
            with the ``neighbours`` or ``predict`` hold, or ``periodic`` updates).
        sensing: Obstacle readings, robots × sensing_rate × duration (only in a world).
        heading_steps: Unicycle heading substeps, robots × duration / heading_step.
        state_rows: Rows of the states table, robots × (duration / logging.interval + 1).
        robots: Robots in the fleet.
    """

    beacons: float
    control_ticks: float
    sensing: float
    heading_steps: float
    state_rows: float
    robots: float = 0.0

    @property
    def copies_bound(self) -> float:
        """Packet copies if every robot heard every other: beacons × (robots − 1)."""
        return self.beacons * max(self.robots - 1.0, 0.0)

    @property
    def events(self) -> float:
        """The engine events of the estimate, summed."""
        return self.beacons + self.control_ticks + self.sensing + self.heading_steps


def estimate(cfg: ScenarioConfig) -> Work:
    """Estimate the work of ``cfg`` from its settings alone (microseconds, no simulation).

    Args:
        cfg: A validated scenario.

    Returns:
        The estimate.
    """
    n, duration, ctl = float(cfg.robots.count), cfg.duration, cfg.controller
    looped = ctl.enabled and (ctl.hold != "zoh" or ctl.update == "periodic")
    unicycle = cfg.robots.dynamics == "unicycle"
    return Work(
        beacons=n * cfg.radio.rate * duration,
        control_ticks=n * ctl.control_rate * duration if looped else 0.0,
        sensing=n * cfg.world.sensing_rate * duration if cfg.world is not None else 0.0,
        heading_steps=n * duration / cfg.robots.unicycle.heading_step if unicycle else 0.0,
        state_rows=n * (duration / cfg.logging.interval + 1.0),
        robots=n,
    )


def refusal(cfg: ScenarioConfig) -> str | None:
    """Why ``cfg`` is too much work to run without ``--allow-long``, or ``None``.

    Args:
        cfg: A validated scenario.

    Returns:
        One line with the estimate, the bound and how to allow it; ``None`` within bounds.
    """
    work = estimate(cfg)
    n, duration = cfg.robots.count, cfg.duration
    if work.events > MAX_EVENTS:
        rate = cfg.radio.rate
        parts = [f"{work.beacons:.3g} beacons ({n} robots × {rate:g} Hz × {duration:g} s)"]
        for name, value in (
            ("control ticks", work.control_ticks),
            ("obstacle readings", work.sensing),
            ("heading steps", work.heading_steps),
        ):
            if value:
                parts.append(f"{value:.3g} {name}")
        what = f"about {work.events:.3g} events: " + " + ".join(parts)
        bound = f"{MAX_EVENTS:.3g} events"
    elif work.state_rows > MAX_STATE_ROWS:
        what = (
            f"about {work.state_rows:.3g} state rows ({n} robots × {duration:g} s / "
            f"logging.interval {cfg.logging.interval:g} s)"
        )
        bound = f"{MAX_STATE_ROWS:.3g} rows"
    else:
        return None
    return (
        f"too much work for one run: {what}, above the {bound} allowed; "
        "pass --allow-long to run it anyway"
    )
