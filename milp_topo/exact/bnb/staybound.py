"""The edge-form bound over stay decisions: a bound on every tree whose stay set is only partly known.

``models/bnb.md`` section 3b.  A *stay state* says of each node that it stays
(``stay``, closed under ``Gi`` parents), moves (``move``, closed under ``Gi``
children), or is not decided yet.  Every tree of the state has a non-moving set
``N`` with ``stay <= N`` and ``N`` disjoint from ``move``.

The *home* of a node in a tree is itself when it stays and its anchor when it
moves.  Its possible homes ``C(u)``: itself if it may stay, and every node ``a``
that may stay, lies outside ``u``'s ``Gi`` subtree, and is near enough for
eq. 5 with the least depth below it (``max(1, d_Gi(u, a) - 1) <= h'(u)``, ``h'``
the budget capped by the team budget; ``a = pi(u)`` needs depth 2, one hop).

``T(Gf) = sum over non-root v of S(sub(v), V - sub(v))``, one term per tree edge
(the edge to ``v``'s parent).  Each term is bounded by a least cut:

- ``v`` stays (``v`` in ``stay``): ``u`` is below ``v`` iff its home is in ``v``'s
  ``Gi`` subtree (``N`` is a subtree of ``Gi`` whose tree edges are ``Gi``'s, and a
  moving node hangs below its anchor through moving nodes only).  So
  ``sub(v)`` holds every ``u`` with ``C(u)`` inside that subtree and no ``u``
  with ``C(u)`` outside it;
- ``v`` not in ``stay``: ``sub(v)`` holds ``v`` and no node of ``stay`` (``stay`` is
  closed under ``Gi`` parents, and a moving ``v`` is below nothing that stays
  ... of its own); a node ``y`` below ``v`` has its home in ``v``'s ``Gi``
  subtree (``v`` stays) or equal to ``v``'s anchor (``v`` moves), so no ``y`` whose
  ``C(y)`` misses both ``C(v)`` and, if ``v`` may stay, ``v``'s ``Gi`` subtree.

The sum over the terms is a lower bound on every tree of the state; with
``stay`` the forced set and nothing decided it bounds the whole problem.
"""

from __future__ import annotations

import numpy as np

from ...core.contract.result import Deadline, TimeUp
from ._igraph import igraph
from .flows import FLOW_RTOL, CutMemo, least_cuts
from .positions import positions_bound
from .problem import Problem

__all__ = ["homes", "stay_bound"]

_INF = np.inf


def homes(prob: Problem, stay: np.ndarray, move: np.ndarray) -> np.ndarray:
    """``C[u, a]``: ``a`` may be ``u``'s home (itself if it stays, else its anchor) in a tree of the state."""
    n = prob.n
    hcap = np.minimum(prob.h, prob.hops)
    least = np.maximum(prob.dgi - 1, 1)  # least movement with anchor a: depth 1 (2 below pi(u))
    # An anchor needs a free link beyond those every tree of the state fixes at it: its Gi parent
    # edge and its Gi children that stay (a mover hangs below its anchor through a moving child).
    fixed = (np.arange(n) != prob.root).astype(np.int64)
    if prob.limited:
        kids = stay & (prob.pi >= 0)
        fixed = fixed + np.bincount(prob.pi[kids], minlength=n)
    C = (~move)[None, :] & ~prob.gi_desc & (least <= hcap[:, None]) & (prob.cap > fixed)[None, :]
    C[stay] = False
    eye = np.eye(n, dtype=bool)
    C |= eye & (~move)[:, None]  # itself, if it may stay
    C[stay] = eye[stay]
    C[prob.root] = eye[prob.root]
    return C


