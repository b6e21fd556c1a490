"""The project's one YAML reader: safe tags only, bounded size, bounded alias expansion.

Every YAML file rx150-env loads (missions, training configs, a run's ``config.yaml``) goes
through ``load_yaml``, which

* reads at most ``max_bytes`` (the size is checked before the file is read);
* builds only plain data (``yaml.SafeLoader``: ``!!python/object`` and friends are refused);
* refuses anchors/aliases that expand to more than ``MAX_EXPANDED_NODES`` nodes, or that refer
  to themselves, before any Python object is built (a 1 KB "billion laughs" file would
  otherwise expand to gigabytes in whatever walks the result);
* reads ``3e-4`` as a float (YAML 1.1, and so PyYAML, reads a mantissa without a dot as a
  string; YAML 1.2 and every user mean the number).

Errors are ``LoadError`` (a ``ValueError``) naming the file and the limit. Pure Python.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from rx150_env.errors import LoadError

__all__ = ["load_yaml", "parse_yaml", "MAX_YAML_BYTES", "MAX_EXPANDED_NODES"]

#: Largest YAML file read (bytes). Missions and configs are a few hundred bytes.
MAX_YAML_BYTES = 256 * 1024
#: Most nodes a document may have once every alias is expanded.
MAX_EXPANDED_NODES = 100_000

# YAML 1.2 core-schema floats (PyYAML's resolver is YAML 1.1: "3e-4" would be a string).
_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class _Loader(yaml.SafeLoader):
    """``SafeLoader`` with YAML 1.2 floats."""


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def _expanded_size(node: yaml.Node, source: str, limit: int) -> int:
    """Nodes in ``node`` with every alias expanded; refuses cycles and sizes over ``limit``."""
    sizes: dict[int, int] = {}
    active: set[int] = set()

    def size(n: yaml.Node) -> int:
        key = id(n)
        if key in sizes:
            return sizes[key]
        if key in active:
            raise LoadError(f"{source}: a YAML alias refers to itself (recursive anchor)")
        active.add(key)
        total = 1
        if isinstance(n, yaml.SequenceNode):
            for child in n.value:
                total += size(child)
                if total > limit:
                    break
        elif isinstance(n, yaml.MappingNode):
            for k, v in n.value:
                total += size(k) + size(v)
                if total > limit:
                    break
        active.discard(key)
        if total > limit:
            raise LoadError(
                f"{source}: the YAML expands to more than {limit} nodes through its aliases "
                f"(limit MAX_EXPANDED_NODES = {limit}); write the data out instead of aliasing it"
            )
        sizes[key] = total
        return total

    return size(node)


def parse_yaml(text: str, source: str = "<string>") -> Any:
    """Parse YAML text with the rules of ``load_yaml`` (no size check on ``text``).

    Raises:
        LoadError: invalid YAML, an unsafe tag, or aliases that expand too far.
    """
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, source, MAX_EXPANDED_NODES)
        return loader.construct_document(node)
    except yaml.constructor.ConstructorError as exc:
        raise LoadError(
            f"{source}: YAML tag not allowed (only plain data is read; no Python objects): "
            f"{_one_line(exc)}"
        ) from None
    except yaml.YAMLError as exc:
        raise LoadError(f"{source}: not valid YAML: {_one_line(exc)}") from None
    except RecursionError:
        raise LoadError(f"{source}: YAML nested too deeply") from None
    finally:
        loader.dispose()


def load_yaml(path: str | Path, what: str = "YAML file", max_bytes: int = MAX_YAML_BYTES) -> Any:
    """Read one YAML document from ``path`` safely (see the module docstring).

    Args:
        path: The file.
        what: What the file is, for messages ("mission file", "training config").
        max_bytes: Refuse files larger than this.

    Raises:
        LoadError: missing or unreadable file, too large, not UTF-8, invalid or unsafe YAML.
    """
    path = Path(path)
    source = str(path)
    try:
        if not path.is_file():
            raise LoadError(f"{what} {source!r} does not exist or is not a file")
        size = path.stat().st_size
        if size > max_bytes:
            raise LoadError(
                f"{what} {source!r} is {size} bytes; the limit is {max_bytes} bytes (max_bytes)"
            )
        with path.open("rb") as f:
            raw = f.read(max_bytes + 1)  # a file that grows after stat() is still bounded
    except OSError as exc:
        raise LoadError(f"{what} {source!r} cannot be read: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:
        raise LoadError(f"{what} {source!r} is over the limit of {max_bytes} bytes (max_bytes)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise LoadError(f"{what} {source!r} is not UTF-8 text: {exc.reason}") from None
    return parse_yaml(text, source)


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())
