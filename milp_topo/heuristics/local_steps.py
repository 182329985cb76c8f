"""One subtree move of local search, at the cost of what it changes.

Two steps of :func:`~milp_topo.heuristics.local.local_search` that were paid in
full for every node visited or moved (profile at n = 2000,
``benchmarks/results/bench_scale.md``):

- :func:`feasible_among`: the limits of ``v``'s moves below the *improving*
  parents only, where :meth:`~milp_topo.core.tree.state.TreeState.move_feasible_mask`
  answers for all ``n`` (about 2000 calls a pass at n = 2000, most of them for a
  node whose improving parents all break a budget);
- :func:`moved_state`: the tree after the move with its edge traffic carried
  over, the edges off the path between the old and the new parent unchanged
  (:func:`~milp_topo.core.tree.parent_array.subtree_cut_flows` recomputed them all:
  ``O(n^2)`` with ``n`` Python steps, per move).

Both are the same computation as the full one restricted to what can differ
(``tests/test_scale_kernels.py`` checks them against it on random trees).
"""

from __future__ import annotations

import numpy as np

from ..core.tree.state import TreeState

__all__ = ["feasible_among", "moved_state"]


_GATHER_ENTRIES = 1 << 16  # above this many (subtree node, candidate) pairs the anchors are made distinct first


def feasible_among(state: TreeState, v: int, cands: np.ndarray) -> np.ndarray:
    """``state.move_feasible_mask(v)[cands]``, computed for ``cands`` alone.

    The same rule (its docstring derives it): the budgets of ``v``'s subtree ``X``
    below each candidate's anchor, ``l_u`` levels down, one minimum over ``X`` per
    anchor; the team total; the new parent's degree; and the one parent below which
    ``v`` could stay non-moving asked of
    :meth:`~milp_topo.core.tree.state.TreeState.feasible_after_move`.
    ``O(|X| k)`` for ``k`` candidates.

    Examples
    --------
    >>> from milp_topo.core.instance.instance import Instance
    >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("B", "C")], budgets={"C": 0})
    >>> st = TreeState(inst, np.array([-1, 0, 1]))
    >>> feasible_among(st, 2, np.array([0, 1])).tolist()  # C may not move below A, stays below B
    [False, True]
    """
    cands = np.asarray(cands, dtype=np.int64)
    inst = state.instance
    in_x = state.z[v]
    x_nodes = np.flatnonzero(in_x)
    stays = state.nonmoving[cands]
    anchor_u = np.where(stays, cands, state.anchor[cands])
    lev_u = np.where(stays, 0, state.depth[cands] - state.depth[anchor_u])
    rd = state.depth[x_nodes] - state.depth[v]
    # [b, anchor]: a column per candidate for a small subtree (np.unique cost more than the repeats
    # at n = 2000, where most visited nodes are leaves), per distinct anchor for a large one
    if len(x_nodes) * len(cands) > _GATHER_ENTRIES:
        anchors, which = np.unique(anchor_u, return_inverse=True)
    else:
        anchors, which = anchor_u, slice(None)
    dist = inst.gi_distances[np.ix_(x_nodes, anchors)]
    lim = (inst._budget_caps[x_nodes] + 1 - rd)[:, None] - dist  # unlimited budgets are 2n: never binding
    ok = lev_u <= lim.min(axis=0)[which]
    if inst.max_total_hops is not None:
        moved = dist.sum(axis=0)[which] + len(x_nodes) * (lev_u - 1) + int(rd.sum())
        ok &= state.total_hops - int(state.movement[x_nodes].sum()) + moved <= inst.max_total_hops
    if inst.has_degree_limits:
        room = state.degree[cands] + 1 <= inst.degree_caps()[cands]
        room[cands == state.parent[v]] = True  # the current parent's degree does not change
        ok &= room
    q = int(state.initial_parent[v])
    if q >= 0 and state.nonmoving[q] and not in_x[q]:
        at_q = cands == q
        if at_q.any():
            ok[at_q] = state.feasible_after_move(v, q)
    ok[in_x[cands]] = False
    return ok


def moved_state(state: TreeState, v: int, u: int) -> TreeState:
    """The :class:`TreeState` with ``v``'s subtree ``X`` hung below ``u``, its edge traffic carried over.

    Only the edges on the path between the old parent ``p`` and ``u`` change
    (:meth:`~milp_topo.core.tree.state.TreeState.move_deltas`): above ``w`` between
    ``p`` and their nearest common ancestor the subtree loses ``X``, by ``2 S(X,
    sub(w)) - S(X, V) - S(X, X)``; between ``u`` and it the subtree gains ``X``, by
    ``S(X, V) - S(X, X) - 2 S(X, sub(w))`` (old subtrees).  ``O(|X| n + d n)`` for
    paths of ``d`` edges, where computing every edge again is ``O(n^2)``.  Equal to
    the fresh computation up to the order of float additions.

    Examples
    --------
    >>> from milp_topo.core.instance.instance import Instance
    >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("B", "C")], flows={("A", "C"): 1.0})
    >>> after = moved_state(TreeState(inst, np.array([-1, 0, 1])), 2, 0)
    >>> after.parent.tolist(), after.edge.tolist(), after.cost
    ([-1, 0, 0], [0.0, 0.0, 1.0], 1.0)
    """
    S = state.instance.sym_flows
    z = state.z
    in_x = z[v]
    s_x = S[in_x].sum(axis=0)
    tot = float(s_x.sum())
    sxx = float(s_x[in_x].sum())
    p = int(state.parent[v])
    up_p = np.flatnonzero(z[:, p])  # ancestors-or-self of p
    up_u = np.flatnonzero(z[:, u])
    common = np.intersect1d(up_p, up_u, assume_unique=True)
    lose_side = np.setdiff1d(up_p, common, assume_unique=True)
    gain_side = np.setdiff1d(up_u, common, assume_unique=True)
    edge = state.edge.copy()
    if len(lose_side):
        edge[lose_side] += 2.0 * (z[lose_side] @ s_x) - tot - sxx
    if len(gain_side):
        edge[gain_side] += tot - sxx - 2.0 * (z[gain_side] @ s_x)
    parent = state.parent.copy()
    parent[v] = u
    after = TreeState(state.instance, parent, initial_parent=state.initial_parent)
    after.__dict__["edge"] = edge  # functools.cached_property's own slot: the value it would compute
    return after
