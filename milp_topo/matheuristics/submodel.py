"""The restricted sub-model of the large-neighbourhood search: its size depends on the neighbourhood, not on n.

Given the current feasible tree ``G`` and a set ``F`` of free nodes, every other
non-root node keeps its ``G`` parent.  Let ``A`` be ``F`` and all its ``G``
descendants (the *affected* nodes) and ``U = V \\ A``.  ``U`` is a subtree of
``G`` containing the root, each of its nodes keeps its parent and its whole
ancestry lies in ``U``: so its status (moving or not), anchor, level, movement
and the distances among ``U`` are constants of the current tree.  Only ``A``
gets variables:

- ``x[u, a]`` (binary) for free ``a`` and candidate parents ``u``: every other
  affected node that is not a fixed descendant of ``a``, and the ``U`` nodes
  below which ``a`` itself meets its budget (at most ``max_candidates`` of them,
  the cheapest for ``a``'s own flows to ``U``: a heuristic restriction that
  keeps the current parent, the ``Gi`` parent and the size bounded);
- ``nm[a]`` (binary, non-moving), the one-hot anchor ``y[a, w]`` and the level
  ``lev[a]`` of the anchor formulation (``models/milp_formulations.md``), with
  the ``U`` nodes as constants: a child of a moving ``U`` node ``t`` inherits
  its anchor and level + 1; a child of a staying one is anchored at it, or stays
  if it is its ``Gi`` child;
- ``att[a, t]``: ``a``'s nearest ``U`` ancestor is ``t``; ``z[w, a]``: the
  affected ``w`` is an ancestor of ``a``.  Then
  ``d(a, u) = 1 + sum_w z[w, a] + sum_t att[a, t] d_G(t, u)`` for ``u`` in ``U``,
  so the pairs ``(a, U)`` cost ``k |T|`` coefficients (numpy), not ``k n`` rows,
  and ``d(a, b) = sum_w |z_wa - z_wb| + d_G(t_a, t_b)`` inside ``A``, the second
  term through the few distinct ancestor signatures of the attachment points.

Fixed affected nodes get no variables of their own: their anchor, level,
ancestors and attachment are linear forms in their nearest free ancestor's.
Every variable but ``x`` and ``nm`` is continuous: given the arcs, the rows make
it exact.  The model is written out in ``models/lns.md``.

References
----------
.. [1] ``PROBLEM.md`` sections 3, 4 and 9.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from ..core.contract.result import NEVER, Deadline
from ..core.instance.instance import Instance
from ..core.tree.evaluate import Evaluation
from ..core.tree.parent_array import ancestor_matrix, bfs_order, children_lists, tree_distance_matrix
from ..exact.milp.highs import HighsResult, solve_standard_form
from ..exact.milp.rows import Lin, combine
from ..exact.milp.settings import MilpSettings
from ..exact.milp.standard_form import StandardForm

__all__ = ["SubModel", "SUB_SETTINGS", "affected", "build_submodel", "solve_submodel"]

#: HiGHS's settings for every sub-solve, one thread (a seeded search repeats) and no
#: presolve, which removes little from a restricted model and, measured on teams n = 40
#: with 20 free nodes, took 2.8 s of a 3.7 s solve (without it the solve takes 1.7 s).
SUB_SETTINGS = MilpSettings(threads=1, options=MappingProxyType({"presolve": "off"}))

_ZERO: Lin = (0.0, {})
_INF = float("inf")


def affected(parent: np.ndarray, free: list[int] | set[int]) -> list[int]:
    """The free nodes and all their descendants in the tree ``parent`` (sorted)."""
    children = children_lists(parent)
    seen = set(int(v) for v in free)
    stack = list(seen)
    while stack:
        for c in children[stack.pop()]:
            if c not in seen:
                seen.add(c)
                stack.append(c)
    return sorted(seen)


@dataclass
class SubModel:
    """A built restricted model, in HiGHS's terms (never solved here).

    ``arcs[j] = (u, a)`` for the binary column ``j`` of ``x[u, a]``; ``start`` the
    column values of the current tree's arcs and non-moving flags (a MIP start).
    """

    free: list[int]
    affected: list[int]
    parent: np.ndarray
    col_lower: list[float] = field(default_factory=list)
    col_upper: list[float] = field(default_factory=list)
    col_cost: list[float] = field(default_factory=list)
    integer: list[bool] = field(default_factory=list)
    row_lower: list[float] = field(default_factory=list)
    row_upper: list[float] = field(default_factory=list)
    row_start: list[int] = field(default_factory=lambda: [0])
    row_index: list[int] = field(default_factory=list)
    row_value: list[float] = field(default_factory=list)
    offset: float = 0.0
    arcs: dict[int, tuple[int, int]] = field(default_factory=dict)
    start: dict[int, float] = field(default_factory=dict)
    build_seconds: float = 0.0

    @property
    def num_cols(self) -> int:
        return len(self.col_cost)

    @property
    def num_rows(self) -> int:
        return len(self.row_lower)

    # ---- assembly helpers
    def col(self, lo: float, hi: float, *, integer: bool = False, cost: float = 0.0) -> int:
        self.col_lower.append(lo)
        self.col_upper.append(hi)
        self.col_cost.append(cost)
        self.integer.append(integer)
        return len(self.col_cost) - 1

    def row(self, lo: float, form: Lin, hi: float) -> None:
        """``lo <= form <= hi``; a row without variables is checked, not added (a violated one is kept)."""
        const, terms = form
        items = [(j, c) for j, c in terms.items() if c != 0.0]
        if not items:
            if lo - 1e-9 <= const <= hi + 1e-9:
                return
            items = [(0, 0.0)] if self.num_cols else []  # an infeasible constant row: keep it visible
        self.row_lower.append(lo - const)
        self.row_upper.append(hi - const)
        for j, c in items:
            self.row_index.append(j)
            self.row_value.append(c)
        self.row_start.append(len(self.row_index))

    def standard_form(self) -> StandardForm:
        """The model as the HiGHS bridge takes it (a minimisation, its matrix by rows)."""
        return StandardForm(
            np.asarray(self.integer, dtype=bool),
            np.asarray(self.col_cost, dtype=float),
            float(self.offset),
            True,
            np.asarray(self.col_lower, dtype=float),
            np.asarray(self.col_upper, dtype=float),
            np.asarray(self.row_lower, dtype=float),
            np.asarray(self.row_upper, dtype=float),
            np.asarray(self.row_start, dtype=np.int32),
            np.asarray(self.row_index, dtype=np.int32),
            np.asarray(self.row_value, dtype=float),
            rowwise=True,
        )

    def tree(self, values: np.ndarray) -> np.ndarray:
        """The tree of a solution vector: the current parents with the free nodes' chosen arcs."""
        out = self.parent.copy()
        for j, (u, a) in self.arcs.items():
            if values[j] > 0.5:
                out[a] = u
        return out


