"""Algorithm 3 of the paper: depth-first branch-and-bound over the permutations of ``A_M``.

Two bounds: the paper's as written (not a valid lower bound, see
:func:`paper_branch_and_bound`) and the corrected one.

References
----------
.. [1] Navaravong et al., Algorithm 3, section IV-A, eq. 9.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ...core.contract.result import NEVER, Deadline, TimeUp
from ...core.instance.instance import Instance
from ...core.tree.evaluate import traffic
from ...core.tree.state import TreeState
from ...errors import OptionError
from .passive import reposition_passive
from .selection import MovingSets, select_moving_nodes
from .working import WorkingTree, improves, limit_mask, traffic_within

__all__ = ["BOUNDS", "BranchAndBoundResult", "paper_branch_and_bound"]

#: Algorithm 3's bounds, as written in the paper or the corrected valid one.
BOUNDS = ("paper", "corrected")


@dataclass(frozen=True, eq=False)
class BranchAndBoundResult:
    """Algorithm 3's best tree and its search counts.

    Attributes
    ----------
    parent : numpy.ndarray or None
        The best tree found (``Gi`` if no leaf beat it), with ``P_M`` placed by
        Algorithm 4; ``None`` if neither a leaf nor ``Gi`` meets ``PROBLEM.md``
        section 9's limits.
    cost : float
        Its aggregate traffic (``inf`` without a tree).
    sets : MovingSets
    bound : str
        ``"paper"`` or ``"corrected"``.
    complete : bool
        False if the time limit stopped the search.
    permutations, placements, pruned, infeasible, leaves, improvements : int
        Permutations entered, attachments tried, attachments cut by the bound,
        attachments over budget, complete placements reached, incumbent updates.
    """

    parent: np.ndarray
    cost: float
    sets: MovingSets
    bound: str
    complete: bool
    permutations: int
    placements: int
    pruned: int
    infeasible: int
    leaves: int
    improvements: int
    note: str | None = None

    @property
    def exact_in_search_space(self) -> bool:
        """True iff the result is the optimum over Algorithm 3's own search space.

        That holds only for a finished search with the corrected (valid) bound;
        it is never the optimum of ``PROBLEM.md`` section 4, whose space is larger.
        """
        return self.complete and self.bound == "corrected"


def paper_branch_and_bound(
    instance: Instance, root: int, *, bound: str = "paper", deadline: Deadline = NEVER
) -> BranchAndBoundResult:
    """Algorithm 3: depth-first branch-and-bound over the permutations of ``A_M``.

    For each permutation ``p`` of ``A_M`` (lexicographic in node index), ``p[1]``,
    ``p[2]``, ... are attached in turn below every node already in the working
    tree (``G'`` plus the nodes placed so far, by increasing index).  An
    attachment over the node's budget (anchor = nearest ``G'`` ancestor) is
    skipped, and so is one whose bound ``B_L`` is not below the incumbent
    ``T_min`` (the pseudocode's ``break`` read as "skip this candidate"; the bound
    is re-checked before each child, as the pseudocode does, since ``T_min`` may
    have dropped meanwhile).  ``T_min`` starts at ``T(Gi)`` with ``Gi`` as the
    incumbent; a complete placement replaces it when strictly cheaper.  The best
    tree then gets its passive nodes from Algorithm 4.

    .. warning::
       The paper's bound, ``B_L = T(G'_k) + sum_{j > k} sum_v (f(p[j], v) +
       f(v, p[j]))`` ("placed traffic plus the sum of remaining flows"), is **not a
       valid lower bound**: a flow between two unplaced nodes is counted twice,
       although it can cost a single hop.  It can prune the branch that holds the
       best tree of the search space (``models/paper_algorithms.md`` gives a small
       counterexample), so with ``bound="paper"`` the search is a heuristic even
       when it finishes.  ``bound="corrected"`` subtracts the flows among the
       unplaced nodes once, giving a valid bound: a finished search then returns
       the optimum over its own search space (``G'`` kept, ``A_M`` below it with
       ``G'`` anchors, ``P_M`` by Algorithm 4, or ``Gi``), which is still not the
       optimum of ``PROBLEM.md`` section 4.

    Past the paper (``PROBLEM.md`` section 9): an attachment must also leave
    the parent a free link under its degree limit and keep the ``G'``-anchored
    team total within the team budget (an upper bound on the evaluator's, fact
    4); a leaf counts only if, with ``P_M`` placed by Algorithm 4 under the
    limits, the evaluator's tree state meets every limit; ``Gi`` is the first
    incumbent only if it meets them.  Without these limits the search is
    exactly the paper's.  Comparisons are relative to ``T_min``, so call it on
    :attr:`~milp_topo.core.instance.instance.Instance.normalized` flows for the same
    tree in every unit.

    The worst case visits ``((n - 1)!)^2`` attachments (eq. 9): exponential, so
    honour ``deadline``.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    bound : {"paper", "corrected"}
        Which bound prunes.
    deadline : Deadline
        On expiry the incumbent is returned with ``complete=False`` (default: never).

    Returns
    -------
    BranchAndBoundResult

    Raises
    ------
    InstanceError
        If ``bound`` is not one of :data:`BOUNDS`.

    References
    ----------
    .. [1] Navaravong et al., Algorithm 3, section IV-A, eq. 9.

    Examples
    --------
    >>> from milp_topo import read_instance
    >>> inst = read_instance("instances/paper_example.json")
    >>> res = paper_branch_and_bound(inst, inst.root_index(), bound="corrected")
    >>> round(res.cost, 6), res.complete, res.exact_in_search_space
    (1.85, True, True)
    """
    if bound not in BOUNDS:
        raise OptionError("bound", f"expected one of {', '.join(BOUNDS)}, got {bound!r}")
    sets = select_moving_nodes(instance, root)
    tree = WorkingTree(instance, sets)
    S = instance.sym_flows
    tf = instance.total_flow
    caps = instance.budget_caps()
    gi_parent = sets.initial_parent
    base_cost = traffic_within(instance, np.asarray(tree.members), tree.dist)
    limited = instance.has_limits
    gi_ok = not limited or TreeState(instance, gi_parent, initial_parent=gi_parent).feasible
    state = {
        "t_min": traffic(instance, gi_parent) if gi_ok else np.inf,
        "best": None,
        "placements": 0,
        "pruned": 0,
        "infeasible": 0,
        "leaves": 0,
        "improvements": 0,
    }
    k_total = len(sets.active)

    def remaining_flow(perm: tuple[int, ...]) -> list[float]:
        """``rf[k]``: the bound's term for the nodes after position ``k`` of ``perm``.

        Paper: ``sum_{j > k} tf(p[j])`` (a flow between two of them counted twice).
        Corrected: minus ``S`` over the pairs among them (each counted once).
        """
        tail_flow = [0.0] * (k_total + 1)
        tail_pairs = [0.0] * (k_total + 1)
        for j in range(k_total - 1, -1, -1):
            x = perm[j]
            later = list(perm[j + 1 :])
            tail_flow[j] = tail_flow[j + 1] + float(tf[x])
            tail_pairs[j] = tail_pairs[j + 1] + (float(S[x, later].sum()) if later else 0.0)
        if bound == "corrected":
            return [tail_flow[k + 1] - tail_pairs[k + 1] for k in range(k_total)]
        return [tail_flow[k + 1] for k in range(k_total)]

    def dfs(perm: tuple[int, ...], rf: list[float], k: int, cost: float, parent_bound: float) -> None:
        x = perm[k]
        members = list(tree.members)
        m = np.asarray(members)
        add = tree.dist[np.ix_(m, m)] @ S[x, m] + S[x, m].sum()
        move = tree.movement(instance, x)
        ok = limit_mask(instance, tree, np.array([x]), move[None, :])[0] if limited else None
        for i in np.argsort(m, kind="stable"):
            if k > 0 and not improves(parent_bound, state["t_min"]):
                return
            state["placements"] += 1
            if deadline.limited and state["placements"] % 128 == 0 and deadline.expired():
                raise TimeUp
            if move[i] > caps[x] or (limited and not ok[i]):
                state["infeasible"] += 1
                continue
            t = cost + float(add[i])
            if k == k_total - 1:
                state["leaves"] += 1
                if improves(t, state["t_min"]):
                    tree.attach(x, int(m[i]), int(move[i]))
                    best = tree.parent.copy()
                    best[sets.root] = -1
                    tree.detach_last()
                    if limited:
                        best = _complete_within_limits(instance, sets, best)
                        if best is None:
                            continue
                    state["best"], state["t_min"] = best, t
                    state["improvements"] += 1
                continue
            b = t + rf[k]
            if not improves(b, state["t_min"]):
                state["pruned"] += 1
                continue
            tree.attach(x, int(m[i]), int(move[i]))
            dfs(perm, rf, k + 1, t, b)
            tree.detach_last()

    permutations = 0
    complete = True
    note = None
    over = tree.gprime_breaks_degree(instance)
    if over is not None:
        # G' is kept by every tree of the space: none meets the degree limit.
        note = f"G' alone gives {instance.nodes[over]!r} more links than its degree limit"
    elif k_total == 0:
        # One empty permutation: its only leaf is G' itself, which is Gi (P_M is empty).
        permutations, state["leaves"] = 1, 1
    else:
        try:
            for perm in itertools.permutations(sets.active):
                if deadline.expired():
                    raise TimeUp
                permutations += 1
                dfs(perm, remaining_flow(perm), 0, base_cost, np.inf)
        except TimeUp:
            complete = False
    if state["best"] is None:
        parent = gi_parent.copy() if gi_ok else None
    elif limited:
        parent = state["best"]  # P_M already placed under the limits
    else:
        parent = reposition_passive(instance, sets, state["best"])
    return BranchAndBoundResult(
        parent=parent,
        cost=float(state["t_min"]),
        sets=sets,
        bound=bound,
        complete=complete,
        permutations=permutations,
        placements=state["placements"],
        pruned=state["pruned"],
        infeasible=state["infeasible"],
        leaves=state["leaves"],
        improvements=state["improvements"],
        note=note,
    )


def _complete_within_limits(instance: Instance, sets: MovingSets, parent: np.ndarray) -> np.ndarray | None:
    """``P_M`` placed by Algorithm 4 under the limits, if the whole tree then meets every limit."""
    full = reposition_passive(instance, sets, parent)
    if full is None or not TreeState(instance, full, initial_parent=sets.initial_parent).feasible:
        return None
    return full
