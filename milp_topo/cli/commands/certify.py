"""Certify an optimum: solve with the MILP and with the native branch-and-bound, compare.

Both trees are re-checked by the evaluator.  The verdict is `certified` (both
proved optimal by their own search, objectives equal within 1e-9 relative),
`disagree` (the results contradict each other: exit status 2, both trees are
shown) or `unproven` (a time limit stopped a method; both bounds are shown, and
the gap to the own bound of the one that did not finish).  --workers 2 (the
default on two or more cores) runs the two methods at once, each in its own
process with all of what is left of --time-limit; --workers 1 runs them one
after the other, half each.  --time-limit bounds the whole command.
"""

from __future__ import annotations

import argparse

from ...core.contract.solution import Solution
from ...errors import OptionError
from ...experiments.certify import Certificate, Verdict, certify
from ...experiments.executors import cores
from ...present.tables import text_table
from ..progress_display import add_progress_options, showing_progress, verbose_options
from ._common import (
    add_instance_options,
    add_output_options,
    add_root_options,
    check_output,
    emit,
    format_solution,
    load_instance,
    time_left,
    time_limit_type,
)

NAME = "certify"
HELP = "check the MILP's optimum against the independent branch-and-bound"
EXIT_DISAGREE = 2


def configure(p: argparse.ArgumentParser) -> None:
    add_instance_options(p)
    add_root_options(p)
    for action in p._actions:  # add_root_options' --workers means roots at once; here, the two methods
        if action.dest == "workers":
            action.help = "1: the two methods one after the other; 2: at once, each in its own process (default 2)"
    p.add_argument(
        "--time-limit",
        type=time_limit_type,
        metavar="S",
        help="seconds for the whole command (each method: all of it with --workers 2, half with --workers 1)",
    )
    add_output_options(p)
    add_progress_options(p)


# Kept back from the limit when the methods run at once: the worker processes' start and the comparison.
_AT_ONCE_RESERVE = 0.05
_AT_ONCE_RESERVE_MAX = 1.0


def run(args: argparse.Namespace) -> int:
    if getattr(args, "scheduler", None) is not None:
        raise OptionError("--scheduler", "certify runs its two methods here (--workers 1 or 2)")
    workers = args.workers if args.workers is not None else min(2, cores())
    instance = load_instance(args)
    check_output(args)  # -o against the instance, its side files and the tree file, before any solve
    left = time_left(args)  # the limit bounds the whole command
    milp_options = verbose_options(args, "milp", {})
    if workers >= 2 and milp_options.get("tee"):
        workers = 1  # HiGHS's log is shown from this process only
    if left is None:
        limit = None
    elif workers >= 2:
        limit = left - min(_AT_ONCE_RESERVE * left, _AT_ONCE_RESERVE_MAX)
    else:
        limit = left / 2
    with showing_progress(args, label="certify", log=bool(milp_options.get("tee"))):
        cert = certify(
            instance, root=args.root, seed=args.seed, time_limit=limit, milp_options=milp_options, workers=workers
        )
    emit(args, cert.to_dict(), format_certificate(cert))
    return EXIT_DISAGREE if cert.verdict == Verdict.DISAGREE else 0


def _tree_text(sol: Solution) -> str:
    parent = sol.evaluation.parent_ids()
    return ", ".join(f"{v}<-{p}" for v, p in parent.items() if p is not None)


def _row(cert: Certificate, name: str, sol: Solution) -> tuple[str, ...]:
    """One method's row: its own proof and bound (what certify rests on) beside the bound it reports."""
    run = cert.runs.get(name)
    own_gap = None if run is None else run.gap(sol.objective)
    return (
        name,
        str(sol.status),
        ("yes" if run.proven else "no") if run is not None else "-",
        f"{sol.objective:.12g}",
        "-" if run is None or run.bound is None else f"{run.bound:.12g}",
        "-" if own_gap is None else f"{100 * own_gap:.4f}%",
        f"{sol.lower_bound:.12g}",
        f"{run.seconds if run is not None else sol.solve_seconds:.3f} s",
    )


def format_certificate(cert: Certificate) -> str:
    """The human report: the verdict, one row per method, and the trees when they disagree."""
    lines = [f"verdict: {cert.verdict}", f"  {cert.reason}"]
    lines += [f"  {line}" for line in cert.proofs_text()]
    if cert.runs:
        lines.append(f"  ({'at once, each in its own process' if cert.workers >= 2 else 'one after the other'})")
    lines.append("")
    header = ("method", "status", "own proof", "objective", "own bound", "own gap", "reported bound", "time")
    body = [_row(cert, name, sol) for name, sol in cert.results.items()]
    lines += text_table(header, body)
    lines.append(
        "own bound: what the method's own search proved; reported bound: its result as `solve` reports it, "
        "the package's shared bounds included (not part of the certificate)"
    )
    if cert.verdict == Verdict.DISAGREE:
        for name, sol in cert.results.items():
            lines += [
                "",
                format_solution(sol, title=f"--- {name}: objective {sol.objective!r}"),
                f"tree (node<-parent): {_tree_text(sol)}",
            ]
    return "\n".join(lines)
