"""The anchor formulation of the rooted problem: distances through anchors, not ancestors.

For every node ``a`` let ``alpha(a)`` be ``a`` itself if it stays, else its anchor,
and ``lev(a)`` its depth below ``alpha(a)`` in ``Gf``.  The non-moving set ``N`` is a
subtree of ``Gi`` (it keeps the ``Gi`` edges and contains the root), so the ``Gf``
path between two nodes runs up the moving forest of each, along ``Gi`` between the
two anchors, and

``d(a, b) = sum_e |G_e(a) - G_e(b)| + sum_w |M_w(a) - M_w(b)|``

with ``G_e(a) = [alpha(a) lies below Gi edge e]`` (linear in the anchor and
non-moving binaries: no linking rows) and ``M_w(a) = [w is a moving Gf
ancestor-or-self of a]`` (linking rows only inside the moving forests).  The
model is written out symbol by symbol in ``models/milp_formulations.md``.

References
----------
.. [1] Navaravong et al., eq. 1 (traffic), eq. 5 (movement), eq. 6 (the problem).
.. [2] ``PROBLEM.md`` section 3 (``N`` is closed under the ``Gf`` parent and keeps
   ``Gi`` parents, so it is a ``Gi`` subtree) and section 4, fact 4.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np

from ...core.instance.instance import Instance
from ...core.tree.parent_array import ancestor_matrix, depths
from .candidate_sets import ModelSets
from .degree_rows import add_degree_rows, place_start_values
from .limits import limit_rows
from .presolve import Reductions
from .rows import Assembly, Key, Lin, Rows
from .rows import add as _add

__all__ = ["assemble_anchor", "build_anchor_model", "anchor_start_values", "load_anchor_start"]


class _Keys:
    """``keys[i]`` is the key of ``model.<name>[i]`` (see :data:`Key`)."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __getitem__(self, index: Any) -> Key:
        return (self.name, index)


def build_anchor_model(instance: Instance, red: Reductions, *, gomory_hu_cut: float | None = None) -> Any:
    """Build the anchor formulation over the candidate sets ``red`` as a Pyomo model (never solves).

    Components (named as in ``models/milp_formulations.md``): binaries
    ``parent[u, v]``, ``nonmoving[v]``, ``anchor[v, w]``; continuous ``level[v]``,
    ``anc[w, v]`` (``M_w(v)``: ``w`` a *moving* ancestor of ``v``, ``w != v``), ``dsep[e, a, b]``,
    ``msep[w, a, b]``; the expression ``traffic`` and objective ``obj``.
    ``gomory_hu_cut``: the right-hand side of the row ``traffic >= GH`` in the
    units of ``instance``'s flows (no row if ``None``).  The same model as
    :func:`assemble_anchor`'s standard form.
    """
    import pyomo.environ as pyo

    m = pyo.ConcreteModel(name=f"milp_topo[{instance.name}]")
    m.instance = instance
    m.reductions = red
    assemble_anchor(instance, red, gomory_hu_cut=gomory_hu_cut).to_pyomo(m)
    return m


def assemble_anchor(instance: Instance, red: Reductions, *, gomory_hu_cut: float | None = None) -> Assembly:
    """The anchor formulation's variables and rows on keys (:class:`~.rows.Assembly`), limits included.

    One function per row family of ``models/milp_formulations.md`` section 3: the tree
    and ``N`` (rows 1-2), the anchors (3), the levels and budgets (4), the moving
    ancestors (5), the traffic with its separation rows (6-7); then the Gomory-Hu row
    (8), the limits of ``PROBLEM.md`` section 9 (:mod:`~milp_topo.exact.milp.limits`) and, with degree
    limits, the placement rows that make the LP feel them (:mod:`.degree_rows`).
    """
    s = ModelSets.of(instance, red)
    asm = Assembly()
    _variables(asm, s, red)
    forms = _Forms(s, red)
    asm.rows += [*_tree_rows(s, forms), _anchor_rows(s, red, forms), _level_rows(s, red), _anc_rows(s, red, forms)]
    const, lin = _traffic(asm, instance, s, red, forms)
    asm.objective = (const, lin)
    if gomory_hu_cut is not None:
        cut = Rows("gomory_hu", scalar=True)
        cut.add(float(gomory_hu_cut), const, dict(lin), None)
        asm.rows.append(cut)
    asm.rows += limit_rows(instance, red)
    add_degree_rows(asm, instance, red)
    return asm


