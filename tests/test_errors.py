"""The one validation helper: what counts as a number, everywhere."""

from __future__ import annotations

import numpy as np
import pytest

from rx150_env.errors import ConfigError, RX150Error, check_choice, check_keys, check_number


@pytest.mark.parametrize(
    "value", [0.5, 1, np.float32(0.5), np.float64(0.5), np.int64(1), np.array(0.5)]
)
def test_numbers_of_every_numeric_type_pass_and_come_back_plain(value):
    out = check_number(value, "w", 0, 1)
    assert type(out) is float and out == float(value)


@pytest.mark.parametrize(
    "value", [True, np.bool_(False), float("nan"), float("inf"), 1e308, "0.5", None, [0.5]]
)
def test_non_numbers_bools_non_finite_and_huge_are_refused_naming_the_field(value):
    with pytest.raises(ConfigError, match=r"weight .*\[0, 1e\+06\]"):
        check_number(value, "weight", 0, 1e6)


def test_integer_fields_refuse_floats_and_accept_numpy_integers():
    assert check_number(np.int32(3), "frame_skip", 1, 10, integer=True) == 3
    with pytest.raises(ConfigError, match="an integer"):
        check_number(3.0, "frame_skip", 1, 10, integer=True)


def test_open_bounds_and_errors_are_value_errors():
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        check_number(0.0, "max_delta", 0, 1, low_open=True)
    assert issubclass(ConfigError, RX150Error)


def test_choices_and_keys():
    assert check_choice("a", "mode", ("a", "b")) == "a"
    with pytest.raises(ConfigError, match=r"mode must be one of \('a', 'b'\)"):
        check_choice(["a"], "mode", ("a", "b"))
    with pytest.raises(ConfigError, match="unknown key 'z'"):
        check_keys({"a": 1, "z": 2}, ("a",), "options")
