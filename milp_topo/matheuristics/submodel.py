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
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.evaluate import Evaluation
from ..core.instance import Instance
from ..core.trees import ancestor_matrix, bfs_order, children_lists
from ..exact.milp.highs import exact_highs

__all__ = ["SubModel", "SubResult", "affected", "build_submodel", "solve_submodel", "tree_distance_matrix"]

Lin = tuple[float, dict[int, float]]
_ZERO: Lin = (0.0, {})
_INF = float("inf")


def tree_distance_matrix(parent: np.ndarray) -> np.ndarray:
    """All-pairs hop distances of a rooted tree via its ancestor matrix (one BLAS product)."""
    z = ancestor_matrix(parent).astype(np.float64)
    count = z.sum(axis=0)  # ancestors-or-self, root included: depth + 1
    common = z.T @ z
    return count[:, None] + count[None, :] - 2.0 * common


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

    def tree(self, values: np.ndarray) -> np.ndarray:
        """The tree of a solution vector: the current parents with the free nodes' chosen arcs."""
        out = self.parent.copy()
        for j, (u, a) in self.arcs.items():
            if values[j] > 0.5:
                out[a] = u
        return out


def _lin(*parts: tuple[float, Lin]) -> Lin:
    const = 0.0
    terms: dict[int, float] = {}
    for scale, (c, t) in parts:
        const += scale * c
        for j, v in t.items():
            terms[j] = terms.get(j, 0.0) + scale * v
    return const, terms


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

    Parameters
    ----------
    instance : Instance
        The (normalised) instance ``current`` was evaluated on.
    current : Evaluation
        The current tree (feasible: it is the model's start).
    free : list of int
        Free non-root nodes.
    distances : numpy.ndarray, optional
        ``current``'s all-pairs distances (:func:`tree_distance_matrix`), to reuse.
    max_candidates : int, optional
        At most this many unaffected candidate parents per free node besides its
        current and ``Gi`` parents (``None``: every one its budget allows; the
        sub-model is then exact for the restriction).
    """
    t0 = time.perf_counter()
    n = instance.n
    r = current.root_index
    p = current.parent
    pi = current.initial_parent
    free_set = {int(v) for v in free if v != r}
    A = affected(p, free_set)
    in_a = np.zeros(n, dtype=bool)
    in_a[A] = True
    U = np.flatnonzero(~in_a)
    m = SubModel(sorted(free_set), A, p.copy())
    if not A:
        return m
    h = instance.budget_caps()
    team = instance.max_total_hops
    if team is not None:
        h = np.minimum(h, team)
    dgi = instance.gi_distances
    S = instance.sym_flows
    D = tree_distance_matrix(p) if distances is None else distances
    children = children_lists(p)

    # --- U constants: anchor alpha (itself when staying) and level below it ---------
    nonmoving = current.nonmoving
    depth = D[r]
    alpha = np.where(nonmoving, np.arange(n), current.anchor)
    level = (depth - depth[np.maximum(alpha, 0)]).astype(np.int64)

    # --- the affected forest: current order, nearest free ancestor, fixed chains -------
    order = [v for v in bfs_order(p, children) if in_a[v]]
    head: dict[int, int] = {}
    chain: dict[int, list[int]] = {}
    for v in order:
        if v in free_set:
            head[v], chain[v] = v, []
        else:
            u = int(p[v])
            head[v], chain[v] = head[u], [u, *chain[u]]
    below: dict[int, set[int]] = {}  # fixed descendants (cannot be a's parent or ancestor)
    for v in reversed(order):
        below[v] = set()
        for c in children[v]:
            if in_a[c] and c not in free_set:
                below[v] |= {c} | below[c]
    frees = [v for v in order if v in free_set]

    # --- candidate parents ----------------------------------------------------------
    sU = S[np.ix_(A, U)]  # flows from each affected node to U
    pos = {v: i for i, v in enumerate(A)}
    cand_u: dict[int, list[int]] = {}
    for a in A:
        if a not in free_set:
            continue
        mov = dgi[a, alpha[U]] + level[U] - 1  # a below a U node t that makes it move
        ok = mov <= h[a]
        keep = {int(t) for t in U[ok]}
        must = {int(p[a])} if not in_a[p[a]] else set()  # the current tree stays feasible
        g = int(pi[a])
        if not in_a[g] and nonmoving[g]:
            must.add(g)  # below its staying Gi parent a stays
        keep -= must
        if max_candidates is not None and len(keep) > max_candidates:
            # the cheapest places for a and the subtree it carries (its fixed descendants), by
            # their flows to U as if hung there
            ks = np.array(sorted(keep))
            group = [pos[v] for v in (a, *below[a])]
            score = sU[group].sum(axis=0) @ D[np.ix_(U, ks)]
            keep = {int(t) for t in ks[np.argsort(score, kind="stable")[:max_candidates]]}
        cand_u[a] = sorted(keep | must)
    T = sorted({t for ts in cand_u.values() for t in ts})
    cand_a = {a: [u for u in A if u != a and u not in below[a]] for a in frees}

    # --- x and nm -----------------------------------------------------------------
    x: dict[tuple[int, int], int] = {}
    for a in frees:
        for u in cand_a[a] + cand_u[a]:
            j = m.col(0.0, 1.0, integer=True)
            x[u, a] = j
            m.arcs[j] = (u, a)
            m.start[j] = 1.0 if p[a] == u else 0.0
        m.row(1.0, (0.0, {x[u, a]: 1.0 for u in cand_a[a] + cand_u[a]}), 1.0)

    def arc(u: int, a: int) -> Lin:
        if a in free_set:
            return _var(x[u, a]) if (u, a) in x else _ZERO
        return _const(1.0 if p[a] == u else 0.0)

    nm: dict[int, Lin] = {}
    for v in sorted(A, key=lambda v: dgi[r, v]):
        g = int(pi[v])
        if not in_a[g]:
            nm[v] = arc(g, v) if nonmoving[g] else _ZERO
            continue
        xg, ng = arc(g, v), nm[g]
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
            m.row(-_INF, _lin((1, nm[v]), (-1, xg)), 0.0)
            m.row(-_INF, _lin((1, nm[v]), (-1, ng)), 0.0)
            m.row(-1.0, _lin((1, nm[v]), (-1, xg), (-1, ng)), _INF)
    may_stay = [v for v in A if nm[v] != _ZERO]

    # --- anchors and levels --------------------------------------------------------
    # Candidate anchors are grouped into classes that no affected node tells apart: the
    # same level cap L(a, w) = h(a) + 2 - d_Gi(a, w) for every affected a, clipped to
    # [0, deepest level a can have] (and, with a team budget, the same d_Gi(a, w)).
    # y[a][c] says "a's anchor is in class c".
    deepest = float(len(A) + (int(level[T].max()) + 1 if T else 0))
    dga = dgi[A]  # rows: affected nodes
    classes: dict[tuple, list[int]] = {}
    for w in sorted(set(may_stay) | {int(alpha[t]) for t in T}):
        caps_w = np.clip(h[A] + 2 - dga[:, w], 0, deepest)
        key = tuple(caps_w.tolist()) + (tuple(dga[:, w].tolist()) if team is not None else ())
        classes.setdefault(key, []).append(w)
    cls = {w: c for c, ws in enumerate(classes.values()) for w in ws}
    members = list(classes.values())

    def cap(a: int, c: int) -> float:
        return float(np.clip(h[a] + 2 - dgi[a, members[c][0]], 0, deepest))

    y: dict[int, dict[int, Lin]] = {}
    lev: dict[int, Lin] = {}
    lev_ub: dict[int, float] = {}
    for a in order:
        if a in free_set:
            own = [c for c in range(len(members)) if members[c] != [a]]
            lmax = max([0.0] + [cap(a, c) for c in own])
            y[a] = {c: _var(m.col(0.0, 1.0)) for c in own}
            lev[a], lev_ub[a] = _var(m.col(0.0, lmax)), lmax
        else:
            u = int(p[a])
            y[a] = dict(y[u])
            if u in cls:
                y[a][cls[u]] = _lin((1, y[u].get(cls[u], _ZERO)), (1, nm[u]), (-1, nm[a]))
            lev[a], lev_ub[a] = _lin((1, lev[u]), (1, _const(1.0)), (-1, nm[a])), lev_ub[u] + 1
    for a in A:  # per-node budget (eq. 5 with fact 4): lev(a) <= L(a, alpha(a))
        m.row(-_INF, _lin((1, lev[a]), *[(-cap(a, c), f) for c, f in y[a].items()]), 0.0)

    # --- paths to U: one unit of flow per free node (ancestors, attachment, no cycles) ----
    # Commodity f leaves f, follows parent arcs (capacity x) and sinks in U: z(w, f), "w is
    # an ancestor of f", is its flow out of w, att(f, t) its flow into t.  A cycle of arcs
    # cannot carry it to U, so the arcs form a tree.
    arcs_of: dict[int, list[tuple[int, Lin]]] = {}
    for v in A:
        if v in free_set:
            arcs_of[v] = [(u, _var(x[u, v])) for u in cand_a[v] + cand_u[v]]
        else:
            arcs_of[v] = [(int(p[v]), _const(1.0))]
    att: dict[int, dict[int, Lin]] = {}
    z: dict[int, dict[int, Lin]] = {}
    for f in frees:
        nodes = [v for v in A if v not in below[f]]
        inside = set(nodes)
        out: dict[int, list[int]] = {v: [] for v in nodes}
        into: dict[int, list[int]] = {v: [] for v in nodes}
        into_u: dict[int, list[int]] = {t: [] for t in T}
        for v in nodes:
            for u, capacity in arcs_of[v]:
                if in_a[u] and u not in inside:
                    continue
                j = m.col(0.0, 1.0)
                out[v].append(j)
                (into[u] if in_a[u] else into_u[u]).append(j)
                if capacity[1]:
                    m.row(-_INF, _lin((1, _var(j)), (-1, capacity)), 0.0)
        for v in nodes:
            rhs = 1.0 if v == f else 0.0
            m.row(rhs, (0.0, {**{j: 1.0 for j in out[v]}, **{j: -1.0 for j in into[v]}}), rhs)
        z[f] = {w: (0.0, {j: 1.0 for j in out[w]}) for w in nodes if w != f}
        att[f] = {t: (0.0, {j: 1.0 for j in js}) for t, js in into_u.items()}
    for a in order:
        if a not in free_set:
            f = head[a]
            att[a] = att[f]
            on = set(chain[a])
            z[a] = {w: (_const(1.0) if w in on else z[f].get(w, _ZERO)) for w in A if w != a}

    for a in frees:
        m.row(1.0, _lin(*[(1, f) for f in y[a].values()], (1, nm[a])), 1.0)
        for t in cand_u[a]:
            xt = _var(x[t, a])
            m.row(0.0, _lin((1, y[a][cls[int(alpha[t])]]), (-1, xt), (1, nm[a])), _INF)
            lt = float(level[t] + 1)
            m.row(0.0, _lin((1, lev[a]), (-lt, xt), (lt, nm[a])), _INF)
        for u in cand_a[a]:
            xu = _var(x[u, a])
            big_l = lev_ub[u] + 1.0
            # lev(a) >= lev(u) + 1 when u is its parent and a moves
            m.row(1.0 - big_l, _lin((1, lev[a]), (-1, lev[u]), (-big_l, xu), (big_l, nm[a])), _INF)
            if u in cls:  # a moving child of a staying u is anchored at u
                m.row(-1.0, _lin((1, y[a][cls[u]]), (-1, xu), (-1, nm[u]), (1, nm[a])), _INF)
            for c, yc in y[a].items():  # ... of a moving u inherits u's anchor
                yu = y[u].get(c, _ZERO)
                if yu[1] or yu[0]:
                    m.row(-1.0, _lin((1, yc), (-1, yu), (-1, xu)), _INF)

    # --- limits (section 9) ---------------------------------------------------------
    if team is not None:
        parts: list[tuple[float, Lin]] = [(1, _const(float(current.movement[U].sum())))]
        for a in A:
            parts += [(float(dgi[a, members[c][0]]), f) for c, f in y[a].items()]
            parts += [(1, lev[a]), (1, _const(-2.0)), (2, nm[a])]
        m.row(-_INF, _lin(*parts), float(team))
    if instance.has_degree_limits:
        caps = instance.degree_caps()
        kids: dict[int, list[int]] = {}
        for (u, _a), j in x.items():
            kids.setdefault(u, []).append(j)
        for v, limit in enumerate(instance.max_degree):
            if limit is None or v not in kids:
                continue
            fixed = int(v != r) + sum(1 for c in children[v] if c not in free_set)
            room = float(caps[v] - fixed)
            if len(kids[v]) > room:
                m.row(-_INF, (0.0, {j: 1.0 for j in kids[v]}), room)

    # --- objective ------------------------------------------------------------------
    cost: dict[int, float] = {}
    const = 0.0

    def add(scale: float, form: Lin) -> None:
        nonlocal const
        const += scale * form[0]
        for j, c in form[1].items():
            cost[j] = cost.get(j, 0.0) + scale * c

    if len(U) > 1:
        const += 0.5 * float((S[np.ix_(U, U)] * D[np.ix_(U, U)]).sum())
    s_au = sU.sum(axis=1)
    C = sU @ D[np.ix_(U, T)] if T else np.zeros((len(A), 0))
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
        m.row(0.0, _lin((1, _var(j)), (-1, form)), _INF)
        m.row(0.0, _lin((1, _var(j)), (1, form)), _INF)

    heads: dict[tuple[int, int], float] = {}
    for i, a in enumerate(A):
        for b in A[i + 1 :]:
            s = float(S[a, b])
            if s <= 0:
                continue
            add(s, _lin((1, _const(1.0)), (-1, z[b].get(a, _ZERO))))
            add(s, _lin((1, _const(1.0)), (-1, z[a].get(b, _ZERO))))
            for w in A:
                if w in (a, b):
                    continue
                diff = _lin((1, z[a].get(w, _ZERO)), (-1, z[b].get(w, _ZERO)))
                diff = (diff[0], {j: c for j, c in diff[1].items() if c != 0.0})
                sep(diff, s)
            fa, fb = head[a], head[b]
            if fa != fb:
                key = (min(fa, fb), max(fa, fb))
                heads[key] = heads.get(key, 0.0) + s
    if heads and len(T) > 1:
        # d_G(t_a, t_b) = sum over non-root U nodes w of |[w above t_a] - [w above t_b]|:
        # the distinct signatures of those indicators, each with its multiplicity
        zcur = ancestor_matrix(p)
        sig = zcur[np.ix_(np.arange(n), T)]
        sig = sig[(np.arange(n) != r) & sig.any(axis=1)]
        groups, counts = np.unique(sig, axis=0, return_counts=True)
        varying = ~groups.all(axis=1)
        groups, counts = groups[varying], counts[varying]
        for (fa, fb), s in heads.items():
            for g, cnt in zip(groups, counts, strict=True):
                on = [T[q] for q in np.flatnonzero(g)]
                form = _lin(*[(1, att[fa][t]) for t in on], *[(-1, att[fb][t]) for t in on])
                sep(form, s * float(cnt))
    m.offset = const
    for j, c in cost.items():
        m.col_cost[j] = c
    m.build_seconds = time.perf_counter() - t0
    return m


@dataclass(frozen=True)
class SubResult:
    """What HiGHS returned for a sub-model: the tree of its incumbent, and whether it is proven optimal."""

    tree: np.ndarray | None
    proven: bool
    objective: float | None
    bound: float | None
    status: str
    seconds: float
    info: dict[str, Any] = field(default_factory=dict)


def solve_submodel(
    model: SubModel,
    *,
    time_limit: float | None = None,
    threads: int | None = 1,
    warm_start: bool = True,
    options: dict[str, Any] | None = None,
    cutoff: float | None = None,
) -> SubResult:
    """Solve a sub-model with HiGHS (relative and absolute gap 0), from the current tree by default.

    ``cutoff``: look only for trees cheaper than this (HiGHS's ``objective_bound``),
    with no MIP start.  The search needs nothing else: the current tree is kept
    unless a cheaper one is found.  It spares HiGHS the LP that completes a start
    given by its arcs alone, which on sub-models of 30 and more affected nodes
    took a round's whole time (and then HiGHS still ran its own root: teams
    n = 40, a 1.5 s limit, 7.8 s in ``run``).  When HiGHS proves that no tree
    beats the cutoff the result is ``proven`` with no tree of its own
    (``tree`` is the current one) and ``status`` "no better tree".
    """
    import highspy

    t0 = time.perf_counter()
    if not model.arcs:
        return SubResult(model.parent.copy(), True, None, None, "no free arc", 0.0)
    if cutoff is not None:
        warm_start = False
        options = {**(options or {}), "objective_bound": float(cutoff)}
    lp = highspy.HighsLp()
    lp.num_col_ = model.num_cols
    lp.num_row_ = model.num_rows
    lp.col_cost_ = np.asarray(model.col_cost, dtype=float)
    inf = highspy.kHighsInf
    lp.col_lower_ = np.asarray(model.col_lower, dtype=float)
    lp.col_upper_ = np.clip(np.asarray(model.col_upper, dtype=float), -inf, inf)
    lp.row_lower_ = np.clip(np.asarray(model.row_lower, dtype=float), -inf, inf)
    lp.row_upper_ = np.clip(np.asarray(model.row_upper, dtype=float), -inf, inf)
    lp.offset_ = float(model.offset)
    lp.sense_ = highspy.ObjSense.kMinimize
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.start_ = np.asarray(model.row_start, dtype=np.int32)
    lp.a_matrix_.index_ = np.asarray(model.row_index, dtype=np.int32)
    lp.a_matrix_.value_ = np.asarray(model.row_value, dtype=float)
    lp.integrality_ = [highspy.HighsVarType.kInteger if k else highspy.HighsVarType.kContinuous for k in model.integer]
    h = exact_highs(
        time_limit=None if time_limit is None else max(float(time_limit), 0.01), threads=threads, options=options
    )
    h.passModel(lp)
    if warm_start and model.start:
        idx = np.array(sorted(model.start), dtype=np.int32)
        h.setSolution(len(idx), idx, np.array([model.start[i] for i in idx.tolist()], dtype=np.double))
    h.run()
    status = h.getModelStatus()
    info = h.getInfo()
    has = info.primal_solution_status == 2
    values = np.asarray(h.getSolution().col_value) if has else None
    mismatch = False
    if has and warm_start and model.start:
        # HiGHS can report the optimum's objective with the start's vector (see method milp):
        # then solve again from scratch, in the time left
        own = float(lp.col_cost_ @ values) + model.offset
        reported = info.objective_function_value
        if abs(own - reported) > 1e-7 * max(1.0, abs(own)):
            mismatch = True
            left = None if time_limit is None else time_limit - (time.perf_counter() - t0)
            if left is None or left > 0.05:
                again = solve_submodel(model, time_limit=left, threads=threads, warm_start=False, options=options)
                if again.tree is not None:
                    return SubResult(
                        again.tree,
                        again.proven,
                        again.objective,
                        again.bound,
                        again.status,
                        time.perf_counter() - t0,
                        {**again.info, "highs_vector_mismatch": True},
                    )
            # keep the vector HiGHS gave (a feasible tree), with its own objective, unproven
            return SubResult(
                model.tree(values), False, own, None, "vector mismatch", time.perf_counter() - t0, {"mismatch": True}
            )
    tree = model.tree(values) if has else None
    ms = highspy.HighsModelStatus
    if cutoff is not None and (
        (not has and status == ms.kInfeasible)
        or (has and status == ms.kOptimal and info.objective_function_value >= cutoff)
    ):
        # The current tree is feasible, so "infeasible" means: nothing is cheaper than the cutoff.  HiGHS
        # 1.16 can also end "optimal" with a tree above the cutoff, once its search has found nothing
        # below it (measured on n = 6 enumeration cases): that tree is no better either.
        return SubResult(model.parent.copy(), True, None, float(cutoff), "no better tree", time.perf_counter() - t0, {})
    proven = status == ms.kOptimal and has
    bound = info.mip_dual_bound if proven or status == ms.kTimeLimit else None
    return SubResult(
        tree,
        proven,
        info.objective_function_value if has else None,
        bound,
        h.modelStatusToString(status),
        time.perf_counter() - t0,
        {"nodes": info.mip_node_count, "highs_vector_mismatch": mismatch},
    )
