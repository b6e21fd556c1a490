"""MuJoCo Warp's set-up: the version pairing with MuJoCo and the kernel cache.

``mujoco-warp`` is released in step with MuJoCo and reads MuJoCo's compiled model structs, so
the two must be of the same release series (major.minor: ``mujoco`` 4.0.x with
``mujoco-warp`` 4.0.x). pip does not enforce it (``mujoco-warp`` 4.0.0 accepts any
``mujoco>=3.13``), so ``import_warp`` checks it and refuses a mismatch by name.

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
    "cache_dir",
    "check_versions",
    "import_warp",
    "main",
    "versions",
]

#: The ``mujoco-warp`` release the ``warp`` extra pins (the installed MuJoCo's series).
PINNED_MUJOCO_WARP = "4.0.0"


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
            "Install the pair the 'warp' extra pins: pip install -e '.[warp]' (mujoco-warp=="
            f"{PINNED_MUJOCO_WARP} for mujoco 4.0.x)"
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
            "backend='warp' needs MuJoCo Warp: pip install -e '.[warp]' (mujoco-warp=="
            f"{PINNED_MUJOCO_WARP} with warp-lang)"
        ) from exc
    have = versions()
    if not have["mujoco-warp"]:
        raise ImportError(
            f"backend='warp' needs mujoco-warp=={PINNED_MUJOCO_WARP}: pip install -e '.[warp]'"
        )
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
            raise ImportError(f"mujoco-warp=={PINNED_MUJOCO_WARP} is not installed")
        check_versions(have["mujoco"], have["mujoco-warp"])
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
