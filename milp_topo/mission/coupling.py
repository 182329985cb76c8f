"""The rows that link the phases of the joint mission MILP: who stays, and how far each robot moves.

The joint model (:mod:`milp_topo.mission.joint`) describes every phase's tree ``G_j``
by a copy of the anchor formulation *relative to the window's start tree* ``G_s``
(``milp_topo.exact.milp.anchor``); by the triangle inequality on movement every
tree of a feasible sequence is a feasible final tree from ``G_s`` with the whole
energy, so each copy is exact for its phase.  This module writes, on the copies'
variables, what the copies do not know: the movement ``m_j(v)`` of the move
``G_{j-1} -> G_j`` (eq. 5, with the labels of ``G_{j-1}``).

For trees ``X, Y`` with one root, ``N`` (non-moving set) is the set of nodes whose
root path is the same in both, and for ``v`` not in ``N`` (``models/mission.md``,
"Movement as depths")::

    m(v) = depth_X(v) + depth_Y(v) - 2 - 2 * #{u != r : u in N, u a strict ancestor of v in X and in Y}

which is also ``0`` for ``v`` in ``N``.  So the model needs, per phase ``j >= 1``:

- ``stay[j, v]`` in ``[0, 1]``: at most ``[v in N(G_{j-1}, G_j)]``, by the rows
  ``stay[v] <= 1 - x_j[p, v] + x_{j-1}[p, v]`` (same parent) and
  ``stay[v] <= stay[p] + 1 - x_j[p, v]`` (the parent stays); with integral arcs
  these force ``stay <= [v in N]`` by induction from the root, and ``stay = [v in N]``
  is feasible;
- ``common[j, u, v]`` in ``[0, 1]``: at most ``stay[u]``, ``Z_{j-1}[u, v]`` and
  ``Z_j[u, v]`` (``Z[u, v] = [u strict ancestor of v]``, linear in a copy's
  variables);
- ``m_j(v) = depth_{j-1}(v) + depth_j(v) - 2 - 2 sum_u common[j, u, v]``, a linear form.

Every ``common`` is at most its true value, so ``m_j(v)`` is at least the true
movement: a solution of the model is a feasible sequence; and the true values are
feasible, so every feasible sequence is a solution.  For ``j = 0`` the move from
``G_s`` is the copy's own movement (``PROBLEM.md`` section 9's linear form).

References
----------
.. [1] ``PROBLEM.md`` sections 3, 9 and 10; Navaravong et al., eq. 5.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.tree.parent_array import ancestor_matrix, depths
from ..exact.milp.presolve import Reductions
from ..exact.milp.rows import Key, Lin, Rows

__all__ = ["Fixed", "Copy", "couple", "sequence_values"]

Expr = Lin  # (constant, {key: coefficient})
_ZERO: Expr = (0.0, {})
_ONE: Expr = (1.0, {})


def _const(x: float) -> Expr:
    return (float(x), {})


def _is_const(e: Expr, value: float | None = None) -> bool:
    return not e[1] and (value is None or e[0] == value)


class Fixed:
    """The window's start tree, as constant expressions (the same interface as :class:`Copy`)."""

    def __init__(self, start: np.ndarray, root: int) -> None:
        self.parent = np.asarray(start, dtype=np.int64)
        self.root = root
        self.zi = ancestor_matrix(self.parent)
        self.depth0 = depths(self.parent)

    def arc(self, p: int, v: int) -> Expr:
        return _ONE if int(self.parent[v]) == p else _ZERO

    def anc(self, u: int, v: int) -> Expr:
        """``[u is a strict ancestor of v]`` (``u != v``)."""
        return _ONE if self.zi[u, v] else _ZERO

    def ancestors(self, v: int) -> set[int]:
        """The nodes that may be a strict ancestor of ``v`` other than the root."""
        return {int(u) for u in np.flatnonzero(self.zi[:, v]) if u != v and u != self.root}

    def depth(self, v: int) -> Expr:
        return _const(self.depth0[v])

    def stays(self, v: int) -> Expr:
        return _ONE

    def fixed(self, v: int) -> bool:
        return True


