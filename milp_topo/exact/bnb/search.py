"""A native branch-and-bound for the rooted constrained problem (eq. 6), independent of the MILP.

The search is written in plain Python with numpy and shares nothing with the
MILP (:mod:`milp_topo.milp`, :mod:`milp_topo.presolve`) beyond the instance and
the evaluator, so that a modelling error in one exact method cannot hide in both
(``milp-topo certify`` runs the two side by side).  The search, the bounds and
the proofs that they are valid are written out in ``models/bnb.md``.

Outline
-------
1. *Stay sets.*  Every feasible final tree ``Gf`` has a non-moving set ``N``: a
   subtree of ``Gi`` that contains the root and is closed under ``Gi`` parents
   (``PROBLEM.md`` section 3).  Nodes that cannot move (budget 0, or a ``Gi``
   descendant ``c`` with ``h(c) < d_Gi(c, v)``, fact 5) are in every ``N``.  All
   admissible stay sets are enumerated; each gets a lower bound and they are
   searched in increasing order of it.
2. *Placement.*  For a fixed ``N`` the ``Gi`` edges inside ``N`` are fixed and the
   moving nodes are hung below it.  The tree is generated node by node: each
   node in turn (``N`` in ``Gi`` breadth-first order, then the placed moving nodes
   first in, first out) decides, candidate by candidate, which unplaced moving
   nodes become its children.  Every tree with non-moving set exactly ``N`` is
   generated exactly once, and each placement is checked against eq. 5 at once.
   Of the two children of a state, the one with the lower bound is searched first.
3. *Bounds.*  The larger of two: (a) exact traffic among placed nodes, plus for
   every other pair a valid minimum distance derived from where each unplaced
   node can still hang (its movement budget included), sharpened by a degree
   argument per node (a node adjacent to ``k`` partners sees the rest at
   distance ``>= 2``); (b) the edge form: every tree edge carries the cut of the
   subtree below it, and each subtree is bounded by an exact least cut over the
   sets it can still be.  The Gomory-Hu value (fact 2) is a global floor.

References
----------
.. [1] Navaravong et al., eq. 1 (aggregate traffic), eq. 5 (movement), eq. 6.
.. [2] ``PROBLEM.md`` section 4, facts 2, 4 and 5.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ...core.bounds import gomory_hu
from ...core.instance import Instance
from ...core.trees import bfs_order, children_lists, root_tree

__all__ = ["BnbResult", "branch_and_bound", "stay_sets", "forced_stay"]

# Search states: each counts as "explored"; a state is cut as "pruned_bound" or
# "pruned_infeasible", or is a complete tree ("leaves").

_INF = np.inf
# Relative tolerance of "the bound reaches the incumbent": a subproblem is pruned
# when its bound is within this of the incumbent, so the proven optimum is exact
# up to this relative amount (far below the 1e-9 that certification compares at).
_PRUNE_RTOL = 1e-12
_TIME_CHECK_EVERY = 64
# Relative widths of the narrow passes above the least stay-set bound (then the full pass).
_NARROW_PASSES = (1e-9, 1e-3, 1e-2)
# The edge-form bound enumerates the subsets of the unplaced nodes: only up to this many.
_CUT_MAX_UNPLACED = 14
_SUBSETS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _subset_bits(u: int) -> tuple[np.ndarray, np.ndarray]:
    """All subsets of ``u`` items: a ``2^u x u`` 0/1 float matrix and the subsets' codes."""
    if u not in _SUBSETS:
        codes = np.arange(1 << u, dtype=np.int64)
        bits = ((codes[:, None] >> np.arange(u, dtype=np.int64)[None, :]) & 1).astype(float)
        _SUBSETS[u] = (bits, codes)
    return _SUBSETS[u]


