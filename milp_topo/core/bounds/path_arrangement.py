"""The path bound: with every degree limit at most 2 every tree is a path, and the best path is a subset DP.

A tree whose degrees are all at most 2 is a Hamiltonian path ``p_1, ..., p_n``.  With
unit edge lengths two robots are ``|i - j|`` apart, which is the number of the path's
``n - 1`` prefixes ``X_k = {p_1, ..., p_k}`` that separate them, so

``T(G) = sum_{k=1}^{n-1} S(X_k, V - X_k)``,

the requirement crossing each prefix cut.  The cost of a cut depends on the set
only, not on its order, so the least traffic over *all* paths (the weighted minimum
linear arrangement of ``S``) is the dynamic program over subsets
``F(X) = cut(X) + min_{v in X} F(X - v)``, ``F({}) = 0``, the answer
``min_v F(V - v)`` (the last cut, of ``V``, is empty).  It ignores the budgets, the
staying robots and the team budget, so it is a relaxation: a lower bound on every
feasible tree.  Measured (``models/degree_limits.md`` section 2c): uniform traffic
n = 20, d = 2, h_max 10 (seed 16): 6.09 against 5.21 for the counting bound, the best
tree known 6.93; on hotspot traffic the budgets bind and it is below the counting
bound (2.14 against 2.75).

Hand-written: no library of this field offers the minimum linear arrangement DP over
subsets (networkx and igraph have none); it is twenty vectorised numpy lines.  Its
``O(n 2^n)`` time and ``2^n`` floats of memory cap it at :data:`PATH_DP_MAX_N` robots
(n = 20: about 2-4 s and 100 MB on the shared 2-core machine).

References
----------
.. [1] ``PROBLEM.md`` section 9 (degree limits).
.. [2] J. Díaz, J. Petit, M. Serna, "A survey of graph layout problems", ACM
   Computing Surveys 34 (2002): the minimum linear arrangement and its subset DP.
"""

from __future__ import annotations

import numpy as np

from ..contract.result import NEVER, Deadline

__all__ = ["PATH_DP_MAX_N", "path_arrangement_bound"]

#: The largest ``n`` the subset DP runs at (``2^n`` states: n = 20 is about 8 MB per array).
PATH_DP_MAX_N = 20


def path_arrangement_bound(S: np.ndarray, *, deadline: Deadline = NEVER) -> tuple[float, bool]:
    """The least ``sum_{a<b} S[a, b] |pos(a) - pos(b)|`` over all orders of the robots: ``(value, exact)``.

    Proof.  See the module docstring: every path's traffic is the sum of its ``n - 1``
    prefix cuts, a cut's weight depends on the prefix set only, and ``F(X)`` is the
    least sum of the cuts of the first ``|X|`` prefixes over the orders that begin with
    ``X``; so ``min_v F(V - v)`` is the least traffic over all paths.  The layers are
    computed by the size of ``X``; when ``deadline`` passes after layer ``s``, the value
    is ``min_{|X| = s} F(X)``: every path's first ``s`` cuts already cost at least that,
    and its other cuts are not negative, so it is still a lower bound (``exact`` is
    then ``False``).  Above :data:`PATH_DP_MAX_N` robots it is not computed:
    ``(0.0, False)``.

    Parameters
    ----------
    S : numpy.ndarray
        The symmetric requirement matrix (``n x n``, zero diagonal, not negative).
    deadline : Deadline
        Looked at between layers.

    Returns
    -------
    tuple of (float, bool)
        The bound in ``S``'s units and whether every layer was computed.

    Examples
    --------
    >>> S = np.array([[0, 1, 1], [1, 0, 0], [1, 0, 0]], dtype=float)
    >>> path_arrangement_bound(S)  # robot 0 in the middle: 1 + 1
    (2.0, True)
    """
    S = np.asarray(S, dtype=float)
    n = len(S)
    if n <= 1:
        return 0.0, True
    if n > PATH_DP_MAX_N:
        return 0.0, False
    size = 1 << n
    inside = np.zeros(size)  # the requirement between the robots of X
    weight = np.zeros(size)  # the requirement of X's robots to everyone
    count = np.zeros(size, dtype=np.int8)
    row = S.sum(axis=1)
    for k in range(n):  # the masks with highest bit k, from those below it
        half = 1 << k
        to_k = np.zeros(half)  # S(k, X) for X within bits 0..k-1
        for j in range(k):
            b = 1 << j
            to_k[b : 2 * b] = to_k[:b] + S[k, j]
        inside[half : 2 * half] = inside[:half] + to_k
        weight[half : 2 * half] = weight[:half] + row[k]
        count[half : 2 * half] = count[:half] + 1
    cut = weight - 2.0 * inside
    del inside, weight
    order = np.argsort(count, kind="stable")
    starts = np.searchsorted(count[order], np.arange(n + 2))
    best = np.full(size, np.inf)
    best[0] = 0.0
    for s in range(1, n):  # F on the sets of s robots (V itself adds no cut)
        X = order[starts[s] : starts[s + 1]]
        least = np.full(len(X), np.inf)
        for v in range(n):
            has = ((X >> v) & 1).astype(bool)
            least[has] = np.minimum(least[has], best[X[has] ^ (1 << v)])
        best[X] = least + cut[X]
        if s < n - 1 and deadline.expired():
            return max(float(best[X].min()), 0.0), False
    return max(float(best[order[starts[n - 1] : starts[n]]].min()), 0.0), True
