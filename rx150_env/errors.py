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

The config grammar (end of the file) builds the package's configs from these: ``fill_defaults``
(defaults filled in, unknown keys refused by dotted name) and ``check_fields`` (a frozen rule
per dotted key: ``Number``, ``Choice``, ``Flag``, ``Sizes``, ``Keywords``), every message
beginning ``config field 'a.b'``.
"""

from __future__ import annotations

import copy
import math
import numbers
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, NoReturn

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
    "Choice",
    "Each",
    "Flag",
    "Interval",
    "Keywords",
    "Number",
    "REQUIRED",
    "Sizes",
    "check_attributes",
    "check_fields",
    "fail",
    "field_name",
    "fill_defaults",
    "get_dotted",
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


# The config grammar ------------------------------------------------------------------------
# One vocabulary for the package's own configs (training, off-policy, SAC + HER, sweep grids):
# a config is a nested mapping of defaults, filled from what was given with unknown keys
# refused (``fill_defaults``), then each field checked by a rule of a dotted key
# (``check_fields``). Every message starts ``config field 'a.b'``; the rules are frozen.


def field_name(dotted: str) -> str:
    """How a message names the config field ``dotted`` (``config field 'ppo.gamma'``)."""
    return f"config field {dotted!r}"


def fail(dotted: str, why: str) -> NoReturn:
    """Raise the ``ConfigError`` of the field ``dotted``: ``config field 'a.b': why``."""
    raise ConfigError(f"{field_name(dotted)}: {why}")


#: How a rule's message names its field: ``field_name`` (``config field 'a.b'``, the default) or
#: ``str`` (the bare keyword, as a constructor's arguments are named).
Label = Callable[[str], str]


@dataclass(frozen=True)
class Number:
    """A number in a range (``check_number``, ``unit`` after the range in the message);
    ``nullable``: ``None`` passes as itself."""

    low: float | None = None
    high: float | None = None
    integer: bool = False
    low_open: bool = False
    high_open: bool = False
    nullable: bool = False
    unit: str = ""

    def __call__(self, value: Any, dotted: str, label: Label = field_name) -> Any:
        if value is None and self.nullable:
            return None
        return check_number(
            value,
            label(dotted),
            self.low,
            self.high,
            integer=self.integer,
            low_open=self.low_open,
            high_open=self.high_open,
            unit=self.unit,
        )


@dataclass(frozen=True)
class Choice:
    """One of ``options`` (``check_choice``)."""

    options: tuple[Any, ...]

    def __call__(self, value: Any, dotted: str, label: Label = field_name) -> Any:
        return check_choice(value, label(dotted), self.options)


@dataclass(frozen=True)
class Flag:
    """``true`` or ``false`` (a NumPy bool becomes a Python one); nothing else."""

    def __call__(self, value: Any, dotted: str, label: Label = field_name) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(f"{label(dotted)}: must be true or false; got {value!r}")
        return bool(value)


@dataclass(frozen=True)
class Sizes:
    """A list of ``1..max_count`` integer sizes in ``1..max_size`` (a network's layers)."""

    max_count: int
    max_size: int

    def __call__(self, value: Any, dotted: str, label: Label = field_name) -> list[int]:
        if not (isinstance(value, list) and 1 <= len(value) <= self.max_count):
            raise ConfigError(
                f"{label(dotted)}: must be a list of 1-{self.max_count} sizes; got {value!r}"
            )
        return [
            check_number(n, label(f"{dotted}[{i}]"), 1, self.max_size, integer=True)
            for i, n in enumerate(value)
        ]


@dataclass(frozen=True)
class Keywords:
    """A mapping of keyword names (an env's constructor keywords), checked by the env itself."""

    def __call__(self, value: Any, dotted: str, label: Label = field_name) -> dict[str, Any]:
        if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
            raise ConfigError(f"{label(dotted)}: must be a mapping of constructor keywords")
        return value


@dataclass(frozen=True)
class Each:
    """One value per named item (``names``: the joints, say), each through ``rule`` and named
    ``<field> of <item>``; a list, tuple or 1-d array of exactly ``len(names)`` values,
    returned as a tuple. ``per`` says what each value is for, in the length's message."""

    names: tuple[str, ...]
    rule: Any
    per: str = "one per item"

    def __call__(self, value: Any, dotted: str, label: Label = field_name) -> tuple[Any, ...]:
        # Each value goes through the rule as given: np.asarray(dtype=float) first would turn
        # True into 1.0 and "50" into 50.0.
        if isinstance(value, np.ndarray):
            items = value.tolist() if value.ndim == 1 else None
        else:
            items = list(value) if isinstance(value, (list, tuple)) else None
        if items is None or len(items) != len(self.names):
            raise ConfigError(
                f"{label(dotted)} must have {len(self.names)} values, {self.per} "
                f"({', '.join(self.names)}); got {value!r}"
            )
        return tuple(
            self.rule(v, f"{dotted} of {name}", label)
            for name, v in zip(self.names, items, strict=True)
        )


@dataclass(frozen=True)
class Interval:
    """A range ``[low, high]`` inside ``[lowest, highest]`` (``unit`` after it in messages), or
    one number (the range of that one value); returned as a ``(low, high)`` tuple."""

    lowest: float
    highest: float
    unit: str = ""

    def __call__(self, value: Any, dotted: str, label: Label = field_name) -> tuple[float, float]:
        name, unit = label(dotted), self.unit
        if isinstance(value, (list, tuple)):
            if len(value) != 2:
                raise ConfigError(
                    f"{name} must be [low, high] or one number in [{self.lowest:g}, "
                    f"{self.highest:g}] {unit}; got {value!r}"
                )
            lo = check_number(value[0], f"{name}[0]", self.lowest, self.highest, unit=unit)
            hi = check_number(value[1], f"{name}[1]", self.lowest, self.highest, unit=unit)
        else:
            lo = hi = check_number(value, name, self.lowest, self.highest, unit=unit)
        if lo > hi:
            raise ConfigError(f"{name} must be [low, high] with low <= high; got {list(value)!r}")
        return (lo, hi)


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"

    def __deepcopy__(self, memo: dict[int, Any]) -> _Required:
        return self


#: The default of a field that has none: ``fill_defaults`` refuses a config without it.
REQUIRED: Any = _Required()


def fill_defaults(
    given: Any, defaults: dict[str, Any], what: str, *, free: Iterable[str] = (), prefix: str = ""
) -> dict[str, Any]:
    """``defaults`` (deep-copied) updated by ``given``, section by section.

    A key not in ``defaults`` is refused, naming its dotted key and the allowed ones; a
    section (a mapping in ``defaults``) must be given as a mapping, and a field whose default
    is ``REQUIRED`` must be given. The ``free`` keys (dotted, like ``env_kwargs``) are taken
    whole: their keys are not this grammar's.

    Raises:
        ConfigError: ``given`` is not a mapping (``what`` names the config), an unknown key, a
            section that is not a mapping, or a missing required field.
    """
    if not isinstance(given, dict):
        raise ConfigError(f"{what} must be a mapping of the keys {sorted(defaults)}")
    free = tuple(free)
    out = copy.deepcopy(defaults)
    for key, value in given.items():
        dotted = f"{prefix}{key}"
        if key not in defaults:
            fail(dotted, f"unknown key; allowed: {sorted(defaults)}")
        if isinstance(defaults[key], dict) and dotted not in free:
            if not isinstance(value, dict):
                fail(dotted, f"must be a mapping; got {value!r}")
            out[key] = fill_defaults(value, defaults[key], what, free=free, prefix=f"{dotted}.")
        else:
            out[key] = copy.deepcopy(value)
    for key, value in out.items():
        if value is REQUIRED or (
            isinstance(value, dict) and key not in given and _holds_required(value)
        ):
            fail(f"{prefix}{key}", f"missing from {what} (it has no default)")
    return out


def _holds_required(section: dict[str, Any]) -> bool:
    return any(
        v is REQUIRED or (isinstance(v, dict) and _holds_required(v)) for v in section.values()
    )


def check_fields(cfg: dict[str, Any], rules: dict[str, Any], label: Label = field_name) -> None:
    """Check ``cfg`` in place: each dotted key's value through its rule, replaced by what the
    rule returns (plain Python numbers, bools, lists), in the order of ``rules``."""
    for dotted, rule in rules.items():
        section, _, key = dotted.rpartition(".")
        holder = get_dotted(cfg, section) if section else cfg
        holder[key] = rule(holder[key], dotted, label)


def check_attributes(obj: Any, rules: dict[str, Any]) -> None:
    """Check the fields of a frozen dataclass in place (from its ``__post_init__``): each
    through its rule, the message naming the keyword as it is passed (``label=str``)."""
    for name, rule in rules.items():
        object.__setattr__(obj, name, rule(getattr(obj, name), name, str))


def get_dotted(cfg: dict[str, Any], dotted: str) -> Any:
    """The value at a dotted key of a nested mapping (``KeyError`` if a part is missing)."""
    for part in dotted.split("."):
        cfg = cfg[part]
    return cfg
