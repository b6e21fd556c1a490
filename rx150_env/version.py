"""The installed package's version string, for the files the package writes.

A module of its own, below every layer, so that a layer that stamps its output with the
version (``twin.excite``'s scripts, the datasets' metadata) does not import the package face
(``rx150_env/__init__``, which registers the Gymnasium ids through the registry, a layer above).
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__ = version("rx150-env")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0.0.0+unknown"
