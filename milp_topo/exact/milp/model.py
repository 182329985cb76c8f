"""The exact MILP of the rooted constrained problem, built with Pyomo, solved by HiGHS.

:func:`build_model` only builds (a user may add constraints and solve it with any
Pyomo solver); :func:`~.highs.solve_model` compiles it and hands it to HiGHS;
:func:`~.method.solve_milp` does both and returns a raw result for the solution
layer.  The formulation is written out symbol by
symbol in ``models/rooted_milp.md``.

References
----------
.. [1] Navaravong et al., eq. 6 (the rooted problem), eq. 5 (movement).
.. [2] ``PROBLEM.md`` section 4 (facts 2, 4 and 5 are used by the model).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pyomo.environ as pyo

from ...core.bounds.gomory_hu import gomory_hu_of
from ...core.contract.result import NEVER, Deadline, RawResult, Termination
from ...core.instance.instance import Instance
from ...core.tree.evaluate import evaluate
from ...errors import OptionError
from .formulations import DEFAULT_FORMULATION, FORMULATIONS, checked_start
from .presolve import Reductions, reduce
from .settings import MilpSettings

if TYPE_CHECKING:
    from .highs import HighsResult

__all__ = ["build_model", "model_tree", "set_start", "solve_built", "solution_from_model"]


def build_model(
    instance: Instance,
    root: int | None = None,
    *,
    formulation: str = DEFAULT_FORMULATION,
    presolve: bool = True,
    gomory_hu_cut: bool = True,
    start: np.ndarray | None = None,
    normalize: bool = False,
    reductions: Reductions | None = None,
    fixed_parents: Mapping[int, int] | None = None,
) -> pyo.ConcreteModel:
    """Build the MILP for ``instance`` rooted at node index ``root``; never solves.

    Parameters
    ----------
    instance : Instance
    root : int, optional
        Root index (default: the instance's root).
    formulation : str
        A key of :data:`~.formulations.FORMULATIONS` (default
        :data:`~.formulations.DEFAULT_FORMULATION`, ``"anchor"``; see
        ``models/milp_formulations.md`` and ``models/rooted_milp.md``).
    presolve : bool
        Apply the budget reductions of :mod:`milp_topo.exact.milp.presolve` before building.
    gomory_hu_cut : bool
        Add ``traffic >= GH`` (PROBLEM.md fact 2) as a constraint.
    start : numpy.ndarray, optional
        A feasible parent array to load as the variables' initial values
        (default: the initial tree when it meets every limit; with degree
        limits it may not, and then no start is loaded).
    normalize : bool
        Build on :attr:`Instance.normalized` (flows divided by
        :attr:`Instance.flow_scale`, so the largest requirement is 1): the
        objective is then ``traffic / flow_scale``, and HiGHS's absolute
        tolerances never meet the user's unit.  The method ``milp`` always
        builds this way.  Default ``False``: the objective is in the user's
        units, as a user adding rows of their own expects.
    reductions : Reductions, optional
        Candidate sets already computed by :func:`~.presolve.reduce` for this
        instance and root (with the same ``presolve`` setting).
    fixed_parents : mapping of int to int, optional
        Node index -> the parent index it must keep: the model of that
        restriction (:func:`~.presolve.reduce`; the large-neighbourhood search
        re-solves the other nodes).  A ``start`` must then respect it; without
        one no start is loaded (the initial tree need not respect it).

    Returns
    -------
    pyomo.environ.ConcreteModel
        Components named as in the maths: ``parent[u, v]``, ``nonmoving[v]``,
        ``anchor[v, w]``, ``level[v]``, ``anc[w, v]``, ``sep[w, a, b]``, the
        expression ``traffic``, the objective ``obj`` and, with limits
        (PROBLEM.md section 9), ``team_budget`` and ``max_degree[v]``.
        ``model.reductions`` holds the candidate sets, ``model.instance`` the
        user's instance, ``model.flow_scale`` the unit of ``traffic`` (1.0
        unless ``normalize``): the cost in the user's units is
        ``flow_scale * value(traffic)``.

    Examples
    --------
    >>> from milp_topo import read_instance
    >>> inst = read_instance("instances/paper_example.json")
    >>> m = build_model(inst)
    >>> m.obj.sense == pyo.minimize, m.flow_scale, round(pyo.value(m.traffic), 6)  # the start: Gi
    (True, 1.0, 2.85)
    """
    if formulation not in FORMULATIONS:
        raise OptionError("formulation", f"unknown formulation {formulation!r} (available: {', '.join(FORMULATIONS)})")
    r = instance.root_index() if root is None else int(root)
    data = instance.normalized if normalize else instance
    if reductions is None:
        reductions = reduce(data, r, enabled=presolve, fixed_parents=fixed_parents, deadline=NEVER)
    red = reductions
    cut = None
    if gomory_hu_cut:
        _, cut, _ = gomory_hu_of(instance)
        cut = cut if normalize else cut * instance.flow_scale
    m = FORMULATIONS[formulation].build(data, red, gomory_hu_cut=cut)
    m.formulation = formulation
    m.instance = instance
    m.flow_scale = instance.flow_scale if normalize else 1.0
    if start is not None:
        set_start(m, start)
    elif not fixed_parents and evaluate(instance, instance.initial_parent(r)).feasible:
        set_start(m, instance.initial_parent(r))
    for v, p in (fixed_parents or {}).items():
        g = int(red.initial_parent[v])
        if int(p) != g and not red.forced[v]:
            m.parent[g, int(v)].fix(0)  # the structural Gi arc of a node fixed elsewhere (see reduce)
    return m


def set_start(model: pyo.ConcreteModel, parent: np.ndarray) -> None:
    """Load a feasible tree (parent array) as the model variables' values.

    Raises
    ------
    ValueError
        If the tree breaks a limit, or uses an arc the reductions removed (it
        cannot be feasible).
    """
    ev, arcs = checked_start(model.instance, model.reductions, parent)
    for (u, v), value in arcs.items():
        model.parent[u, v].set_value(value)
    FORMULATIONS[model.formulation].load_start(model, ev)


def model_tree(model: pyo.ConcreteModel) -> np.ndarray:
    """The parent array encoded by the model's current ``parent`` values."""
    red: Reductions = model.reductions
    parent = red.initial_parent.copy()
    for v in red.movable:
        best = max(red.parents[v], key=lambda u: pyo.value(model.parent[u, v]))
        parent[v] = best
    return parent


