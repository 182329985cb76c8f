"""The first MILP formulation, ``ancestor``: distances through ancestor binaries of every pair.

Kept selectable (``formulation="ancestor"``) for comparison with the default
``anchor`` formulation; written out symbol by symbol in ``models/rooted_milp.md``.

References
----------
.. [1] Navaravong et al., eq. 6 (the rooted problem), eq. 5 (movement).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pyomo.environ as pyo

from ...core.instance.instance import Instance
from ...core.tree.parent_array import ancestor_matrix, depths
from .candidate_sets import ModelSets
from .limits import add_limit_rows
from .presolve import Reductions

__all__ = ["build_ancestor_model", "load_ancestor_start"]


def build_ancestor_model(
    instance: Instance, red: Reductions, *, gomory_hu_cut: float | None = None
) -> pyo.ConcreteModel:
    """The first formulation, ``ancestor`` (``models/rooted_milp.md``): one ancestor binary per pair.

    ``gomory_hu_cut``: the right-hand side of the row ``traffic >= GH`` in the
    units of ``instance``'s flows (no row if ``None``).
    """
    sets = ModelSets.of(instance, red)
    r, pi, zi, S, is_mov, lmax = sets.root, sets.pi, sets.zi, sets.S, sets.is_mov, sets.lmax
    movable, anchors, cap, parents = sets.movable, sets.anchors, sets.cap, sets.parents
    cand_anc = red.ancestors

    m = pyo.ConcreteModel(name=f"milp_topo[{instance.name}]")
    m.instance = instance
    m.reductions = red

    arcs = [(u, v) for v in movable for u in parents[v]]
    m.parent = pyo.Var(arcs, domain=pyo.Binary)
    m.nonmoving = pyo.Var(movable, domain=pyo.Binary)
    m.anchor = pyo.Var([(v, w) for v in movable for w in anchors[v]], domain=pyo.Binary)
    m.level = pyo.Var(movable, bounds=lambda _, v: (0, lmax[v]))
    anc_index = [(w, v) for v in movable for w in sorted(cand_anc[v])]
    m.anc = pyo.Var(anc_index, bounds=(0, 1))

    def x(u: int, v: int) -> Any:
        if is_mov[v]:
            return m.parent[u, v]
        return 1 if pi[v] == u else 0

    def nm(v: int) -> Any:
        return m.nonmoving[v] if is_mov[v] else 1

    def ancs(w: int, v: int) -> Any:
        """``w`` is an ancestor-or-self of ``v`` in Gf (root excluded as ``w``)."""
        if w == v:
            return 1
        if not is_mov[v]:
            return int(zi[w, v])
        if w in cand_anc[v]:
            return m.anc[w, v]
        return 0

    m.one_parent = pyo.Constraint(movable, rule=lambda _, v: sum(m.parent[u, v] for u in parents[v]) == 1)

    # N: v stays iff it keeps its Gi parent and that parent stays.
    m.nm_keep = pyo.Constraint(movable, rule=lambda _, v: m.nonmoving[v] <= m.parent[int(pi[v]), v])
    m.nm_up = pyo.Constraint(
        movable,
        rule=lambda _, v: m.nonmoving[v] <= nm(int(pi[v])) if is_mov[pi[v]] else pyo.Constraint.Skip,
    )
    m.nm_low = pyo.Constraint(movable, rule=lambda _, v: m.nonmoving[v] >= m.parent[int(pi[v]), v] + nm(int(pi[v])) - 1)

    # Anchors: exactly one for a moving node, inherited down moving chains.
    m.one_anchor = pyo.Constraint(
        movable, rule=lambda _, v: sum(m.anchor[v, w] for w in anchors[v]) + m.nonmoving[v] == 1
    )
    anchor_rows: list[Any] = []
    for v in movable:
        aset = set(anchors[v])
        for u in parents[v]:
            if u in aset:
                anchor_rows.append(m.anchor[v, u] >= x(u, v) + nm(u) - 1 - m.nonmoving[v])
            else:
                anchor_rows.append(x(u, v) + nm(u) <= 1)
            if is_mov[u]:
                for w in anchors[u]:
                    if w in aset:
                        anchor_rows.append(m.anchor[v, w] >= m.anchor[u, w] + m.parent[u, v] - 1)
                    else:
                        anchor_rows.append(m.anchor[u, w] + m.parent[u, v] <= 1)
    m.anchor_inherit = pyo.ConstraintList()
    for row in anchor_rows:
        m.anchor_inherit.add(row)

    # Levels below the anchor (eq. 5 with fact 4): they also make moving chains acyclic.
    m.level_moving = pyo.Constraint(movable, rule=lambda _, v: m.level[v] >= 1 - m.nonmoving[v])
    m.level_still = pyo.Constraint(movable, rule=lambda _, v: m.level[v] <= lmax[v] * (1 - m.nonmoving[v]))
    m.level_chain = pyo.ConstraintList()
    for v in movable:
        for u in parents[v]:
            if is_mov[u]:
                slack = (lmax[u] + 1) * (1 - m.parent[u, v])
                still = m.nonmoving[v] if u == pi[v] else 0
                m.level_chain.add(m.level[v] >= m.level[u] + 1 - slack - still)
    m.budget = pyo.ConstraintList()
    for v in movable:
        for w in anchors[v]:
            if cap[v, w] < lmax[v]:
                m.budget.add(m.level[v] <= cap[v, w] + (lmax[v] - cap[v, w]) * (1 - m.anchor[v, w]))

    # Ancestor relation: anc[w, v] = ancs(w, parent(v)), exactly, for integral parents.
    m.anc_link = pyo.ConstraintList()
    for v in movable:
        for u in parents[v]:
            xv = m.parent[u, v]
            for w in cand_anc[v]:
                a_u = ancs(w, u)
                if isinstance(a_u, int):
                    if a_u == 1:
                        m.anc_link.add(m.anc[w, v] >= xv)
                    else:
                        m.anc_link.add(m.anc[w, v] <= 1 - xv)
                else:
                    m.anc_link.add(m.anc[w, v] >= a_u + xv - 1)
                    m.anc_link.add(m.anc[w, v] <= a_u + 1 - xv)
            if is_mov[u] and v in cand_anc[u]:
                m.anc_link.add(m.anc[v, u] + xv <= 1)  # no cycles through v
    m.anc_antisym = pyo.Constraint(
        [(w, v) for (w, v) in anc_index if w < v and is_mov[w] and v in cand_anc[w]],
        rule=lambda _, w, v: m.anc[w, v] + m.anc[v, w] <= 1,
    )

    # Traffic: d(a, b) = sum over non-root w of |ancs(w, a) - ancs(w, b)|.
    terms: list[Any] = []
    constant = 0.0
    sep_index: list[tuple[int, int, int]] = []
    iu, ju = np.nonzero(np.triu(S, k=1))
    for a, b in zip(iu.tolist(), ju.tolist(), strict=True):
        s_ab = float(S[a, b])
        if not is_mov[a] and not is_mov[b]:
            constant += s_ab * float(instance.gi_distances[a, b])
            continue
        support = (
            {a, b} | cand_anc[a] | cand_anc[b] | _fixed_ancestors(zi, a, is_mov) | _fixed_ancestors(zi, b, is_mov)
        ) - {r}
        for w in sorted(support):
            ea, eb = ancs(w, a), ancs(w, b)
            if isinstance(ea, int) and isinstance(eb, int):
                constant += s_ab * abs(ea - eb)
            elif isinstance(ea, int):
                terms.append(s_ab * (eb if ea == 0 else 1 - eb))
            elif isinstance(eb, int):
                terms.append(s_ab * (ea if eb == 0 else 1 - ea))
            else:
                sep_index.append((w, a, b))
    m.sep = pyo.Var(sep_index, bounds=(0, 1))
    m.sep_hi = pyo.Constraint(sep_index, rule=lambda _, w, a, b: m.sep[w, a, b] >= ancs(w, a) - ancs(w, b))
    m.sep_lo = pyo.Constraint(sep_index, rule=lambda _, w, a, b: m.sep[w, a, b] >= ancs(w, b) - ancs(w, a))
    terms.extend(float(S[a, b]) * m.sep[w, a, b] for (w, a, b) in sep_index)
    m.traffic = pyo.Expression(expr=constant + pyo.quicksum(terms))
    m.obj = pyo.Objective(expr=m.traffic, sense=pyo.minimize)
    if gomory_hu_cut is not None:
        m.gomory_hu = pyo.Constraint(expr=m.traffic >= gomory_hu_cut)
    add_limit_rows(m, instance, red)
    return m


def _fixed_ancestors(zi: np.ndarray, a: int, is_mov: np.ndarray) -> set[int]:
    """Gi ancestors-or-self of a non-moving node (its exact Gf ancestors)."""
    if is_mov[a]:
        return set()
    return set(np.flatnonzero(zi[:, a]).tolist())


def load_ancestor_start(model: pyo.ConcreteModel, ev: Any) -> None:
    """Set the non-arc variables of an ancestor model to the values of the evaluated tree ``ev``."""
    red: Reductions = model.reductions
    z = ancestor_matrix(ev.parent)
    depth = depths(ev.parent)
    for v in red.movable:
        model.nonmoving[v].set_value(1 if ev.nonmoving[v] else 0)
        for w in red.anchors[v]:
            model.anchor[v, w].set_value(1 if ev.anchor[v] == w else 0)
        a = int(ev.anchor[v])
        lev = 0 if ev.nonmoving[v] else int(depth[v] - depth[a])
        model.level[v].set_value(lev)
        for w in red.ancestors[v]:
            model.anc[w, v].set_value(1 if z[w, v] else 0)
    for w, a, b in model.sep:
        model.sep[w, a, b].set_value(abs(int(z[w, a]) - int(z[w, b])))
