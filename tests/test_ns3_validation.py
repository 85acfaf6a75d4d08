"""The small version of validation/ns3: two cells against ns-3 (skipped without the extra)."""

import importlib.util
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ns3

if importlib.util.find_spec("ns") is None or importlib.util.find_spec("cppyy") is None:
    pytest.skip("ns3 extra not installed (pip install -e '.[ns3]')", allow_module_level=True)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation" / "ns3"))


def test_clique_at_equal_power_agrees_with_ns3(tmp_path):
    import validate

    assert validate.main(["--quick", "--out", str(tmp_path)]) == 0
    table = (tmp_path / "table.md").read_text()
    assert table.count("| pass") == 2  # pass, or pass* (within the interval of the difference)
