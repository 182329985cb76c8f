"""Rows for the limits of ``PROBLEM.md`` section 9, shared by every formulation.

Both formulations have the same variables for what the limits need: the parent
arcs ``parent[u, v]`` of the movable nodes, ``nonmoving[v]``, the one-hot
``anchor[v, w]`` and ``level[v]`` (the depth of ``v`` below its anchor in
``Gf``; at least that depth in the ``ancestor`` formulation, exactly it in
``anchor``).  So the rows are written once:

- **team budget**: ``sum_v m(v) <= H`` with eq. 5 made linear,
  ``m(v) = sum_w d_Gi(v, w) anchor[v, w] + level[v] - 2 (1 - nonmoving[v])``
  (0 for a node that stays: no anchor, level 0).  Where ``level`` may exceed
  the depth, ``level = depth`` is still feasible, so the row removes exactly
  the trees that break the budget.
- **degree limits**: ``sum_c parent[v, c] <= deg_max(v) - fixed(v)``, the
  candidate children arcs of ``v`` against what is left after the arcs every
  candidate tree has (:attr:`~.presolve.Reductions.fixed_degree`: the parent
  arc unless ``v`` is the root, and the arcs of forced children).

Nodes that the presolve forced to stay move 0 and have no variables.  A degree
row without variables whose fixed part already breaks the limit is kept as a
trivially infeasible row, so the model stays honest for any solver (Pyomo's
compilers report it as ``InfeasibleConstraintException``).

References
----------
.. [1] ``PROBLEM.md`` section 9; Navaravong et al., eq. 5.
"""

from __future__ import annotations

from collections import defaultdict

import pyomo.environ as pyo
from pyomo.core.expr.numeric_expr import LinearExpression

from ...core.instance import Instance
from .presolve import Reductions

__all__ = ["add_limit_rows"]


def add_limit_rows(model: pyo.ConcreteModel, instance: Instance, red: Reductions) -> None:
    """Add ``team_budget`` and ``max_degree[v]`` rows for the instance's limits (none without limits)."""
    movable = red.movable
    team = instance.max_total_hops
    dist = instance.gi_distances
    most = sum(max(red.level_cap[v, w] + int(dist[v, w]) - 2 for w in red.anchors[v]) for v in movable)
    if team is not None and most > team:  # else no candidate tree can break the budget
        coefs: list[float] = []
        variables: list[pyo.Var] = []
        for v in movable:
            for w in red.anchors[v]:
                coefs.append(float(dist[v, w]))
                variables.append(model.anchor[v, w])
            coefs += [1.0, 2.0]
            variables += [model.level[v], model.nonmoving[v]]
        body = LinearExpression(constant=-2.0 * len(movable), linear_coefs=coefs, linear_vars=variables)
        model.team_budget = pyo.Constraint(expr=(None, body, float(team)))
    if not instance.has_degree_limits:
        return
    children: dict[int, list[int]] = defaultdict(list)
    for c in movable:
        for u in red.parents[c]:
            children[u].append(c)
    caps = instance.degree_caps()
    rows: dict[int, tuple[LinearExpression, float]] = {}
    for v, limit in enumerate(instance.max_degree):
        if limit is None:
            continue
        room = float(caps[v] - red.fixed_degree[v])
        kids = children.get(v, [])
        if len(kids) <= room:
            continue  # the limit cannot bind
        body = LinearExpression(
            constant=0.0, linear_coefs=[1.0] * len(kids), linear_vars=[model.parent[v, c] for c in kids]
        )
        rows[v] = (body, room)
    if rows:
        model.max_degree = pyo.Constraint(sorted(rows), rule=lambda _, v: (None, rows[v][0], rows[v][1]))
