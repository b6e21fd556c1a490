"""Named observation layouts: which entries of a flat observation mean what.

Every observation vector is a concatenation of named blocks (``joint_pos``, ``ee_pos``,
``target_pos``...). Policies, tests and reports slice it by name, ``obs[layout["phase"]]``,
never by a bare index, so that adding a block (a task's object, the servo targets in delta
mode) cannot silently shift what a reader takes for something else.

Pure Python and NumPy: no MuJoCo, no Gymnasium (a log from the real arm can be sliced too).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rx150_env.errors import ConfigError, check_number

__all__ = ["ObsBlock", "ObsLayout"]


@dataclass(frozen=True)
class ObsBlock:
    """One named block of an observation vector.

    Attributes:
        name: Identifier used to slice (``"joint_pos"``).
        size: Number of entries.
        unit: Physical unit (``"rad"``, ``"m"``, ``"-"`` for dimensionless).
        meaning: One line for the docs.
    """

    name: str
    size: int
    unit: str = "-"
    meaning: str = ""

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise ConfigError(f"block name must be an identifier; got {self.name!r}")
        size = check_number(self.size, f"block {self.name!r}: size", 1, integer=True)
        object.__setattr__(self, "size", size)  # a plain int (a NumPy integer is accepted)


class ObsLayout:
    """An ordered set of ``ObsBlock`` with a slice for each name.

    ``layout["ee_pos"]`` is a ``slice``; ``layout.size`` the vector length; ``a + b``
    concatenates two layouts (names must stay unique).

    Args:
        blocks: ``ObsBlock`` or ``(name, size, unit[, meaning])`` tuples, in order.
    """

    def __init__(self, blocks: Iterable[ObsBlock | Sequence]) -> None:
        self.blocks: tuple[ObsBlock, ...] = tuple(
            b if isinstance(b, ObsBlock) else ObsBlock(*b) for b in blocks
        )
        self._slices: dict[str, slice] = {}
        start = 0
        for b in self.blocks:
            if b.name in self._slices:
                raise ConfigError(f"observation block {b.name!r} appears twice")
            self._slices[b.name] = slice(start, start + b.size)
            start += b.size
        self.size = start

    @property
    def names(self) -> tuple[str, ...]:
        """Block names in order."""
        return tuple(self._slices)

    def __getitem__(self, name: str) -> slice:
        try:
            return self._slices[name]
        except KeyError:
            raise KeyError(f"no observation block {name!r}; blocks: {list(self._slices)}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._slices

    def __iter__(self) -> Iterator[ObsBlock]:
        return iter(self.blocks)

    def __len__(self) -> int:
        return len(self.blocks)

    def __add__(self, other: ObsLayout) -> ObsLayout:
        return ObsLayout(self.blocks + other.blocks)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ObsLayout) and self.blocks == other.blocks

    def __hash__(self) -> int:
        return hash(self.blocks)

    def __repr__(self) -> str:
        return "ObsLayout(" + ", ".join(f"{b.name}[{b.size}]" for b in self.blocks) + ")"

    def subset(self, names: Iterable[str]) -> ObsLayout:
        """The layout of the vector that keeps only ``names`` (in this layout's order)."""
        keep = set(names)
        missing = keep - set(self._slices)
        if missing:
            raise KeyError(f"no observation blocks {sorted(missing)}; blocks: {list(self._slices)}")
        return ObsLayout(b for b in self.blocks if b.name in keep)

    def indices(self, names: Iterable[str]) -> NDArray:
        """Integer indices of the entries of ``names``, in this layout's order."""
        sub = set(names)
        return np.concatenate(
            [np.arange(s.start, s.stop) for n, s in self._slices.items() if n in sub]
        )

    def split(self, obs: NDArray) -> dict[str, NDArray]:
        """``{name: obs[..., slice]}`` for every block (views, batched over leading axes)."""
        obs = np.asarray(obs)
        if obs.shape[-1] != self.size:
            raise ConfigError(f"observation has {obs.shape[-1]} entries; the layout {self.size}")
        return {n: obs[..., s] for n, s in self._slices.items()}

    def table(self) -> list[tuple[str, str, str, str]]:
        """``(index range, name, unit, meaning)`` rows, as the env docstrings print them."""
        rows = []
        for b in self.blocks:
            s = self._slices[b.name]
            idx = str(s.start) if b.size == 1 else f"{s.start}-{s.stop - 1}"
            rows.append((idx, b.name, b.unit, b.meaning))
        return rows
