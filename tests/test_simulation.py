import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asyncmsn.recording.writer import write_run
from asyncmsn.simulation import Simulation, run
from tests.helpers import explicit, scenario


def two_robots(**radio):
    return explicit(
        [[0.0, 0.0], [60.0, 0.0]],
        controller={"k": 0.25, "c": 40.0, "kv": 1.0},
        radio={"rate": 50.0, "latency": 0.0, "loss": 0.0, **radio},
        duration=40.0,
        logging={"interval": 0.5},
    )


def test_two_robots_converge_to_natural_length():
    result = run(two_robots())
    final = result.final_positions
    assert np.linalg.norm(final[0] - final[1]) == pytest.approx(40.0, abs=0.1)
    # Symmetric pair: the midpoint does not move (forces cancel).
    np.testing.assert_allclose(final.mean(axis=0), [30.0, 0.0], atol=1e-6)
    assert result.summary["verdict"] == "converged"


def test_two_robots_converge_with_periodic_updates_and_jitter():
    cfg = two_robots(jitter=0.3)
    cfg = cfg.model_copy(
        update={"controller": cfg.controller.model_copy(update={"update": "periodic"})}
    )
    result = run(cfg)
    assert np.linalg.norm(result.final_positions[0] - result.final_positions[1]) == pytest.approx(
        40.0, abs=0.1
    )


def test_energy_decays_under_fast_communication():
    cfg = scenario(
        robots={"count": 12, "placement": {"kind": "uniform", "box": [0, 0, 60, 60]}},
        radio={"rate": 40.0, "range": 500.0},
        duration=30.0,
    )
    metrics = run(cfg).tables["metrics"]
    energy = metrics["total_energy"].to_numpy()
    # t = 0 has no edges yet (nobody has heard anyone); compare with the first full graph.
    early = metrics.loc[metrics["t"] == 1.0, "total_energy"].item()
    assert energy[-1] < 0.05 * early


def test_controller_off_keeps_robots_still_but_radio_runs():
    cfg = scenario(
        robots={"count": 10, "placement": {"kind": "uniform", "box": [0, 0, 50, 50]}},
        controller={"enabled": False},
        duration=2.0,
    )
    result = run(cfg)
    np.testing.assert_array_equal(result.final_positions, result.initial_positions)
    assert result.summary["packets"]["delivered"] > 0
    assert result.summary["control_updates"] == 0


def test_synchronous_beacons_fire_at_multiples_of_the_period():
    cfg = scenario(
        robots={"count": 5, "placement": {"kind": "uniform", "box": [0, 0, 50, 50]}},
        radio={"rate": 4.0, "jitter": 0.0},
        logging={"packets": True},
        duration=2.0,
    )
    packets = run(cfg).tables["packets"]
    sends = np.unique(packets["t_send"].to_numpy())
    np.testing.assert_allclose(sends, np.arange(len(sends)) * 0.25)


def test_stale_entries_are_dropped_and_topology_recorded():
    cfg = scenario(
        robots={"count": 8, "placement": {"kind": "uniform", "box": [0, 0, 80, 80]}},
        radio={"rate": 5.0, "neighbour_timeout": 0.5, "jitter": 0.2},
        duration=5.0,
    )
    sim = Simulation(cfg)
    result = sim.run()
    for robot in sim.robots:
        ages = sim.env.now - sim.fleet.tables.data_of(robot.id)[:, 0]
        # Entries are pruned at updates; none can be older than timeout plus one update gap.
        assert (ages < 0.5 + 1.0).all()
    topology = result.tables["topology"]
    assert set(topology["event"].unique()) <= {"gained", "lost"}
    assert (topology["event"] == "gained").sum() >= 8
    assert result.summary["topology_events"] == len(topology)


def test_metrics_table_columns_and_energy_definition():
    result = run(two_robots())
    metrics = result.tables["metrics"]
    for column in [
        "t",
        "potential_energy",
        "kinetic_energy",
        "total_energy",
        "mean_abs_distance_error",
        "n_components",
        "mean_degree",
        "mean_age_of_information",
    ]:
        assert column in metrics
    first = metrics.iloc[0]
    # At t = 0 nobody has heard anyone: no edges, no potential, at rest.
    assert first["potential_energy"] == 0.0 and first["kinetic_energy"] == 0.0
    states = result.tables["states"]
    last_t = states["t"].max()
    last = states[states["t"] == last_t]
    kinetic = 0.5 * float((last["vx"] ** 2 + last["vy"] ** 2).sum())
    assert metrics.iloc[-1]["kinetic_energy"] == pytest.approx(kinetic)
    d = np.hypot(*(last[["x", "y"]].to_numpy()[0] - last[["x", "y"]].to_numpy()[1]))
    assert metrics.iloc[-1]["potential_energy"] == pytest.approx(0.5 * 0.25 * (d - 40) ** 2)


def folder_bytes(folder):
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir())}


