"""The split bound over stay decisions with its shares searched: one multiplier per band of heavy pairs.

``models/bnb.md`` section 3d.  :func:`~.staybound.split_stay_detail` splits the
requirements ``S = S1 + S2`` with ``S1`` a share ``t`` (1 or 0.5) of the heavy pairs
that every tree of the state keeps ``L >= 2`` apart, ``S1`` bounded by its least
distances, ``S2`` by the cut bound.  Every ``t`` in ``[0, 1]`` gives a valid bound
(``T`` is linear in the requirements), and the best ``t`` is rarely 1 or 0.5: on
hotspot traffic (``milp-topo generate --traffic hotspot --nodes 100 --hmax 3``, seed 0)
the root bound is 7.72624 at ``t = 1`` and 7.74187, the optimum, at ``t = 0.96``
(the cut bound gains as the heavy pairs are taken out of it until the least cut of
some tree edge switches sides).

Here the heavy pairs fall in bands by their requirement relative to the largest
(:data:`BANDS`), each band with its own share ``t_g`` (the multipliers of a
Lagrangian decomposition of ``T`` into a distance part and a cut part); the shares
are searched on a grid and then by golden-section steps, one band at a time, starting from the best of
the fixed splits or from the parent state's shares (a child's best shares are
close to its parent's).  Only the value found is used, never a claim that it is the
maximum over ``t``: the bound is valid at every ``t``, so an imperfect search
only weakens it.

Written for the bnb from its own facts (its possible homes per node and its own
least cuts); nothing is imported from the package's bounds (``core/bounds``).
"""

from __future__ import annotations

import numpy as np

from ...core.contract.result import Deadline
from .problem import Problem
from .staybound import homes, split_rest, split_stay_detail, stay_bound

__all__ = [
    "BANDS",
    "N_SHARES",
    "NEAR",
    "SHARED",
    "depth_distances",
    "home_distances",
    "share_bound",
    "shared_stay_detail",
    "split_parts",
]

_INF = np.inf
#: Lower edges of the bands of heavy pairs, relative to the largest requirement:
#: ``[0.5, 1]``, ``[0.1, 0.5)`` and ``[0.02, 0.1)`` (the fixed splits' 0.1 and 0.02 among them).
BANDS = (0.5, 0.1, 0.02)
#: One more share, for the pairs of at least ``BANDS[1]`` of the largest requirement with a robot
#: in two or more such pairs (*shared* pairs, ``models/bnb.md`` section 3f): a robot between two
#: heavy partners cannot be near both, and the cut bound prices that better than a least distance
#: does, so such pairs often want a share of their own (hotspot ``n = 100, h 10``, seed 1: the root
#: bound 3.78% below the optimum with the requirement bands alone, 1.19% with this one).  ``nan``
#: there ties the shared pairs to their requirement bands' shares: the search starts so, from the
#: bound without this share, and unties them only where that gains.
SHARED = len(BANDS)
#: One more, for the near pairs of a group (``L = 1``: they could be adjacent, so alone their
#: least distance adds nothing to the cut bound; a group's common home can put them far apart,
#: ``models/bnb.md`` section 3h).  0 in the fixed splits, where they stay with the cuts.
NEAR = len(BANDS) + 1  # nan: tied to their bands' (or the shared pairs') shares
#: How many shares a split has: one per band, the shared pairs' and the near pairs'.
N_SHARES = len(BANDS) + 2
# At most this many heavy pairs per node on average (as the fixed splits): more, and the
# distance part's per-pair minimum costs more than the cut bound it sharpens.
_PAIRS_PER_NODE = 4
# Per band at the root: a grid over (0, 1], then golden-section steps around its best point
# (each point one cut bound).  A child is bounded at its parent's shares (and the fixed splits)
# only: 3 golden steps per band there changed no node count on hotspot n = 50 and 100, h 10
# (43 and 53 stay states either way) and cost 10% of the time (2.45 s against 2.2 s at n = 50).
ROOT_GRID = 10
ROOT_STEPS = 6
CHILD_GRID = 0
CHILD_STEPS = 0
_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def _depths(prob: Problem, hcap: np.ndarray, x: int, home: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least and largest depth of ``x`` below each possible home (0 and 0 where the home is ``x``).

    A mover with anchor ``a`` hangs ``k >= 1`` below it, ``k >= 2`` when ``a = pi(x)`` (Lemma 2),
    and ``m(x) = d_Gi(x, a) + k - 2 <= h'(x)`` (eq. 5, ``h'`` capped by the team budget).
    """
    d = prob.dgi[x, home]
    stays = home == x
    lo = np.where(stays, 0, np.where(home == prob.pi[x], 2, 1))
    hi = np.where(stays, 0, hcap[x] + 2 - d)
    return lo, hi


def _pair_matrix(prob: Problem, hcap: np.ndarray, C: np.ndarray, a: int, b: int) -> np.ndarray:
    """Lemma 6's least distance of ``(a, b)`` for each pair of homes ``(alpha, beta)`` in ``C(a) x C(b)``."""
    ca = np.flatnonzero(C[a])
    cb = np.flatnonzero(C[b])
    la, ha = _depths(prob, hcap, a, ca)
    lb, hb = _depths(prob, hcap, b, cb)
    d = prob.dgi[np.ix_(ca, cb)] + la[:, None] + lb[None, :]
    same = ca[:, None] == cb[None, :]
    if same.any():
        d = np.where(same, _one_home(la[:, None], ha[:, None], lb[None, :], hb[None, :]), d)
    return d


