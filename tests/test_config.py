"""Scenario loading: defaults, file:line error reporting, overrides."""

import pickle
import textwrap
import types
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from asyncmsn.config import ConfigError, ScenarioConfig, dump_config, load_config, loader
from asyncmsn.config.models import ConstantLatency, ExplicitPlacement, UniformLatency

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def write(tmp_path: Path, text: str, name: str = "scenario.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip("\n"))
    return path


def errors_of(*args, **kwargs) -> list[str]:
    with pytest.raises(ConfigError) as info:
        load_config(*args, **kwargs)
    return info.value.lines


# --- defaults ---------------------------------------------------------------------------


def test_model_defaults_validate():
    cfg = ScenarioConfig()
    assert cfg.robots.count == 50
    assert ScenarioConfig.model_validate(dump_config(cfg)) == cfg


def test_embedded_default_scenario():
    cfg = load_config()
    assert cfg.robots.count == 50
    assert cfg.robots.placement.box == (0, 0, 60, 60)
    assert cfg.duration == 120
    assert cfg.seed == 0
    assert (cfg.controller.k, cfg.controller.c, cfg.controller.kv) == (0.25, 40, 1.0)
    assert cfg.neighbourhood.kind == "pdt"
    assert cfg.radio.loss == 0.1
    assert cfg.radio.jitter == 0.2
    assert cfg.radio.neighbour_timeout == 1.5
    assert cfg.radio.latency == UniformLatency(low=0.001, high=0.02)
    assert cfg.logging.packets is False


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_example_configs_validate(path):
    load_config(path)


@pytest.mark.parametrize("text", ["", "# only a comment\n", "---\n"])
def test_empty_file_is_an_error_pointing_to_the_embedded_default(tmp_path, text):
    # An empty file used to run the models' defaults (an ideal radio), not the default scenario.
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, text))
    (line,) = info.value.lines
    assert line.endswith(
        ":1: <root>: the file is empty (no settings); run without CONFIG "
        "for the embedded default scenario"
    )


def test_an_empty_mapping_still_means_the_models_defaults(tmp_path):
    assert load_config(write(tmp_path, "{}\n")) == ScenarioConfig()


def test_dump_is_json_data():
    dumped = dump_config(load_config())
    assert dumped["robots"]["placement"]["box"] == [0, 0, 60, 60]
    assert dumped["radio"]["latency"] == {"kind": "uniform", "low": 0.001, "high": 0.02}


# --- line numbers and messages ----------------------------------------------------------


def test_nested_misspelt_key_has_its_line(tmp_path):
    path = write(
        tmp_path,
        """
        # a comment
        duration: 10

        radio:
          range: 100
          rat: 2
        """,
    )
    assert errors_of(path) == [f"{path}:6: radio.rat: unknown key 'rat'; did you mean 'rate'?"]


def test_misspelt_section_suggests_the_section(tmp_path):
    path = write(tmp_path, "seed: 1\ncontroler:\n  k: 1\n")
    assert errors_of(path) == [
        f"{path}:2: controler: unknown key 'controler'; did you mean 'controller'?"
    ]


def test_unknown_key_without_a_close_match_has_no_suggestion(tmp_path):
    path = write(tmp_path, "radio:\n  zzzzzz: 1\n")
    assert errors_of(path) == [f"{path}:2: radio.zzzzzz: unknown key 'zzzzzz'"]


def test_negative_rate_names_key_and_line(tmp_path):
    path = write(tmp_path, "duration: 5\nradio:\n  range: 100\n  rate: -1\n")
    [line] = errors_of(path)
    assert line.startswith(f"{path}:4: radio.rate: Input should be greater than 0")


def test_all_errors_of_a_file_are_reported(tmp_path):
    path = write(
        tmp_path,
        """
        duration: -3
        controller:
          k: 0
        radio:
          rat: 2
          loss: 1.5
        logging:
          intervall: 1
        """,
    )
    lines = errors_of(path)
    assert [line.split(": ")[0:2] for line in lines] == [
        [f"{path}:1", "duration"],
        [f"{path}:3", "controller.k"],
        [f"{path}:5", "radio.rat"],
        [f"{path}:6", "radio.loss"],
        [f"{path}:8", "logging.intervall"],
    ]
    assert lines[-1].endswith("did you mean 'interval'?")


