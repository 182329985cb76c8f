"""Solver results: why a method stopped, what it has, and the checked tree.

Like Pyomo's newer results API, a :class:`Solution` keeps *why it stopped*
(:class:`Termination`) apart from *what it has* (:class:`Status`), and carries the
incumbent's :class:`~milp_topo.core.tree.evaluate.Evaluation` (the one evaluator's verdict),
the best proven lower bound and the gap.  Nothing is called optimal that was not
proven.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import SolverBug
from ..bounds.cascade import LowerBound, reported_bound
from ..instance.instance import Instance
from ..tolerances import agrees, proves
from ..tree.evaluate import Evaluation, evaluate, format_label
from ..tree.neutral import neutral_pass
from . import progress
from .result import NEVER, Deadline, RawResult, Status, Termination, relative_gap

__all__ = ["Status", "Termination", "Solution", "relative_gap", "bound_meets", "decide_status", "settle", "finalize"]


@dataclass(frozen=True, eq=False)
class Solution:
    """A checked final tree with its status, bound and timing.

    Attributes
    ----------
    method : str
        The method that produced the tree.
    status : Status
    termination : Termination
    evaluation : Evaluation or None
        The evaluator's verdict on the tree (cost, movements, labels, ...);
        ``None`` when there is no tree (status ``infeasible``: see :attr:`reason`).
    lower_bound : float
        Best proven lower bound on the optimum for this root (never above the
        objective, never below :attr:`unconstrained_optimum`; ``inf`` when
        infeasibility is proven).
    unconstrained_optimum : float
        Gomory-Hu value (eq. 3): what the tree would cost without budgets.
    solve_seconds : float
        Wall time of the method (model build included).
    info : dict
        Method-specific extras (node counts, presolve figures, moving sets...).
    problem : Instance, optional
        The instance, for a result without a tree (else ``evaluation.instance``).
    root_index : int, optional
        The root's index, for a result without a tree.
    reason : str, optional
        Why there is no tree (which limits no tree meets, or what the method
        could not find).
    """

    method: str
    status: Status
    termination: Termination
    evaluation: Evaluation | None
    lower_bound: float
    unconstrained_optimum: float
    solve_seconds: float
    info: dict[str, Any] = field(default_factory=dict)
    problem: Instance | None = None
    root_index: int | None = None
    reason: str | None = None

    @property
    def instance(self) -> Instance:
        """The instance solved."""
        return self.evaluation.instance if self.evaluation is not None else self.problem

    @property
    def has_tree(self) -> bool:
        """True when the result carries a checked final tree."""
        return self.evaluation is not None

    @property
    def objective(self) -> float:
        """Aggregate traffic of the final tree (from the evaluator); ``inf`` without a tree."""
        return self.evaluation.cost if self.evaluation is not None else math.inf

    @property
    def initial_objective(self) -> float:
        """Aggregate traffic of the initial tree."""
        if self.evaluation is not None:
            return self.evaluation.initial_cost
        from ..tree.evaluate import traffic

        return traffic(self.instance, self.instance.initial_parent(self.root_index))

    @property
    def total_hops(self) -> int | None:
        """The team's total movement ``sum m(v)`` (``None`` without a tree)."""
        return self.evaluation.total_hops if self.evaluation is not None else None

    @property
    def gap(self) -> float:
        """Relative gap between :attr:`objective` and :attr:`lower_bound` (``nan`` without a tree)."""
        if self.evaluation is None:
            return math.nan
        return relative_gap(self.objective, self.lower_bound)

    @property
    def root(self):
        """The root's node id."""
        if self.evaluation is None:
            return self.instance.nodes[self.root_index]
        return self.evaluation.root

    @property
    def reduction(self) -> float:
        """Fraction of the initial traffic removed (``nan`` without a tree)."""
        if self.evaluation is None:
            return math.nan
        if self.initial_objective == 0:
            return 0.0
        return 1.0 - self.objective / self.initial_objective

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary; node ids are the user's (object keys as strings).

        Without a tree, ``objective``, ``gap`` and the tree fields are ``null``
        and ``reason`` says why.  A number that is not finite is ``null`` (JSON
        has no infinity): ``lower_bound`` when no valid bound is known (``-inf``;
        the text report says ``bound none``) or, without a tree, when the
        search proved that none exists (``inf``: the status and termination say
        so); ``gap`` without a finite bound; ``unconstrained_optimum`` when the
        Gomory-Hu value was not computed.
        """
        ev = self.evaluation
        tree = ev is not None
        out: dict[str, Any] = {
            "instance": self.instance.name,
            "status": str(self.status),
            "termination": str(self.termination),
            "method": self.method,
            "root": self.root,
            "n": self.instance.n,
            "objective": self.objective if tree else None,
            "initial_objective": self.initial_objective,
            "lower_bound": _finite_or_none(self.lower_bound),
            "gap": _finite_or_none(self.gap) if tree else None,
            "unconstrained_optimum": _finite_or_none(self.unconstrained_optimum),
            "reduction": self.reduction if tree else None,
            "feasible": ev.feasible if tree else False,
            "moved_nodes": len(ev.moving_order) if tree else None,
            "total_hops": ev.total_hops if tree else None,
            "parent": ev.parent_ids() if tree else None,
            "labels": ev.label_ids() if tree else None,
            "moves": ev.moves() if tree else [],
            "solve_seconds": self.solve_seconds,
        }
        if not tree:
            out["reason"] = self.reason
        elif ev.violations:
            out["violations"] = [x.to_dict() for x in ev.violations]
        out.update(_jsonable(self.info))
        return out

    def to_json(self, **kwargs: Any) -> str:
        """:meth:`to_dict` as a JSON string."""
        return json.dumps(self.to_dict(), **kwargs)

    def moves_frame(self):
        """The moving nodes as a ``pandas.DataFrame`` (one row per moving node)."""
        import pandas as pd

        cols = ["node", "anchor", "anchor_label", "initial_label", "desired_label", "hops"]
        return pd.DataFrame(self.evaluation.moves(), columns=cols)

    def nodes_frame(self):
        """One row per node (a ``pandas.DataFrame``): labels, parent, moving flag, hops, budget."""
        import pandas as pd

        ev = self.evaluation
        nodes = self.instance.nodes
        rows = []
        for v, node in enumerate(nodes):
            p = int(ev.parent[v])
            rows.append(
                {
                    "node": node,
                    "initial_parent": None if ev.initial_parent[v] < 0 else nodes[int(ev.initial_parent[v])],
                    "parent": None if p < 0 else nodes[p],
                    "initial_label": format_label(ev.initial_labels[v]),
                    "label": format_label(ev.labels[v]),
                    "moving": not bool(ev.nonmoving[v]),
                    "hops": int(ev.movement[v]),
                    "budget": self.instance.budgets[v],
                }
            )
        return pd.DataFrame(rows).set_index("node")

    def to_networkx(self):
        """The final tree as a ``networkx.DiGraph`` (see :meth:`Evaluation.to_networkx`)."""
        return self.evaluation.to_networkx()

    def __repr__(self) -> str:
        """Method, status, objective, bound and where; never the tree's arrays (``str()`` says more)."""
        return (
            f"Solution(method={self.method!r}, status={str(self.status)!r}, termination={str(self.termination)!r}, "
            f"objective={self.objective!r}, lower_bound={self.lower_bound!r}, instance={self.instance.name!r}, "
            f"n={self.instance.n}, root={self.root!r})"
        )

    def __str__(self) -> str:
        """A few lines: status and termination, traffic before and after, bound and gap, moves.

        Examples
        --------
        The status, traffic and bound lines are the command line's, word for word
        (:mod:`milp_topo.present.words`).

        >>> from milp_topo import read_instance, solve
        >>> text = str(solve(read_instance("instances/paper_example.json"), method="bnb"))
        >>> for line in text.splitlines()[:3]:
        ...     print(line)
        Solution by bnb for paper-example (n = 6, root A)
          status   optimal (proven)
          traffic  2.85 -> 1.85  (reduction 35.09%)
        """
        from ...present.text import text_block, title_of
        from ...present.words import solution_rows

        return text_block(title_of(f"Solution by {self.method}", self.instance, root=self.root), solution_rows(self))

    def _repr_html_(self) -> str:
        """Jupyter's display: a small table, and ``Gi`` and ``Gf`` as SVG up to 60 nodes."""
        from ...present.text import MAX_DRAWN_NODES, figure_svg, html_block, note, title_of
        from ...present.words import solution_rows

        figure = ""
        if self.has_tree:
            if self.instance.n <= MAX_DRAWN_NODES:
                from ...present.picture import draw_before_after

                figure = figure_svg(draw_before_after(self.evaluation))
            else:
                figure = note(f"trees not drawn: {self.instance.n} nodes (more than {MAX_DRAWN_NODES})")
        title = title_of(f"Solution by {self.method}", self.instance, root=self.root)
        return html_block(title, solution_rows(self), figure)


