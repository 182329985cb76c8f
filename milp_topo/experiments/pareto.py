"""The traffic/movement trade-off: the exact Pareto frontier over the team movement budget.

``T*(H)``, the optimum under ``max_total_hops = H`` (``PROBLEM.md`` section 9), is
a non-increasing step function of ``H``; its steps are the Pareto-optimal pairs
(total hops, aggregate traffic).  :func:`pareto_frontier` finds them by the
epsilon-constraint method: solve without a team budget, then repeatedly with
the budget one below the total hops of the last tree, until the budget is 0.
Each solve moves strictly down in hops, so there are at most ``H_max + 1``
solves, and with an exact method every point is a proven optimum.

**One bound for the whole sweep (heuristic methods).**  ``T*`` is
non-increasing in the budget, so a lower bound proven at a budget ``B`` bounds
``T*(B')`` for every ``B' <= B`` (``models/bounds.md``, "Bounds across a team
budget sweep").  The sweep goes down in budget, so the strongest lower bound of
the points solved so far is valid for the next one: a heuristic method's point
reuses it (kept in the point's memo before its solve, with the cascade's cheap
stages at the point's own budget) instead of running the whole bound cascade
again at every budget, which at n = 200 took 1.7 s a point, most
of the sweep's time.  The point is then ``optimal`` only if that bound meets
its traffic, else ``feasible`` with its gap.  An exact method's points keep
their own bounds (the MILP's proof starts from the cascade at its budget).

**What else a point reuses.**  The points share ``Gi``'s distances and traffic, and one
dict (``InstanceMemo.sweep``) in which a method may carry work from one budget
to the next, checked by the method that reads it: the greedy resumes from the
last budget's steps while they fit the new budget
(:mod:`milp_topo.heuristics.paper.greedy_trace`, the same tree as a fresh run).
The sweep runs with one BLAS thread (its products are small; thread start-up
cost more than they did).

References
----------
.. [1] Navaravong et al., eq. 5 (movement), eq. 6; ``PROBLEM.md`` section 9.
.. [2] V. Chankong, Y. Y. Haimes, *Multiobjective Decision Making*, 1983
   (the epsilon-constraint method).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from threadpoolctl import threadpool_limits

from ..core.bounds.cascade import LowerBound, cheap_bound
from ..core.contract import progress
from ..core.contract.result import Deadline, Status, Termination
from ..core.contract.solution import Solution
from ..core.instance.instance import Instance
from ..dispatch import check_time_limit, resolve_root, solve
from ..errors import OptionError
from ..registry import method_spec

__all__ = ["ParetoPoint", "Frontier", "pareto_frontier"]


@dataclass(frozen=True)
class ParetoPoint:
    """One step of the frontier: the least traffic with at most ``total_hops`` hops in all."""

    total_hops: int
    objective: float
    status: str
    budget: int | None  # the max_total_hops it was solved with (None: no team budget)
    solution: Solution = field(repr=False, compare=False)

    @property
    def lower_bound(self) -> float:
        """The proven lower bound on ``T*`` at this point's budget (``-inf`` when none is known)."""
        return float(self.solution.lower_bound)

    @property
    def gap(self) -> float:
        """The relative gap of the point's traffic to :attr:`lower_bound` (0 for a proven point)."""
        return float(self.solution.gap)

    def to_dict(self) -> dict[str, Any]:
        return {
            "total_hops": self.total_hops,
            "objective": self.objective,
            "status": self.status,
            "lower_bound": _finite_or_none(self.lower_bound),
            "gap": _finite_or_none(self.gap),
            "team_budget": self.budget,
            "parent": self.solution.evaluation.parent_ids(),
        }


