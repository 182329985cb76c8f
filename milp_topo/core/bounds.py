"""The unconstrained optimum (eq. 3) and the global lower bound it gives.

With unit edge lengths, the Gomory-Hu cut tree of the symmetric requirement
``S = f + f^T`` is an optimum requirement spanning tree (Hu 1974), so its cost is
the optimum of eq. 3 and a lower bound for every budget and every root
(``PROBLEM.md`` section 4, fact 2).

References
----------
.. [1] T. C. Hu, "Optimum communication spanning trees", SIAM J. Comput. 3 (1974).
.. [2] Navaravong et al., eq. 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import networkx as nx
import numpy as np

from .instance import Instance

__all__ = ["GomoryHu", "gomory_hu", "gusfield_cut_tree", "gusfield_cut_tree_exact", "certified_min_cut"]

_CACHE_ATTR = "_gomory_hu_cache"


@dataclass(frozen=True)
class GomoryHu:
    """The Gomory-Hu tree of ``S`` and its aggregate traffic.

    Attributes
    ----------
    edges : list of (int, int)
        Tree edges as node indices.
    cost : float
        Its aggregate traffic: the unconstrained optimum.
    cut_sum : float
        The sum of its cut weights (equal to ``cost`` for a cut tree; kept as a
        check).
    flow_bound : float
        The sum of the certified maximum-flow values behind the tree's edges: a
        lower bound on the optimum of eq. 3 that needs no floating-point
        argument (each flow is feasible for the true capacities).  ``cost -
        flow_bound`` is the whole numerical uncertainty (<= 1e-12 relative, else
        the exact routine is used).
    """

    edges: list[tuple[int, int]]
    cost: float
    cut_sum: float
    flow_bound: float = 0.0


def gomory_hu(instance: Instance) -> GomoryHu:
    """Gomory-Hu cut tree of the instance's symmetric flows, cached on the instance.

    Gusfield's cut-tree algorithm ([3]_, program MGH) with ``n - 1`` minimum cuts
    from scipy's max-flow (:func:`certified_min_cut`); if the certified flows
    do not match the tree's cost to 1e-12 relative, the exact-integer networkx
    routine (:func:`gusfield_cut_tree_exact`) is used instead.
    ``networkx.gomory_hu_tree`` is not used for the tree: it returns an
    equivalent-flow tree that is not always a cut tree (networkx issue #3293),
    and such a tree can cost more than the optimum although its weights sum to
    the right value.  The cost is evaluated on the tree itself (edge form) and
    equals the sum of its cut weights.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0})
    >>> gomory_hu(inst).cost
    1.0

    References
    ----------
    .. [3] D. Gusfield, "Very simple methods for all pairs network flow
       analysis", SIAM J. Comput. 19 (1990), section 3.
    """
    cached = instance.__dict__.get(_CACHE_ATTR)
    if cached is not None:
        return cached
    from .evaluate import traffic
    from .trees import root_tree

    n = instance.n
    if n == 1:
        result = GomoryHu([], 0.0, 0.0, 0.0)
    else:
        S = instance.sym_flows
        parent, weight, flow = gusfield_cut_tree(S, certified=True)
        edges = [(v, int(parent[v])) for v in range(1, n)]
        cost = traffic(instance, root_tree(n, edges, 0))
        if cost - float(flow.sum()) > _CERT_RTOL * max(1.0, cost):
            # the certificate is too loose to call the tree optimal: exact arithmetic
            parent, weight = gusfield_cut_tree_exact(S)
            edges = [(v, int(parent[v])) for v in range(1, n)]
            cost = traffic(instance, root_tree(n, edges, 0))
            flow = weight
        result = GomoryHu(edges, cost, float(sum(weight[1:])), float(min(flow.sum(), cost)))
    instance.__dict__[_CACHE_ATTR] = result  # frozen dataclass: cache beside the fields
    return result


_CERT_RTOL = 1e-12


def gusfield_cut_tree(capacity: np.ndarray, *, certified: bool = False):
    """Gomory-Hu cut tree of a symmetric capacity matrix (Gusfield's program MGH).

    Returns ``parent`` (node ``0`` is the root) and ``weight[v]``, the value of
    the cut between ``v`` and ``parent[v]``; removing edge ``(v, parent[v])``
    splits the nodes along that cut.  The ``n - 1`` minimum cuts come from
    :func:`certified_min_cut` (scipy's max-flow on integer capacities, refined
    until exact to the last bits of the floats); with ``certified=True`` the
    certified flow values are returned as a third array.
    """
    n = len(capacity)
    cap = np.asarray(capacity, dtype=float)
    parent = np.zeros(n, dtype=np.int64)
    weight = np.zeros(n, dtype=float)
    flows = np.zeros(n, dtype=float)
    for s in range(1, n):
        t = int(parent[s])
        side, flow_value = certified_min_cut(cap, s, t)
        value = float(cap[np.ix_(side, ~side)].sum())
        weight[s] = value
        flows[s] = flow_value
        move = side & (parent == t)
        move[s] = False
        parent[move] = s
        if side[parent[t]] and t != 0:
            parent[s] = parent[t]
            parent[t] = s
            weight[s], weight[t] = weight[t], value
            flows[s], flows[t] = flows[t], flow_value
    if certified:
        return parent, weight, flows
    return parent, weight


def certified_min_cut(capacity: np.ndarray, s: int, t: int, *, rounds: int = 4) -> tuple[np.ndarray, float]:
    """A minimum ``s``-``t`` cut of an undirected capacity matrix, with a certified flow.

    scipy's ``maximum_flow`` works on 32-bit integers.  Each round scales the
    residual capacities so the largest node total fits, rounds them *down* (so
    the round's flow is feasible for the true capacities) and adds the round's
    maximum flow; the next round works on what is left, ``2^31`` times finer.
    The cut is the set reachable from ``s`` in the last round's residual
    network: a minimum cut of the rounded-down capacities, whose true value
    exceeds the certified flow only by the rounding of that last round.

    Returns
    -------
    side : numpy.ndarray of bool
        ``side[v]``: ``v`` is on ``s``'s side.
    flow_value : float
        The total certified flow (a lower bound on the minimum cut value).
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import breadth_first_order, maximum_flow

    n = len(capacity)
    net = np.zeros((n, n), dtype=float)  # antisymmetric net flow, |net| <= capacity
    total = 0.0
    side = np.zeros(n, dtype=bool)
    side[s] = True
    # No arc carries more than what is still missing to the best cut found, so
    # capping the residual there loses nothing and lets each round be 2^30 finer.
    missing = float(capacity[s].sum())
    for _ in range(rounds):
        # an absolute margin against the rounding of `capacity - net`
        margin = 4.0 * np.spacing(np.maximum(capacity, np.abs(net)))
        resid = np.minimum(np.maximum(capacity - net - margin, 0.0), missing)
        peak = float(resid.sum(axis=1).max())
        if peak <= 0.0:
            break
        scale = 2.0 ** (30 - math.frexp(peak)[1])  # node totals < 2^30
        units = np.floor(resid * scale).astype(np.int32)
        result = maximum_flow(sp.csr_array(units), s, t)
        flow = result.flow.toarray()
        net += flow / scale
        total += float(result.flow_value) / scale
        left = sp.csr_array((units.astype(np.int64) - flow > 0).astype(np.int8))
        reach = breadth_first_order(left, s, directed=True, return_predecessors=False)
        side = np.zeros(n, dtype=bool)
        side[reach] = True
        cut = float(capacity[np.ix_(side, ~side)].sum())
        missing = cut - total
        if missing <= 1e-15 * cut or result.flow_value == 0:
            break
        missing *= 1.0 + 1e-9  # the float sum `cut` may be a little low
    return side, total


def gusfield_cut_tree_exact(capacity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`gusfield_cut_tree` with networkx minimum cuts on exact integers (slow reference)."""
    n = len(capacity)
    exact = _exact_integers(capacity)
    g = nx.Graph()
    g.add_nodes_from(range(n))
    iu, ju = np.nonzero(np.triu(capacity, k=1))
    g.add_weighted_edges_from(((int(i), int(j), exact[i][j]) for i, j in zip(iu, ju, strict=True)), weight="capacity")
    parent = np.zeros(n, dtype=np.int64)
    weight = np.zeros(n, dtype=float)
    for s in range(1, n):
        t = int(parent[s])
        exact_value, (side_s, _) = nx.minimum_cut(g, s, t, capacity="capacity")
        value = float(capacity[np.ix_(sorted(side_s), [i for i in range(n) if i not in side_s])].sum())
        weight[s] = value
        for i in range(n):
            if i != s and i in side_s and parent[i] == t:
                parent[i] = s
        if parent[t] in side_s and t != 0:
            parent[s] = parent[t]
            parent[t] = s
            weight[s] = weight[t]
            weight[t] = value
    return parent, weight


def _exact_integers(a: np.ndarray) -> list[list[int]]:
    """The matrix scaled by one power of two so that every entry is an exact integer.

    networkx's minimum cut reads the cut off saturated arcs (``flow ==
    capacity``); with float capacities rounding hides saturation and returns a
    side that is not a minimum cut.  Python integers are exact at any size.
    """
    finite = a[a > 0]
    if finite.size == 0:
        return [[0] * len(a) for _ in range(len(a))]
    shift = max(53 - math.frexp(float(x))[1] for x in np.unique(finite))
    shift = max(shift, 0)
    return [[int(Fraction(float(x)) * (1 << shift)) for x in row] for row in a]