@dataclass
class BnbResult:
    """What the search found.

    Attributes
    ----------
    parent : numpy.ndarray
        The best tree found (parent array over node indices, root ``-1``).
    cost : float
        Its aggregate traffic as the search computed it.
    bound : float
        A proven lower bound on the optimum (equal to ``cost`` when ``proven``).
    proven : bool
        True iff the search finished: ``cost`` is optimal.
    counts : dict
        Node counts of the search (see :func:`branch_and_bound`).
    """

    parent: np.ndarray
    cost: float
    bound: float
    proven: bool
    counts: dict[str, int] = field(default_factory=dict)
    incumbent_source: str = "initial"


class _Timeout(Exception):
    """Raised inside the search when the time limit is reached."""


class _Problem:
    """The instance facts the search reads, for one root (all in node indices)."""

    def __init__(self, instance: Instance, root: int):
        n = instance.n
        self.n = n
        self.root = root
        self.S = np.asarray(instance.sym_flows, dtype=float)
        self.total = self.S.sum(axis=1)
        self.pi = instance.initial_parent(root)
        self.dgi = np.asarray(instance.gi_distances, dtype=np.int64)
        # Unlimited budgets as a value no movement reaches (movements are <= 2n - 4).
        self.h = np.array([4 * n + 4 if b is None else b for b in instance.budgets], dtype=np.int64)
        self.gi_children = children_lists(self.pi)
        self.gi_order = bfs_order(self.pi, self.gi_children)
        depth = np.zeros(n, dtype=np.int64)
        for v in self.gi_order[1:]:
            depth[v] = depth[self.pi[v]] + 1
        self.gi_depth = depth
        # Gi descendants (or self) of every node, as a boolean matrix desc[v, c].
        desc = np.zeros((n, n), dtype=bool)
        for v in reversed(self.gi_order):
            desc[v, v] = True
            for c in self.gi_children[v]:
                desc[v] |= desc[c]
        self.gi_desc = desc

    def cost(self, parent: np.ndarray) -> float:
        """Aggregate traffic of a tree in pair form (eq. 1), from its own distances."""
        dist = _tree_distance_matrix(parent)
        return float(0.5 * (self.S * dist).sum())

    def feasible(self, parent: np.ndarray) -> bool:
        """Eq. 5 for every node, computed here (not by the evaluator) for the heuristic."""
        n = self.n
        children = children_lists(parent)
        order = bfs_order(parent, children)
        if len(order) != n or order[0] != self.root:
            return False
        stays = np.zeros(n, dtype=bool)
        stays[self.root] = True
        anchor = np.full(n, -1, dtype=np.int64)
        kdep = np.zeros(n, dtype=np.int64)
        for v in order[1:]:
            p = parent[v]
            if stays[p] and self.pi[v] == p:
                stays[v] = True
                continue
            a = p if stays[p] else anchor[p]
            anchor[v] = a
            kdep[v] = 1 if stays[p] else kdep[p] + 1
            if self.dgi[v, a] + kdep[v] - 2 > self.h[v]:
                return False
        return True


def _tree_distance_matrix(parent: np.ndarray) -> np.ndarray:
    """All-pairs hop distances of a rooted tree (breadth-first, row by row)."""
    n = len(parent)
    order = bfs_order(parent)
    dist = np.zeros((n, n), dtype=np.int64)
    seen = np.zeros(n, dtype=bool)
    seen[order[0]] = True
    for v in order[1:]:
        p = parent[v]
        # The new node is one hop further than its parent from every earlier node.
        dist[v, seen] = dist[p, seen] + 1
        dist[seen, v] = dist[v, seen]
        seen[v] = True
    return dist


