"""Depth-first placement of the moving nodes below a fixed stay set (``models/bnb.md`` section 2).

For a fixed non-moving set ``N`` the ``Gi`` edges inside ``N`` are fixed and the
moving nodes are hung below it.  The tree is generated node by node: each node
in turn (``N`` in ``Gi`` breadth-first order, then the placed moving nodes first
in, first out) decides, candidate by candidate, which unplaced moving nodes
become its children.  Every tree with non-moving set exactly ``N`` is generated
exactly once, and each placement is checked against eq. 5 at once.  Of the two
children of a state, the one with the lower bound is searched first.

Every state is bounded by :meth:`Placement.bound` (``models/bnb.md`` section 3),
the larger of two: (a) the exact traffic among placed nodes plus, for every other
pair, a valid minimum distance derived from where each unplaced node can still
hang (its movement budget included), sharpened by a degree argument per node (a
node adjacent to ``k`` partners sees the rest at distance ``>= 2``); (b) the edge
form: every tree edge carries the cut of the subtree below it, and each subtree is
bounded by an exact least cut over the sets it can still be.

Near the cutoff, the root state first probes the heavy movers' links to the placed
robots (``models/bnb.md`` section 3g): a link whose state, the mover placed there, is
bounded at or above the cutoff is refused for the whole search (no tree below the
cutoff uses it), which lets the bound see early what it would see only once the robot
whose turn it is decides.
"""

from __future__ import annotations

import numpy as np

from ...core.contract.result import TimeUp
from .flows import CutMemo, least_cuts
from .positions import placement_bound
from .problem import Problem
from .shares import split_parts
from .state import Search
from .staybound import contracted_cut_tree, split_rest

__all__ = ["Placement", "CUT_MAX_UNPLACED", "through_ancestors"]

_INF = np.inf
# The edge-form bound enumerates the subsets of the unplaced nodes: only up to this many.
CUT_MAX_UNPLACED = 14
# The root probe (section 3g): only where the root bound is within this share of the cutoff,
# for the movers with a requirement of at least this share of the largest.
PROBE_GAP = 1e-3
PROBE_HEAVY = 0.1
# At most this many probed states per node (hotspot n = 100-150, h 10: 92-129 in all); the
# heaviest movers first.
PROBE_PER_NODE = 4
_SUBSETS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _subset_bits(u: int) -> tuple[np.ndarray, np.ndarray]:
    """All subsets of ``u`` items: a ``2^u x u`` 0/1 float matrix and the subsets' codes."""
    if u not in _SUBSETS:
        codes = np.arange(1 << u, dtype=np.int64)
        bits = ((codes[:, None] >> np.arange(u, dtype=np.int64)[None, :]) & 1).astype(float)
        _SUBSETS[u] = (bits, codes)
    return _SUBSETS[u]


def through_ancestors(D: np.ndarray, J: np.ndarray, placed: np.ndarray, live: np.ndarray) -> tuple:
    """The least distances through first placed ancestors (``models/bnb.md`` section 3, valid minimum distances).

    ``via[q, x] = min over o != q of D[q, o] + J[x, o]`` (placed ``q``, unplaced ``x``) and
    ``far[x, y] = min over o, o' of J[x, o] + D[o, o'] + J[y, o']`` (unplaced ``x, y``);
    ``inf`` elsewhere.  ``J[x, o]`` is finite only where ``o`` is ``live`` (open, with room),
    so the minimisations run over the live ``o`` only, and only the placed ``q`` and the
    unplaced ``x, y`` are computed: ``|P| |U| |live|`` and ``|U|^2 |live|`` entries where
    the full arrays were ``n^3`` (hotspot ``n = 100``: 0.036 s to 0.013 s of CPU a bound).
    """
    n = len(D)
    p_idx = np.flatnonzero(placed)
    u_idx = np.flatnonzero(~placed)
    o_idx = np.flatnonzero(live)
    Ju = J[np.ix_(u_idx, o_idx)]  # [x, o]
    Dpo = D[np.ix_(p_idx, o_idx)]
    Dpo = np.where(p_idx[:, None] == o_idx[None, :], _INF, Dpo)  # o != q
    via = np.full((n, n), _INF)
    far = np.full((n, n), _INF)
    if len(o_idx) and len(u_idx):
        via[np.ix_(p_idx, u_idx)] = (Dpo[:, None, :] + Ju[None, :, :]).min(axis=2)
        K = (Ju[:, :, None] + D[np.ix_(o_idx, o_idx)][None, :, :]).min(axis=1)  # [x, o']
        far[np.ix_(u_idx, u_idx)] = (K[:, None, :] + Ju[None, :, :]).min(axis=2)
    return via, far