def _finite_or_none(value: float) -> float | None:
    """``value``, or ``None`` (JSON's ``null``) when it is infinite or ``nan``."""
    return float(value) if math.isfinite(value) else None


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    return value


def bound_meets(bound: float, cost: float) -> bool:
    """True when a valid lower ``bound`` proves a tree of this ``cost`` optimal.

    The one rule of the package: :func:`milp_topo.core.tolerances.proves` (relative
    :data:`~milp_topo.core.tolerances.PROOF_RTOL`).

    Examples
    --------
    >>> bound_meets(2.0, 2.0), bound_meets(2.0 - 1e-12, 2.0), bound_meets(1.9, 2.0)
    (True, True, False)
    """
    return proves(bound, cost)


def decide_status(*, has_tree: bool, termination: Termination, objective: float, bound: float) -> Status:
    """The one rule that gives a result its :class:`Status`.

    No tree: ``infeasible`` (proven when ``termination`` is ``proven``, else the
    method found none).  A tree is ``optimal`` when its search finished
    (``proven``) or when a valid lower ``bound`` meets its ``objective``
    (:func:`bound_meets`), whatever the method; else ``feasible``.

    Examples
    --------
    >>> decide_status(has_tree=True, termination=Termination.COMPLETED, objective=2.0, bound=2.0)
    <Status.OPTIMAL: 'optimal'>
    >>> decide_status(has_tree=True, termination=Termination.TIME_LIMIT, objective=2.0, bound=1.5)
    <Status.FEASIBLE: 'feasible'>
    >>> decide_status(has_tree=False, termination=Termination.PROVEN, objective=math.inf, bound=math.inf)
    <Status.INFEASIBLE: 'infeasible'>
    """
    if not has_tree:
        return Status.INFEASIBLE
    if termination == Termination.PROVEN or bound_meets(bound, objective):
        return Status.OPTIMAL
    return Status.FEASIBLE


