"""Shared by the ``rx150`` commands: limits, output paths, progress bars and the parser."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any, NoReturn

from rx150_env.errors import ConfigError

#: Largest --episodes; seeds must fit numpy's 32-bit seed range.
MAX_EPISODES = 100_000

MAX_SEED = 2**32 - 1

TRUST_PICKLE_HELP = (
    "load a legacy vecnormalize.pkl: a pickle can run arbitrary code when loaded, so only "
    "for runs you made yourself (or convert them once with rx150 convert)"
)


QUIET_HELP = "no progress on stderr (shown only when stderr is a terminal anyway)"


def show_progress(args: Any) -> bool:
    """The one rule for progress output: on stderr, when it is a terminal, unless ``--quiet``
    (``--json`` output stays on stdout either way)."""
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty and isatty()) and not getattr(args, "quiet", False)


def progress(iterable: Iterable[Any], total: int, desc: str, enabled: bool) -> Iterable[Any]:
    """``iterable`` with a tqdm bar on stderr when ``enabled`` (``show_progress``)."""
    if not enabled:
        return iterable
    try:
        from tqdm import tqdm
    except ImportError:
        return iterable
    # position 0 and leave: a bar another (unclosed) bar is alive beside would otherwise
    # take position 1 and be wiped when it closes, final count included.
    return tqdm(iterable, total=total, desc=desc, file=sys.stderr, position=0, leave=True)


def out_folder(path: str) -> Path:
    """An output folder: created if missing; an existing file is refused."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {path!r} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    return out


def out_file(path: str) -> Path:
    """An output file: its folder must exist, and it must not be a folder itself."""
    out = Path(path)
    if out.is_dir():
        raise ConfigError(f"--out {path!r} is a folder, not a file name")
    if not out.parent.is_dir():
        raise ConfigError(f"--out {path!r}: the folder {str(out.parent)!r} does not exist")
    return out


class Parser(argparse.ArgumentParser):
    """Usage errors as one line, ``rx150 <command>: message``, exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
