"""asyncmsn's SINR reception against ns-3.44 LR-WPAN, side by side, cell by cell.

Each cell (scenario × MAC × beacon rate, ``scenarios.py``) is run ``--replications`` times in
both simulators from the same description: the same node positions per replication, the same
beacon law, independent draws. A replication's figures are ratios of its own counts:

* delivered fraction: copies delivered / (beacons transmitted × (n − 1));
* busy per beacon: busy channel assessments / beacons offered (CSMA);
* failures per beacon: beacons dropped for channel access failure / beacons offered (CSMA).

Intervals are 95 % Student-t intervals over the replications (the copies of one frame are
not independent, so per-copy binomial intervals would be far too narrow). A cell passes when
asyncmsn's delivered fraction is within 10 % (relative) of ns-3's or inside ns-3's interval,
and its busy and failure rates within 5 % or inside ns-3's interval; for either, a
difference inside its own 95 % interval (the two half-widths in quadrature) also passes,
which matters only for rare events (access failures at low rates).

    python validation/ns3/validate.py                      # all cells, 6 × 10 s (~10 min)
    python validation/ns3/validate.py --replications 3 --duration 2 --only clique
    python validation/ns3/validate.py --quick              # 2 cells, 3 × 2 s (the ns3 test)
    python validation/ns3/validate.py --from-csv published/replications.csv  # tables only
    python validation/ns3/validate.py --backend ...        # and asyncmsn on ns-3 beside them

Writes ``OUT/replications.csv``, ``OUT/table.md`` and the brief ``OUT/summary.md`` (delivered
fractions only; default OUT: validation/ns3/results) and prints the table; exit status 1 if
a cell fails.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import asyncmsn_side  # noqa: E402
import ns3_side  # noqa: E402
from scenarios import SCENARIOS, Cell, beacon_times, cells, positions  # noqa: E402

METRICS = ("delivered_fraction", "busy_per_beacon", "failures_per_beacon")
BACKEND = "asyncmsn on ns-3"
"""The ``simulator`` of the ns-3 backend's rows (``radio.backend: ns3``, ``--backend``)."""
TOLERANCE = {"delivered_fraction": 0.10, "busy_per_beacon": 0.05, "failures_per_beacon": 0.05}


def figures(counts: dict, n: int) -> dict:
    """The per-replication ratios of ``counts``."""
    offered = max(counts["offered"], 1)
    return dict(
        delivered_fraction=counts["delivered"] / max(counts["transmitted"] * (n - 1), 1),
        busy_per_beacon=counts["busy"] / offered,
        failures_per_beacon=counts["failures"] / offered,
    )


def replicate(cell: Cell, replications: int, duration: float, backend: bool = False) -> list[dict]:
    """Rows of both simulators' replications of ``cell`` (and the ns-3 backend's)."""
    rows = []
    n = cell.scenario.n
    for rep in range(replications):
        times, senders = beacon_times(n, cell.rate, duration, rep)
        ours = asyncmsn_side.run(cell, duration, rep)
        if backend:
            counts = asyncmsn_side.run(cell, duration, rep, reception="backend")
            rows.append(
                dict(scenario=cell.scenario.name, mac=cell.mac, rate=cell.rate, replication=rep,
                     simulator=BACKEND, **counts, **figures(counts, n))
            )  # fmt: skip
        # ns-3 runs on past the last beacon so that its frames finish, as asyncmsn's do.
        theirs = ns3_side.run(
            positions(cell.scenario, rep), times, senders, cell.mac == "aloha",
            cell.scenario.fixed_rss_dbm, duration + 0.2, rep,
        )  # fmt: skip
        for simulator, counts in (("asyncmsn", ours), ("ns-3", theirs)):
            rows.append(
                dict(scenario=cell.scenario.name, mac=cell.mac, rate=cell.rate, replication=rep,
                     simulator=simulator, **counts, **figures(counts, n))
            )  # fmt: skip
    return rows


