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

import time
from typing import TYPE_CHECKING

import numpy as np

from ...core.result import TimeUp
from .bounds import state_bound
from .problem import Problem

if TYPE_CHECKING:
    from .search import Search

__all__ = ["Placement"]

_INF = np.inf
_TIME_CHECK_EVERY = 64


class Placement:
    """Depth-first placement of the moving nodes below a fixed stay set ``N``.

    State: ``placed`` nodes with their distances ``D`` (exact: every path between
    placed nodes is placed), their anchor and depth below it; ``closed`` nodes
    have all their children decided; the ``current`` node is deciding its
    candidates one at a time.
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
        self._open_current()

    # -- candidates of the current node
    def _direct_ok(self, o: int) -> np.ndarray:
        """Unplaced nodes that may become children of placed node ``o`` (eq. 5)."""
        prob = self.prob
        a = self.anchor[o]
        k = self.kdep[o] + 1
        ok = ~self.placed & (prob.dgi[:, a] + k - 2 <= prob.h)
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
        self.queue.append(x)
        self.n_placed += 1

    def _unplace(self, x: int, known: float) -> None:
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
        if search.explored % _TIME_CHECK_EVERY == 0 and search.deadline is not None:
            if time.perf_counter() > search.deadline:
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
            self._place(x, self.queue[self.qi])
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
