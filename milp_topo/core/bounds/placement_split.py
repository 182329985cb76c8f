"""A stronger lower bound where the split bound leaves a gap: heavy pairs placed together.

The split bound (:func:`milp_topo.core.bounds.cascade.split_bound`) gives every heavy
far-apart pair its least distance ``L(a, b)`` *on its own*.  A robot with two heavy
partners in opposite directions cannot come ``h`` hops closer to both: on hotspot
traffic (n = 200, seed 0, h_max 10) almost the whole 1% gap to the proven optimum is
one such robot.  :func:`placement_split_bound` charges the heavy pairs by *where each
robot can end up* (its anchor and its depth below it, eq. 5), with one placement per
robot shared by all of its heavy pairs, and the rest by the budget-aware cut bound.

It is a Lagrangian decomposition of ``min_G T_S(G)`` into two relaxations that share
the requirement: ``T_S = T_S1 + T_S2`` for ``S = S1 + S2``, ``S1`` on a forest of heavy
pairs solved exactly (over the placement relaxation) by dynamic programming, ``S2`` by
:func:`~milp_topo.core.bounds.cascade.partial_budget_aware_bound`; the choice of ``S1``
plays the multipliers' part (``models/strong_bounds.md``).

References
----------
.. [1] ``PROBLEM.md`` section 3 (non-moving set, anchors, eq. 5), section 4 facts 4, 5.
.. [2] ``models/bounds.md`` sections 1b (least distances), 3 and 3b (budget-aware, split).
.. [3] I. Contreras, E. Fernandez, A. Marin, "Lagrangean bounds for the optimum
   communication spanning tree problem", TOP 18 (2010) 140-157: Lagrangian bounds
   from a path formulation; here the paths are fixed by the placements instead.
.. [4] ``models/strong_bounds.md``: what was tried, measured, and what did not pay.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contract.result import NEVER, Deadline, TimeUp
from ..instance.instance import Instance
from ..tolerances import MULTIPLIER_GAIN_RTOL
from ..tree.parent_array import ancestor_matrix
from .budget_aware import partial_budget_aware_bound
from .nonmoving import forced_nonmoving
from .placement_memo import PlacementTable
from .split import quantile_threshold

__all__ = [
    "PlacementBound",
    "PlacementTable",
    "placement_split_bound",
    "placement_split_detail",
    "placements",
]

#: The far pairs (``L >= 2``) fall in bands at these quantiles of their flows, one multiplier
#: each (:func:`pair_groups`); the split bound's 0.999, 0.99 and 0.95 are among them.
FAR_QUANTILES = (0.999, 0.995, 0.99, 0.98, 0.95)
NEAR_QUANTILE = 0.99  #: one more group, the near pairs (L = 1) above this quantile of their flows
_GOLDEN_STEPS = 5  # golden-section steps per multiplier that gains (7 evaluations)
_PROBE = 0.02  # the first step of a line search
_SWEEPS = 1  # line searches per group
_MAX_BLOCK = 1 << 22  # largest placement-by-placement block of one pair (32 MB a temporary); a larger pair gets L
_MAX_PLACEMENTS = 4096  # a node with more placements (large budgets) is left to L
_MAX_CACHED = 1 << 24  # placement-by-placement distances kept between evaluations (entries, int32: 64 MB)


@dataclass(frozen=True)
class PlacementBound:
    """What :func:`placement_split_detail` found.

    Attributes
    ----------
    value : float
        The bound, in the instance's units.
    exact : bool
        False when the deadline cut some part short (``value`` is valid all the same).
    heavy_pairs : int
        Size of the best split's ``S1``.
    coupled : float
        That split's heavy part, bounded with shared placements.
    independent : float
        The same heavy pairs, each at its own least distance ``L`` (the split bound's way).
    evaluations : int
        How many splits were bounded (each: one dynamic program and one budget-aware bound).
    multipliers : numpy.ndarray or None
        The best split's ``t`` (one entry per group of :func:`pair_groups`), ``None``
        when the budget-aware bound alone was best.
    """

    value: float
    exact: bool
    heavy_pairs: int = 0
    coupled: float = 0.0
    independent: float = 0.0
    evaluations: int = 0
    multipliers: np.ndarray | None = field(default=None, compare=False, repr=False)


def placements(
    instance: Instance, root: int, *, limit: int | None = None
) -> list[tuple[np.ndarray, np.ndarray] | None]:
    """Where each node can be in a feasible tree: ``(anchor, depth)`` arrays, per node.

    A node that stays is its own anchor at depth 0.  A moving ``u`` hangs
    ``l = d_Gf(u, a) >= 1`` below its anchor ``a`` (its nearest non-moving ``Gf``
    ancestor), ``a`` lies outside ``u``'s ``Gi`` subtree (all of it moves, fact 5) and
    ``D(u, a) + l - 2 <= h'(u)`` (eq. 5; ``h'`` is the budget capped by the team
    budget); the path from ``a`` down to ``u`` holds ``l`` moving nodes, so ``l <= |M|``
    (``M``: the nodes not forced to stay).  So the list holds ``(u, 0)``, and, unless
    ``u`` is :func:`~milp_topo.core.bounds.cascade.forced_nonmoving`, every ``(a, l)`` with
    ``a`` outside ``u``'s subtree, ``D(u, a) <= h'(u) + 1`` and
    ``1 <= l <= min(h'(u) + 2 - D(u, a), |M|)``.  A node with more than ``limit``
    placements gets ``None`` (large budgets: the bound leaves such a node to ``L``).

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], budgets={2: 1}, root=0)
    >>> [(a.tolist(), l.tolist()) for a, l in placements(inst, 0)]
    [([0], [0]), ([1], [0]), ([2, 0, 1], [0, 1, 1])]
    """
    forced = forced_nonmoving(instance, root)
    cap = _capped_budgets(instance)
    zi = ancestor_matrix(instance.initial_parent(root))
    dist = instance.gi_distances
    k = int(np.count_nonzero(~forced))
    out: list[tuple[np.ndarray, np.ndarray] | None] = []
    for u in range(instance.n):
        if forced[u]:
            out.append((np.array([u]), np.array([0])))
            continue
        cand = np.flatnonzero(~zi[u] & (dist[u] <= cap[u] + 1))
        depth = np.minimum(cap[u] + 2 - dist[u, cand], k)
        if limit is not None and 1 + int(depth.sum()) > limit:
            out.append(None)
            continue
        anchors = np.repeat(cand, depth)
        levels = np.concatenate([np.arange(1, d + 1) for d in depth]) if len(cand) else np.zeros(0, dtype=np.int64)
        out.append((np.concatenate([[u], anchors]), np.concatenate([[0], levels])))
    return out


def _capped_budgets(instance: Instance) -> np.ndarray:
    cap = instance.budget_caps().astype(np.int64)
    if instance.max_total_hops is not None:
        cap = np.minimum(cap, instance.max_total_hops)
    return cap


def placement_least_distances(instance: Instance, root: int) -> np.ndarray:
    """``L(a, b) = max(1, D(a, b) - h'(a) - h'(b))``, ``h' = 0`` on forced nodes (``models/bounds.md`` 1b)."""
    shrink = np.where(forced_nonmoving(instance, root), 0, _capped_budgets(instance))
    return np.maximum(instance.gi_distances - shrink[:, None] - shrink[None, :], 1)


