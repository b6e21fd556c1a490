"""The grid of a sweep: ``--set`` and ``--seeds`` parsed, every trial's config built and
validated before anything runs (``build_spec``), the inputs a trial's worker needs made
absolute or embedded (``resolve_inputs``).

A grid key is a dotted field of the training config (``ppo.learning_rate``): each trial's
config is checked by the training config's own grammar (``ppo_config.validate_config``), so a
bad key or value is refused naming the field and the setting.
"""

from __future__ import annotations

import copy
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rx150_env.errors import ConfigError, LoadError, check_number
from rx150_env.yaml_io import parse_yaml, to_json

__all__ = [
    "OWNER",
    "MAX_TRIALS",
    "PATH_KWARGS",
    "SweepSpec",
    "parse_set",
    "parse_seeds",
    "build_spec",
    "resolve_inputs",
]

OWNER = "rx150 sweep"
#: Most trials one sweep may hold (settings x seeds).
MAX_TRIALS = 1000


@dataclass(frozen=True)
class SweepSpec:
    """A validated grid.

    Attributes:
        config: The base training config, resolved (``training.validate_config``).
        grid: Dotted config key -> the values it takes, in command-line order.
        seeds: Training seeds run for every setting.
        episodes: Held-out episodes of each trial's final evaluation.
        trials: Trial name -> ``{"setting": i, "seed": s, "config": resolved config}``.
        settings: One ``{key: value}`` per grid point.
    """

    config: dict[str, Any]
    grid: dict[str, list[Any]]
    seeds: list[int]
    episodes: int
    trials: dict[str, dict[str, Any]]
    settings: list[dict[str, Any]]

    def to_json(self) -> dict[str, Any]:
        """What ``sweep.json`` holds (everything a resumed sweep must find unchanged)."""
        return {
            "written_by": OWNER,
            "config": self.config,
            "grid": self.grid,
            "seeds": self.seeds,
            "episodes": self.episodes,
            "settings": self.settings,
            "trials": self.trials,
        }


def _split_values(text: str) -> list[str]:
    """``"1,2,[3,4]"`` -> ``["1", "2", "[3,4]"]``: commas inside brackets stay."""
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur)
            cur = ""
        else:
            cur += ch
    out.append(cur)
    return out


def parse_set(item: str) -> tuple[str, list[Any]]:
    """``"ppo.learning_rate=1e-4,3e-4"`` -> ``("ppo.learning_rate", [0.0001, 0.0003])``.

    Each value is read as YAML (numbers, ``true``, ``null``, ``[256, 256]``).

    Raises:
        ConfigError: no ``=``, an empty key or value, or a value that is not YAML.
    """
    key, sep, values = item.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise ConfigError(
            f"--set {item!r}: expected KEY=V1,V2,... (e.g. ppo.learning_rate=1e-4,3e-4)"
        )
    parsed = []
    for text in _split_values(values):
        if not text.strip():
            raise ConfigError(f"--set {item!r}: an empty value")
        try:
            parsed.append(parse_yaml(text, f"--set {key}"))
        except LoadError as exc:
            raise ConfigError(f"--set {item!r}: {exc}") from None
    return key, parsed


def parse_seeds(text: str) -> list[int]:
    """``"0,1,2"`` -> ``[0, 1, 2]`` (each a training seed, 0-999, no repeats)."""
    try:
        seeds = [int(s) for s in text.split(",")]
    except ValueError:
        raise ConfigError(
            f"--seeds {text!r}: expected comma-separated integers, e.g. 0,1,2"
        ) from None
    for s in seeds:
        check_number(s, "--seeds", 0, 999, integer=True)
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"--seeds {text!r}: a seed is repeated")
    return seeds


def _set_dotted(cfg: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node = cfg
    for i, part in enumerate(parts[:-1]):
        child = node.get(part)
        if not isinstance(child, dict):
            where = ".".join(parts[: i + 1])
            raise ConfigError(f"--set {key}: config field '{where}' is not a mapping")
        node = child
    node[parts[-1]] = copy.deepcopy(value)


def build_spec(
    config: dict[str, Any],
    grid: dict[str, list[Any]],
    seeds: list[int],
    episodes: int = 64,
) -> SweepSpec:
    """Validate every trial's config before anything runs; name the trials.

    Trial ``<name>_s<i>_seed<s>`` is setting ``i`` of the grid (the product of the values in
    key order) with training seed ``s``.

    Raises:
        ConfigError: a bad key or value (naming the field, via ``validate_config``), a key
            that is also ``seed`` or ``name``, no seeds, or more than ``MAX_TRIALS`` trials.
    """
    from rx150_env.rl.training import validate_config

    base = resolve_inputs(validate_config(config))
    for key in grid:
        if key in ("seed", "name"):
            raise ConfigError(f"--set {key}: the sweep sets '{key}' itself (use --seeds)")
        if not grid[key]:
            raise ConfigError(f"--set {key}: no values")
    if not seeds:
        raise ConfigError("--seeds: at least one seed")
    check_number(episodes, "--episodes", 1, 100_000, integer=True)
    keys = list(grid)
    points = [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*grid.values())]
    if len(points) * len(seeds) > MAX_TRIALS:
        raise ConfigError(
            f"{len(points)} settings x {len(seeds)} seeds = {len(points) * len(seeds)} trials; "
            f"the limit is {MAX_TRIALS}"
        )
    trials: dict[str, dict[str, Any]] = {}
    for i, point in enumerate(points):
        for seed in seeds:
            cfg = copy.deepcopy(base)
            for key, value in point.items():
                _set_dotted(cfg, key, value)
            cfg["seed"] = seed
            cfg["name"] = f"{base['name']}_s{i}_seed{seed}"
            try:
                cfg = validate_config(cfg)
            except ConfigError as exc:
                raise ConfigError(f"setting {point}: {exc}") from None
            trials[cfg["name"]] = {"setting": i, "seed": seed, "config": cfg}
    # Round-trip through JSON so a spec compares equal to the one read back from sweep.json.
    spec = json.loads(to_json({"config": base, "grid": grid, "settings": points, "trials": trials}))
    return SweepSpec(
        spec["config"], spec["grid"], list(seeds), int(episodes), spec["trials"], spec["settings"]
    )


#: env keywords that may name a file of their own (besides ``training.FILE_KWARGS``, embedded).
PATH_KWARGS = ("mission", "xml_file", "scene")


def resolve_inputs(cfg: dict[str, Any]) -> dict[str, Any]:
    """``cfg`` with every input file its ``env_kwargs`` name read or made absolute here.

    A trial runs in a Ray worker, whose working folder is not this one (and on a cluster not
    even this machine's): the recipe and parameter files are embedded (``training.embed_inputs``),
    and a relative mission, model or scene file becomes an absolute path, checked to exist.

    Raises:
        LoadError: a named file that cannot be read.
    """
    from rx150_env.rl.training import embed_inputs

    cfg = embed_inputs(cfg)
    kwargs = dict(cfg["env_kwargs"])
    for key in PATH_KWARGS:
        value = kwargs.get(key)
        if not isinstance(value, str) or not value.endswith((".yaml", ".yml", ".xml")):
            continue  # a built-in name ("seed", "scene"), not a file
        path = Path(value).expanduser()
        if not path.is_file():
            raise LoadError(
                f"config field 'env_kwargs.{key}': no file {value!r} (from {Path.cwd()})"
            )
        kwargs[key] = str(path.resolve())
    return {**cfg, "env_kwargs": kwargs}
