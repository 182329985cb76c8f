"""Lower bounds on every completion of a placement state (``models/bnb.md`` section 3).

Two bounds, of which the search takes the larger: (a) the exact traffic among
placed nodes plus, for every other pair, a valid minimum distance derived from
where each unplaced node can still hang (its movement budget included),
sharpened by a degree argument per node (a node adjacent to ``k`` partners sees
the rest at distance ``>= 2``); (b) the edge form: every tree edge carries the
cut of the subtree below it, and each subtree is bounded by an exact least cut
over the sets it can still be.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .maxflow import max_flow_value

if TYPE_CHECKING:
    from .placement import Placement

__all__ = ["state_bound", "cut_bound", "cut_bound_by_flows", "CUT_MAX_UNPLACED"]

_INF = np.inf
# The edge-form bound enumerates the subsets of the unplaced nodes: only up to this many.
CUT_MAX_UNPLACED = 14
_SUBSETS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _subset_bits(u: int) -> tuple[np.ndarray, np.ndarray]:
    """All subsets of ``u`` items: a ``2^u x u`` 0/1 float matrix and the subsets' codes."""
    if u not in _SUBSETS:
        codes = np.arange(1 << u, dtype=np.int64)
        bits = ((codes[:, None] >> np.arange(u, dtype=np.int64)[None, :]) & 1).astype(float)
        _SUBSETS[u] = (bits, codes)
    return _SUBSETS[u]


def state_bound(pl: Placement) -> float:
    """A lower bound on every completion of the state (``inf`` if none is feasible).

    See ``models/bnb.md`` section "Bounds" for the proof of validity.  The
    section 9 limits enter as feasibility: a node at its degree limit takes no
    more children, and no unplaced node may move more than the team budget has
    left, nor may all of them together.
    """
    prob = pl.prob
    n = prob.n
    P = pl.placed
    U = ~P
    if not U.any():
        return pl.known
    opened = P & ~pl.closed
    cur = pl.queue[pl.qi] if pl.qi < len(pl.queue) else -1
    remaining = cur >= 0 and pl.ci < len(pl.cands)

    # Movement of an unplaced x hung at depth j below placed o: base[x, o] + j.
    anc = pl.anchor
    base = prob.dgi[:, anc] + pl.kdep[None, :] - 2
    h = np.minimum(prob.h, prob.hops - pl.moved)[:, None]
    live = U[:, None] & (opened & (pl.deg < prob.cap))[None, :]
    j1_ok = live & ~pl.is_stay_parent
    j2_ok = live.copy()
    if cur >= 0:
        j1_ok[:, cur] &= ~pl.excluded
        if not remaining:
            j1_ok[:, cur] = False
            j2_ok[:, cur] = False
    f1 = j1_ok & (base + 1 <= h)
    f2 = j2_ok & (base + 2 <= h)
    J = np.where(f1, 1.0, np.where(f2, 2.0, _INF))  # least feasible depth below o
    J2 = np.where(f2, 2.0, _INF)  # depth >= 2 below o (not adjacent to o)
    reach = np.isfinite(J)
    if not reach[U].any(axis=1).all():
        return _INF  # an unplaced node has nowhere left to hang
    if prob.hops_limited:
        # Movement grows with the depth below o, so base + J is each node's least movement.
        least = np.where(reach, base + J, _INF)[U].min(axis=1)
        if pl.moved + least.sum() > prob.hops:
            return _INF

    D = pl.D
    Doff = np.where(pl.eye, _INF, D)
    # placed q, unplaced x, not adjacent: through x's first placed ancestor o.
    via = (Doff[:, None, :] + J[None, :, :]).min(axis=2)  # [q, x]
    lb2 = np.minimum(via, J2.T)
    adj = (J == 1.0).T  # [q, x]: x may become a child of q
    # two unplaced nodes: adjacent only if they can share a first placed ancestor.
    rf = reach.astype(float)
    share = (rf @ rf.T) > 0
    K = (J[:, :, None] + D[None, :, :]).min(axis=1)  # [x, o']
    far = (K[:, None, :] + J[None, :, :]).min(axis=2)  # [x, y]
    lbuu = np.where(share, 2.0, far)

    PU = P[:, None] & U[None, :]
    UU = U[:, None] & U[None, :] & ~pl.eye
    LB2 = np.where(PU, lb2, 0.0)
    LB2 = LB2 + LB2.T + np.where(UU, lbuu, 0.0)
    # An infinite distance means "cannot be apart": any value is then valid, and
    # no tree distance reaches n, so cap there to keep the arithmetic finite.
    LB2 = np.minimum(LB2, float(n))
    ADJ = (PU & adj) | (PU & adj).T | (UU & share)
    S = prob.S
    rows = (S * LB2).sum()
    save = np.where(ADJ, S * (LB2 - 1.0), -1.0)
    save.sort(axis=1)
    save = save[:, ::-1]
    u_idx = np.flatnonzero(U)
    first = save[u_idx, 0]
    if (first < 0).any():
        return _INF  # an unplaced node cannot be adjacent to anyone
    mandatory = first.sum()
    pool = np.concatenate([save[u_idx, 1:].ravel(), save[np.flatnonzero(opened)].ravel()])
    units = len(u_idx)  # 2|U| unknown edge ends, |U| of them already taken above
    pool = pool[pool > 0]
    if len(pool) > units:
        top = np.partition(pool, len(pool) - units)[len(pool) - units :].sum()
    else:
        top = pool.sum()
    degree_bound = pl.known + 0.5 * (rows - mandatory - top)
    return max(degree_bound, cut_bound(pl, reach, share))


