"""A fast incumbent for the bnb: best-improvement subtree moves, every candidate parent priced at once in numpy.

The local search of :mod:`.polish` tries one tree at a time (its own eq. 5
check and cost, each ``O(n^2)``), so a sweep costs ``O(n^4)``: minutes at
``n = 200``.  Here a node's whole subtree ``X`` is re-hung under every other
node ``w`` at once:

- cost: only the pairs across ``X`` change, to ``d(x, v) + 1 + d(w, y)``, so the
  change is ``sum_y S(X, y) (d(w, y) - d(p, y))``: one matrix-vector product;
- eq. 5: the nodes outside ``X`` keep their parents and so their non-moving
  status, anchors and depths; the nodes of ``X`` all move (unless ``w`` is the
  ``Gi`` parent of ``v`` and stays: that one candidate is checked whole by
  :meth:`~.problem.Problem.feasible`) with ``w``'s anchor and depths
  ``depth(w) + 1 + d(x, v)``: one ``|X| x n`` array;
- section 9: ``w`` needs a free link, and the team's movement changes by the sum
  over ``X``.

Written for the bnb (it shares no code with :mod:`milp_topo.heuristics`).
"""

from __future__ import annotations

import numpy as np

from ...core.result import Deadline
from ...core.trees import tree_distance_matrix
from .problem import Problem

__all__ = ["descend", "tree_facts"]

# An improvement must beat the incumbent by this relative amount (as the search prunes).
_IMPROVE_RTOL = 1e-12


def tree_facts(prob: Problem, parent: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Non-moving mask, anchor (itself for a non-moving node), depth below the anchor and movement of each node."""
    n = prob.n
    children: list[list[int]] = [[] for _ in range(n)]
    for v in range(n):
        if parent[v] >= 0:
            children[parent[v]].append(v)
    stays = np.zeros(n, dtype=bool)
    anchor = np.arange(n)
    kdep = np.zeros(n, dtype=np.int64)
    moved = np.zeros(n, dtype=np.int64)
    stays[prob.root] = True
    todo = [prob.root]
    while todo:
        p = todo.pop()
        for v in children[p]:
            if stays[p] and prob.pi[v] == p:
                stays[v] = True
            else:
                anchor[v] = p if stays[p] else anchor[p]
                kdep[v] = 1 if stays[p] else kdep[p] + 1
                moved[v] = prob.dgi[v, anchor[v]] + kdep[v] - 2
            todo.append(v)
    return stays, anchor, kdep, moved


def descend(prob: Problem, parent: np.ndarray, cost: float, deadline: Deadline) -> tuple[np.ndarray, float]:
    """Best-improvement subtree moves from a feasible tree until none improves or ``deadline`` passes.

    ``parent`` must meet eq. 5 and the section 9 limits; every tree it moves to
    does.  Returns the tree and its cost (recomputed by :meth:`Problem.cost`).
    """
    n = prob.n
    parent = parent.copy()
    S = prob.S
    improved = True
    while improved:
        improved = False
        D = tree_distance_matrix(parent).astype(float)
        stays, anchor, kdep, moved = tree_facts(prob, parent)
        degree = np.bincount(parent[parent >= 0], minlength=n) + (np.arange(n) != prob.root)
        order = np.argsort(-prob.total, kind="stable")
        for v in order:
            if v == prob.root:
                continue
            if deadline.expired():
                return parent, prob.cost(parent)
            p = int(parent[v])
            X = D[v] + 1 == D[p]  # v's subtree: the nodes closer to v than to its parent... on v's side
            X[v] = True
            R = ~X
            sX = S[X].sum(axis=0)
            delta = D[:, R] @ sX[R] - float(D[p, R] @ sX[R])
            ok = R.copy()
            ok[p] = False
            if prob.limited:
                ok &= degree < prob.cap
            xs = np.flatnonzero(X)
            a = np.where(stays, np.arange(n), anchor)  # w's anchor as seen by a node hung below w
            base = np.where(stays, 0, kdep)
            M = prob.dgi[np.ix_(xs, a)] + base[None, :] + D[xs, v][:, None] + 1 - 2
            ok &= (M <= prob.h[xs][:, None]).all(axis=0)
            if prob.hops_limited:
                ok &= moved.sum() - moved[xs].sum() + M.sum(axis=0) <= prob.hops
            gp = int(prob.pi[v])
            if gp >= 0 and R[gp] and stays[gp] and gp != p:
                # Back under its Gi parent, v stays: its subtree's status changes, check it whole.
                trial = parent.copy()
                trial[v] = gp
                ok[gp] = prob.feasible(trial)
            if not ok.any():
                continue
            w = int(np.flatnonzero(ok)[np.argmin(delta[ok])])
            if delta[w] < -_IMPROVE_RTOL * cost:
                parent[v] = w
                cost = prob.cost(parent)
                improved = True
                D = tree_distance_matrix(parent).astype(float)
                stays, anchor, kdep, moved = tree_facts(prob, parent)
                degree = np.bincount(parent[parent >= 0], minlength=n) + (np.arange(n) != prob.root)
    return parent, prob.cost(parent)


def cut_tree_start(prob: Problem, must: np.ndarray) -> np.ndarray | None:
    """A start tree from the bound's own picture: the forced nodes stay, the rest hang as a contracted cut tree.

    The Gomory-Hu tree of the requirements with ``must`` contracted to one node
    (the structure that section 3b's bound charges), rooted at that node; each of
    its subtrees hanging from the contracted node is hung under the node of
    ``must`` that its movements allow and that its requirements to ``must``
    prefer.  ``None`` when some subtree fits under no such node (or the tree
    breaks a limit); the caller keeps its incumbent then.
    """
    import igraph

    n = prob.n
    free = np.flatnonzero(~must)
    k = len(free)
    if k == 0:
        return None
    sub = np.zeros((k + 1, k + 1))
    sub[:k, :k] = prob.S[np.ix_(free, free)]
    sub[k, :k] = sub[:k, k] = prob.S[must][:, free].sum(axis=0)
    iu, ju = np.nonzero(np.triu(sub, 1) > 0)
    graph = igraph.Graph(n=k + 1, edges=np.column_stack([iu, ju]), directed=False)
    tree = graph.gomory_hu_tree(capacity=sub[iu, ju].tolist())
    order, _, up = tree.bfs(k)
    parent = np.where(must, prob.pi, -1)
    depth = np.zeros(k + 1, dtype=np.int64)
    top = np.full(k + 1, -1)  # the subtree of the contracted node each free node is in
    for i in order[1:]:
        p = up[i]
        depth[i] = 1 if p == k else depth[p] + 1
        top[i] = i if p == k else top[p]
        if p != k:
            parent[free[i]] = free[p]
    stays = np.flatnonzero(must)
    for t in np.flatnonzero(up[:k] == k) if k else []:
        members = np.flatnonzero(top[:k] == t)
        xs = free[members]
        s_x = prob.S[xs][:, stays].sum(axis=0)
        price = prob.dgi[np.ix_(stays, stays)] @ s_x  # [a]: the subtree's traffic to the stays, hung at a
        moves = prob.dgi[np.ix_(xs, stays)] + depth[members][:, None] - 2  # [x, a]
        ok = (moves <= prob.h[xs][:, None]).all(axis=0) & (prob.cap[stays] >= 1)
        if not ok.any():
            return None
        parent[free[t]] = stays[np.flatnonzero(ok)[np.argmin(price[ok])]]
    if (parent[np.arange(n) != prob.root] < 0).any() or not prob.feasible(parent):
        return None
    return parent
