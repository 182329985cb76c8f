"""The subset DP's inner loops over bit masks, compiled by numba.

Every table has a row for each bit mask over the ``m`` movable robots (``2^m``
rows) and a column for each hop count (the least traffic with at most that many
hops; one column when hops are not counted); ``inf`` marks what cannot be built.  The loops enumerate the
submasks of a mask (``A = (A - 1) & X``), ``3^m`` pairs in the worst case, which
is why they are compiled: at ``m = 16`` one min-plus product is 43 million pairs,
about a minute in Python and a tenth of a second here (``models/degree_limits.md``
section 8).  Every value is a sum of non-negative cut weights, which the loops use
to skip pairs that cannot win.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["join", "blocks", "subtrees", "cut_weights", "linear_weights", "index_weights"]


@njit(cache=True)
def join(f, g, f_to_g, f_out, g_out, need_f, need_g, rows, budget):  # pragma: no cover - compiled
    """The min-plus product of two tables of different rows: ``h[f_out[A] | g_out[B]] = min f[A] + g[B]``.

    ``f`` and ``g`` range over their own open robots (``layout.Layout``); the robots
    they share are the bits of ``f_to_g[A]`` in ``g``'s rows, and ``B`` never holds
    one of ``A``'s.  ``f_out`` and ``g_out`` give each row's part of the result's row
    (the robots the result has closed map to nothing there), ``need_f`` the robots
    closed by this join that only ``f`` can hold (every ``A`` holds them), ``need_g``
    those ``g`` can hold (each is in ``A`` or ``B``).  The outer loop runs over the
    finite rows of ``f`` (the caller passes the sparser side as ``f``), the inner over
    the ``B`` left.  At most ``budget`` pairs of rows are enumerated (the caller's
    time limit): returns ``(h, pairs)``, ``pairs > budget`` when it stopped short.
    """
    K1 = f.shape[1]
    h = np.full((rows, K1), np.inf)
    gfull = g.shape[0] - 1
    pairs = 0
    for A in range(f.shape[0]):
        if f[A, K1 - 1] == np.inf or (A & need_f) != need_f:
            continue
        ov = f_to_g[A]
        req = need_g & ~ov
        free = gfull & ~ov & ~req
        pairs += (1 << _popcount(free)) * K1
        if pairs > budget:
            return h, pairs
        XA = f_out[A]
        s = free
        while True:
            B = req | s
            if g[B, K1 - 1] < np.inf:
                X = XA | g_out[B]
                if K1 == 1:
                    v = f[A, 0] + g[B, 0]
                    if v < h[X, 0]:
                        h[X, 0] = v
                else:
                    _join(h, X, f, A, g, B)
            if s == 0:
                break
            s = (s - 1) & free
    return h, pairs


@njit(cache=True)
def _join(h, X, f, A, g, B):  # pragma: no cover - compiled
    """``h[X, k] = min(h[X, k], min over a <= k of f[A, a] + g[B, k - a])`` for every hop count ``k``.

    The tables are not negative, so a term whose first part already reaches the best is skipped.
    """
    for k in range(h.shape[1]):
        best = h[X, k]
        for a in range(k + 1):
            fa = f[A, a]
            if fa < best:
                v = fa + g[B, k - a]
                if v < best:
                    best = v
        h[X, k] = best


@njit(cache=True)
def _popcount(x):  # pragma: no cover - compiled
    count = 0
    while x:
        x &= x - 1
        count += 1
    return count


@njit(cache=True)
def blocks(T, F, universe, unlimited, budget):  # pragma: no cover - compiled
    """One more block: ``H[X, k] = min over A holding X's lowest robot, a <= k, of T[A, a] + F[X - A, k - a]``.

    ``H[0, :] = 0``.  With ``F`` the forests of at most ``j - 1`` subtrees this gives
    those of at most ``j`` (each forest counted once, by the block of its lowest
    robot).  With ``unlimited`` the rest is ``H`` itself, filled in increasing order
    of ``X``: forests of any number of subtrees (``F`` is not read).  ``budget``: as
    for :func:`join`, returns ``(H, pairs)``.
    """
    K1 = T.shape[1]
    H = np.full(T.shape, np.inf)
    H[0, :] = 0.0
    G = H if unlimited else F
    pairs = 0
    for X in range(1, universe + 1):
        if X & ~universe:
            continue
        low = X & -X
        rest = X ^ low
        pairs += (1 << _popcount(rest)) * K1
        if pairs > budget:
            return H, pairs
        B = rest
        if K1 == 1:  # hops not counted
            best = np.inf
            while True:
                t = T[B | low, 0]
                if t < best:
                    v = t + G[rest ^ B, 0]
                    if v < best:
                        best = v
                if B == 0:
                    break
                B = (B - 1) & rest
            H[X, 0] = best
            continue
        while True:
            A = B | low
            if T[A, K1 - 1] < np.inf and G[rest ^ B, K1 - 1] < np.inf:
                _join(H, X, T, A, G, rest ^ B)
            if B == 0:
                break
            B = (B - 1) & rest
    return H, pairs


@njit(cache=True)
def subtrees(cut, below, row_of, may_root, hop_of, universe, m, budget):  # pragma: no cover - compiled
    """``T[X, k] = cut[X] + min over v in X of below[row_of[v], X - v, k - hop_of[v]]``.

    ``v`` ranges over the robots that may be a subtree's root at this depth (``may_root``).

    ``below[r]`` holds the forests one level down with at most the ``r``-th limit's
    subtrees; ``row_of[v]`` is the row for robot ``v``'s own limit of children, and
    ``hop_of[v]`` its movement when it is the root here (0 when hops are not counted).
    At most ``budget`` (set, root, hop count) triples are tried, as :func:`join`
    counts its pairs: returns ``(T, pairs)``, ``pairs > budget`` when it stopped short
    (``2^m m K`` at most: a second or two at ``m = 20`` with many hop columns).
    """
    K1 = below.shape[2]
    T = np.full((cut.size, K1), np.inf)
    pairs = 0
    for X in range(1, universe + 1):
        if X & ~universe:
            continue
        for v in range(m):
            bit = 1 << v
            if X & bit and may_root[v]:
                hv = hop_of[v]
                pairs += K1 - hv
                for k in range(hv, K1):
                    w = cut[X] + below[row_of[v], X ^ bit, k - hv]
                    if w < T[X, k]:
                        T[X, k] = w
        if pairs > budget:
            return T, pairs
    return T, pairs


def cut_weights(S: np.ndarray, total: np.ndarray) -> np.ndarray:
    """``cut[X] = S(X, V - X)`` for every set ``X`` of the ``m`` robots of ``S``'s rows (numpy, ``O(m 2^m)``).

    ``S`` is the requirement among the ``m`` robots, ``total[v]`` robot ``v``'s whole
    requirement (to every node).  ``cut[X + v] = cut[X] + total[v] - 2 S(v, X)``.
    """
    m = S.shape[0]
    cut = np.zeros(1 << m)
    for b in range(m):
        size = 1 << b
        cut[size : 2 * size] = cut[:size] + total[b] - 2.0 * linear_weights(S[b, :b])
    return cut


def linear_weights(w: np.ndarray) -> np.ndarray:
    """``out[X] = sum of w[v] over v in X``, for every set of the ``len(w)`` robots."""
    out = np.zeros(1 << len(w))
    for b, x in enumerate(w):
        size = 1 << b
        out[size : 2 * size] = out[:size] + x
    return out


def index_weights(w: np.ndarray) -> np.ndarray:
    """``out[X] = sum of w[v] over v in X`` in integers (``w[v]`` a bit of another table's rows, or 0)."""
    out = np.zeros(1 << len(w), dtype=np.int64)
    for b, x in enumerate(w):
        size = 1 << b
        out[size : 2 * size] = out[:size] + int(x)
    return out
