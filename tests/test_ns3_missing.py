"""``radio.backend: ns3`` without the ns3 extra: one clear line, exit status 2 (no ns-3 needed)."""

import subprocess
import sys

import pytest

from asyncmsn import cli
from asyncmsn.radio.ns3 import loader


@pytest.fixture
def no_ns3(monkeypatch):
    monkeypatch.setattr(loader, "available", lambda: False)


def test_missing_extra_is_one_line_naming_file_line_and_key(no_ns3, tmp_path, capsys):
    path = tmp_path / "ns3.yaml"
    path.write_text("duration: 5\nradio:\n  rate: 2\n  backend: ns3\n")
    assert cli.main(["validate", str(path)]) == cli.EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert err.splitlines() == [f"{path}:4: radio.backend: {loader.MISSING}"]
    assert "pip install -e '.[ns3]'" in err and "Traceback" not in err


def test_require_raises_the_same_line(no_ns3):
    with pytest.raises(loader.Ns3Missing, match=r"^radio\.backend ns3 needs the ns3 extra"):
        loader.require()


def test_native_runs_never_import_ns3():
    code = (
        "import sys; from asyncmsn.simulation import Simulation; "
        "from asyncmsn.config.models import ScenarioConfig; "
        "Simulation(ScenarioConfig.model_validate(dict(duration=0.5, robots=dict(count=3))))"
        ".run(); print('ns' in sys.modules or 'cppyy' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_ns3_settings_that_the_backend_ignores_are_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(loader, "available", lambda: True)
    path = tmp_path / "ns3.yaml"
    path.write_text("radio:\n  backend: ns3\n  loss: 0.1\n")
    assert cli.main(["validate", str(path)]) == cli.EXIT_USER_ERROR
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        f"{path}:3: radio.loss: must be 0 under backend ns3 (ns-3's PHY decides losses)"
    ]
    path.write_text("radio:\n  backend: ns3\nfaults:\n  - {kind: loss_burst, at: 1}\n")
    assert cli.main(["validate", str(path)]) == cli.EXIT_USER_ERROR
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        f"{path}:4: faults.0.kind: loss_burst is not modelled under radio.backend ns3"
        " (partition is)"
    ]
