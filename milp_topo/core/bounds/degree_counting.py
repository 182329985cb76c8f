"""A lower bound that knows the degree limits: few robots can be near any robot.

Every bound before this one in :data:`~milp_topo.core.bounds.cascade.BOUNDS` is a bound
of the problem *without* degree limits (``models/bounds.md``): with unit edge
lengths the cut bounds charge a heavy pair about one edge, as if any robot could hold
every link.  With degree limits a robot ``v`` of degree ``k`` has ``k`` robots at one
hop, at most ``k (c - 1)`` at two, ``k (c - 1)^2`` at three (``c`` the largest limit of
the others), so its row of requirements, heaviest first, must reach far.

:func:`degree_counting_bound`: for every robot ``v`` and every degree ``k`` it may have,
``f_v(k)``, the least ``sum_x S[v, x] delta_x`` over distances ``delta_x >= L(v, x)``
(the budgets' least distances, ``models/bounds.md`` 1b; exact between two robots that
stay) with at most ``N_j = k (c - 1)^(j - 1)`` robots at each distance ``j``; then the
least ``sum_v f_v(k_v)`` over the degree sequences of a tree (``sum_v k_v = 2 (n - 1)``,
each ``k_v`` between its fixed part and its limit), by dynamic programming.  Half of it
bounds the traffic: ``T = 1/2 sum_v sum_x S[v, x] d(v, x)``.

The proof is in ``models/degree_limits.md`` section 2 and in :func:`degree_counting_bound`'s
docstring.  It is the strongest bound of the table when every tree is nearly a path
(``d = 2``: uniform traffic n = 20, h_max 10: 416.5 against the cascade's 262.0,
normalised) and below the cut bounds when the limits leave room (``d >= 3``, where the
placement rows of the model, ``exact/milp/degree_rows.py``, do the work).

:func:`path_arrangement_bound`: with every limit at most 2 every tree is a Hamiltonian
path, whose traffic (unit edge lengths) is the sum of its ``n - 1`` prefix cuts
``S(X_k, V - X_k)``; a cut's weight depends on the prefix set only, so the least traffic
over all paths (the weighted minimum linear arrangement) is a dynamic program over subsets,
``F(X) = cut(X) + min_{v in X} F(X - v)``.  It ignores the budgets, so it bounds every
feasible tree.  Measured (``models/degree_limits.md`` section 2c): uniform traffic n = 20,
d = 2, h_max 10, seed 16: 6.09 against 5.21 for the counting, best tree known 6.93; on
hotspot traffic the budgets bind and it is below the counting (2.14 against 2.75).
Hand-written: no library of this field offers the subset DP for the minimum linear
arrangement (networkx and igraph have none); ``O(n 2^n)`` time and ``2^n`` floats cap it
at :data:`PATH_DP_MAX_N` robots (n = 20: 2-4 s and about 100 MB on the loaded machine).

References
----------
.. [1] ``PROBLEM.md`` section 9 (degree limits); section 3 (non-moving set).
.. [2] A. Veremyev, M. Goubko, "Mixed-integer approaches to constrained optimum
   communication spanning tree problem" (2021): distance-based formulations of this
   problem with vertex-degree limits; the counting argument is the one their
   distance variables obey.
.. [3] J. Díaz, J. Petit, M. Serna, "A survey of graph layout problems", ACM Computing
   Surveys 34 (2002): the minimum linear arrangement and its subset DP.
"""

from __future__ import annotations

import numpy as np

from ..contract.result import NEVER, Deadline
from ..instance.instance import Instance
from .distance import least_distances
from .nonmoving import forced_nonmoving

__all__ = [
    "degree_counting_bound",
    "row_counting_bound",
    "level_capacities",
    "pair_capacities",
    "path_arrangement_bound",
    "PATH_DP_MAX_N",
]


def level_capacities(k: int, branch: int, n: int) -> np.ndarray:
    """``N_j`` for ``j = 1..n-1``: at most ``k (branch - 1)^(j - 1)`` robots at distance ``j`` (capped at ``n``).

    ``k``: the robot's degree; ``branch``: the largest degree limit of the others.

    Examples
    --------
    >>> level_capacities(3, 3, 20)[:4].tolist()
    [3, 6, 12, 20]
    """
    caps = np.zeros(max(n - 1, 1), dtype=np.int64)
    cap = k
    for j in range(len(caps)):
        caps[j] = min(cap, n)
        cap = min(cap * max(branch - 1, 0), n)
    return caps


