"""The positions bound: every undecided node at an anchor and a depth, one assignment (degree limits).

``models/bnb.md`` section 3j.  For a stay state (``stay`` decided to stay,
``move`` decided to move, the rest ``Q``'s undecided part), every node ``y`` of
``Q = V - stay`` sits in a tree of the state at a *position*: ``(y, 0)`` if it
stays (its home is itself), ``(a, k)`` if it moves, ``a`` its anchor and ``k >= 1``
its depth below it.  Three facts make the positions worth an assignment:

- the traffic between ``y`` and a staying node ``s`` is exact at a position,
  ``S(y, s) (k + d_Gi(a, s))`` (the path runs through the anchor, then inside the
  stay set, whose edges are ``Gi``'s);
- the distance between two nodes of ``Q`` at their positions is at least
  ``k + d_Gi(a, a') + k'`` (different anchors: exact), ``|k - k'|`` (one anchor,
  different depths) or 2 (one anchor, one depth);
- the degree limits cap the positions: an anchor ``a`` has ``cap(a) - fixed(a)``
  links left for the nodes at depth 1 below it and its staying ``Gi`` children
  that are undecided (``fixed``: its ``Gi`` parent edge and its staying children),
  and ``(cap_Q - 1)^(k-1)`` times as many at depth ``k``; a node ``y`` has at most
  ``cap(y) (Delta - 1)^(j-1)`` nodes at distance ``j``, of which the staying ones at
  that distance are known.

Each undecided node's cost at a position is its exact traffic to the staying
nodes plus half a least charge for its pairs inside ``Q`` (a Gilmore-Lawler
term: each partner at least its least distance to any of its own positions, at
most as many per distance as the shells allow, filled heaviest first); the
positions are then assigned, one node each, within the anchors' capacities, by
scipy's ``linear_sum_assignment``.  Every tree of the state is one such
assignment, so the least assignment plus the staying pairs' exact traffic is a
lower bound.  Written for the bnb; it shares nothing with the package's cascade
or the MILP (neither has an assignment bound).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from .problem import Problem

__all__ = ["positions_bound", "placement_bound", "assignment_bound", "POSITIONS_MAX_WORK"]

_INF = np.inf
# The assignment's optimum is computed in floating point: lowered by this, relative, so
# that its rounding cannot lift it above the true least assignment (far below the
# search's pruning tolerance of 1e-12, so an exact bound still prunes).
_RTOL = 1e-13
# Skipped (returns 0, a valid bound) where its work would exceed this many entries:
# positions x undecided nodes x the larger of the two (the least distances, the charges).
POSITIONS_MAX_WORK = 30_000_000


def positions_bound(prob: Problem, S: np.ndarray, stay: np.ndarray, move: np.ndarray) -> float:
    """A lower bound on the traffic (under ``S``) of every tree of the stay state; ``inf``: none exists.

    Only degree limits make it worth its time; it is valid without them too.
    Returns 0 (valid, useless) where the state is too large for it
    (``POSITIONS_MAX_WORK``).
    """
    n = prob.n
    nodes = np.arange(n)
    dgi = prob.dgi
    stay_kids = stay & (prob.pi >= 0)
    fixed = (nodes != prob.root).astype(np.int64) + np.bincount(prob.pi[stay_kids], minlength=n)
    slots = np.maximum(prob.cap - fixed, 0)
    Q = np.flatnonzero(~stay)
    st = np.flatnonzero(stay)
    exact = 0.5 * float((S[np.ix_(st, st)] * dgi[np.ix_(st, st)]).sum())
    if not len(Q):
        return exact
    hcap = np.minimum(prob.h, prob.hops)[Q]
    # Depth k below anchor a moves y by d_Gi(y, a) + k - 2 >= k - 1 hops.
    deepest = int(min(hcap.max() + 1, n))
    anchors = np.flatnonzero(~move & (slots > 0))
    pa = np.concatenate([np.repeat(anchors, deepest), Q[~move[Q]]])
    pk = np.concatenate([np.tile(np.arange(1, deepest + 1), len(anchors)), np.zeros(int((~move[Q]).sum()), int)])
    if len(pa) == 0:
        return _INF
    if len(pa) ** 2 * len(Q) > POSITIONS_MAX_WORK:
        return 0.0
    # feasible[i, p]: Q[i] may sit at position p in a tree of the state.
    shift = dgi[np.ix_(Q, pa)] + pk[None, :] - 2
    feasible = (
        (pk[None, :] >= 1)
        & ~prob.gi_desc[np.ix_(Q, pa)]
        & (pa[None, :] != Q[:, None])
        & (shift >= 1)
        & (shift <= hcap[:, None])
    )
    feasible |= (pk[None, :] == 0) & (pa[None, :] == Q[:, None])
    one = pa[:, None] == pa[None, :]
    apart = np.abs(pk[:, None] - pk[None, :])
    PD = np.where(one, np.where(apart > 0, apart, 2), pk[:, None] + dgi[np.ix_(pa, pa)] + pk[None, :])
    to_fixed = pk[:, None] + dgi[np.ix_(pa, st)]  # [p, s], exact
    at = {(int(a), int(k)): p for p, (a, k) in enumerate(zip(pa, pk, strict=True))}
    widest_q = int(prob.cap[Q].max())
    groups = []
    for a in anchors:
        # a's links: depth 1 below it, or an undecided Gi child of it staying.
        link = [at[(int(a), 1)]] + [at[(int(c), 0)] for c in prob.gi_children[a] if not stay[c] and not move[c]]
        room = int(slots[a])
        groups.append((link, room))
        for k in range(2, deepest + 1):
            room = min(room * max(widest_q - 1, 0), n)
            if room <= 0:
                break
            groups.append(([at[(int(a), k)]], room))
    return exact + assignment_bound(S, Q, st, to_fixed, PD, feasible, groups, prob.cap[Q], int(prob.cap.max()))


def placement_bound(
    prob: Problem,
    placed: np.ndarray,
    D: np.ndarray,
    deg: np.ndarray,
    f1: np.ndarray,
    j2_ok: np.ndarray,
    base: np.ndarray,
    h: np.ndarray,
    cur: int,
    cur_room: int,
) -> float:
    """The positions bound of a placement state, less the placed pairs' exact traffic.

    An unplaced ``x`` sits at depth ``j`` below its first placed ancestor ``o`` (open, with
    room): ``j = 1`` where ``x`` may be ``o``'s child (``f1[x, o]``), ``j >= 2`` where it may
    hang deeper (``j2_ok``) and its budget allows (``base[x, o] + j <= h[x]``).  Its distance
    to a placed ``q`` is then exactly ``D[q, o] + j``, to an unplaced one below another ``o'``
    exactly ``j + D[o, o'] + j'``.  ``o`` takes at most ``cap - deg`` more children (the
    current node ``cur``: at most ``cur_room``), each of those at most ``cap - 1``.
    """
    u_idx = np.flatnonzero(~placed)
    p_idx = np.flatnonzero(placed)
    depth1 = f1[u_idx]
    deeper = j2_ok[u_idx]
    o_idx = np.flatnonzero((depth1 | deeper).any(axis=0))
    if not len(o_idx):
        return _INF
    slack = np.where(deeper[:, o_idx], h[u_idx] - base[np.ix_(u_idx, o_idx)], 0)
    deepest = int(max(1, min(prob.n, slack.max())))
    npos = len(o_idx) * deepest
    if npos * npos * len(u_idx) > POSITIONS_MAX_WORK:
        return 0.0
    po = np.repeat(o_idx, deepest)
    pj = np.tile(np.arange(1, deepest + 1), len(o_idx))
    col = np.repeat(np.arange(len(o_idx)), deepest)
    feasible = np.where(
        pj[None, :] == 1,
        depth1[:, o_idx][:, col],
        deeper[:, o_idx][:, col] & (base[np.ix_(u_idx, po)] + pj[None, :] <= h[u_idx]),
    )
    one = po[:, None] == po[None, :]
    apart = np.abs(pj[:, None] - pj[None, :])
    PD = np.where(one, np.where(apart > 0, apart, 2), pj[:, None] + D[np.ix_(po, po)] + pj[None, :])
    to_fixed = D[np.ix_(po, p_idx)] + pj[:, None]
    widest_u = int(prob.cap[u_idx].max())
    groups = []
    for i, o in enumerate(o_idx):
        room = int(prob.cap[o] - deg[o]) if o != cur else min(int(prob.cap[o] - deg[o]), cur_room)
        for j in range(1, deepest + 1):
            if room <= 0:
                break
            groups.append(([i * deepest + j - 1], room))
            room = min(room * max(widest_u - 1, 0), prob.n)
    return assignment_bound(prob.S, u_idx, p_idx, to_fixed, PD, feasible, groups, prob.cap[u_idx], int(prob.cap.max()))


def assignment_bound(
    S: np.ndarray,
    Q: np.ndarray,
    F: np.ndarray,
    to_fixed: np.ndarray,
    PD: np.ndarray,
    feasible: np.ndarray,
    groups: list[tuple[list[int], int]],
    cap: np.ndarray,
    widest: int,
) -> float:
    """The least assignment of the nodes ``Q`` to positions, each charged its traffic there (``inf``: none).

    ``F`` are the nodes whose places are known, ``to_fixed[p, f]`` the exact distance
    from position ``p`` to ``F[f]``; ``PD[p, p']`` a least distance between two nodes at
    ``p`` and ``p'``; ``feasible[i, p]`` where ``Q[i]`` may sit; ``groups`` the
    positions that share a capacity, with it; ``cap[i]`` the degree limit of ``Q[i]``
    and ``widest`` the largest of every node's.  A node's cost at ``p``: its exact
    traffic to ``F`` plus half the least charge of its pairs inside ``Q``
    (``_least_charges``).  Both halves of a pair inside ``Q`` are charged, one in
    each row, so the sum over the rows bounds the traffic of every pair with a node
    of ``Q``.
    """
    q = len(Q)
    if not feasible.any(axis=1).all():
        return _INF
    used = feasible.any(axis=0)  # positions no node can take are left out
    if not used.all():
        new = np.cumsum(used) - 1
        groups = [([int(new[p]) for p in members if used[p]], room) for members, room in groups]
        groups = [(members, room) for members, room in groups if members]
        feasible, to_fixed, PD = feasible[:, used], to_fixed[used], PD[np.ix_(used, used)]
    if len(PD) * q * max(q, len(PD)) > POSITIONS_MAX_WORK:
        return 0.0  # valid (traffic is never negative), and what the arrays below would not fit
    PD = PD.astype(float)
    # least[p, i]: Q[i]'s least distance to position p over its own positions (in blocks of
    # about two million entries, so that memory stays small at the work limit).
    npos = len(PD)
    least = np.empty((npos, q))
    block = max(1, 2_000_000 // max(1, q * npos))
    for lo in range(0, npos, block):
        least[lo : lo + block] = np.where(feasible[None, :, :], PD[lo : lo + block, None, :], _INF).min(axis=2)
    cost = S[np.ix_(Q, F)] @ to_fixed.T  # [i, p]: exact traffic to the fixed nodes
    cost += 0.5 * _least_charges(S[np.ix_(Q, Q)], least, to_fixed, cap, widest)
    cost[~feasible] = _INF
    columns = []
    for members, room in groups:
        if room > 0:
            columns.extend([cost[:, members].min(axis=1)] * min(room, q))
    if len(columns) < q:
        return _INF
    C = np.column_stack(columns)
    finite = np.isfinite(C)
    if not finite.any(axis=1).all():
        return _INF
    big = (q + 1) * (1.0 + float(np.abs(C[finite]).max()))  # above any all-finite assignment
    r, c = linear_sum_assignment(np.where(finite, C, big))
    if len(r) < q or not finite[r, c].all():
        return _INF
    return float(C[r, c].sum()) * (1.0 - _RTOL)


def _least_charges(SQ: np.ndarray, least: np.ndarray, to_fixed: np.ndarray, cap: np.ndarray, widest: int) -> np.ndarray:
    """``[i, p]``: the least ``sum_z SQ[i, z] d_z`` over the partners ``z != i``, ``i`` at position ``p``.

    Each ``d_z >= least[p, z]``; at distance ``j`` there are at most
    ``cap[i] (widest - 1)^(j-1)`` nodes, less the fixed ones known to be there
    (``to_fixed[p] == j``).  Filling each distance with the heaviest partners not yet
    placed whose least distance allows it is optimal (an exchange argument,
    ``models/bnb.md`` section 3j).  ``inf`` where the fixed nodes alone overfill a
    distance (no tree has the node there).  All rows and positions at once: ``q^2 npos``
    entries, below the work limit's ``npos^2 q``.
    """
    q, npos = len(SQ), len(least)
    if q < 2:
        return np.zeros((q, npos))
    order = np.argsort(-SQ, axis=1, kind="stable")  # [i, rank]: the partners, heaviest first
    w = np.take_along_axis(SQ, order, axis=1)
    release = least.T[order].transpose(0, 2, 1)  # [i, p, rank]
    done = np.broadcast_to((order == np.arange(q)[:, None])[:, None, :], release.shape).copy()  # i itself
    out = np.zeros((q, npos))
    bad = np.zeros((q, npos), dtype=bool)
    width = np.asarray(cap, dtype=np.int64).copy()
    top = q + to_fixed.shape[1] + 1
    j = 1
    while not done.all():
        there = (to_fixed == j).sum(axis=1)  # [p]
        room = width[:, None] - there[None, :]
        bad |= room < 0
        avail = ~done & (release <= j)
        take = avail & (np.cumsum(avail, axis=2) <= np.clip(room, 0, q)[:, :, None])
        out += j * (take * w[:, None, :]).sum(axis=2)
        done |= take
        j += 1
        width = np.minimum(width * max(widest - 1, 0), top)
        if j > 4 * top + 8:
            bad |= ~done.all(axis=2)  # never reached: no node has that many distances
            break
    out[bad] = _INF
    return out
