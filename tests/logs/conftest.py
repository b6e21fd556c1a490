"""A ProfileWarning in these tests is an error unless the test asserts it (``pytest.warns``):
the synthetic logs fit a profile, or say why not where that is the point (issue 30 §5)."""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    here = __file__.rsplit("/", 1)[0]
    for item in items:
        if str(item.path).startswith(here):
            item.add_marker(
                pytest.mark.filterwarnings("error::rx150_env.logs.timing.ProfileWarning")
            )
