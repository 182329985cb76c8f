"""Lower bounds on the rooted constrained optimum (eq. 6): one ordered table, from cheap to strong.

Each bound is proved in its own module's docstring and in ``models/bounds.md``; the
table :data:`BOUNDS` lists them in the order :func:`reported_bound` walks them:

- :func:`~milp_topo.core.bounds.distance.max_spanning_tree_bound`: ``2 * sum(S) -
  (weight of a maximum spanning tree of S)``, ``O(n^2)``;
- :func:`~milp_topo.core.bounds.distance.distance_bound`: the same with every pair's
  distance bounded below by how far apart the budgets keep it, ``O(n^2)``;
- :func:`~milp_topo.core.bounds.budget_aware.partial_budget_aware_bound`: the edges every
  feasible tree keeps cut one by one, the others by the Gomory-Hu value of the
  problem with the forced nodes contracted; anytime;
- :func:`~milp_topo.core.bounds.split.split_bound`: the distance bound on the heaviest
  far pairs plus the budget-aware bound on the rest; anytime;
- :func:`~milp_topo.core.bounds.degree_counting.degree_counting_bound`: with degree limits, each
  robot's row of requirements at the distances so few links allow (``k (c - 1)^(j - 1)``
  robots at ``j`` hops), over the degree sequences of a tree; anytime
  (``models/degree_limits.md``);
- :func:`~milp_topo.core.bounds.team_budget.team_budget_bound`: with a team budget, the
  saving of a tree split into one share per moving robot, each bounded by its best
  placement, and the best shares within the team budget by a knapsack; skipped without a
  team budget that binds (``models/team_budget.md``);
- :func:`~milp_topo.core.bounds.placement_split.placement_split_bound`: every heavy robot placed
  once for all its heavy pairs, the split searched as Lagrangian multipliers
  (``models/strong_bounds.md``); anytime, and costly (1.3-3.3x the stages before it),
  so it runs only while a gap is left to a given tree (:attr:`BoundStage.gap_only`);
- the Gomory-Hu value (:func:`milp_topo.core.bounds.gomory_hu.gomory_hu`), which ignores the
  budgets; all or nothing, ``n - 1`` maximum flows (at n = 1000 about a hundred times the
  budget-aware bound, which is the stronger wherever budgets bind), so it too runs only
  while a gap is left.  Its value is reported as the unconstrained optimum whenever some
  caller has computed it (:attr:`LowerBound.unconstrained`).

Adding a bound is one :class:`BoundStage` in :data:`BOUNDS`.  All work is done on
:attr:`Instance.normalized` and scaled back to the user's units.

References
----------
.. [1] T. C. Hu, "Optimum communication spanning trees", SIAM J. Comput. 3 (1974).
.. [2] ``PROBLEM.md`` section 3 (non-moving set, anchors), section 4 facts 2, 4, 5.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from ..contract.result import NEVER, Deadline, TimeUp
from ..instance.instance import Instance
from ..tolerances import BOUND_SOURCE_MARGIN, CEILING_SLACK, proves
from .budget_aware import budget_aware_bound, partial_budget_aware_bound
from .degree_counting import degree_counting_bound
from .distance import distance_bound, max_spanning_tree_bound
from .gomory_hu import gomory_hu
from .nonmoving import forced_nonmoving
from .placement_split import placement_split_detail
from .split import split_bound
from .team_budget import team_binds, team_budget_bound

__all__ = [
    "LowerBound",
    "BoundStage",
    "BOUNDS",
    "reported_bound",
    "cheap_bound",
    "max_spanning_tree_bound",
    "distance_bound",
    "budget_aware_bound",
    "partial_budget_aware_bound",
    "split_bound",
    "forced_nonmoving",
]


@dataclass(frozen=True)
class LowerBound:
    """A proven lower bound on the optimum for one root, in the instance's units.

    Attributes
    ----------
    value : float
        The bound.
    source : str
        Which bound it is: the :attr:`BoundStage.source` of a stage of :data:`BOUNDS`
        (``"split"``, ``"budget_aware"``, ``"gomory_hu"``, ``"distance"`` or
        ``"max_spanning_tree"``).
    unconstrained : float or None
        The Gomory-Hu value (the unconstrained optimum of eq. 3) when it was
        computed within the deadline, else ``None``.
    """

    value: float
    source: str
    unconstrained: float | None = None


@dataclass(frozen=True)
class BoundStage:
    """One lower bound of the cascade.

    Attributes
    ----------
    source : str
        Its name, reported as :attr:`LowerBound.source`.
    compute : callable
        ``(instance, root, deadline) -> (value, exact)``: a valid lower bound, and
        whether it is the bound's full value (not cut short by the deadline).
    cost : {"cheap", "timed"}
        ``"cheap"``: ``O(n^2)``, needs no deadline, computed once per root; ``"timed"``:
        looks at the deadline and raises :class:`~milp_topo.core.contract.result.TimeUp` when it
        has passed before the stage starts.
    exactness : {"anytime", "complete"}
        ``"anytime"``: its value is valid wherever the deadline stops it;
        ``"complete"``: all or nothing (``TimeUp`` when the deadline stops it), so it
        runs only when every stage before it finished.
    margin : float
        Relative margin by which it must exceed the best bound so far to be named the
        source (its value counts either way): the source must not depend on the unit.
    unconstrained : bool
        Its value is the unconstrained optimum of eq. 3 (kept as :attr:`LowerBound.unconstrained`).
    gap_only : bool
        It only narrows a gap and costs more than the stages before it: with a
        ``target`` (the cost of a tree, :func:`reported_bound`) it runs only when the
        earlier stages leave the tree unproven.
    ceiling : callable or None
        ``(instance) -> float``: a cheap upper bound on the stage's value; the stage
        is skipped when it cannot beat the best bound so far.
    """

    source: str
    compute: Callable[[Instance, int, Deadline], tuple[float, bool]]
    cost: Literal["cheap", "timed"]
    exactness: Literal["anytime", "complete"]
    margin: float = 0.0
    unconstrained: bool = False
    gap_only: bool = False
    ceiling: Callable[[Instance], float] | None = None


def best_star_cost(instance: Instance) -> float:
    """The traffic of the cheapest star: an upper bound on the unconstrained optimum (Gomory-Hu's value).

    A star centred at ``v`` relays every pair once more except those of ``v``:
    ``2 sum_{a<b} S - sum_u S(v, u)``.  ``O(n^2)``.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0}, root=0)
    >>> best_star_cost(inst)
    1.0
    """
    rows = instance.sym_flows.sum(axis=1)
    return float(rows.sum() - rows.max()) if instance.n > 1 else 0.0


def _placement_split(inst: Instance, root: int, deadline: Deadline) -> tuple[float, bool]:
    found = placement_split_detail(inst, root, deadline=deadline)
    return found.value, found.exact


#: The cascade, in the order it runs.  The cheap bounds, then the budget-aware bound
#: (where budgets bind it is both stronger and cheaper than Gomory-Hu: n = 1000,
#: h_max = 1, seconds against minutes), then the split bound; then, only while a gap
#: is left, the placement-split bound and Gomory-Hu.
BOUNDS: tuple[BoundStage, ...] = (
    BoundStage("max_spanning_tree", lambda inst, root, _: (max_spanning_tree_bound(inst), True), "cheap", "anytime"),
    BoundStage("distance", lambda inst, root, _: (distance_bound(inst, root), True), "cheap", "anytime"),
    BoundStage(
        "budget_aware",
        lambda inst, root, deadline: partial_budget_aware_bound(inst, root, deadline=deadline),
        "timed",
        "anytime",
    ),
    BoundStage(
        "split",
        lambda inst, root, deadline: split_bound(inst, root, deadline=deadline),
        "timed",
        "anytime",
        BOUND_SOURCE_MARGIN,
    ),
    # Degree limits (nothing to compute without them): O(n^2 d log n), 0.01-0.1 s at n = 20-100.
    BoundStage(
        "degree_counting",
        lambda inst, root, deadline: degree_counting_bound(inst, root, deadline=deadline),
        "timed",
        "anytime",
        BOUND_SOURCE_MARGIN,
    ),
    # The team budget (skipped without one that binds): a knapsack over the robots' best
    # gains, O(n^2 |F|), 0.05 s at n = 200 (models/team_budget.md).
    BoundStage(
        "team_budget",
        lambda inst, root, deadline: team_budget_bound(inst, root, deadline=deadline),
        "timed",
        "anytime",
        BOUND_SOURCE_MARGIN,
        ceiling=lambda inst: math.inf if team_binds(inst) else -math.inf,
    ),
    BoundStage("placement_split", _placement_split, "timed", "anytime", BOUND_SOURCE_MARGIN, gap_only=True),
    BoundStage(
        "gomory_hu",
        lambda inst, root, deadline: (gomory_hu(inst, deadline=deadline).cost, True),
        "timed",
        "complete",
        unconstrained=True,
        gap_only=True,
        ceiling=best_star_cost,
    ),
)


def reported_bound(
    instance: Instance, root: int, *, deadline: Deadline = NEVER, target: float | None = None
) -> LowerBound:
    """The strongest lower bound of :data:`BOUNDS` that fits the deadline, for root index ``root``.

    The cheap stages always (kept per root in the instance's memo); then the timed
    stages in order.  A stage that meets the deadline
    (:class:`~milp_topo.core.contract.result.TimeUp`) ends the walk with the best bound so far;
    a ``"complete"`` stage runs only when every stage before it finished.  The result
    is the largest bound computed (on a tie the earlier source is named).  It is kept
    in the instance's memo per root when every stage finished; a result cut short is
    kept too, and returned again to a call with at most twice the time.

    The stages marked :attr:`BoundStage.gap_only` run after the others, and only when
    ``target`` (the cost of a tree, in the instance's units) is ``None`` or not yet met
    (:func:`~milp_topo.core.tolerances.proves`); a finished one is kept per root in the memo.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0}, root=0)
    >>> reported_bound(inst, 0)  # Gomory-Hu cannot beat 2.0: its value is at most the best star's, 1.0
    LowerBound(value=2.0, source='distance', unconstrained=None)
    >>> reported_bound(inst, 0).unconstrained if gomory_hu(inst) else None  # once someone computed it
    1.0
    """
    memo = instance.memo  # every per-root slot holds at most n entries
    best, again = _cascade(instance, root, deadline, [s for s in BOUNDS if not s.gap_only])
    strong = [s for s in BOUNDS if s.gap_only]
    # The gap-only stages bound the problem without the team row: where the team bound is
    # the best they cost 2-12 s at n = 200 for nothing (models/team_budget.md section 6).
    led = best.source == "team_budget"
    if again or not strong or led or (target is not None and proves(best.value, target)):
        return _known_unconstrained(instance, best)  # (again: a bound cut short, returned again at once)
    if root in memo.strong_bound:
        kept = memo.strong_bound[root]
    else:
        if deadline.expired():
            return _known_unconstrained(instance, best)
        kept, exact, _ = _walk(instance, root, deadline, strong, None, floor=best.value)
        if exact:
            memo.strong_bound[root] = kept
    if kept.value > best.value * (1 + max(s.margin for s in strong)):
        best = LowerBound(kept.value, kept.source, kept.unconstrained)
    return _known_unconstrained(instance, best)


def _known_unconstrained(instance: Instance, bound: LowerBound) -> LowerBound:
    """``bound`` with the Gomory-Hu value when some caller already computed it (kept in the memo)."""
    known = instance.memo.gomory_hu
    if bound.unconstrained is not None or known is None:
        return bound
    return LowerBound(bound.value, bound.source, float(known.cost))


def cheap_bound(instance: Instance, root: int) -> LowerBound:
    """The best of the cheap stages of :data:`BOUNDS` (``O(n^2)``, no deadline), kept per root in the memo.

    What ``root="best"`` orders the roots by before it solves any.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0}, root=0)
    >>> cheap_bound(inst, 0)
    LowerBound(value=2.0, source='distance', unconstrained=None)
    """
    memo = instance.memo
    if root not in memo.cheap_bound:
        memo.cheap_bound[root] = _walk(instance, root, NEVER, [s for s in BOUNDS if s.cost == "cheap"], None)[0]
    return memo.cheap_bound[root]


def _cascade(instance: Instance, root: int, deadline: Deadline, stages: list[BoundStage]) -> tuple[LowerBound, bool]:
    """The walk of ``stages`` with its memo: the bound, and whether it is a kept bound cut short."""
    memo = instance.memo
    if root in memo.bound:
        return memo.bound[root], False
    best = cheap_bound(instance, root)
    # A bound cut short by its deadline is kept with the seconds it had: a later call
    # (the solution layer's final check, after lns's own bound) returns it at once
    # unless it has more than twice that time.
    left = deadline.remaining()
    if root in memo.partial_bound:
        kept, had = memo.partial_bound[root]
        if left is not None and (had is None or left <= 2.0 * had):
            return (kept if kept.value > best.value else best), True
    best, exact, ran = _walk(instance, root, deadline, [s for s in stages if s.cost == "timed"], best)
    if exact:
        memo.bound[root] = best
    elif ran:  # nothing ran: nothing to keep
        memo.partial_bound[root] = (best, left)
    return best, False


def _walk(
    instance: Instance,
    root: int,
    deadline: Deadline,
    stages: list[BoundStage],
    best: LowerBound | None,
    *,
    floor: float = -math.inf,
) -> tuple[LowerBound, bool, bool]:
    """Run ``stages`` in order from ``best``: ``(best bound, every stage finished, some stage ran)``.

    ``floor``: a bound already known; a stage whose ceiling is below it is skipped.
    """
    exact, ran = True, False
    unconstrained = None
    for stage in stages:
        if stage.exactness == "complete" and not exact:
            continue  # a stage was cut short: no time for an all-or-nothing one
        known = max(floor, best.value if best is not None else -math.inf)
        if stage.ceiling is not None and stage.ceiling(instance) * (1 + CEILING_SLACK) <= known:
            continue  # it cannot beat the bound so far
        try:
            value, done = stage.compute(instance, root, deadline)
        except TimeUp:
            exact = False
            break
        ran = True
        exact = exact and done
        if stage.unconstrained:
            unconstrained = value
        if best is None:
            best = LowerBound(value, stage.source)
        elif value > best.value:
            source = stage.source if value > best.value * (1 + stage.margin) else best.source
            best = LowerBound(value, source)
    if best is None:  # every stage skipped (a gap-only walk): no bound of its own
        return LowerBound(-math.inf, "none"), exact, ran
    if unconstrained is not None:
        best = LowerBound(best.value, best.source, unconstrained)
    return best, exact, ran
