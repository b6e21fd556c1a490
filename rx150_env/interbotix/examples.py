"""The shipped example scripts (``examples/interbotix``), found by name in a source tree and in
an installed wheel.

The repository's ``examples/`` folder ships inside the wheel as ``rx150_env/examples``, so the
docs' commands run where the package is installed: ``rx150 run-script pick_place_table`` (a
name), or the docs' path ``examples/interbotix/pick_place_table.py`` when no such file is
there. A script that exists at the path given is always the one run.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path, PurePosixPath

__all__ = ["examples_dir", "shipped_examples", "resolve_script"]

#: Where the examples sit relative to the repository root (and the docs' paths start).
_REPO_FOLDER = PurePosixPath("examples/interbotix")


def examples_dir() -> Path:
    """The folder of the shipped example scripts: inside an installed wheel, else the source
    tree's ``examples/interbotix``."""
    # rx150_env.examples is a namespace package: resolve it through the parent (as the assets).
    installed = Path(str(resources.files("rx150_env") / "examples" / "interbotix"))
    if (installed / "joint_moves.py").is_file():
        return installed
    return Path(__file__).resolve().parents[2] / _REPO_FOLDER


def shipped_examples() -> tuple[str, ...]:
    """Names of the shipped examples (file names without ``.py``), sorted."""
    root = examples_dir()
    return tuple(sorted(p.stem for p in root.glob("*.py"))) if root.is_dir() else ()


def resolve_script(script: str | Path) -> Path:
    """The script ``rx150 run-script`` runs for ``script``.

    A file that exists is returned as given. Otherwise a shipped example's name
    (``pick_place_table`` or ``pick_place_table.py``) or the docs' path
    (``examples/interbotix/pick_place_table.py``) gives the shipped copy; anything else is
    returned unchanged (the runner then says that it does not exist).
    """
    path = Path(script)
    if path.exists():
        return path
    posix = PurePosixPath(str(script).replace("\\", "/"))
    if posix.parent in (PurePosixPath("."), _REPO_FOLDER) and posix.suffix in ("", ".py"):
        stem = posix.stem if posix.suffix else posix.name
        if stem in shipped_examples():
            return examples_dir() / f"{stem}.py"
    return path