def test_config_error_joins_lines_and_pickles():
    err = ConfigError(["a:1: x: one", "a:2: y: two"])
    assert str(err) == "a:1: x: one\na:2: y: two"
    assert pickle.loads(pickle.dumps(err)).lines == err.lines


def test_bad_box_drops_the_discriminator_tag(tmp_path):
    path = write(
        tmp_path,
        """
        robots:
          placement:
            kind: uniform
            box: [0, 0, -1, 5]
        """,
    )
    [line] = errors_of(path)
    assert line.startswith(f"{path}:4: robots.placement.box: box must satisfy xmax > xmin")


def test_unknown_key_inside_a_union_member(tmp_path):
    path = write(tmp_path, "robots:\n  placement:\n    kind: uniform\n    bx: [0, 0, 1, 1]\n")
    assert errors_of(path) == [
        f"{path}:4: robots.placement.bx: unknown key 'bx'; did you mean 'box'?"
    ]


def test_explicit_positions_count_mismatch_names_the_section(tmp_path):
    path = write(
        tmp_path,
        """
        duration: 1
        robots:
          count: 3
          placement:
            kind: explicit
            positions:
              - [0, 0]
              - [1, 1]
        """,
    )
    assert errors_of(path) == [f"{path}:2: robots: count is 3 but placement.positions has 2 rows"]


def test_bad_explicit_position_points_at_its_row(tmp_path):
    path = write(
        tmp_path,
        """
        robots:
          count: 3
          placement:
            kind: explicit
            positions:
              - [0, 0]
              - [1, 1]
              - [2, x]
        """,
    )
    [line] = errors_of(path)
    assert line.startswith(f"{path}:8: robots.placement.positions.2.1: Input should be a valid")


def test_explicit_placement_loads(tmp_path):
    path = write(
        tmp_path,
        "robots:\n  count: 2\n  placement: {kind: explicit, positions: [[0, 0], [3, 4]]}\n",
    )
    placement = load_config(path).robots.placement
    assert isinstance(placement, ExplicitPlacement)
    assert placement.positions == [(0, 0), (3, 4)]


def test_unknown_latency_kind(tmp_path):
    path = write(tmp_path, "radio:\n  rate: 2\n  latency:\n    kind: unifrom\n    low: 0\n")
    [line] = errors_of(path)
    assert line.startswith(f"{path}:4: radio.latency.kind: unknown kind 'unifrom'; expected one of")
    assert line.endswith("did you mean 'uniform'?")


def test_latency_model_validator_names_the_latency(tmp_path):
    path = write(tmp_path, "radio:\n  latency: {kind: uniform, low: 1, high: 0}\n")
    assert errors_of(path) == [f"{path}:2: radio.latency: high must be >= low"]


def test_latency_number_becomes_constant(tmp_path):
    path = write(tmp_path, "radio:\n  latency: 0.004\n")
    assert load_config(path).radio.latency == ConstantLatency(value=0.004)


def test_bad_literal_suggests_a_value(tmp_path):
    path = write(tmp_path, "controller:\n  update: on_recieve\n")
    [line] = errors_of(path)
    assert line.startswith(f"{path}:2: controller.update: Input should be 'on_receive'")
    assert line.endswith("did you mean 'on_receive'?")


def test_duplicate_key_is_reported_with_other_errors(tmp_path):
    path = write(tmp_path, "radio:\n  rate: 2\n  rate: 3\n  loss: 2\n")
    assert errors_of(path) == [
        f"{path}:3: radio.rate: duplicate key (first on line 2)",
        f"{path}:4: radio.loss: Input should be less than or equal to 1 (got 2)",
    ]


# --- files that are not scenarios -------------------------------------------------------


def test_malformed_yaml_gives_the_yaml_line(tmp_path):
    path = write(tmp_path, "duration: 5\nradio:\n  rate: 5\n range: 3\n")
    [line] = errors_of(path)
    assert line.startswith(f"{path}:4: <yaml>: ")


def test_unclosed_flow_sequence(tmp_path):
    path = write(tmp_path, "robots:\n  placement:\n    box: [0, 0, 1\n    kind: uniform\n")
    [line] = errors_of(path)
    assert line.startswith(f"{path}:4: <yaml>: expected ',' or ']'")


