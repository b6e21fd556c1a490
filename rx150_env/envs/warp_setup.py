"""MuJoCo Warp's set-up: the version pairing with MuJoCo and the kernel cache.

``mujoco-warp`` is released in step with MuJoCo and reads MuJoCo's compiled model structs, so
the two must be of the same release series (major.minor: ``mujoco`` 4.0.x with
``mujoco-warp`` 4.0.x). pip does not enforce it (``mujoco-warp`` 4.0.0 accepts any
``mujoco>=3.13``, 4.2.0 any ``mujoco-core>=4.1``), so each of the project's warp extras pins
both packages to one series (``WARP_EXTRAS``), and ``import_warp`` checks the installed pair
and refuses a mismatch by name.

Warp compiles each kernel on first use (minutes on a CPU) and caches the result. The cache is
the project's: ``$WARP_CACHE_PATH`` where set (Warp's own variable), else
``$XDG_CACHE_HOME/rx150-env/warp`` (``~/.cache/rx150-env/warp``); Warp adds a folder per Warp
version. A second process with the same model loads every kernel from there.
"""

from __future__ import annotations

import os
import sys
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import Any

__all__ = [
    "PINNED_MUJOCO_WARP",
    "WARP_EXTRAS",
    "cache_dir",
    "check_versions",
    "import_warp",
    "main",
    "versions",
]

#: The ``mujoco-warp`` release the ``warp`` extra installs (the 4.0 series, with mujoco 4.0.x).
PINNED_MUJOCO_WARP = "4.0.0"
#: The extra of ``pyproject.toml`` that installs ``mujoco`` and ``mujoco-warp`` of each
#: supported MuJoCo release series (major.minor) together.
WARP_EXTRAS = {"4.0": "warp", "4.1": "warp41", "4.2": "warp42"}


def cache_dir() -> Path:
    """Where Warp's compiled kernels are kept (see the module docstring)."""
    env = os.environ.get("WARP_CACHE_PATH")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "rx150-env" / "warp"


def _series(version: str) -> tuple[int, ...]:
    parts = []
    for p in version.split(".")[:2]:
        digits = "".join(c for c in p if c.isdigit())
        parts.append(int(digits) if digits else -1)
    return tuple(parts)


def check_versions(mujoco_version: str, mujoco_warp_version: str) -> None:
    """Refuse a ``mujoco-warp`` of another release series than ``mujoco``.

    Raises:
        ImportError: the two major.minor versions differ (the message names both and the
            command that installs the matching pair).
    """
    if _series(mujoco_version) != _series(mujoco_warp_version):
        raise ImportError(
            f"mujoco-warp {mujoco_warp_version} does not match mujoco {mujoco_version}: the "
            "two must be of the same release series (major.minor), and pip does not check it. "
            f"{_install_hint(mujoco_version)}"
        )


def _install_hint(mujoco_version: str) -> str:
    """The pip command that installs a matching pair for ``mujoco_version``'s series."""
    series = ".".join(str(n) for n in _series(mujoco_version))
    extra = WARP_EXTRAS.get(series)
    if extra is None:
        supported = ", ".join(f"{s}.x" for s in WARP_EXTRAS)
        return f"mujoco {mujoco_version} is outside the supported series ({supported})"
    return (
        f"Install the pair for mujoco {series}.x: pip install 'rx150-env[{extra}]' "
        f"(mujoco and mujoco-warp {series}.x)"
    )


def versions() -> dict[str, str]:
    """Installed versions of ``mujoco``, ``mujoco-warp`` and ``warp-lang`` (missing: "")."""
    out = {}
    for name in ("mujoco", "mujoco-warp", "warp-lang"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = ""
    return out


@cache
def import_warp() -> tuple[Any, Any]:
    """``(warp, mujoco_warp)``, imported once: the version pairing checked, the kernel cache
    set to ``cache_dir()`` (unless Warp was initialised before), Warp initialised quietly.

    Raises:
        ImportError: ``mujoco-warp`` is not installed, or not of MuJoCo's release series.
    """
    import mujoco

    try:
        import warp as wp
    except ImportError as exc:
        raise ImportError(
            f"backend='warp' needs MuJoCo Warp. {_install_hint(mujoco.__version__)}"
        ) from exc
    have = versions()
    if not have["mujoco-warp"]:
        raise ImportError(f"backend='warp' needs mujoco-warp. {_install_hint(mujoco.__version__)}")
    check_versions(mujoco.__version__, have["mujoco-warp"])
    from warp._src import context

    if context.runtime is None:  # the cache folder is read once, at Warp's initialisation
        wp.config.kernel_cache_dir = str(cache_dir())
        wp.config.quiet = True  # no start-up banner
        if not os.environ.get("RX150_WARP_VERBOSE"):  # =1: a line per kernel module loaded
            wp.config.log_level = wp.LOG_WARNING
    wp.init()
    import mujoco_warp as mjw

    return wp, mjw


def main() -> int:
    """``python -m rx150_env.envs.warp_setup``: print the versions and the kernel cache; exit
    1 (with the reason on stderr) when ``mujoco-warp`` is missing or does not match MuJoCo.
    scripts/setup.sh runs it after installing the ``warp`` extra."""
    have = versions()
    print(
        f"mujoco {have['mujoco']}, mujoco-warp {have['mujoco-warp'] or '(missing)'}, "
        f"warp-lang {have['warp-lang'] or '(missing)'}; kernel cache {cache_dir()}"
    )
    try:
        if not have["mujoco-warp"]:
            raise ImportError(f"mujoco-warp is not installed. {_install_hint(have['mujoco'])}")
        check_versions(have["mujoco"], have["mujoco-warp"])
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