def stay_bound(
    prob: Problem, stay: np.ndarray, move: np.ndarray, deadline: Deadline, S: np.ndarray | None = None
) -> float:
    """A lower bound on the traffic (under ``S``, default the problem's) of every tree of the stay state.

    ``inf`` when some node has no possible home (no tree of the state meets eq. 5).
    """
    S = prob.S if S is None else S
    n = prob.n
    C = homes(prob, stay, move)
    if not C.any(axis=1).all():
        return _INF
    Cf = C.astype(float)
    size = Cf.sum(axis=1)
    total = 0.0
    fixed = np.flatnonzero(stay & (np.arange(n) != prob.root))
    if len(fixed):
        below = prob.gi_desc[fixed].astype(float)  # [v, a]
        cnt = Cf @ below.T  # [u, v]: possible homes of u inside v's Gi subtree
        inside = cnt >= size[:, None]
        outside = cnt <= 0
        total += float(least_cuts(S, inside.T, outside.T, deadline).sum())
    free = np.flatnonzero(~stay)
    if len(free):
        total += max(_node_cuts(prob, S, C, Cf, stay, move, free, deadline), contracted_cut_tree(S, stay, deadline))
    if prob.degree_limited:
        # The cuts know no degree limit; the positions bound does (models/bnb.md section 3j).
        total = max(total, positions_bound(prob, S, stay, move))
    return total