def cut_bound(pl: Placement, reach: np.ndarray, share: np.ndarray) -> float:
    """Edge-form bound: every tree edge carries the cut of the subtree below it.

    ``T = sum over non-root v of S(sub(v), V - sub(v))``.  For a placed ``v``,
    ``sub(v)`` is its placed descendants ``D_v`` plus a set ``Y`` of unplaced
    nodes that can still hang below ``D_v`` (and must contain those that can
    hang nowhere else); for an unplaced ``x``, ``sub(x)`` is ``x`` plus
    unplaced nodes that can share its first placed ancestor.  Each term is
    bounded by the least cut over those sets, enumerated exactly.
    """
    prob = pl.prob
    S = prob.S
    u_idx = np.flatnonzero(~pl.placed)
    u = len(u_idx)
    if u > CUT_MAX_UNPLACED:
        return cut_bound_by_flows(pl, reach, share, u_idx)
    bits, codes = _subset_bits(u)
    S_uu = S[np.ix_(u_idx, u_idx)]
    cut_y = bits @ prob.total[u_idx] - ((bits @ S_uu) * bits).sum(axis=1)  # S(Y, V - Y)
    weights = np.left_shift(1, np.arange(u, dtype=np.int64))
    # Unplaced x: Y contains x, and only nodes that may lie below x.
    may = share[np.ix_(u_idx, u_idx)] | np.eye(u, dtype=bool)
    allowed = may.astype(np.int64) @ weights
    ok = bits.astype(bool) & ((codes[:, None] & ~allowed[None, :]) == 0)
    total = np.where(ok, cut_y[:, None], _INF).min(axis=0).sum()
    # Placed v other than the root: Y between "must hang below v" and "may".
    v_idx = np.flatnonzero(pl.placed & (np.arange(prob.n) != prob.root))
    Zv = pl.Z[v_idx]
    Zf = Zv.astype(float)
    cut_d = ((Zf @ S) * (1.0 - Zf)).sum(axis=1)
    s_d = Zf @ S[:, u_idx]  # [v, x] = S(D_v, x)
    r = reach[u_idx].astype(float)
    can = (r @ Zf.T) > 0  # [x, v]: some place x can hang from is below v
    must = (r @ (1.0 - Zf).T) == 0  # [x, v]: every such place is below v
    can_code = weights @ can
    must_code = weights @ must
    vals = cut_d[None, :] + cut_y[:, None] - 2.0 * (bits @ s_d.T)
    fit = ((codes[:, None] & ~can_code[None, :]) == 0) & ((codes[:, None] & must_code[None, :]) == must_code[None, :])
    total += np.where(fit, vals, _INF).min(axis=0).sum()
    return float(total)


def cut_bound_by_flows(pl: Placement, reach: np.ndarray, share: np.ndarray, u_idx: np.ndarray) -> float:
    """:func:`cut_bound` with each least cut found as a maximum flow (many unplaced nodes).

    The same terms; a term's value is the value of a feasible flow between
    the nodes forced inside the subtree and those forced outside, which by
    weak duality never exceeds the least cut, so the sum stays a valid bound
    even where the flow stops short of the maximum.
    """
    prob = pl.prob
    n = prob.n
    U = ~pl.placed
    deadline = pl.search.deadline
    total = 0.0
    may = share | pl.eye
    for x in u_idx:
        inside = pl.eye[x]
        outside = pl.placed | (U & ~may[x])
        total += max_flow_value(prob.S, inside, outside, deadline)
    r = reach.astype(float)
    for v in np.flatnonzero(pl.placed & (np.arange(n) != prob.root)):
        below = pl.Z[v]
        can = U & ((r @ below.astype(float)) > 0)
        must = U & ((r @ (~below).astype(float)) == 0)
        total += max_flow_value(prob.S, below | must, (pl.placed & ~below) | (U & ~can), deadline)
    return total
