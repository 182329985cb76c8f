"""A local-search pass's matrices in ``O(n^2)``: subtree sums along the tree instead of ``O(n^3)`` products.

:meth:`~milp_topo.core.tree.state.TreeState.move_delta_matrix` computes every
node's subtree-move deltas from three products with the ancestor matrix ``Z``
(``Z S Z^T``, ``A Z`` and ``Z^T Z``), ``O(n^3)`` on BLAS: 6 s a pass at n = 2000
on the shared machine (``benchmarks/results/bench_scale.md``), and the products
of the hub moves as much again.  A product with ``Z`` is a sum over a subtree
(``Z M``: row ``v`` sums the rows of ``v``'s subtree) or over a path to the root
(``M Z``: column ``u`` sums the columns of ``u``'s ancestors-or-self), so each is
one pass over the tree adding whole rows, ``n`` row additions of ``n`` entries:

- ``B = Z S``: in reverse breadth-first order, ``B[p(v)] += B[v]``;
- ``A = Z S Z^T = Z B^T``: the same on ``B^T``, so ``A[w, v] = S(X_w, X_v)``
  (symmetric, as ``S`` is);
- ``Q = A Z``: ``Q^T[u] = Q^T[p(u)] + A[u]`` in breadth-first order (``A``
  symmetric), so ``Q[v, u]`` sums ``A[v, w]`` over ``u``'s ancestors-or-self ``w``;
- ``common = Z^T Z - 1`` (the depth of the nearest common ancestor):
  ``common[u] = common[p(u)] + Z[u]``, exact in floats (small integers).

Only non-negative terms are added (``S >= 0``), so nothing cancels; the results
equal the products up to the order of the additions (checked against
:meth:`~milp_topo.core.tree.state.TreeState.move_delta_matrix` on random trees in
``tests/test_scale_kernels.py``).  The loops are hand-written row additions
rather than a library call because no graph library keeps ``n x n`` subtree sums;
each step is one numpy row operation, so the Python overhead is ``O(n)``.

``Q`` is returned too: the hub moves read ``F(subtree of w, C_c) = A[w, c]`` and
its sums over ancestors ``Q[c, v]`` from it instead of their own products.
Memory: five ``n x n`` float arrays at the peak (``A``, ``Q``, ``common``, ``delta``
and one temporary) besides ``S`` and the tree's ancestor matrix.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..core.tree.state import TreeState

__all__ = ["PassMatrices", "pass_matrices", "subtree_row_sums"]


class PassMatrices(tuple):
    """``(delta, A, common)`` of :meth:`~milp_topo.core.tree.state.TreeState.move_delta_matrix`, plus ``q``.

    A tuple of the three, so the moves that take a pass's matrices
    (``swaps``, ``team_moves``, ``degree_moves``) read it unchanged; ``q`` is
    ``A Z`` (``q[v, u]``: ``A[v, w]`` summed over ``u``'s ancestors-or-self ``w``).
    """

    q: np.ndarray

    def __new__(cls, delta: np.ndarray, a: np.ndarray, common: np.ndarray, q: np.ndarray) -> PassMatrices:
        self = super().__new__(cls, (delta, a, common))
        self.q = q
        return self


def subtree_row_sums(m: np.ndarray, parent: np.ndarray, order: list[int]) -> np.ndarray:
    """``Z m``, in place: row ``v`` becomes the sum of ``m``'s rows over ``v``'s subtree.

    ``order`` lists the nodes parents first (breadth-first); ``O(n)`` row additions.

    Examples
    --------
    >>> m = np.eye(3)
    >>> subtree_row_sums(m, np.array([-1, 0, 1]), [0, 1, 2]).tolist()
    [[1.0, 1.0, 1.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]]
    """
    for v in reversed(order):
        p = parent[v]
        if p >= 0:
            m[p] += m[v]
    return m


def pass_matrices(state: TreeState, check: Callable[[], None] | None = None) -> PassMatrices:
    """Every node's subtree-move deltas, ``A``, the common-ancestor depths and ``q = A Z``, in ``O(n^2)``.

    The same quantities, by the same formula, as
    :meth:`~milp_topo.core.tree.state.TreeState.move_delta_matrix` (its docstring
    derives ``delta``); ``check`` (if given) is called between the stages and may
    raise.

    Examples
    --------
    >>> from milp_topo.core.instance.instance import Instance
    >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("B", "C")], flows={("A", "C"): 1.0})
    >>> st = TreeState(inst, np.array([-1, 0, 1]))
    >>> mats = pass_matrices(st)
    >>> float(mats[0][2, 0])  # C below A: the flow A-C takes one hop instead of two
    -1.0
    """
    parent = state.parent
    order = state.order
    n = len(parent)
    root = state.root
    S = state.instance.sym_flows
    z = state.z
    tick = check if check is not None else (lambda: None)
    # B = Z S, then A = Z B^T: A[w, v] = S(X_w, X_v)
    b = subtree_row_sums(np.array(S, dtype=np.float64), parent, order)
    tick()
    a = subtree_row_sums(np.ascontiguousarray(b.T), parent, order)
    del b
    tick()
    # q^T[u] = q^T[p(u)] + A[u] (A symmetric), common[u] = common[p(u)] + Z[u]
    qt = np.empty((n, n))
    common = np.empty((n, n))
    qt[root] = a[root]
    common[root] = 0.0  # the root is every node's common ancestor, at depth 0
    for u in order[1:]:
        p = parent[u]
        np.add(qt[p], a[u], out=qt[u])
        np.add(common[p], z[u], out=common[u])
    tick()
    q = np.ascontiguousarray(qt.T)
    del qt
    tick()
    depth = state.depth.astype(float)
    p = np.where(parent >= 0, parent, root)
    tot = a[:, root].copy()  # S(X_v, V): the root's subtree is everything
    sxx = np.diagonal(a).copy()
    rows = np.arange(n)
    lose_p = 2.0 * (q[rows, p] - tot) - depth[p] * (tot + sxx)
    delta = q - tot[:, None]
    delta *= -2.0
    delta += lose_p[:, None]
    delta += depth[None, :] * (tot - sxx)[:, None]
    block = max(1, (1 << 24) // max(n, 1))  # common[p] gathered a block of rows at a time
    for s in range(0, n, block):
        e = min(n, s + block)
        delta[s:e] += 2.0 * sxx[s:e, None] * common[p[s:e]]
    delta[z] = np.inf  # z[v, u]: u in v's subtree
    delta[rows, p] = np.inf
    delta[root] = np.inf
    tick()
    return PassMatrices(delta, a, common, q)