def _max_flow_value(S: np.ndarray, source: np.ndarray, sink: np.ndarray) -> float:
    """Value of a maximum flow from the node set ``source`` to ``sink`` in the graph ``S``.

    Edmonds-Karp (shortest augmenting paths) on the graph with each side
    contracted to one node; the free nodes keep their edges.  Equal to the least
    cut ``S(X, V - X)`` over ``source <= X``, ``X`` disjoint from ``sink``.
    """
    free = np.flatnonzero(~source & ~sink)
    k = len(free) + 2
    cap = np.zeros((k, k))
    cap[1:-1, 1:-1] = S[np.ix_(free, free)]
    cap[0, 1:-1] = cap[1:-1, 0] = S[source][:, free].sum(axis=0)
    cap[-1, 1:-1] = cap[1:-1, -1] = S[sink][:, free].sum(axis=0)
    direct = float(S[source][:, sink].sum())
    if k == 2:
        return direct
    eps = 1e-15 * max(1.0, float(cap.max()))
    flow = 0.0
    t = k - 1
    while True:
        pred = np.full(k, -1, dtype=np.int64)
        pred[0] = 0
        frontier = np.array([0])
        while len(frontier) and pred[t] < 0:
            reach = (cap[frontier] > eps) & (pred < 0)[None, :]
            hit = reach.any(axis=0)
            if not hit.any():
                break
            new = np.flatnonzero(hit)
            pred[new] = frontier[reach[:, new].argmax(axis=0)]
            frontier = new
        if pred[t] < 0:
            return direct + flow
        path = [t]
        while path[-1] != 0:
            path.append(int(pred[path[-1]]))
        a = np.array(path[1:])
        b = np.array(path[:-1])
        push = float(cap[a, b].min())
        cap[a, b] -= push
        cap[b, a] += push
        flow += push


# ----------------------------------------------------------------- stay sets
def forced_stay(instance: Instance, root: int) -> np.ndarray:
    """Nodes that are non-moving in every feasible tree for ``root``.

    ``v`` must stay if it is the root, if ``h(v) = 0`` (a moving node moves at
    least one hop), if some ``Gi`` descendant ``c`` has ``h(c) < d_Gi(c, v)``
    (``PROBLEM.md`` fact 5), or if a ``Gi`` descendant of ``v`` must stay
    (the non-moving set is closed under ``Gi`` parents).

    Returns
    -------
    numpy.ndarray of bool

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], budgets=[0, 3, 0])
    >>> forced_stay(inst, 0).tolist()
    [True, True, True]
    """
    return _forced_stay(_Problem(instance, root))


def _forced_stay(prob: _Problem) -> np.ndarray:
    n = prob.n
    must = np.zeros(n, dtype=bool)
    must[prob.root] = True
    for v in range(n):
        if v == prob.root:
            continue
        below = np.flatnonzero(prob.gi_desc[v])
        if prob.h[v] == 0 or (prob.h[below] < prob.dgi[below, v]).any():
            must[v] = True
    # Close under Gi parents (a node can stay only if its Gi parent stays).
    for v in reversed(prob.gi_order):
        if must[v] and prob.pi[v] >= 0:
            must[prob.pi[v]] = True
    return must


def stay_sets(instance: Instance, root: int) -> list[np.ndarray]:
    """All admissible non-moving sets for ``root``, as boolean masks.

    An admissible set contains :func:`forced_stay`, the root, and with every
    node its ``Gi`` parent.  Every feasible tree's non-moving set is one of them.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], default_budget=None)
    >>> sorted(m.tolist() for m in stay_sets(inst, 0))
    [[True, False, False], [True, True, False], [True, True, True]]
    """
    prob = _Problem(instance, root)
    return _stay_sets(prob, _forced_stay(prob))


def _stay_sets(prob: _Problem, must: np.ndarray) -> list[np.ndarray]:
    order = prob.gi_order[1:]
    out: list[np.ndarray] = []
    current = np.zeros(prob.n, dtype=bool)
    current[prob.root] = True

    def rec(i: int) -> None:
        if i == len(order):
            out.append(current.copy())
            return
        v = order[i]
        if not current[prob.pi[v]]:
            rec(i + 1)  # its Gi parent moves, so it moves
            return
        current[v] = True
        rec(i + 1)
        current[v] = False
        if not must[v]:
            rec(i + 1)

    rec(0)
    return out