def _var(j: int) -> Lin:
    return 0.0, {j: 1.0}


def _const(c: float) -> Lin:
    return float(c), {}


def build_submodel(
    instance: Instance,
    current: Evaluation,
    free: list[int],
    *,
    distances: np.ndarray | None = None,
    max_candidates: int | None = None,
) -> SubModel:
    """Build the sub-model in which every non-root node outside ``free`` keeps its parent in ``current``.

    The parts, in the order their columns are made: candidate parents, the arcs
    ``x`` and non-moving flags ``nm``, anchors and levels, the paths to ``U``
    (ancestors and attachment), the rows linking them, the limits, the objective.

    Parameters
    ----------
    instance : Instance
        The (normalised) instance ``current`` was evaluated on.
    current : Evaluation
        The current tree (feasible: it is the model's start).
    free : list of int
        Free non-root nodes.
    distances : numpy.ndarray, optional
        ``current``'s all-pairs distances
        (:func:`~milp_topo.core.tree.parent_array.tree_distance_matrix`), to reuse.
    max_candidates : int, optional
        At most this many unaffected candidate parents per free node besides its
        current and ``Gi`` parents (``None``: every one its budget allows; the
        sub-model is then exact for the restriction).
    """
    t0 = time.perf_counter()
    b = _Builder(instance, current, free, distances)
    if b.A:
        b.candidates(max_candidates)
        b.arcs_and_stay()
        b.anchors_and_levels()
        b.paths()
        b.links()
        b.limits()
        b.objective()
    b.m.build_seconds = time.perf_counter() - t0
    return b.m