class Copy(Fixed):
    """Phase ``j``'s copy of the anchor formulation relative to the start tree: expressions on its keys."""

    def __init__(self, j: int, red: Reductions, start: np.ndarray, root: int, dist0: np.ndarray) -> None:
        super().__init__(start, root)
        self.j = j
        self.red = red
        self.dist0 = dist0
        self._parents = {v: set(red.parents[v]) for v in red.movable}

    def key(self, name: str, index: Any) -> Key:
        return (f"{name}#{self.j}", index)

    def fixed(self, v: int) -> bool:
        """``v`` keeps its start root path in every tree of this copy (forced by the presolve)."""
        return bool(self.red.forced[v])

    def candidate_parents(self, v: int) -> list[int]:
        return [int(self.parent[v])] if self.fixed(v) else list(self.red.parents[v])

    def arc(self, p: int, v: int) -> Expr:
        if self.fixed(v):
            return super().arc(p, v)
        return (0.0, {self.key("parent", (p, v)): 1.0}) if p in self._parents[v] else _ZERO

    def stays(self, v: int) -> Expr:
        """``[v is non-moving relative to the start tree]``."""
        return _ONE if self.fixed(v) else (0.0, {self.key("nonmoving", v): 1.0})

    def anc(self, u: int, v: int) -> Expr:
        """``Z[u, v] = [u is a strict ancestor of v in G_j]``: non-moving ancestors through the anchor, moving ones."""
        if self.fixed(v):
            return super().anc(u, v)
        terms: dict[Key, float] = {}
        if self.zi[u, v]:  # v stays: its start ancestors
            terms[self.key("nonmoving", v)] = 1.0
        for w in self.red.anchors[v]:
            if self.zi[u, w]:  # anchored at w: w and its start ancestors
                terms[self.key("anchor", (v, w))] = 1.0
        if u in self.red.moving_ancestors[v]:
            terms[self.key("anc", (u, v))] = 1.0
        return (0.0, terms)

    def ancestors(self, v: int) -> set[int]:
        if self.fixed(v):
            return super().ancestors(v)
        out = set(self.red.moving_ancestors[v])
        for w in [v, *self.red.anchors[v]]:
            out |= {int(u) for u in np.flatnonzero(self.zi[:, w]) if u != v and u != self.root}
        return out

    def depth(self, v: int) -> Expr:
        """``depth_j(v)``: ``v``'s start depth if it stays, else its anchor's plus its level."""
        if self.fixed(v):
            return super().depth(v)
        terms = {self.key("nonmoving", v): float(self.depth0[v]), self.key("level", v): 1.0}
        for w in self.red.anchors[v]:
            terms[self.key("anchor", (v, w))] = float(self.depth0[w])
        return (0.0, terms)

    def moves_from_start(self, v: int) -> Expr:
        """``m(v)`` from the start tree to ``G_j`` (eq. 5 made linear, as the team-budget row)."""
        if self.fixed(v):
            return _ZERO
        terms = {self.key("level", v): 1.0, self.key("nonmoving", v): 2.0}
        for w in self.red.anchors[v]:
            terms[self.key("anchor", (v, w))] = float(self.dist0[v, w])
        return (-2.0, terms)


def _plus(*parts: tuple[float, Expr]) -> Expr:
    const = 0.0
    terms: dict[Key, float] = {}
    for scale, (c, t) in parts:
        const += scale * c
        for k, x in t.items():
            terms[k] = terms.get(k, 0.0) + scale * x
    return (const, {k: x for k, x in terms.items() if x != 0.0})


def couple(prev: Fixed, cur: Copy, n: int) -> tuple[list[tuple[str, list[Any]]], list[Rows], dict[int, Expr]]:
    """The ``stay`` and ``common`` variables and rows of the move ``prev -> cur``, and each robot's movement.

    Returns ``(components, rows, movement)``: the continuous components to add (name,
    index), their rows, and ``m_j(v)`` as a linear form for every robot that may move
    (the others move 0).
    """
    j, root = cur.j, cur.root
    stay: dict[int, Expr] = {root: _ONE}
    stay_index: list[int] = []
    for v in range(n):
        if v == root:
            continue
        if prev.fixed(v) and cur.fixed(v):
            stay[v] = _ONE  # the start's root path in both trees
        else:
            stay[v] = (0.0, {(f"stay#{j}", v): 1.0})
            stay_index.append(v)
    stay_rows = Rows(f"stay_def#{j}")
    for v in stay_index:
        s = stay[v]
        for p in cur.candidate_parents(v):
            now, before = cur.arc(p, v), prev.arc(p, v)
            # stay[v] <= 1 - x_j[p, v] + x_{j-1}[p, v]
            e = _plus((1.0, s), (1.0, now), (-1.0, before))
            if not _is_const(e) or e[0] > 1.0:
                stay_rows.le(e[0], e[1], 1.0)
            if not _is_const(stay[p], 1.0):
                # stay[v] <= stay[p] + 1 - x_j[p, v]
                e = _plus((1.0, s), (-1.0, stay[p]), (1.0, now))
                stay_rows.le(e[0], e[1], 1.0)
    common_index: list[tuple[int, int]] = []
    common_rows = Rows(f"common_def#{j}")
    movement: dict[int, Expr] = {}
    for v in range(n):
        if v == root or _is_const(stay[v], 1.0):
            continue
        total: list[tuple[float, Expr]] = [(1.0, prev.depth(v)), (1.0, cur.depth(v)), (1.0, _const(-2.0))]
        for u in sorted(prev.ancestors(v) & cur.ancestors(v)):
            parts = [prev.anc(u, v), cur.anc(u, v), stay[u]]
            if any(_is_const(e, 0.0) for e in parts):
                continue
            if all(_is_const(e, 1.0) for e in parts):
                total.append((-2.0, _ONE))
                continue
            key = (f"common#{j}", (u, v))
            common_index.append((u, v))
            for e in parts:
                if not _is_const(e):
                    common_rows.le(-e[0], {key: 1.0, **{k: -x for k, x in e[1].items()}})
            total.append((-2.0, (0.0, {key: 1.0})))
        movement[v] = _plus(*total)
    comps = [(f"stay#{j}", stay_index), (f"common#{j}", common_index)]
    return comps, [stay_rows, common_rows], movement


def sequence_values(prev_parent: np.ndarray, parent: np.ndarray, j: int, root: int) -> dict[Key, float]:
    """The true ``stay`` and ``common`` values of the move ``prev_parent -> parent`` (for a MIP start)."""
    n = len(parent)
    za, zb = ancestor_matrix(prev_parent), ancestor_matrix(parent)
    same = np.zeros(n, dtype=bool)
    same[root] = True
    order = np.argsort(depths(parent), kind="stable")
    for v in order.tolist():
        if v != root:
            p = int(parent[v])
            same[v] = int(prev_parent[v]) == p and same[p]
    out: dict[Key, float] = {}
    for v in range(n):
        if v != root:
            out[(f"stay#{j}", v)] = float(same[v])
        for u in range(n):
            if u != v and u != root:
                out[(f"common#{j}", (u, v))] = float(same[u] and za[u, v] and zb[u, v])
    return out