def split_rest(S: np.ndarray, iu: np.ndarray, ju: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``S - S1`` for the split ``S1(iu, ju) = S1(ju, iu) = w`` (``0 <= w <= S``), what the cut bound is left.

    Clipped at 0, a guard: for ``w = t S`` with ``t <= 1`` the rounded product is at most
    ``S``, so the clip never changes a value (``models/bnb.md`` section 3d, *Rounding*).
    """
    S1 = np.zeros_like(S)
    S1[iu, ju] = w
    S1[ju, iu] = w
    return np.maximum(S - S1, 0.0)


def contracted_cut_tree(S: np.ndarray, stay: np.ndarray, deadline: Deadline, memo: CutMemo | None = None) -> float:
    """The Gomory-Hu value of ``S`` with ``stay`` contracted to one node: a bound on the edges not fixed by ``stay``.

    ``stay`` is connected in every tree of the state (its ``Gi`` edges are tree
    edges), so the tree with ``stay`` contracted is a spanning tree of the other
    nodes and one more; its edges are exactly the edges not inside ``stay``, each
    with all of ``stay`` on one side, so its traffic under the contracted
    requirements equals theirs under ``S``, and by Hu's theorem it is at least
    the Gomory-Hu value of the contracted requirements.  With a ``memo`` (of this
    ``S``) the value of a ``stay`` already seen is not computed again: it is a function
    of ``S`` and ``stay`` alone.
    """
    key = None
    if memo is not None:
        memo.check(S)
        key = np.packbits(stay).tobytes()
        value = memo.get(key)
        if value is not None:
            return value
    free = np.flatnonzero(~stay)
    sub = np.zeros((len(free) + 1, len(free) + 1))
    sub[:-1, :-1] = S[np.ix_(free, free)]
    sub[-1, :-1] = sub[:-1, -1] = S[stay][:, free].sum(axis=0)
    value = cut_tree_value(sub, deadline)
    if memo is not None:
        memo.put(key, value)
    return value


def cut_tree_value(S: np.ndarray, deadline: Deadline) -> float:
    """The Gomory-Hu value of ``S`` (python-igraph's Gusfield tree), at most the true one (``FLOW_RTOL``)."""
    k = len(S)
    if k < 2:
        return 0.0
    if deadline.expired():
        raise TimeUp
    iu, ju = np.nonzero(np.triu(S, 1) > 0)
    if len(iu) == 0:
        return 0.0
    graph = igraph.Graph(n=k, edges=np.column_stack([iu, ju]), directed=False)
    tree = graph.gomory_hu_tree(capacity=S[iu, ju].tolist())
    return float(sum(tree.es["flow"])) * (1.0 - FLOW_RTOL)


def _node_cuts(
    prob: Problem,
    S: np.ndarray,
    C: np.ndarray,
    Cf: np.ndarray,
    stay: np.ndarray,
    move: np.ndarray,
    free: np.ndarray,
    deadline: Deadline,
) -> float:
    """The edges not fixed by ``stay``, one least cut per node outside ``stay`` (its parent edge)."""
    n = prob.n
    if not len(free):
        return 0.0
    may_stay = ~move
    P = C[free] | (prob.gi_desc[free] & may_stay[free][:, None])  # [i, a]: where homes of nodes below u lie
    overlap = (Cf @ P.astype(float).T) > 0  # [y, i]: y's home may be where free[i]'s subtree's homes are
    rows = np.arange(len(free))
    inside = np.zeros((len(free), n), dtype=bool)
    inside[rows, free] = True
    outside = stay[None, :] | ~overlap.T
    outside[rows, free] = False
    return float(least_cuts(S, inside, outside, deadline).sum())


def pair_distances(prob: Problem, C: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """A least tree distance for each pair ``(a, b)`` of ``pairs`` over every tree of the state.

    With homes ``alpha != beta`` the path runs ``a ... alpha ... beta ... b``
    (both homes stay; a moving node hangs at least one below its anchor), so
    ``d >= d_Gi(alpha, beta) + [a moves] + [b moves]``; with one home, ``d >= 1``.
    """
    out = np.empty(len(pairs))
    eye = np.arange(prob.n)
    for i, (a, b) in enumerate(pairs):
        ca = np.flatnonzero(C[a])
        cb = np.flatnonzero(C[b])
        d = prob.dgi[np.ix_(ca, cb)] + (ca != eye[a])[:, None] + (cb != eye[b])[None, :]
        d = np.where(ca[:, None] == cb[None, :], 1, d)
        out[i] = d.min()
    return out


# The split bound's trials: heavy pairs (at least this share of the largest requirement) kept
# apart by the state, charged this share of their requirement at their least distance.
_SPLIT_HEAVY = (0.1, 0.02)
_SPLIT_SHARES = (1.0, 0.5)


def split_stay_bound(
    prob: Problem, stay: np.ndarray, move: np.ndarray, deadline: Deadline, only: tuple | None = None
) -> float:
    """:func:`stay_bound`, or better: heavy far pairs by their least distance, the rest by the cuts.

    ``T`` is linear in the requirements: for ``S = S1 + S2``, both non-negative,
    ``T_S = T_S1 + T_S2`` on every tree.  ``S1`` holds a share ``t`` of the heavy
    pairs that every tree of the state keeps ``L >= 2`` apart
    (:func:`pair_distances`), bounded by ``sum S1 L``; ``S2`` gets
    :func:`stay_bound`.  The cut bound charges such a pair about one edge though
    it spans ``L``; the distance bound alone charges the light rest as if the
    tree were a star.  The largest over a few splits is returned.
    """
    return split_stay_detail(prob, stay, move, deadline, only)[0]


def split_stay_detail(
    prob: Problem,
    stay: np.ndarray,
    move: np.ndarray,
    deadline: Deadline,
    only: tuple | None = None,
    target: float = _INF,
) -> tuple[float, tuple | None]:
    """:func:`split_stay_bound` and the split that gave it (``None``: no split, ``(heavy, t)`` otherwise).

    Stops trying splits once the bound reaches ``target`` (the search's cutoff:
    the state is pruned whatever the rest would add).

    ``only`` tries that one split alone (``(None, None)``: none), as a child state
    does with its parent's best: every split gives a valid bound, so trying fewer
    only weakens it, and the best split changes little from a state to its child.
    """
    if only is None or only[0] is None:
        best, which = stay_bound(prob, stay, move, deadline), None
        if only is not None:
            return best, which
    else:
        best, which = -_INF, None
    if (not np.isfinite(best) or best >= target) and only is None:
        return best, which
    S = prob.S
    top = float(S.max())
    if top <= 0:
        return max(best, 0.0), which
    C = homes(prob, stay, move)
    for heavy in _SPLIT_HEAVY if only is None else (only[0],):
        iu, ju = np.nonzero(np.triu(S >= heavy * top, 1))
        if len(iu) == 0 or len(iu) > 4 * prob.n:
            continue
        L = pair_distances(prob, C, np.column_stack([iu, ju]))
        far = L >= 2
        if not far.any():
            continue
        iu, ju, L = iu[far], ju[far], L[far]
        for t in _SPLIT_SHARES if only is None else (only[1],):
            w = t * S[iu, ju]
            value = float((w * L).sum()) + stay_bound(prob, stay, move, deadline, split_rest(S, iu, ju, w))
            if value > best:
                best, which = value, (heavy, t)
            if best >= target:
                return best, which
    if not np.isfinite(best) or best == -_INF:
        return stay_bound(prob, stay, move, deadline), None
    return best, which
