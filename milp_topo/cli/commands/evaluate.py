"""Evaluate a given final tree against an instance: cost, moving nodes, movements, budgets, bound.

TREE is a JSON file with "edges" (pairs of node ids) or with "parent" (node ->
parent, root -> null), as `solve --json` writes it.  The tree gets the lower bound
`solve` reports (the same cascade of valid bounds, `bound_source` naming the one
used) and the status by the same rule: `optimal` when the bound meets the tree's
cost (termination completed, optimal_by bound), `feasible` when a gap is left,
`infeasible` when the tree breaks a limit (each violating node is listed with its
hops and budget).
"""

from __future__ import annotations

import argparse
import time

from ...core.bounds.cascade import reported_bound
from ...core.contract.result import Deadline
from ...core.contract.solution import Solution, Status, Termination, settle
from ...core.instance.instance import InstanceError, read_tree
from ...core.tree.evaluate import evaluate
from ._common import (
    add_instance_options,
    add_output_options,
    check_output,
    check_tree_root,
    command_seconds,
    emit,
    format_solution,
    load_instance,
    time_left,
    time_limit_type,
)

NAME = "evaluate"
HELP = "check a given final tree: traffic, moves, budget violations, bound and status"


def configure(p: argparse.ArgumentParser) -> None:
    add_instance_options(p)
    p.add_argument("tree_file", metavar="TREE", help="final tree: JSON with 'edges' or 'parent'")
    p.add_argument("--root", metavar="ID", help="root (default: the instance's root, else the tree file's)")
    p.add_argument("--seed", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument(
        "--time-limit",
        type=time_limit_type,
        metavar="S",
        help="seconds for the whole command; the bounds stop at it with the best so far (default: no limit)",
    )
    add_output_options(p)


def run(args: argparse.Namespace) -> int:
    instance = load_instance(args)
    check_output(args)  # -o against the instance, its side files and the tree files
    edges, tree_root = read_tree(args.tree_file, instance)
    root = args.root if args.root is not None else (instance.root if instance.root is not None else tree_root)
    if root is None:
        raise InstanceError(args.tree_file, "root", "neither the instance nor the tree names a root; pass --root")
    check_tree_root(args.tree_file, tree_root, instance, root, explicit=args.root is not None)
    t0 = time.perf_counter()
    ev = evaluate(instance, edges, root=root)
    # The bound solve's final check reports (the cascade, its gap-only stages aimed at this tree's cost).
    bound = reported_bound(instance, ev.root_index, deadline=Deadline.after(time_left(args)), target=ev.cost)
    unconstrained = float("nan") if bound.unconstrained is None else float(bound.unconstrained)
    info = {"bound_source": bound.source}
    if ev.feasible:  # the status by the solution layer's one rule (optimal when the bound meets the cost)
        sol = settle(
            method=NAME,
            termination=Termination.COMPLETED,
            evaluation=ev,
            bound=bound.value,
            unconstrained_optimum=unconstrained,
            seconds=time.perf_counter() - t0,
            info=info,
        )
    else:  # a tree that breaks a limit is no candidate: the bound is the optimum's, not its own
        sol = Solution(
            method=NAME,
            status=Status.INFEASIBLE,
            termination=Termination.COMPLETED,
            evaluation=ev,
            lower_bound=min(bound.value, ev.cost),
            unconstrained_optimum=unconstrained,
            solve_seconds=time.perf_counter() - t0,
            info=info,
        )
    emit(args, sol.to_dict(), format_solution(sol, total_seconds=command_seconds(args)))
    return 0
