"""The MILP formulations, one object each in one table: how to build it, load a start, estimate its size.

Adding a formulation is one entry in :data:`FORMULATIONS` (and the registry's
``choices`` of option ``formulation``, which a test keeps equal to this table's
keys).  Every builder must expose ``parent[u, v]`` over the reductions'
candidate arcs (read back by :func:`~.model.model_tree`, loaded by
:func:`~.model.set_start`) and the expression ``traffic``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...core.tree.evaluate import evaluate
from ...errors import OptionError
from .presolve import Reductions

__all__ = ["Formulation", "FORMULATIONS", "DEFAULT_FORMULATION", "checked_start"]

# Measured by ``benchmarks/bench_milp.py --fit`` (anchor, paper instances, h_max 10;
# numbers in models/milp_formulations.md): the anchor model has about 5 nonzeros per row.
NONZEROS_PER_ROW = 5.0


@dataclass(frozen=True)
class Formulation:
    """One MILP formulation.

    Attributes
    ----------
    name : str
    build : callable
        ``build(instance, reductions, *, gomory_hu_cut: float | None) -> ConcreteModel``; never solves.
    load_start : callable
        ``load_start(model, evaluation)``: every variable but the parent arcs
        (which :func:`~.model.set_start` loads) from an evaluated feasible tree.
    estimate_size : callable
        ``estimate_size(reductions) -> (rows, nonzeros)``: quick upper estimates
        from the candidate sets alone, before building.
    heuristic_start : bool
        Whether method ``milp`` starts HiGHS from the heuristic tree by default
        under a time limit (else from the initial tree).
    assemble : callable, optional
        ``assemble(instance, reductions, *, gomory_hu_cut) -> Assembly``: the same
        model as ``build``, as plain rows (:mod:`.rows`), which method ``milp``
        hands to HiGHS without Pyomo (:mod:`.direct`).  ``None``: the method builds
        with ``build``.
    start_values : callable, optional
        With ``assemble``: ``start_values(reductions, evaluation, index) -> {key:
        value}``, every variable but the parent arcs at an evaluated tree.
    """

    name: str
    build: Callable[..., Any]
    load_start: Callable[[Any, Any], None]
    estimate_size: Callable[[Reductions], tuple[int, int]]
    heuristic_start: bool
    assemble: Callable[..., Any] | None = None
    start_values: Callable[..., dict[Any, float]] | None = None


def checked_start(instance: Any, red: Reductions, parent: Any) -> tuple[Any, dict[tuple[int, int], int]]:
    """A start tree checked against ``red``: its evaluation and every candidate arc's value (1 on the tree).

    What every formulation's start shares (:func:`~.model.set_start` for Pyomo models,
    :func:`~.direct.build_direct` for the direct form).

    Raises
    ------
    OptionError
        Naming the option ``start``: the tree has another root, breaks a limit, or
        uses an arc the reductions removed (it cannot be feasible).
    """
    ev = evaluate(instance, np.asarray(parent, dtype=np.int64))
    if ev.root_index != red.root:
        raise OptionError("start", f"the start tree is rooted at index {ev.root_index}, the model at {red.root}")
    if not ev.feasible:
        raise OptionError("start", "the start tree is infeasible: " + "; ".join(x.describe() for x in ev.violations))
    arcs: dict[tuple[int, int], int] = {}
    for v in red.movable:
        p = int(ev.parent[v])
        if p not in red.parents[v]:
            raise OptionError("start", f"the start tree uses the arc {p} -> {v}, which the reductions exclude")
        for u in red.parents[v]:
            arcs[(u, v)] = 1 if u == p else 0
    return ev, arcs


def anchor_size(red: Reductions) -> tuple[int, int]:
    """A quick upper estimate of the anchor model's rows (moving-ancestor and separation rows) and nonzeros."""
    mp = red.moving_parents
    q = red.moving_ancestors
    anc_rows = sum(2 * len(q[v]) * (len(mp[v]) + 1) for v in red.movable)
    k = len(red.movable)
    reach = sum(len(q[v]) for v in red.movable) / max(k, 1)
    sep_rows = k * (k - 1) * (reach + len(red.forced) ** 0.5)
    rows = int(anc_rows + sep_rows)
    return rows, int(NONZEROS_PER_ROW * rows)


def ancestor_size(red: Reductions) -> tuple[int, int]:
    """A quick upper estimate of the ancestor model's rows (ancestor and separation rows) and nonzeros."""
    movable = red.movable
    k = len(movable)
    P = red.parents
    C = red.ancestors
    anc_rows = sum(2 * len(P[v]) * len(C[v]) for v in movable)
    n = len(red.forced)
    support = sum(len(C[v]) for v in movable) / max(k, 1) * 2 + 2
    sep_rows = int(n * (n - 1) / 2 * support * 2)
    rows = anc_rows + sep_rows
    return rows, int(NONZEROS_PER_ROW * rows)


def _lazy(module: str, name: str) -> Callable[..., Any]:
    """``module.name``, imported at the first call: the table costs no Pyomo import (a proof by bound needs none)."""

    def call(*args: Any, **kwargs: Any) -> Any:
        return getattr(importlib.import_module(f"{__package__}.{module}"), name)(*args, **kwargs)

    call.__name__ = call.__qualname__ = name
    call.__doc__ = f"``{module}.{name}``, loaded on first use."
    return call


#: The MILP formulations by name (``models/milp_formulations.md``).
FORMULATIONS: dict[str, Formulation] = {
    "anchor": Formulation(
        "anchor",
        _lazy("anchor", "build_anchor_model"),
        _lazy("anchor", "load_anchor_start"),
        anchor_size,
        heuristic_start=True,
        assemble=_lazy("anchor", "assemble_anchor"),
        start_values=_lazy("anchor", "anchor_start_values"),
    ),
    # the first formulation: always the initial tree as start (its behaviour as first measured)
    "ancestor": Formulation(
        "ancestor",
        _lazy("ancestor", "build_ancestor_model"),
        _lazy("ancestor", "load_ancestor_start"),
        ancestor_size,
        heuristic_start=False,
    ),
}
#: The formulation of method ``milp`` and of :func:`~milp_topo.exact.milp.model.build_model` by default.
DEFAULT_FORMULATION = "anchor"
