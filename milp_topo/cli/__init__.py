"""The ``milp-topo`` command line: one module per command in :mod:`.commands`."""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