def _pair_distances(
    dist: np.ndarray, pu: tuple[np.ndarray, np.ndarray], pv: tuple[np.ndarray, np.ndarray]
) -> np.ndarray:
    """``delta[p, q]``: at least ``d_Gf(u, v)`` when ``u`` is placed at ``p`` and ``v`` at ``q``.

    Different anchors (or one node the other's anchor): exactly ``l + m + D(a, b)``.
    One anchor, both moving: ``|l - m|`` (``2`` when ``l = m``: two distinct nodes at one
    depth below a common ancestor are an even distance apart).
    """
    (a, la), (b, lb) = pu, pv
    delta = dist[np.ix_(a, b)] + la[:, None] + lb[None, :]
    same = (a[:, None] == b[None, :]) & (la[:, None] > 0) & (lb[None, :] > 0)
    if same.any():
        gap = np.abs(la[:, None] - lb[None, :])
        delta = np.where(same, np.where(gap == 0, 2, gap), delta)
    return delta


def _forest(weights: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split ``pairs`` into a maximum-weight spanning forest (Kruskal) and the rest: two boolean masks."""
    order = np.argsort(-weights, kind="stable")
    root: dict[int, int] = {}

    def find(x: int) -> int:
        root.setdefault(x, x)
        while root[x] != x:
            root[x] = root[root[x]]
            x = root[x]
        return x

    keep = np.zeros(len(pairs), dtype=bool)
    for k in order:
        ra, rb = find(int(pairs[k, 0])), find(int(pairs[k, 1]))
        if ra != rb:
            root[ra] = rb
            keep[k] = True
    return keep, ~keep


class Coupled:
    """Lower bounds on ``T_S1`` for ``S1 = sum_g t_g S_g`` (``S_g``: ``S`` on group ``g``), normalised units.

    ``value(t)`` returns ``(coupled, independent, exact)``; ``independent = sum S1 L`` (the
    split bound's way) and ``coupled``:

    - a pair of forced nodes costs exactly ``S1 D`` (both stay: their path is ``Gi``'s);
    - a pair of a forced ``x`` and a movable ``u`` costs exactly ``S1 (l + D(a, x))`` when
      ``u`` is placed at ``(a, l)``: a cost of ``u``'s placement alone;
    - the pairs of movable nodes on a maximum spanning forest of them couple the
      placements; ``min over placements`` of the sum is exact by dynamic programming
      over each component, leaves up; the pairs off the forest cost ``S1 L``.

    A component the deadline does not reach (or with too many placements) gets each
    node's least own cost plus ``S1 L`` on its pairs: a minimum of a sum is at least the
    sum of the minima.  The first two kinds are linear in ``t``: computed once per group.
    """

    def __init__(self, instance: Instance, root: int, S: np.ndarray, L: np.ndarray, groups: list[np.ndarray]):
        self.dist = instance.gi_distances
        self.S, self.L = S, L
        self.forced = forced_nonmoving(instance, root)
        self.places = placements(instance, root, limit=_MAX_PLACEMENTS)
        fx = np.flatnonzero(self.forced)
        loose = np.array([p is None for p in self.places])
        self.movable = np.flatnonzero(~self.forced & ~loose)  # with placements
        self.loose = np.flatnonzero(loose)  # too many placements: their pairs are charged L
        self.gidx = np.full(S.shape, len(groups))
        for g, band in enumerate(groups):
            self.gidx[band] = g
        dff = self.dist[np.ix_(fx, fx)]
        lf = L[np.ix_(self.loose, fx)]
        self.const = np.array(
            [
                0.5 * float((np.where(band, S, 0.0)[np.ix_(fx, fx)] * dff).sum())
                + float((np.where(band, S, 0.0)[np.ix_(self.loose, fx)] * lf).sum())
                for band in groups
            ]
        )
        # own[u][:, g]: the cost of u's pairs of group g with forced nodes, per placement of u
        self.own: dict[int, np.ndarray] = {}
        for u in self.movable:
            to_f = np.stack([np.where(band[fx, u], S[fx, u], 0.0) for band in groups], axis=1)
            if to_f.any():
                anchors, levels = self.places[u]
                self.own[int(u)] = levels[:, None] * to_f.sum(axis=0)[None, :] + self.dist[np.ix_(anchors, fx)] @ to_f
        self._delta: dict[tuple[int, int], np.ndarray] = {}
        self._cached = 0

    def weights(self, t: np.ndarray) -> np.ndarray:
        return self.S * np.append(t, 0.0)[self.gidx]

    def pair_distances(self, u: int, v: int) -> np.ndarray:
        key = (u, v)
        if key in self._delta:
            return self._delta[key]
        delta = _pair_distances(self.dist, self.places[u], self.places[v]).astype(np.int32)
        if self._cached + delta.size <= _MAX_CACHED:
            self._delta[key] = delta
            self._cached += delta.size
        return delta

    def value(self, t: np.ndarray, deadline: Deadline) -> tuple[float, float, bool]:
        coupled, independent, exact, _ = self.evaluate(t, deadline)
        return max(coupled, independent), independent, exact

    def evaluate(
        self, t: np.ndarray, deadline: Deadline, *, marginals: bool = False
    ) -> tuple[float, float, bool, dict[int, np.ndarray]]:
        """``(coupled, independent, exact, fixed)``; ``value`` returns ``max(coupled, independent)``.

        With ``marginals``, ``fixed[v][p]`` is a lower bound on ``T_S1`` over the
        placement choices that put ``v`` at its ``p``-th placement: ``coupled`` with
        ``v``'s component's term replaced by the component's least cost with ``v``
        fixed at ``p`` (an outside pass from the component's root down, after the
        inside pass), never below the component's fallback.  Only nodes of components
        solved exactly get an entry.
        """
        S1, L, places = self.weights(t), self.L, self.places
        independent = 0.5 * float((S1 * L).sum())
        coupled = float(self.const @ t)
        own = {u: cost @ t for u, cost in self.own.items()}
        mv, lo = self.movable, self.loose
        if len(lo):  # pairs with a loose end (and another loose or placed one): L
            ll = np.triu(np.ones((len(lo), len(lo)), dtype=bool), 1)
            coupled += float((np.where(ll, S1[np.ix_(lo, lo)], 0.0) * L[np.ix_(lo, lo)]).sum())
            coupled += float((S1[np.ix_(lo, mv)] * L[np.ix_(lo, mv)]).sum())
        pairs = mv[np.argwhere(np.triu(S1[np.ix_(mv, mv)] > 0, 1))]
        w = S1[pairs[:, 0], pairs[:, 1]] if len(pairs) else np.zeros(0)
        keep, rest = _forest(w, pairs)
        coupled += float((w[rest] * L[pairs[rest, 0], pairs[rest, 1]]).sum())
        adj: dict[int, list[int]] = {u: [] for u, cost in own.items() if cost.any()}
        for a, b in pairs[keep]:
            adj.setdefault(int(a), []).append(int(b))
            adj.setdefault(int(b), []).append(int(a))
        seen: set[int] = set()
        exact = True
        solved = []  # (order, parent, g, messages, term, fallback) of the components solved exactly
        for start in sorted(adj):
            if start in seen:
                continue
            order, parent = [start], {start: -1}  # breadth-first: parents before children
            seen.add(start)
            for x in order:
                for y in adj[x]:
                    if y not in seen:
                        seen.add(y)
                        parent[y] = x
                        order.append(y)
            # g[x][p]: least cost of x's own pairs and of the pairs below it, x placed at p
            g = {x: own[x].copy() if x in own else np.zeros(len(places[x][0])) for x in order}
            fallback = sum(float(g[x].min()) for x in order)
            fallback += sum(float(S1[x, parent[x]] * L[x, parent[x]]) for x in order[1:])
            if exact and deadline.expired():
                exact = False
            if not exact:
                coupled += fallback
                continue
            ok = True
            messages: dict[int, np.ndarray] = {}  # messages[x][p]: x's subtree's least cost, its parent at p
            for x in reversed(order[1:]):
                px = parent[x]
                if len(places[x][0]) * len(places[px][0]) > _MAX_BLOCK:
                    ok = False
                    break
                messages[x] = (S1[px, x] * self.pair_distances(px, x) + g[x][None, :]).min(axis=1)
                g[px] += messages[x]
            term = max(float(g[start].min()), fallback) if ok else fallback
            coupled += term
            if ok and marginals:
                solved.append((order, parent, g, messages, term, fallback))
        fixed: dict[int, np.ndarray] = {}
        for order, parent, g, messages, term, fallback in solved:
            # out[x][q]: least cost of the pairs outside x's subtree, x at q (outside pass, root first)
            out = {order[0]: np.zeros(len(places[order[0]][0]))}
            for x in order[1:]:
                px = parent[x]
                above = g[px] - messages[x] + out[px]
                out[x] = (S1[px, x] * self.pair_distances(px, x) + above[:, None]).min(axis=0)
            for x in order:
                fixed[x] = coupled - term + np.maximum(g[x] + out[x], fallback)
        return coupled, independent, exact, fixed


def pair_groups(S: np.ndarray, L: np.ndarray, forced: np.ndarray) -> tuple[list[np.ndarray], int]:
    """Disjoint groups of pairs, heaviest first, each with one multiplier in the search.

    The far pairs (``L >= 2``) in bands between the :data:`FAR_QUANTILES` of their flows
    (the top band first), the near pairs above the :data:`NEAR_QUANTILE` of every flow,
    and the other pairs with a forced end (whose distance a placement fixes exactly);
    and how many of the groups are far bands.
    """
    positive = S > 0
    far = (L >= 2) & positive
    groups = []
    taken = np.zeros_like(positive)
    if far.any():
        for q in FAR_QUANTILES:
            band = far & (S >= quantile_threshold(S[far], q)) & ~taken
            if band.any():
                groups.append(band)
                taken |= band
    far_bands = len(groups)
    near = positive & ~far
    if near.any():
        band = near & (S >= quantile_threshold(S[near], NEAR_QUANTILE))
        if band.any():
            groups.append(band)
            taken |= band
    band = positive & (forced[:, None] | forced[None, :]) & ~taken
    if band.any():
        groups.append(band)
    return groups, far_bands


def placement_split_detail(
    instance: Instance, root: int, *, deadline: Deadline = NEVER, search: bool = True
) -> PlacementBound:
    """:func:`placement_split_bound` with what it found (for the benchmark and the tests).

    ``search=False`` stops after the starts (no split, and the far bands wholly in ``S1``,
    the split bound's own splits among them): the placements without the multipliers.
    """
    n = instance.n
    if n <= 2:  # one tree: its single edge carries everything
        return PlacementBound(float(np.triu(instance.sym_flows, 1).sum()), True)
    if deadline.expired():
        return PlacementBound(0.0, False)
    S = instance.normalized.sym_flows
    scale = instance.flow_scale
    # t = 0 first, the budget-aware bound alone: it needs no placements, so a short deadline
    # still gets it (building the placements takes 0.3 s CPU at n = 500)
    try:
        aware, exact = partial_budget_aware_bound(instance, root, deadline=deadline)
    except TimeUp:
        return PlacementBound(0.0, False)
    best = PlacementBound(aware, exact, evaluations=1)  # the split kept: the first that gained (_gains)
    top = aware  # the largest value seen, what is returned (at most MULTIPLIER_GAIN_RTOL above best's)
    L = placement_least_distances(instance, root)
    forced = forced_nonmoving(instance, root)
    groups, far_bands = pair_groups(S, L, forced)
    if not groups or deadline.expired():
        return PlacementBound(aware, exact and not groups, evaluations=1)
    model = Coupled(instance, root, S, L, groups)
    evaluations = 1

    def value(t: np.ndarray) -> float:
        nonlocal best, exact, evaluations, top
        evaluations += 1
        coupled, independent, done1 = model.value(t, deadline)
        S1 = model.weights(t)
        rest, done2 = partial_budget_aware_bound(instance, root, deadline=deadline, sym_flows=S - S1)
        exact = exact and done1 and done2
        total = coupled * scale + rest
        top = max(top, total)
        # A split that ties with none is kept too: it bounds each placement (placement_table), none does not
        if _gains(total, best.value) or (best.multipliers is None and not _gains(best.value, total)):
            pairs = int(np.count_nonzero(np.triu(S1 > 0, 1)))
            best = PlacementBound(total, exact, pairs, coupled * scale, independent * scale, multipliers=t.copy())
        return total

    try:
        # starts: no split (the budget-aware bound, above), and the split bound's whole bands
        t_best, f_best = np.zeros(len(groups)), aware
        for k in range(1, far_bands + 1):  # every prefix of the far bands: the split bound's three among them
            t = np.zeros(len(groups))
            t[:k] = 1.0
            f = value(t)
            if _gains(f, f_best):
                t_best, f_best = t, f
        # coordinate ascent on the multipliers: the bound is concave in them (below)
        for g in list(range(len(groups))) * _SWEEPS if search else []:
            t_best, f_best = _golden(value, t_best, f_best, g, deadline)
    except TimeUp:
        exact = False
    _remember(instance, root, best.value / scale, best.multipliers)
    return PlacementBound(top, exact, best.heavy_pairs, best.coupled, best.independent, evaluations, best.multipliers)


def _remember(instance: Instance, root: int, value: float, t: np.ndarray | None) -> None:
    """Keep the best multipliers found for ``root`` (``value`` in normalised units) on the memos.

    On ``instance``'s and on its normalised copy's (the MILP prunes the copy): the
    multipliers are unitless, and any of them gives valid bounds on either.
    """
    if t is None:
        return
    for owner in {id(instance): instance, id(instance.normalized): instance.normalized}.values():
        memo = owner.memo.placement_split
        kept = memo.get(root)
        if kept is None or _gains(value, kept.value):
            memo[root] = PlacementTable(value, t, None)


def _gains(new: float, old: float) -> bool:
    """True when ``new`` is above ``old`` by more than :data:`~milp_topo.core.tolerances.MULTIPLIER_GAIN_RTOL`.

    Every decision of the search (which split to keep, which way a line search goes)
    takes this instead of ``>``: two values equal but for float noise are a tie, broken
    the same way whatever the flows' unit.

    Examples
    --------
    >>> _gains(1.0 + 1e-6, 1.0), _gains(1.0 + 1e-14, 1.0), _gains(1e-14, 0.0)
    (True, False, True)
    """
    return new > old + MULTIPLIER_GAIN_RTOL * abs(old)


_PHI = (np.sqrt(5.0) - 1.0) / 2.0


def _golden(value, t: np.ndarray, f: float, g: int, deadline: Deadline) -> tuple[np.ndarray, float]:
    """Line search of ``t[g]`` in ``[0, 1]`` for the concave ``value`` at ``t`` (``f = value(t)``): the best point seen.

    Best, gains and ties by :func:`_gains`, so that the path does not depend on the unit.

    A probe ``_PROBE`` to one side first (to the other if it does not gain): a concave
    function that gains on neither side is at its maximum along ``g``, so a group that
    cannot help costs one or two evaluations.  Else golden section on that side, and the
    end of ``[0, 1]`` if the search stayed next to it.
    """
    best_t, best_f = t, f

    def at(x: float) -> float:
        nonlocal best_t, best_f
        deadline.check()
        trial = t.copy()
        trial[g] = x
        fx = value(trial)
        if _gains(fx, best_f):
            best_t, best_f = trial, fx
        return fx

    x0 = float(t[g])
    if x0 < 1.0 and _gains(at(min(1.0, x0 + _PROBE)), f):
        lo, hi = x0, 1.0
    elif x0 > 0.0 and _gains(at(max(0.0, x0 - _PROBE)), f):
        lo, hi = 0.0, x0
    else:
        return best_t, best_f
    x1, x2 = hi - _PHI * (hi - lo), lo + _PHI * (hi - lo)
    f1, f2 = at(x1), at(x2)
    for _ in range(_GOLDEN_STEPS):
        if not _gains(f2, f1):  # a tie (float noise) goes this way in every unit
            hi, x2, f2 = x2, x1, f1
            x1 = hi - _PHI * (hi - lo)
            f1 = at(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + _PHI * (hi - lo)
            f2 = at(x2)
    for end in (0.0, 1.0):  # the maximum of a concave function may be an end: golden section never tries it
        if end in (lo, hi) and end != x0:
            at(end)
    return best_t, best_f


def placement_split_bound(instance: Instance, root: int, *, deadline: Deadline = NEVER) -> float:
    """A lower bound on the rooted optimum (eq. 6) that places each heavy robot once for all its heavy pairs.

    ``S = S1 + S2`` with ``0 <= S1 <= S``; ``T_S(Gf) = T_S1(Gf) + T_S2(Gf)`` for every
    tree (``T`` is linear in the requirement), so a lower bound on each part bounds ``T_S``.

    *Placements.*  In a feasible ``Gf`` every node ``u`` has a placement ``(a, l)``: its
    anchor ``a`` (itself if it stays) and ``l = d_Gf(u, a)``; :func:`placements` lists
    every placement eq. 5 allows.  For two nodes at ``(a, l)`` and ``(b, m)``:

    - ``a != b``, or one of them is the other's anchor: ``N`` with its ``Gi`` parent
      edges is a subtree of ``Gf``, and the moving nodes below an anchor hang from it
      through moving nodes only, so the ``Gf`` path runs ``u -> a -> b -> v`` and
      ``d_Gf(u, v) = l + m + D(a, b)`` (``D = d_Gi``; ``d_Gf = D`` on ``N``);
    - one anchor, both moving: ``d_Gf = l + m - 2k`` with ``k >= 0`` the depth of their
      lowest common ancestor below ``a``, so ``d_Gf >= |l - m|``, and ``d_Gf >= 2``
      when ``l = m`` (even and positive).

    Call this ``delta(p_u, p_v)``; it is at most ``d_Gf(u, v)`` in every feasible tree
    (tested on every feasible labelled tree of small instances).

    *First part.*  ``T_S1(Gf) >= min over placements p of sum_{ab} S1[a, b]
    delta(p_a, p_b)``: the real placements are one choice.  A pair of forced nodes
    costs ``S1 D`` exactly, a pair with one forced end is a cost of the other end's
    placement alone, and on a forest of the other pairs the minimum is exact by
    dynamic programming over each component, leaves first (each node's table: the
    least cost of its own and its subtree's pairs per placement of the node).  The
    pairs off a maximum-weight spanning forest are charged ``S1 L`` instead
    (``d_Gf >= L``, ``models/bounds.md`` 1b); a component the deadline does not reach,
    or with too many placements, gets the sum of its nodes' least own costs plus
    ``S1 L`` on its pairs (a minimum of a sum is at least the sum of the minima); and
    the part is never taken below ``sum S1 L`` (valid too).

    *Second part.*  ``S2 = S - S1 >= 0`` gets
    :func:`~milp_topo.core.bounds.cascade.partial_budget_aware_bound` (valid for any
    non-negative symmetric requirement, and whenever its deadline stops it).

    *Which split.*  Every ``S1`` with ``0 <= S1 <= S`` gives a valid bound, so the split
    is free: it plays the part of the multipliers of a Lagrangian decomposition (two
    copies of the tree, one per relaxation, made equal by dualising).  The pairs are
    grouped (:func:`pair_groups`: bands of the far pairs' flows, the heaviest near
    pairs, the other pairs with a forced end) and ``S1 = sum_g t_g S_g``, ``t`` in
    ``[0, 1]``.  Starts: ``t = 0`` (the budget-aware bound alone) and every prefix of
    the far bands at 1 (the split bound's three splits among them); then one line
    search per group, heaviest first (a probe, then golden section).  Each part is a
    minimum of functions linear in ``t`` (placements; cuts and trees), so the sum is
    concave where the forest does not change, which is what makes the line searches
    work; validity needs none of it.  The team budget enters through ``h'``; degree
    limits are ignored (a relaxation: still valid).  Computed on
    :attr:`Instance.normalized` and scaled back.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    deadline : Deadline
        Default: never.  Checked between components and splits; when it passes, the best value so far is
        returned (0.0 if it had passed before the start).  Still valid.

    Returns
    -------
    float
        The bound, in the instance's units.

    Examples
    --------
    Node 3 has heavy partners on two branches, 1 and 4, and one hop of budget: it can
    come next to one of them, not to both (the optimum is 4.0).

    >>> inst = Instance.create(list(range(5)), [(1, 0), (2, 0), (3, 0), (4, 2)],
    ...                        flows={(3, 4): 1.0, (3, 1): 1.0}, budgets={2: 1, 3: 1, 4: 1}, root=0)
    >>> from milp_topo.core.bounds.budget_aware import partial_budget_aware_bound
    >>> partial_budget_aware_bound(inst, 0)[0], placement_split_bound(inst, 0)
    (3.0, 4.0)
    """
    return placement_split_detail(instance, root, deadline=deadline).value
