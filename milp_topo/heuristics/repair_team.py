"""The team-budget step of the repair, priced for every candidate move at once.

:func:`best_team_move` is the repair's step 3 (:func:`milp_topo.heuristics.repair.repair`):
the subtree move, below a non-moving node or the subtree root's ``Gi`` parent,
that lowers the team's total the most, keeping every budget and degree limit,
ties at the least traffic, then the lowest ``v``, then the lowest ``u``.

It chooses exactly the move the loop it replaces chose (one
:meth:`~milp_topo.core.tree.state.TreeState.hang` per moving node and target, a
:meth:`~milp_topo.core.tree.state.TreeState.move_deltas` per moving node: at
n = 200 and a small team budget that loop was 9 s of one greedy solve, and a
Pareto sweep runs hundreds).  Hand-written: the hops of a subtree hung below a
non-moving node are a sum of ``Gi`` distances (below), which no graph library
prices for every pair at once.

**Hung below a non-moving** ``u`` **other than** ``pi(v)``.  Every node ``b`` of
``v``'s subtree ``X`` moves (``v``'s new parent ``u`` is not its ``Gi`` parent, and
below a moving node everyone moves), with anchor ``u``, ``r_b + 1`` levels below
it (``r_b = d(b) - d(v)``), so eq. 5 gives ``m(b) = d_Gi(b, u) + r_b - 1``.  Hence

- the subtree's hops: ``sum_{b in X} d_Gi(b, u) + sum_{b in X} d(b) - |X| (d(v) + 1)``,
  one product ``Z D`` for every ``v`` and ``u`` (``Z`` the ancestor rows of the
  moving nodes, ``D`` the ``Gi`` distances);
- the budgets hold iff ``max_{b in X} (d_Gi(b, u) + d(b) - cap(b)) <= d(v) + 1``, a
  maximum over the subtree, taken bottom-up for every ``v`` at once.

**Below** ``pi(v)`` ``v`` (and part of its subtree) may stop moving: that one
target per ``v`` is asked of :meth:`~milp_topo.core.tree.state.TreeState.hang`.
The traffic (the tie-break) is :meth:`move_deltas` of the ``v`` with the largest
saving only, the same call the loop made, so ties break on the same numbers.
"""

from __future__ import annotations

import numpy as np

from ..core.tree.state import TreeState

__all__ = ["best_team_move"]

_NONE = np.iinfo(np.int64).max // 4  # "no such move" among integer savings