def _one_home(lo1: np.ndarray, hi1: np.ndarray, lo2: np.ndarray, hi2: np.ndarray) -> np.ndarray:
    """A least distance of two robots below one home, at depths ``k`` in ``[lo1, hi1]`` and ``l`` in ``[lo2, hi2]``.

    ``|k - l|``, and 2 where ``k = l`` (both move, and are not one: siblings at least); a depth 0
    is the home itself.
    """
    one = (np.maximum(lo2, lo1 + 1) <= np.minimum(hi2, hi1 + 1)) | (
        np.maximum(lo2, lo1 - 1) <= np.minimum(hi2, hi1 - 1)
    )  # some k, l with |k - l| = 1
    overlap = np.maximum(lo1, lo2) <= np.minimum(hi1, hi2)  # some k = l (both move: distance 2)
    gap = np.maximum(lo2 - hi1, lo1 - hi2)
    return np.where(one, 1, np.where(overlap, 2, gap))


def depth_distances(prob: Problem, C: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """A least tree distance for each pair ``(a, b)`` of ``pairs`` over every tree of the state, depths counted.

    Section 3b's :func:`~.staybound.pair_distances` with each mover's depth below its
    home bounded by eq. 5 (``models/bnb.md`` section 3d, Lemma 6): with homes
    ``alpha != beta`` the distance is ``d_Gi(alpha, beta) + k + l`` (``k, l`` the depths,
    0 for a node that stays), at least with the least depths; with one home ``alpha``,
    both hang below it (one may be it, at depth 0), so the distance is at least
    ``|k - l|``, and 2 when ``k = l``: the least of that over the depths each may have.
    """
    hcap = np.minimum(prob.h, prob.hops)
    out = np.empty(len(pairs))
    for i, (a, b) in enumerate(pairs):
        out[i] = _pair_matrix(prob, hcap, C, int(a), int(b)).min()
    return out


def home_distances(
    prob: Problem, C: np.ndarray, x: int, partners: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A least distance from ``x`` to each of ``partners`` in every tree where ``x`` has a given home and depth.

    Returns ``(alpha, k, M)``: one row per possible home ``alpha`` of ``x`` and depth ``k`` of
    ``x`` below it that eq. 5 allows (``k = 0`` where the home is ``x`` itself), and ``M[row, i]``
    Lemma 6's least distance to ``partners[i]`` with ``x``'s home and depth fixed and only the
    partner's free (``models/bnb.md`` section 3h, Lemma 10): ``k + d_Gi(alpha, beta) + l`` over the
    partner's homes ``beta != alpha`` at its least depth ``l``, and below one home ``|k - l|``,
    2 where ``k = l``, over the depths ``l`` the partner may have there.
    """
    hcap = np.minimum(prob.h, prob.hops)
    ca = np.flatnonzero(C[x])
    lo, hi = _depths(prob, hcap, int(x), ca)
    hi = np.minimum(hi, prob.n)  # deeper is farther from every other home; n caps every distance
    reps = np.maximum(hi - lo + 1, 0)
    alpha = np.repeat(ca, reps)
    k = np.concatenate([np.arange(a, b + 1) for a, b in zip(lo, hi, strict=True)]) if len(ca) else np.zeros(0, int)
    M = np.empty((len(alpha), len(partners)))
    for i, b in enumerate(partners):
        cb = np.flatnonzero(C[int(b)])
        lb, hb = _depths(prob, hcap, int(b), cb)
        d = k[:, None] + prob.dgi[np.ix_(alpha, cb)] + lb[None, :]
        same = alpha[:, None] == cb[None, :]
        if same.any():
            d = np.where(same, _one_home(k[:, None], k[:, None], lb[None, :], hb[None, :]), d)
        M[:, i] = d.min(axis=1)
    return alpha, k, M


def _groups(
    prob: Problem, C: np.ndarray, iu: np.ndarray, ju: np.ndarray, L: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, list[tuple[int, np.ndarray, np.ndarray]]]:
    """The heavy pairs grouped by a common robot, each group with its home distances (section 3h).

    A robot in two or more heavy pairs not yet grouped is a centre, the most such pairs first;
    its group holds those pairs and the matrix of :func:`home_distances` to their partners.  A
    group is kept only where it is worth more than its pairs' least distances at the full
    requirements (else its pairs stay single).  Returns each pair's group (``-1``: none) and
    the groups as ``(centre, member indices, matrix)``.
    """
    group = np.full(len(iu), -1)
    out: list[tuple[int, np.ndarray, np.ndarray]] = []
    count = np.bincount(np.concatenate([iu, ju]), minlength=prob.n)
    for x in np.argsort(-count, kind="stable"):
        if count[x] < 2:
            break
        members = np.flatnonzero(((iu == x) | (ju == x)) & (group < 0))
        if len(members) < 2:
            continue
        partners = np.where(iu[members] == x, ju[members], iu[members])
        M = home_distances(prob, C, int(x), partners)[2]
        if (M @ s[members]).min() <= float((s[members] * L[members]).sum()) * (1 + 1e-12):
            continue  # its home costs nothing more than the pairs' least distances: no group
        group[members] = len(out)
        out.append((int(x), members, M))
    return group, out


class _Split:
    """The heavy far pairs of one stay state in bands, and the split bound at given shares."""

    def __init__(self, prob: Problem, stay: np.ndarray, move: np.ndarray, deadline: Deadline):
        self.prob, self.stay, self.move, self.deadline = prob, stay, move, deadline
        S = prob.S
        top = float(S.max())
        edges = [top * b for b in BANDS]
        iu, ju = np.nonzero(np.triu(S >= edges[-1], 1)) if top > 0 else (np.zeros(0, int), np.zeros(0, int))
        if len(iu) > _PAIRS_PER_NODE * prob.n:
            iu, ju = iu[:0], ju[:0]
        C = homes(prob, stay, move)
        self.empty = not C.any(axis=1).all()  # some node has no possible home: no tree in the state
        self.groups: list[tuple[np.ndarray, np.ndarray]] = []  # (member pairs, home distances)
        self.centres: list[int] = []  # each group's common robot
        group = np.zeros(0, int)
        if len(iu) and not self.empty:
            L = depth_distances(prob, C, np.column_stack([iu, ju]))
            group, groups = _groups(prob, C, iu, ju, L, S[iu, ju])
            # a near pair (L = 1) gains nothing alone, only in a group of its robot's (section 3h)
            keep = (L >= 2) | (group >= 0)
            new = np.cumsum(keep) - 1
            iu, ju, L, group = iu[keep], ju[keep], L[keep], group[keep]
            self.groups = [(new[members], M) for _, members, M in groups]
            self.centres = [x for x, _, _ in groups]
        else:
            L = np.zeros(0)
        self.iu, self.ju, self.L, self.group = iu, ju, L, group
        s = S[iu, ju]
        # band g: edges[g] <= s < edges[g - 1] (the first band up to the largest requirement)
        self.band = np.searchsorted(-np.asarray(edges), -s, side="left") if len(s) else np.zeros(0, int)
        self.band = np.minimum(self.band, len(BANDS) - 1) if len(s) else self.band
        self.shared = np.zeros(len(s), dtype=bool)
        if len(s):
            # the shared pairs: heavier than BANDS[1], one robot in two or more such pairs (far or not)
            hi, hj = np.nonzero(np.triu(S >= edges[1], 1))
            many = np.bincount(np.concatenate([hi, hj]), minlength=prob.n) >= 2
            self.shared = (s >= edges[1]) & (many[iu] | many[ju])
        present = [bool((self.band == g).any()) for g in range(len(BANDS))]
        self.present = np.array([*present, bool(self.shared.any()), bool((L < 2).any())])
        self.evaluations = 0

    def pair_shares(self, t: np.ndarray) -> np.ndarray:
        """Each pair's share at ``t``: its band's, or ``t[SHARED]`` for a shared pair unless that is ``nan``.

        A near pair (``L = 1``, only ever in a group: section 3h) takes ``t[NEAR]``, or while that
        is ``nan`` the share it would have as a far pair.
        """
        t = np.clip(np.asarray(t, dtype=float), 0.0, 1.0)  # nan stays nan
        own = t[self.band]
        if not np.isnan(t[SHARED]):
            own = np.where(self.shared, t[SHARED], own)
        if np.isnan(t[NEAR]):
            return own
        return np.where(self.L < 2, t[NEAR], own)

    def value(self, t: np.ndarray) -> float:
        """The distance part of ``S1`` (:meth:`distance_part`) plus the cut bound of what is left of ``S``."""
        self.evaluations += 1
        if self.empty:
            return _INF
        S = self.prob.S
        w = self.pair_shares(t) * S[self.iu, self.ju]
        rest = split_rest(S, self.iu, self.ju, w)
        return self.distance_part(w) + stay_bound(self.prob, self.stay, self.move, self.deadline, rest)

    def group_values(self, w: np.ndarray) -> np.ndarray:
        """Each group's least weighted distance sum over its centre's homes (Lemma 10), at weights ``w``."""
        return np.array([float((M @ w[members]).min()) for members, M in self.groups])

    def distance_part(self, w: np.ndarray) -> float:
        """A least ``T`` of ``S1`` (weights ``w``): single pairs at ``L``, each group at its centre's best home."""
        single = float((w * self.L)[self.group < 0].sum())
        return single + float(self.group_values(w).sum())


def share_bound(prob: Problem, stay: np.ndarray, move: np.ndarray, t: np.ndarray, deadline: Deadline) -> float:
    """The split bound of the stay state at the shares ``t`` (one per band of :data:`BANDS`, then the shared pairs').

    Valid for every tree of the state at every ``t`` in ``[0, 1]`` (``models/bnb.md``
    section 3d); ``t = 0`` is :func:`~.staybound.stay_bound`.
    """
    return _Split(prob, stay, move, deadline).value(np.asarray(t, dtype=float))


def split_parts(
    prob: Problem, stay: np.ndarray, move: np.ndarray, t: np.ndarray, deadline: Deadline
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[tuple[np.ndarray, float]]] | None:
    """The split of the stay state at the shares ``t``: its heavy pairs, their ``S1`` weights and least distances.

    ``(iu, ju, w, L, groups)``: ``S1(iu, ju) = w`` (``0 <= w <= S``), ``L`` each pair's least
    tree distance over every tree of the state (Lemma 6), and ``groups`` the pairs of one centre
    robot as ``(indices, value)``, ``value`` a least ``sum w d`` over those pairs in every tree of
    the state (Lemma 10); ``None`` when the split is empty or the state has no tree.  The
    placement search bounds ``S1`` by its own distances and ``S - S1`` by its cuts
    (``models/bnb.md`` sections 3e and 3h).
    """
    split = _Split(prob, stay, move, deadline)
    if split.empty or not len(split.iu):
        return None
    w = split.pair_shares(t) * prob.S[split.iu, split.ju]
    keep = w > 0
    if not keep.any():
        return None
    new = np.cumsum(keep) - 1
    groups = [
        (new[members[keep[members]]], value)
        for (members, _), value in zip(split.groups, split.group_values(w), strict=True)
        if keep[members].any()
    ]
    return split.iu[keep], split.ju[keep], w[keep], split.L[keep], groups


def _from_fixed(which: tuple | None) -> np.ndarray:
    """The shares of one of :func:`~.staybound.split_stay_detail`'s fixed splits ``(heavy, t)``."""
    t = np.zeros(N_SHARES)
    t[SHARED] = np.nan  # the shared pairs at their bands' shares
    if which is not None:
        heavy, share = which
        t[: len(BANDS)][np.asarray(BANDS) >= heavy - 1e-15] = share
    return t


def shared_stay_detail(
    prob: Problem,
    stay: np.ndarray,
    move: np.ndarray,
    deadline: Deadline,
    *,
    start: np.ndarray | None = None,
    steps: int = ROOT_STEPS,
    grid: int = ROOT_GRID,
    target: float = _INF,
) -> tuple[float, np.ndarray]:
    """A lower bound on every tree of the stay state, and the shares that gave it.

    The larger of :func:`~.staybound.split_stay_detail` (its fixed splits) and the
    split bound at shares found by golden-section search, band by band, from the
    better of that split's shares and ``start`` (the parent state's).  Stops once the
    bound reaches ``target`` (the state is pruned whatever more would add).

    Parameters
    ----------
    prob, stay, move, deadline
        The problem and the stay state (``stay`` closed under ``Gi`` parents, ``move``
        under ``Gi`` children); the deadline of every cut.
    start : numpy.ndarray, optional
        Shares to start from (one per band of :data:`BANDS`, then the shared pairs').
    steps : int
        Golden-section steps per band around the best grid point.
    grid : int
        Grid points per band over ``(0, 1]`` (``steps = grid = 0``: the fixed splits and
        ``start`` only).
    target : float
        Stop once the bound reaches it.

    Returns
    -------
    bound : float
        The bound (``inf`` when no tree of the state meets eq. 5).
    shares : numpy.ndarray
        The best shares found.

    Raises
    ------
    TimeUp
        Once ``deadline`` has passed, from a cut.

    Examples
    --------
    A path ``A - B - C - D`` rooted at ``A`` with one heavy pair ``(A, D)``; nobody may move,
    so the only tree is ``Gi`` and the bound is its cost, 3 (the pair is 3 hops apart):

    >>> from milp_topo.core.instance.instance import Instance
    >>> inst = Instance.create(list("ABCD"), [("A", "B"), ("B", "C"), ("C", "D")],
    ...                        flows={("A", "D"): 1.0}, default_budget=0, root="A")
    >>> prob = Problem(inst, 0)
    >>> stay = np.ones(4, dtype=bool)
    >>> value, shares = shared_stay_detail(prob, stay, ~stay, Deadline.never())
    >>> round(value, 12)
    3.0

    References
    ----------
    .. [1] ``models/bnb.md`` sections 3b and 3d (Lemmas 5 and 6).
    """
    best, which = split_stay_detail(prob, stay, move, deadline, target=target)
    t_best = _from_fixed(which)
    if not np.isfinite(best) or best >= target:
        return best, t_best
    split = _Split(prob, stay, move, deadline)
    if not split.present.any():
        return best, t_best
    if start is not None and not np.array_equal(start, t_best, equal_nan=True):
        f = split.value(start)
        if f > best:
            best, t_best = f, np.asarray(start, dtype=float).copy()
    if steps + grid <= 0:
        return best, t_best
    # The near pairs tied to their bands from the start: the bands' shares then price the groups
    # too (hotspot n = 100, h 10, seed 1: 0.31% short, against 1.12% with their own share searched
    # from 0).  A point is taken only above the fixed split's value, and that split's shares (the
    # near pairs at 0) are kept if none is.
    start_t = t_best.copy()
    if split.present[NEAR]:
        start_t[NEAR] = np.nan
    f, t = _bands(split, start_t, best, steps, target, grid)
    if f > best:
        best, t_best = f, t
    if split.present[SHARED] and np.isnan(t_best[SHARED]) and best < target:
        # A second pass with the shared pairs apart from their bands from the start (share 0): the
        # coordinate steps from the tied optimum cannot reach it (hotspot n = 100, h 10, seed 1: the
        # tied optimum has 0.06 on the heaviest band, the untied one 0.96 there and 0 on the shared
        # pairs, 61.13 against 59.53).
        untied = t_best.copy()
        untied[SHARED] = 0.0
        f, t = _bands(split, untied, split.value(untied), steps, target, grid)
        if f > best:
            best, t_best = f, t
    return best, t_best


def _bands(split: _Split, t: np.ndarray, f: float, steps: int, target: float, grid: int) -> tuple[float, np.ndarray]:
    """One pass of :func:`_golden` over every share present, heaviest band first, from ``t`` (value ``f``)."""
    for g in np.flatnonzero(split.present):
        if f >= target:
            break
        f, t = _golden(split, t, f, int(g), steps, target, grid)
    return f, t


def _golden(
    split: _Split, t: np.ndarray, f: float, g: int, steps: int, target: float, grid: int
) -> tuple[float, np.ndarray]:
    """Band ``g``'s share: a grid over ``[0, 1]``, then golden-section steps around its best point.

    The split bound is a sum of least cuts of ``S - S1`` (each concave in ``t``) plus
    a linear part, with one ``max`` (the per-node cuts or the contracted cut tree), so
    it is not concave: on hotspot ``n = 100, h 3`` it is flat from 0 to 0.7 (where the
    other term of the ``max`` holds it), rises to 7.74187 at 0.96 and falls to 7.72624
    at 1; a golden search from ``[0, 1]`` stalls on the flat part.  Hence the grid
    first.  The value returned is the bound at a point evaluated, whatever the shape.
    """
    best_f, best_t = f, t.copy()

    def at(x: float) -> float:
        nonlocal best_f, best_t
        trial = best_t.copy()
        trial[g] = x
        value = split.value(trial)
        if value > best_f:
            best_f, best_t = value, trial
        return value

    width = 1.0 / max(grid, 1)
    for x in np.linspace(width, 1.0, grid) if grid > 0 else ():
        if best_f >= target:
            return best_f, best_t
        if x != t[g]:
            at(float(x))
    centre = float(best_t[g])
    if np.isnan(centre):
        return best_f, best_t  # the shared pairs stay tied to their bands: no grid point gained
    lo, hi = max(0.0, centre - width), min(1.0, centre + width)
    a = hi - _GOLDEN * (hi - lo)
    b = lo + _GOLDEN * (hi - lo)
    fa = at(a) if steps > 0 and best_f < target else -_INF
    fb = at(b) if steps > 1 and best_f < target else -_INF
    for _ in range(max(0, steps - 2)):
        if best_f >= target:
            break
        if fa < fb:
            lo, a, fa = a, b, fb
            b = lo + _GOLDEN * (hi - lo)
            fb = at(b)
        else:
            hi, b, fb = b, a, fa
            a = hi - _GOLDEN * (hi - lo)
            fa = at(a)
    return best_f, best_t
