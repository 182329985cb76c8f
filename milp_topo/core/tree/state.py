"""The state of one final tree: Algorithm 1 / eq. 5 facts, edge traffic and the limits.

:class:`TreeState` is the one place that turns a rooted final tree ``Gf`` into
its non-moving set, anchors, movements (``PROBLEM.md`` section 3), per-edge
traffic (eq. 1 in edge form) and its answers to "are the limits met?" (budgets,
degree limits and the team budget of section 9).  The evaluator reports these
facts; the heuristics use the same object to search (a subtree move changes the
movement of the moved nodes only, see :meth:`TreeState.feasible_after_move`).

The exact branch-and-bound and the brute force do not use it, on purpose: they
certify the other methods, so one modelling error must not hide in both.

References
----------
.. [1] Navaravong et al., eq. 1 (aggregate traffic), Algorithm 1 (anchors),
   eq. 5 (movement).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import numpy as np

from ..instance.instance import Instance
from .parent_array import ancestor_matrix, bfs_order, children_lists, depths, subtree_cut_flows, tree_degrees

__all__ = ["TreeState", "anchor_step", "nonmoving_and_anchors", "movements"]


def anchor_step(nonmoving: np.ndarray, anchor: np.ndarray, initial_parent: np.ndarray, v: int, p: int) -> None:
    """Algorithm 1 for one node ``v`` below ``p``, whose own facts are known (in place).

    ``v`` is non-moving iff ``p`` is and ``p`` is its ``Gi`` parent; a moving
    node's anchor is ``p`` if ``p`` is non-moving, else ``p``'s anchor (``-1`` for
    non-moving nodes).
    """
    if nonmoving[p] and initial_parent[v] == p:
        nonmoving[v] = True
        anchor[v] = -1
    else:
        nonmoving[v] = False
        anchor[v] = p if nonmoving[p] else anchor[p]


def nonmoving_and_anchors(
    parent: np.ndarray, initial_parent: np.ndarray, order: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """The non-moving set ``N`` and the anchors of the (possibly partial) tree ``parent``.

    ``order`` lists the tree's nodes parents first, the root first; nodes not in
    it are reported as moving with anchor ``-1``.
    """
    n = len(parent)
    nonmoving = np.zeros(n, dtype=bool)
    anchor = np.full(n, -1, dtype=np.int64)
    nonmoving[order[0]] = True
    for v in order[1:]:
        anchor_step(nonmoving, anchor, initial_parent, v, int(parent[v]))
    return nonmoving, anchor


def movements(gi_distances: np.ndarray, anchor: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Eq. 5: ``m(v) = d_Gi(v, a(v)) + d_Gf(v, a(v)) - 2`` for nodes with an anchor, else 0."""
    moving = np.flatnonzero(anchor >= 0)
    a = anchor[moving]
    out = np.zeros(len(anchor), dtype=np.int64)
    out[moving] = gi_distances[moving, a] + depth[moving] - depth[a] - 2
    return out


