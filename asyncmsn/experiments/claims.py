"""What the paper claims for each of its experiments, and whether a reproduction shows it.

Each claim is the paper's sentence (Section IV) reduced to measured quantities of
``asyncmsn reproduce``'s outcomes (one row per experiment, see
:mod:`asyncmsn.experiments.reproduce`). A check returns whether the claim holds and the
numbers it was judged on; ``outcomes.md`` prints them. The thresholds are stated in each
check: they say what "greatly enlarged" or "similar" is taken to mean, not tuned to pass.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

__all__ = ["CLAIMS", "Claim", "judge"]

ZERO_ENERGY = 1e-3
"""Potential energy (m²/s²) below which a seven-robot run counts as reaching V ≈ 0."""


@dataclass(frozen=True)
class Claim:
    """A claim of the paper and its check.

    Attributes:
        figure: The paper's figure, e.g. ``Fig. 11 (b)``.
        text: The claim, in the paper's words where it has them.
        check: ``(row, outcomes) -> (holds, numbers)``: ``row`` is the experiment's outcomes
            row, ``outcomes`` every row indexed by experiment (for claims comparing two);
            ``holds`` is true, false or ``"partly"`` (part of the claim holds, the numbers
            say which).
    """

    figure: str
    text: str
    check: Callable[[pd.Series, pd.DataFrame], tuple[bool | str, str]]


def _c(row: pd.Series) -> float:
    return float(row.get("c", 40.0))


def _at_rest(row: pd.Series) -> str:
    """``at rest from T s`` or ``still moving``: the start of the final rest (time_to_converge)."""
    t = row.get("time_to_converge")
    return "still moving at the end" if t is None or pd.isna(t) else f"at rest from {t:g} s"


def _rests(row: pd.Series) -> bool:
    t = row.get("time_to_converge")
    return t is not None and not pd.isna(t)


def _disperses(row: pd.Series, outcomes: pd.DataFrame) -> tuple[bool, str]:
    # "greatly enlarged": at least 3 times the area; "centroidal": robots within 10 % of c
    # of their cells' centroids; Fig. 11 shows final deployments, so the network must rest.
    ratio = row["final_coverage"] / row["initial_coverage"]
    c = _c(row)
    holds = ratio > 3 and row["final_centroid_distance"] < 0.1 * c and _rests(row)
    return bool(holds), (
        f"covered area x{ratio:.2f}; centroid distance {row['final_centroid_distance']:.2f} m; "
        f"mean edge {row['final_mean_edge']:.1f} m; {_at_rest(row)}"
    )


def _congregates(row: pd.Series, outcomes: pd.DataFrame) -> tuple[bool, str]:
    # "congregate ... to form a pattern similar to 11(b)": the covered area shrinks and the
    # springs end within 10 % of c (the pattern of Fig. 11 b).
    ratio = row["final_coverage"] / row["initial_coverage"]
    c = _c(row)
    similar = abs(row["final_mean_edge"] - c) < 0.1 * c
    return bool(ratio < 1 and similar), (
        f"covered area x{ratio:.2f}; mean edge {row['final_mean_edge']:.1f} m (c = {c:g}); "
        f"centroid distance {row['final_centroid_distance']:.2f} m; {_at_rest(row)}"
    )


def _like(reference: str) -> Callable[[pd.Series, pd.DataFrame], tuple[bool, str]]:
    def check(row: pd.Series, outcomes: pd.DataFrame) -> tuple[bool, str]:
        # "very similar to Fig. 10": mean edge and covered area within 10 % of the continuous
        # run's, and not unstable.
        if reference not in outcomes.index:
            return False, f"{reference} not run"
        other = outcomes.loc[reference]
        edge = row["final_mean_edge"] / other["final_mean_edge"]
        area = row["final_coverage"] / other["final_coverage"]
        holds = abs(edge - 1) < 0.1 and abs(area - 1) < 0.1 and row["verdict"] != "unstable"
        return bool(holds), (
            f"mean edge {row['final_mean_edge']:.1f} m against {other['final_mean_edge']:.1f} m, "
            f"covered area x{area:.3f} of {reference}; verdict {row['verdict']}"
        )

    return check


def _seven_robots(row: pd.Series, outcomes: pd.DataFrame) -> tuple[bool, str]:
    # The brief's reading of Fig. 9: dt often stuck, pdt about 18 of 20 at V = 0. "Often":
    # at least a quarter of the dt starts stuck; pdt: at least 15 of 20 and more than dt.
    dt, pdt = row.get("zero_dt"), row.get("zero_pdt")
    runs = row.get("seeds")
    if dt is None or pdt is None or pd.isna(dt) or pd.isna(pdt):
        return False, "the study did not run"
    dt, pdt, runs = int(dt), int(pdt), int(runs)
    holds = pdt >= 0.75 * runs and pdt > dt and dt <= 0.75 * runs
    return bool(holds), (
        f"V ≈ 0 in {dt}/{runs} dt starts and {pdt}/{runs} pdt starts; "
        f"stuck dt energies {row.get('stuck_dt', '')}"
    )


def _corridor(row: pd.Series, outcomes: pd.DataFrame) -> tuple[bool, str]:
    # "deploy in a corridor": every robot inside (the walls are physical, so a robot never
    # leaves; counted as contacts), spread along it (at least 2.5 times the start's length)
    # and at rest.
    spread = row["final_extent"] / row["initial_extent"]
    holds = spread > 2.5 and _rests(row)
    return bool(holds), (
        f"spread from {row['initial_extent']:.0f} m to {row['final_extent']:.0f} m "
        f"(x{spread:.2f}); {int(row['wall_contacts'])} wall contacts; {_at_rest(row)}"
    )


def _failures(row: pd.Series, outcomes: pd.DataFrame) -> tuple[bool | str, str]:
    # "the system can reorganize itself if some nodes fail": after every loss the survivors
    # are connected again and the energy settles. "Redeploy ... according to the requirement
    # of the task": coverage; it holds in full if at least half the coverage each loss took
    # comes back, partly if the network reorganises but does not regain it.
    reorganised = bool(row.get("all_reconnected")) and bool(row.get("all_settled"))
    lost = row.get("coverage_lost_each") or []
    regained = row.get("coverage_regained_each") or []
    back = all(r >= 0.5 * loss for r, loss in zip(regained, lost, strict=True) if loss > 0)
    holds = (True if back else "partly") if reorganised else False
    return holds, f"{row.get('recovery', '')}; {_at_rest(row)}"


CLAIMS: dict[str, Claim] = {
    "fig09_seven_robots": Claim(
        "Fig. 9",
        "Seven random robots deploy themselves, every edge relaxing to c; with DT long hull "
        "edges often leave them in a frustrated minimum (12.9 or 86.6), with PDT about 18 of "
        "20 random starts reach energy 0",
        _seven_robots,
    ),
    "fig10_congregate_dt": Claim(
        "Fig. 10 (a, b)",
        "Sparse robots congregate with DT into a pattern similar to Fig. 11 (b)",
        _congregates,
    ),
    "fig10_congregate_pdt": Claim(
        "Fig. 10 (c, d)",
        "Sparse robots congregate with PDT into a similar pattern, more dependent on the "
        "initial deployment",
        _congregates,
    ),
    "fig11_disperse_dt": Claim(
        "Fig. 11 (b)",
        "Dense robots disperse with DT: coverage greatly enlarged, Voronoi diagram centroidal",
        _disperses,
    ),
    "fig11_disperse_pdt": Claim(
        "Fig. 11 (c)",
        "The same with PDT at a fixed communication range",
        _disperses,
    ),
    "fig11_disperse_pdt_knn": Claim(
        "Fig. 11 (d)",
        "The same with PDT over a small number of closest neighbours",
        _disperses,
    ),
    "fig12_discrete_dt": Claim(
        "Fig. 12 (a)",
        "With discrete, asynchronous communication the final DT pattern is very similar to "
        "Fig. 10 (b)",
        _like("fig10_congregate_dt"),
    ),
    "fig12_discrete_pdt": Claim(
        "Fig. 12 (b)",
        "... and the PDT pattern very similar to Fig. 10 (d)",
        _like("fig10_congregate_pdt"),
    ),
    "fig13_corridor": Claim(
        "Fig. 13",
        "Twenty robots deploy themselves in a corridor, sensing its walls as obstacles",
        _corridor,
    ),
    "fig14_failures": Claim(
        "Fig. 14",
        "After 1, 2 and 4 robots fail the others redeploy: the system reorganises itself",
        _failures,
    ),
}
"""The claim of each experiment of ``configs/paper``, by file name."""


def judge(outcomes: pd.DataFrame) -> pd.DataFrame:
    """The claims table: one row per experiment of ``outcomes`` (indexed by ``experiment``).

    Returns:
        Columns ``experiment, figure, claim, holds`` (``yes``, ``partly``, ``no`` or
        ``no claim``) and ``numbers`` (what it was judged on).
    """
    indexed = outcomes.set_index("experiment", drop=False)
    rows = []
    for name, row in indexed.iterrows():
        claim = CLAIMS.get(name)
        if claim is None:
            rows.append(dict(experiment=name, figure="", claim="", holds="no claim", numbers=""))
            continue
        try:
            holds, numbers = claim.check(row, indexed)
        except (KeyError, TypeError, ZeroDivisionError) as exc:
            holds, numbers = False, f"cannot judge ({type(exc).__name__}: {exc})"
        if isinstance(numbers, float) and math.isnan(numbers):
            numbers = ""
        rows.append(
            dict(
                experiment=name,
                figure=claim.figure,
                claim=claim.text,
                holds=holds if isinstance(holds, str) else ("yes" if holds else "no"),
                numbers=numbers,
            )
        )
    return pd.DataFrame(rows)