class _Builder:
    """The constants of the current tree and the affected forest, and the parts of the model built so far."""

    def __init__(self, instance: Instance, current: Evaluation, free: list[int], distances: np.ndarray | None):
        self.instance = instance
        self.current = current
        n = self.n = instance.n
        r = self.r = current.root_index
        p = self.p = current.parent
        self.free_set = {int(v) for v in free if v != r}
        A = self.A = affected(p, self.free_set)
        in_a = self.in_a = np.zeros(n, dtype=bool)
        in_a[A] = True
        self.U = np.flatnonzero(~in_a)
        self.m = SubModel(sorted(self.free_set), A, p.copy())
        if not A:
            return
        h = instance.budget_caps()
        self.team = instance.max_total_hops
        self.h = h if self.team is None else np.minimum(h, self.team)
        self.dgi = instance.gi_distances
        self.S = instance.sym_flows
        self.D = tree_distance_matrix(p) if distances is None else distances
        self.children = children_lists(p)

        # U constants: anchor alpha (itself when staying) and level below it
        nonmoving = current.nonmoving
        depth = self.D[r]
        self.alpha = np.where(nonmoving, np.arange(n), current.anchor)
        self.level = (depth - depth[np.maximum(self.alpha, 0)]).astype(np.int64)

        # the affected forest: current order, nearest free ancestor, fixed chains
        self.order = [v for v in bfs_order(p, self.children) if in_a[v]]
        self.head: dict[int, int] = {}
        self.chain: dict[int, list[int]] = {}
        for v in self.order:
            if v in self.free_set:
                self.head[v], self.chain[v] = v, []
            else:
                u = int(p[v])
                self.head[v], self.chain[v] = self.head[u], [u, *self.chain[u]]
        self.below: dict[int, set[int]] = {}  # fixed descendants (cannot be a's parent or ancestor)
        for v in reversed(self.order):
            self.below[v] = set()
            for c in self.children[v]:
                if in_a[c] and c not in self.free_set:
                    self.below[v] |= {c} | self.below[c]
        self.frees = [v for v in self.order if v in self.free_set]

    def candidates(self, max_candidates: int | None) -> None:
        """Candidate parents: ``cand_u`` in ``U`` (``max_candidates`` and the must-haves), ``cand_a`` in ``A``."""
        A, U, p, in_a, below = self.A, self.U, self.p, self.in_a, self.below
        nonmoving = self.current.nonmoving
        self.sU = sU = self.S[np.ix_(A, U)]  # flows from each affected node to U
        pos = {v: i for i, v in enumerate(A)}
        self.cand_u: dict[int, list[int]] = {}
        for a in A:
            if a not in self.free_set:
                continue
            mov = self.dgi[a, self.alpha[U]] + self.level[U] - 1  # a below a U node t that makes it move
            keep = {int(t) for t in U[mov <= self.h[a]]}
            must = {int(p[a])} if not in_a[p[a]] else set()  # the current tree stays feasible
            g = int(self.current.initial_parent[a])
            if not in_a[g] and nonmoving[g]:
                must.add(g)  # below its staying Gi parent a stays
            keep -= must
            if max_candidates is not None and len(keep) > max_candidates:
                # the cheapest places for a and the subtree it carries (its fixed descendants), by
                # their flows to U as if hung there
                ks = np.array(sorted(keep))
                group = [pos[v] for v in (a, *below[a])]
                score = sU[group].sum(axis=0) @ self.D[np.ix_(U, ks)]
                keep = {int(t) for t in ks[np.argsort(score, kind="stable")[:max_candidates]]}
            self.cand_u[a] = sorted(keep | must)
        self.T = sorted({t for ts in self.cand_u.values() for t in ts})
        self.cand_a = {a: [u for u in A if u != a and u not in below[a]] for a in self.frees}

    def arc(self, u: int, a: int) -> Lin:
        """``[u is a's parent]``: a column for a free ``a``, a constant for a fixed one."""
        if a in self.free_set:
            return _var(self.x[u, a]) if (u, a) in self.x else _ZERO
        return _const(1.0 if self.p[a] == u else 0.0)

    def arcs_and_stay(self) -> None:
        """The arcs ``x[u, a]`` (one parent per free node) and the non-moving flags ``nm[v]``."""
        m, p = self.m, self.p
        self.x: dict[tuple[int, int], int] = {}
        for a in self.frees:
            for u in self.cand_a[a] + self.cand_u[a]:
                j = m.col(0.0, 1.0, integer=True)
                self.x[u, a] = j
                m.arcs[j] = (u, a)
                m.start[j] = 1.0 if p[a] == u else 0.0
            m.row(1.0, (0.0, {self.x[u, a]: 1.0 for u in self.cand_a[a] + self.cand_u[a]}), 1.0)
        nonmoving, pi, in_a = self.current.nonmoving, self.current.initial_parent, self.in_a
        nm: dict[int, Lin] = {}
        for v in sorted(self.A, key=lambda v: self.dgi[self.r, v]):
            g = int(pi[v])
            if not in_a[g]:
                nm[v] = self.arc(g, v) if nonmoving[g] else _ZERO
                continue
            xg, ng = self.arc(g, v), nm[g]
            if not xg[1] and not ng[1]:
                nm[v] = _const(xg[0] * ng[0])
            elif not xg[1] and xg[0] == 1.0:
                nm[v] = ng
            elif (not xg[1] and xg[0] == 0.0) or (not ng[1] and ng[0] == 0.0):
                nm[v] = _ZERO
            elif not ng[1]:  # g certainly stays
                nm[v] = xg
            else:
                j = m.col(0.0, 1.0, integer=True)
                m.start[j] = 1.0 if nonmoving[v] else 0.0
                nm[v] = _var(j)
                m.row(-_INF, combine((1, nm[v]), (-1, xg)), 0.0)
                m.row(-_INF, combine((1, nm[v]), (-1, ng)), 0.0)
                m.row(-1.0, combine((1, nm[v]), (-1, xg), (-1, ng)), _INF)
        self.nm = nm

    def cap(self, a: int, c: int) -> float:
        """``a``'s level cap below an anchor of class ``c``."""
        return float(np.clip(self.h[a] + 2 - self.dgi[a, self.members[c][0]], 0, self.deepest))

    def anchors_and_levels(self) -> None:
        """The one-hot anchor classes ``y[a][c]``, the levels ``lev[a]`` and each node's budget row.

        Candidate anchors are grouped into classes that no affected node tells apart: the
        same level cap L(a, w) = h(a) + 2 - d_Gi(a, w) for every affected a, clipped to
        [0, deepest level a can have] (and, with a team budget, the same d_Gi(a, w)).
        y[a][c] says "a's anchor is in class c".
        """
        A, T, m, nm = self.A, self.T, self.m, self.nm
        may_stay = [v for v in A if nm[v] != _ZERO]
        self.deepest = float(len(A) + (int(self.level[T].max()) + 1 if T else 0))
        dga = self.dgi[A]  # rows: affected nodes
        classes: dict[tuple, list[int]] = {}
        for w in sorted(set(may_stay) | {int(self.alpha[t]) for t in T}):
            caps_w = np.clip(self.h[A] + 2 - dga[:, w], 0, self.deepest)
            key = tuple(caps_w.tolist()) + (tuple(dga[:, w].tolist()) if self.team is not None else ())
            classes.setdefault(key, []).append(w)
        self.cls = {w: c for c, ws in enumerate(classes.values()) for w in ws}
        self.members = members = list(classes.values())
        y: dict[int, dict[int, Lin]] = {}
        lev: dict[int, Lin] = {}
        lev_ub: dict[int, float] = {}
        for a in self.order:
            if a in self.free_set:
                own = [c for c in range(len(members)) if members[c] != [a]]
                lmax = max([0.0] + [self.cap(a, c) for c in own])
                y[a] = {c: _var(m.col(0.0, 1.0)) for c in own}
                lev[a], lev_ub[a] = _var(m.col(0.0, lmax)), lmax
            else:
                u = int(self.p[a])
                y[a] = dict(y[u])
                if u in self.cls:
                    y[a][self.cls[u]] = combine((1, y[u].get(self.cls[u], _ZERO)), (1, nm[u]), (-1, nm[a]))
                lev[a], lev_ub[a] = combine((1, lev[u]), (1, _const(1.0)), (-1, nm[a])), lev_ub[u] + 1
        for a in A:  # per-node budget (eq. 5 with fact 4): lev(a) <= L(a, alpha(a))
            m.row(-_INF, combine((1, lev[a]), *[(-self.cap(a, c), f) for c, f in y[a].items()]), 0.0)
        self.y, self.lev, self.lev_ub = y, lev, lev_ub

    def paths(self) -> None:
        """Paths to ``U``: one unit of flow per free node gives its ancestors ``z`` and attachment ``att``.

        Commodity f leaves f, follows parent arcs (capacity x) and sinks in U: z(w, f), "w is
        an ancestor of f", is its flow out of w, att(f, t) its flow into t.  A cycle of arcs
        cannot carry it to U, so the arcs form a tree.
        """
        A, m, in_a, x = self.A, self.m, self.in_a, self.x
        arcs_of: dict[int, list[tuple[int, Lin]]] = {}
        for v in A:
            if v in self.free_set:
                arcs_of[v] = [(u, _var(x[u, v])) for u in self.cand_a[v] + self.cand_u[v]]
            else:
                arcs_of[v] = [(int(self.p[v]), _const(1.0))]
        att: dict[int, dict[int, Lin]] = {}
        z: dict[int, dict[int, Lin]] = {}
        for f in self.frees:
            nodes = [v for v in A if v not in self.below[f]]
            inside = set(nodes)
            out: dict[int, list[int]] = {v: [] for v in nodes}
            into: dict[int, list[int]] = {v: [] for v in nodes}
            into_u: dict[int, list[int]] = {t: [] for t in self.T}
            for v in nodes:
                for u, capacity in arcs_of[v]:
                    if in_a[u] and u not in inside:
                        continue
                    j = m.col(0.0, 1.0)
                    out[v].append(j)
                    (into[u] if in_a[u] else into_u[u]).append(j)
                    if capacity[1]:
                        m.row(-_INF, combine((1, _var(j)), (-1, capacity)), 0.0)
            for v in nodes:
                rhs = 1.0 if v == f else 0.0
                m.row(rhs, (0.0, {**{j: 1.0 for j in out[v]}, **{j: -1.0 for j in into[v]}}), rhs)
            z[f] = {w: (0.0, {j: 1.0 for j in out[w]}) for w in nodes if w != f}
            att[f] = {t: (0.0, {j: 1.0 for j in js}) for t, js in into_u.items()}
        for a in self.order:
            if a not in self.free_set:
                f = self.head[a]
                att[a] = att[f]
                on = set(self.chain[a])
                z[a] = {w: (_const(1.0) if w in on else z[f].get(w, _ZERO)) for w in A if w != a}
        self.z, self.att = z, att

    def links(self) -> None:
        """Each free node's anchor and level from its parent: below ``U``, or below another affected node."""
        m, y, nm, lev, x = self.m, self.y, self.nm, self.lev, self.x
        for a in self.frees:
            m.row(1.0, combine(*[(1, f) for f in y[a].values()], (1, nm[a])), 1.0)
            for t in self.cand_u[a]:
                xt = _var(x[t, a])
                m.row(0.0, combine((1, y[a][self.cls[int(self.alpha[t])]]), (-1, xt), (1, nm[a])), _INF)
                lt = float(self.level[t] + 1)
                m.row(0.0, combine((1, lev[a]), (-lt, xt), (lt, nm[a])), _INF)
            for u in self.cand_a[a]:
                xu = _var(x[u, a])
                big_l = self.lev_ub[u] + 1.0
                # lev(a) >= lev(u) + 1 when u is its parent and a moves
                m.row(1.0 - big_l, combine((1, lev[a]), (-1, lev[u]), (-big_l, xu), (big_l, nm[a])), _INF)
                if u in self.cls:  # a moving child of a staying u is anchored at u
                    m.row(-1.0, combine((1, y[a][self.cls[u]]), (-1, xu), (-1, nm[u]), (1, nm[a])), _INF)
                for c, yc in y[a].items():  # ... of a moving u inherits u's anchor
                    yu = y[u].get(c, _ZERO)
                    if yu[1] or yu[0]:
                        m.row(-1.0, combine((1, yc), (-1, yu), (-1, xu)), _INF)

    def limits(self) -> None:
        """The team budget and the degree limits (``PROBLEM.md`` section 9)."""
        instance, m = self.instance, self.m
        if self.team is not None:
            parts: list[tuple[float, Lin]] = [(1, _const(float(self.current.movement[self.U].sum())))]
            for a in self.A:
                parts += [(float(self.dgi[a, self.members[c][0]]), f) for c, f in self.y[a].items()]
                parts += [(1, self.lev[a]), (1, _const(-2.0)), (2, self.nm[a])]
            m.row(-_INF, combine(*parts), float(self.team))
        if instance.has_degree_limits:
            caps = instance.degree_caps()
            kids: dict[int, list[int]] = {}
            for (u, _a), j in self.x.items():
                kids.setdefault(u, []).append(j)
            for v, limit in enumerate(instance.max_degree):
                if limit is None or v not in kids:
                    continue
                fixed = int(v != self.r) + sum(1 for c in self.children[v] if c not in self.free_set)
                room = float(caps[v] - fixed)
                if len(kids[v]) > room:
                    m.row(-_INF, (0.0, {j: 1.0 for j in kids[v]}), room)

    def objective(self) -> None:
        """The traffic: ``U``'s own as a constant, the pairs ``(a, U)`` by attachment, the pairs in ``A``."""
        A, U, T, S, D, m, z, att = self.A, self.U, self.T, self.S, self.D, self.m, self.z, self.att
        cost: dict[int, float] = {}
        const = 0.0

        def add(scale: float, form: Lin) -> None:
            nonlocal const
            const += scale * form[0]
            for j, c in form[1].items():
                cost[j] = cost.get(j, 0.0) + scale * c

        if len(U) > 1:
            const += 0.5 * float((S[np.ix_(U, U)] * D[np.ix_(U, U)]).sum())
        s_au = self.sU.sum(axis=1)
        C = self.sU @ D[np.ix_(U, T)] if T else np.zeros((len(A), 0))
        for i, a in enumerate(A):  # pairs (a, U): the depth below the attachment, then U's distances
            add(float(s_au[i]), _const(1.0))
            for zw in z[a].values():
                add(float(s_au[i]), zw)
            for k2, t in enumerate(T):
                add(float(C[i, k2]), att[a][t])

        def sep(form: Lin, weight: float) -> None:
            """``weight * |form|``: a constant, or a variable above both signs."""
            if not form[1]:
                add(weight, _const(abs(form[0])))
                return
            j = m.col(0.0, _INF)
            add(weight, _var(j))
            m.row(0.0, combine((1, _var(j)), (-1, form)), _INF)
            m.row(0.0, combine((1, _var(j)), (1, form)), _INF)

        heads: dict[tuple[int, int], float] = {}
        for i, a in enumerate(A):
            for b in A[i + 1 :]:
                s = float(S[a, b])
                if s <= 0:
                    continue
                add(s, combine((1, _const(1.0)), (-1, z[b].get(a, _ZERO))))
                add(s, combine((1, _const(1.0)), (-1, z[a].get(b, _ZERO))))
                for w in A:
                    if w in (a, b):
                        continue
                    diff = combine((1, z[a].get(w, _ZERO)), (-1, z[b].get(w, _ZERO)))
                    diff = (diff[0], {j: c for j, c in diff[1].items() if c != 0.0})
                    sep(diff, s)
                fa, fb = self.head[a], self.head[b]
                if fa != fb:
                    key = (min(fa, fb), max(fa, fb))
                    heads[key] = heads.get(key, 0.0) + s
        if heads and len(T) > 1:
            # d_G(t_a, t_b) = sum over non-root U nodes w of |[w above t_a] - [w above t_b]|:
            # the distinct signatures of those indicators, each with its multiplicity
            n, r = self.n, self.r
            zcur = ancestor_matrix(self.p)
            sig = zcur[np.ix_(np.arange(n), T)]
            sig = sig[(np.arange(n) != r) & sig.any(axis=1)]
            groups, counts = np.unique(sig, axis=0, return_counts=True)
            varying = ~groups.all(axis=1)
            groups, counts = groups[varying], counts[varying]
            for (fa, fb), s in heads.items():
                for g, cnt in zip(groups, counts, strict=True):
                    on = [T[q] for q in np.flatnonzero(g)]
                    form = combine(*[(1, att[fa][t]) for t in on], *[(-1, att[fb][t]) for t in on])
                    sep(form, s * float(cnt))
        m.offset = const
        for j, c in cost.items():
            m.col_cost[j] = c


