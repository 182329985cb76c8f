"""Algorithm 5 of the paper: the greedy, with incremental cost evaluation (``O(n^3)``).

References
----------
.. [1] Navaravong et al., Algorithm 5, eq. 8, eq. 10.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.contract.result import NEVER, Deadline
from ...core.instance.instance import Instance
from ...core.tree.evaluate import traffic
from .greedy_sums import CandidateSums
from .greedy_trace import GreedyState, GreedyTrace
from .passive import reposition_passive
from .selection import MovingSets, select_moving_nodes
from .working import RTOL, WorkingTree, limit_mask, traffic_within

__all__ = ["GreedyResult", "greedy_tree"]


@dataclass(frozen=True, eq=False)
class GreedyResult:
    """Algorithm 5's tree and its work counts.

    Attributes
    ----------
    parent : numpy.ndarray
        The final tree (``A_M`` attached greedily, then ``P_M`` by Algorithm 4).
    cost : float
        Its aggregate traffic, from the incremental sums (evaluated in full when
        :attr:`blocked`).
    sets : MovingSets
    attach_order : tuple of tuple of int
        The ``(node, parent)`` attachments in the order made.
    cost_evaluations : int
        ``(node, parent)`` pairs whose traffic was evaluated: ``|unplaced| x
        |tree|`` per step, as the paper counts; ``sum_{i=1}^{n-1} i (n - i)``
        (eq. 10) when every non-root node is in ``A_M``.
    feasible_pairs : int
        How many of those pairs were within the node's budget (and the limits).
    blocked : str, optional
        Why ``PROBLEM.md`` section 9's limits stopped the greedy; then the
        remaining ``A_M`` nodes hang below their nearest ``G'`` ancestors and
        ``P_M`` is placed without the limits, so :attr:`parent` may break them.
    timed_out : bool
        The deadline stopped the attachments; the rest hang below ``G'`` as in ``Gi``.
    """

    parent: np.ndarray
    cost: float
    sets: MovingSets
    attach_order: tuple[tuple[int, int], ...]
    cost_evaluations: int
    feasible_pairs: int
    blocked: str | None = None
    timed_out: bool = False  # the deadline stopped the attachments; the rest hang below G' as in Gi


def greedy_tree(
    instance: Instance, root: int, *, deadline: Deadline = NEVER, trace: GreedyTrace | None = None
) -> GreedyResult:
    """Algorithm 5 (greedy) with Algorithms 2 and 4, in ``O(n^3)`` time.

    Starting from ``G'``, each step evaluates every unplaced ``A_M`` node ``u``
    below every node ``v`` of the working tree and makes the attachment of least
    aggregate traffic among those within ``u``'s budget (eq. 8; anchor = nearest
    ``G'`` ancestor; ties go to the lowest ``u``, then the lowest ``v``).  The
    traffic counts the flows among the nodes in the working tree.

    Attaching a leaf ``u`` below ``v`` adds only ``u``'s flows:
    ``T(G + u@v) = T(G) + sum_{w in G} S(u, w) (d_G(v, w) + 1)``.  The sums
    ``C[u, v] = sum_{w in G} S(u, w) d_G(v, w)`` are kept for every unplaced ``u``
    and updated in ``O(n)`` per ``u`` when a node joins, so each step costs
    ``O(n^2)`` and the whole greedy ``O(n^3)`` (eq. 10's
    ``sum_{i=1}^{n-1} i (n - i)`` evaluations, each ``O(1)``).

    A feasible attachment always exists: an unplaced ``u`` below its nearest
    ``G'`` ancestor ``g`` moves ``d_Gi(u, g) - 1`` hops, within budget by
    Algorithm 2.

    Past the paper (``PROBLEM.md`` section 9): with degree limits an attachment
    needs a free link at the parent, and with a team budget the ``G'``-anchored
    hops so far plus the new node's must fit (they bound the evaluator's
    movements from above, fact 4).  Then the greedy may run out of feasible
    attachments (:attr:`GreedyResult.blocked`).  With neither limit set the
    greedy is exactly the paper's.

    Ties are compared relative to the traffic (``RTOL``), so call it on
    :attr:`~milp_topo.core.instance.instance.Instance.normalized` flows for the same
    tree in every unit.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    deadline : Deadline
        Default never.  Checked before every attachment (one costs ``O(n^2)``, ``n`` of them): once
        it passes, the ``A_M`` nodes not yet attached hang below their nearest
        ``G'`` ancestors (always within their budgets, Algorithm 2) and
        :attr:`GreedyResult.timed_out` is set.
    trace : GreedyTrace, optional
        The steps of an earlier run on the same instance at a team budget at
        least this one's (a team budget sweep): the steps that fit this budget
        are taken from it, not made again (the same result, proven in
        :mod:`~milp_topo.heuristics.paper.greedy_trace`), and this run's steps are
        kept in it for the next.  A trace of another instance or root, or of a
        smaller budget, is started again.

    Returns
    -------
    GreedyResult

    References
    ----------
    .. [1] Navaravong et al., Algorithm 5, eq. 8, eq. 10.

    Examples
    --------
    >>> from milp_topo import read_instance
    >>> inst = read_instance("instances/paper_example.json")
    >>> res = greedy_tree(inst, inst.root_index())
    >>> round(res.cost, 6), res.cost_evaluations  # the optimum is 1.85: E grabs F first
    (2.15, 13)
    """
    state, timed_out = _start(instance, root, deadline, trace)
    sets, tree, sums = state.sets, state.tree, state.sums
    unplaced, attach_order = state.unplaced, state.attach_order
    gi = instance.gi_distances
    limited = instance.has_limits
    team = instance.max_total_hops
    masks = limited or trace is not None  # the per-step masks need the kept movements
    blocked = None
    while unplaced and not timed_out:
        if deadline.expired():
            timed_out = True
            break
        if trace is not None:
            trace.save(state)
        members = np.asarray(tree.members)
        ok = None
        if masks:  # the pairs within the budget (finite sums), then the limits
            move = sums.move_block()
            ok = np.isfinite(sums.block())
            if limited:
                ok &= limit_mask(instance, tree, sums.rows, move, team=False)
            if trace is not None:  # the pairs allowed but for the team budget, by movement (at most m)
                allowed = np.cumsum(np.bincount(move[ok], minlength=1))
            if team is not None:
                ok &= tree.hops + move <= team
            feasible = int(ok.sum())
        else:
            feasible = sums.pairs_ok
        state.evaluations += sums.k * sums.m
        state.feasible_pairs += feasible
        row_min, best = sums.least(ok)
        if not np.isfinite(best):
            if not limited:  # impossible by Algorithm 2 (see the docstring)
                raise AssertionError("greedy: no feasible attachment left")
            ids = ", ".join(repr(instance.nodes[x]) for x in sorted(unplaced))
            blocked = f"the degree limits or the team budget leave no feasible attachment for {ids}"
            break
        # Among the ties, the first as the pseudocode loops: u by index, then v by index
        # (only the rows that reach the threshold are summed, and their few tied pairs ordered).
        cand, tied = sums.ties(row_min, best + RTOL * abs(state.cost + best), ok)
        iu, iv = _first_in_loop_order(tied, sums.rows[cand], members)
        i = int(cand[iu])
        u, v = int(sums.rows[i]), int(members[iv])
        if masks:
            moved = int(move[i, iv])
        else:
            a = int(tree.gprime_anchor[v])
            moved = int(gi[u, a] + tree.depth[v] - tree.depth[a] - 1)
        hops_before = tree.hops
        state.cost += sums.value(i, iv)
        tree.attach(u, v, moved)
        attach_order.append((u, v))
        unplaced.remove(u)
        a = int(tree.gprime_anchor[u])
        sums.attach(instance, u, iv, tree.dist[u, members], a, int(tree.depth[u] - tree.depth[a] - 1))
        if trace is not None:
            trace.record(u, v, moved, hops_before, state, allowed)
    if trace is not None:
        trace.finish(tree)
    cost = state.cost
    par = tree.parent.copy()
    par[sets.root] = -1
    for u in unplaced:  # only when the limits blocked or time ran out: below the nearest G' ancestor
        g = int(sets.initial_parent[u])
        while not sets.kept[g]:
            g = int(sets.initial_parent[g])
        par[u] = g
    placed = reposition_passive(instance, sets, par) if blocked is None else None
    if placed is None:
        if blocked is None:
            blocked = "the degree limits or the team budget leave a passive moving node no place"
        placed = reposition_passive(instance, sets, par, limits=False)
    par = placed
    return GreedyResult(
        parent=par,
        cost=float(cost) if blocked is None and not timed_out else traffic(instance, par),
        sets=sets,
        attach_order=tuple(attach_order),
        cost_evaluations=int(state.evaluations),
        feasible_pairs=int(state.feasible_pairs),
        blocked=blocked,
        timed_out=timed_out,
    )


def _first_in_loop_order(tied: np.ndarray, U: np.ndarray, members: np.ndarray) -> tuple[int, int]:
    """The row and column of the tied pair with the least ``(U[row], members[col])``."""
    rows, cols = np.nonzero(tied)
    k = np.lexsort((members[cols], U[rows]))[0]
    return int(rows[k]), int(cols[k])


def _start(instance: Instance, root: int, deadline: Deadline, trace: GreedyTrace | None) -> tuple[GreedyState, bool]:
    """The state before the first step to make: from ``trace`` when it fits, else ``G'`` alone.

    Returns the state and whether the deadline stopped the sums' first product.
    """
    if trace is not None and trace.fits(instance, root):
        shared = trace.shared_steps(instance.max_total_hops)
        resumed = trace.resume(instance, shared, instance.max_total_hops)
        if resumed is not None:
            trace.keep_from(instance, shared)
            return resumed, False
    sets = select_moving_nodes(instance, root)
    tree = WorkingTree(instance, sets)
    unplaced = list(sets.active)
    masks = instance.has_limits or trace is not None
    # in row blocks with the deadline checked between them (at n = 5000 the one
    # product took seconds unchecked)
    sums, timed_out = CandidateSums.start(instance, tree, unplaced, deadline, moves=masks)
    cost = traffic_within(instance, np.asarray(tree.members), tree.dist)
    state = GreedyState(sets, tree, sums, cost, unplaced, 0, 0, [])
    if trace is not None:
        if timed_out:
            trace.drop()
        else:
            trace.begin(instance, root, state)
    return state, timed_out
