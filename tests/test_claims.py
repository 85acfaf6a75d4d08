"""The paper's claims judged on outcomes, and the Fig. 9 study's table, on hand-made rows."""

import math

import pandas as pd

from asyncmsn.experiments.claims import judge
from asyncmsn.experiments.reproduce import study_table


def _row(name, **values):
    base = dict(
        experiment=name,
        verdict="converged",
        c=40.0,
        initial_coverage=10_000.0,
        final_coverage=60_000.0,
        final_mean_edge=40.0,
        final_centroid_distance=1.0,
        time_to_converge=80.0,
    )
    return base | values


def _holds(rows):
    claims = judge(pd.DataFrame(rows)).set_index("experiment")
    return claims["holds"].to_dict(), claims


def test_a_dispersal_holds_only_if_it_spreads_relaxes_and_comes_to_rest():
    holds, claims = _holds(
        [
            _row("fig11_disperse_dt"),
            _row("fig11_disperse_pdt", final_coverage=25_000.0),  # x2.5: not "greatly"
            _row("fig11_disperse_pdt_knn", time_to_converge=math.nan),  # still drifting
        ]
    )
    assert holds == {
        "fig11_disperse_dt": "yes",
        "fig11_disperse_pdt": "no",
        "fig11_disperse_pdt_knn": "no",
    }
    assert "x6.00" in claims.loc["fig11_disperse_dt", "numbers"]
    assert "still moving" in claims.loc["fig11_disperse_pdt_knn", "numbers"]


def test_discrete_communication_is_compared_with_its_continuous_run():
    holds, claims = _holds(
        [
            _row("fig10_congregate_dt", initial_coverage=100_000.0, final_coverage=70_000.0),
            _row("fig12_discrete_dt", final_coverage=71_000.0, final_mean_edge=41.0),
            _row("fig12_discrete_pdt", final_coverage=71_000.0),  # its reference did not run
        ]
    )
    assert holds["fig10_congregate_dt"] == "yes"
    assert holds["fig12_discrete_dt"] == "yes"
    assert holds["fig12_discrete_pdt"] == "no"
    assert "not run" in claims.loc["fig12_discrete_pdt", "numbers"]


def test_fig14_holds_partly_when_the_network_reorganises_without_regaining_coverage():
    failures = dict(all_reconnected=True, all_settled=True, recovery="...")
    holds, _ = _holds(
        [
            _row("fig14_failures", coverage_lost_each=[1000.0], coverage_regained_each=[0.0])
            | failures
        ]
    )
    assert holds == {"fig14_failures": "partly"}
    holds, _ = _holds(
        [
            _row("fig14_failures", coverage_lost_each=[1000.0], coverage_regained_each=[600.0])
            | failures
        ]
    )
    assert holds == {"fig14_failures": "yes"}
    holds, _ = _holds([_row("fig14_failures") | failures | dict(all_reconnected=False)])
    assert holds == {"fig14_failures": "no"}


def test_an_experiment_without_a_claim_says_so():
    holds, _ = _holds([_row("my_own_experiment")])
    assert holds == {"my_own_experiment": "no claim"}


def test_study_table_counts_starts_at_zero_and_groups_the_minima():
    runs = pd.DataFrame(
        {
            "neighbourhood.kind": ["dt"] * 4 + ["pdt"] * 4,
            "seed": [0, 1, 2, 3] * 2,
            "verdict": ["converged"] * 7 + ["undecided"],
            "final_potential_energy": [86.581, 12.94, 1e-20, 86.579, 0.0, 1e-9, 12.941, 2e-3],
        }
    )
    table = study_table(runs).set_index("kind")
    assert table.loc["dt", "zero"] == 1 and table.loc["pdt", "zero"] == 2
    assert table.loc["dt", "stuck"] == "12.94 (1), 86.58 (2)"
    assert table.loc["pdt", "stuck"] == "0.002 (1), 12.94 (1)"  # above the threshold
    assert table.loc["pdt", "zero_seeds"] == "0 1"
    assert table.loc["pdt", "verdicts"] == "3 converged, 1 undecided"
    assert (table["starts"] == 4).all()
