"""The bnb's own counting bound for degree limits (``models/bnb.md`` section 3c).

In a tree where every node ``w`` has at most ``cap(w)`` links, a node ``v`` has at
most ``cap(v)`` nodes at distance 1 and, each of those having at most
``Delta - 1`` links away from ``v`` (``Delta`` the largest limit of the other
nodes), at most ``cap(v) (Delta - 1)^(k-1)`` at distance ``k``.  So ``v``'s row of
requirements, sorted decreasingly, is charged at least the distances of these
shells in order: the heaviest partners at distance 1, the next at 2, and so on.
Every pair is in two rows, so half the sum of the rows' least charges is a
lower bound on every tree that meets the limits (budgets or not).

Written for the bnb from the counting argument of issue 24; it shares no code
with the package's bound cascade.
"""

from __future__ import annotations

import numpy as np

__all__ = ["counting_bound"]


def counting_bound(S: np.ndarray, cap: np.ndarray) -> float:
    """Half the sum over nodes of their sorted requirements charged their least shell distances.

    Examples
    --------
    Three nodes with two links each may all see both partners at distance 1 as far
    as one row can tell (the path costs 4); with one link each no tree exists.

    >>> S = np.ones((3, 3)) - np.eye(3)
    >>> counting_bound(S, np.array([2, 2, 2]))
    3.0
    >>> counting_bound(S, np.array([1, 1, 1]))
    inf
    """
    n = len(S)
    if n < 2:
        return 0.0
    total = 0.0
    cap = np.minimum(np.asarray(cap, dtype=np.int64), n - 1)
    for v in range(n):
        others = np.delete(cap, v)
        big = int(others.max()) if len(others) else 1
        row = np.sort(np.delete(S[v], v))[::-1]
        dist = np.empty(n - 1)
        filled, k, width = 0, 1, int(cap[v])
        while filled < n - 1:
            if width <= 0:
                return float("inf")  # v cannot reach everyone: no tree meets the limits
            take = min(width, n - 1 - filled)
            dist[filled : filled + take] = k
            filled += take
            k += 1
            width *= max(big - 1, 0)
        total += float(row @ dist)
    return 0.5 * total
