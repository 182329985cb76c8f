"""Depth-first placement of the moving nodes below a fixed stay set (``models/bnb.md`` section 2).

For a fixed non-moving set ``N`` the ``Gi`` edges inside ``N`` are fixed and the
moving nodes are hung below it.  The tree is generated node by node: each node
in turn (``N`` in ``Gi`` breadth-first order, then the placed moving nodes first
in, first out) decides, candidate by candidate, which unplaced moving nodes
become its children.  Every tree with non-moving set exactly ``N`` is generated
exactly once, and each placement is checked against eq. 5 at once.  Of the two
children of a state, the one with the lower bound is searched first.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...core.result import TimeUp
from .bounds import state_bound
from .problem import Problem

if TYPE_CHECKING:
    from .search import Search

__all__ = ["Placement"]

_INF = np.inf


class Placement:
    """Depth-first placement of the moving nodes below a fixed stay set ``N``.

    State: ``placed`` nodes with their distances ``D`` (exact: every path between
    placed nodes is placed), their anchor and depth below it, their degree so far
    (``deg``) and the total movement of the placed moving nodes (``moved``);
    ``closed`` nodes have all their children decided; the ``current`` node is
    deciding its candidates one at a time.  A node that reaches its degree limit
    is closed at once (its remaining candidates are refused).
    """

    def __init__(self, prob: Problem, stay: np.ndarray, search: Search):
        n = prob.n
        self.prob = prob
        self.search = search
        self.stay = stay
        self.placed = stay.copy()
        self.closed = np.zeros(n, dtype=bool)
        self.excluded = np.zeros(n, dtype=bool)  # decided "not a child" of the current node
        self.anchor = np.where(stay, np.arange(n), 0)
        self.kdep = np.zeros(n, dtype=np.int64)  # depth below the anchor (0 in N)
        self.parent = np.where(stay, prob.pi, -1)
        self.D = np.full((n, n), _INF)
        idx = np.flatnonzero(stay)
        self.D[np.ix_(idx, idx)] = prob.dgi[np.ix_(idx, idx)]
        self.known = float(0.5 * (prob.S[np.ix_(idx, idx)] * prob.dgi[np.ix_(idx, idx)]).sum())
        self.n_placed = int(stay.sum())
        self.queue: list[int] = [v for v in prob.gi_order if stay[v]]
        self.qi = 0
        self.cands: list[int] = []
        self.ci = 0
        # Gi parent of each node when that parent stays: attaching there would
        # make the node non-moving, i.e. a tree of a larger stay set (Lemma 2).
        self.is_stay_parent = np.zeros((n, n), dtype=bool)  # [x, o]: o = pi(x) and o in N
        for x in range(n):
            p = prob.pi[x]
            if p >= 0 and stay[p] and not stay[x]:
                self.is_stay_parent[x, p] = True
        self.eye = np.eye(n, dtype=bool)
        # Z[w, v]: w is a placed ancestor-or-self of placed v (exact, like D).
        self.Z = prob.gi_desc & stay[:, None] & stay[None, :]
        # Degrees in Gf so far: the fixed Gi edges inside N (the stay-set enumeration
        # keeps them within the limits), then one per placed child and parent edge.
        self.deg = np.zeros(n, dtype=np.int64)
        inner = idx[idx != prob.root]
        np.add.at(self.deg, inner, 1)
        np.add.at(self.deg, prob.pi[inner], 1)
        self.moved = 0
        self._open_current()

    # -- candidates of the current node
    def _direct_ok(self, o: int) -> np.ndarray:
        """Unplaced nodes that may become children of placed node ``o`` (eq. 5 and section 9)."""
        prob = self.prob
        if self.deg[o] >= prob.cap[o]:
            return np.zeros(prob.n, dtype=bool)
        a = self.anchor[o]
        k = self.kdep[o] + 1
        ok = ~self.placed & (prob.dgi[:, a] + k - 2 <= np.minimum(prob.h, prob.hops - self.moved))
        if self.stay[o]:
            ok &= ~self.is_stay_parent[:, o]
        return ok

    def _open_current(self) -> bool:
        """Advance to the next node with candidates; False if the queue ran out."""
        while self.qi < len(self.queue):
            p = self.queue[self.qi]
            ok = np.flatnonzero(self._direct_ok(p))
            if len(ok):
                # Heaviest flows first: good trees early, so the incumbent prunes sooner.
                s = self.prob.S[p, ok]
                self.cands = ok[np.argsort(-s, kind="stable")].tolist()
                self.ci = 0
                self.excluded[:] = False
                return True
            self.closed[p] = True
            self.qi += 1
        self.cands = []
        self.ci = 0
        return False

    def _snapshot(self) -> tuple:
        return (self.qi, self.cands, self.ci, self.excluded.copy(), self.closed.copy())

    def _restore(self, snap: tuple) -> None:
        self.qi, self.cands, self.ci, excluded, closed = snap
        self.excluded[:] = excluded
        self.closed[:] = closed

    def _advance(self) -> None:
        """After a decision: close the current node if it has no candidates left."""
        if self.ci >= len(self.cands):
            self.closed[self.queue[self.qi]] = True
            self.qi += 1
            self._open_current()

    # -- placing one node
    def _place(self, x: int, p: int) -> None:
        placed = self.placed
        self.D[x, placed] = self.D[p, placed] + 1
        self.D[placed, x] = self.D[x, placed]
        self.D[x, x] = 0
        self.known += float((self.prob.S[x, placed] * self.D[x, placed]).sum())
        placed[x] = True
        self.Z[:, x] = self.Z[:, p]
        self.Z[x, x] = True
        self.parent[x] = p
        if self.stay[p]:
            self.anchor[x], self.kdep[x] = p, 1
        else:
            self.anchor[x], self.kdep[x] = self.anchor[p], self.kdep[p] + 1
        self.deg[p] += 1
        self.deg[x] = 1
        self.moved += int(self.prob.dgi[x, self.anchor[x]] + self.kdep[x] - 2)
        self.queue.append(x)
        self.n_placed += 1

    def _unplace(self, x: int, known: float) -> None:
        self.moved -= int(self.prob.dgi[x, self.anchor[x]] + self.kdep[x] - 2)
        self.deg[self.parent[x]] -= 1
        self.deg[x] = 0
        self.placed[x] = False
        self.D[x, :] = _INF
        self.D[:, x] = _INF
        self.Z[:, x] = False
        self.Z[x, :] = False
        self.parent[x] = -1
        self.queue.pop()
        self.known = known
        self.n_placed -= 1

    # -- the bound
    def bound(self) -> float:
        """:func:`~.bounds.state_bound` of this state."""
        return state_bound(self)

    # -- depth-first search
    def run(self) -> None:
        """Search every completion of the current state (its root state, normally)."""
        lb = self._evaluate()
        if lb < self.search.cutoff():
            self.search.stack.append([lb, lb, _INF])
            self._dfs(lb)

    def _evaluate(self) -> float:
        """Count the state and bound it: a leaf is offered and returns ``inf``."""
        search = self.search
        search.explored += 1
        if search.deadline.expired():
            raise TimeUp
        if self.n_placed == self.prob.n:
            search.leaves += 1
            search.offer(self.parent, self.known, "search")
            return _INF
        if self.qi >= len(self.queue):
            search.pruned_infeasible += 1
            return _INF
        lb = self.bound()
        if not np.isfinite(lb):
            search.pruned_infeasible += 1
        elif lb >= search.cutoff():
            search.pruned_bound += 1
        return lb

    def _branch(self, take: bool) -> tuple:
        """Apply one decision on the current candidate; returns what undoes it."""
        x = self.cands[self.ci]
        snap = self._snapshot()
        known = self.known
        if take:
            p = self.queue[self.qi]
            self._place(x, p)
            # At its degree limit the node takes no more children: refuse the rest.
            self.ci = len(self.cands) if self.deg[p] >= self.prob.cap[p] else self.ci + 1
        else:
            self.excluded[x] = True
            self.ci += 1
        self._advance()
        return x, snap, known, take

    def _undo(self, undo: tuple) -> None:
        x, snap, known, take = undo
        self._restore(snap)
        if take:
            self._unplace(x, known)

    def _dfs(self, lb: float) -> None:
        """Both children of a state with bound ``lb``; the one with the lower bound first.

        Following the lower bound makes the first leaves good trees: on dense
        instances the bound is often exact at the optimum's stay set, so the
        optimum is found early and the rest is pruned by it.
        """
        search = self.search
        frame = search.stack[-1]
        bounds = {}
        for take in (True, False):
            undo = self._branch(take)
            bounds[take] = self._evaluate()
            self._undo(undo)
        order = sorted((True, False), key=lambda t: bounds[t])
        for i, take in enumerate(order):
            child = bounds[take]
            frame[2] = bounds[order[1]] if i == 0 else _INF  # the sibling still pending
            if child >= search.cutoff():
                continue
            undo = self._branch(take)
            search.stack.append([max(frame[0], child), child, _INF])
            self._dfs(child)
            search.stack.pop()
            self._undo(undo)
