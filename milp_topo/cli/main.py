"""The ``milp-topo`` command line: one sub-command per module of :mod:`milp_topo.cli.commands`.

Every bad input ends in one ``milp-topo: error: ...`` line on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from .. import __version__
from ..errors import MilpTopoError, SolverBug
from . import commands

__all__ = ["main", "build_parser"]

EXIT_BAD_INPUT = 2
EXIT_SOLVER_BUG = 3


def _command_modules():
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        if not info.name.startswith("_"):
            yield importlib.import_module(f"{commands.__name__}.{info.name}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every installed sub-command."""
    parser = argparse.ArgumentParser(
        prog="milp-topo",
        description=(
            "Plan the communication tree of a robot team: minimise aggregate traffic when each "
            "robot may move a limited number of hops and the network stays connected."
        ),
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = sorted(_command_modules(), key=lambda m: getattr(m, "ORDER", 50))
    for module in modules:
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.__doc__)
        module.configure(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``milp-topo`` and ``python -m milp_topo``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return int(args._run(args) or 0)
    except MilpTopoError as exc:
        print(f"milp-topo: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("milp-topo: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except SolverBug as exc:  # a solver contradicting the evaluator: never expected
        print(f"milp-topo: internal check failed: {exc}", file=sys.stderr)
        return EXIT_SOLVER_BUG


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