# ------------------------------------------------------------------ search
class _Placement:
    """Depth-first placement of the moving nodes below a fixed stay set ``N``.

    State: ``placed`` nodes with their distances ``D`` (exact: every path between
    placed nodes is placed), their anchor and depth below it; ``closed`` nodes
    have all their children decided; the ``current`` node is deciding its
    candidates one at a time.
    """

    def __init__(self, prob: _Problem, stay: np.ndarray, search: _Search):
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
        """A lower bound on every completion of the state (``inf`` if none is feasible).

        See ``models/bnb.md`` section "Bounds" for the proof of validity.
        """
        prob = self.prob
        n = prob.n
        P = self.placed
        U = ~P
        if not U.any():
            return self.known
        opened = P & ~self.closed
        cur = self.queue[self.qi] if self.qi < len(self.queue) else -1
        remaining = cur >= 0 and self.ci < len(self.cands)

        # Movement of an unplaced x hung at depth j below placed o: base[x, o] + j.
        anc = self.anchor
        base = prob.dgi[:, anc] + self.kdep[None, :] - 2
        h = prob.h[:, None]
        live = U[:, None] & opened[None, :]
        j1_ok = live & ~self.is_stay_parent
        j2_ok = live.copy()
        if cur >= 0:
            j1_ok[:, cur] &= ~self.excluded
            if not remaining:
                j1_ok[:, cur] = False
                j2_ok[:, cur] = False
        f1 = j1_ok & (base + 1 <= h)
        f2 = j2_ok & (base + 2 <= h)
        J = np.where(f1, 1.0, np.where(f2, 2.0, _INF))  # least feasible depth below o
        J2 = np.where(f2, 2.0, _INF)  # depth >= 2 below o (not adjacent to o)
        reach = np.isfinite(J)
        if not reach[U].any(axis=1).all():
            return _INF  # an unplaced node has nowhere left to hang

        D = self.D
        Doff = np.where(self.eye, _INF, D)
        # placed q, unplaced x, not adjacent: through x's first placed ancestor o.
        via = (Doff[:, None, :] + J[None, :, :]).min(axis=2)  # [q, x]
        lb2 = np.minimum(via, J2.T)
        adj = (J == 1.0).T  # [q, x]: x may become a child of q
        # two unplaced nodes: adjacent only if they can share a first placed ancestor.
        rf = reach.astype(float)
        share = (rf @ rf.T) > 0
        K = (J[:, :, None] + D[None, :, :]).min(axis=1)  # [x, o']
        far = (K[:, None, :] + J[None, :, :]).min(axis=2)  # [x, y]
        lbuu = np.where(share, 2.0, far)

        PU = P[:, None] & U[None, :]
        UU = U[:, None] & U[None, :] & ~self.eye
        LB2 = np.where(PU, lb2, 0.0)
        LB2 = LB2 + LB2.T + np.where(UU, lbuu, 0.0)
        # An infinite distance means "cannot be apart": any value is then valid, and
        # no tree distance reaches n, so cap there to keep the arithmetic finite.
        LB2 = np.minimum(LB2, float(n))
        ADJ = (PU & adj) | (PU & adj).T | (UU & share)
        S = prob.S
        rows = (S * LB2).sum()
        save = np.where(ADJ, S * (LB2 - 1.0), -1.0)
        save.sort(axis=1)
        save = save[:, ::-1]
        u_idx = np.flatnonzero(U)
        first = save[u_idx, 0]
        if (first < 0).any():
            return _INF  # an unplaced node cannot be adjacent to anyone
        mandatory = first.sum()
        pool = np.concatenate([save[u_idx, 1:].ravel(), save[np.flatnonzero(opened)].ravel()])
        units = len(u_idx)  # 2|U| unknown edge ends, |U| of them already taken above
        pool = pool[pool > 0]
        if len(pool) > units:
            top = np.partition(pool, len(pool) - units)[len(pool) - units :].sum()
        else:
            top = pool.sum()
        degree_bound = self.known + 0.5 * (rows - mandatory - top)
        return max(degree_bound, self._cut_bound(reach, share))

    def _cut_bound(self, reach: np.ndarray, share: np.ndarray) -> float:
        """Edge-form bound: every tree edge carries the cut of the subtree below it.

        ``T = sum over non-root v of S(sub(v), V - sub(v))``.  For a placed ``v``,
        ``sub(v)`` is its placed descendants ``D_v`` plus a set ``Y`` of unplaced
        nodes that can still hang below ``D_v`` (and must contain those that can
        hang nowhere else); for an unplaced ``x``, ``sub(x)`` is ``x`` plus
        unplaced nodes that can share its first placed ancestor.  Each term is
        bounded by the least cut over those sets, enumerated exactly.
        """
        prob = self.prob
        S = prob.S
        u_idx = np.flatnonzero(~self.placed)
        u = len(u_idx)
        if u > _CUT_MAX_UNPLACED:
            return self._cut_bound_by_flows(reach, share, u_idx)
        bits, codes = _subset_bits(u)
        S_uu = S[np.ix_(u_idx, u_idx)]
        cut_y = bits @ prob.total[u_idx] - ((bits @ S_uu) * bits).sum(axis=1)  # S(Y, V - Y)
        weights = np.left_shift(1, np.arange(u, dtype=np.int64))
        # Unplaced x: Y contains x, and only nodes that may lie below x.
        may = share[np.ix_(u_idx, u_idx)] | np.eye(u, dtype=bool)
        allowed = may.astype(np.int64) @ weights
        ok = bits.astype(bool) & ((codes[:, None] & ~allowed[None, :]) == 0)
        total = np.where(ok, cut_y[:, None], _INF).min(axis=0).sum()
        # Placed v other than the root: Y between "must hang below v" and "may".
        v_idx = np.flatnonzero(self.placed & (np.arange(prob.n) != prob.root))
        Zv = self.Z[v_idx]
        Zf = Zv.astype(float)
        cut_d = ((Zf @ S) * (1.0 - Zf)).sum(axis=1)
        s_d = Zf @ S[:, u_idx]  # [v, x] = S(D_v, x)
        r = reach[u_idx].astype(float)
        can = (r @ Zf.T) > 0  # [x, v]: some place x can hang from is below v
        must = (r @ (1.0 - Zf).T) == 0  # [x, v]: every such place is below v
        can_code = weights @ can
        must_code = weights @ must
        vals = cut_d[None, :] + cut_y[:, None] - 2.0 * (bits @ s_d.T)
        fit = ((codes[:, None] & ~can_code[None, :]) == 0) & (
            (codes[:, None] & must_code[None, :]) == must_code[None, :]
        )
        total += np.where(fit, vals, _INF).min(axis=0).sum()
        return float(total)

    def _cut_bound_by_flows(self, reach: np.ndarray, share: np.ndarray, u_idx: np.ndarray) -> float:
        """:meth:`_cut_bound` with each least cut found as a maximum flow (many unplaced nodes).

        The same terms; a term's value is the value of a feasible flow between
        the nodes forced inside the subtree and those forced outside, which by
        weak duality never exceeds the least cut, so the sum stays a valid bound
        even where the flow stops short of the maximum.
        """
        prob = self.prob
        n = prob.n
        U = ~self.placed
        total = 0.0
        may = share | self.eye
        for x in u_idx:
            inside = self.eye[x]
            outside = self.placed | (U & ~may[x])
            total += _max_flow_value(prob.S, inside, outside)
        r = reach.astype(float)
        for v in np.flatnonzero(self.placed & (np.arange(n) != prob.root)):
            below = self.Z[v]
            can = U & ((r @ below.astype(float)) > 0)
            must = U & ((r @ (~below).astype(float)) == 0)
            total += _max_flow_value(prob.S, below | must, (self.placed & ~below) | (U & ~can))
        return total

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
                raise _Timeout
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