def settle(
    *,
    method: str,
    termination: Termination,
    evaluation: Evaluation | None,
    bound: float,
    unconstrained_optimum: float,
    seconds: float,
    info: dict[str, Any],
    problem: Instance | None = None,
    root_index: int | None = None,
    reason: str | None = None,
) -> Solution:
    """Build a :class:`Solution`, its status and reported bound decided by :func:`decide_status`.

    Every path that makes a solved result (:func:`finalize`, its no-tree case and
    ``root="best"`` in :func:`milp_topo.solve`) goes through here.  With a tree,
    ``bound`` (the best valid bound known) is clipped to the cost, and a proven
    search makes it the cost.  ``optimal_by`` is set here alone, by one scheme
    for every method: ``info["optimal_by"] = "bound"`` on an optimal tree that a
    valid bound proves (the bound named by ``info["bound_source"]``): a tree whose
    cost the bound meets, whatever the method and its termination, or a proven
    one whose method says a bound proved it (any ``optimal_by`` it put in
    ``info``, such as ``milp``'s proof by the cascade before any model).  A tree
    the method's own search proved has none, and neither has an unproven result.
    Without a tree, a proven search makes the bound ``inf`` (no tree exists).
    """
    info = dict(info)
    by_bound = info.pop("optimal_by", None) is not None  # the method's word: a bound proved its tree
    has_tree = evaluation is not None
    objective = evaluation.cost if has_tree else math.inf
    proven = termination == Termination.PROVEN
    if has_tree:
        bound = objective if proven else min(bound, objective)
    elif proven:
        bound = math.inf
    status = decide_status(has_tree=has_tree, termination=termination, objective=objective, bound=bound)
    if status == Status.OPTIMAL and (not proven or by_bound):
        # A valid bound (the method's or the cascade's) meets the tree's cost: the
        # tree is optimal whatever the method, heuristics included.
        info["optimal_by"] = "bound"
    return Solution(
        method=method,
        status=status,
        termination=termination,
        evaluation=evaluation,
        lower_bound=float(bound),
        unconstrained_optimum=unconstrained_optimum,
        solve_seconds=float(seconds),
        info=info,
        problem=None if has_tree else problem,
        root_index=None if has_tree else root_index,
        reason=None if has_tree else reason,
    )


