"""The licence: a BSD-3-Clause ``LICENSE`` file and the SPDX expression in ``pyproject.toml``."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")


def test_license_file_is_bsd_3_clause():
    text = (REPO / "LICENSE").read_text()
    assert text.startswith("BSD 3-Clause License")
    # The three clauses, by their distinctive phrases.
    for phrase in (
        "Redistributions of source code must retain",
        "Redistributions in binary form must reproduce",
        "Neither the name of the copyright holder",
    ):
        assert phrase in text


def test_pyproject_declares_the_spdx_expression_and_ships_the_file():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["license"] == "BSD-3-Clause"  # a PEP 639 string, not the deprecated table
    assert project["license-files"] == ["LICENSE"]


def test_setuptools_reads_the_license_without_a_warning():
    pyprojecttoml = pytest.importorskip("setuptools.config.pyprojecttoml")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        config = pyprojecttoml.read_configuration(REPO / "pyproject.toml")
    assert config["project"]["license"] == "BSD-3-Clause"
    messages = [str(w.message) for w in caught if "license" in str(w.message).lower()]
    assert not messages, messages
