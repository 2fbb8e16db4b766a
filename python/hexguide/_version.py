from __future__ import annotations

from importlib import metadata

try:
    __version__ = metadata.version("hexguide")
except metadata.PackageNotFoundError:  # running from a source tree (PYTHONPATH=python)
    __version__ = "0+source"
