"""Rooted-tree helpers on node indices ``0..n-1``.

Every tree in the package is handled internally as a *parent array*: an integer
numpy array ``parent`` of length ``n`` with ``parent[root] == -1`` and
``parent[v]`` the index of ``v``'s parent otherwise.  These helpers convert between
edge lists, parent arrays and Pruefer sequences, and compute the depth, order and
distance facts the evaluator and the solvers share.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence

import numpy as np

__all__ = [
    "spanning_tree_problem",
    "root_tree",
    "parent_to_edges",
    "children_lists",
    "bfs_order",
    "depths",
    "tree_degrees",
    "ancestor_matrix",
    "preorder_distance_rows",
    "tree_distances",
    "preorder",
    "subtree_cut_flows",
    "prufer_to_edges",
    "random_tree_edges",
    "is_rooted_tree",
]


def spanning_tree_problem(n: int, edges: Sequence[tuple[int, int]]) -> str | None:
    """Say why ``edges`` is not a spanning tree on ``n`` nodes, or return ``None``.

    Checks, in order: edge count, self-loops, duplicate edges, cycles and
    connectivity.  The message names the first offending edge where there is one.
    """
    if len(edges) != n - 1:
        return f"a spanning tree on {n} nodes has {n - 1} edges, got {len(edges)}"
    seen: set[tuple[int, int]] = set()
    for u, v in edges:
        if u == v:
            return f"self-loop at node index {u}"
        key = (min(u, v), max(u, v))
        if key in seen:
            return f"duplicate edge {key}"
        seen.add(key)
    comp = list(range(n))

    def find(a: int) -> int:
        while comp[a] != a:
            comp[a] = comp[comp[a]]
            a = comp[a]
        return a

    for i, (u, v) in enumerate(edges):
        ru, rv = find(u), find(v)
        if ru == rv:
            for a, b in edges[i + 1 :]:
                comp[find(a)] = find(b)
            cut_off = [a for a in range(n) if find(a) != find(u)]
            tail = f"; node index {cut_off[0]} is disconnected" if cut_off else ""
            return f"edge ({u}, {v}) closes a cycle{tail}"
        comp[ru] = rv
    # n-1 edges and no cycle means connected; kept explicit for n == 0.
    if n and len({find(a) for a in range(n)}) != 1:
        return "the edges do not connect all nodes"
    return None


def root_tree(n: int, edges: Iterable[tuple[int, int]], root: int) -> np.ndarray:
    """Parent array of the tree ``edges`` rooted at ``root`` (BFS).

    Raises
    ------
    ValueError
        If the edges do not reach every node from ``root``.
    """
    adj: list[list[int]] = [[] for _ in range(n)]
    for u, v in edges:
        adj[u].append(v)
        adj[v].append(u)
    parent = np.full(n, -2, dtype=np.int64)
    parent[root] = -1
    queue = deque([root])
    while queue:
        u = queue.popleft()
        for w in adj[u]:
            if parent[w] == -2:
                parent[w] = u
                queue.append(w)
    if (parent == -2).any():
        raise ValueError("edges do not form a tree spanning all nodes")
    return parent


def parent_to_edges(parent: np.ndarray) -> list[tuple[int, int]]:
    """Edges ``(parent, child)`` of a parent array, in child order."""
    return [(int(p), v) for v, p in enumerate(parent) if p >= 0]


def children_lists(parent: np.ndarray) -> list[list[int]]:
    """``children[v]``: the children of ``v`` in increasing index order."""
    children: list[list[int]] = [[] for _ in range(len(parent))]
    for v, p in enumerate(parent):
        if p >= 0:
            children[int(p)].append(v)
    return children


def bfs_order(parent: np.ndarray, children: list[list[int]] | None = None, *, root: int | None = None) -> list[int]:
    """Nodes in breadth-first order from the root (parents before children).

    With ``root`` given, only the nodes below it (a partial tree whose other
    entries are negative, say) are listed.
    """
    if children is None:
        children = children_lists(parent)
    roots = [v for v, p in enumerate(parent) if p < 0] if root is None else [root]
    order = list(roots)
    i = 0
    while i < len(order):
        order.extend(children[order[i]])
        i += 1
    return order


def is_rooted_tree(parent: np.ndarray) -> bool:
    """True iff ``parent`` has exactly one root and every node reaches it."""
    if int((parent < 0).sum()) != 1:
        return False
    return len(bfs_order(parent)) == len(parent)


def depths(parent: np.ndarray, order: list[int] | None = None) -> np.ndarray:
    """Depth (edges to the root) of every node."""
    if order is None:
        order = bfs_order(parent)
    depth = np.zeros(len(parent), dtype=np.int64)
    for v in order:
        p = parent[v]
        if p >= 0:
            depth[v] = depth[p] + 1
    return depth


def tree_degrees(parent: np.ndarray) -> np.ndarray:
    """Number of neighbours of every node: its children, plus its parent unless it is the root."""
    parent = np.asarray(parent)
    return np.bincount(parent[parent >= 0], minlength=len(parent)) + (parent >= 0)


def ancestor_matrix(parent: np.ndarray, order: list[int] | None = None) -> np.ndarray:
    """Boolean ``Z[w, v]``: ``w`` is an ancestor of ``v`` or ``v`` itself."""
    n = len(parent)
    if order is None:
        order = bfs_order(parent)
    zt = np.zeros((n, n), dtype=bool)  # zt[v, w] = z[w, v]: rows are copied whole (contiguous)
    for v in order:
        p = parent[v]
        if p >= 0:
            zt[v] = zt[p]
        zt[v, v] = True
    return np.ascontiguousarray(zt.T)


def preorder(parent: np.ndarray, children: list[list[int]] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Depth-first preorder of a rooted tree: ``(order, first, end)``.

    ``order`` lists the nodes, parents before children; ``v``'s subtree is
    ``order[first[v]:end[v]]``, a contiguous run (``first[v]`` is ``v``'s own position).

    Examples
    --------
    >>> order, first, end = preorder(np.array([-1, 0, 0, 1]))
    >>> order.tolist(), first.tolist(), end.tolist()
    ([0, 1, 3, 2], [0, 1, 3, 2], [4, 3, 4, 3])
    """
    n = len(parent)
    if children is None:
        children = children_lists(parent)
    roots = [v for v in range(n) if parent[v] < 0]
    order: list[int] = []
    stack = list(reversed(roots))
    while stack:
        v = stack.pop()
        order.append(v)
        stack.extend(reversed(children[v]))
    if len(order) != n:
        raise ValueError("the parent array has a cycle")
    pos = np.empty(n, dtype=np.int64)
    pos[order] = np.arange(n)
    size = np.ones(n, dtype=np.int64)
    for v in reversed(order):
        if parent[v] >= 0:
            size[parent[v]] += size[v]
    return np.asarray(order, dtype=np.int64), pos, pos + size


