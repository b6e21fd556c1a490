"""The project's errors and its one validation helper for numbers and choices.

Every error the project raises on purpose derives from ``RX150Error``; the ones that say a
value was wrong are also ``ValueError`` (what callers caught before this module existed), so
``except ValueError`` keeps working. Messages name the field and the allowed range.

``check_name`` is its counterpart for names that end up in file paths, topics or generated code
(robot names, topic names): a whole-string match of a pattern, so ``..``, ``/`` runs, spaces,
quotes and newlines never pass.

``check_number`` is the single place that decides what counts as a number: Python and NumPy
integers/floats and 0-d arrays are accepted, ``bool`` never is (``True`` is not a frame skip),
NaN and inf never are, and the range is checked after the conversion so ``1e308`` cannot slip
through into an overflow later. Pure Python and NumPy: no MuJoCo, no Gymnasium.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = [
    "RX150Error",
    "ConfigError",
    "LoadError",
    "ServoError",
    "check_number",
    "check_choice",
    "check_keys",
    "check_name",
    "ROS_NAME",
]


class RX150Error(Exception):
    """Base of every error rx150-env raises on purpose."""


class ConfigError(RX150Error, ValueError):
    """A keyword, config field, mission field or action was outside what is allowed."""


class LoadError(RX150Error, ValueError):
    """A file (config, mission, log, run directory) could not be loaded safely."""


class ServoError(RX150Error, RuntimeError):
    """A servo of the real (or simulated) arm stopped answering, garbled its replies, reported a
    hardware error or refused an instruction, or the port failed. The arm was stopped first
    (``RX150Driver.halt``, under its ``on_exit`` policy; not for a refused instruction,
    ``kind="refused"``).

    Attributes:
        servo_id: The servo's Dynamixel ID.
        joint: Its joint name (``"shoulder"``), or None for an ID not in the arm's config.
        kind: ``"silent"`` (no answer), ``"corrupt"`` (bad CRC or lost bytes),
            ``"hardware"`` (Hardware Error Status bits set), ``"refused"`` (an error number)
            or ``"port"`` (the port failed: an unplugged adapter; ``servo_id`` 0).
        bits: The Hardware Error Status value (``"hardware"``) or the error number.
        names: The names of the set bits (``["overload"]``) or of the error.
    """

    def __init__(self, message: str, servo_id: int, joint: str | None, kind: str, bits: int = 0,
                 names: tuple[str, ...] = ()) -> None:  # fmt: skip
        super().__init__(message)
        self.servo_id, self.joint, self.kind, self.bits, self.names = (
            servo_id, joint, kind, bits, tuple(names)
        )  # fmt: skip


def _describe_range(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    left = "(" if low_open or low is None else "["
    right = ")" if high_open or high is None else "]"
    return f"{left}{lo}, {hi}{right}"


def check_number(
    value: Any,
    name: str,
    low: float | None = None,
    high: float | None = None,
    *,
    integer: bool = False,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
) -> Any:
    """Validate one number and return it as a plain Python ``int`` or ``float``.

    Args:
        value: The value to check (Python or NumPy scalar, or a 0-d array).
        name: The field's name, used in the message.
        low, high: Inclusive bounds (``None``: unbounded on that side).
        integer: Require an integral type (``3.0`` is refused: it is a float).
        low_open, high_open: Make that bound exclusive.
        unit: Appended to the range in the message (``"s"``, ``"rad"``).

    Raises:
        ConfigError: wrong type (bool included), NaN/inf, or outside the range.
    """
    v = value
    if isinstance(v, np.ndarray) and v.ndim == 0:
        v = v[()]
    kind = "an integer" if integer else "a number"
    rng = _describe_range(low, high, low_open, high_open) + (f" {unit}" if unit else "")
    if isinstance(v, (bool, np.bool_)):
        raise ConfigError(f"{name} must be {kind} in {rng}; got a bool {value!r}")
    if integer:
        if not isinstance(v, numbers.Integral):
            raise ConfigError(f"{name} must be {kind} in {rng}; got {value!r}")
        out: Any = int(v)
    else:
        if not isinstance(v, numbers.Real):
            raise ConfigError(f"{name} must be {kind} in {rng}; got {value!r}")
        out = float(v)
        if not math.isfinite(out):
            raise ConfigError(f"{name} must be a finite number in {rng}; got {value!r}")
    if (low is not None and (out < low or (low_open and out == low))) or (
        high is not None and (out > high or (high_open and out == high))
    ):
        raise ConfigError(f"{name} must be in {rng}; got {value!r}")
    return out


def check_choice(value: Any, name: str, choices: Iterable[Any]) -> Any:
    """Return ``value`` if it is one of ``choices``; else a ``ConfigError`` listing them."""
    options = tuple(choices)
    try:
        ok = value in options
    except TypeError:  # an unhashable or uncomparable value is not a choice either
        ok = False
    if not ok or isinstance(value, bool) and not any(isinstance(c, bool) for c in options):
        raise ConfigError(f"{name} must be one of {options}; got {value!r}")
    return value


def check_keys(given: Iterable[str], allowed: Iterable[str], name: str) -> None:
    """Refuse keys of a mapping that are not in ``allowed`` (names the first unknown one)."""
    allowed_set = set(allowed)
    for key in given:
        if key not in allowed_set:
            raise ConfigError(f"{name}: unknown key {key!r}; allowed: {sorted(allowed_set)}")


#: A ROS graph resource name: tokens of letters, digits and underscores, none starting with a
#: digit, joined by ``/``, with at most one leading ``/`` (``rx150``, ``left/arm_1``,
#: ``/rx150/joint_states``). No ``.``, ``..``, spaces or quotes: safe in a path and in code.
ROS_NAME = re.compile(r"/?[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*")


def check_name(
    value: Any,
    name: str,
    *,
    pattern: re.Pattern[str] = ROS_NAME,
    allowed: str = "a ROS name: letters, digits and _ in tokens joined by / (e.g. left/arm_1)",
    max_length: int = 256,
) -> str:
    """Return ``value`` if it is a ``str`` that ``pattern`` matches whole; else a ``ConfigError``.

    Args:
        value: The name to check.
        name: The field's name, used in the message.
        pattern: What a valid name looks like (default ``ROS_NAME``).
        allowed: How the message describes ``pattern``.
        max_length: Longest name accepted.
    """
    if not isinstance(value, str) or len(value) > max_length or not pattern.fullmatch(value):
        shown = value if not isinstance(value, str) or len(value) <= 80 else value[:80] + "..."
        raise ConfigError(f"{name} must be {allowed}; got {shown!r}")
    return value
