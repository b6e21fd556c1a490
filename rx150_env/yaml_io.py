"""The project's one YAML reader (safe tags only, bounded size, bounded alias expansion), and its
one set of writers (strict JSON, atomic files, staged output folders).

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

Writing follows one rule for every command: a result is written beside its target and renamed
into place when complete, and a file or folder that is not the command's own earlier output is
never replaced.

* ``to_json`` / ``write_json``: strict JSON (RFC 8259). NaN and infinities become ``null``
  (standard parsers reject ``NaN``), NumPy scalars and arrays become numbers and lists, and
  ``json.dumps(..., allow_nan=False)`` guarantees nothing non-standard slips through.
* ``write_atomic``: a file written to a temporary name in the same folder, then ``os.replace``d
  over the target (readers see the old file or the new one, never half of one).
* ``staged_folder``: an output folder built in a sibling temporary folder, stamped with a marker
  file (``OUTPUT_MARKER``) naming the command, and renamed into place when complete. An existing
  non-empty target is replaced only if it is that command's own earlier output (its marker, or a
  recogniser for outputs written before markers existed), and only when the caller allows it.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import yaml

from rx150_env.errors import ConfigError, LoadError

__all__ = [
    "load_yaml",
    "parse_yaml",
    "read_text",
    "MAX_YAML_BYTES",
    "MAX_EXPANDED_NODES",
    "json_safe",
    "to_json",
    "write_atomic",
    "write_json",
    "write_yaml",
    "OUTPUT_MARKER",
    "output_owner",
    "check_replaceable",
    "staged_folder",
]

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


def read_text(path: str | Path, what: str, max_bytes: int) -> str:
    """Read a UTF-8 text file of at most ``max_bytes`` (the project's one bounded file reader).

    The size is checked before the file is read, and the read itself stops one byte past the
    limit, so a file that grows after the check is still bounded.

    Args:
        path: The file.
        what: What the file is, for messages ("mission file", "log file").
        max_bytes: Refuse files larger than this.

    Raises:
        LoadError: missing or unreadable file, too large, or not UTF-8.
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
            raw = f.read(max_bytes + 1)
    except OSError as exc:
        raise LoadError(f"{what} {source!r} cannot be read: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:
        raise LoadError(f"{what} {source!r} is over the limit of {max_bytes} bytes (max_bytes)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise LoadError(f"{what} {source!r} is not UTF-8 text: {exc.reason}") from None


def load_yaml(path: str | Path, what: str = "YAML file", max_bytes: int = MAX_YAML_BYTES) -> Any:
    """Read one YAML document from ``path`` safely (see the module docstring).

    Args:
        path: The file.
        what: What the file is, for messages ("mission file", "training config").
        max_bytes: Refuse files larger than this.

    Raises:
        LoadError: missing or unreadable file, too large, not UTF-8, invalid or unsafe YAML.
    """
    return parse_yaml(read_text(path, what, max_bytes), str(path))


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


# ---------------------------------------------------------------------------------------------
# Writing


def json_safe(value: Any) -> Any:
    """``value`` as plain JSON data: non-finite floats -> None, NumPy -> Python, tuples -> lists,
    keys -> str; a callable as ``"module:qualname"``; anything else unknown as its ``repr``."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [json_safe(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    tolist = getattr(value, "tolist", None)  # NumPy arrays and scalars, without importing NumPy
    if callable(tolist) and type(value).__module__ == "numpy":
        return json_safe(tolist())
    if callable(value):
        return describe_callable(value)
    return repr(value)


def describe_callable(fn: Any) -> str:
    """A callable as ``"module:qualname"`` (what metadata records instead of the object)."""
    module = getattr(fn, "__module__", None) or type(fn).__module__
    name = getattr(fn, "__qualname__", None) or type(fn).__qualname__
    return f"{module}:{name}"


def to_json(value: Any, *, indent: int | None = None, sort_keys: bool = False) -> str:
    """Strict JSON text of ``value`` (see ``json_safe``); never ``NaN`` or ``Infinity``."""
    return json.dumps(json_safe(value), indent=indent, sort_keys=sort_keys, allow_nan=False)


def _umask() -> int:
    """The process's umask, read without setting it where the system says it (Linux): setting
    it, even for an instant, would change what files other threads create meanwhile."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file beside it and ``os.replace``.

    The file gets the permissions a plain ``open(path, "w")`` would (0666 less the umask: 0644
    as a rule), not the temporary file's private 0600, so results sit beside pictures alike.
    """
    out = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return out


def write_json(path: str | Path, value: Any, *, indent: int | None = 2, **kw: Any) -> Path:
    """``write_atomic(path, to_json(value))`` plus a final newline."""
    return write_atomic(path, to_json(value, indent=indent, **kw) + "\n")


def write_yaml(path: str | Path, value: Any) -> Path:
    """``write_atomic`` of ``value`` as safe YAML, keys in their order: how a resolved config
    goes out (a run's ``config.yaml``), for ``load_yaml`` and its validator to read back."""
    return write_atomic(path, yaml.safe_dump(value, sort_keys=False))


#: The marker file a staged output folder carries: ``{"written_by": "rx150 <command>"}``.
OUTPUT_MARKER = ".rx150-output.json"


def output_owner(folder: str | Path) -> str | None:
    """The command that wrote ``folder`` (its ``OUTPUT_MARKER``), or None."""
    marker = Path(folder) / OUTPUT_MARKER
    try:
        data = json.loads(read_text(marker, "output marker", 4096))
    except (LoadError, ValueError):
        return None
    owner = data.get("written_by") if isinstance(data, dict) else None
    return owner if isinstance(owner, str) else None


def check_replaceable(
    target: str | Path,
    owner: str,
    *,
    flag: str,
    overwrite: bool,
    recognise: Callable[[Path], bool] | None = None,
) -> bool:
    """May ``owner`` write the folder ``target``? True if it holds an earlier output to replace.

    Args:
        target: The output folder.
        owner: The command, as its marker records it (``"rx150 baseline"``).
        flag: The option that names the folder, for messages (``"--out"``).
        overwrite: Whether the caller allows replacing the command's own earlier output.
        recognise: Recognises the command's outputs written before markers existed.

    Raises:
        ConfigError: ``target`` is a file; or it is non-empty and not ``owner``'s own output;
            or it is, and ``overwrite`` is False.
    """
    p = Path(target)
    if not p.exists():
        return False
    if not p.is_dir():
        raise ConfigError(f"{flag} {str(p)!r} is a file, not a folder")
    if not any(p.iterdir()):
        return False
    ours = output_owner(p) == owner or (recognise is not None and recognise(p))
    if not ours:
        raise ConfigError(
            f"{flag} {str(p)!r} holds files that {owner} did not write; refusing to mix or "
            "replace them (choose an empty or new folder)"
        )
    if not overwrite:
        raise ConfigError(
            f"{flag} {str(p)!r} holds an earlier {owner} output; pass --overwrite to replace it"
        )
    return True


@contextlib.contextmanager
def staged_folder(
    target: str | Path,
    owner: str,
    *,
    flag: str = "--out",
    overwrite: bool = False,
    recognise: Callable[[Path], bool] | None = None,
) -> Iterator[Path]:
    """Build an output folder beside ``target`` and rename it into place when complete.

    Yields the temporary sibling folder to write into. On success it gets ``OUTPUT_MARKER``
    and replaces ``target`` (the earlier output, if any, is moved aside first and deleted
    after the rename: ``target`` is missing only between two renames). On an error or Ctrl-C
    the temporary folder is deleted and ``target`` is left as it was. The check of
    ``check_replaceable`` runs first (before anything is computed).
    """
    out = Path(target)
    check_replaceable(out, owner, flag=flag, overwrite=overwrite, recognise=recognise)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    try:
        yield tmp
        (tmp / OUTPUT_MARKER).write_text(json.dumps({"written_by": owner}) + "\n")
        old = None
        if out.exists():
            # Checked again: the folder may have changed while the command ran.
            check_replaceable(out, owner, flag=flag, overwrite=overwrite, recognise=recognise)
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
            os.replace(out, old / out.name)
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