def interval(values: pd.Series) -> tuple[float, float]:
    """Mean and 95 % Student-t half-width over replications."""
    k = len(values)
    mean = float(values.mean())
    if k < 2:
        return mean, float("nan")
    return mean, float(stats.t.ppf(0.975, k - 1) * values.std(ddof=1) / np.sqrt(k))


def agrees(ours: tuple, theirs: tuple, tolerance: float) -> str:
    """How asyncmsn's (mean, half-width) agrees with ns-3's: the first criterion met.

    ``"tolerance"``: within ``tolerance`` relative of ns-3's mean; ``"interval"``: inside
    ns-3's interval (the issue's targets); ``"difference"``: the difference inside its own 95 %
    interval, the half-widths in quadrature (rare events, such as access failures); ``""``:
    none.
    """
    gap = abs(ours[0] - theirs[0])
    if gap <= tolerance * abs(theirs[0]):
        return "tolerance"
    if gap <= theirs[1]:
        return "interval"
    if gap <= float(np.hypot(ours[1], theirs[1])):
        return "difference"
    return ""


def judge(group: pd.DataFrame, mac: str) -> tuple[list, str]:
    """One cell's figures and its verdict, as :func:`table` and :func:`summary` show them.

    Returns ``(metric, ours, theirs)`` per figure, each side a (mean, half-width) pair, and
    ``pass``, ``pass*`` (some figure only inside the interval of the difference) or ``FAIL``.
    ALOHA has no busy assessments or access failures: its delivered fraction only.
    """
    figures, how = [], []
    for metric in METRICS if mac != "aloha" else METRICS[:1]:
        ours = interval(group[group.simulator == "asyncmsn"][metric])
        theirs = interval(group[group.simulator == "ns-3"][metric])
        figures.append((metric, ours, theirs))
        how.append(agrees(ours, theirs, TOLERANCE[metric]))
    verdict = "FAIL" if not all(how) else ("pass*" if "difference" in how else "pass")
    return figures, verdict


