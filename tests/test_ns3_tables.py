"""validation/ns3's tables from replication rows (no ns-3 needed: nothing is simulated)."""

import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation" / "ns3"))

import validate

PUBLISHED = Path(__file__).resolve().parents[1] / "validation" / "ns3" / "published"


def replications(scenario, mac, rate, ours, theirs):
    """Rows of two replications per simulator with the given delivered fractions."""
    rows = []
    for simulator, values in (("asyncmsn", ours), ("ns-3", theirs)):
        for k, value in enumerate(values):
            rows.append(
                dict(scenario=scenario, mac=mac, rate=rate, replication=k, simulator=simulator,
                     delivered_fraction=value, busy_per_beacon=1.0, failures_per_beacon=0.1)
            )  # fmt: skip
    return rows


def test_summary_marks_a_cell_outside_tolerance_and_interval_as_failed():
    rows = pd.DataFrame(
        replications("clique", "aloha", 2.0, [0.90, 0.90], [0.90, 0.90])
        + replications("clique", "aloha", 8.0, [0.60, 0.62], [0.80, 0.81])
    )
    text = validate.summary(rows)
    line = next(row for row in text.splitlines() if row.startswith("| clique"))
    assert line == "| clique | aloha | 0.900 / 0.900 ✓ | 0.610 / 0.805 ✗ |"
    _, ok = validate.table(rows)
    assert not ok


def test_summary_agrees_with_the_full_table_on_the_published_replications():
    rows = pd.read_csv(PUBLISHED / "replications.csv")
    full, ok = validate.table(rows)
    verdicts = [row.rsplit("|", 2)[1].strip() for row in full.splitlines()[2:] if "|" in row]
    brief = validate.summary(rows)
    marks = [cell.split()[-1] for row in brief.splitlines()[2:] for cell in row.split("|")[3:-1]]
    assert ok
    assert len(marks) == len(verdicts) == 24
    assert sorted(marks) == sorted({"pass": "✓", "pass*": "✓*"}[v] for v in verdicts)


def test_readme_shows_the_brief_table_of_the_published_replications():
    readme = (PUBLISHED.parents[2] / "README.md").read_text()
    assert validate.summary(pd.read_csv(PUBLISHED / "replications.csv")) in readme