def test_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    assert errors_of(path) == [f"{path}:1: <file>: cannot read: No such file or directory"]


def test_top_level_must_be_a_mapping(tmp_path):
    path = write(tmp_path, "- 1\n- 2\n")
    assert errors_of(path) == [f"{path}:1: <root>: top level must be a mapping, got list"]


def test_default_file_is_named_default(tmp_path, monkeypatch):
    (tmp_path / "scenarios").mkdir()
    write(tmp_path, "duration: 1\nradio:\n  rate: 0\n", name="scenarios/default.yaml")
    monkeypatch.setattr(loader, "resources", types.SimpleNamespace(files=lambda pkg: tmp_path))
    assert errors_of() == ["<default>:3: radio.rate: Input should be greater than 0 (got 0)"]


def test_a_lone_override_string_is_one_override():
    assert load_config(overrides="radio.rate=3").radio.rate == 3


# --- overrides --------------------------------------------------------------------------


def test_overrides_apply_on_top_of_the_file(tmp_path):
    path = write(tmp_path, "radio:\n  rate: 3\n  loss: 0.5\n")
    cfg = load_config(
        path,
        overrides=[
            "radio.rate=2",
            "radio.latency={kind: uniform, low: 0, high: 0.01}",
            "robots.placement={kind: uniform, box: [0, 0, 10, 10]}",
            "robots.placement.box=[0,0,50,50]",
            "controller.update=periodic",
        ],
    )
    assert cfg.radio.rate == 2
    assert cfg.radio.loss == 0.5
    assert cfg.radio.latency == UniformLatency(low=0, high=0.01)
    assert cfg.robots.placement.box == (0, 0, 50, 50)
    assert cfg.controller.update == "periodic"


def test_override_latency_number_becomes_constant():
    assert load_config(overrides=["radio.latency=0.25"]).radio.latency == ConstantLatency(
        value=0.25
    )


def test_override_into_an_empty_section(tmp_path):
    path = write(tmp_path, "radio:\n")
    assert load_config(path, overrides=["radio.rate=7"]).radio.rate == 7


def test_override_list_item():
    cfg = load_config(
        overrides=[
            "robots.count=2",
            "robots.placement={kind: explicit, positions: [[0, 0], [1, 1]]}",
            "robots.placement.positions.1=[5, 6]",
        ]
    )
    assert cfg.robots.placement.positions == [(0, 0), (5, 6)]


def test_override_errors_name_set_and_position(tmp_path):
    path = write(tmp_path, "radio:\n  rate: 3\n")
    assert errors_of(path, overrides=["radio.rate=2", "radio.rat=4"]) == [
        "--set:2: radio.rat: unknown key 'rat'; did you mean 'rate'?"
    ]


def test_override_replacing_a_file_section_is_blamed(tmp_path):
    # The file's radio.latency.high line no longer exists in the data after the override.
    path = write(tmp_path, "radio:\n  latency:\n    kind: uniform\n    high: 0.5\n")
    [line] = errors_of(path, overrides=["radio.latency={kind: uniform, high: -1}"])
    assert line.startswith("--set:1: radio.latency.high: Input should be greater than or equal")


def test_file_and_override_errors_are_reported_together(tmp_path):
    path = write(tmp_path, "radio:\n  rate: -1\n")
    assert [line.split(": ")[0] for line in errors_of(path, overrides=["oops", "seed=-1"])] == [
        f"{path}:2",
        "--set:1",
        "--set:2",
    ]


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("radio.rate", "radio.rate: expected KEY=VALUE"),
        ("radio..rate=1", "radio..rate: malformed key"),
        ("radio.latency=[1", "radio.latency: cannot parse value"),
        ("radio.rate.x=1", "radio.rate.x: cannot set a key inside radio.rate: it is a number"),
        ("robots.placement.box.9=1", "robots.placement.box.9: no item 9 in a list of 4"),
    ],
)
def test_malformed_override(override, message):
    [line] = errors_of(overrides=["duration=3", override])
    assert line.startswith(f"--set:2: {message}")


def test_seed_overrides_file_and_set(tmp_path):
    path = write(tmp_path, "seed: 3\n")
    assert load_config(path).seed == 3
    assert load_config(path, overrides=["seed=4"], seed=11).seed == 11
    assert load_config(path, seed=0).seed == 0


