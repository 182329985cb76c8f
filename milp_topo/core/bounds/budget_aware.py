"""The budget-aware lower bound: fixed edges cut one by one, the rest by Gomory-Hu; anytime.

References
----------
.. [1] T. C. Hu, "Optimum communication spanning trees", SIAM J. Comput. 3 (1974).
.. [2] ``PROBLEM.md`` section 3 (non-moving set, anchors), section 4 facts 2, 5.
"""

from __future__ import annotations

import numpy as np

from ..contract.result import NEVER, Deadline, TimeUp
from ..instance.instance import Instance
from ..tolerances import MAX_FLOW_RTOL
from ..tree.parent_array import ancestor_matrix, bfs_order
from .gomory_hu import DEFAULT_BACKEND, CutTreeBound
from .min_cut import FlowNetwork
from .nonmoving import forced_nonmoving

__all__ = ["budget_aware_bound", "partial_budget_aware_bound", "BudgetAwareBound", "SATURATED_RTOL"]


#: From this many nodes :meth:`BudgetAwareBound.terms` sums by sparse products (below, the dense
#: ones are fast and a small solve does not import scipy).
SPARSE_FROM_N = 300
_BLOCK_ENTRIES = 1 << 31  # budget_aware_bound: about this many multiply-adds between deadline checks
#: A flow this close to an upper bound on its cut leaves nothing to refine.
SATURATED_RTOL = MAX_FLOW_RTOL  # a module name, so a benchmark can set -1 (every cut by a max-flow)


def budget_aware_bound(
    instance: Instance, root: int, *, deadline: Deadline = NEVER, backend: str = DEFAULT_BACKEND
) -> float:
    """A lower bound that knows the budgets: fixed edges cut one by one, the rest by Gomory-Hu.

    Let ``F`` be :func:`forced_nonmoving` and ``M`` the other nodes.  In every
    feasible ``Gf`` each ``v in F - {r}`` keeps its ``Gi`` parent, so the edge
    ``e_v = (v, pi(v))`` is in ``Gf``; call these the fixed edges.  Then

    ``T(Gf) = sum_{v in F-r} S(X_v, V - X_v) + sum_{e not fixed} S(cut_e)``

    (edge form), where ``X_v`` is ``v``'s subtree in ``Gf``.

    *Fixed edges.*  Which nodes can ``X_v`` hold?  A node ``u`` that stays (in
    the non-moving set ``N``) lies in ``X_v`` iff it lies below ``v`` in ``Gi``
    (``N`` with its ``Gi`` parents is a subtree of ``Gf``).  A moving ``u`` hangs
    below its anchor ``a(u) in N`` through moving nodes only, so ``u in X_v`` iff
    ``a(u) in X_v`` iff ``a(u)`` is below ``v`` in ``Gi``.  The anchor is outside
    ``u``'s ``Gi`` subtree (all of it moves) and within ``h(u) + 1`` hops of ``u``
    in ``Gi`` (eq. 5 with ``d_Gf >= 1``); call that set ``C(u)``.  It holds
    ``pi(u)``, which is on ``u``'s ``Gi`` side, so staying is covered too.  Hence
    ``X_v`` contains ``A_v`` = (``F`` below ``v``) + (``u in M`` with ``C(u)``
    wholly below ``v``) and avoids ``B_v`` = (``F`` not below ``v``) + (``u in
    M`` with ``C(u)`` nowhere below ``v``), so ``S(X_v, V - X_v) >=
    lambda(A_v, B_v)``, the minimum cut between the two sets (a max-flow on the
    free nodes with ``A_v`` and ``B_v`` contracted).

    *Other edges.*  Contract ``F`` (connected, by the fixed edges) to one node.
    ``Gf`` becomes a spanning tree of ``M + {F}``; a non-fixed edge has all of
    ``F`` on one side, so its traffic is the same under the contracted
    requirement ``S'`` (``S'[F, u] = sum_{f in F} S[f, u]``).  By Hu's theorem
    their sum is at least the optimum of eq. 3 for ``S'``: its Gomory-Hu value.

    The two parts are bounds on disjoint sets of edges of the same tree, so their
    sum bounds ``T(Gf)`` for every feasible ``Gf``.  Every term is a sum of
    certified flows (feasible for the true capacities), so only float summation
    (relative ``~1e-15``) stands between it and the exact bound.  With all
    budgets 0 it is ``T(Gi)``; with all unlimited (``F = {r}``) the Gomory-Hu
    value.  Degree limits are ignored (the bound stays valid).

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    deadline : Deadline, optional
        Checked before each max-flow.

    Raises
    ------
    TimeUp
        When ``deadline`` passes.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0},
    ...                        budgets={2: 1}, root=0)
    >>> budget_aware_bound(inst, 0)  # node 2 may move next to 0, node 1 may not
    1.0
    """
    value, exact = partial_budget_aware_bound(instance, root, deadline=deadline, backend=backend)
    if not exact:
        raise TimeUp
    return value


