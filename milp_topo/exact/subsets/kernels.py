"""The subset DP's inner loops over bit masks, compiled by numba.

Every array is indexed by a bit mask over the ``m`` movable robots (``2^m``
entries); ``inf`` marks a set that cannot be built.  The loops enumerate the
submasks of a mask (``A = (A - 1) & X``), ``3^m`` pairs in the worst case, which
is why they are compiled: at ``m = 16`` one min-plus product is 43 million pairs,
about a minute in Python and a tenth of a second here (``models/degree_limits.md``
section 8).  Every value is a sum of non-negative cut weights, which the loops use
to skip pairs that cannot win.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["min_plus", "blocks", "subtrees", "cut_weights", "linear_weights"]


@njit(cache=True)
def min_plus(f, g, universe, budget):  # pragma: no cover - compiled; tested through its callers
    """``h[X] = min over A subset of X of f[A] + g[X - A]``, for ``X`` a subset of ``universe``.

    The outer loop runs over the finite entries of ``f`` (the sparser side is passed
    as ``f`` by the caller), the inner over the subsets of what is left.  At most
    ``budget`` pairs are enumerated (the caller's time limit): returns ``(h, pairs)``,
    ``pairs > budget`` when it stopped short.
    """
    h = np.full(f.size, np.inf)
    pairs = 0
    A = universe
    while True:
        fa = f[A]
        if fa < np.inf:
            rest = universe & ~A
            pairs += 1 << _popcount(rest)
            if pairs > budget:
                return h, pairs
            B = rest
            while True:
                gb = g[B]
                if gb < np.inf:
                    v = fa + gb
                    if v < h[A | B]:
                        h[A | B] = v
                if B == 0:
                    break
                B = (B - 1) & rest
        if A == 0:
            break
        A = (A - 1) & universe
    return h, pairs


@njit(cache=True)
def _popcount(x):  # pragma: no cover - compiled
    count = 0
    while x:
        x &= x - 1
        count += 1
    return count


@njit(cache=True)
def blocks(T, F, universe, unlimited, budget):  # pragma: no cover - compiled
    """One more block: ``H[X] = min over A subset of X holding X's lowest robot of T[A] + F[X - A]``; ``H[0] = 0``.

    With ``F`` the forests of at most ``k - 1`` subtrees this gives those of at most
    ``k`` (each forest counted once, by the block of its lowest robot).  With
    ``unlimited`` the rest is ``H`` itself, filled in increasing order of ``X``:
    forests of any number of subtrees (``F`` is not read).  ``budget``: as for
    :func:`min_plus`, returns ``(H, pairs)``.
    """
    H = np.full(T.size, np.inf)
    H[0] = 0.0
    G = H if unlimited else F
    pairs = 0
    for X in range(1, universe + 1):
        if X & ~universe:
            continue
        low = X & -X
        rest = X ^ low
        pairs += 1 << _popcount(rest)
        if pairs > budget:
            return H, pairs
        best = np.inf
        B = rest
        while True:
            t = T[B | low]
            if t < best:
                v = t + G[rest ^ B]
                if v < best:
                    best = v
            if B == 0:
                break
            B = (B - 1) & rest
        H[X] = best
    return H, pairs


@njit(cache=True)
def subtrees(cut, below, row_of, may_root, universe, m):  # pragma: no cover - compiled
    """``T[X] = cut[X] + min over v in X that may be a subtree's root here of below[row_of[v], X - v]``.

    ``below[k]`` holds the forests of at most ``k``-th limit's subtrees one level down;
    ``row_of[v]`` is the row for robot ``v``'s own limit of children.
    """
    T = np.full(cut.size, np.inf)
    for X in range(1, universe + 1):
        if X & ~universe:
            continue
        best = np.inf
        for v in range(m):
            bit = 1 << v
            if X & bit and may_root[v]:
                w = below[row_of[v], X ^ bit]
                if w < best:
                    best = w
        if best < np.inf:
            T[X] = cut[X] + best
    return T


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
