"""Methods ``greedy`` and ``paper-bnb``: the paper's algorithms behind the method contract."""

from __future__ import annotations

from ...core.instance import Instance
from ...core.result import Deadline, RawResult, Termination
from .algorithms import greedy_tree, paper_branch_and_bound

__all__ = ["solve_greedy", "solve_paper_bnb"]


def solve_greedy(instance: Instance, root: int, *, deadline: Deadline, seed: int | None = None) -> RawResult:
    """Method ``greedy``: Algorithms 2, 5 and 4.

    Polynomial, so it always runs to completion (``deadline`` is not needed);
    ``seed`` is unused (the greedy is deterministic).  Status ``feasible``: a
    heuristic proves nothing.  ``info`` carries ``moving_sets`` (``A_M``, ``P_M``,
    ``G_prime``) and ``greedy`` (work counts).

    Examples
    --------
    >>> from milp_topo import read_instance, solve
    >>> sol = solve(read_instance("instances/paper_example.json"), method="greedy")
    >>> sol.status, round(sol.objective, 6), sol.info["moving_sets"]["A_M"]
    (<Status.FEASIBLE: 'feasible'>, 2.15, ['D', 'E'])
    """
    res = greedy_tree(instance, root)
    ids = instance.nodes
    info = {
        "moving_sets": res.sets.to_dict(instance),
        "greedy": {
            "cost_evaluations": res.cost_evaluations,
            "feasible_pairs": res.feasible_pairs,
            "attachments": [[ids[u], ids[v]] for u, v in res.attach_order],
        },
    }
    return RawResult(parent=res.parent, termination=Termination.COMPLETED, objective=res.cost, info=info)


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
    >>> sol.status, round(sol.objective, 6), sol.info["paper_bnb"]["exact_in_search_space"]
    (<Status.FEASIBLE: 'feasible'>, 1.85, False)
    """
    res = paper_branch_and_bound(instance, root, bound=bound, time_limit=deadline.remaining())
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
    info = {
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
            "note": note,
        },
    }
    return RawResult(
        parent=res.parent,
        termination=Termination.COMPLETED if res.complete else Termination.TIME_LIMIT,
        objective=res.cost,
        info=info,
    )