def tree_distances(n: int, edges: Iterable[tuple[int, int]]) -> np.ndarray:
    """All-pairs hop distances of a tree, ``O(n^2)`` in whole-row numpy steps.

    In depth-first preorder a subtree is a contiguous run, and a child's row is its
    parent's row plus one, minus two inside its own subtree.  (The one-BFS-per-node
    loop it replaces took 35 s at n = 5000.)

    Raises
    ------
    ValueError
        If the edges do not connect every node.
    """
    if n == 0:
        return np.zeros((0, 0), dtype=np.int64)
    order, rows = preorder_distance_rows(root_tree(n, edges, 0))
    dist = np.empty_like(rows)
    dist[np.ix_(order, order)] = rows
    return dist


def preorder_distance_rows(parent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A rooted tree's preorder ``order`` and ``rows[i, j] = d(order[i], order[j])`` (:func:`tree_distances`)."""
    n = len(parent)
    order, first, end = preorder(parent)
    rows = np.empty((n, n), dtype=np.int64)
    rows[0] = depths(parent)[order]
    pos_parent = first[parent[order]]
    for i in range(1, n):
        np.add(rows[pos_parent[i]], 1, out=rows[i])
        rows[i, i : end[order[i]]] -= 2
    return order, rows


def subtree_cut_flows(parent: np.ndarray, sym_flows: np.ndarray) -> np.ndarray:
    """``out[v] = S(sub(v), V - sub(v))``: the flow on the edge above ``v`` (0 at the root).

    ``O(n^2)``: rows of ``S`` are summed up the tree in reverse preorder, and a
    subtree's row summed over the columns outside the subtree's preorder run.  Only
    non-negative terms are added, so nothing cancels.
    """
    n = len(parent)
    order, first, end = preorder(parent)
    acc = np.asarray(sym_flows, dtype=float)[np.ix_(order, order)]  # a copy; acc[i]: S(sub(order[i]), .) once summed
    out = np.zeros(n, dtype=float)
    pos_parent = first[np.maximum(parent[order], 0)]
    for i in range(n - 1, -1, -1):
        if parent[order[i]] < 0:
            continue
        row = acc[i]
        out[order[i]] = row[:i].sum() + row[end[order[i]] :].sum()
        acc[pos_parent[i]] += row
    return out


def prufer_to_edges(seq: Sequence[int], n: int) -> list[tuple[int, int]]:
    """Decode a Pruefer sequence of length ``n-2`` into the tree's edges.

    Uses the linear-time decoding; ``n == 1`` gives no edges, ``n == 2`` one.
    """
    if n <= 1:
        return []
    if len(seq) != n - 2:
        raise ValueError(f"a Pruefer sequence for {n} nodes has length {n - 2}")
    degree = [1] * n
    for a in seq:
        degree[a] += 1
    edges: list[tuple[int, int]] = []
    ptr = 0
    while degree[ptr] != 1:
        ptr += 1
    leaf = ptr
    for a in seq:
        edges.append((leaf, a))
        degree[a] -= 1
        if degree[a] == 1 and a < ptr:
            leaf = a
        else:
            ptr += 1
            while degree[ptr] != 1:
                ptr += 1
            leaf = ptr
    edges.append((leaf, n - 1))
    return edges


def random_tree_edges(n: int, rng: np.random.Generator) -> list[tuple[int, int]]:
    """A uniformly random labelled tree on ``n`` nodes (uniform Pruefer sequence)."""
    seq = rng.integers(0, n, size=max(n - 2, 0)).tolist() if n > 2 else []
    return prufer_to_edges(seq, n)


def tree_distance_matrix(parent: np.ndarray) -> np.ndarray:
    """All-pairs hop distances of a rooted tree given as a parent array (:func:`tree_distances`).

    Examples
    --------
    >>> tree_distance_matrix(np.array([-1, 0, 1])).tolist()
    [[0, 1, 2], [1, 0, 1], [2, 1, 0]]
    """
    return tree_distances(len(parent), parent_to_edges(parent))
