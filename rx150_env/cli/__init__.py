"""The ``rx150`` command line: it parses, calls the library and prints, nothing more.

May import every other layer.
"""

from rx150_env.cli.app import main

__all__ = ["main"]