class _Requirements:
    """One requirement matrix with its row sums and the memos of its least cuts and cut-tree values."""

    def __init__(self, S: np.ndarray, cut_memo: CutMemo | None = None, tree_memo: CutMemo | None = None):
        self.S = S
        self.total = S.sum(axis=1)
        self.cut_memo = cut_memo if cut_memo is not None else CutMemo(S)
        self.tree_memo = tree_memo if tree_memo is not None else CutMemo(S)


class Placement:
    """Depth-first placement of the moving nodes below a fixed stay set ``N``.

    State: ``placed`` nodes with their distances ``D`` (exact: every path between
    placed nodes is placed), their anchor and depth below it, their degree so far
    (``deg``) and the total movement of the placed moving nodes (``moved``);
    ``closed`` nodes have all their children decided; the ``current`` node is
    deciding its candidates one at a time.  A node that reaches its degree limit
    is closed at once (its remaining candidates are refused).
    """

    def __init__(
        self,
        prob: Problem,
        stay: np.ndarray,
        search: Search,
        move: np.ndarray | None = None,
        shares: np.ndarray | None = None,
    ):
        n = prob.n
        self.prob = prob
        self.search = search
        self.stay = stay
        self.req = _Requirements(prob.S, search.cut_memo, search.tree_memo)
        # The split of the stay set's bound (models/bnb.md section 3e): its heavy far pairs at
        # their shares, bounded by their least distances in each state, the rest by the cut bound.
        self.split = None
        if shares is not None and np.any(shares > 0):
            parts = split_parts(prob, stay, ~stay if move is None else move, shares, search.deadline)
            if parts is not None:
                iu, ju, w, L, groups = parts
                self.split = (iu, ju, w, L, groups, _Requirements(split_rest(prob.S, iu, ju, w)))
        self.placed = stay.copy()
        self.closed = np.zeros(n, dtype=bool)
        self.excluded = np.zeros(n, dtype=bool)  # decided "not a child" of the current node
        # refused[x, o]: every completion with x a child of o costs at least the cutoff (a probe, section 3g)
        self.refused = np.zeros((n, n), dtype=bool)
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
        ok &= ~self.refused[:, o]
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

    # -- the bounds (models/bnb.md section 3)
    def bound(self) -> float:
        """A lower bound on every completion of the state (``inf`` if none is feasible).

        See ``models/bnb.md`` section "Bounds" for the proof of validity.  The
        section 9 limits enter as feasibility: a node at its degree limit takes no
        more children, and no unplaced node may move more than the team budget has
        left, nor may all of them together.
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
        h = np.minimum(prob.h, prob.hops - self.moved)[:, None]
        live = U[:, None] & (opened & (self.deg < prob.cap))[None, :]
        j1_ok = live & ~self.is_stay_parent & ~self.refused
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
        if prob.hops_limited:
            # Movement grows with the depth below o, so base + J is each node's least movement.
            least = np.where(reach, base + J, _INF)[U].min(axis=1)
            if self.moved + least.sum() > prob.hops:
                return _INF

        D = self.D
        via, far = through_ancestors(D, J, P, live.any(axis=0))
        lb2 = np.minimum(via, J2.T)
        adj = (J == 1.0).T  # [q, x]: x may become a child of q
        # two unplaced nodes: adjacent only if they can share a first placed ancestor.
        rf = reach.astype(float)
        share = (rf @ rf.T) > 0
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
        if prob.limited:
            # Degree limits: a node has at most cap - (its fixed links) unknown neighbours (section 3).
            room = np.where(P, prob.cap - self.deg, prob.cap)
            save = np.where(np.arange(n)[None, :] < room[:, None], save, -1.0)
        pool = np.concatenate([save[u_idx, 1:].ravel(), save[np.flatnonzero(opened)].ravel()])
        units = len(u_idx)  # 2|U| unknown edge ends, |U| of them already taken above
        pool = pool[pool > 0]
        if len(pool) > units:
            top = np.partition(pool, len(pool) - units)[len(pool) - units :].sum()
        else:
            top = pool.sum()
        degree_bound = self.known + 0.5 * (rows - mandatory - top)
        cutoff = self.search.cutoff()
        if degree_bound >= cutoff:
            # Pruned whatever the cut bound adds: the state is cut either way, and the cut bound
            # is 60% of a state's cost (hotspot n = 100, h 3: the degree bound is the larger in
            # 80% of the states and prunes 40% of them alone).
            return degree_bound
        below = self._below(J, base, h)
        best = max(degree_bound, self._cut_bound(reach, below, self.req))
        if prob.degree_limited and best < cutoff:  # where the movers fit, links counted (section 3j)
            best = max(best, self._positions_bound(f1, j2_ok, base, h, cur, remaining))
        if self.split is None or best >= cutoff:
            return best
        # Section 3e: T_S = T_S1 + T_S2; T_S1 at least each heavy pair's least distance in this
        # state (exact between placed nodes, 1 where the two may be adjacent, else the
        # non-adjacent bound), never below the stay set's own (depth-aware) least distance.
        # A group of one robot's pairs at least its stay-set value too (section 3h, Lemma 10).
        iu, ju, w, L_stay, groups, rest = self.split
        PP = P[iu] & P[ju]
        here = np.where(PP, D[iu, ju], np.where(ADJ[iu, ju], 1.0, LB2[iu, ju]))
        per = w * np.maximum(here, L_stay)
        part = float(per.sum()) + sum(max(0.0, value - float(per[members].sum())) for members, value in groups)
        return max(best, part + self._cut_bound(reach, below, rest))

    def _positions_bound(
        self, f1: np.ndarray, j2_ok: np.ndarray, base: np.ndarray, h: np.ndarray, cur: int, remaining: bool
    ) -> float:
        """Section 3j's bound for this state (:func:`~.positions.placement_bound`)."""
        room = len(self.cands) - self.ci if remaining else 0  # the current node's children: its candidates left
        return self.known + placement_bound(self.prob, self.placed, self.D, self.deg, f1, j2_ok, base, h, cur, room)

    def _below(self, J: np.ndarray, base: np.ndarray, h: np.ndarray) -> np.ndarray:
        """``[x, y]``: unplaced ``y`` may hang below unplaced ``x`` (``models/bnb.md`` section 3i).

        Below ``x`` means below ``x``'s first placed ancestor ``o`` too, at least one deeper
        than ``x``, who is at least ``J[x, o]`` below ``o``: so ``y`` moves at least
        ``base[y, o] + J[x, o] + 1``, within its budget for some ``o``.  A min-plus product over
        the ``o``, in blocks of about four million entries.
        """
        n = self.prob.n
        u_idx = np.flatnonzero(~self.placed)
        out = np.zeros((n, n), dtype=bool)
        Jx = J[u_idx]
        o_idx = np.flatnonzero(np.isfinite(Jx).any(axis=0))
        if not len(u_idx) or not len(o_idx):
            return out
        Jx = Jx[:, o_idx]
        By = base[np.ix_(u_idx, o_idx)]
        hy = h[u_idx, 0]
        block = max(1, 4_000_000 // (len(u_idx) * len(o_idx)))
        for lo in range(0, len(u_idx), block):
            least = (Jx[lo : lo + block, None, :] + By[None, :, :]).min(axis=2)  # [x, y]
            out[np.ix_(u_idx[lo : lo + block], u_idx)] = least + 1 <= hy[None, :]
        return out

    def _cut_bound(self, reach: np.ndarray, below: np.ndarray, req: _Requirements) -> float:
        """Bound (b), the edge form: every tree edge carries the cut of the subtree below it.

        ``T = sum over non-root v of S(sub(v), V - sub(v))``.  For a placed ``v``,
        ``sub(v)`` is its placed descendants ``D_v`` plus a set ``Y`` of unplaced
        nodes that can still hang below ``D_v`` (and must contain those that can
        hang nowhere else); for an unplaced ``x``, ``sub(x)`` is ``x`` plus
        unplaced nodes that may hang below it (``below[x]``, :meth:`_below`).  Each term is
        bounded by the least cut over those sets, enumerated exactly.  ``req`` holds the
        requirements bounded (``prob.S``, or the part a split leaves to the cuts).
        """
        prob = self.prob
        S = req.S
        u_idx = np.flatnonzero(~self.placed)
        u = len(u_idx)
        if u > CUT_MAX_UNPLACED:
            return self._cut_bound_by_flows(reach, below, u_idx, req)
        bits, codes = _subset_bits(u)
        S_uu = S[np.ix_(u_idx, u_idx)]
        cut_y = bits @ req.total[u_idx] - ((bits @ S_uu) * bits).sum(axis=1)  # S(Y, V - Y)
        weights = np.left_shift(1, np.arange(u, dtype=np.int64))
        # Unplaced x: Y contains x, and only nodes that may lie below x.
        may = below[np.ix_(u_idx, u_idx)] | np.eye(u, dtype=bool)
        allowed = may.astype(np.int64) @ weights
        ok = bits.astype(bool) & ((codes[:, None] & ~allowed[None, :]) == 0)
        total = max(np.where(ok, cut_y[:, None], _INF).min(axis=0).sum(), self._unplaced_cut_tree(req))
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

    def _cut_bound_by_flows(self, reach: np.ndarray, below: np.ndarray, u_idx: np.ndarray, req: _Requirements) -> float:
        """:meth:`_cut_bound` with each least cut found as a maximum flow (many unplaced nodes).

        The same terms; a term's value is the value of a feasible flow between
        the nodes forced inside the subtree and those forced outside, which by
        weak duality never exceeds the least cut, so the sum stays a valid bound
        even where the flow stops short of the maximum.
        """
        prob = self.prob
        n = prob.n
        P = self.placed
        U = ~P
        deadline = self.search.deadline
        may = below | self.eye
        # Unplaced x: x inside, the placed nodes and what cannot hang below x outside.
        x_out = P[None, :] | (U[None, :] & ~may[u_idx])
        memo = req.cut_memo
        total = float(least_cuts(req.S, self.eye[u_idx], x_out, deadline, memo).sum())
        total = max(total, self._unplaced_cut_tree(req))
        # Placed v: its placed descendants and what must hang below them inside, the rest outside.
        v_idx = np.flatnonzero(P & (np.arange(n) != prob.root))
        if len(v_idx):
            below = self.Z[v_idx]  # [i, o]
            r = reach.astype(float)  # [x, o]
            can = U[None, :] & ((below.astype(float) @ r.T) > 0)
            must = U[None, :] & (((~below).astype(float) @ r.T) == 0)
            total += float(
                least_cuts(req.S, below | must, (P[None, :] & ~below) | (U[None, :] & ~can), deadline, memo).sum()
            )
        return total

    def _unplaced_cut_tree(self, req: _Requirements) -> float:
        """The unplaced nodes' parent edges together: the Gomory-Hu value with the placed nodes contracted.

        The placed nodes are connected in every completion and the edges among
        them are fixed, so the others are the edges of a spanning tree of the
        unplaced nodes plus the contracted placed set, each with all placed nodes
        on one side (:func:`~.staybound.contracted_cut_tree`, Hu's theorem).
        """
        return contracted_cut_tree(req.S, self.placed, self.search.deadline, req.tree_memo)

    # -- depth-first search
    def run(self) -> None:
        """Search every completion of the current state (its root state, normally)."""
        lb = self._evaluate()
        if lb < self.search.cutoff() and self.n_placed < self.prob.n and self._probe(lb):
            lb = self._evaluate()
        if lb < self.search.cutoff():
            self.search.push(lb, lb)
            self._dfs(lb)

    def _probe(self, lb: float) -> bool:
        """Refuse the links of heavy movers to staying robots that no tree below the cutoff uses (section 3g).

        Only near the cutoff (within :data:`PROBE_GAP` of it) and only for the movers with a
        requirement of at least :data:`PROBE_HEAVY` of the largest: for each such unplaced ``x``
        and each placed ``o`` it may become a child of, the state with ``x`` placed below ``o``
        is bounded; at or above the cutoff, ``x`` is never a child of ``o`` in this search.
        The heaviest movers first, at most :data:`PROBE_PER_NODE` states per node in all.
        Returns whether anything was refused.

        Raises
        ------
        TimeUp
            Once the search's deadline has passed.
        """
        prob, search = self.prob, self.search
        cutoff = search.cutoff()
        if not np.isfinite(cutoff) or cutoff - lb > PROBE_GAP * cutoff:
            return False
        top = float(prob.S.max())
        largest = prob.S.max(axis=1)
        heavy = np.flatnonzero(~self.placed & (largest >= PROBE_HEAVY * top))
        if not len(heavy):
            return False
        heavy = heavy[np.argsort(-largest[heavy], kind="stable")]
        budget = PROBE_PER_NODE * prob.n
        # The parents a mover may take now: placed, open, with room, within its budget.
        parents = np.flatnonzero(self.placed & ~self.closed).tolist()
        ok = {o: self._direct_ok(o) for o in parents}
        refused = False
        cur = self.queue[self.qi] if self.qi < len(self.queue) else -1
        for x, o in [(x, o) for x in heavy.tolist() for o in parents]:
            if budget <= 0:
                break
            if not ok[o][x] or (o == cur and self.excluded[x]):
                continue
            if search.deadline.expired():
                raise TimeUp  # as a least cut would: the callers report the bound so far
            budget -= 1
            known = self.known
            self._place(x, o)
            try:
                value = self.bound()
            finally:
                self._unplace(x, known)
            if value >= cutoff:
                self.refused[x, o] = refused = True
        if refused and cur >= 0:
            self.cands = self.cands[: self.ci] + [c for c in self.cands[self.ci :] if not self.refused[c, cur]]
            self._advance()
        return refused

    def _evaluate(self) -> float:
        """Count the state and bound it: a leaf is offered and returns ``inf``."""
        search = self.search
        search.visit()
        if self.moved > self.prob.hops:
            # A node's candidate list is filtered by the team budget when the node opens;
            # each child placed since has spent some of it, so re-check the total here.
            search.count_infeasible()
            return _INF
        if self.n_placed == self.prob.n:
            search.leaf(self.parent, self.known)
            return _INF
        if self.qi >= len(self.queue):
            search.count_infeasible()
            return _INF
        lb = self.bound()
        if not np.isfinite(lb):
            search.count_infeasible()
        elif lb >= search.cutoff():
            search.count_pruned()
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
        search = self.search  # its deepest frame is this state's (each child's frame is closed again)
        bounds = {}
        for take in (True, False):
            undo = self._branch(take)
            bounds[take] = self._evaluate()
            self._undo(undo)
        order = sorted((True, False), key=lambda t: bounds[t])
        path = search.path_bound()
        for i, take in enumerate(order):
            child = bounds[take]
            search.set_pending_sibling(bounds[order[1]] if i == 0 else _INF)
            if child >= search.cutoff():
                continue
            undo = self._branch(take)
            search.push(max(path, child), child)
            self._dfs(child)
            search.pop()
            self._undo(undo)