def best_team_move(state: TreeState, free: np.ndarray) -> tuple[int, int] | None:
    """``(v, u)``: hang ``v``'s subtree below ``u``, the repair's team step; ``None`` if no move lowers the total.

    Parameters
    ----------
    state : TreeState
        The tree, over the team budget.
    free : numpy.ndarray
        ``free[u]``: ``u`` can take one more neighbour under its degree limit.

    Returns
    -------
    tuple of int or None
        The move of least ``(hops after - hops before, traffic change, v, u)``
        among those that lower the team's total and keep every budget.
    """
    moving = np.asarray(state.moving_order, dtype=np.int64)
    if not len(moving):
        return None
    inst = state.instance
    z = state.z
    depth = state.depth
    pi = state.initial_parent
    targets = np.flatnonzero(state.nonmoving)
    dist = inst.gi_distances[np.ix_(moving, targets)].astype(np.float64)  # small integers
    # Sums and maxima over each moving node's subtree: below a moving node everyone moves, so a
    # moving subtree holds moving nodes alone.  Sums: products of its 0/1 membership rows with
    # integers, exact in floats (every partial sum an integer below 2^53, in any order).
    sub = z[np.ix_(moving, moving)].astype(np.float64)  # sub[i, j]: moving[j] in moving[i]'s subtree
    own = np.column_stack((state.movement[moving], np.ones(len(moving)), depth[moving])).astype(np.float64)
    before, size, depth_sum = (sub @ own).astype(np.int64).T  # the subtree's hops now, size, sum of depths
    moved = (sub @ dist).astype(np.int64)  # the subtree's sum of d_Gi(b, u), then its hops below each target
    # Budgets: the subtree's largest d_Gi(b, u) + d(b) - cap(b).
    budgeted = np.array([b is not None for b in inst.budgets], dtype=bool)[moving]
    worst = np.where(budgeted[:, None], dist + (depth - inst._budget_caps)[moving][:, None], -np.inf)
    _subtree_maxima(worst, state, moving)
    moved += (depth_sum - size * (depth[moving] + 1))[:, None]
    ok = worst <= (depth[moving] + 1)[:, None]
    ok &= free[targets][None, :]
    ok &= ~z[np.ix_(moving, targets)]  # a target inside the subtree (none: the subtree moves) and ...
    ok &= targets[None, :] != state.parent[moving][:, None]  # ... the current parent are no moves
    ok &= targets[None, :] != pi[moving][:, None]  # below pi(v): asked of hang() below
    saving = np.where(ok, moved - before[:, None], _NONE)
    saving[saving >= 0] = _NONE  # only moves that lower the total
    best = int(saving.min()) if saving.size else _NONE
    # The moves below pi(v), asked of hang(): only where the subtree could save as much as the
    # best move so far (a saving is at least -before, all of the subtree's hops).
    up = pi[moving]
    ask = (up >= 0) & (-before <= best)
    ask &= ~z[moving, np.maximum(up, 0)] & (up != state.parent[moving]) & free[np.maximum(up, 0)]
    candidates: list[tuple[int, int, int]] = []  # (saving, v, u) of the moves below pi(v)
    for i in np.flatnonzero(ask).tolist():
        v, u = int(moving[i]), int(up[i])
        hung = state.hang(v, u)
        if hung is not None and hung < before[i]:
            candidates.append((int(hung - before[i]), v, u))
    best = min(best, min((c[0] for c in candidates), default=_NONE))
    if best == _NONE:
        return None
    ties: dict[int, list[int]] = {}
    for i, j in zip(*np.nonzero(saving == best), strict=True):
        ties.setdefault(int(moving[i]), []).append(int(targets[j]))
    for s, v, u in candidates:
        if s == best:
            ties.setdefault(v, []).append(u)
    key: tuple[float, int, int] | None = None
    for v in _contenders(state, ties):
        delta = state.move_deltas(v)
        for u in ties[v]:
            k = (float(delta[u]), v, u)
            if key is None or k < key:
                key = k
    assert key is not None  # best < _NONE: some move has that saving
    return key[1], key[2]


def _subtree_maxima(rows: np.ndarray, state: TreeState, moving: np.ndarray) -> None:
    """``rows[i]`` becomes the maximum of ``rows[j]`` over ``moving[i]``'s subtree (all moving), in place.

    Level by level from the deepest, each node's children (one level below, done
    already) folded into it at once (:func:`numpy.maximum.reduceat` over the
    children sorted by parent): maxima are exact in any order.
    """
    parent = state.parent[moving]
    at = np.full(len(state.parent), -1, dtype=np.int64)
    at[moving] = np.arange(len(moving))
    up = np.where(parent >= 0, at[np.maximum(parent, 0)], -1)  # the parent's row, -1 if it stays
    level = state.depth[moving]
    for d in np.unique(level[up >= 0])[::-1]:
        kids = np.flatnonzero((level == d) & (up >= 0))
        kids = kids[np.argsort(up[kids], kind="stable")]
        into = up[kids]
        starts = np.flatnonzero(np.r_[True, into[1:] != into[:-1]])
        heads = into[starts]
        rows[heads] = np.maximum(rows[heads], np.maximum.reduceat(rows[kids], starts, axis=0))


#: Up to this many tied ``v`` each gets its :meth:`~TreeState.move_deltas` call: the estimates'
#: three products cost about as much (measured at n = 200 on the sweep's states).
_FEW = 3

#: The tie-break's margin, in units of ``n^2 eps F`` (``F`` the sum of the flows' magnitudes): twice the
#: two computations' rounding bounds (:func:`_contenders`), and a factor 2.5 to spare.
_MARGIN = 256.0


