"""The ``rx150`` command line: one subcommand per task (``rx150 --help`` lists them).

``info``, ``baseline``, ``pose``, ``view``, ``train``, ``sweep``, ``evaluate``, ``convert``,
``collect``, ``convert-dataset``; for joint logs ``score``, ``replay``, ``sysid`` and
``excite``; for Interbotix scripts ``run-script``.

Each subcommand imports what it needs when it runs, so ``rx150 --version`` stays instant.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

import rx150_env
from rx150_env.cli import baseline, hardware, learning, logs, robot, scripts
from rx150_env.cli.common import Parser, one_line
from rx150_env.errors import RX150Error

__all__ = ["main"]


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, Callable]]:
    """The ``rx150`` parser and a handler per subcommand (each group module adds its own)."""
    # The docstring's reST markup (``rx150``) is for the API docs, not for the terminal.
    parser = Parser(prog="rx150", description=__doc__.splitlines()[0].replace("``", ""))
    parser.add_argument("--version", action="version", version=f"rx150-env {rx150_env.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    handlers: dict[str, Callable] = {}
    for group in (robot, baseline, learning, logs, scripts, hardware):
        group.add_parsers(sub, handlers)
    _name_nested_commands(sub)
    return parser, handlers


def _name_nested_commands(sub: argparse._SubParsersAction) -> None:
    """A nested group's help (``rx150 hw --help``) names every subcommand it has, whichever
    module added them, instead of a list written once and left behind."""
    for p in sub.choices.values():
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                names = list(action.choices)
                action.help = ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rx150`` console script.

    Every error a user can cause ends as one line, ``rx150 <command>: message``, and exit code
    2; Ctrl-C as one line and 130 (training saves its latest state first).
    """
    parser, handlers = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    prog = f"rx150 {args.command}"
    try:
        return handlers[args.command](args)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except RX150Error as exc:
        from rx150_env.rl.training import TrainingInterrupted

        print(f"{prog}: {one_line(exc)}", file=sys.stderr)
        # Interruptions that kept what was done (training, a collection) exit as Ctrl-C does.
        interrupted = isinstance(exc, TrainingInterrupted) or getattr(exc, "exit_code", 2) == 130
        return 130 if interrupted else 2
    except MemoryError:
        print(f"{prog}: out of memory (an input larger than the limits allow?)", file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        print(f"{prog}: {one_line(exc)}", file=sys.stderr)
        return 2