def _variables(asm: Assembly, s: ModelSets, red: Reductions) -> None:
    """``parent``, ``nonmoving``, ``anchor`` (binaries), ``level`` and ``anc`` over the candidate sets."""
    movable, P, A, Q = s.movable, s.parents, s.anchors, red.moving_ancestors
    asm.var("parent", [(u, v) for v in movable for u in P[v]], binary=True)
    asm.var("nonmoving", list(movable), binary=True)
    asm.var("anchor", [(v, w) for v in movable for w in A[v]], binary=True)
    asm.var("level", list(movable), lower=0.0, upper=[float(s.lmax[v]) for v in movable])
    asm.var("anc", [(w, v) for v in movable for w in sorted(Q[v])])


class _Forms:
    """The linear forms the rows share: ``nm(v)`` and ``mu(w, v)`` (``models/milp_formulations.md`` section 3)."""

    def __init__(self, s: ModelSets, red: Reductions) -> None:
        self.is_mov = s.is_mov
        self.Q = red.moving_ancestors

    def nm(self, v: int) -> Lin:
        """``nonmoving[v]``, or the constant 1 for a forced node."""
        return (0.0, {_NM[v]: 1.0}) if self.is_mov[v] else (1.0, {})

    def mu(self, w: int, v: int) -> Lin:
        """``M_w(v)``: ``w`` is a moving ancestor-or-self of ``v`` (0 if impossible)."""
        if not self.is_mov[v] or not self.is_mov[w]:
            return (0.0, {})
        if w == v:
            return (1.0, {_NM[v]: -1.0})
        if w in self.Q[v]:
            return (0.0, {_ANC[w, v]: 1.0})
        return (0.0, {})


_X, _NM, _Y, _LEV, _ANC = (_Keys(name) for name in ("parent", "nonmoving", "anchor", "level", "anc"))


def _tree_rows(s: ModelSets, forms: _Forms) -> list[Rows]:
    """Rows 1-2: one parent each, and ``N`` exactly (a node stays iff it keeps its Gi parent and that parent stays)."""
    one_parent, nm_rows = Rows("one_parent"), Rows("nm_def")
    x, nmv = _X, _NM
    for v in s.movable:
        one_parent.eq(0.0, {x[u, v]: 1.0 for u in s.parents[v]}, 1.0)
        p = int(s.pi[v])
        nm_rows.le(0.0, {nmv[v]: 1.0, x[p, v]: -1.0})  # stays => keeps its Gi parent
        if s.is_mov[p]:
            nm_rows.le(0.0, {nmv[v]: 1.0, nmv[p]: -1.0})  # ... and that parent stays
            nm_rows.ge(1.0, {nmv[v]: 1.0, x[p, v]: -1.0, nmv[p]: -1.0})
        else:
            nm_rows.ge(0.0, {nmv[v]: 1.0, x[p, v]: -1.0})
    return [one_parent, nm_rows]