def solve_submodel(
    model: SubModel,
    *,
    deadline: Deadline = NEVER,
    settings: MilpSettings = SUB_SETTINGS,
    warm_start: bool = True,
    cutoff: float | None = None,
) -> HighsResult:
    """Solve a sub-model with HiGHS (relative and absolute gap 0), from the current tree by default.

    ``settings``: HiGHS's threads and options (default :data:`SUB_SETTINGS`: one
    thread, for repeatable searches, and HiGHS's presolve off).  ``cutoff``: look
    only for trees cheaper than this (HiGHS's ``objective_bound``), with no MIP
    start.  The search needs nothing else: the current tree is kept unless a
    cheaper one is found.  It spares HiGHS the LP that completes a start given by
    its arcs alone, which on sub-models of 30 and more affected nodes took a
    round's whole time (and then HiGHS still ran its own root: teams n = 40, a 1.5 s
    limit, 7.8 s in ``run``).  When HiGHS proves that no tree beats the cutoff the
    result is ``proven`` with the current tree and status "no better tree".  A
    vector that disagrees with HiGHS's objective is handled by the bridge
    (:func:`~milp_topo.exact.milp.highs.solve_standard_form`).
    """
    t0 = time.perf_counter()
    if not model.arcs:
        return HighsResult.without_solve("no free arc", tree=model.parent.copy(), proven=True)
    start = model.start if warm_start and cutoff is None else None
    out = solve_standard_form(model.standard_form(), deadline=deadline, settings=settings, start=start, cutoff=cutoff)
    if out.cut_off:
        # The current tree is feasible, so "infeasible" means: nothing is cheaper than the cutoff.
        return HighsResult.without_solve(
            "no better tree",
            tree=model.parent.copy(),
            proven=True,
            bound=float(cutoff),
            cut_off=True,
            seconds=time.perf_counter() - t0,
        )
    tree = None if out.values is None else model.tree(out.values)
    bound = out.bound if out.proven or out.time_limited else None
    return replace(out, tree=tree, bound=bound, seconds=time.perf_counter() - t0)
