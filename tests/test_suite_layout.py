"""The suite collects as one: pytest's default ``prepend`` import mode imports every test file
by its basename (the folders have no ``__init__.py``), so two ``test_x.py`` in two folders
stop the whole run at collection ("import file mismatch"), which a run of one folder never
shows."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def test_every_test_module_has_a_basename_of_its_own() -> None:
    seen: dict[str, list[str]] = defaultdict(list)
    for path in sorted(TESTS.rglob("*.py")):
        if "__pycache__" not in path.parts:
            seen[path.name].append(str(path.relative_to(TESTS)))
    shared = {
        name: paths
        for name, paths in seen.items()
        if len(paths) > 1 and name != "__init__.py" and name != "conftest.py"
    }
    assert not shared, f"rename one of each: {shared}"