def _anchor_rows(s: ModelSets, red: Reductions, forms: _Forms) -> Rows:
    """Row 3: one ``alpha(v)`` each, passed down moving chains, and only at a node that stays."""
    x, nmv, y = _X, _NM, _Y
    P, A, MP, is_mov = s.parents, s.anchors, red.moving_parents, s.is_mov
    anchor_rows = Rows("anchor_def")
    for v in s.movable:
        aset = set(A[v])
        mp = set(MP[v])
        anchor_rows.eq(0.0, {**{y[v, w]: 1.0 for w in A[v]}, nmv[v]: 1.0}, 1.0)  # one alpha(v)
        for u in P[v]:
            if u in aset:
                # a moving v whose parent u stays is anchored at u
                const, t = forms.nm(u)
                terms = {y[v, u]: 1.0, x[u, v]: -1.0, nmv[v]: 1.0}
                _add(terms, t, -1.0)
                anchor_rows.ge(1.0 - const, terms)
                if is_mov[u] and u not in mp:
                    # u cannot be v's parent while moving: only while it stays
                    anchor_rows.le(0.0, {x[u, v]: 1.0, nmv[u]: -1.0})
            else:
                # not a candidate anchor (so movable, see presolve): v's parent only while moving
                anchor_rows.le(0.0, {x[u, v]: 1.0, nmv[u]: 1.0}, 1.0)
        for u in MP[v]:
            # a moving parent passes its anchor down
            outside = {y[u, w]: 1.0 for w in A[u] if w not in aset}
            if outside:
                anchor_rows.le(0.0, {**outside, x[u, v]: 1.0}, 1.0)
            for w in A[u]:
                if w in aset:
                    anchor_rows.ge(1.0, {y[v, w]: 1.0, y[u, w]: -1.0, x[u, v]: -1.0})
        for w in A[v]:
            # alpha(v) = w needs w to stay and v to hang at w or below a moving node anchored at w
            if is_mov[w]:
                anchor_rows.le(0.0, {y[v, w]: 1.0, nmv[w]: -1.0})
            terms = {y[v, w]: 1.0}
            if w in P[v]:
                terms[x[w, v]] = -1.0
            for u in MP[v]:
                if w in A[u]:
                    terms[x[u, v]] = terms.get(x[u, v], 0.0) - 1.0
            anchor_rows.le(0.0, terms)
    return anchor_rows


def _level_rows(s: ModelSets, red: Reductions) -> Rows:
    """Row 4: levels and budgets (eq. 5 with fact 4), the count of moving ancestors, MTZ along moving chains."""
    x, nmv, y, lev, manc = _X, _NM, _Y, _LEV, _ANC
    A, cap, MP, Q = s.anchors, s.cap, red.moving_parents, red.moving_ancestors
    level_rows = Rows("level_def")
    for v in s.movable:
        level_rows.ge(0.0, {lev[v]: 1.0, nmv[v]: 1.0}, 1.0)  # a moving node is at level >= 1
        # budget: lev(v) <= L(v, alpha(v)); 0 if v stays (the anchors are one-hot)
        level_rows.le(0.0, {lev[v]: 1.0, **{y[v, w]: -float(cap[v, w]) for w in A[v]}})
        # lev(v) counts v's moving ancestors-or-self
        terms = {lev[v]: 1.0, nmv[v]: 1.0}
        for w in Q[v]:
            terms[manc[w, v]] = -1.0
        level_rows.eq(-1.0, terms)
        for u in MP[v]:
            # MTZ along moving chains (keeps them acyclic)
            big = float(s.lmax[u] + 1)
            terms = {lev[v]: 1.0, lev[u]: -1.0, x[u, v]: -big}
            if u == s.pi[v]:
                terms[nmv[v]] = 1.0
            level_rows.ge(big - 1.0, terms)
    return level_rows


def _anc_rows(s: ModelSets, red: Reductions, forms: _Forms) -> Rows:
    """Row 5: ``M_w(v) = M_w(parent(v))``, ``M_w(w) = 1 - nonmoving[w]``, antisymmetry."""
    x, nmv, manc = _X, _NM, _ANC
    MP, Q = red.moving_parents, red.moving_ancestors
    anc_rows = Rows("anc_def")
    for v in s.movable:
        for w in sorted(Q[v]):
            mv = manc[w, v]
            anc_rows.le(0.0, {mv: 1.0, nmv[v]: 1.0}, 1.0)
            anc_rows.le(0.0, {mv: 1.0, nmv[w]: 1.0}, 1.0)
            via = {}
            for u in MP[v]:
                if u != w and w not in Q[u]:
                    continue
                via[x[u, v]] = -1.0
                c_u, t_u = forms.mu(w, u)
                # mv <= mu(w,u) + 1 - x[u,v]   and   mv >= mu(w,u) + x[u,v] - 1
                up = {mv: 1.0, x[u, v]: 1.0}
                _add(up, t_u, -1.0)
                anc_rows.le(-c_u, up, 1.0)
                lo = {mv: 1.0, x[u, v]: -1.0}
                _add(lo, t_u, -1.0)
                anc_rows.ge(-c_u, lo, -1.0)
            anc_rows.le(0.0, {mv: 1.0, **via})  # some parent of v has w above or is w
            if v in Q[w] and w < v:
                anc_rows.le(0.0, {mv: 1.0, manc[v, w]: 1.0}, 1.0)
    return anc_rows


