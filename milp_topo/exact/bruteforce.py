"""Exhaustive search over all labelled trees (Pruefer sequences), for small ``n``.

Independent of every other solver: it decodes each of the ``n^(n-2)`` trees, tests
feasibility with its own lean implementation of eq. 5 and keeps the cheapest.  It
is the ground truth the tests hold the exact methods to; the winner is re-checked
by the one evaluator before it is reported.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..core.instance import Instance
from ..core.result import Deadline, RawResult, Termination
from ..core.trees import prufer_to_edges
from ..errors import InstanceError

__all__ = ["brute_force", "MAX_BRUTE_N"]

MAX_BRUTE_N = 9


def brute_force(instance: Instance, root: int) -> tuple[np.ndarray, float, int]:
    """Optimal feasible tree by enumeration.

    Returns
    -------
    parent : numpy.ndarray
        An optimal tree (the first found in Pruefer order among ties).
    cost : float
        Its aggregate traffic.
    feasible_count : int
        How many labelled trees are feasible.

    Raises
    ------
    InstanceError
        If ``n > MAX_BRUTE_N`` (``9^7 = 4.8`` million trees is the practical limit).
    """
    n = instance.n
    if n > MAX_BRUTE_N:
        raise InstanceError(instance.source, "nodes", f"brute force enumerates n^(n-2) trees; n={n} > {MAX_BRUTE_N}")
    pi = instance.initial_parent(root).tolist()
    if n <= 2:
        return np.array(pi), _cost_of(instance, pi), 1
    dist = instance.gi_distances.tolist()
    caps = instance.budget_caps().tolist()
    limited = [b is not None for b in instance.budgets]
    S = instance.sym_flows
    pairs = [(a, b, float(S[a, b])) for a in range(n) for b in range(a + 1, n) if S[a, b] > 0]

    best_cost = np.inf
    best_parent: list[int] | None = None
    feasible = 0
    for seq in itertools.product(range(n), repeat=n - 2):
        adj: list[list[int]] = [[] for _ in range(n)]
        for u, v in prufer_to_edges(seq, n):
            adj[u].append(v)
            adj[v].append(u)
        parent = [-1] * n
        depth = [0] * n
        anc = [0] * n  # bitmask of ancestors-or-self
        order = [root]
        anc[root] = 1 << root
        parent[root] = root  # sentinel while traversing
        for u in order:
            for w in adj[u]:
                if parent[w] == -1 and w != root:
                    parent[w] = u
                    depth[w] = depth[u] + 1
                    anc[w] = anc[u] | (1 << w)
                    order.append(w)
        parent[root] = -1
        stays = [False] * n
        anchor = [-1] * n
        stays[root] = True
        ok = True
        for v in order[1:]:
            p = parent[v]
            if stays[p] and pi[v] == p:
                stays[v] = True
                continue
            a = p if stays[p] else anchor[p]
            anchor[v] = a
            if limited[v] and dist[v][a] + depth[v] - depth[a] - 2 > caps[v]:
                ok = False
                break
        if not ok:
            continue
        feasible += 1
        cost = 0.0
        for a, b, s in pairs:
            common = (anc[a] & anc[b]).bit_count() - 1
            cost += s * (depth[a] + depth[b] - 2 * common)
        if cost < best_cost - 1e-12:
            best_cost = cost
            best_parent = parent
    assert best_parent is not None  # the initial tree is always feasible
    return np.array(best_parent, dtype=np.int64), float(best_cost), feasible


def _cost_of(instance: Instance, parent: list[int]) -> float:
    from ..core.evaluate import traffic

    return traffic(instance, np.array(parent, dtype=np.int64))


def solve_brute(instance: Instance, root: int, *, deadline: Deadline, seed: int | None = None) -> RawResult:
    """Method ``brute``: enumeration as a raw result (``deadline`` and ``seed`` unused: it always finishes)."""
    parent, cost, count = brute_force(instance, root)
    return RawResult(
        parent=parent,
        termination=Termination.PROVEN,
        objective=cost,
        info={"feasible_trees": count, "trees": instance.n ** max(instance.n - 2, 0)},
    )
