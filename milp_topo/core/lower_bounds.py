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

from .bounds import _BUILD_SECONDS_PER_EDGE, DEFAULT_BACKEND, gomory_hu, gusfield_relink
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
    "partial_budget_aware_bound",
    "split_bound",
    "forced_nonmoving",
]

_CACHE_ATTR = "_reported_bound_cache"
_CHEAP_CACHE_ATTR = "_cheap_bound_cache"
_PARTIAL_CACHE_ATTR = "_partial_bound_cache"


@dataclass(frozen=True)
class LowerBound:
    """A proven lower bound on the optimum for one root, in the instance's units.

    Attributes
    ----------
    value : float
        The bound.
    source : str
        Which bound it is: ``"split"``, ``"budget_aware"``, ``"gomory_hu"``,
        ``"distance"`` or ``"max_spanning_tree"``.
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
    then the budget-aware bound, anytime (:func:`partial_budget_aware_bound`: valid
    whenever the deadline stops it); then :func:`split_bound` (source ``"split"``);
    then the Gomory-Hu value.  A stage that meets
    the deadline (:class:`~milp_topo.core.result.TimeUp`) leaves the best bound so
    far.  The result is the largest bound computed (on a tie the earlier source
    is named) and is cached on the instance per root when every stage finished; a
    result cut short is kept too, and returned again to a call with at most twice
    the time.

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
    # A bound cut short by its deadline is kept with the seconds it had: a later call
    # (the solution layer's final check, after lns's own bound) returns it at once
    # unless it has more than twice that time.
    partial = instance.__dict__.setdefault(_PARTIAL_CACHE_ATTR, {})
    left = None if deadline is None else deadline.remaining()
    if root in partial:
        kept, had = partial[root]
        if left is not None and (had is None or left <= 2.0 * had):
            return kept if kept.value > best.value else best
    try:
        # the budget-aware bound first: where budgets bind it is both stronger and
        # cheaper than Gomory-Hu (n = 1000, h_max = 1: seconds against minutes); it
        # is anytime, so whatever its deadline it gives a valid value
        aware, exact = partial_budget_aware_bound(instance, root, deadline=deadline)
    except TimeUp:  # the deadline had passed
        return best
    if aware > best.value:
        best = LowerBound(aware, "budget_aware")
    try:
        split, split_exact = split_bound(instance, root, deadline=deadline)
        exact = exact and split_exact
    except TimeUp:
        exact = False
    else:
        if split > best.value:  # named only when larger beyond float noise: the source must not depend on the unit
            best = LowerBound(split, "split" if split > best.value * (1 + 1e-12) else best.source)
    try:
        if not exact:
            raise TimeUp
        gh = gomory_hu(instance, deadline=deadline).cost
    except TimeUp:
        partial[root] = (best, left)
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
    L = _least_distances(instance, root)
    adjacent = L == 1
    np.maximum(L, 2, out=L)
    total = float(np.triu(S * L, 1).sum())
    del L
    return max(total - _max_spanning_weight(np.where(adjacent, S, 0.0)), 0.0) * instance.flow_scale


def _least_distances(instance: Instance, root: int) -> np.ndarray:
    """``L(a, b) = max(1, d_Gi(a, b) - h'(a) - h'(b))``: at most how close a feasible tree brings ``a`` and ``b``."""
    shrink = np.where(forced_nonmoving(instance, root), 0, instance.budget_caps())
    if instance.max_total_hops is not None:
        shrink = np.minimum(shrink, instance.max_total_hops)
    L = instance.gi_distances - shrink[:, None]
    L -= shrink[None, :]
    np.maximum(L, 1, out=L)
    return L


SPLIT_QUANTILES = (0.999, 0.99, 0.95)  # split_bound: the heaviest far pairs, by these quantiles of their flows


def split_bound(instance: Instance, root: int, *, deadline: Deadline | None = None) -> tuple[float, bool]:
    """The distance bound on the heaviest far-apart pairs plus the budget-aware bound on the rest: ``(value, exact)``.

    ``T`` is linear in the requirements: for ``S = S1 + S2`` (both non-negative),
    ``T_S(Gf) = T_S1(Gf) + T_S2(Gf)`` for every tree, so a bound on each part bounds the
    sum.  ``S1`` takes pairs with ``L(a, b) >= 2`` (:func:`distance_bound`'s lemma:
    ``d_Gf >= L`` in every feasible tree), where ``T_S1 >= sum S1 L`` exactly; ``S2``, the
    rest, gets :func:`partial_budget_aware_bound`.  Why: a cut bound charges a heavy pair
    about one edge (its ends are adjacent in the Gomory-Hu tree) even when the budgets
    keep them ``L`` apart.  Measured on hotspot traffic (``make_instance``, seed 0, h_max
    10): 9.811 against 9.629 at n = 200, where the optimum is 9.913; 27.220 against 27.149
    at n = 1000.  ``S1`` is the far pairs whose flow is above the ``q``-quantile of the far
    pairs' flows, for each ``q`` of :data:`SPLIT_QUANTILES`; the best is returned.
    ``exact`` is false when a deadline cut the budget-aware part short.

    Raises
    ------
    TimeUp
        When ``deadline`` has passed before it starts.
    """
    if deadline is not None:
        deadline.check()
    if instance.n <= 2:
        return 0.0, True
    S = instance.normalized.sym_flows
    L = _least_distances(instance, root)
    far = (L >= 2) & (S > 0)
    if not far.any():
        return 0.0, True
    weights = S[far]
    best, exact = 0.0, True
    for q in SPLIT_QUANTILES:
        if deadline is not None and deadline.expired():  # keep the splits done
            exact = False
            break
        heavy = far & (S >= np.quantile(weights, q))
        part1 = 0.5 * float((S[heavy] * L[heavy]).sum())  # both orders of every pair
        part2, done = partial_budget_aware_bound(instance, root, deadline=deadline, sym_flows=np.where(heavy, 0.0, S))
        best = max(best, part1 * instance.flow_scale + part2)
        exact = exact and done
        del heavy
    return best, exact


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
    value, exact = partial_budget_aware_bound(instance, root, deadline=deadline, backend=backend)
    if not exact:
        raise TimeUp
    return value


def partial_budget_aware_bound(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline | None = None,
    backend: str = DEFAULT_BACKEND,
    sym_flows: np.ndarray | None = None,
) -> tuple[float, bool]:
    """:func:`budget_aware_bound`, anytime: ``(value, exact)``, valid whenever the deadline stops it.

    Every cut first gets a cheap flow, then a certified maximum flow while time is
    left; ``exact`` is true when every cut got its maximum flow (then ``value`` is
    :func:`budget_aware_bound`'s).

    - *Fixed edge* ``e_v``: first the flow ``S(A_v, B_v) + sum_u min(S(A_v, u), S(u,
      B_v))`` over the free nodes ``u`` (one path through each; the paths share no
      pair), then the minimum cut.  An edge the deadline keeps from even that counts 0.
    - *The contracted problem* (``M + {F}``): any spanning tree ``H`` of its nodes gives
      ``GH(S') >= sum_{st in H} lambda(s, t)`` (the matching argument of
      :func:`~milp_topo.core.bounds.gusfield_cut_tree`; the Gomory-Hu tree is a maximum
      spanning tree of ``lambda``), and every ``lambda(s, t)`` may be replaced by a flow
      between ``s`` and ``t``.  Numbering ``F`` 0, a tree is any choice of one smaller
      partner per node: node ``s`` takes the best of the two-hop flow to ``F`` (all of
      its traffic but what its partners' own links to ``F`` cannot carry; ``F`` holds
      the forced nodes, so its links are heavy: at n = 1000, h_max = 10 it leaves one
      max-flow to run on uniform, teams and gravity traffic, 17 on mixed and 112 on
      hotspot, of the 999 that every cut by max-flow takes) and, once Gusfield's
      program has cut it, its certified flow to its partner there.
      Gusfield's partners are always smaller (a node's partner is 0 or an earlier one),
      so a program the deadline stops still gives a tree: the nodes it did not reach take
      the two-hop flow to their partner at that moment or to ``F``.

    ``sym_flows`` (default: the instance's normalised ``S``) bounds the traffic of
    another requirement matrix on the same trees (:func:`split_bound` uses a part of
    ``S``): nothing in the proof depends on ``S`` but its symmetry and signs.

    Raises
    ------
    TimeUp
        Only when ``deadline`` has passed before it starts.
    """
    n = instance.n
    if n == 1:
        return 0.0, True
    if deadline is not None:
        deadline.check()
    S = instance.normalized.sym_flows if sym_flows is None else sym_flows
    forced = forced_nonmoving(instance, root)
    pi = instance.initial_parent(root)
    zi = ancestor_matrix(pi)
    h = instance.budget_caps()
    dist = instance.gi_distances
    movable = np.flatnonzero(~forced)
    fixed = np.flatnonzero(forced & (pi >= 0))
    exact = True

    # Fixed edges: the sets A_v, B_v and a two-hop flow, exact when no node is free.
    low_fixed = np.zeros(len(fixed))
    # (what a cut can add, j, free nodes, S(A, free), S(B, free), S(A, B))
    pending: list[tuple[float, int, np.ndarray, np.ndarray, np.ndarray, float]] = []
    try:
        # cand[j, a]: a is a possible anchor of movable[j] (C(u) above)
        cand_t = (~zi[movable] & (dist[movable] <= (h[movable] + 1)[:, None])).T.astype(np.float32)
        size = cand_t.sum(axis=0)
        # In blocks: the products below cost |block| n^2 each, and the deadline is
        # checked between blocks (at n = 5000 all at once took 7 s unchecked).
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
                au, bu = a_s[i, u], b_s[i, u]
                low_fixed[start + i] = across + float(np.minimum(au, bu).sum())
                # every cut is at most the traffic around A_v or around B_v
                gap = across + min(float(au.sum()), float(bu.sum())) - low_fixed[start + i]
                if len(u) and gap > _SATURATED_RTOL * low_fixed[start + i]:
                    pending.append((gap, start + i, u, au, bu, across))
    except TimeUp:
        exact = False  # the fixed edges not reached count 0

    # The other edges: the contracted problem, every movable node paired with F first.
    k = len(movable)
    cap = np.zeros((k + 1, k + 1))
    if k:
        cap[0, 1:] = cap[1:, 0] = S[forced][:, movable].sum(axis=0)
        cap[1:, 1:] = S[np.ix_(movable, movable)]
        np.fill_diagonal(cap, 0.0)
    tree = _CutTreeBound(cap, backend)
    fixed_jobs = sorted(pending, key=lambda job: job[0])  # the largest gain last: popped first
    if not exact:
        return (float(low_fixed.sum()) + tree.value()) * instance.flow_scale, False
    # Refine by certified max-flows, the largest possible gain first, until the deadline.
    try:
        while True:
            gap_tree = tree.next_gap()
            if not fixed_jobs and gap_tree is None:
                break
            if deadline is not None:
                deadline.check()
            if fixed_jobs and (gap_tree is None or fixed_jobs[-1][0] >= gap_tree):
                _, j, u, au, bu, across = fixed_jobs.pop()
                m = len(u)
                small = np.zeros((m + 2, m + 2))
                small[0, 1] = small[1, 0] = across
                small[0, 2:] = small[2:, 0] = au
                small[1, 2:] = small[2:, 1] = bu
                small[2:, 2:] = S[np.ix_(u, u)]
                low_fixed[j] = max(low_fixed[j], FlowNetwork(small, backend=backend).min_cut(0, 1)[1])
            elif not tree.step(deadline):
                break
    except TimeUp:
        pass
    exact = not fixed_jobs and tree.finished
    return (float(low_fixed.sum()) + tree.value()) * instance.flow_scale, exact


def _two_hop_flows(cap: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Per pair, ``cap[s, t] + sum_w min(cap[s, w], cap[w, t])``: a flow on the direct edge and every two-hop path.

    The paths share no edge, so this is a feasible ``s``-``t`` flow, at most the minimum
    cut (the diagonal must be 0).  ``O(n)`` per pair, in chunks of rows.
    """
    out = np.empty(len(s))
    chunk = max(1, (1 << 22) // max(len(cap), 1))
    for a in range(0, len(s), chunk):
        ss, tt = s[a : a + chunk], t[a : a + chunk]
        out[a : a + chunk] = cap[ss, tt] + np.minimum(cap[ss], cap[tt]).sum(axis=1)
    return out


class _CutTreeBound:
    """A spanning-tree bound on the Gomory-Hu value of ``cap``, raised one cut at a time.

    Node ``s`` pairs with a smaller partner and holds ``low[s]``, a flow between them:
    first the two-hop flow to node 0, then the certified flow of Gusfield's cut of ``s``
    when larger.  Any smaller partner per node makes a spanning tree, and a Gusfield
    partner is always smaller (0 or a node already cut), so ``low.sum()`` is a lower
    bound on the Gomory-Hu value at every step.  The nodes (node 0 stays first) are
    renumbered in the order of what a cut can add (``gap``: the two-hop flow's shortfall
    against the node's whole traffic, which bounds every cut around it; any numbering
    is a valid program); once the next node's two-hop flow is its whole traffic no cut
    can add anything, and the sum is the Gomory-Hu value: the full program's sum with
    these maxima is at most the Gomory-Hu value and at least it.
    """

    def __init__(self, cap: np.ndarray, backend: str):
        n = len(cap)
        low = np.zeros(n)
        if n > 1:
            low[1:] = _two_hop_flows(cap, np.arange(1, n), np.zeros(n - 1, dtype=np.int64))
        gap = cap.sum(axis=1) - low
        gap[0] = 0.0
        perm = np.concatenate([[0], 1 + np.argsort(-gap[1:], kind="stable")])
        self.cap = cap[np.ix_(perm, perm)]
        self.low = low[perm]
        self.gap = gap[perm]
        self.backend = backend
        self.parent = np.zeros(n, dtype=np.int64)
        self.next = 1
        self.net: FlowNetwork | None = None
        self.finished = n <= 1

    def next_gap(self) -> float | None:
        """What the next cut can add at most; None when the sum is the Gomory-Hu value."""
        if self.finished or self.next >= len(self.cap):
            self.finished = True
            return None
        s = self.next
        if self.gap[s] <= _SATURATED_RTOL * self.low[s]:
            self.finished = True
            return None
        return float(self.gap[s])

    def step(self, deadline: Deadline | None) -> bool:
        """Cut the next node (False if the network would not be built in time)."""
        if self.net is None:
            edges = int(np.count_nonzero(np.triu(self.cap, k=1)))
            if deadline is not None and deadline.limited and edges * _BUILD_SECONDS_PER_EDGE > deadline.remaining():
                return False
            self.net = FlowNetwork(self.cap, backend=self.backend)
        s = self.next
        parent = self.parent
        t = int(parent[s])
        side, flow_value = self.net.min_cut(s, t)
        self.low[s] = max(self.low[s], flow_value)
        gusfield_relink(parent, side, s, t)
        self.next += 1
        return True

    def value(self) -> float:
        """The bound now: the nodes not cut yet take the two-hop flow to their partner of the moment if larger."""
        n = len(self.cap)
        if self.next < n:
            rest = np.arange(self.next, n)
            partner = np.where(self.parent[rest] < rest, self.parent[rest], 0)
            self.low[rest] = np.maximum(self.low[rest], _two_hop_flows(self.cap, rest, partner))
        return float(self.low.sum())


_SATURATED_RTOL = 1e-12  # a flow this close to an upper bound on its cut leaves nothing to refine
