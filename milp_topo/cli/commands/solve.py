"""Solve an instance: choose the final tree of least aggregate traffic within the budgets.

Exact by default (the MILP with HiGHS, relative gap 0).  The status says what
was found (optimal, feasible, infeasible, error), the termination why the method
stopped (proven, completed, time_limit, node_limit, interrupted).  "optimal" is
proven: by the method's search (termination proven), or by a valid lower bound
that meets the tree's cost, whatever the method and however it stopped
(optimal_by bound in the JSON).  A method stopped by --time-limit reports its best
tree with termination time_limit, status feasible (or optimal when a bound meets
it), its lower bound and gap.  Every tree is re-checked by the evaluator before it
is printed.  The time line is the whole command's wall time and the solve's part
of it (total_seconds and solve_seconds in the JSON).
"""

from __future__ import annotations

import argparse
import contextlib

from ...dispatch import solve
from ...registry import METHODS
from ..progress_display import add_progress_options, progress_label, showing_progress, verbose_options
from ._common import (
    add_instance_options,
    add_limit_options,
    add_method_options,
    add_output_options,
    add_root_options,
    apply_limits,
    check_output,
    command_seconds,
    emit,
    format_solution,
    load_instance,
    method_options,
    root_executor,
    time_left,
    time_limit_type,
)

NAME = "solve"
HELP = "find the best feasible final tree (default: exact MILP)"


def configure(p: argparse.ArgumentParser) -> None:
    add_instance_options(p)
    p.add_argument(
        "--method",
        default="milp",
        metavar="M",
        help="solution method, one of "
        + ", ".join(METHODS)
        + " (default milp): "
        + "; ".join(f"{m}: {spec.summary}" for m, spec in METHODS.items()),
    )
    add_root_options(p)
    p.add_argument(
        "--time-limit",
        type=time_limit_type,
        metavar="S",
        help="seconds for the whole command (then: the best tree so far, termination time_limit, its bound and gap)",
    )
    add_method_options(p)
    add_limit_options(p)
    add_output_options(p)
    add_progress_options(p)


def run(args: argparse.Namespace) -> int:
    instance = apply_limits(load_instance(args), args)
    check_output(args)  # -o against the instance, its side files and the tree file, before any solve
    options = verbose_options(args, args.method, method_options(args, args.method))
    with contextlib.ExitStack() as stack:
        label = progress_label("solve", instance, options)
        stack.enter_context(showing_progress(args, label=label, log=bool(options.get("tee"))))
        executor, workers = root_executor(args, stack, instance.n)
        sol = solve(
            instance,
            method=args.method,
            root=args.root,
            seed=args.seed,
            time_limit=time_left(args),
            executor=executor,
            workers=workers,
            **options,
        )
    emit(args, sol.to_dict(), format_solution(sol, total_seconds=command_seconds(args), cutoff=options.get("cutoff")))
    return 0
