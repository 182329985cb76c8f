"""Degree limits where the LP feels them: placement variables per anchor and depth, and their room.

The degree rows of :mod:`~milp_topo.exact.milp.limits` bound each node's parent arcs.  In the LP
relaxation of the anchor model they hardly bind the *depths*: a moving node's level
is a continuous count of fractional moving ancestors, so the LP hangs every robot
about one level below a fractional mixture of anchors, much closer than any tree
whose robots hold a few links can.  The rows here count the robots per anchor and
depth, as the counting argument does:

- ``place[v, w, l]`` (continuous in ``[0, 1]``): ``v`` moves, its anchor is ``w`` and
  it hangs ``l`` levels below ``w`` (``1 <= l <= L(v, w)``), tied to the model by
  ``sum_l place[v, w, l] = anchor[v, w]`` and ``level[v] = sum_{w, l} l place[v, w, l]``
  (``place_def``), and ``place[v, w, 1] <= parent[w, v]`` (level 1 below ``w``: a
  child of ``w``);
- ``depth_room[w]``: the moving robots at level 1 below ``w`` and the staying
  robots whose ``Gi`` parent is ``w`` are all children of ``w``:
  ``sum_v place[v, w, 1] + sum_{c: pi(c) = w} nonmoving[c] <= room(w)``, with
  ``room(w) = deg_max(w) - fixed_degree(w)`` (its parent arc and its forced
  children), times ``nonmoving[w]`` when ``w`` may move (a moving ``w`` anchors no
  one, and its ``Gi`` children move with it);
- ``depth_branch[w, l]``: every robot at level ``l + 1`` below ``w`` is the child of a
  moving robot at level ``l`` below ``w``, which has a parent and so at most
  ``deg_max(u) - 1`` children:
  ``sum_v place[v, w, l + 1] <= sum_u (deg_max(u) - 1) place[u, w, l]``.

Proof of validity: at a feasible tree, set ``place`` to the tree's own placements
(1 on ``v``'s anchor and depth, 0 elsewhere).  In the anchor model ``level[v]`` is
``v``'s depth below its anchor and ``anchor`` its anchor, so ``place_def`` holds; the
depth is at most ``L(v, w)`` by eq. 5 (the budget row).  The three counts hold by the
reasons above (``models/degree_limits.md`` section 3 writes them out).  So every tree
is still a point of the model, with the same objective (``place`` is not in it):
the rows remove only fractional points.

Measured (``models/degree_limits.md``): the root LP of uniform traffic n = 20, d = 3,
h_max 10 rises from 266.8 to 303.3 (the best tree known: 345.7); at h_max 3 HiGHS
proves n = 20 and n = 30 in 0.5-2 s where it took 6-13 s without them.

Only with degree limits: without them the model is unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from ...core.instance.instance import Instance
from .presolve import Reductions
from .rows import Assembly, Key, Rows

__all__ = ["ROOT_LP_OPTIONS", "add_degree_rows", "has_placement_rows", "place_start_values", "root_lp_options"]

#: HiGHS's options for a model with the placement rows, its root LP by the interior point
#: method (IPX, ``mip_lp_solver``: the first LP of the root only; the cut rounds and the
#: nodes re-solve by the dual simplex from the basis it crosses over to).  The rows make
#: the root LP degenerate for the dual simplex: uniform traffic n = 50, d = 4, h_max 10,
#: 38.7k rows, the LP alone 16.3 s by the dual simplex (10110 iterations), 7.3-12.3 s by
#: IPX (38-40 iterations), 0.8 s without the rows, whose LP is 6.3 points of gap weaker
#: (8.76% against 2.50% below the incumbent); inside HiGHS at a 60 s limit the root bound
#: arrived at 15.5 s instead of 39.7 s (``models/degree_limits.md`` section 6).
ROOT_LP_OPTIONS: Mapping[str, Any] = MappingProxyType({"mip_lp_solver": "ipm"})


def has_placement_rows(instance: Instance, red: Reductions) -> bool:
    """Whether :func:`add_degree_rows` adds anything: degree limits and a robot that may move."""
    return bool(instance.has_degree_limits and red.movable)


def root_lp_options(instance: Instance, red: Reductions) -> dict[str, Any]:
    """:data:`ROOT_LP_OPTIONS` for a model with the placement rows, else none (the model is unchanged)."""
    return dict(ROOT_LP_OPTIONS) if has_placement_rows(instance, red) else {}


def add_degree_rows(asm: Assembly, instance: Instance, red: Reductions) -> None:
    """Add ``place`` and the rows ``place_def``, ``depth_room``, ``depth_branch`` (nothing without degree limits)."""
    if not has_placement_rows(instance, red):
        return
    caps = instance.degree_caps()
    movable = red.movable
    A, cap = red.anchors, red.level_cap
    index = [(v, w, lv) for v in movable for w in A[v] for lv in range(1, cap[v, w] + 1)]
    asm.var("place", index)
    link = Rows("place_def")
    for v in movable:
        terms: dict[Key, float] = {("level", v): 1.0}
        for w in A[v]:
            for lv in range(1, cap[v, w] + 1):
                terms[("place", (v, w, lv))] = -float(lv)
        link.eq(0.0, terms)
        for w in A[v]:
            one = {("anchor", (v, w)): 1.0, **{("place", (v, w, lv)): -1.0 for lv in range(1, cap[v, w] + 1)}}
            link.eq(0.0, one)  # (no level left below w, unreduced sets: anchor[v, w] = 0, as the budget row says)
            if cap[v, w] >= 1:
                link.le(0.0, {("place", (v, w, 1)): 1.0, ("parent", (w, v)): -1.0})
    asm.rows.append(link)

    at: dict[int, dict[int, list[int]]] = {}  # anchor -> level -> the nodes that may be there
    for v, w, lv in index:
        at.setdefault(w, {}).setdefault(lv, []).append(v)
    is_mov = ~red.forced
    staying_children: dict[int, list[int]] = {}
    for c in movable:
        staying_children.setdefault(int(red.initial_parent[c]), []).append(c)
    room_rows, branch_rows = Rows("depth_room"), Rows("depth_branch")
    room_rows.index, branch_rows.index = [], []
    for w in sorted(at):
        levels = at[w]
        if instance.max_degree[w] is not None:
            room = float(caps[w] - red.fixed_degree[w])
            terms = {("place", (v, w, 1)): 1.0 for v in levels.get(1, [])}
            for c in staying_children.get(w, []):
                terms[("nonmoving", c)] = 1.0
            if is_mov[w]:
                terms[("nonmoving", w)] = -room
                room_rows.le(0.0, terms)
            else:
                room_rows.le(0.0, terms, room)
            room_rows.index.append(w)
        for lv in sorted(levels):
            deeper = levels.get(lv + 1)
            if not deeper:
                continue
            terms = {("place", (v, w, lv + 1)): 1.0 for v in deeper}
            for u in levels[lv]:
                terms[("place", (u, w, lv))] = terms.get(("place", (u, w, lv)), 0.0) - float(caps[u] - 1)
            branch_rows.le(0.0, terms)
            branch_rows.index.append((w, lv))
    asm.rows += [g for g in (room_rows, branch_rows) if len(g)]


def place_start_values(red: Reductions, ev: Any, depth: np.ndarray, index: list[Any]) -> dict[Key, float]:
    """``place`` at the evaluated tree ``ev`` (its own placements 1, every other 0), on keys."""
    values: dict[Key, float] = {}
    for v, w, lv in index:
        here = (not ev.nonmoving[v]) and int(ev.anchor[v]) == w and int(depth[v] - depth[w]) == lv
        values[("place", (v, w, lv))] = 1.0 if here else 0.0
    return values