def test_bad_seed_names_seed_option(tmp_path):
    path = write(tmp_path, "seed: 3\n")
    [line] = errors_of(path, seed=-1)
    assert line.startswith("--seed:1: seed: Input should be greater than or equal to 0")


@given(st.floats(min_value=1e-6, max_value=1e6, allow_nan=False))
def test_override_rate_round_trips(rate):
    assert load_config(overrides=[f"radio.rate={rate!r}"]).radio.rate == rate


def _all_models():
    from pydantic import BaseModel

    import asyncmsn.config.models as models

    return [
        obj
        for obj in vars(models).values()
        if isinstance(obj, type)
        and issubclass(obj, BaseModel)
        and obj.__module__ == models.__name__
    ]


def test_every_config_field_documents_its_default():
    from asyncmsn.config.base import field_docs

    missing = [
        f"{model.__name__}.{name}"
        for model in _all_models()
        for name in model.model_fields
        if "default" not in field_docs(model).get(name, "").lower()
    ]
    assert missing == []


def test_every_radio_model_field_documents_its_unit_and_default():
    from pydantic import BaseModel

    import asyncmsn.config.radio_models as radio_models
    from asyncmsn.config.base import field_docs

    models = [
        obj
        for obj in vars(radio_models).values()
        if isinstance(obj, type)
        and issubclass(obj, BaseModel)
        and obj.__module__ == radio_models.__name__
    ]
    assert len(models) >= 7
    missing = [
        f"{model.__name__}.{name}"
        for model in models
        for name in model.model_fields
        if "default" not in field_docs(model).get(name, "").lower()
    ]
    assert missing == []


def test_radio_loss_number_stays_a_number_and_mac_defaults_to_none(tmp_path):
    path = write(tmp_path, "radio:\n  loss: 0.25\n")
    radio = load_config(path).radio
    assert radio.loss == 0.25 and isinstance(radio.loss, float)
    assert radio.mac.kind == "none"
    dumped = dump_config(load_config(path, overrides=["radio.mac=csma"]))
    assert dumped["radio"]["loss"] == 0.25
    assert dumped["radio"]["mac"]["kind"] == "csma"


# --- the neighbour timeout in beacon periods ----------------------------------------------


@pytest.mark.parametrize("rate", [0.75, 4.0, 10.0])
def test_a_timeout_in_periods_scales_with_the_rate(rate):
    cfg = ScenarioConfig.model_validate(
        {"radio": {"rate": rate, "neighbour_timeout": {"periods": 3}}}
    )
    assert cfg.radio.neighbour_timeout_seconds == 3 / rate
    assert ScenarioConfig.model_validate(dump_config(cfg)) == cfg
    seconds = ScenarioConfig.model_validate({"radio": {"rate": rate, "neighbour_timeout": 1.5}})
    assert seconds.radio.neighbour_timeout_seconds == 1.5


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("{periods: 0}", "radio.neighbour_timeout.periods: Input should be greater than 0"),
        (
            "{period: 3}",
            "radio.neighbour_timeout.period: unknown key 'period'; did you mean 'periods'?",
        ),
        ("-1", "radio.neighbour_timeout: Input should be greater than 0 (got -1)"),
        ("soon", "radio.neighbour_timeout: Input should be a valid number"),
    ],
)
def test_a_bad_timeout_is_one_line_per_mistake_at_its_line(tmp_path, value, message):
    path = write(tmp_path, f"radio:\n  rate: 4\n  neighbour_timeout: {value}\n")
    lines = errors_of(path)
    assert any(line.startswith(f"{path}:3: {message}") for line in lines), lines
    # Only the form that was given is judged: no error about the other one.
    assert len(lines) == (2 if value == "{period: 3}" else 1)


@pytest.mark.parametrize(
    "key",
    ["duration", "radio.rate", "logging.interval", "controller.control_rate", "radio.mac.bitrate"],
)
def test_an_infinite_rate_or_duration_is_an_error_not_a_run_that_never_ends(tmp_path, key):
    path = write(tmp_path, "radio:\n  mac: {kind: aloha}\n")
    [line] = errors_of(path, [f"{key}=.inf"])
    assert line == f"--set:1: {key}: Input should be a finite number (got Infinity)"
