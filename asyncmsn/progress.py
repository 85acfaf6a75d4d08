"""Progress of one long run: a tqdm bar on a terminal, else a plain line now and then.

``Simulation`` calls a ``RunProgress`` with the simulated time at every state sample. Short
runs show nothing: the bar appears after ``DELAY`` seconds of wall time and vanishes when the
run ends, and plain lines come every ``LOG_INTERVAL`` seconds.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["DELAY", "LOG_INTERVAL", "RunProgress"]

DELAY = 2.0
"""Seconds of wall time before a bar appears on a terminal."""
LOG_INTERVAL = 10.0
"""Seconds between plain progress lines when the stream is not a terminal."""


class RunProgress:
    """Report the simulated time of a run against its duration, with an ETA.

    Args:
        duration: Simulated seconds the run lasts.
        label: What the lines name (e.g. the config file).
        stream: Where progress goes. Default stderr.
        bar: A tqdm bar (``True``), plain lines (``False``), or a bar iff ``stream`` is a
            terminal (``None``, the default).
    """

    def __init__(
        self,
        duration: float,
        label: str = "run",
        stream: TextIO | None = None,
        bar: bool | None = None,
    ):
        self.duration, self.label = duration, label
        self.stream = stream or sys.stderr
        self.start = self.last = time.monotonic()
        self.previous: tuple[float, float] | None = None
        """``(t, wall)`` at the last plain line: the ETA's rate is measured from there."""
        if bar is None:
            bar = bool(getattr(self.stream, "isatty", lambda: False)())
        self.bar = None
        if bar:
            from tqdm import tqdm

            self.bar = tqdm(
                total=duration,
                file=self.stream,
                unit="sim s",
                delay=DELAY,
                leave=False,
                dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} s "
                "[{elapsed}<{remaining}]",
                desc=label,
            )

    def __call__(self, t: float) -> None:
        """Record that the run has reached simulated time ``t`` (seconds)."""
        if self.bar is not None:
            self.bar.update(min(t, self.duration) - self.bar.n)
            return
        now = time.monotonic()
        if now - self.last >= LOG_INTERVAL:
            self.last = now
            print(self.line(t, now), file=self.stream, flush=True)
            self.previous = (t, now)

    def line(self, t: float, now: float | None = None) -> str:
        """The plain progress line at simulated time ``t``.

        The ETA extrapolates the rate since the previous line. The first line has none
        ("?"): the time since the start includes one-off work (on a fresh install, minutes
        of compiling kernels) that a rate from it would project over the whole run.
        """
        now = now or time.monotonic()
        elapsed = now - self.start
        eta = "?"
        if self.previous is not None and t > self.previous[0]:
            rate = (t - self.previous[0]) / (now - self.previous[1])
            eta = f"{(self.duration - t) / rate:.0f} s"
        return (
            f"{self.label}: t = {t:.6g} of {self.duration:.6g} s simulated; "
            f"{elapsed:.0f} s elapsed, ETA {eta}"
        )

    def close(self) -> None:
        """Remove the bar (the summary follows on stdout)."""
        if self.bar is not None:
            self.bar.close()
