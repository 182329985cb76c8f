"""The ``milp-topo`` command line: one sub-command per module of :mod:`milp_topo.cli.commands`.

Every bad input ends in one ``milp-topo: error: ...`` line on stderr and exit
status 2, never a traceback.

Only the chosen command's module is imported (``--help`` and ``--version`` import
none), so that start-up stays fast: each module names itself with ``NAME``,
``HELP`` and builds its own parser in ``configure``.  A new
command is a new module in :mod:`milp_topo.cli.commands` plus one line in
:data:`COMMANDS` (a module missing from the table is still found, at the price
of importing every command for the top-level help).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import time
from collections.abc import Sequence

from .. import __version__
from ..errors import MilpTopoError, SolverBug
from . import commands
from .outputs import write_stdout
from .short_help import add_help_options

__all__ = ["main", "build_parser", "COMMANDS"]

EXIT_BAD_INPUT = 2
EXIT_SOLVER_BUG = 3

#: name -> (module under milp_topo.cli.commands, one-line help), in the order of --help.
COMMANDS: dict[str, tuple[str, str]] = {
    "solve": ("solve", "find the best feasible final tree (default: exact MILP)"),
    "evaluate": ("evaluate", "check a given final tree: traffic, moves, limit violations"),
    "certify": ("certify", "check the MILP's optimum against the independent branch-and-bound"),
    "plan": ("plan", "the reconfiguration plan: messages and the checked hop schedule"),
    "pareto": ("pareto", "the exact trade-off of aggregate traffic against the team's total hops"),
    "mission": ("mission", "plan a mission of phases with energy that carries over (myopic ... exact)"),
    "generate": ("generate", "write a seeded instance file with a chosen traffic pattern"),
    "experiment": ("experiment", "run the paper's experiments (or a sweep) into a results file"),
    "report": ("report", "figures and a Markdown summary from results files"),
}


def _available() -> dict[str, tuple[str, str]]:
    """The table, less modules this installation lacks, plus command modules it does not list."""
    present = {info.name for info in pkgutil.iter_modules(commands.__path__) if not info.name.startswith("_")}
    table = {name: entry for name, entry in COMMANDS.items() if entry[0] in present}
    listed = {module for module, _ in table.values()}
    for module_name in sorted(present - listed):
        module = _load(module_name)
        table[module.NAME] = (module_name, module.HELP)
    return table


def _load(module_name: str):
    return importlib.import_module(f"{commands.__name__}.{module_name}")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``milp-topo solve: error: ... (see --help)``, exit status 2."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; with ``command``, that sub-command's options are configured (else every one's)."""
    parser = _Parser(
        prog="milp-topo",
        description=(
            "Plan the communication tree of a robot team: minimise aggregate traffic when each "
            "robot may move a limited number of hops and the network stays connected."
        ),
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (module_name, help_text) in _available().items():
        if command is not None and name != command:
            sub.add_parser(name, help=help_text, add_help=False)
            continue
        module = _load(module_name)
        p = sub.add_parser(
            name,
            help=help_text,
            description=module.__doc__,
            formatter_class=argparse.RawDescriptionHelpFormatter,
            add_help=False,
        )
        add_help_options(p)  # -h: one screen (usage, main options); --help: every option
        module.configure(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``milp-topo`` and ``python -m milp_topo``."""
    started = time.perf_counter()
    argv = list(sys.argv[1:] if argv is None else argv)
    chosen = next((a for a in argv if not a.startswith("-")), None)
    table = _available()
    parser = build_parser(chosen if chosen in table else "")
    args = parser.parse_args(argv)
    args.started = started  # --time-limit and total_seconds count from here
    if not getattr(args, "_run", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        code = int(args._run(args) or 0)
        write_stdout("")  # flush: a full device is one line here, not a traceback at exit
        return code
    except MilpTopoError as exc:
        print(f"milp-topo: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("milp-topo: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:  # the machine's, not ours (a name too long, a vanished folder): one line
        name = f" {str(exc.filename)[:80]!r}" if getattr(exc, "filename", None) else ""
        print(f"milp-topo: error:{name} {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SolverBug as exc:  # a solver contradicting the evaluator: never expected
        print(f"milp-topo: internal check failed: {exc}", file=sys.stderr)
        return EXIT_SOLVER_BUG


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
