"""The ``pus6`` command line (also ``python -m pus6``); see :mod:`pus6.cli.main`."""

from .main import build_parser, main

__all__ = ["main", "build_parser"]
