"""Gymnasium vector-info dicts assembled from columns, without a loop over worlds.

``SyncVectorEnv`` merges each sub-env's info dict into ``{key: array, "_key": mask}`` (nested
dicts recursively; the array's dtype is the type of the first value, objects for anything
else). ``InfoBuilder`` builds the same structure from columns over groups of worlds, so a
batched env's infos compare equal to the sync env's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["InfoBuilder"]


def _dtype_of(value: Any) -> tuple[Any, tuple[int, ...]]:
    """The dtype (and trailing shape) ``SyncVectorEnv._add_info`` gives a key whose first
    value is ``value``."""
    if type(value) in (int, float, bool) or isinstance(value, np.number | np.bool_):
        return np.dtype(type(value)), ()
    if isinstance(value, np.ndarray):
        return value.dtype, value.shape
    return np.dtype(object), ()


class InfoBuilder:
    """Collects info columns for ``num_envs`` worlds; ``build()`` returns the vector info.

    Args:
        num_envs: Number of worlds.
    """

    def __init__(self, num_envs: int) -> None:
        self.num_envs = num_envs
        self._parts: dict[str, list[tuple[NDArray[np.intp], Any]]] = {}

    def add_columns(self, ids: NDArray[np.intp], columns: dict[str, Any]) -> None:
        """Add ``{key: values}`` for the worlds ``ids``; values are an array over ``ids``
        (its dtype is kept) or a list of Python objects (one per world)."""
        if not len(ids):
            return
        for key, values in columns.items():
            self._parts.setdefault(key, []).append((ids, values))

    def add_dicts(self, ids: NDArray[np.intp], dicts: list[dict[str, Any]]) -> None:
        """Add one info dict per world of ``ids`` (reset infos, episode ends)."""
        for world, info in zip(ids.tolist(), dicts, strict=True):
            one = np.array([world], dtype=np.intp)
            for key, value in info.items():
                self._parts.setdefault(key, []).append((one, [value]))

    def build(self) -> dict[str, Any]:
        """The vector info dict, keys in first-added order."""
        out: dict[str, Any] = {}
        n = self.num_envs
        for key, parts in self._parts.items():
            mask = np.zeros(n, dtype=np.bool_)
            first = min(parts, key=lambda p: int(p[0].min()))
            i_first = int(np.argmin(first[0]))
            sample = first[1][i_first]
            if isinstance(sample, dict):
                sub = InfoBuilder(n)
                for ids, values in parts:
                    sub.add_dicts(ids, list(values))
                    mask[ids] = True
                out[key], out[f"_{key}"] = sub.build(), mask
                continue
            if isinstance(first[1], np.ndarray):
                dtype, shape = first[1].dtype, first[1].shape[1:]
            else:
                dtype, shape = _dtype_of(sample)
            if np.dtype(dtype).kind == "O":
                array = np.full(n, None, dtype=object)
                for ids, values in parts:
                    for world, value in zip(ids.tolist(), values, strict=True):
                        array[world] = value
            else:
                array = np.zeros((n, *shape), dtype=dtype)
                for ids, values in parts:
                    array[ids] = values
            for ids, _ in parts:
                mask[ids] = True
            out[key], out[f"_{key}"] = array, mask
        return out