def _traffic(
    asm: Assembly, instance: Instance, s: ModelSets, red: Reductions, forms: _Forms
) -> tuple[float, dict[Any, float]]:
    """Rows 6-7: the objective ``sum S d`` as a constant and linear terms; adds ``dsep``, ``msep`` and their rows."""
    n, r, zi, S, is_mov, A, Q = s.n, s.root, s.zi, s.S, s.is_mov, s.anchors, red.moving_ancestors
    y, nmv = _Y, _NM
    gi_edges = [c for c in range(n) if c != r]
    alpha_cands = {v: ([v] + A[v]) if is_mov[v] else [v] for v in range(n)}

    def g(c: int, v: int) -> Lin | int:
        """``G_c(v) = [alpha(v) in the Gi subtree of c]``: an int when constant."""
        inside = [p for p in alpha_cands[v] if zi[c, p]]
        if not inside:
            return 0
        if len(inside) == len(alpha_cands[v]):
            return 1
        terms = {y[v, p]: 1.0 for p in inside if p != v}
        if v in inside:
            terms[nmv[v]] = 1.0
        return (0.0, terms)

    gcache: dict[int, dict[int, Lin | int]] = {v: {c: g(c, v) for c in gi_edges} for v in range(n)}
    mcand = {v: (set(Q[v]) | {v}) if is_mov[v] else set() for v in range(n)}
    mu = forms.mu

    const = 0.0
    lin: dict[Any, float] = defaultdict(float)
    dsep_index: list[tuple[int, int, int]] = []
    dsep_pairs: list[tuple[Lin, Lin]] = []
    msep_index: list[tuple[int, int, int]] = []
    msep_pairs: list[tuple[Lin, Lin]] = []
    iu, ju = np.nonzero(np.triu(S, k=1))
    both_forced = ~is_mov[iu] & ~is_mov[ju]
    const += float((S[iu, ju] * instance.gi_distances[iu, ju])[both_forced].sum())
    iu, ju = iu[~both_forced], ju[~both_forced]

    # The G part of every pair at once (numpy over pairs x Gi edges; one Python step per
    # pair and edge took most of the build): K[v, e] = G_e(v) where constant, V[v, e]
    # where it is a linear form.  Both constant: S |K_a - K_b|.  One constant k: S k,
    # plus (1 - 2k) S times the other's form, summed per (node, edge) into W.  Both
    # variable: a dsep column, in pair-major, edge-minor order.
    m_e = len(gi_edges)
    K = np.zeros((n, m_e))
    V = np.zeros((n, m_e), dtype=bool)
    for v in range(n):
        for j, c in enumerate(gi_edges):
            e = gcache[v][c]
            if isinstance(e, int):
                K[v, j] = e
            else:
                V[v, j] = True
    W = np.zeros((n, m_e))
    both_pairs: list[np.ndarray] = []
    both_edges: list[np.ndarray] = []
    chunk = max(1, 2_000_000 // max(m_e, 1))
    for lo in range(0, len(iu), chunk):
        a_, b_ = iu[lo : lo + chunk], ju[lo : lo + chunk]
        s_ = S[a_, b_][:, None]
        Ka, Kb, Va, Vb = K[a_], K[b_], V[a_], V[b_]
        const += float((s_ * np.abs(Ka - Kb) * (~Va & ~Vb)).sum())
        only_b = ~Va & Vb  # a constant, b a form
        only_a = Va & ~Vb
        const += float((s_ * Ka * only_b).sum() + (s_ * Kb * only_a).sum())
        pb, eb = np.nonzero(only_b)
        np.add.at(W, (b_[pb], eb), S[a_[pb], b_[pb]] * (1.0 - 2.0 * Ka[pb, eb]))
        pa, ea = np.nonzero(only_a)
        np.add.at(W, (a_[pa], ea), S[a_[pa], b_[pa]] * (1.0 - 2.0 * Kb[pa, ea]))
        pp, ee = np.nonzero(Va & Vb)
        both_pairs.append(pp + lo)
        both_edges.append(ee)
    for v, j in zip(*np.nonzero(W), strict=True):
        _add(lin, gcache[int(v)][gi_edges[j]][1], float(W[v, j]))
    if both_pairs:
        for p_, j in zip(np.concatenate(both_pairs).tolist(), np.concatenate(both_edges).tolist(), strict=True):
            a, b, c = int(iu[p_]), int(ju[p_]), gi_edges[j]
            dsep_index.append((c, a, b))
            dsep_pairs.append((gcache[a][c], gcache[b][c]))

    # The M part: pairs with a movable end (each node's moving ancestors are few).
    for a, b in zip(iu.tolist(), ju.tolist(), strict=True):
        s_ab = float(S[a, b])
        for w in mcand[a] | mcand[b]:
            if w in mcand[a] and w in mcand[b]:
                msep_index.append((w, a, b))
                msep_pairs.append((mu(w, a), mu(w, b)))
            else:
                c0, t = mu(w, a) if w in mcand[a] else mu(w, b)
                const += s_ab * c0
                _add(lin, t, s_ab)

    asm.var("dsep", dsep_index)
    asm.var("msep", msep_index)
    sep_rows = Rows("sep_def")
    for sep, index, pairs in (("dsep", dsep_index, dsep_pairs), ("msep", msep_index, msep_pairs)):
        for key, (ea, eb) in zip(index, pairs, strict=True):
            _, a, b = key
            diff = dict(ea[1])
            _add(diff, eb[1], -1.0)
            dc = ea[0] - eb[0]
            s_var = (sep, key)
            # sep >= |e_a - e_b|
            sep_rows.ge(-dc, {s_var: 1.0, **{v: -c for v, c in diff.items()}})
            sep_rows.ge(dc, {s_var: 1.0, **diff})
            lin[s_var] += float(S[a, b])
    asm.rows.append(sep_rows)
    return const, dict(lin)


def anchor_start_values(red: Reductions, ev: Any, index: dict[str, list[Any]]) -> dict[Key, float]:
    """The value of every variable but the parent arcs at the evaluated tree ``ev``, on keys.

    ``index`` gives the indices of the components ``anc``, ``dsep`` and ``msep``
    (they depend on the flows, not only on ``red``) and, with degree limits, ``place``.
    """
    values: dict[Key, float] = {}
    parent = ev.parent
    z = ancestor_matrix(parent)
    is_mov = ~red.forced
    depth = depths(parent)
    for v in red.movable:
        values[("nonmoving", v)] = 1 if ev.nonmoving[v] else 0
        a = int(ev.anchor[v])
        for w in red.anchors[v]:
            values[("anchor", (v, w))] = 1 if a == w else 0
        values[("level", v)] = 0 if ev.nonmoving[v] else int(depth[v] - depth[a])

    def moving_anc(w: int, v: int) -> int:
        return int(bool(is_mov[w] and is_mov[v] and not ev.nonmoving[w] and z[w, v]))

    for w, v in index["anc"]:
        values[("anc", (w, v))] = moving_anc(w, v)
    pi = red.initial_parent
    zi = ancestor_matrix(pi)
    alpha = [v if ev.nonmoving[v] else int(ev.anchor[v]) for v in range(len(parent))]
    for c, a, b in index["dsep"]:
        values[("dsep", (c, a, b))] = abs(int(zi[c, alpha[a]]) - int(zi[c, alpha[b]]))
    for w, a, b in index["msep"]:
        values[("msep", (w, a, b))] = abs(moving_anc(w, a) - moving_anc(w, b))
    values.update(place_start_values(red, ev, depth, index.get("place", [])))
    return values


def load_anchor_start(model: Any, ev: Any) -> None:
    """Set every variable of an anchor model but the parent arcs to the values of the evaluated tree ``ev``."""
    names = ("anc", "dsep", "msep", "place")
    index = {name: list(getattr(model, name).keys()) for name in names if hasattr(model, name)}
    for (name, i), value in anchor_start_values(model.reductions, ev, index).items():
        getattr(model, name)[i].set_value(value)
