"""The second MILP stage: among the trees of optimal traffic, the one with the fewest hops.

``PROBLEM.md`` section 10 prefers, among the trees of least traffic (equal within
relative :data:`~milp_topo.core.tolerances.SAME_TRAFFIC_RTOL`), the one with the fewest
total hops ``sum_v m(v)``.
Given the optimum ``T*`` (from any exact method), this stage builds the same model
as the method ``milp`` (on the normalised instance, in the settings' formulation),
replaces its objective by the total movement and adds the row ``traffic <= T* (1 +
SAME_TRAFFIC_RTOL)``, then solves it with HiGHS (with the settings' threads, log,
HiGHS options and memory allowance).  Three things make it cost about what the
first stage costs (``models/milp_formulations.md``, "Fewest hops"):

- *pruning by the proven traffic*: before building, :func:`~.prune.prune` drops every
  placement no feasible tree of traffic at most ``T* (1 + SAME_TRAFFIC_RTOL)`` can
  use, with the package's placement bounds (every such tree keeps all its
  placements, so the optimum is unchanged); where the bound proved ``T*``, little but
  the optimal trees' placements is left (uniform n = 200, h_max 10: 241 of 3850
  anchor pairs, 9 000 rows instead of 850 000).  Skipped with ``shortcut`` or
  ``prune`` off (the MILP alone);
- *no Pyomo*: a formulation that assembles its rows is built as HiGHS's matrix
  (:mod:`.fewest_hops_direct`); the others go through :func:`~.model.build_model`;
- *the start*: the caller's tree (method ``milp`` hands in the cost-neutral pass's,
  :func:`~milp_topo.core.tree.neutral.undo_neutral_moves`) is HiGHS's MIP start and
  the answer kept when time runs out.

The movement is linear in the model's variables (eq. 5 with fact 4, as the team
budget row of :mod:`milp_topo.exact.milp.limits` writes it): for a movable ``v``,
``m(v) = sum_w d_Gi(v, w) anchor[v, w] + level[v] - 2 (1 - nonmoving[v])``, and 0 for
a node the presolve forced to stay.  In the ``anchor`` formulation ``level`` is the
depth below the anchor; in ``ancestor`` it is at least that, and the minimisation
pushes it down to it, so the optimum is exact in both.

HiGHS checks the traffic row to its absolute feasibility tolerance, which could
let in a tree a little dearer than ``T* (1 + SAME_TRAFFIC_RTOL)``: the tree found is
priced by the one evaluator, and one that fails is cut off (a no-good row on its
parent arcs) and the model solved again.

References
----------
.. [1] ``PROBLEM.md`` section 10 ("moves that gain nothing"), section 3 (eq. 5)
   and section 4, fact 4.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ...core.contract.result import Deadline, TimeUp
from ...core.instance.instance import Instance
from ...core.tolerances import SAME_TRAFFIC_RTOL
from ...core.tree.evaluate import evaluate
from ...errors import MilpTopoError, OptionError, SolverBug
from .estimate import misfit
from .fewest_hops_direct import hops_form
from .formulations import FORMULATIONS
from .hops_bound import least_hops
from .presolve import Reductions, reduce
from .prune import PRUNE_RTOL, prune_keeping_bounds
from .settings import MilpSettings

if TYPE_CHECKING:
    import pyomo.environ as pyo

__all__ = ["NoTreeAtOptimum", "FewestHops", "fewest_hops", "fewest_hops_stage", "hops_expression"]

# At most this many trees cut off for a traffic above the tolerance before giving up.
_MAX_CUTS = 20


@dataclass(frozen=True, eq=False)
class FewestHops:
    """What the second stage found.

    Attributes
    ----------
    parent : numpy.ndarray
        A tree of optimal traffic (relative ``SAME_TRAFFIC_RTOL``), checked by the evaluator.
    proven : bool
        True when HiGHS proved that no tree of optimal traffic has fewer hops.
    total_hops : int
        Its total movement ``sum m(v)``.
    hops_bound : float or None
        HiGHS's lower bound on the fewest hops (equal to :attr:`total_hops` when proven).
    termination : str
        HiGHS's last model status (``"Optimal"``, ``"Time limit reached"``, ...) or a
        shortcut (``"fixed"``: every node must stay).
    seconds : float
        Wall time of the stage (model build included).
    info : dict
        ``model_size``, ``cuts`` (trees cut off for a traffic above the tolerance).
    """

    parent: np.ndarray
    proven: bool
    total_hops: int
    hops_bound: float | None
    termination: str
    seconds: float
    info: dict[str, Any] = field(default_factory=dict)


def hops_expression(model: pyo.ConcreteModel) -> Any:
    """The team's total movement ``sum_v m(v)`` (eq. 5) as a linear expression of a built model.

    Works on any model from :func:`~.model.build_model` (both formulations
    have ``anchor[v, w]``, ``level[v]`` and ``nonmoving[v]`` for the movable
    nodes); forced nodes move 0.

    Examples
    --------
    >>> from milp_topo.core.instance.instance import read_instance
    >>> import pyomo.environ as pyo
    >>> from milp_topo.exact.milp.model import build_model
    >>> m = build_model(read_instance("instances/paper_example.json"))
    >>> pyo.value(hops_expression(m))  # the start: the initial tree
    0.0
    """
    from pyomo.core.expr.numeric_expr import LinearExpression  # (the return type: Pyomo's)

    const, terms = hops_form(model.reductions, model.instance.gi_distances)
    keys = list(terms)
    return LinearExpression(
        constant=const,
        linear_coefs=[terms[k] for k in keys],
        linear_vars=[getattr(model, name)[index] for name, index in keys],
    )


def fewest_hops(
    instance: Instance,
    root: int,
    optimum: float,
    *,
    deadline: Deadline,
    start: np.ndarray | None = None,
    settings: MilpSettings | None = None,
) -> np.ndarray:
    """Among the feasible trees of traffic at most ``optimum (1 + SAME_TRAFFIC_RTOL)``, one with the fewest hops.

    Exact when the deadline lets HiGHS finish; :func:`fewest_hops_stage` says
    whether it did, with the bound.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    optimum : float
        The optimal traffic for this root, in the instance's units (a proven
        optimum, e.g. ``solve(...).objective`` with status ``optimal``).
    deadline : Deadline
        For the whole stage.
    start : numpy.ndarray, optional
        A feasible tree of that traffic (the first stage's), loaded as HiGHS's
        start and returned if HiGHS finds nothing better in time.
    settings : MilpSettings, optional
        The formulation to build and HiGHS's settings (default: the method ``milp``'s defaults).

    Returns
    -------
    numpy.ndarray
        The tree as a parent array rooted at ``root``.

    Raises
    ------
    OptionError
        If ``optimum`` is not a finite non-negative number, or ``start`` is not a
        feasible tree of that traffic (both are the caller's arguments).
    NoTreeAtOptimum
        If no feasible tree has traffic within the tolerance of ``optimum`` (it is
        below the true optimum), or no tree meets the limits at all.
    TimeUp
        If the deadline passed before any tree was found and no ``start`` was given.

    Examples
    --------
    The paper example with degree limit 2: traffic 2.85 is optimal, and the
    initial tree has it with no move at all.

    >>> from milp_topo.core.instance.instance import read_instance
    >>> inst = read_instance("instances/paper_example.json").with_limits(default_max_degree=2)
    >>> tree = fewest_hops(inst, 0, 2.85, deadline=Deadline.never())
    >>> evaluate(inst, tree).total_hops, round(evaluate(inst, tree).cost, 12)
    (0, 2.85)
    """
    return fewest_hops_stage(instance, root, optimum, deadline=deadline, start=start, settings=settings).parent


def fewest_hops_stage(
    instance: Instance,
    root: int,
    optimum: float,
    *,
    deadline: Deadline,
    start: np.ndarray | None = None,
    settings: MilpSettings | None = None,
) -> FewestHops:
    """:func:`fewest_hops` with what HiGHS proved: whether the tree is proven, the bound, the timing.

    Parameters, errors: as :func:`fewest_hops`.
    """
    settings = settings or MilpSettings()
    t0 = time.perf_counter()
    if not np.isfinite(optimum) or optimum < 0:
        raise OptionError("optimum", f"expected a finite, non-negative traffic, got {optimum!r}")
    limit = optimum * (1.0 + SAME_TRAFFIC_RTOL)
    start_hops = None
    if start is not None:
        start = np.asarray(start, dtype=np.int64)
        ev = evaluate(instance, start)
        if ev.root_index != root or not ev.feasible or ev.cost > limit:
            raise OptionError(
                "start",
                f"expected a feasible tree rooted at index {root} of traffic at most {limit!r}, got {ev.cost!r}",
            )
        start_hops = ev.total_hops
    info: dict[str, Any] = {"cuts": 0, "stage_seconds": {}}
    clock = [time.perf_counter()]

    def lap(name: str) -> None:
        now = time.perf_counter()
        info["stage_seconds"][name] = info["stage_seconds"].get(name, 0.0) + now - clock[0]
        clock[0] = now

    def stopped(status: str, bound: float | None = None) -> FewestHops:
        """The start, unproven (the time ran out or no model fits), or TimeUp without one."""
        if start is None:
            raise TimeUp
        return FewestHops(start, False, int(start_hops), bound, status, time.perf_counter() - t0, info)

    try:
        red = reduce(instance.normalized, root, enabled=settings.presolve, deadline=deadline)
    except TimeUp:
        return stopped("presolve stopped by the time limit")
    lap("presolve")
    if red.infeasible is not None:
        raise NoTreeAtOptimum(f"fewest hops: no tree meets the limits: {red.infeasible}")
    if red.movable and settings.prune and settings.shortcut:
        # Every tree of traffic <= limit keeps its placements (prune's guarantee), so the
        # model below has the same optimum; the MILP alone (shortcut=False) skips this.
        norm_limit = limit / instance.flow_scale
        try:
            red, bounds = prune_keeping_bounds(red, instance.normalized, norm_limit, deadline=deadline)
        except TimeUp:
            return stopped("pruning stopped by the time limit")
        info["prune"] = {k: int(v) for k, v in red.stats.items() if k.startswith("prune")}
        lap("prune")
        if bounds is not None and red.movable and not deadline.expired():
            # prune keeps every tree of traffic <= norm_limit (1 + PRUNE_RTOL): the bound's threshold
            hops_lb, must_move = least_hops(bounds, red, norm_limit * (1.0 + PRUNE_RTOL), deadline=deadline)
            info["hops_lower_bound"], info["must_move"] = hops_lb, must_move
            lap("hops_bound")
            if start_hops is not None and hops_lb >= start_hops:
                return FewestHops(
                    start, True, int(start_hops), float(start_hops), "hops bound", time.perf_counter() - t0, info
                )
    if not red.movable:
        ev = evaluate(instance, red.initial_parent)
        if not ev.feasible or ev.cost > limit:
            if "prune_rounds" in red.stats:  # the pruning left nothing within the limit but the initial tree
                raise NoTreeAtOptimum(
                    f"fewest hops: no feasible tree has traffic within {SAME_TRAFFIC_RTOL} of {optimum!r}"
                )
            raise NoTreeAtOptimum(
                f"fewest hops: {optimum!r} is below the traffic of the only candidate tree, {ev.cost!r}"
            )
        return FewestHops(red.initial_parent, True, 0, 0.0, "fixed", time.perf_counter() - t0, info)

    why = misfit(red, settings.formulation, deadline, settings.memory_limit)
    if why is not None:  # a model that would not fit is never built: the first stage's tree stays
        return stopped(f"model not built: {why.reason}")
    model = _model(instance, red, settings, limit, start)
    info["model_size"] = model.size()
    lap("build")

    while True:
        # The bridge re-solves when HiGHS's vector contradicts its objective (exact/milp/highs.py).
        res = model.solve(deadline=deadline, settings=settings)
        lap("highs")
        if res.tree is not None:
            tree = res.tree
            ev = evaluate(instance, tree)
            if not ev.feasible:
                raise SolverBug("the fewest-hops model returned an infeasible tree")
            if ev.cost > limit:
                # Let in by HiGHS's absolute feasibility tolerance: cut this tree off and go on.
                if info["cuts"] >= _MAX_CUTS or deadline.expired():
                    break
                info["cuts"] += 1
                model.exclude(tree)
                continue
            if res.proven:
                return FewestHops(
                    tree, True, ev.total_hops, float(ev.total_hops), res.status, time.perf_counter() - t0, info
                )
            if start_hops is None or ev.total_hops <= start_hops:
                return FewestHops(tree, False, ev.total_hops, res.bound, res.status, time.perf_counter() - t0, info)
        elif res.infeasible and info["cuts"] == 0:
            raise NoTreeAtOptimum(
                f"fewest hops: no feasible tree has traffic within {SAME_TRAFFIC_RTOL} of {optimum!r}"
            )
        break
    return stopped(res.status, res.bound)


class NoTreeAtOptimum(MilpTopoError):
    """No feasible tree has the traffic the fewest-hops stage was given (it is below the optimum)."""


def _model(instance: Instance, red: Reductions, settings: MilpSettings, limit: float, start: np.ndarray | None) -> Any:
    """The fewest-hops model on ``red``: straight to HiGHS's matrix when the formulation assembles its rows, else Pyomo.

    Either has ``solve(deadline=, settings=)``, ``exclude(tree)`` and ``size()``.
    """
    norm_limit = limit / instance.flow_scale
    if FORMULATIONS[settings.formulation].assemble is not None:
        from .fewest_hops_direct import build_hops_model

        return build_hops_model(
            instance.normalized, red, formulation=settings.formulation, limit=norm_limit, start=start
        )
    return _PyomoHops(instance, red, settings, norm_limit, start)


class _PyomoHops:
    """The fewest-hops model as a Pyomo model (formulations without :attr:`~.formulations.Formulation.assemble`)."""

    def __init__(
        self, instance: Instance, red: Reductions, settings: MilpSettings, limit: float, start: np.ndarray | None
    ) -> None:
        import pyomo.environ as pyo

        from .model import build_model

        model = build_model(
            instance,
            red.root,
            formulation=settings.formulation,
            gomory_hu_cut=False,
            start=start,
            normalize=True,
            reductions=red,
        )
        model.obj.deactivate()
        model.hops = pyo.Expression(expr=hops_expression(model))
        model.traffic_at_optimum = pyo.Constraint(expr=model.traffic <= limit)
        model.fewest_hops = pyo.Objective(expr=model.hops, sense=pyo.minimize)
        model.no_good = pyo.ConstraintList()
        self.model = model

    def size(self) -> dict[str, int]:
        return {"rows": self.model.nconstraints(), "columns": self.model.nvariables()}

    def solve(self, *, deadline: Deadline, settings: MilpSettings) -> Any:
        from .model import solve_built

        return solve_built(self.model, deadline=deadline, settings=settings)

    def exclude(self, tree: np.ndarray) -> None:
        _cut_off(self.model, tree)


def _cut_off(model: pyo.ConcreteModel, tree: np.ndarray) -> None:
    """Exclude the tree ``tree`` from the model: not every movable node keeps its parent in it."""
    from pyomo.core.expr.numeric_expr import LinearExpression

    red = model.reductions
    arcs = [model.parent[int(tree[v]), v] for v in red.movable]
    model.no_good.add(LinearExpression(constant=0.0, linear_coefs=[1.0] * len(arcs), linear_vars=arcs) <= len(arcs) - 1)