@dataclass(frozen=True)
class Frontier:
    """The Pareto-optimal points, in increasing total hops (so decreasing traffic)."""

    method: str
    points: tuple[ParetoPoint, ...]
    solves: int
    seconds: float
    complete: bool  # False if the time limit stopped the sweep before budget 0
    proven: bool  # True if every point is a proven optimum

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "points": [p.to_dict() for p in self.points],
            "solves": self.solves,
            "seconds": self.seconds,
            "complete": self.complete,
            "proven": self.proven,
        }

    def rows(self) -> list[dict[str, Any]]:
        """One flat row per point (for a CSV or a DataFrame)."""
        return [
            {
                "method": self.method,
                "total_hops": p.total_hops,
                "objective": p.objective,
                "status": p.status,
                "lower_bound": _finite_or_none(p.lower_bound),
                "gap": _finite_or_none(p.gap),
                "team_budget": p.budget,
            }
            for p in self.points
        ]


def _finite_or_none(value: float) -> float | None:
    """JSON has no infinity or NaN: an unknown bound or gap is ``None``."""
    return float(value) if math.isfinite(value) else None


def pareto_frontier(
    instance: Instance,
    *,
    method: str = "milp",
    root: Any = None,
    time_limit: float | None = None,
    **options: Any,
) -> Frontier:
    """The frontier of aggregate traffic against the team's total hops.

    Parameters
    ----------
    instance : Instance
        Its per-node budgets and degree limits apply throughout; its own
        ``max_total_hops``, if any, caps the sweep.
    method : str
        Any method of :data:`milp_topo.METHODS`; with an exact one (``milp``,
        ``bnb``) every point is proven.
    root : node id, optional
        A root (``random`` and ``best`` are not supported here).
    time_limit : float, optional
        Seconds for the whole sweep; a sweep it stops is reported with
        ``complete=False``, and a solve it stopped has status ``feasible``.
    **options
        The method's options (:data:`milp_topo.METHODS`).

    Notes
    -----
    With a heuristic method every point after the first takes as its lower
    bound the strongest one proven at a larger budget earlier in the sweep
    (valid: ``T*`` is non-increasing in the budget), not a bound cascade of
    its own (only the cascade's cheap stages, at its own budget); its status
    is ``optimal`` only when one of these bounds meets its traffic.
    Every point is still checked by the one evaluator (through
    :func:`milp_topo.solve`).

    Returns
    -------
    Frontier

    Examples
    --------
    >>> from milp_topo import read_instance
    >>> f = pareto_frontier(read_instance("instances/paper_example.json"))
    >>> [(p.total_hops, round(p.objective, 6), p.status) for p in f.points]
    [(0, 2.85, 'optimal'), (3, 2.5, 'optimal'), (4, 2.35, 'optimal'), (5, 2.0, 'optimal'), (6, 1.85, 'optimal')]
    """
    if not isinstance(instance, Instance):
        raise TypeError(f"pareto_frontier() needs an Instance, got {type(instance).__name__}")
    if isinstance(root, str) and root in ("random", "best") and root not in instance.index:
        raise OptionError("root", "the frontier is computed for one root; give a node id")
    deadline = Deadline.after(check_time_limit(time_limit))
    t0 = time.perf_counter()
    # An exact method's proof starts from the cascade at its own budget, and lns reads the
    # cascade during its run (its start and stopping rule): they keep their own bounds.
    reuse = not method_spec(method).exact and method not in _OWN_BOUND
    root_index = resolve_root(instance, root) if reuse else None
    # One BLAS thread: a sweep makes thousands of small products (n x n at most), where
    # starting BLAS's threads costs more than the product (on the loaded 2-core machine
    # move_deltas took 0.29 ms with two threads, 0.07 ms with one); the frontier is the same.
    with threadpool_limits(limits=1, user_api="blas"):
        found, solves, complete = _sweep(instance, method, root, options, deadline, reuse, root_index)
    points = _pareto_optimal(found)
    return Frontier(
        method=method,
        points=tuple(points),
        solves=solves,
        seconds=time.perf_counter() - t0,
        complete=complete,
        proven=complete and all(p.status == Status.OPTIMAL for p in found),
    )