def _sparse_rows(mask: np.ndarray):
    """A boolean ``k x n`` mask as a sparse float matrix (``scipy.sparse``, loaded only here)."""
    import scipy.sparse as sp

    return sp.csr_matrix(mask, dtype=np.float64)


def partial_budget_aware_bound(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline = NEVER,
    backend: str = DEFAULT_BACKEND,
    sym_flows: np.ndarray | None = None,
) -> tuple[float, bool]:
    """:func:`budget_aware_bound`, anytime: ``(value, exact)``, valid whenever the deadline stops it.

    Every cut first gets a cheap flow, then a certified maximum flow while time is
    left; ``exact`` is true when every cut got its maximum flow (then ``value`` is
    :func:`budget_aware_bound`'s).

    - *Fixed edge* ``e_v``: first the flow ``S(A_v, B_v) + sum_u min(S(A_v, u), S(u,
      B_v))`` over the free nodes ``u`` (one path through each; the paths share no
      pair), then the minimum cut.  An edge the deadline keeps from even that counts 0.
    - *The contracted problem* (``M + {F}``): any spanning tree ``H`` of its nodes gives
      ``GH(S') >= sum_{st in H} lambda(s, t)`` (the matching argument of
      :func:`~milp_topo.core.bounds.gomory_hu.gusfield_cut_tree`; the Gomory-Hu tree is a maximum
      spanning tree of ``lambda``), and every ``lambda(s, t)`` may be replaced by a flow
      between ``s`` and ``t``.  Numbering ``F`` 0, a tree is any choice of one smaller
      partner per node: node ``s`` takes the best of the two-hop flow to ``F`` (all of
      its traffic but what its partners' own links to ``F`` cannot carry; ``F`` holds
      the forced nodes, so its links are heavy: at n = 1000, h_max = 10 it leaves one
      max-flow to run on uniform, teams and gravity traffic, 17 on mixed and 112 on
      hotspot, of the 999 that every cut by max-flow takes) and, once Gusfield's
      program has cut it, its certified flow to its partner there.
      Gusfield's partners are always smaller (a node's partner is 0 or an earlier one),
      so a program the deadline stops still gives a tree: the nodes it did not reach take
      the two-hop flow to their partner at that moment or to ``F``.

    ``sym_flows`` (default: the instance's normalised ``S``) bounds the traffic of
    another requirement matrix on the same trees (:func:`split_bound` uses a part of
    ``S``): nothing in the proof depends on ``S`` but its symmetry and signs.

    Raises
    ------
    TimeUp
        Only when ``deadline`` has passed before it starts.
    """
    if instance.n == 1:
        return 0.0, True
    deadline.check()
    S = instance.normalized.sym_flows if sym_flows is None else sym_flows
    aware = BudgetAwareBound(instance, root, backend=backend, deadline=deadline)
    return aware._finish(*aware.terms(S), deadline)