def test_same_seed_identical_files_different_seed_different(tmp_path):
    cfg = scenario(
        seed=11,
        robots={"count": 15, "placement": {"kind": "uniform", "box": [0, 0, 70, 70]}},
        radio={
            "rate": 5.0,
            "jitter": 0.3,
            "loss": 0.2,
            "latency": {"kind": "uniform", "high": 0.02},
        },
        logging={"packets": True},
        duration=6.0,
    )
    for name, seed in (("a", 11), ("b", 11), ("c", 12)):
        write_run(run(cfg.model_copy(update={"seed": seed})), tmp_path / name, picture=False)
    a, b, c = (folder_bytes(tmp_path / name) for name in "abc")
    tables = [name for name in a if name.endswith(".parquet")]
    assert {"states.parquet", "metrics.parquet", "topology.parquet", "packets.parquet"} <= set(
        tables
    )
    for name in [*tables, "summary.json"]:
        assert a[name] == b[name], name
    assert a["states.parquet"] != c["states.parquet"]


def test_results_folder_has_no_temporary_files(tmp_path):
    result = run(two_robots())
    write_run(result, tmp_path / "run")
    names = sorted(path.name for path in (tmp_path / "run").iterdir())
    assert names == [
        "faults.parquet",
        "final_deployment.png",
        "manifest.json",
        "metrics.parquet",
        "states.parquet",
        "summary.json",
        "topology.parquet",
    ]


@pytest.mark.parametrize(
    "kind, hold, clock",
    [
        ("pdt", "zoh", {}),
        ("pdt_knn", "zoh", {}),
        ("all_in_range", "zoh", {}),
        ("pdt", "neighbours", {}),
        ("pdt", "predict", {"offset_std": 0.05, "drift_std": 100.0}),
    ],
)
def test_compiled_update_equals_generic_path_bit_for_bit(kind, hold, clock):
    cfg = scenario(
        seed=5,
        robots={
            "count": 20,
            "placement": {"kind": "uniform", "box": [0, 0, 80, 80]},
            "clock": clock,
        },
        controller={"hold": hold, "control_rate": 20.0},
        neighbourhood={"kind": kind, "knn": 5},
        radio={
            "rate": 5.0,
            "jitter": 0.3,
            "loss": 0.1,
            "range": 60.0,
            "latency": {"kind": "uniform", "high": 0.01},
            "neighbour_timeout": 0.6,
        },
        duration=8.0,
    )
    fast = Simulation(cfg).run()
    slow_sim = Simulation(cfg)
    slow_sim.fleet.compiled = False
    slow = slow_sim.run()
    assert fast.summary["control_updates"] > 1000
    for name in ("states", "metrics", "topology"):
        assert fast.tables[name].equals(slow.tables[name]), name


@pytest.mark.parametrize("kind", ["pdt", "local_dt", "dt", "pdt_knn"])
def test_coincident_start_separates_without_nan(kind):
    cfg = explicit(
        [[10.0, 10.0]] * 5 + [[10.0, 10.0 + 1e-13]],
        neighbourhood={"kind": kind, "knn": 3},
        radio={"rate": 10.0},
        duration=20.0,
    )
    result = run(cfg)
    final = result.final_positions
    assert np.isfinite(final).all()
    gaps = np.linalg.norm(final[:, None] - final[None, :], axis=2)[np.triu_indices(6, 1)]
    assert gaps.min() > 5.0
    assert np.isfinite(result.tables["metrics"]["total_energy"]).all()


def test_a_timeout_in_periods_runs_as_the_same_timeout_in_seconds():
    def lossy(timeout):
        return scenario(
            robots={"count": 20, "placement": {"kind": "uniform", "box": [0, 0, 80, 80]}},
            radio={"rate": 4.0, "loss": 0.3, "jitter": 0.2, "neighbour_timeout": timeout},
            duration=8.0,
        )

    in_periods, in_seconds = run(lossy({"periods": 3})), run(lossy(0.75))
    for name, table in in_seconds.tables.items():
        assert in_periods.tables[name].equals(table), name
    assert in_periods.summary == in_seconds.summary
    # The timeout matters here: a longer one forgets neighbours later.
    longer = run(lossy({"periods": 6})).tables["topology"]
    assert not longer.equals(in_seconds.tables["topology"])


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 30).flatmap(
        lambda n: st.tuples(
            st.lists(st.booleans(), min_size=n, max_size=n),
            st.lists(st.tuples(st.integers(0, max(n - 1, 0)), st.integers(0, max(n - 1, 0)))),
        )
    )
)
def test_components_count_as_networkx_does(graph):
    import networkx as nx

    from asyncmsn.metrics import components

    flags, pairs = graph
    alive = np.array(flags, dtype=bool)
    edges = np.array(
        [(a, b) for a, b in pairs if len(alive) and alive[a] and alive[b]], dtype=np.int64
    ).reshape(-1, 2)  # duplicates and self-loops included: they change nothing
    reference = nx.Graph()
    reference.add_nodes_from(np.flatnonzero(alive).tolist())
    reference.add_edges_from(edges.tolist())
    assert components(alive, edges) == nx.number_connected_components(reference)