def solve_built(
    model: pyo.ConcreteModel,
    *,
    deadline: Deadline = NEVER,
    settings: MilpSettings | None = None,
    warm_start: bool = True,
    cutoff: float | None = None,
) -> HighsResult:
    """HiGHS on a built model (:func:`~.highs.solve_model`), with the tree of its incumbent decoded.

    The one way the package solves a Pyomo model of its own: the method's Pyomo
    path, the fewest-hops stage and the search's whole-problem rounds.
    """
    from .highs import solve_model

    res = solve_model(
        model, deadline=deadline, settings=settings or MilpSettings(), warm_start=warm_start, cutoff=cutoff
    )
    return replace(res, tree=model_tree(model)) if res.has_solution else res


def solution_from_model(model: pyo.ConcreteModel, results: Any = None, *, method: str = "user-model"):
    """A checked :class:`~milp_topo.core.contract.solution.Solution` from a model solved by any Pyomo solver.

    The tree is read off the model's ``parent`` values and re-checked by the one
    evaluator against the instance the model was built from, so a constraint the
    user added can never produce an infeasible answer.  The result is never
    called optimal on the solver's word: the user's model may be a restriction of
    the problem and the solver's gap need not be 0.  It is ``optimal`` only when
    the Gomory-Hu bound proves it; the solver's own claim is in ``info``.

    Parameters
    ----------
    model : pyomo.environ.ConcreteModel
        A model from :func:`build_model`, possibly extended, after a solve.
    results : optional
        What the Pyomo solver returned (its termination is recorded in ``info``).
    method : str
        The name reported as the solution's method.

    Examples
    --------
    >>> import pyomo.environ as pyo
    >>> from milp_topo import read_instance, build_model, solution_from_model
    >>> inst = read_instance("instances/paper_example.json")
    >>> m = build_model(inst)
    >>> m.keep_d = pyo.Constraint(expr=m.parent[2, 3] == 0)   # a constraint of the user's own
    >>> sol = solution_from_model(m)    # here: the start values (the initial tree), checked
    >>> sol.status.value, round(sol.objective, 6)
    ('feasible', 2.85)
    """
    from ...core.contract.solution import finalize

    info: dict[str, Any] = {"formulation": getattr(model, "formulation", None)}
    if results is not None:
        solver = getattr(results, "solver", None)
        condition = getattr(solver, "termination_condition", None) or getattr(results, "termination_condition", None)
        info["model_termination"] = str(condition)
    raw = RawResult(model_tree(model), Termination.COMPLETED, info=info)
    return finalize(model.instance, raw, method=method)