class _Search:
    """Incumbent, counters and the time limit shared by the placements."""

    def __init__(self, prob: _Problem, parent: np.ndarray, cost: float, deadline: float | None):
        self.prob = prob
        self.best_parent = parent.copy()
        self.best_cost = cost
        self.source = "initial"
        self.deadline = deadline
        self.explored = 0
        self.leaves = 0
        self.pruned_bound = 0
        self.pruned_infeasible = 0
        self.stack: list[list] = []
        # An artificial cutoff below the incumbent for the narrow passes (see
        # branch_and_bound); states above it are left for a later pass.
        self.ceiling = _INF

    def cutoff(self) -> float:
        """States with a bound at or above this are not searched."""
        return min(self.best_cost - _PRUNE_RTOL * max(1.0, abs(self.best_cost)), self.ceiling)

    def offer(self, parent: np.ndarray, cost: float, source: str) -> None:
        if cost < self.best_cost - _PRUNE_RTOL * max(1.0, abs(self.best_cost)):
            self.best_cost = cost
            self.best_parent = parent.copy()
            self.source = source

    def pending_bound(self) -> float:
        """Least bound over the parts of the current placement not yet searched.

        Each frame of the stack is ``[path bound, own bound, pending sibling's
        bound]`` (path bound: the largest bound from the placement's root down to
        the frame, valid for everything below it).  Not yet searched: each
        pending sibling, and the deepest frame's own state.
        """
        out = _INF
        for i, (path, _, sibling) in enumerate(self.stack):
            out = min(out, max(path, sibling))
            if i == len(self.stack) - 1:
                out = min(out, path)
        return out