class BudgetAwareBound:
    """:func:`partial_budget_aware_bound`'s set-up for one instance and root, shared by many requirements.

    Everything the bound needs that does not depend on the requirement ``S`` is built
    once: the forced set ``F``, the fixed edges and, for each, the sets ``A_v``, ``B_v``
    and the free nodes (the proof in :func:`budget_aware_bound` uses only ``Gi``, the
    budgets and the forced set; ``S`` enters through the cut capacities alone).  Then

    - :meth:`value` is :func:`partial_budget_aware_bound` on one requirement matrix
      (the same arithmetic, bit for bit);
    - :meth:`terms` and :meth:`without` give the bound of ``R`` with one node's row and
      column zeroed (the pruning's node rows ask for one per movable node): the sums
      ``S(A_v, x)``, ``S(B_v, x)`` and the contracted network are ``R``'s less that
      node's terms, an ``O(n |fixed|)`` update instead of the products.  Same bound,
      same proof: only the float rounding of those sums differs (relative ``~1e-16``;
      every flow is still certified for the capacities it is given).

    ``deadline`` is checked between blocks of the set-up; if it passes there, the fixed
    edges not reached count 0 in every value (and ``exact`` is false).

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0},
    ...                        budgets={2: 1}, root=0)
    >>> aware = BudgetAwareBound(inst, 0)
    >>> aware.value(inst.normalized.sym_flows)
    (1.0, True)
    >>> aware.without(aware.terms(inst.normalized.sym_flows), 2)  # no traffic left
    (0.0, True)
    """

    def __init__(
        self, instance: Instance, root: int, *, backend: str = DEFAULT_BACKEND, deadline: Deadline = NEVER
    ) -> None:
        n = instance.n
        self.instance = instance
        self.n = n
        self.backend = backend
        forced = forced_nonmoving(instance, root)
        pi = instance.initial_parent(root)
        zi = ancestor_matrix(pi)
        h = instance.budget_caps()
        dist = instance.gi_distances
        self.forced = forced
        self.movable = movable = np.flatnonzero(~forced)
        self.fixed = fixed = np.flatnonzero(forced & (pi >= 0))
        self.where = np.full(n, -1, dtype=np.int64)  # where[x]: x's index in movable (-1: forced)
        self.where[movable] = np.arange(len(movable))
        self.complete = True
        # Per block of fixed edges: (start, inside as float, B_v as float, free nodes per edge)
        self.blocks: list[tuple[int, np.ndarray, np.ndarray, list[np.ndarray]]] = []
        self._sparse: list[tuple] = []  # per block: A_v and the free nodes as sparse rows, for terms()
        try:
            # cand[j, a]: a is a possible anchor of movable[j] (C(u) above)
            cand_t = (~zi[movable] & (dist[movable] <= (h[movable] + 1)[:, None])).T.astype(np.float32, order="C")
            size = cand_t.sum(axis=0)
            # hits[v, j] = |C(movable[j]) below v| for every v: the rows of cand_t summed over
            # each Gi subtree, n row additions in reverse breadth-first order (exact: integers
            # < 2^24).  It was the product zi[fixed] @ cand_t, O(n^3): 1.4 s at n = 2000.
            hits_all = cand_t
            for x in reversed(bfs_order(pi)):
                if pi[x] >= 0:
                    hits_all[pi[x]] += hits_all[x]
            # In blocks, the deadline checked between them (at n = 5000 all at once took 7 s
            # unchecked when each block was a product).
            block = max(1, _BLOCK_ENTRIES // (n * n)) if n else 1
            for start in range(0, len(fixed), block):
                deadline.check()
                rows = fixed[start : start + block]
                below = zi[rows]  # below[i, x]: x is in v = rows[i]'s Gi subtree
                hits = hits_all[rows]  # |C(u) below v|
                inside = below.copy()
                outside = ~below
                inside[:, movable] = hits == size[None, :]
                outside[:, movable] = hits == 0
                free = ~(inside | outside)
                self.blocks.append(
                    (start, inside.astype(float), outside.astype(float), [np.flatnonzero(f) for f in free])
                )
                if n >= SPARSE_FROM_N:
                    self._sparse.append((_sparse_rows(inside), _sparse_rows(free)))
        except TimeUp:
            self.complete = False  # the fixed edges not reached count 0

    def terms(self, S: np.ndarray) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
        """``(S, [(S(A_v, x), S(B_v, x)) per block], contracted capacities)``: what :meth:`without` updates.

        From :data:`SPARSE_FROM_N` nodes: ``A_v`` is small (4% of the entries at uniform
        n = 2000, h_max 10) and so are the free nodes (0.8%), so ``S(A_v, x)`` is a sparse
        product and ``S(B_v, x) = S(V, x) - S(A_v, x) - S(free_v, x)`` (the three sets
        partition ``V``), clipped at 0: two dense ``|fixed| x n x n`` products before, 1.7 s
        of every bound at n = 2000 (``O(n^3)``).  The subtraction rounds relative to
        ``S(V, x)`` (``~1e-16``), as :meth:`without`'s updates do; a sum that rounds below
        its true value only lowers the bound.
        """
        if not self._sparse:  # small n: the dense products, and no scipy import
            return S, [(inside @ S, b @ S) for _, inside, b, _ in self.blocks], self._contracted(S)
        col = S.sum(axis=0)
        sums = []
        for inside, free in self._sparse:
            a_s = np.asarray(inside @ S)
            b_s = col[None, :] - a_s
            b_s -= np.asarray(free @ S)
            np.maximum(b_s, 0.0, out=b_s)
            sums.append((a_s, b_s))
        return S, sums, self._contracted(S)

    def value(self, S: np.ndarray, *, deadline: Deadline = NEVER) -> tuple[float, bool]:
        """:func:`partial_budget_aware_bound` with ``sym_flows=S``: ``(value, exact)``."""
        if self.n == 1:
            return 0.0, True
        deadline.check()
        S, sums, cap = self.terms(S)
        return self._finish(S, sums, cap, deadline)

    def without(self, terms, v: int, *, deadline: Deadline = NEVER) -> tuple[float, bool]:
        """:meth:`value` of ``R`` with ``v``'s row and column zeroed, ``terms`` = :meth:`terms` ``(R)``."""
        if self.n == 1:
            return 0.0, True
        deadline.check()
        R, sums, cap = terms
        S = R.copy()
        S[v, :] = 0.0
        S[:, v] = 0.0
        row = R[v]
        new_sums = []
        for (_, inside, b, _), (a_s, b_s) in zip(self.blocks, sums, strict=True):
            # S'(A, x) = R(A, x) - [v in A] R(v, x) for x != v, and 0 for x = v
            a2 = a_s - np.outer(inside[:, v], row)
            b2 = b_s - np.outer(b[:, v], row)
            a2[:, v] = 0.0
            b2[:, v] = 0.0
            new_sums.append((a2, b2))
        j = int(self.where[v])
        if j < 0:  # v is forced: F's traffic changes
            cap = self._contracted(S)
        else:  # v's row and column of the contracted network are zeroed, the rest is R's
            cap = cap.copy()
            cap[j + 1, :] = 0.0
            cap[:, j + 1] = 0.0
        return self._finish(S, new_sums, cap, deadline)

    def _contracted(self, S: np.ndarray) -> np.ndarray:
        """The capacities of the contracted problem ``M + {F}`` (``F`` numbered 0)."""
        movable, forced = self.movable, self.forced
        k = len(movable)
        cap = np.zeros((k + 1, k + 1))
        if k:
            cap[0, 1:] = cap[1:, 0] = S[forced][:, movable].sum(axis=0)
            cap[1:, 1:] = S[np.ix_(movable, movable)]
            np.fill_diagonal(cap, 0.0)
        return cap

    def _finish(self, S, sums, cap, deadline: Deadline) -> tuple[float, bool]:
        """The cheap flows of every cut, then certified max-flows while time is left."""
        backend = self.backend
        exact = self.complete
        # Fixed edges: a two-hop flow, exact when no node is free.
        low_fixed = np.zeros(len(self.fixed))
        # (what a cut can add, j, free nodes, S(A, free), S(B, free), S(A, B))
        pending: list[tuple[float, int, np.ndarray, np.ndarray, np.ndarray, float]] = []
        for (start, _, b, free), (a_s, b_s) in zip(self.blocks, sums, strict=True):
            for i, u in enumerate(free):
                across = float(a_s[i] @ b[i])  # S(A_v, B_v)
                au, bu = a_s[i, u], b_s[i, u]
                low_fixed[start + i] = across + float(np.minimum(au, bu).sum())
                # every cut is at most the traffic around A_v or around B_v
                gap = across + min(float(au.sum()), float(bu.sum())) - low_fixed[start + i]
                if len(u) and gap > SATURATED_RTOL * low_fixed[start + i]:
                    pending.append((gap, start + i, u, au, bu, across))

        # The other edges: the contracted problem, every movable node paired with F first.
        tree = CutTreeBound(cap, backend, saturated_rtol=SATURATED_RTOL)
        fixed_jobs = sorted(pending, key=lambda job: job[0])  # the largest gain last: popped first
        if not exact:
            return (float(low_fixed.sum()) + tree.value()) * self.instance.flow_scale, False
        # Refine by certified max-flows, the largest possible gain first, until the deadline.
        try:
            while True:
                gap_tree = tree.next_gap()
                if not fixed_jobs and gap_tree is None:
                    break
                deadline.check()
                if fixed_jobs and (gap_tree is None or fixed_jobs[-1][0] >= gap_tree):
                    _, j, u, au, bu, across = fixed_jobs.pop()
                    m = len(u)
                    small = np.zeros((m + 2, m + 2))
                    small[0, 1] = small[1, 0] = across
                    small[0, 2:] = small[2:, 0] = au
                    small[1, 2:] = small[2:, 1] = bu
                    small[2:, 2:] = S[np.ix_(u, u)]
                    low_fixed[j] = max(low_fixed[j], FlowNetwork(small, backend=backend).min_cut(0, 1)[1])
                elif not tree.step(deadline):
                    break
        except TimeUp:
            pass
        exact = not fixed_jobs and tree.finished
        return (float(low_fixed.sum()) + tree.value()) * self.instance.flow_scale, exact
