"""Lower bounds on the rooted constrained optimum (eq. 6), from cheap to strong.

Four valid bounds, each proved in its docstring and in ``models/bounds.md``:

- :func:`max_spanning_tree_bound`: ``2 * sum(S) - (weight of a maximum spanning
  tree of S)``, ``O(n^2)``, for when nothing else fits the time limit;
- :func:`distance_bound`: the same with every pair's distance bounded below by
  how far apart the budgets keep it (``d_Gi`` minus both budgets), ``O(n^2)``;
- the Gomory-Hu value (:func:`milp_topo.core.bounds.gomory_hu`), which ignores
  the budgets;
- :func:`budget_aware_bound`: the edges that every feasible tree keeps (``Gi``
  edges among nodes forced to stay) are bounded one by one by a minimum cut
  between what must lie below them and what cannot, and the other edges by the
  Gomory-Hu value of the problem with the forced nodes contracted.

:func:`reported_bound` is what the solution layer reports: the strongest of them
that fits the deadline, with its source.  All work is done on
:attr:`Instance.normalized` and scaled back to the user's units.

References
----------
.. [1] T. C. Hu, "Optimum communication spanning trees", SIAM J. Comput. 3 (1974).
.. [2] ``PROBLEM.md`` section 3 (non-moving set, anchors), section 4 facts 2, 4, 5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bounds import DEFAULT_BACKEND, gomory_hu, gusfield_cut_tree
from .instance import Instance
from .min_cut import FlowNetwork
from .result import Deadline, TimeUp
from .trees import ancestor_matrix, bfs_order, children_lists

__all__ = [
    "LowerBound",
    "reported_bound",
    "max_spanning_tree_bound",
    "distance_bound",
    "budget_aware_bound",
    "forced_nonmoving",
]

_CACHE_ATTR = "_reported_bound_cache"
_CHEAP_CACHE_ATTR = "_cheap_bound_cache"


@dataclass(frozen=True)
class LowerBound:
    """A proven lower bound on the optimum for one root, in the instance's units.

    Attributes
    ----------
    value : float
        The bound.
    source : str
        Which bound it is: ``"budget_aware"``, ``"gomory_hu"``, ``"distance"`` or
        ``"max_spanning_tree"``.
    unconstrained : float or None
        The Gomory-Hu value (the unconstrained optimum of eq. 3) when it was
        computed within the deadline, else ``None``.
    """

    value: float
    source: str
    unconstrained: float | None = None


_BLOCK_ENTRIES = 1 << 31  # budget_aware_bound: about this many multiply-adds between deadline checks


def reported_bound(instance: Instance, root: int, *, deadline: Deadline | None = None) -> LowerBound:
    """The strongest lower bound that fits the deadline, for root index ``root``.

    The cheap :func:`max_spanning_tree_bound` and :func:`distance_bound` always;
    then :func:`budget_aware_bound`; then the Gomory-Hu value.  A stage that meets the
    deadline (:class:`~milp_topo.core.result.TimeUp`) leaves the best bound so
    far.  The result is the largest bound computed (on a tie the earlier source
    is named) and is cached on the instance per root when every stage finished.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0}, root=0)
    >>> reported_bound(inst, 0)
    LowerBound(value=2.0, source='distance', unconstrained=1.0)
    """
    cache = instance.__dict__.setdefault(_CACHE_ATTR, {})
    if root in cache:
        return cache[root]
    cheap = instance.__dict__.setdefault(_CHEAP_CACHE_ATTR, {})
    if root not in cheap:  # the O(n^2) bounds need no deadline: computed once per root
        best = LowerBound(max_spanning_tree_bound(instance), "max_spanning_tree")
        dist = distance_bound(instance, root)
        cheap[root] = LowerBound(dist, "distance") if dist > best.value else best
    best = cheap[root]
    try:
        # the budget-aware bound first: where budgets bind it is both stronger and
        # cheaper than Gomory-Hu (n = 1000, h_max = 1: seconds against minutes)
        aware = budget_aware_bound(instance, root, deadline=deadline)
        if aware > best.value:
            best = LowerBound(aware, "budget_aware")
        gh = gomory_hu(instance, deadline=deadline).cost
    except TimeUp:
        return best
    source = best.source if best.value >= gh else "gomory_hu"
    best = LowerBound(max(best.value, gh), source, gh)
    cache[root] = best
    return best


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
    S = instance.normalized.sym_flows
    total = float(np.triu(S, 1).sum())
    return max(2.0 * total - _max_spanning_weight(S), 0.0) * instance.flow_scale


def _max_spanning_weight(W: np.ndarray) -> float:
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
    shrink = np.where(forced_nonmoving(instance, root), 0, instance.budget_caps())
    if instance.max_total_hops is not None:
        shrink = np.minimum(shrink, instance.max_total_hops)
    L = instance.gi_distances - shrink[:, None]
    L -= shrink[None, :]
    np.maximum(L, 1, out=L)
    adjacent = L == 1
    np.maximum(L, 2, out=L)
    total = float(np.triu(S * L, 1).sum())
    del L
    return max(total - _max_spanning_weight(np.where(adjacent, S, 0.0)), 0.0) * instance.flow_scale


def forced_nonmoving(instance: Instance, root: int) -> np.ndarray:
    """Nodes that are non-moving in every feasible tree for root index ``root``.

    The root; budget-0 nodes; fact 5: ``v`` such that a ``Gi``-descendant ``c``
    has ``h(c) < d_Gi(c, v)`` (if ``v`` moved, ``c`` would move at least
    ``d_Gi(c, v)`` hops); with a team budget ``H``, ``v`` whose least cost of
    moving, ``1 + sum_{c below v} d_Gi(c, v)``, exceeds ``H`` (a moving ``v``
    moves at least one hop, fact 5 for the rest); and the ``Gi`` ancestors of all
    of these (the non-moving set is closed under ``Gi`` parents).  ``O(n^2)``,
    once per instance and root (a copy is returned).
    """
    cache = instance.__dict__.setdefault("_forced_nonmoving_cache", {})
    if root not in cache:
        cache[root] = _forced_nonmoving(instance, root)
    return cache[root].copy()


def _forced_nonmoving(instance: Instance, root: int) -> np.ndarray:
    pi = instance.initial_parent(root)
    order = bfs_order(pi, children_lists(pi))
    zi = ancestor_matrix(pi, order)  # zi[w, v]: w is a Gi ancestor-or-self of v
    h = instance.budget_caps()
    dist = instance.gi_distances
    forced = (h == 0) | (zi & (h[None, :] < dist)).any(axis=1)
    if instance.max_total_hops is not None:
        least = 1 + (zi * dist).sum(axis=1)
        forced |= least > instance.max_total_hops
    forced[root] = True
    for v in reversed(order):
        if forced[v] and pi[v] >= 0:
            forced[pi[v]] = True
    return forced


def budget_aware_bound(
    instance: Instance, root: int, *, deadline: Deadline | None = None, backend: str = DEFAULT_BACKEND
) -> float:
    """A lower bound that knows the budgets: fixed edges cut one by one, the rest by Gomory-Hu.

    Let ``F`` be :func:`forced_nonmoving` and ``M`` the other nodes.  In every
    feasible ``Gf`` each ``v in F - {r}`` keeps its ``Gi`` parent, so the edge
    ``e_v = (v, pi(v))`` is in ``Gf``; call these the fixed edges.  Then

    ``T(Gf) = sum_{v in F-r} S(X_v, V - X_v) + sum_{e not fixed} S(cut_e)``

    (edge form), where ``X_v`` is ``v``'s subtree in ``Gf``.

    *Fixed edges.*  Which nodes can ``X_v`` hold?  A node ``u`` that stays (in
    the non-moving set ``N``) lies in ``X_v`` iff it lies below ``v`` in ``Gi``
    (``N`` with its ``Gi`` parents is a subtree of ``Gf``).  A moving ``u`` hangs
    below its anchor ``a(u) in N`` through moving nodes only, so ``u in X_v`` iff
    ``a(u) in X_v`` iff ``a(u)`` is below ``v`` in ``Gi``.  The anchor is outside
    ``u``'s ``Gi`` subtree (all of it moves) and within ``h(u) + 1`` hops of ``u``
    in ``Gi`` (eq. 5 with ``d_Gf >= 1``); call that set ``C(u)``.  It holds
    ``pi(u)``, which is on ``u``'s ``Gi`` side, so staying is covered too.  Hence
    ``X_v`` contains ``A_v`` = (``F`` below ``v``) + (``u in M`` with ``C(u)``
    wholly below ``v``) and avoids ``B_v`` = (``F`` not below ``v``) + (``u in
    M`` with ``C(u)`` nowhere below ``v``), so ``S(X_v, V - X_v) >=
    lambda(A_v, B_v)``, the minimum cut between the two sets (a max-flow on the
    free nodes with ``A_v`` and ``B_v`` contracted).

    *Other edges.*  Contract ``F`` (connected, by the fixed edges) to one node.
    ``Gf`` becomes a spanning tree of ``M + {F}``; a non-fixed edge has all of
    ``F`` on one side, so its traffic is the same under the contracted
    requirement ``S'`` (``S'[F, u] = sum_{f in F} S[f, u]``).  By Hu's theorem
    their sum is at least the optimum of eq. 3 for ``S'``: its Gomory-Hu value.

    The two parts are bounds on disjoint sets of edges of the same tree, so their
    sum bounds ``T(Gf)`` for every feasible ``Gf``.  Every term is a sum of
    certified flows (feasible for the true capacities), so only float summation
    (relative ``~1e-15``) stands between it and the exact bound.  With all
    budgets 0 it is ``T(Gi)``; with all unlimited (``F = {r}``) the Gomory-Hu
    value.  Degree limits are ignored (the bound stays valid).

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    deadline : Deadline, optional
        Checked before each max-flow.

    Raises
    ------
    TimeUp
        When ``deadline`` passes.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0},
    ...                        budgets={2: 1}, root=0)
    >>> budget_aware_bound(inst, 0)  # node 2 may move next to 0, node 1 may not
    1.0
    """
    n = instance.n
    if n == 1:
        return 0.0
    S = instance.normalized.sym_flows
    forced = forced_nonmoving(instance, root)
    pi = instance.initial_parent(root)
    zi = ancestor_matrix(pi)
    h = instance.budget_caps()
    dist = instance.gi_distances
    movable = np.flatnonzero(~forced)
    fixed = np.flatnonzero(forced & (pi >= 0))
    if len(fixed) == 0:  # F = {r}: the contracted problem is the problem itself
        return gomory_hu(instance, deadline=deadline, backend=backend).flow_bound

    total = 0.0
    # cand[j, a]: a is a possible anchor of movable[j] (C(u) above)
    cand_t = (~zi[movable] & (dist[movable] <= (h[movable] + 1)[:, None])).T.astype(np.float32)
    size = cand_t.sum(axis=0)
    # The fixed edges in blocks: the products below cost |block| n^2 each, and the
    # deadline is checked between blocks (at n = 5000 all at once took 7 s unchecked).
    block = max(1, _BLOCK_ENTRIES // (n * n))
    for start in range(0, len(fixed), block):
        if deadline is not None:
            deadline.check()
        rows = fixed[start : start + block]
        below = zi[rows]  # below[i, x]: x is in v = rows[i]'s Gi subtree
        hits = below.astype(np.float32) @ cand_t  # |C(u) below v|, exact < 2^24
        inside = below.copy()
        outside = ~below
        inside[:, movable] = hits == size[None, :]
        outside[:, movable] = hits == 0
        b = outside.astype(float)
        a_s = inside.astype(float) @ S  # a_s[i, x] = S(A_v, x)
        b_s = b @ S
        free = ~(inside | outside)
        for i in range(len(rows)):
            u = np.flatnonzero(free[i])
            across = float(a_s[i] @ b[i])  # S(A_v, B_v)
            if len(u) == 0:
                total += across
                continue
            if deadline is not None:
                deadline.check()
            k = len(u)
            cap = np.zeros((k + 2, k + 2))
            cap[0, 1] = cap[1, 0] = across
            cap[0, 2:] = cap[2:, 0] = a_s[i, u]
            cap[1, 2:] = cap[2:, 1] = b_s[i, u]
            cap[2:, 2:] = S[np.ix_(u, u)]
            total += FlowNetwork(cap, backend=backend).min_cut(0, 1)[1]
    if len(movable):
        if deadline is not None:
            deadline.check()
        k = len(movable)
        cap = np.zeros((k + 1, k + 1))
        cap[0, 1:] = cap[1:, 0] = S[forced][:, movable].sum(axis=0)
        cap[1:, 1:] = S[np.ix_(movable, movable)]
        _, _, flows = gusfield_cut_tree(cap, certified=True, deadline=deadline, backend=backend)
        total += float(flows.sum())
    return total * instance.flow_scale
