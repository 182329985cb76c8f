"""A lower bound that knows the team budget: a knapsack over the robots' best gains.

Every other bound of :data:`~milp_topo.core.bounds.cascade.BOUNDS` sees the team budget
``H`` (``PROBLEM.md`` section 9: ``sum_v m(v) <= H``) only through each robot's own
budget capped at ``H``, so with ``H`` small against the robots' budgets (20 hops in a
team of 200 whose robots may each move 0-10) they bound the problem as if every robot
could spend its whole budget at once: gaps of 20-30%.  This bound charges the team row.

The traffic saved by a tree, ``T(Gi) - T(Gf) = sum_{a<b} S[a, b] (d_Gi(a, b) - d_Gf(a, b))``,
is split into one *share* per moving robot, each a function of that robot's own
placement (its anchor and depth below it, hence its movement ``m``); a robot's best
share with at most ``m`` hops is ``G_v(m)``; and the largest ``sum_v G_v(m_v)`` over
movement vectors with ``sum_v m_v <= H`` (a knapsack, by dynamic programming over
the robots) bounds the saving of every feasible tree.  So
``T(Gf) >= T(Gi) - max {sum_v G_v(m_v) : sum_v m_v <= H, m_v <= cap_v}``.

The proof is in ``models/team_budget.md`` and in :func:`team_budget_bound`'s docstring.
:func:`team_gains` keeps the per-placement shares and the knapsack's tables, from
which :meth:`TeamGains.placement_bounds` bounds every tree with one robot at one
placement (the MILP's pruning by the incumbent, ``exact/milp/prune.py``).

Hand-written: the knapsack over concave-free gain tables is a few lines of numpy (a
multiple-choice knapsack with one class per robot), which no library of this field
offers in this form; the shares are ``O(n^2 |F|)`` matrix products.

References
----------
.. [1] ``PROBLEM.md`` sections 3 (non-moving set, anchors, eq. 5) and 9 (team budget).
.. [2] ``models/bounds.md`` 1b (the budgets' least distances), which this sharpens.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..contract.result import NEVER, Deadline
from ..instance.instance import Instance
from ..tree.parent_array import ancestor_matrix, bfs_order, children_lists
from .nonmoving import forced_nonmoving
from .team_tree import add_forced_class, max_plus, others_tables

__all__ = [
    "team_budget_bound",
    "team_gains",
    "TeamGains",
    "team_binds",
    "knapsack",
    "tree_knapsack",
    "MAX_SHARE_ENTRIES",
    "MAX_TREE_WORK",
    "MAX_KNAPSACK_WORK",
    "team_placement_gains",
    "team_table",
]

#: At most so many floats of placement shares are kept for the pruning (``robots x n x
#: levels``, 8 bytes each: 40 MB); past it no robot gets a table and the pruning skips
#: this bound (its value is computed either way).
MAX_SHARE_ENTRIES = 5_000_000

#: The tree knapsack (:func:`tree_knapsack`) costs about ``robots x (H + 1)`` numpy
#: operations of length ``H``; past this many only the plain knapsack is used (valid, weaker).
MAX_TREE_WORK = 400_000

#: The knapsack costs ``robots x (H' + 1) x cap`` float operations; past this many
#: (a team budget of thousands of hops) the team row is dropped from the relaxation:
#: the saving is bounded by every robot's best share (valid, weaker; no pruning tables).
MAX_KNAPSACK_WORK = 200_000_000


def team_binds(instance: Instance) -> bool:
    """Whether the instance has a team budget that may bind: below the sum of the robots' budgets.

    Without one the stage is skipped at no cost (:data:`~.cascade.BOUNDS`' ceiling).

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0}, budgets=[0, 1, 2], root=0)
    >>> team_binds(inst), team_binds(inst.with_limits(max_total_hops=1))
    (False, True)
    """
    H = instance.max_total_hops
    return H is not None and H < int(instance.budget_caps().sum())


@dataclass(frozen=True)
class TeamGains:
    """The shares and the knapsack of :func:`team_budget_bound`, on :attr:`Instance.normalized`.

    Attributes
    ----------
    base : float
        ``T(Gi)`` (normalised).
    budget : int
        The team budget ``H``.
    robots : list of int
        The robots that may move (outside the forced set), in the order of the tables.
    gains : list of numpy.ndarray
        ``gains[i][m]``: ``G_v(m)`` for ``v = robots[i]``, ``m = 0..cap_v`` (non-decreasing, ``G_v(0) = 0``).
    shares : list of numpy.ndarray or None
        ``shares[i][w, l]``: the share of ``v`` anchored at ``w``, ``l`` levels below it
        (``-inf`` where that placement is impossible: ``w`` in ``v``'s ``Gi`` subtree, or
        more than ``cap_v`` hops); ``None`` for a robot the deadline left with the crude gains.
    best : numpy.ndarray
        ``best[b]``: the largest total gain with at most ``b`` hops, ``b = 0..H'``
        (``H' = min(H, sum of the caps)``).
    exact : bool
        Every robot got its placement shares (not cut short by the deadline).
    prefix, suffix : list of numpy.ndarray or None
        With ``keep_shares``: the knapsack of the first ``i`` robots (``prefix[i]``) and
        of the robots from ``i`` on (``suffix[i]``), for :meth:`placement_bounds`.
    distances : list of numpy.ndarray or None
        With ``keep_shares``: ``d_Gi(v, .)`` per robot (the placements' movements).
    outside : list of numpy.ndarray or None
        With ``keep_shares``: per robot, the robots outside its ``Gi`` subtree (its possible anchors).
    true_caps : list of int or None
        With ``keep_shares``: per robot, ``min(h(v), H - sum_{c below v} D(c, v))``, the most it can move.
    tree_gain : float or None
        The tree knapsack's gain (:func:`tree_knapsack`), when it ran.
    others : dict or None
        With ``keep_shares``: per robot ``v``, ``R_v[b]``, the most the other robots save
        with ``b`` hops in a tree where ``v`` moves (:func:`~.team_tree.others_tables`).
    """

    base: float
    budget: int
    robots: list[int]
    gains: list[np.ndarray]
    shares: list[np.ndarray | None]
    best: np.ndarray
    exact: bool
    prefix: list[np.ndarray] | None = None
    suffix: list[np.ndarray] | None = None
    distances: list[np.ndarray] | None = None
    outside: list[np.ndarray] | None = None
    true_caps: list[int] | None = None
    tree_gain: float | None = None
    others: dict[int, np.ndarray] | None = None

    @property
    def value(self) -> float:
        """The bound, normalised: ``T(Gi)`` less the largest gain within the team budget.

        The gain is the tree knapsack's (:func:`tree_knapsack`) when it ran, else the plain one's.
        """
        gain = float(self.best[-1]) if self.tree_gain is None else min(self.tree_gain, float(self.best[-1]))
        return max(self.base - gain, 0.0)

    def placement_bounds(self, i: int, levels: int) -> np.ndarray | None:
        """``out[w, l]``, ``l = 0..levels``: a lower bound on every feasible tree with ``robots[i]`` at ``(w, l)``.

        ``T(Gi) - share(w, l) - (best gain of the other robots with the hops left)``
        (``models/team_budget.md`` section 3), normalised.  That best gain is the least of
        three bounds: the plain knapsack of the others, the tree knapsack's gain less the
        robot's own ``G_v(m)``, and ``R_v`` (:func:`~.team_tree.others_tables`: the tree
        knapsack's rules with the robot held moving; section 3b).  ``inf`` where the placement is
        impossible (``l = 0``, staying, no move, an anchor in the robot's ``Gi`` subtree,
        or more hops than the robot or the team has).  Past the share table's last level
        the share is at most ``G_v(cap)`` (the table covers every level a better share
        can have).  ``None`` when the robot has no placement table (cut short, or too
        large to keep).
        """
        share = self.shares[i]
        if share is None or self.prefix is None or self.suffix is None or self.distances is None:
            return None
        assert self.outside is not None and self.true_caps is not None
        dist = self.distances[i]
        ell = np.arange(levels + 1)
        moves = dist[:, None] + ell[None, :] - 2
        # Past the table (more levels, or more hops than its last column of gains) the
        # share is at most G_v(cap): no such placement has a larger one (module docstring).
        table = np.full((len(dist), levels + 1), float(self.gains[i][-1]))
        k = min(levels + 1, share.shape[1])
        table[:, :k] = np.where(np.isfinite(share[:, :k]), share[:, :k], table[:, :k])
        lo = max(self.budget - self.true_caps[i], 0)
        others = _others_at(self.prefix[i], self.suffix[i + 1], lo, self.budget)
        left = np.clip(self.budget - moves, lo, self.budget) - lo
        rest = others[left]
        if self.tree_gain is not None:  # the others' best is at most the tree knapsack's less v's own best
            g = self.gains[i]
            rest = np.minimum(rest, self.tree_gain - g[np.clip(moves, 0, len(g) - 1)])
        held = None if self.others is None else self.others.get(self.robots[i])
        if held is not None:  # the others by the tree's rules, with v moving (models/team_budget.md 3b)
            rest = np.minimum(rest, held[np.clip(self.budget - moves, 0, len(held) - 1)])
        out = self.base - table - rest
        bad = (moves < 1) | (moves > self.true_caps[i]) | ~self.outside[i][:, None] | (ell[None, :] < 1)
        out[bad] = np.inf
        return out


def team_placement_gains(instance: Instance, root: int, deadline: Deadline) -> TeamGains | None:
    """:func:`team_gains` with the pruning's tables, or ``None`` without a team budget that binds (or time)."""
    if not team_binds(instance) or instance.n <= 2 or deadline.expired():
        return None
    return team_gains(instance, root, deadline=deadline, keep_shares=True)


def team_table(
    team: TeamGains | None, v: int, anchors: list[int], caps: list[int], scale: float, missing: float | None = None
) -> np.ndarray | None:
    """``out[i, l - 1]``: :meth:`TeamGains.placement_bounds` of robot ``v`` at ``(anchors[i], l)``, times ``scale``.

    Levels ``1..max(caps)``; ``inf`` past ``caps[i]``.  For a robot without a table:
    ``None``, or with ``missing`` every entry within the caps ``missing`` (``-inf``: keep them).
    """
    lmax = max(caps)
    at = None
    if team is not None and v in team.robots:
        at = team.placement_bounds(team.robots.index(v), lmax)
    if at is None and missing is None:
        return None
    out = np.full((len(anchors), lmax), missing) if at is None else at[anchors, 1:] * scale
    return np.where(np.arange(1, lmax + 1)[None, :] <= np.asarray(caps)[:, None], out, np.inf)


def _others_at(pre: np.ndarray, suf: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """``out[b - lo] = max_{k <= b} pre[k] + suf[b - k]`` for ``b = lo..hi`` (tables past their end stay flat)."""
    top = len(pre) - 1
    out = np.empty(hi - lo + 1)
    for j, b in enumerate(range(lo, hi + 1)):
        t = min(b, 2 * top)
        k = np.arange(max(0, t - top), min(t, top) + 1)
        out[j] = float((pre[k] + suf[t - k]).max()) if len(k) else 0.0
    return out


def tree_knapsack(
    pi: np.ndarray, zi: np.ndarray, D: np.ndarray, robots: list[int], gains: list[np.ndarray], top: int
) -> float:
    """The largest ``sum_v G_v(m_v)`` with ``sum_v m_v <= top`` over movement sets a tree can have.

    The moving robots are closed under ``Gi`` descendants, and each ``Gi`` descendant
    ``c`` of a moving ``v`` moves at least ``D(c, v)`` (``PROBLEM.md`` section 3 and
    fact 5): a dynamic program over ``Gi``, children first.  ``T_v[b]``, the best gain
    in ``v``'s subtree with ``b`` hops, is the larger of ``v`` staying (its children's
    tables shared by max-plus products) and ``v`` moving (``G_v(m)`` plus a knapsack of
    its descendants, each held to at least ``D(c, v)`` hops).  At least the plain
    :func:`knapsack`'s constraints, so at most its value; ``-inf`` never (staying is
    always allowed).

    Examples
    --------
    >>> pi = np.array([-1, 0, 1]); zi = np.array([[1, 1, 1], [0, 1, 1], [0, 0, 1]], dtype=bool)
    >>> D = np.array([[0, 1, 2], [1, 0, 1], [2, 1, 0]])
    >>> # node 1 may gain 5 with 1 hop, but then node 2 moves 1 hop too: 2 hops in all
    >>> tree_knapsack(pi, zi, D, [1, 2], [np.array([0.0, 5.0]), np.array([0.0, 1.0])], 1)
    1.0
    """
    index = {v: i for i, v in enumerate(robots)}
    n = len(pi)
    tables: dict[int, np.ndarray] = {}
    kids: list[list[int]] = [[] for _ in range(n)]
    order = []
    for v in range(n):
        if pi[v] >= 0:
            kids[int(pi[v])].append(v)
        else:
            order.append(v)
    for v in order:  # breadth-first from the root(s)
        kids_v = kids[v]
        order.extend(kids_v)
    for v in reversed(order):
        stay = None
        for c in kids[v]:
            if c in tables:
                stay = tables.pop(c) if stay is None else max_plus(stay, tables.pop(c))
        table = stay
        if v in index:
            below = [int(c) for c in np.flatnonzero(zi[v]) if c != v]
            if all(c in index for c in below):
                K = np.full(top + 1, -np.inf)
                K[0] = 0.0
                for c in below:
                    K = add_forced_class(K, gains[index[c]], int(D[c, v]))
                move = add_forced_class(K, gains[index[v]], 1)
                table = move if table is None else np.maximum(table, move)
                if stay is None:
                    table = np.maximum(table, 0.0)  # staying: no gain in this subtree
        if table is not None:
            tables[v] = np.maximum.accumulate(np.maximum(table, 0.0))
    return max((float(t[-1]) for t in tables.values()), default=0.0)


def knapsack(gains: list[np.ndarray], budget: int) -> np.ndarray:
    """``best[b]``, ``b = 0..budget``: the largest ``sum_i gains[i][m_i]`` with ``sum_i m_i <= b``.

    One class per robot (a multiple-choice knapsack); ``O(len(gains) budget cap)``.

    Examples
    --------
    >>> knapsack([np.array([0.0, 3.0, 4.0]), np.array([0.0, 2.0])], 2).tolist()
    [0.0, 3.0, 5.0]
    """
    best = np.zeros(budget + 1)
    for g in gains:
        best = _add_class(best, g)
    return best


def _add_class(best: np.ndarray, g: np.ndarray) -> np.ndarray:
    new = best.copy()
    for m in range(1, min(len(g), len(best))):
        np.maximum(new[m:], best[: len(best) - m] + g[m], out=new[m:])
    return new


def team_budget_bound(instance: Instance, root: int, *, deadline: Deadline = NEVER) -> tuple[float, bool]:
    """The team-budget knapsack bound, in the instance's units: ``(value, exact)``.

    Proof (``models/team_budget.md``).  Let ``Gf`` be feasible, ``N`` its non-moving
    set, ``F`` the forced set (:func:`~.nonmoving.forced_nonmoving`, ``F`` in ``N``),
    ``m_v`` the movements, ``alpha_v`` and ``l_v`` a moving robot's anchor and depth
    below it (``m_v = d_Gi(v, alpha_v) + l_v - 2``, eq. 5).  The saving
    ``sum_{a<b} S[a, b] (D(a, b) - d_Gf(a, b))`` (``D = d_Gi``) is split by pairs:

    - both in ``F``: ``d_Gf = D`` (``N`` keeps its ``Gi`` edges), no saving;
    - ``a`` outside ``F``, ``b`` in ``F``: nothing when ``a`` stays; when it moves,
      ``d_Gf(a, b) = l_a + D(alpha_a, b)`` exactly (up to the anchor, then inside
      ``N``), all charged to ``a``;
    - both outside ``F``: ``d_Gf(a, b) >= max(1, D(a, b) - m_a - m_b)``
      (``models/bounds.md`` 1b with the movements for the budgets: its proof uses
      ``D(a, alpha) - l_a <= m_a`` and ``D(a, alpha) <= m_a + 2 - l_a`` only), so the
      saving is at most ``min(D - 1, m_a + m_b) <= min(D - 1, m_a) + min(D - 1, m_b)``,
      half charged to each (``min(c, x + y) <= min(c, x) + min(c, y)`` for ``x, y >= 0``).

    A robot's share depends on its own placement only; ``G_v(m)`` is its largest over
    the placements with ``1 <= m_v <= m`` (0 for staying): anchors outside its ``Gi``
    subtree (all of which moves with it), any depth.  Its movement is at most ``cap_v
    = min(h(v), H - sum_{c below v} D(c, v))`` (each ``Gi`` descendant ``c`` of a
    moving ``v`` moves at least ``D(c, v)``: fact 5).  So the saving is at most
    ``sum_v G_v(m_v)`` with ``sum_v m_v <= H``, and the knapsack's optimum bounds it.
    The degree limits are ignored (valid with them).  Cut short by ``deadline``, the
    robots left get ``G_v(m) = sum_x S[v, x] min(D(v, x) - 1, m)``, at least their share
    (``D(a, b) - l - D(alpha, b) <= D(a, alpha) - l <= m``), so the value stays valid.

    Without a team budget that binds (:func:`team_binds`) the value is ``0.0``.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], flows={(0, 3): 1.0, (1, 3): 1.0},
    ...                        budgets=[0, 2, 2, 2], root=0, max_total_hops=1)
    >>> team_budget_bound(inst, 0)  # one hop: node 3 under node 1 saves 1 (d(0,3) 3 -> 2, d(1,3) 2 -> 1)
    (3.0, True)
    """
    if not team_binds(instance) or instance.n <= 2:
        return 0.0, True
    found = team_gains(instance, root, deadline=deadline)
    return found.value * instance.flow_scale, found.exact


def team_gains(instance: Instance, root: int, *, deadline: Deadline = NEVER, keep_shares: bool = False) -> TeamGains:
    """The shares, gains and knapsack of :func:`team_budget_bound` (normalised), for root index ``root``.

    ``keep_shares``: keep each robot's placement table and the knapsack's prefix and
    suffix tables, for :meth:`TeamGains.placement_bounds` (memory ``O(|M| n cap + |M| H)``).
    """
    H = instance.max_total_hops
    if H is None:
        raise ValueError("team_gains: the instance has no team budget")
    norm = instance.normalized
    S = np.asarray(norm.sym_flows, dtype=float)
    D = np.asarray(instance.gi_distances, dtype=np.int64)
    n = instance.n
    F = forced_nonmoving(instance, root)
    pi = instance.initial_parent(root)
    zi = ancestor_matrix(pi, bfs_order(pi, children_lists(pi)))  # zi[w, v]: w ancestor-or-self of v
    below = (zi * D).sum(axis=1)  # sum of D(c, v) over v's Gi descendants
    true_caps = np.minimum(instance.budget_caps(), H - below)
    caps = np.minimum(true_caps, D.max(axis=1))  # G_v is constant past its farthest robot (module docstring)
    caps[F] = 0
    base = 0.5 * float((S * D).sum())
    robots = [int(v) for v in np.flatnonzero(caps >= 1)]
    Fi = np.flatnonzero(F)
    Df = D[:, Fi].astype(float)
    gains: list[np.ndarray] = []
    shares: list[np.ndarray | None] = []
    dists: list[np.ndarray] = []
    exact = True
    keep = keep_shares
    for v in robots:
        cap = int(caps[v])
        Dv = D[v]
        movable = ~F
        movable[v] = False
        crude_w = S[v].copy()
        crude_w[v] = 0.0
        if exact and deadline.expired():
            exact = False
        if not exact:
            ms = np.arange(cap + 1)
            g = (crude_w[None, :] * np.minimum(Dv[None, :] - 1, ms[:, None]).clip(min=0)).sum(axis=1)
            gains.append(g)
            shares.append(None)
            dists.append(Dv)
            continue
        SvF = S[v, Fi]
        rowF = float(SvF.sum())
        fpart = float(Dv[Fi] @ SvF) - Df @ SvF  # per anchor w: sum_{b in F} S[v, b] (D(v, b) - D(w, b))
        levels = cap + 2  # l = 0..cap + 1 (l = 0 unused)
        ell = np.arange(levels)
        moves = Dv[:, None] + ell[None, :] - 2
        ok = (~zi[v])[:, None] & (ell[None, :] >= 1) & (moves >= 1) & (moves <= cap)
        share = np.full((n, levels), -np.inf)
        share[ok] = (fpart[:, None] - ell[None, :] * rowF)[ok]
        ms = np.arange(cap + 1)
        Sm, Dm = S[v, movable], Dv[movable]
        blind = (Sm[None, :] * np.minimum(Dm[None, :] - 1, ms[:, None]).clip(min=0)).sum(axis=1)
        share[ok] += blind[np.clip(moves, 0, cap)][ok]  # sum_{b movable} S[v, b] min(D(v, b) - 1, m)
        g = np.zeros(cap + 1)
        flat_m = moves[ok]
        if flat_m.size:
            np.maximum.at(g, flat_m, share[ok])
        g = np.maximum.accumulate(np.maximum(g, 0.0))
        gains.append(g)
        shares.append(share if keep and n * levels * len(robots) <= MAX_SHARE_ENTRIES else None)
        dists.append(Dv)
    top = int(min(H, sum(len(g) - 1 for g in gains)))
    if len(robots) * (top + 1) * max((len(g) for g in gains), default=1) > MAX_KNAPSACK_WORK:
        # A team budget near the sum of the robots' own: the team row barely binds, and the
        # knapsack would cost seconds.  Every robot at its best placement bounds the saving.
        total = float(sum(float(g[-1]) for g in gains))
        return TeamGains(base, int(H), robots, gains, [None] * len(robots), np.array([total]), exact)
    best = knapsack(gains, top)
    tree_gain = None
    if len(robots) * (top + 1) <= MAX_TREE_WORK:
        tree_gain = tree_knapsack(pi, zi, D, robots, gains, top)
    if not keep_shares:
        return TeamGains(base, int(H), robots, gains, shares, best, exact, tree_gain=tree_gain)
    pre = [np.zeros(top + 1)]
    for g in gains:
        pre.append(_add_class(pre[-1], g))
    suf = [np.zeros(top + 1)]
    for g in reversed(gains):
        suf.append(_add_class(suf[-1], g))
    suf.reverse()
    outside = [~zi[v] for v in robots]
    tcaps = [int(true_caps[v]) for v in robots]
    held = None if tree_gain is None else others_tables(pi, D, robots, gains, top, deadline)
    return TeamGains(base, int(H), robots, gains, shares, best, exact, pre, suf, dists, outside, tcaps, tree_gain, held)
