"""The ``O(n^2)`` lower bounds: the maximum-spanning-tree bound and the distance bound.

Both need no deadline; each is proved in its docstring and in ``models/bounds.md``.

References
----------
.. [1] ``PROBLEM.md`` section 3 (non-moving set, anchors), section 4 facts 4, 5.
"""

from __future__ import annotations

import numpy as np

from ..instance.instance import Instance
from .nonmoving import forced_nonmoving

__all__ = ["max_spanning_tree_bound", "distance_bound", "least_distances"]


def max_spanning_tree_bound(instance: Instance) -> float:
    """``2 * sum_{u<v} S[u, v] - w(maximum spanning tree of S)``: valid for every tree and root.

    Proof.  ``T(G) = sum_{u<v} S[u, v] d_G(u, v)`` (eq. 1 with ``S = f + f^T``).
    Every pair has ``d_G >= 1``; exactly the ``n - 1`` pairs joined by an edge of
    ``G`` have ``d_G = 1`` and every other pair ``d_G >= 2``.  So
    ``T(G) >= 2 sum S - sum_{uv in G} S[u, v] >= 2 sum S - w(MST_max)``, the last
    because ``G`` is a spanning tree, whose weight is at most the maximum one.
    Costs ``O(n^2)`` (Prim on the dense matrix).

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0})
    >>> max_spanning_tree_bound(inst)
    1.0
    """
    n = instance.n
    if n <= 2:
        return float(np.triu(instance.sym_flows, 1).sum())
    unit = instance.normalized
    memo = unit.memo.flows  # shared by the instance's limit copies: a sweep computes this once
    if memo.max_spanning_weight is None:
        S = unit.sym_flows
        memo.max_spanning_weight = (float(np.triu(S, 1).sum()), max_spanning_weight(S))
    total, weight = memo.max_spanning_weight
    return max(2.0 * total - weight, 0.0) * instance.flow_scale


def max_spanning_weight(W: np.ndarray) -> float:
    """Weight of a maximum spanning tree of the dense symmetric ``W`` (Prim, ``O(n^2)``)."""
    n = len(W)
    in_tree = np.zeros(n, dtype=bool)
    in_tree[0] = True
    best = W[0].astype(float)  # heaviest edge from the tree to each node
    tree_weight = 0.0
    for _ in range(n - 1):
        cand = np.where(in_tree, -np.inf, best)
        v = int(np.argmax(cand))
        tree_weight += float(cand[v])
        in_tree[v] = True
        np.maximum(best, W[v], out=best)
    return tree_weight


def distance_bound(instance: Instance, root: int) -> float:
    """Budgets keep far-apart robots apart: ``sum S max(L, 2) - w(max spanning tree of S on {L = 1})``.

    ``L(a, b) = max(1, d_Gi(a, b) - h'(a) - h'(b))`` with ``h'`` the budget capped
    by the team budget, and 0 for :func:`forced_nonmoving` nodes.

    Proof.  ``N`` with its ``Gi`` parents is a subtree of ``Gf``, so
    ``d_Gf(x, y) = d_Gi(x, y)`` on ``N``.  A moving ``a`` hangs ``l_a =
    d_Gf(a, alpha) >= 1`` below its anchor ``alpha`` (``l_a = 0``, ``alpha = a`` if
    ``a`` stays), and ``d_Gi(a, alpha) - l_a <= h(a) + 2 - 2 l_a <= h(a)`` by eq. 5
    (also ``<= H``).  If ``a`` and ``b`` have different anchors, their lowest
    common ancestor lies in ``N`` (a moving one would give them one anchor, and
    no staying node lies below a moving one), so ``d_Gf(a, b) = l_a + l_b + d_Gi(alpha, beta)
    >= d_Gi(a, b) - (d_Gi(a, alpha) - l_a) - (d_Gi(b, beta) - l_b) >= d_Gi(a, b) -
    h'(a) - h'(b)``.  With one anchor (``b = alpha`` or both moving below it),
    ``d_Gi(a, b) - h'(a) - h'(b) <= 4 - l_a - l_b`` (``<= 2 - l_a <= 1`` when ``b``
    is the anchor), which is at most 1 unless ``l_a = l_b = 1``, and then ``a`` and
    ``b`` are siblings, 2 apart.  So
    ``d_Gf >= L`` always.  Pairs with ``L >= 2`` are never adjacent, so
    ``T(Gf) >= sum S max(L, 2) - sum_{edges e of Gf} S_e`` and the edges of ``Gf``
    all have ``L = 1``: their weight is at most a maximum spanning tree of ``S``
    restricted to ``L = 1`` pairs.  ``O(n^2)``; never below
    :func:`max_spanning_tree_bound`; with all budgets 0 it is ``T(Gi)``.  Degree
    limits are ignored (it stays valid).

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], flows={(0, 3): 1.0},
    ...                        budgets=[0, 0, 0, 1], root=0)
    >>> distance_bound(inst, 0), max_spanning_tree_bound(inst)  # node 3 may come one hop closer
    (2.0, 1.0)
    """
    n = instance.n
    if n <= 2:
        return float(np.triu(instance.sym_flows, 1).sum())
    S = instance.normalized.sym_flows
    L = least_distances(instance, root)
    adjacent = L == 1
    np.maximum(L, 2, out=L)
    total = float(np.triu(S * L, 1).sum())
    del L
    return max(total - max_spanning_weight(np.where(adjacent, S, 0.0)), 0.0) * instance.flow_scale


def least_distances(instance: Instance, root: int) -> np.ndarray:
    """``L(a, b) = max(1, d_Gi(a, b) - h'(a) - h'(b))``: at most how close a feasible tree brings ``a`` and ``b``."""
    shrink = np.where(forced_nonmoving(instance, root), 0, instance.budget_caps())
    if instance.max_total_hops is not None:
        shrink = np.minimum(shrink, instance.max_total_hops)
    L = instance.gi_distances - shrink[:, None]
    L -= shrink[None, :]
    np.maximum(L, 1, out=L)
    return L
