"""The tests the package's docstrings name as proof exist (so the references cannot rot)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FILE = re.compile(r"tests/(test_\w+\.py)")
NAME = re.compile(r"\b(test_\w+)\b(?!\.py)")


def test_every_test_a_docstring_names_exists():
    defined = {}
    for path in (ROOT / "tests").rglob("test_*.py"):
        for name in re.findall(r"^def (test_\w+)\(", path.read_text(), flags=re.M):
            defined.setdefault(name, path.name)
    named, missing = 0, []
    for path in sorted((ROOT / "asyncmsn").rglob("*.py")):
        text = path.read_text()
        for file in FILE.findall(text):
            named += 1
            if not (ROOT / "tests" / file).is_file():
                missing.append(f"{path.name}: tests/{file}")
        # Test names in the paragraphs that cite the test files (not examples of user tests).
        cited = [part for part in re.split(r"\n\s*\n", text) if FILE.search(part)]
        for name in NAME.findall("\n".join(cited)):
            if name.startswith("test_") and name not in defined and f"{name}.py" not in text:
                # A prefix ending in "..." names a family (test_deferred_..._with_a_mac).
                if not any(other.startswith(name) for other in defined):
                    missing.append(f"{path.name}: {name}")
            named += 1
    assert missing == []
    assert named > 20  # the fast paths do name their proofs