class TreeState:
    """A rooted final tree with its section-3 facts, edge traffic and limit answers.

    Parameters
    ----------
    instance : Instance
    parent : numpy.ndarray
        ``Gf`` as a parent array (its ``-1`` entry is the root); copied.
    initial_parent : numpy.ndarray, optional
        ``Gi`` rooted at the same root (computed when left out).

    Attributes
    ----------
    parent, children, order, root, depth
        The tree, its child lists, breadth-first order, root index and depths.
    nonmoving, anchor, movement : numpy.ndarray
        ``N``, the anchors (``-1`` for non-moving nodes) and ``m(v)`` of eq. 5.

    Examples
    --------
    >>> import numpy as np
    >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("A", "C")],
    ...                        flows={("B", "C"): 1.0}, budgets={"C": 1})
    >>> st = TreeState(inst, np.array([-1, 0, 1]))
    >>> st.movement.tolist(), st.cost, st.feasible
    ([0, 0, 1], 1.0, True)
    """

    def __init__(self, instance: Instance, parent: np.ndarray, *, initial_parent: np.ndarray | None = None):
        self.instance = instance
        self.parent = np.array(parent, dtype=np.int64)
        self.children = children_lists(self.parent)
        self.order = bfs_order(self.parent, self.children)
        self.root = int(self.order[0])
        self.initial_parent = instance.initial_parent(self.root) if initial_parent is None else initial_parent
        self.depth = depths(self.parent, self.order)
        self.nonmoving, self.anchor = nonmoving_and_anchors(self.parent, self.initial_parent, self.order)
        self.movement = movements(instance.gi_distances, self.anchor, self.depth)

    # ------------------------------------------------------------ facts
    @cached_property
    def z(self) -> np.ndarray:
        """The ancestor matrix, ``z[w, b]`` iff ``w`` is an ancestor of ``b`` or ``b`` itself."""
        return ancestor_matrix(self.parent, self.order)

    @cached_property
    def zf(self) -> np.ndarray:
        """:attr:`z` as floats, for the products of :meth:`move_deltas` (built once per tree)."""
        return self.z.astype(np.float64)

    @cached_property
    def edge(self) -> np.ndarray:
        """Flow carried by the edge above each node (0 at the root)."""
        return subtree_cut_flows(self.parent, self.instance.sym_flows)

    @cached_property
    def cost(self) -> float:
        """Aggregate traffic ``T(Gf)`` (edge form)."""
        return float(self.edge.sum())

    @cached_property
    def degree(self) -> np.ndarray:
        """Neighbours of every node in ``Gf``."""
        return tree_degrees(self.parent)

    @property
    def moving_order(self) -> list[int]:
        """The moving nodes in breadth-first order of ``Gf``."""
        return [v for v in self.order if not self.nonmoving[v]]

    @property
    def total_hops(self) -> int:
        """Sum of all movements."""
        return int(self.movement.sum())

    # ------------------------------------------------------------ limits
    def budget_violators(self) -> list[int]:
        """Nodes over their own budget, in breadth-first order of ``Gf``."""
        caps = self.instance.budget_caps()
        budgets = self.instance.budgets
        return [v for v in self.moving_order if budgets[v] is not None and self.movement[v] > caps[v]]

    def degree_violators(self) -> list[int]:
        """Nodes with more neighbours than their degree limit, by index."""
        if not self.instance.has_degree_limits:
            return []
        return [int(v) for v in np.flatnonzero(self.degree > self.instance.degree_caps())]

    def team_excess(self) -> int:
        """Hops over the team budget (0 when it holds or there is none)."""
        limit = self.instance.max_total_hops
        return 0 if limit is None else max(0, self.total_hops - int(limit))

    @property
    def feasible(self) -> bool:
        """True iff every budget, degree limit and the team budget hold."""
        return not self.budget_violators() and not self.degree_violators() and not self.team_excess()

    def hang(self, v: int, u: int) -> int | None:
        """Total movement of ``v``'s subtree if it were hung below ``u`` (outside it).

        ``None`` as soon as a node of the subtree would break its own budget.  Only
        the subtree's nodes change movement: every other node keeps its
        ancestors.
        """
        inst = self.instance
        caps = inst._budget_caps  # read only: budget_caps() copies, and this runs per candidate move
        budgets = inst.budgets
        dist = inst.gi_distances
        pi = self.initial_parent
        # Per subtree node: non-moving flag, level below the anchor, anchor (itself if non-moving).
        stay: dict[int, bool] = {}
        lev: dict[int, int] = {}
        anc: dict[int, int] = {}
        u_stays = bool(self.nonmoving[u])
        u_lev = 0 if u_stays else int(self.depth[u] - self.depth[self.anchor[u]])
        u_anchor = u if u_stays else int(self.anchor[u])
        total = 0
        queue = [v]
        head = 0
        while head < len(queue):
            b = queue[head]
            head += 1
            if b == v:
                q, q_stays, q_lev, q_anchor = u, u_stays, u_lev, u_anchor
            else:
                q = int(self.parent[b])
                q_stays, q_lev, q_anchor = stay[q], lev[q], anc[q]
            if q_stays and pi[b] == q:
                stay[b], lev[b], anc[b] = True, 0, b
            else:
                stay[b], lev[b], anc[b] = False, q_lev + 1, (q if q_stays else q_anchor)
                m = int(dist[b, anc[b]]) + lev[b] - 2
                if budgets[b] is not None and m > caps[b]:
                    return None
                total += m
            queue.extend(self.children[b])
        return total

    def feasible_after_move(self, v: int, u: int) -> bool:
        """Would the limits the move touches hold with ``v``'s subtree hung below ``u``?

        Checks what the move changes: the budgets of the subtree's nodes, the
        degree of ``u`` and the team total.  So for a feasible tree the answer
        is the feasibility of the moved tree.
        """
        inst = self.instance
        if inst.has_degree_limits and u != self.parent[v] and self.degree[u] + 1 > inst.degree_caps()[u]:
            return False
        moved = self.hang(v, u)
        if moved is None:
            return False
        if inst.max_total_hops is not None:
            before = int(self.movement[self.z[v]].sum())
            if self.total_hops - before + moved > inst.max_total_hops:
                return False
        return True

    def move_feasible_mask(self, v: int) -> np.ndarray:
        """:meth:`feasible_after_move` for every ``u`` at once (False for ``u`` in ``v``'s subtree).

        Vectorised: once ``v`` moves, its whole subtree moves (the non-moving set
        is closed under parents) and hangs below the anchor ``A`` of ``u`` (``u``
        itself if it stays), ``l_u`` levels down (0 if ``u`` stays).  A node ``b`` of
        the subtree, ``r_b`` levels below ``v``, then moves ``d_Gi(b, A) + l_u + r_b -
        1`` hops (eq. 5), so the budgets hold iff ``l_u <= min_b (cap_b + 1 - r_b -
        d_Gi(b, A))``, one minimum per anchor; the team total is a sum per anchor
        too.  The one ``u`` below which ``v`` could stay (its ``Gi`` parent, if that
        stays) is asked of :meth:`feasible_after_move`.  ``O(|subtree| n)``.
        """
        inst = self.instance
        n = len(self.parent)
        inX = self.z[v]
        X = np.flatnonzero(inX)
        nodes = np.arange(n)
        anchor_u = np.where(self.nonmoving, nodes, self.anchor)
        lev_u = np.where(self.nonmoving, 0, self.depth - self.depth[anchor_u])
        rd = self.depth[X] - self.depth[v]
        dist = inst.gi_distances[X]  # [b, A]
        lim = (inst._budget_caps[X] + 1 - rd)[:, None] - dist  # unlimited budgets are 2n: never binding
        ok = lev_u <= lim.min(axis=0)[anchor_u]
        if inst.max_total_hops is not None:
            moved = dist.sum(axis=0)[anchor_u] + len(X) * (lev_u - 1) + int(rd.sum())
            ok &= self.total_hops - int(self.movement[X].sum()) + moved <= inst.max_total_hops
        if inst.has_degree_limits:
            room = self.degree + 1 <= inst.degree_caps()
            room[self.parent[v]] = True  # the current parent's degree does not change
            ok &= room
        q = int(self.initial_parent[v])
        if q >= 0 and self.nonmoving[q] and not inX[q]:
            ok[q] = self.feasible_after_move(v, q)
        ok[inX] = False
        return ok

    def move_delta_matrix(self, check=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`move_deltas` of every node at once, ``A[v, w] = S(X_v, X_w)`` and the common-ancestor depths.

        Summing :meth:`move_deltas`' terms, ``lose + gain = -2 S(X, X)`` on every
        edge, so with ``Q[v, u]`` the sum of ``A[v, w]`` over ``u``'s ancestors-or-self
        ``w``, ``tot = S(X_v, V)``, ``sxx = S(X_v, X_v)``, ``p`` the parent of ``v``
        and ``c(p, u)`` the depth of their nearest common ancestor:

        ``delta[v, u] = 2 (Q[v, p] - tot) - d(p) (tot + sxx) + d(u) (tot - sxx) - 2 (Q[v, u] - tot) + 2 sxx c(p, u)``.

        Three products ``Z S Z^T``, ``A Z`` and ``Z^T Z`` (the common-ancestor
        counts), ``O(n^3)`` on BLAS, in row blocks; ``check`` (if given) is called
        between blocks and may raise.  The root's row and the entries of
        :meth:`move_deltas` that are ``inf`` are ``inf``.  Returns ``(delta, A,
        c)``.  Memory: three ``n x n`` arrays besides ``S`` and :attr:`zf`.
        """
        zf = self.zf
        S = self.instance.sym_flows
        n = len(self.parent)
        block = max(1, min(n, (1 << 30) // max(n * n, 1)))  # about 1e9 multiply-adds between checks
        A = np.empty((n, n))
        common = np.empty((n, n))  # depth of the nearest common ancestor
        for a in range(0, n, block):
            if check is not None:
                check()
            A[a : a + block] = (zf[a : a + block] @ S) @ zf.T
            common[a : a + block] = zf.T[a : a + block] @ zf - 1.0
        depth = self.depth.astype(float)
        root = self.root
        p = np.where(self.parent >= 0, self.parent, root)
        delta = np.empty((n, n))
        for a in range(0, n, block):
            if check is not None:
                check()
            rows = np.arange(a, min(a + block, n))
            q = A[rows] @ zf
            tot = A[rows, root]
            sxx = A[rows, rows]
            pr = p[rows]
            lose_p = 2.0 * (q[np.arange(len(rows)), pr] - tot) - depth[pr] * (tot + sxx)
            d = lose_p[:, None] + depth[None, :] * (tot - sxx)[:, None] - 2.0 * (q - tot[:, None])
            d += 2.0 * sxx[:, None] * common[pr]
            delta[rows] = d
        delta[self.z] = np.inf  # z[v, u]: u in v's subtree
        delta[np.arange(n), p] = np.inf
        delta[root] = np.inf
        return delta, A, common

    def move_deltas(self, v: int) -> np.ndarray:
        """Change of the traffic if ``v``'s subtree ``X`` is hung below each node ``u``.

        With ``sX = S[X].sum(0)`` and ``A = sub(w)``: an edge above ``w`` whose
        subtree loses ``X`` changes by ``2 S(X, A) - S(X, V) - S(X, X)``; one whose
        subtree gains ``X`` by ``S(X, V) - S(X, X) - 2 S(X, A)``.  The ancestors
        common to the old parent ``p`` and ``u`` are unchanged.  Entries for ``u``
        in ``X`` (and the current parent) are ``inf``.
        """
        z = self.z
        zf = self.zf
        S = self.instance.sym_flows
        inX = z[v]
        sX = S[inX].sum(axis=0)
        tot = float(sX.sum())
        sxx = float(sX[inX].sum())
        a = zf @ sX  # S(X, sub(w)) for every w
        lose = 2.0 * a - tot - sxx
        gain = tot - sxx - 2.0 * a
        lose[self.root] = gain[self.root] = 0.0
        p = int(self.parent[v])
        on_p = zf[:, p]  # ancestors-or-self of p
        lose_p = float(lose @ on_p)
        # for each u: sum over w in anc(u) and anc(p) of lose / gain, and over anc(u) of gain
        common_lose = (lose * on_p) @ zf
        common_gain = (gain * on_p) @ zf
        all_gain = gain @ zf
        delta = (lose_p - common_lose) + (all_gain - common_gain)
        delta[inX] = np.inf
        delta[p] = np.inf
        return delta
