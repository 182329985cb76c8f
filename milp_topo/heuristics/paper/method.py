"""Methods ``greedy`` and ``paper-bnb``: the paper's algorithms behind the method contract.

Both run on :attr:`~milp_topo.core.instance.instance.Instance.normalized` (largest
requirement 1), so their tie and pruning tolerances are relative to the data and
the tree is the same in every unit; objectives are scaled back.  Under
``PROBLEM.md`` section 9's limits a tree that still breaks one (or none at all)
is repaired (:func:`~milp_topo.heuristics.repair.repair`), else the initial tree
is tried (repaired if need be); if nothing meets the limits the result has no
tree and says why.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...core.contract.result import Deadline, RawResult, Termination
from ...core.instance.instance import Instance
from ...core.tree.state import TreeState
from ..repair import feasible_or_repaired
from .branch_and_bound import paper_branch_and_bound
from .greedy import greedy_tree
from .greedy_trace import GreedyTrace

__all__ = ["solve_greedy", "solve_paper_bnb"]


def solve_greedy(instance: Instance, root: int, *, deadline: Deadline, seed: int | None = None) -> RawResult:
    """Method ``greedy``: Algorithms 2, 5 and 4.

    Polynomial (``O(n^3)``); past the deadline the nodes not yet attached keep
    their place below ``G'`` (termination ``time_limit``);
    ``seed`` is unused (the greedy is deterministic).  Status ``feasible``: a
    heuristic proves nothing.  ``info`` carries ``moving_sets`` (``A_M``, ``P_M``,
    ``G_prime``) and ``greedy`` (work counts, and ``fallback`` when a limit
    forced a repair).

    Examples
    --------
    >>> from milp_topo import read_instance, solve
    >>> sol = solve(read_instance("instances/paper_example.json"), method="greedy")
    >>> sol.status, round(sol.objective, 6), sol.info["moving_sets"]["A_M"]
    (<Status.FEASIBLE: 'feasible'>, 2.15, ['D', 'E'])
    """
    work = instance.normalized
    # In a team budget sweep the greedy resumes from the steps of the last budget's run.
    sweep = instance.memo.sweep
    trace = None if sweep is None else sweep.setdefault("greedy", GreedyTrace())
    res = greedy_tree(work, root, deadline=deadline, trace=trace)
    ids = instance.nodes
    done = Termination.TIME_LIMIT if res.timed_out else Termination.COMPLETED
    info: dict[str, Any] = {
        "moving_sets": res.sets.to_dict(instance),
        "greedy": {
            "cost_evaluations": res.cost_evaluations,
            "feasible_pairs": res.feasible_pairs,
            "attachments": [[ids[u], ids[v]] for u, v in res.attach_order],
        },
    }
    if not instance.has_limits:
        return RawResult(parent=res.parent, termination=done, objective=res.cost * instance.flow_scale, info=info)
    why = res.blocked or "its tree breaks a limit"
    return _within_limits(instance, root, res.parent, res.cost, "greedy", why, info, done)


def solve_paper_bnb(
    instance: Instance, root: int, *, deadline: Deadline, seed: int | None = None, bound: str = "paper"
) -> RawResult:
    """Method ``paper-bnb``: Algorithms 2, 3 and 4 (option ``bound``: paper or corrected).

    Never reports ``optimal`` by itself: its search space is smaller than the
    problem's, and with the paper's bound it may miss even that space's optimum.
    A finished search ends ``completed``, one stopped by the deadline
    ``time_limit``; the lower bound is the Gomory-Hu value (neither bound of
    Algorithm 3 bounds the whole problem).  ``info`` carries ``moving_sets`` and
    ``paper_bnb`` (bound, whether the search finished, whether the result is exact
    over the search space, counts).

    Examples
    --------
    >>> from milp_topo import read_instance, solve
    >>> sol = solve(read_instance("instances/paper_example.json"), method="paper-bnb")
    >>> sol.termination, round(sol.objective, 6), sol.info["paper_bnb"]["exact_in_search_space"]
    (<Termination.COMPLETED: 'completed'>, 1.85, False)
    """
    work = instance.normalized
    res = paper_branch_and_bound(work, root, bound=bound, deadline=deadline)
    if res.exact_in_search_space:
        note = (
            "search finished with the corrected (valid) bound: optimal over Algorithm 3's search space "
            "(G' kept, A_M below it, P_M by Algorithm 4), which is smaller than the problem's"
        )
    elif res.complete:
        note = (
            "search finished, but the paper's bound counts flows between unplaced nodes twice and is not "
            "a valid lower bound: the result may miss even the best tree of the search space"
        )
    else:
        note = "stopped by the time limit: the best tree found so far"
    info: dict[str, Any] = {
        "moving_sets": res.sets.to_dict(instance),
        "paper_bnb": {
            "bound": res.bound,
            "search_complete": res.complete,
            "exact_in_search_space": res.exact_in_search_space,
            "permutations": res.permutations,
            "placements": res.placements,
            "pruned_by_bound": res.pruned,
            "over_budget": res.infeasible,
            "leaves": res.leaves,
            "improvements": res.improvements,
            "note": note if res.note is None else f"{res.note}; {note}",
        },
    }
    termination = Termination.COMPLETED if res.complete else Termination.TIME_LIMIT
    if res.parent is not None:
        return RawResult(
            parent=res.parent, termination=termination, objective=res.cost * instance.flow_scale, info=info
        )
    why = res.note or "neither a leaf of the search nor the initial tree meets the limits"
    return _within_limits(instance, root, None, None, "paper-bnb", why, info, termination)


def _within_limits(
    instance: Instance,
    root: int,
    parent: np.ndarray | None,
    cost: float | None,
    method: str,
    why: str,
    info: dict[str, Any],
    termination: Termination,
) -> RawResult:
    """The method's tree if it meets every limit, else a repair of it or of ``Gi``, else no tree."""
    work = instance.normalized
    if parent is not None and TreeState(work, parent).feasible:
        return RawResult(parent=parent, termination=termination, objective=cost * instance.flow_scale, info=info)
    for name, tree in (("repaired", parent), ("initial_repaired", instance.initial_parent(root))):
        fixed = feasible_or_repaired(instance, tree)
        if fixed is not None:
            info[method.replace("-", "_")]["fallback"] = {"tree": name, "why": why}
            return RawResult(parent=fixed, termination=termination, info=info)
    reason = (
        f"{method} found no tree meeting the degree limits and the team budget: {why}, "
        "and neither its tree nor the initial tree could be repaired"
    )
    return RawResult(parent=None, termination=termination, info=info, reason=reason)