def _sweep(
    instance: Instance,
    method: str,
    root: Any,
    options: dict[str, Any],
    deadline: Deadline,
    reuse: bool,
    root_index: int | None,
) -> tuple[list[ParetoPoint], int, bool]:
    """The epsilon-constraint loop: the points found, the solves made, and whether it reached its end."""
    found: list[ParetoPoint] = []
    budget = instance.max_total_hops
    solves = 0
    complete = True
    known: LowerBound | None = None  # the strongest bound proven at a larger budget so far
    sweep: dict[str, Any] = {}  # what a method carries from one budget to the next (InstanceMemo.sweep)
    while True:
        # each point has fewer hops than the last: budgets budget, ..., 0 are left at most
        k = solves + 1
        progress.reset(note=f"{method} point {k}" + ("" if budget is None else f" of at most {k + budget}"))
        point = instance.with_limits(max_total_hops=budget)  # shares Gi's and the flows' facts
        point.memo.initial_cost = instance.memo.initial_cost  # T(Gi) per root: the limits do not enter it
        point.memo.sweep = sweep
        if known is not None and not deadline.expired():
            _reuse_bound(point, int(root_index), known)  # O(n^2): before the time left is read
        left = deadline.remaining()  # read once: expired() then remaining() may straddle the deadline
        if left is not None and left <= 0:
            complete = False
            break
        sol = solve(
            point,
            method=method,
            root=root,
            time_limit=left,
            **options,
        )
        solves += 1
        if not sol.has_tree:
            # no tree within this team budget (nor, then, any smaller one): the sweep's end, when
            # the method ran to its end; one a time or memory limit stopped leaves it incomplete
            complete = sol.termination in (Termination.PROVEN, Termination.COMPLETED)
            break
        hops = int(sol.total_hops)
        found.append(ParetoPoint(hops, sol.objective, str(sol.status), budget, sol))
        if reuse and math.isfinite(sol.lower_bound) and (known is None or sol.lower_bound > known.value):
            known = LowerBound(float(sol.lower_bound), "sweep", None)
        if hops == 0:
            break
        budget = hops - 1
    return found, solves, complete


#: Heuristic methods that read the bound cascade during their run, not only in the final check.
_OWN_BOUND = frozenset({"lns"})


def _reuse_bound(point: Instance, root: int, known: LowerBound) -> None:
    """Make ``known`` (a bound proven at a larger team budget) the bound the point's final check reports.

    Valid for the point: ``T*`` is non-increasing in the budget, so a lower
    bound on ``T*(B)`` bounds ``T*(B')`` for every ``B' <= B`` (``models/bounds.md``,
    "Bounds across a team budget sweep").  It is kept in the point's own memo,
    as the cascade keeps its finished walk (the point is a fresh instance, used
    by this sweep alone), so neither the cascade's timed stages nor its gap-only
    stages run again; its cheap stages (``O(n^2)``, :func:`cheap_bound`) do, at the
    point's own budget, and the larger of the two is reported (the solution names
    it: ``bound_source`` ``"sweep"`` for the reused one).
    """
    own = cheap_bound(point, root)  # O(n^2), and at this budget: at budget 0 it is T(Gi) itself
    best = own if own.value > known.value else known
    memo = point.memo
    memo.bound[root] = best
    memo.strong_bound[root] = best


def _pareto_optimal(points: Sequence[ParetoPoint]) -> list[ParetoPoint]:
    """Keep the points no other point dominates: by increasing hops, each strictly cheaper than the last."""
    out: list[ParetoPoint] = []
    for p in sorted(points, key=lambda p: (p.total_hops, p.objective)):
        # Relative: an equal objective (up to rounding) at more hops is dominated.
        if not out or p.objective < out[-1].objective * (1 - 1e-12):
            out.append(p)
    return out
