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

from ...core.contract.result import Deadline
from ...core.tree.parent_array import tree_distance_matrix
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


def greedy_start(prob: Problem, must: np.ndarray) -> np.ndarray | None:
    """A start tree by cheapest insertion: the forced nodes stay, the others join one at a time.

    In ``Gi`` breadth-first order (a node's ``Gi`` parent is in the tree before it),
    each node is hung under the node of the tree so far that adds the least traffic
    to it (``sum_y S(x, y) (d(w, y) + 1)``, one matrix-vector product) among those
    its budget (eq. 5, with the anchor and depth it would get), a free link and the
    team budget allow.  The status of a node in the tree is fixed by its ancestors,
    which are all in before it, so each check is exact.  ``None`` when some node
    fits nowhere (the caller keeps its incumbent).
    """
    n = prob.n
    inside = must.copy()
    parent = np.where(must, prob.pi, -1)
    # Distances among the nodes in the tree so far (the forced ones: their Gi distances).
    D = np.full((n, n), n, dtype=np.int64)
    idx = np.flatnonzero(must)
    D[np.ix_(idx, idx)] = prob.dgi[np.ix_(idx, idx)]
    stays = must.copy()
    anchor = np.arange(n)
    kdep = np.zeros(n, dtype=np.int64)
    degree = np.zeros(n, dtype=np.int64)
    inner = idx[idx != prob.root]
    np.add.at(degree, inner, 1)
    np.add.at(degree, prob.pi[inner], 1)
    moved = 0
    for x in prob.gi_order:
        if inside[x]:
            continue
        cand = np.flatnonzero(inside)
        a = np.where(stays[cand], cand, anchor[cand])
        k = np.where(stays[cand], 0, kdep[cand]) + 1
        stays_here = stays[cand] & (cand == prob.pi[x])  # back under its Gi parent, which stays: x stays
        m = np.where(stays_here, 0, prob.dgi[x, a] + k - 2)
        ok = (m <= prob.h[x]) & (moved + m <= prob.hops) & (degree[cand] < prob.cap[cand])
        if not ok.any():
            return None
        add = D[np.ix_(cand, cand)] @ prob.S[x, cand]
        best = int(np.flatnonzero(ok)[np.argmin(add[ok])])
        w = int(cand[best])
        parent[x] = w
        D[x, cand] = D[w, cand] + 1
        D[cand, x] = D[x, cand]
        D[x, x] = 0
        inside[x] = True
        degree[w] += 1
        degree[x] += 1
        if stays_here[best]:
            stays[x] = True
        else:
            anchor[x], kdep[x] = a[best], k[best]
            moved += int(m[best])
    return parent if prob.feasible(parent) else None
