"""A fast incumbent for the bnb: best-improvement subtree moves, every candidate parent priced at once in numpy.

Where no subtree move improves, two larger moves: a node swapped with its parent
(``_swap_with_parent``) and several siblings moved under one of them or up under
their parent's parent (``_adopt_siblings``).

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
        if not improved:
            parent, cost, improved = _swap_with_parent(prob, parent, cost, deadline)
        if not improved:
            parent, cost, improved = _adopt_siblings(prob, parent, cost, deadline)
    return parent, prob.cost(parent)


def _swap_with_parent(
    prob: Problem, parent: np.ndarray, cost: float, deadline: Deadline
) -> tuple[np.ndarray, float, bool]:
    """The first improving swap of a node and its parent, the node then hung anywhere, once no subtree move improves.

    ``v`` takes its parent ``p``'s place and ``p`` hangs below ``v``, each keeping its
    other children; then ``v``, with everything below it (``p``'s old subtree), goes
    under the node ``w`` of least cost.  No subtree move reaches such a tree without
    passing a worse one: on hotspot ``n = 100``, ``h_max`` 10 (seed 0) the descent
    stopped 0.1% above the optimum, which differs from it by ``87`` swapped with its
    parent ``51`` and hung under ``9``.

    Priced from the tree's own distances, for every ``w`` at once.  With ``X`` ``p``'s
    subtree, ``V`` ``v``'s, ``Q = X - V`` and ``R`` the rest, the swap brings ``V`` one
    hop nearer to ``R`` and ``Q`` one further, and changes no distance inside ``X``
    (``Q`` hangs below ``p`` as before, ``p`` next to ``v``): ``S(Q, R) - S(V, R)``; then
    ``X`` moves from ``g = parent(p)`` to ``w`` as in :func:`descend`.  Outside ``X``
    nothing changes (parents, non-moving status, anchors, depths), so eq. 5 is checked
    as there, with each node's depth below ``v`` after the swap; ``v`` gains a link.  The
    tree taken is checked whole (:meth:`~.problem.Problem.feasible`) and costed again.
    Heaviest nodes first.
    """
    n = prob.n
    S = prob.S
    D = tree_distance_matrix(parent).astype(float)
    stays, anchor, kdep, moved = tree_facts(prob, parent)
    a = np.where(stays, np.arange(n), anchor)  # w's anchor as seen by a node hung below w
    base = np.where(stays, 0, kdep)
    degree = np.bincount(parent[parent >= 0], minlength=n) + (np.arange(n) != prob.root)
    for v in np.argsort(-prob.total, kind="stable"):
        p = int(parent[v])
        if p < 0 or parent[p] < 0:
            continue
        if deadline.expired():
            break
        if prob.limited and degree[v] + 1 > prob.cap[v]:
            continue  # v would hold p as one more child
        g = int(parent[p])
        X = D[p] + 1 == D[g]
        V = D[v] + 1 == D[p]
        Q = X & ~V
        R = ~X
        swap = float(S[Q][:, R].sum() - S[V][:, R].sum())
        sX = S[X].sum(axis=0)
        delta = swap + D[:, R] @ sX[R] - float(D[g, R] @ sX[R])
        ok = R.copy()
        if prob.limited:
            ok &= degree < prob.cap
            ok[g] = True  # v takes p's link to g
        xs = np.flatnonzero(X)
        below_v = np.where(V[xs], D[xs, v], D[xs, p] + 1)  # depth below v after the swap
        M = prob.dgi[np.ix_(xs, a)] + base[None, :] + below_v[:, None] + 1 - 2
        ok &= (M <= prob.h[xs][:, None]).all(axis=0)
        if prob.hops_limited:
            ok &= moved.sum() - moved[xs].sum() + M.sum(axis=0) <= prob.hops
        gp = int(prob.pi[v])
        order = []
        if gp >= 0 and R[gp] and stays[gp]:
            ok[gp] = False  # under its staying Gi parent v stays: checked whole
            order.append(gp)
        if ok.any():
            order.append(int(np.flatnonzero(ok)[np.argmin(delta[ok])]))
        for w in order:
            if w != gp and delta[w] >= -_IMPROVE_RTOL * cost:
                continue
            trial = parent.copy()
            trial[p] = v
            trial[v] = w
            if prob.feasible(trial):
                c = prob.cost(trial)
                if c < cost - _IMPROVE_RTOL * cost:
                    return trial, c, True
    return parent, cost, False


def _adopt_siblings(
    prob: Problem, parent: np.ndarray, cost: float, deadline: Deadline
) -> tuple[np.ndarray, float, bool]:
    """The first improving move of several of a hub's children, each with its subtree, under a sibling or up one level.

    A hub's children can each be worse off alone under a sibling and better off
    there together: on uniform ``n = 40``, ``h_max`` 10 (``milp-topo generate``, seed 0)
    the descent stopped 0.8% above the optimum, which hangs 14 of the 16 children of
    robot 14 under one of them, robot 4.  For hub ``u``, child ``c`` and the set ``A``
    of other children moved under ``c`` (a child of ``u``, or ``u``'s own parent: either is one hop
    from ``u``), each keeping its subtree: a moved subtree
    ``X_k`` changes its distances to everything outside it by ``d(c, y) - d(u, y)``
    (one matrix product for all ``k``: ``delta_k``), except that two moved siblings
    stay siblings, so ``change(A) = sum delta_k - 2 sum over pairs in A of S(X_k, X_l)``.
    ``A`` is grown greedily by the least marginal change and cut back to its best
    prefix, among the children whose move
    alone meets eq. 5 (the depths below ``c``'s anchor) and within ``c``'s free links.
    The tree taken is checked whole (:meth:`~.problem.Problem.feasible`, which also
    holds the team budget) and costed again.  Heaviest hubs first.
    """
    n = prob.n
    S = prob.S
    D = tree_distance_matrix(parent).astype(float)
    stays, anchor, kdep, _ = tree_facts(prob, parent)
    degree = np.bincount(parent[parent >= 0], minlength=n) + (np.arange(n) != prob.root)
    for u in np.argsort(-prob.total, kind="stable"):
        kids = np.flatnonzero(parent == u)
        if len(kids) < 2:
            continue
        if deadline.expired():
            break
        # B[i, x]: x is in the subtree of the i-th child (closer to it than to u).
        B = D[kids] + 1 == D[u][None, :]
        B[np.arange(len(kids)), kids] = True
        sX = B.astype(float) @ S  # [i, y] = S(X_i, y)
        W = sX @ B.T.astype(float)  # [i, j] = S(X_i, X_j)
        R = ~B  # [i, y]: y outside X_i
        # Under one of them, or up under u's own parent g (one hop from u too, so the same change):
        # hotspot n = 50, h 10, seed 1 stopped 0.12% above the optimum, which lifts 12 of the 14
        # children of robot 10 to the root, 9.
        targets = list(enumerate(kids.tolist()))
        if parent[u] >= 0:
            targets.append((-1, int(parent[u])))
        for ci, c in targets:
            if deadline.expired():
                return parent, cost, False
            delta = ((D[c][None, :] - D[u][None, :]) * sX * R).sum(axis=1)
            # eq. 5 for each moved subtree alone: one level deeper, below c's anchor.
            ac = c if stays[c] else anchor[c]
            kc = 0 if stays[c] else kdep[c]
            room = (prob.cap[c] - degree[c]) if prob.limited else n
            too_far = prob.dgi[:, ac] + kc + D[:, u] - 2 > prob.h  # [x]: x could not hang there
            ok = ~(B & too_far[None, :]).any(axis=1)
            if ci >= 0:
                ok[ci] = False
            # A child under its staying Gi parent stays (and its subtree's anchors change): the
            # estimate of eq. 5 above is then not its own, but the tree taken is checked whole.
            # Grown by the least marginal change, even a rise (alone each may be worse),
            # then cut back to its best prefix.
            chosen: list[int] = []
            change = best_change = 0.0
            best_len = 0
            while len(chosen) < room:
                cand = np.flatnonzero(ok)
                if not len(cand):
                    break
                gain = delta[cand] - 2.0 * W[np.ix_(cand, chosen)].sum(axis=1) if chosen else delta[cand]
                j = int(np.argmin(gain))
                chosen.append(int(cand[j]))
                ok[cand[j]] = False
                change += float(gain[j])
                if change < best_change:
                    best_change, best_len = change, len(chosen)
            chosen = chosen[:best_len]
            if len(chosen) < 2 or best_change >= -_IMPROVE_RTOL * cost:
                continue  # one child alone is a subtree move, which the descent already tried
            trial = parent.copy()
            trial[kids[chosen]] = c
            if prob.feasible(trial):
                value = prob.cost(trial)
                if value < cost - _IMPROVE_RTOL * cost:
                    return trial, value, True
    return parent, cost, False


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
