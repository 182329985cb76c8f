"""Neighbourhoods of a tree for the large-neighbourhood search, and their adaptive size.

A neighbourhood is a set of *free* non-root nodes: the search re-solves the
problem in which every other node keeps its current parent
(:func:`milp_topo.exact.milp.presolve.reduce` with ``fixed_parents``).  Three
kinds, tried in turn:

- ``subtree``: a node's current subtree (grown from a random node up to the
  largest ancestor whose subtree fits), topped up with the nodes nearest to it
  in the current tree;
- ``anchor``: the moving nodes of one anchor (a non-moving node that some moving
  node hangs below, PROBLEM.md section 3) and the nodes nearest to it, in the
  current tree or in ``Gi``;
- ``flows``: the endpoints of heavy flows between nodes far apart in the current
  tree, drawn with probability proportional to ``S(a, b) * (d(a, b) - 1)`` (the
  traffic above what adjacency would cost);
- ``degree`` (only with degree limits, ``DEGREE_KIND``): a *full* robot (as
  many links as its limit), its children and the robots whose flows to it are
  heaviest above adjacency: the sub-problem may re-hang its children elsewhere and
  bring its partners in, the moves local search cannot make one at a time.  The
  robot is drawn with probability proportional to ``sum_x S(u, x) (d(u, x) - 1)``.

Every draw comes from one seeded :class:`numpy.random.Generator`, so the same
seed, tree and size give the same neighbourhood.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.tree.evaluate import Evaluation
from ..core.tree.parent_array import children_lists, depths

__all__ = ["KINDS", "DEGREE_KIND", "SizeControl", "neighbourhood"]

KINDS = ("subtree", "anchor", "flows")
DEGREE_KIND = "degree"  # tried in turn with KINDS when the instance has degree limits


class SizeControl:
    """The number of free nodes, adapted to what the last sub-solve did.

    Grows by ``grow`` when a sub-problem was solved to optimality without an
    improvement (the neighbourhood was too small to hold a better tree),
    shrinks by ``shrink`` when a sub-solve ran out of time or its model was
    estimated too big to build in time.  Always within ``[low, high]``.
    """

    def __init__(self, start: int, low: int, high: int, *, grow: float = 1.5, shrink: float = 0.5):
        self.low, self.high = low, high
        self.size = min(max(start, low), high)
        self.grow, self.shrink = grow, shrink

    def larger(self) -> None:
        self.size = min(self.high, max(self.size + 1, math.ceil(self.size * self.grow)))

    def smaller(self) -> None:
        self.size = max(self.low, min(self.size - 1, math.floor(self.size * self.shrink)))

    @property
    def at_minimum(self) -> bool:
        return self.size <= self.low


def neighbourhood(
    kind: str,
    ev: Evaluation,
    sym: np.ndarray,
    size: int,
    rng: np.random.Generator,
    *,
    max_affected: int | None = None,
    caps: np.ndarray | None = None,
) -> list[int]:
    """``size`` free nodes (sorted, root excluded) of kind ``kind`` around the evaluated tree ``ev``.

    With ``max_affected`` the *affected* nodes are bounded too: the free nodes and
    all their descendants in the current tree (what the restricted sub-model of
    :mod:`.submodel` has variables for).  A candidate whose subtree would take
    their count past ``max_affected`` is passed over.  ``caps``: the degree limits
    (:meth:`~milp_topo.core.instance.instance.Instance.degree_caps`), for kind ``degree``.
    """
    if max_affected is not None:
        return _affected_bounded(kind, ev, sym, size, max_affected, rng, caps)
    n = len(ev.parent)
    root = ev.root_index
    size = min(size, n - 1)
    if size >= n - 1:
        return [v for v in range(n) if v != root]
    if kind == "subtree":
        order = _subtree_order(ev.parent, root, size, rng)
    elif kind == "anchor":
        order = _anchor_order(ev, rng)
    elif kind == "flows":
        order = _flow_order(ev, sym, size, rng)
        if not order:  # every flow is between adjacent nodes: nothing to shorten
            order = _subtree_order(ev.parent, root, size, rng)
    elif kind == DEGREE_KIND:
        order = _degree_order(ev, sym, caps, rng) or _subtree_order(ev.parent, root, size, rng)
    else:
        raise ValueError(f"unknown neighbourhood kind {kind!r} (known: {', '.join(KINDS)})")
    free: list[int] = []
    seen: set[int] = set()
    for v in order:
        if v != root and v not in seen:
            seen.add(v)
            free.append(int(v))
            if len(free) == size:
                break
    return sorted(free)


def _affected_bounded(
    kind: str,
    ev: Evaluation,
    sym: np.ndarray,
    free_size: int,
    size: int,
    rng: np.random.Generator,
    caps: np.ndarray | None = None,
) -> list[int]:
    n = len(ev.parent)
    root = ev.root_index
    size = min(max(size, free_size), n - 1)
    if free_size >= n - 1:
        return [v for v in range(n) if v != root]
    children = children_lists(ev.parent)
    sizes = _subtree_sizes(ev.parent, children, root)
    if kind == "subtree":
        order = _subtree_order(ev.parent, root, size, rng)
    elif kind == "anchor":
        order = _anchor_order(ev, rng)
    elif kind == "flows":
        order = _flow_order(ev, sym, size, rng) or _subtree_order(ev.parent, root, size, rng)
    elif kind == DEGREE_KIND:
        order = _degree_order(ev, sym, caps, rng) or _subtree_order(ev.parent, root, size, rng)
    else:
        raise ValueError(f"unknown neighbourhood kind {kind!r} (known: {', '.join(KINDS)})")
    free: set[int] = set()
    inside: set[int] = set()  # the affected nodes so far
    for v in order:
        v = int(v)
        if v == root or v in free:
            continue
        if v not in inside:
            if sizes[v] > size - len(inside) + _inside_below(v, children, inside, sizes[v]):
                continue
            stack = [v]
            while stack:
                u = stack.pop()
                inside.add(u)
                stack.extend(children[u])
        free.add(v)
        if len(free) >= free_size or len(inside) >= size:
            break
    return sorted(free)


def _inside_below(v: int, children: list[list[int]], inside: set[int], count: int) -> int:
    """How many of ``v``'s descendants are already affected (only walked when ``v``'s subtree is small)."""
    if count > 4 * len(inside) + 64 or not inside:
        return 0
    out, stack = 0, list(children[v])
    while stack:
        u = stack.pop()
        out += u in inside
        stack.extend(children[u])
    return out


def _bfs_from(adj: list[list[int]], start: int, rng: np.random.Generator) -> list[int]:
    """Nodes by hop distance from ``start`` (ties in a seeded random order)."""
    seen = {start}
    out = [start]
    frontier = [start]
    while frontier:
        nxt: list[int] = []
        for u in frontier:
            for w in adj[u]:
                if w not in seen:
                    seen.add(w)
                    nxt.append(w)
        if nxt:
            nxt = [nxt[i] for i in rng.permutation(len(nxt))]
        out.extend(nxt)
        frontier = nxt
    return out


def _undirected(parent: np.ndarray) -> list[list[int]]:
    adj: list[list[int]] = [[] for _ in range(len(parent))]
    for v, p in enumerate(parent.tolist()):
        if p >= 0:
            adj[v].append(p)
            adj[p].append(v)
    return adj


def _subtree_sizes(parent: np.ndarray, children: list[list[int]], root: int) -> np.ndarray:
    order = [root]
    for u in order:
        order.extend(children[u])
    size = np.ones(len(parent), dtype=np.int64)
    for v in reversed(order):
        if parent[v] >= 0:
            size[parent[v]] += size[v]
    return size


def _subtree_order(parent: np.ndarray, root: int, size: int, rng: np.random.Generator) -> list[int]:
    n = len(parent)
    children = children_lists(parent)
    sizes = _subtree_sizes(parent, children, root)
    v = int(rng.choice([u for u in range(n) if u != root]))
    while parent[v] != root and sizes[parent[v]] <= size:
        v = int(parent[v])
    inside = [v]
    for u in inside:
        inside.extend(children[u])
    return inside + _bfs_from(_undirected(parent), v, rng)


def _anchor_order(ev: Evaluation, rng: np.random.Generator) -> list[int]:
    moving = np.flatnonzero(~ev.nonmoving)
    anchors = sorted({int(a) for a in ev.anchor[moving].tolist() if a >= 0})
    if anchors:
        a = int(rng.choice(anchors))
    else:  # nothing moves: any node may become an anchor
        a = int(rng.integers(len(ev.parent)))
    hanging = [int(v) for v in moving if ev.anchor[v] == a]
    near_now = _bfs_from(_undirected(ev.parent), a, rng)
    near_gi = _bfs_from(_undirected(ev.initial_parent), a, rng)
    # interleave the two orders: the nodes near a now and those near it in Gi
    mixed = [x for pair in zip(near_now, near_gi, strict=True) for x in pair]
    return [a] + hanging + mixed


def _flow_order(ev: Evaluation, sym: np.ndarray, size: int, rng: np.random.Generator) -> list[int]:
    n = len(ev.parent)
    iu, ju = np.triu_indices(n, k=1)
    s = sym[iu, ju]
    top = np.argsort(-s, kind="stable")[: max(8 * size, 16)]
    top = top[s[top] > 0]
    if len(top) == 0:
        return []
    depth = depths(ev.parent)
    weight = np.array(
        [s[t] * (_distance(ev.parent, depth, int(iu[t]), int(ju[t])) - 1) for t in top.tolist()], dtype=float
    )
    keep = weight > 0
    top, weight = top[keep], weight[keep]
    if len(top) == 0:
        return []
    picks = rng.choice(len(top), size=len(top), replace=False, p=weight / weight.sum())
    out: list[int] = []
    for t in picks.tolist():
        out.extend((int(iu[top[t]]), int(ju[top[t]])))
    return out


def _degree_order(ev: Evaluation, sym: np.ndarray, caps: np.ndarray | None, rng: np.random.Generator) -> list[int]:
    """A full robot, its children, its heaviest partners above adjacency, then the robots near it (none full: [])."""
    if caps is None:
        return []
    parent = ev.parent
    n = len(parent)
    children = children_lists(parent)
    degree = np.array([len(children[v]) + (parent[v] >= 0) for v in range(n)])
    full = np.flatnonzero(degree >= caps)
    if len(full) == 0:
        return []
    depth = depths(parent)
    far = {int(u): np.array([_distance(parent, depth, int(u), x) - 1 for x in range(n)]) for u in full}
    weight = np.array([float(sym[u] @ far[int(u)]) for u in full])
    if weight.sum() <= 0:
        return []
    u = int(full[rng.choice(len(full), p=weight / weight.sum())])
    pull = sym[u] * far[u]
    partners = [int(x) for x in np.argsort(-pull, kind="stable") if pull[x] > 0]
    return [u, *children[u], *partners, *_bfs_from(_undirected(parent), u, rng)]


def _distance(parent: np.ndarray, depth: np.ndarray, a: int, b: int) -> int:
    d = 0
    while depth[a] > depth[b]:
        a, d = int(parent[a]), d + 1
    while depth[b] > depth[a]:
        b, d = int(parent[b]), d + 1
    while a != b:
        a, b, d = int(parent[a]), int(parent[b]), d + 2
    return d
