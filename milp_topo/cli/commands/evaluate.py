"""Evaluate a given final tree against an instance: cost, moving nodes, movements, budgets, bound.

TREE is a JSON file with "edges" (pairs of node ids) or with "parent" (node ->
parent, root -> null), as `solve --json` writes it.  The tree gets the lower bound
`solve` reports (the same cascade of valid bounds, `bound_source` naming the one
used) and the status by the same rule: `optimal` when the bound meets the tree's
cost (termination completed, optimal_by bound), `feasible` when a gap is left,
`infeasible` when the tree breaks a limit (each violating node is listed with its
hops and budget).

evaluate computes bounds; it runs no search.  A tree that `solve` proved optimal
by its search (the MILP, the branch-and-bound) may be left with a gap here, when
no bound of the cascade reaches its cost: the report then says so in a `note`
(and names the proof the tree file claims, for `solve --json` output), and
`milp-topo solve FILE` or `milp-topo certify FILE` proves it again.
"""

from __future__ import annotations

import argparse
import contextlib
import time

from ...core.bounds.cascade import reported_bound
from ...core.contract.result import Deadline
from ...core.contract.solution import Solution, Status, Termination, settle
from ...core.instance.files import load_json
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
    note = _why_not_proven(sol, args.tree_file)
    if note:
        sol.info["note"] = note
    extra = [("note", note)] if note else []
    emit(args, sol.to_dict(), format_solution(sol, total_seconds=command_seconds(args), extra_rows=extra))
    return 0


def _why_not_proven(sol: Solution, tree_file: str) -> str | None:
    """Why a feasible tree with a gap is not called optimal here, and what would prove it (``None`` otherwise).

    A tree file written by ``solve --json`` says how it was proven; a search's
    proof (termination ``proven``) is not a bound, and evaluate does not run one.
    """
    if sol.status != Status.FEASIBLE:
        return None
    gap = f"the valid bounds evaluate computes leave a gap of {100 * sol.gap:.2f}%"
    claim = ""
    with contextlib.suppress(Exception):  # the tree file was read already; its claims are only a hint
        doc = load_json(tree_file, "tree")
        if isinstance(doc, dict) and doc.get("status") == "optimal" and doc.get("termination") == "proven":
            claim = f"the tree file says optimal, proven by the search of {doc.get('method', 'a method')}; "
    return (
        f"{claim}{gap} (evaluate runs no search: `milp-topo solve` or `milp-topo certify` on this instance "
        "proves a tree optimal by search)"
    )