# -------------------------------------------------------------- heuristic
def _local_search(prob: _Problem, parent: np.ndarray, cost: float, deadline: float | None) -> tuple[np.ndarray, float]:
    """First-improvement descent over two moves, keeping the tree feasible.

    Move a subtree under another parent; or move one node alone under another
    parent, its children taking its place under its old parent.
    """
    n = prob.n
    parent = parent.copy()
    improved = True
    while improved:
        improved = False
        for v in range(n):
            if v == prob.root:
                continue
            if deadline is not None and time.perf_counter() > deadline:
                return parent, cost
            for trial in _moves(parent, v):
                if prob.feasible(trial):
                    c = prob.cost(trial)
                    if c < cost - _PRUNE_RTOL * max(1.0, cost):
                        parent, cost, improved = trial, c, True
                        break
    return parent, cost


def _moves(parent: np.ndarray, v: int):
    """The neighbours of a tree for node ``v`` (see :func:`_local_search`)."""
    sub = _subtree_mask(parent, v)
    old = parent[v]
    for w in np.flatnonzero(~sub):
        if w != old:
            trial = parent.copy()
            trial[v] = w
            yield trial
    kids = parent == v
    if kids.any():
        lifted = parent.copy()
        lifted[kids] = old
        for w in range(len(parent)):
            if w != v and w != old:
                trial = lifted.copy()
                trial[v] = w
                yield trial


def _subtree_mask(parent: np.ndarray, v: int) -> np.ndarray:
    n = len(parent)
    mask = np.zeros(n, dtype=bool)
    mask[v] = True
    changed = True
    while changed:
        new = mask | ((parent >= 0) & mask[np.maximum(parent, 0)])
        changed = bool((new != mask).any())
        mask = new
    return mask