def finalize(
    instance: Instance,
    raw: RawResult,
    *,
    method: str,
    seconds: float = 0.0,
    root: int | None = None,
    deadline: Deadline = NEVER,
) -> Solution:
    """Check a method's raw result with the one evaluator and wrap it as a :class:`Solution`.

    The reported bound is the larger of the method's own proven bound and the
    strongest valid bound that fits ``deadline``
    (:func:`~milp_topo.core.bounds.cascade.reported_bound`: budget-aware,
    Gomory-Hu, or the cheap spanning-tree bound; ``info["bound_source"]`` names
    it), clipped to the objective.  No final bound is spent on a tree the method
    has proved (termination ``proven``, or its own bound meets the cost): the
    method's proof is reused as it is, and ``bound_source`` names it (``proof``,
    the bound the method says proved it, or ``method``).

    ``seconds`` is the method's time; the solution's ``solve_seconds`` adds this
    final check's (the evaluator, the cost-neutral pass and the bound), which
    ``info["final_check_seconds"]`` gives alone.  The status is :func:`decide_status`'s
    (through :func:`settle`): ``proven`` makes the bound the objective (status
    ``optimal``); so does any result whose cost a valid bound meets
    (``info["optimal_by"] = "bound"``), heuristics included.

    A result without a tree (``raw.parent is None``, the root given by ``root``)
    has status ``infeasible``: proven if the termination is ``proven``, else the
    method found no tree; ``raw.reason`` must say why.

    Raises
    ------
    SolverBug
        If there is no tree and no reason, the tree is infeasible, or the
        method's own objective disagrees with the evaluator's cost.
    """
    checked_from = time.perf_counter()
    own = raw.bound if raw.bound is not None else -math.inf
    info = dict(raw.info)
    named = info.get("optimal_by")  # a method that says a bound proved its tree names it (milp: the bound's source)
    progress.update("final check: the evaluator")
    if raw.parent is None:
        if not raw.reason:
            raise SolverBug(f"method {method!r} returned no tree and no reason")
        if root is None:
            raise SolverBug(f"method {method!r} returned no tree; the solution layer needs the root")
        if raw.termination == Termination.PROVEN:  # no tree exists: the bound is inf, nothing to compute
            valid = _no_cascade(instance)
        else:
            progress.update("final check: the bound")
            valid = reported_bound(instance, int(root), deadline=deadline)
        info["final_check_seconds"] = time.perf_counter() - checked_from
        return settle(
            method=method,
            termination=raw.termination,
            evaluation=None,
            bound=max(valid.value, own),
            unconstrained_optimum=_unconstrained(valid),
            seconds=seconds + info["final_check_seconds"],
            info=info,
            problem=instance,
            root_index=int(root),
            reason=raw.reason,
        )
    ev = evaluate(instance, np.asarray(raw.parent, dtype=np.int64))
    if not ev.feasible:
        bad = "; ".join(x.describe() for x in ev.violations)
        raise SolverBug(f"method {method!r} returned an infeasible tree: {bad}")
    progress.update(best=ev.cost)
    if raw.objective is not None and not agrees(raw.objective, ev.cost):
        if not (raw.objective == 0 and ev.cost == 0):
            raise SolverBug(f"method {method!r} reports objective {raw.objective!r}, the evaluator finds {ev.cost!r}")
    # No robot moves for nothing: put back every move that changes neither the traffic nor
    # feasibility (core/tree/neutral.py), whichever method found the tree.
    progress.update("final check: the cost-neutral pass")
    # The pass re-checks a tree it changed with the evaluator: that evaluation is the one reported.
    _, info["neutral"], checked = neutral_pass(instance, ev.parent, ev.root_index, deadline=deadline, evaluation=ev)
    if checked is not None:
        ev = checked
    # A tree the method proved (its search, or its own bound meeting the cost) needs no final
    # bound: the proof is reused, the cascade not run again (at n = 200 it can cost seconds).
    proven = raw.termination == Termination.PROVEN or bound_meets(own, ev.cost)
    if proven:
        valid = _no_cascade(instance)
    else:
        progress.update("final check: the bound")
        valid = reported_bound(instance, ev.root_index, deadline=deadline, target=ev.cost)
    if raw.termination == Termination.PROVEN:
        info["bound_source"] = named if named not in (None, "bound") else "proof"
    else:
        info["bound_source"] = valid.source if valid.value >= own else "method"
    info["final_check_seconds"] = time.perf_counter() - checked_from
    return settle(
        method=method,
        termination=raw.termination,
        evaluation=ev,
        bound=max(valid.value, own),
        unconstrained_optimum=_unconstrained(valid),
        seconds=seconds + info["final_check_seconds"],
        info=info,
    )


def _no_cascade(instance: Instance) -> LowerBound:
    """No bound computed (the method's proof settles the tree), with the Gomory-Hu value when it is known.

    The unconstrained optimum is reported whenever some caller already computed
    it on this instance (kept in its memo); it is never computed for this alone.
    """
    known = instance.memo.gomory_hu
    return LowerBound(-math.inf, "none", None if known is None else float(known.cost))


def _unconstrained(bound: LowerBound) -> float:
    """The Gomory-Hu value when it fitted the deadline, else ``nan`` (reported as null)."""
    return math.nan if bound.unconstrained is None else float(bound.unconstrained)