def pair_capacities(caps: np.ndarray) -> np.ndarray:
    """``P_k`` for ``k = 1..n-1``: at most so many pairs are ``k`` apart in a tree with these degree limits.

    A tree has ``n - 1`` pairs one apart, and ``sum_v C(deg(v), 2)`` two apart (the
    middle robot of such a pair is unique), at most the largest such sum over degree
    sequences (``deg(v) <= caps[v]``, the ``2 (n - 1)`` links on the largest limits
    first: the sum is convex in each degree).  Further, half the robots' counts:
    ``1/2 sum_v deg(v) (c - 1)^(k - 1) = (n - 1) (c - 1)^(k - 1)``, ``c`` the largest
    limit (:func:`level_capacities`' lemma).  With every limit at most 2 every tree is a
    path, which has exactly ``n - k`` pairs ``k`` apart.

    Examples
    --------
    >>> pair_capacities(np.array([2, 2, 2, 2])).tolist()
    [3, 2, 1]
    >>> pair_capacities(np.array([3, 3, 3, 3, 3])).tolist()
    [4, 4, 10, 10]
    """
    n = len(caps)
    caps = np.minimum(np.asarray(caps, dtype=np.int64), n - 1)
    if n < 2:
        return np.zeros(0, dtype=np.int64)
    if caps.max() <= 2:
        return np.arange(n - 1, 0, -1, dtype=np.int64)
    degree = np.ones(n, dtype=np.int64)
    extra = 2 * (n - 1) - n
    for v in np.argsort(-caps, kind="stable").tolist():
        add = max(0, min(extra, int(caps[v]) - 1))
        degree[v] += add
        extra -= add
    out = np.zeros(n - 1, dtype=np.int64)
    c = int(caps.max())
    pairs = n * (n - 1) // 2
    reach = n - 1  # (n - 1) (c - 1)^(j - 1) for the distance j = 1, 2, ...
    for j in range(1, n):
        out[j - 1] = reach
        reach = min(reach * (c - 1), pairs)
    if n > 2:
        out[1] = min(out[1], int((degree * (degree - 1) // 2).sum()))
    return out


def row_counting_bound(
    weights: np.ndarray, release: np.ndarray, capacity: np.ndarray, fixed: np.ndarray | None = None
) -> float:
    """``min sum_x w_x delta_x`` over integers ``delta_x >= release_x`` with at most ``capacity[j - 1]`` at each ``j``.

    ``fixed`` (optional, a boolean mask): those items sit exactly at their ``release``
    (a distance every feasible tree has); ``inf`` when they alone overfill a level.

    Heaviest first, each free item takes the first level at or after its release with
    room left.  That is optimal: if an optimal assignment gives the heaviest item
    ``x`` a later level ``j'`` than that first level ``j``, the item ``y`` it finds at
    ``j`` (if any) is no heavier and was released by ``j <= j'``, so exchanging them
    changes the sum by ``(j' - j)(w_y - w_x) <= 0``, and the rest is the same problem
    with one item and one place fewer.  ``inf`` when the levels cannot hold every item.

    Examples
    --------
    >>> row_counting_bound(np.array([5.0, 1.0, 1.0]), np.array([1, 1, 1]), np.array([1, 2]))
    9.0
    >>> row_counting_bound(np.array([1.0, 5.0]), np.array([1, 2]), np.array([1, 1, 1]))
    11.0
    """
    m = len(capacity)
    left = capacity.astype(np.int64).copy()
    total = 0.0
    free = np.ones(len(weights), dtype=bool)
    if fixed is not None and fixed.any():
        at = release[fixed] - 1
        if (at >= m).any():
            return float("inf")
        np.subtract.at(left, at, 1)
        if (left < 0).any():
            return float("inf")
        total += float(weights[fixed] @ release[fixed])
        free = ~fixed
    nxt = list(range(m + 1))  # union-find: the first level at or after j with room (m: none)

    def find(j: int) -> int:
        root = j
        while nxt[root] != root:
            root = nxt[root]
        while nxt[j] != root:
            nxt[j], j = root, nxt[j]
        return root

    for j in range(m):
        if left[j] <= 0:
            nxt[j] = j + 1
    idx = np.flatnonzero(free)
    order = idx[np.argsort(-weights[idx], kind="stable")]
    for x in order.tolist():
        j = find(min(int(release[x]) - 1, m))
        if j >= m:
            return float("inf")
        total += float(weights[x]) * (j + 1)
        left[j] -= 1
        if left[j] == 0:
            nxt[j] = j + 1
    return total


def degree_counting_bound(instance: Instance, root: int, *, deadline: Deadline = NEVER) -> tuple[float, bool]:
    """The counting bound on the traffic with degree limits, in the instance's units: ``(value, exact)``.

    Proof.  Let ``G`` be a feasible tree, ``k_v`` the degree of ``v`` in it and ``c_v``
    the largest degree limit among the other robots (``n`` where unlimited).  In a tree
    each robot at distance ``j + 1`` from ``v`` has exactly one neighbour at distance
    ``j``, and each robot ``x`` at distance ``j >= 1`` has one neighbour at distance
    ``j - 1``, so at most ``deg(x) - 1 <= c_v - 1`` at ``j + 1``: by induction at most
    ``k_v (c_v - 1)^(j - 1)`` robots are at distance ``j``.  Every pair is at least
    ``L(v, x)`` apart (``models/bounds.md`` 1b: the budgets' least distance, valid in
    every feasible tree), and two robots that every feasible tree keeps in place
    (:func:`~milp_topo.core.bounds.nonmoving.forced_nonmoving`) are exactly ``d_Gi`` apart
    (the non-moving set is a ``Gi`` subtree with its ``Gi`` edges).  So
    ``R_v(G) = sum_x S[v, x] d_G(v, x) >= f_v(k_v)``, the least of
    :func:`row_counting_bound` under those facts.  ``k_v`` lies between ``v``'s fixed
    degree (its parent link unless it is the root, and its children that stay) and its
    limit, and the degrees of a tree sum to ``2 (n - 1)``; so
    ``T(G) = 1/2 sum_v R_v(G) >= 1/2 min {sum_v f_v(k_v)}`` over such sequences, which a
    dynamic program over the robots and the degree used so far computes exactly.
    Second, the pairs all at once: at most :func:`pair_capacities` ``P_k`` of them are
    ``k`` apart, each at least ``L`` apart and those of two staying robots exactly ``d_Gi``,
    so ``T(G) >= min sum_p S_p delta_p`` over such distances (:func:`row_counting_bound`
    over the pairs).  The bound is the larger of the two; and when every limit is at
    most 2 (every tree a path) and ``n <= PATH_DP_MAX_N``, of those and the least
    traffic over all paths (:func:`path_arrangement_bound`).

    Without degree limits the bound is not computed: ``(0.0, True)`` (valid, and the
    cut bounds are stronger there).  ``deadline`` is looked at between robots; the
    robots not reached get ``f_v(k) = sum_x S[v, x] L(v, x)`` (the same facts without
    the counting), still valid, and ``exact`` is then ``False``.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], root=0, default_budget=None,
    ...                        flows={(0, 1): 1.0, (0, 2): 1.0, (0, 3): 1.0}, default_max_degree=2)
    >>> degree_counting_bound(inst, 0)  # every tree a path: the best path, 1-0-2-3 or 2-0-1-3 (the optimum)
    (4.0, True)
    >>> wider = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], root=0, default_budget=None,
    ...                         flows={(0, 1): 1.0, (0, 2): 1.0, (0, 3): 1.0}, max_degree=[3, 2, 2, 2])
    >>> degree_counting_bound(wider, 0)  # the star at 0 (cost 3) is allowed now: the counting alone
    (3.0, True)
    """
    n = instance.n
    if not instance.has_degree_limits or n <= 2:
        return 0.0, True
    S = instance.normalized.sym_flows
    L = least_distances(instance, root)
    forced = forced_nonmoving(instance, root)
    caps = np.minimum(instance.degree_caps(), n - 1)
    pi = instance.initial_parent(root)
    fixed_degree = (pi >= 0).astype(np.int64)
    kept = np.flatnonzero(forced & (pi >= 0))
    np.add.at(fixed_degree, pi[kept], 1)
    order = np.argsort(-caps, kind="stable")
    top, second = int(caps[order[0]]), int(caps[order[1]])
    exact = True
    f = np.full((n, n), np.inf)  # f[v, k]
    for v in range(n):
        others = np.flatnonzero(np.arange(n) != v)
        w, rel = S[v, others], L[v, others].astype(np.int64)
        lo, hi = max(1, int(fixed_degree[v])), int(caps[v])
        if deadline.expired():
            exact = False
            f[v, lo : hi + 1] = float(w @ rel)
            continue
        pinned = forced[others] if forced[v] else None
        branch = second if int(order[0]) == v else top
        for k in range(lo, hi + 1):
            f[v, k] = row_counting_bound(w, rel, level_capacities(k, branch, n), pinned)
    value = 0.5 * _least_degree_sequence(f, fixed_degree, caps, 2 * (n - 1))
    # the pairs all at once: no more than P_k of them k apart (pair_capacities), the same facts per pair
    iu, ju = np.triu_indices(n, k=1)
    pinned = forced[iu] & forced[ju]
    value = max(value, row_counting_bound(S[iu, ju], L[iu, ju].astype(np.int64), pair_capacities(caps), pinned))
    if not np.isfinite(value):  # the counts fit no tree: no tree meets the limits
        return 0.0, exact
    if int(caps.max()) <= 2 and n <= PATH_DP_MAX_N:  # every tree a path: the best path of all
        path, done = path_arrangement_bound(S, deadline=deadline)
        value, exact = max(value, path), exact and done
    return max(value, 0.0) * instance.flow_scale, exact


def _least_degree_sequence(f: np.ndarray, low: np.ndarray, high: np.ndarray, total: int) -> float:
    """``min sum_v f[v, k_v]`` over ``low_v <= k_v <= high_v`` (at least 1) with ``sum_v k_v = total``."""
    best = np.full(total + 1, np.inf)
    best[0] = 0.0
    for v in range(len(f)):
        nxt = np.full(total + 1, np.inf)
        for k in range(max(1, int(low[v])), int(high[v]) + 1):
            if np.isfinite(f[v, k]):
                np.minimum(nxt[k:], best[: total + 1 - k] + f[v, k], out=nxt[k:])
        best = nxt
    return float(best[total])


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
    value : float
        The bound in ``S``'s units.
    exact : bool
        Whether every layer was computed.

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
