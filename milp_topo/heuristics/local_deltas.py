"""One node's subtree-move deltas in ``O(|X| n + n)``: sums along the tree instead of products with ``Z``.

:meth:`~milp_topo.core.tree.state.TreeState.move_deltas` computes the change of the
traffic when ``v``'s subtree ``X`` is hung below each node ``u`` from four
matrix-vector products with the ``n x n`` ancestor matrix ``Z`` (about 128 MB read
per call at n = 2000, 52 ms).  A local-search pass computes it again for every node
it visits after its first move: 1214 calls, 64 s of the default command on the
n = 2000 hotspot instance (``benchmarks/results/bench_scale.md``).  Each product is
a sum along the tree:

- ``a = Z sX`` (``a[w] = S(X, sub(w))``): ``sX`` summed up the tree, children into
  parents in reverse breadth-first order;
- ``delta[u] = lose_p + sum over u's ancestors-or-self w of f[w]``, where
  ``f[w] = -lose[w]`` on the old parent's path to the root and ``gain[w]`` off it:
  the three products ``(lose * on_p) Z``, ``gain Z`` and ``(gain * on_p) Z`` of
  ``move_deltas`` combined (``gain - (lose + gain) on_p``), summed down the tree in
  breadth-first order.

The same formula; only the order of the float additions differs (checked against
``move_deltas`` on random trees, and the whole local search against it, in
``tests/test_local_deltas.py``).  The two passes are plain Python loops over lists:
``n`` scalar additions each, about 0.3 ms at n = 2000, where numpy per tree level
would pay a call per level (a path of ``n`` nodes has ``n`` levels) and no graph
library sums a vector along a rooted tree.
"""

from __future__ import annotations

import numpy as np

from ..core.tree.state import TreeState

__all__ = ["node_move_deltas"]


def node_move_deltas(state: TreeState, v: int) -> np.ndarray:
    """``state.move_deltas(v)``, by sums along the tree (``O(|X| n)`` for ``sX``, then ``O(n)``).

    Entries for ``u`` in ``v``'s subtree and for the current parent are ``inf``.

    Examples
    --------
    >>> from milp_topo.core.instance.instance import Instance
    >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("B", "C")], flows={("A", "C"): 1.0})
    >>> st = TreeState(inst, np.array([-1, 0, 1]))
    >>> node_move_deltas(st, 2).tolist()  # C below A: one hop instead of two
    [-1.0, inf, inf]
    """
    S = state.instance.sym_flows
    in_x = state.z[v]
    s_x = S[in_x].sum(axis=0)
    tot = float(s_x.sum())
    sxx = float(s_x[in_x].sum())
    order = state.order
    par = state.parent.tolist()
    root = state.root
    up = s_x.tolist()
    for w in reversed(order):  # a[w] = S(X, sub(w)): children into parents
        q = par[w]
        if q >= 0:
            up[q] += up[w]
    a = np.asarray(up)
    lose = 2.0 * a - tot - sxx
    gain = tot - sxx - 2.0 * a
    lose[root] = gain[root] = 0.0
    p = int(state.parent[v])
    on_p = state.z[:, p]  # ancestors-or-self of p
    lose_p = float(lose[on_p].sum())
    down = np.where(on_p, -lose, gain).tolist()
    for u in order:  # sums over the ancestors-or-self, parents first
        q = par[u]
        if q >= 0:
            down[u] += down[q]
    delta = lose_p + np.asarray(down)
    delta[in_x] = np.inf
    delta[p] = np.inf
    return delta