def _contenders(state: TreeState, ties: dict[int, list[int]]) -> list[int]:
    """The tied ``v`` whose least traffic change may be the least: the others cannot win the tie-break.

    The tie-break is the least ``(move_deltas(v)[u], v, u)`` over the tied moves,
    on :meth:`~milp_topo.core.tree.state.TreeState.move_deltas`' floats (the ones
    the loop compared).  One call costs five ``n x n`` products; a step of a
    Pareto sweep at n = 200 had some 19 tied ``v``.  So every tied move's change is
    first estimated at once, by the formula of ``core/tree/neutral.py``'s
    ``_move_delta``: ``sum_{y not in X} S(X, y) (d(u, y) - d(p, y))`` (``X`` the
    subtree, ``p`` its parent; tree distances from common-ancestor counts, exact
    integers), and :meth:`move_deltas` is called only for the ``v`` with an
    estimate within ``margin`` of the least.

    **Why no winner is dropped.**  Let ``e1`` bound the rounding error of a
    :meth:`move_deltas` entry and ``e2`` that of an estimate, both against the
    exact change, and ``m`` the least estimate, at some move ``a``.  If the
    winner ``w`` had every estimate above ``m + margin``, then ``fl(w) >= est(w) -
    e1 - e2 > m + margin - e1 - e2`` while ``fl(a) <= m + e1 + e2``, so with
    ``margin >= 2 (e1 + e2)`` ``fl(a) < fl(w)``: ``w`` was not the least.  The
    bounds (``F = sum |S|``, ``g = n eps`` and ``n eps`` small): an estimate is the
    difference of two sums of ``n`` terms, each a sum of at most ``n`` flows times an
    integer below ``n``, so ``e2 <= 5 n g F``; :meth:`move_deltas` sums at
    most ``n`` terms ``lose``/``gain`` (each ``2 a - tot - sxx``, an error of at
    most ``9 g F``, magnitude at most ``2 F``) in each of four sums, so
    ``e1 <= 4 (9 n g + 2 n g) F + 24 n eps F <= 46 n g F``.  ``2 (e1 + e2) <= 102
    n^2 eps F``; the margin is :data:`_MARGIN` ``n^2 eps F``.
    """
    vs = list(ties)
    if len(vs) <= _FEW:
        return vs
    least = np.array([est.min() for est in _estimates(state, ties).values()])
    S = state.instance.sym_flows
    n = len(state.parent)
    margin = _MARGIN * n * n * np.finfo(float).eps * float(np.abs(S).sum())
    return [v for v, est in zip(vs, least.tolist(), strict=True) if est <= least.min() + margin]


def _estimates(state: TreeState, ties: dict[int, list[int]]) -> dict[int, np.ndarray]:
    """``est[v][i]``: the traffic change of hanging ``v``'s subtree below ``ties[v][i]``, all at once.

    ``sum_{y not in X} S(X, y) d(u, y) - sum_{y not in X} S(X, y) d(p, y)``, with the tree distances
    ``d(a, y) = d(a) + d(y) - 2 (c(a, y) - 1)``, ``c`` the number of common
    ancestors-or-self (one product of 0/1 matrices: exact integers).
    """
    zf = state.zf
    vs = list(ties)
    rows = np.asarray(vs, dtype=np.int64)
    parents = state.parent[rows].tolist()
    sx = zf[rows] @ state.instance.sym_flows  # sx[i, y] = S(X_i, y)
    sx[state.z[rows]] = 0.0  # only y outside X_i
    nodes = sorted({*parents, *(u for v in vs for u in ties[v])})
    at = {w: i for i, w in enumerate(nodes)}
    cols = np.asarray(nodes, dtype=np.int64)
    common = zf[:, cols].T @ zf
    dist = state.depth[cols][:, None] + state.depth[None, :] - 2.0 * (common - 1.0)
    far = sx @ dist.T  # far[i, j] = sum_y S(X_i, y) d(nodes[j], y), y outside X_i: one product
    return {v: far[i, [at[u] for u in ties[v]]] - far[i, at[parents[i]]] for i, v in enumerate(vs)}
