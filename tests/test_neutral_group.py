"""The cost-neutral pass's group pricing in preorder gives the numbers the breadth-first searches gave.

``_group_delta`` prices the undo of a small group of moves as subtree moves one
after another.  It was written with a Python breadth-first search per distance
(kept below as the reference); it now keeps the tree in depth-first preorder
(:class:`~milp_topo.core.tree.neutral.PreorderTree`).  The two must return the
same float, bit for bit (the integer distances are the same, and the float
products are taken in the same order), on many random trees and groups.
"""

from __future__ import annotations

import numpy as np
import pytest

import milp_topo.core.tree.neutral as neutral
from milp_topo.core.tree.neutral import PreorderTree
from milp_topo.core.tree.parent_array import ancestor_matrix, depths, is_rooted_tree, tree_distances


def _reference_group_delta(parent, pi, group, S):
    """The pricing as it was written before (two breadth-first searches a step): the reference."""
    n = len(parent)
    tree = parent.copy()
    children: list[set[int]] = [set() for _ in range(n)]
    for v, p in enumerate(tree):
        if p >= 0:
            children[int(p)].add(v)
    todo = list(group)
    delta = 0.0
    while todo:
        progress = False
        for v in list(todo):
            u, p = int(pi[v]), int(tree[v])
            inside = _subtree(children, v)
            if inside[u]:
                continue
            outside = ~inside
            sx = S[inside].sum(axis=0)[outside]
            delta += float(sx @ (_bfs(tree, children, u)[outside] - _bfs(tree, children, p)[outside]))
            children[p].discard(v)
            children[u].add(v)
            tree[v] = u
            todo.remove(v)
            progress = True
        if not progress:
            return None
    return delta


def _subtree(children, v):
    inside = np.zeros(len(children), dtype=bool)
    stack = [v]
    while stack:
        b = stack.pop()
        inside[b] = True
        stack.extend(children[b])
    return inside


def _bfs(tree, children, src):
    dist = np.full(len(tree), -1, dtype=np.int64)
    dist[src] = 0
    queue = [src]
    for b in queue:
        d = dist[b] + 1
        p = int(tree[b])
        for w in (*children[b], p) if p >= 0 else children[b]:
            if dist[w] < 0:
                dist[w] = d
                queue.append(w)
    return dist


def _random_parent(rng, n, root):
    order = [root, *rng.permutation([v for v in range(n) if v != root]).tolist()]
    parent = np.full(n, -1, dtype=np.int64)
    for i, v in enumerate(order[1:], start=1):
        low = 0 if rng.random() < 0.5 else max(0, i - int(rng.integers(1, 4)))  # bushy or deep
        parent[v] = order[int(rng.integers(low, i))]
    return parent


def _case(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 60))
    root = int(rng.integers(n))
    pi = _random_parent(rng, n, root)
    parent = _random_parent(rng, n, root) if seed % 3 else pi.copy()
    # a tree a few moves away from pi, or an unrelated one
    for _ in range(int(rng.integers(1, 6))):
        v = int(rng.integers(n))
        if v == root:
            continue
        u = int(rng.integers(n))
        trial = parent.copy()
        trial[v] = u
        if u != v and is_rooted_tree(trial):
            parent = trial
    S = rng.random((n, n)) * (rng.random((n, n)) < 0.4)
    S = S + S.T
    np.fill_diagonal(S, 0.0)
    changed = [int(v) for v in np.flatnonzero(parent != pi)]
    return rng, parent, pi, S, changed


@pytest.mark.parametrize("seed", range(80))
def test_group_pricing_is_the_breadth_first_one_bit_for_bit(seed):
    rng, parent, pi, S, changed = _case(seed)
    if not changed:
        return
    base = PreorderTree(parent)
    for _ in range(6):
        k = int(rng.integers(1, min(len(changed), 5) + 1))
        group = tuple(sorted(int(x) for x in rng.choice(changed, size=k, replace=False)))
        want = _reference_group_delta(parent, pi, group, S)
        assert neutral._group_delta(parent, pi, group, S, base) == want
        assert neutral._group_delta(parent, pi, group, S) == want


@pytest.mark.parametrize("seed", range(30))
def test_the_preorder_tree_follows_its_moves(seed):
    """After every move: the subtree masks, depths and distances are those of the parent array."""
    rng, parent, pi, S, changed = _case(seed)
    n = len(parent)
    tree = PreorderTree(parent)
    current = parent.copy()
    for _ in range(8):
        z = ancestor_matrix(current)
        dist = tree_distances(n, [(int(p), v) for v, p in enumerate(current) if p >= 0])
        assert np.array_equal(tree.depth, depths(current))
        for v in range(n):
            assert np.array_equal(tree.inside(v), z[v])
        for src in rng.choice(n, size=min(n, 4), replace=False):
            assert np.array_equal(tree.distances(int(src)), dist[int(src)])
        v, u = int(rng.integers(n)), int(rng.integers(n))
        if current[v] < 0 or z[v, u] or current[v] == u:
            continue
        tree.move(v, u)
        current[v] = u
    assert np.array_equal(tree.parent, current)