def table(rows: pd.DataFrame) -> tuple[str, bool]:
    """The Markdown side-by-side table and whether every cell passes."""
    lines = [
        "| scenario | MAC | rate (Hz) | delivered: asyncmsn | delivered: ns-3 | busy/beacon: "
        "asyncmsn | busy/beacon: ns-3 | failures/beacon: asyncmsn | failures/beacon: ns-3 | "
        "verdict |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    ok_all = True
    for (scenario, mac, rate), group in rows.groupby(["scenario", "mac", "rate"], sort=False):
        figures, verdict = judge(group, mac)
        cells_text = [f"{m:.4f} ± {h:.4f}" for _, *pair in figures for m, h in pair]
        cells_text += ["–", "–"] * (len(METRICS) - len(figures))
        ok_all &= verdict != "FAIL"
        lines.append(
            f"| {scenario} | {mac} | {rate:g} | " + " | ".join(cells_text) + f" | {verdict} |"
        )
    lines.append(
        "\npass: every figure within its tolerance (10 % delivered, 5 % busy and failures) or "
        "inside ns-3's interval; pass*: some figure only inside the 95 % interval of the "
        "difference."
    )
    return "\n".join(lines), ok_all


def backend_table(rows: pd.DataFrame) -> tuple[str, bool]:
    """The ns-3 backend against the standalone ns-3 script, the native model beside them.

    A cell agrees when each figure of the backend is inside the standalone script's interval
    or their difference inside its own 95 % interval (the half-widths in quadrature).
    """
    lines = [
        "| scenario | MAC | rate (Hz) | delivered: native | delivered: ns-3 script | delivered: "
        "ns-3 backend | busy/beacon: ns-3 script | busy/beacon: ns-3 backend | verdict |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    ok_all = True
    for (scenario, mac, rate), group in rows.groupby(["scenario", "mac", "rate"], sort=False):
        text, ok = [], True
        for metric in METRICS[:2]:
            if mac == "aloha" and metric != "delivered_fraction":
                text += ["–", "–"]
                continue
            native = interval(group[group.simulator == "asyncmsn"][metric])
            script = interval(group[group.simulator == "ns-3"][metric])
            ours = interval(group[group.simulator == BACKEND][metric])
            ok &= agrees(ours, script, 0.0) in ("interval", "difference", "tolerance")
            shown = (native, script, ours) if metric == "delivered_fraction" else (script, ours)
            text += [f"{m:.4f} ± {h:.4f}" for m, h in shown]
        ok_all &= ok
        lines.append(
            f"| {scenario} | {mac} | {rate:g} | "
            + " | ".join(text)
            + f" | {'pass' if ok else 'FAIL'} |"
        )
    lines.append(
        "\npass: the backend's figures inside the ns-3 script's interval or their difference "
        "inside its own 95 % interval."
    )
    return "\n".join(lines), ok_all


def summary(rows: pd.DataFrame) -> str:
    """The delivered fractions in brief: one row per scenario and MAC, one column per rate.

    Each cell reads ``asyncmsn / ns-3`` (replication means) and the cell's verdict from
    :func:`judge`'s criteria over all three figures: ``✓`` pass, ``✓*`` pass only inside the
    interval of the difference, ``✗`` fail. README carries this one.
    """
    rates = sorted(rows["rate"].unique())
    lines = [
        "| scenario | MAC | " + " | ".join(f"{rate:g} Hz" for rate in rates) + " |",
        "|---|---|" + "---:|" * len(rates),
    ]
    for (scenario, mac), group in rows.groupby(["scenario", "mac"], sort=False):
        cells_text = []
        for rate in rates:
            here = group[group["rate"] == rate]
            if here.empty:
                cells_text.append("–")
                continue
            figures, verdict = judge(here, mac)
            _, (ours, _), (theirs, _) = figures[0]  # the delivered fraction's means
            mark = {"pass": "✓", "pass*": "✓*", "FAIL": "✗"}[verdict]
            cells_text.append(f"{ours:.3f} / {theirs:.3f} {mark}")
        lines.append(f"| {scenario} | {mac} | " + " | ".join(cells_text) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the cells, write and print the table; 0 if every cell passes."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--replications", type=int, default=6)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    parser.add_argument("--only", default="", help="run the scenarios whose name contains this")
    parser.add_argument("--quick", action="store_true", help="2 cells, 3 × 2 s")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--from-csv", type=Path, help="tabulate a replications.csv, run nothing")
    parser.add_argument(
        "--backend", action="store_true", help="also run asyncmsn on ns-3 (radio.backend: ns3)"
    )
    args = parser.parse_args(argv)
    if args.from_csv:
        frame = pd.read_csv(args.from_csv)
        text, ok = table(frame[frame.simulator != BACKEND])
        print(text + "\n\n" + summary(frame[frame.simulator != BACKEND]))
        if (frame.simulator == BACKEND).any():
            text, backend_ok = backend_table(frame)
            print(text)
            ok &= backend_ok
        return 0 if ok else 1
    if args.quick:
        todo = cells(SCENARIOS[:1], rates=(20.0,))
        args.replications, args.duration = 3, 2.0
    else:
        todo = [c for c in cells() if args.only in c.scenario.name]
    rows = []
    for cell in todo:
        rows += replicate(cell, args.replications, args.duration, args.backend)
        print(f"done: {cell.scenario.name}, {cell.mac}, {cell.rate:g} Hz", flush=True)
    frame = pd.DataFrame(rows)
    text, ok = table(frame[frame.simulator != BACKEND])
    if args.backend:
        backend_text, backend_ok = backend_table(frame)
        text += "\n\nThe ns-3 backend (`radio.backend: ns3`):\n\n" + backend_text
        ok &= backend_ok
    args.out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(args.out / "replications.csv", index=False)
    command = " ".join(["python validation/ns3/validate.py", *(argv or sys.argv[1:])])
    header = (
        f"{args.replications} replications of {args.duration:g} s per cell; mean ± 95 % "
        f"interval over replications. Command: `{command}`\n\n"
    )
    (args.out / "table.md").write_text(header + text + "\n")
    (args.out / "summary.md").write_text(header + summary(frame) + "\n")
    print(header + text)
    print("every cell passes" if ok else "some cells FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