# ------------------------------------------------------------------- driver
def branch_and_bound(
    instance: Instance,
    root: int,
    *,
    time_limit: float | None = None,
    heuristic: bool = True,
    shortcut: bool = True,
) -> BnbResult:
    """Solve the rooted constrained problem exactly by branch-and-bound.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    time_limit : float, optional
        Seconds; on expiry the incumbent and a proven bound are returned with
        ``proven=False``.
    heuristic : bool
        Warm-start the incumbent with a feasible local search from the initial
        tree (the initial tree itself is always the first incumbent).
    shortcut : bool
        If the Gomory-Hu tree is feasible for this root it is optimal (its cost
        is a lower bound, fact 2): return it without searching.  Tests turn this
        off to exercise the search on unlimited budgets.

    Returns
    -------
    BnbResult
        ``counts`` has ``explored`` (search states bounded, over all passes),
        ``pruned_bound``, ``pruned_infeasible``, ``leaves`` (complete trees
        reached), ``passes`` (narrow passes plus the full one), and for the stay
        sets ``stay_sets``, ``stay_sets_searched``, ``stay_sets_pruned`` (of the
        last pass).

    Examples
    --------
    >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("B", "C")],
    ...                        flows={("A", "C"): 1.0}, default_budget=None, root="A")
    >>> res = branch_and_bound(inst, 0)
    >>> res.proven, res.cost
    (True, 1.0)

    References
    ----------
    .. [1] ``models/bnb.md``; Navaravong et al., eq. 6.
    """
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    prob = _Problem(instance, root)
    gh = gomory_hu(instance)
    parent0 = prob.pi.copy()
    search = _Search(prob, parent0, prob.cost(parent0), deadline)
    counts: dict[str, int] = {}

    def result(proven: bool, bound: float) -> BnbResult:
        counts.update(
            explored=search.explored,
            pruned_bound=search.pruned_bound,
            pruned_infeasible=search.pruned_infeasible,
            leaves=search.leaves,
        )
        best = search.best_cost
        return BnbResult(
            parent=search.best_parent,
            cost=best,
            bound=best if proven else min(bound, best),
            proven=proven,
            counts=counts,
            incumbent_source=search.source,
        )

    gh_parent = root_tree(prob.n, gh.edges, root)
    if shortcut and prob.feasible(gh_parent):
        # The unconstrained optimum is feasible: its cost is a lower bound, so it is optimal.
        search.offer(gh_parent, prob.cost(gh_parent), "gomory_hu")
        counts.update(stay_sets=0, stay_sets_searched=0, stay_sets_pruned=0)
        return result(True, search.best_cost)
    floor = gh.cost
    if heuristic:
        p, c = _local_search(prob, parent0, search.best_cost, deadline)
        search.offer(p, c, "local_search")

    # One recursion level per decision: at most n candidates for each of n nodes.
    sys.setrecursionlimit(max(sys.getrecursionlimit(), prob.n * prob.n + 200))
    must = _forced_stay(prob)
    sets = _stay_sets(prob, must)
    counts["stay_sets"] = len(sets)
    roots: list[tuple[float, int]] = []
    complete = 0  # stay sets that are the whole tree: Gi itself, nothing to place
    for k, stay in enumerate(sets):
        if deadline is not None and time.perf_counter() > deadline:
            # Not every stay set has a bound yet: only the global floor is proven.
            counts.update(stay_sets_searched=0, stay_sets_pruned=0)
            return result(False, floor)
        pl = _Placement(prob, stay, search)
        lb = pl.bound() if pl.qi < len(pl.queue) or pl.n_placed == prob.n else _INF
        if pl.n_placed == prob.n:
            search.offer(pl.parent, pl.known, "search")
            complete += 1
            continue
        # Kept as (bound, index) only: placements are rebuilt when searched (memory).
        roots.append((max(lb, floor), k))
    roots.sort()
    # Narrow passes first: only states whose bound is within a small factor of the
    # least stay-set bound.  The bounds are often exact along the optimum's path,
    # so a narrow pass finds it fast; the final pass (no ceiling) is the full
    # search, started from that incumbent, and is the only one that proves.
    low = roots[0][0] if roots else _INF
    ceilings = [low * (1.0 + d) for d in _NARROW_PASSES]
    passes = 0
    for ceiling in [*ceilings, _INF]:
        if ceiling < _INF and ceiling >= search.cutoff():
            continue  # the incumbent is already below it: the full pass does the same
        passes += 1
        search.ceiling = ceiling
        searched, pruned = complete, 0
        for i, (lb, k) in enumerate(roots):
            if lb >= search.cutoff():
                pruned += len(roots) - i
                break
            searched += 1
            try:
                _Placement(prob, sets[k], search).run()
            except _Timeout:
                counts.update(stay_sets_searched=searched, stay_sets_pruned=pruned, passes=passes)
                rest = [t[0] for t in roots[i + 1 :]]
                pending = max(search.pending_bound(), lb) if search.stack else lb
                # States cut by a ceiling have bounds at or above it.
                return result(False, max(floor, min([pending, ceiling, *rest])))
            search.stack.clear()
    search.ceiling = _INF
    counts.update(stay_sets_searched=searched, stay_sets_pruned=pruned, passes=passes)
    return result(True, search.best_cost)
