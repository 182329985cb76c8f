"""The policy's stage ``subsets``: the exact subset DP (``exact/subsets``) where degree limits make the model weak."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ...core.contract.result import Deadline, RawResult, Termination, TimeUp
from ...core.instance.instance import Instance
from ...core.tolerances import agrees
from ...core.tree.evaluate import evaluate, traffic
from ...errors import SolverBug
from .run import MilpRun

__all__ = ["subsets_applies", "subsets_stage", "fewest_hops_by_subsets", "fewest_hops_record", "SUBSETS_SHARE"]


def subsets_applies(run: MilpRun) -> bool:
    """The subset DP runs with degree limits, where few robots can move (a team budget counted in its hops)."""
    if not (run.settings.shortcut and run.inst.has_degree_limits):  # the MILP alone never runs it
        return False
    from ..subsets.scope import applies, counted_hops

    return applies(run.inst, run.root, hops=counted_hops(run.inst)) is None


def subsets_stage(run: MilpRun) -> RawResult | None:
    """The exact subset DP (``exact/subsets``): the optimum, or the proof that no tree meets the limits.

    With degree limits the model's LP is weak (``models/degree_limits.md`` section 1)
    and HiGHS ended a minute at 2-12% gaps where the DP proves the optimum in well
    under a second (n = 20-30, up to 16 movable robots; section 8), and in seconds at
    n = 50, d = 4 with 28-31 movable robots, since each table ranges only over the
    robots with places both inside and outside its region (section 8b).  It gets
    :data:`SUBSETS_SHARE` of the time left; past that the policy goes on without it.
    """
    from ..subsets.scope import counted_hops, estimated_seconds

    left = run.deadline.remaining()
    hops = counted_hops(run.inst)
    estimate = estimated_seconds(run.inst, run.root, hops=hops)
    if left is not None and estimate > SUBSETS_SHARE * left:
        run.info["subsets"] = {"skipped": f"estimated {estimate:.1f} s, more than its share of the {left:.1f} s left"}
        return None
    from ..subsets.dp import solve_by_subsets  # numba, loaded only where the DP runs

    try:
        res = solve_by_subsets(run.inst, run.root, deadline=run.deadline.share(SUBSETS_SHARE), hops=hops)
    except TimeUp:
        run.info["subsets"] = {"stopped": f"its share of the time limit ({SUBSETS_SHARE:g} of what was left)"}
        return None
    run.info["subsets"] = {"movable": res.movable, "widest": res.info["widest"], "seconds": res.seconds}
    if res.parent is None:
        return run.infeasible(
            "no tree meets the budgets and the degree limits (proven by the subset DP)", shortcut="subsets"
        )
    objective = traffic(run.inst, res.parent)
    if not evaluate(run.inst, res.parent).feasible or not agrees(res.value, objective):
        raise SolverBug(f"the subset DP's tree costs {objective!r} or breaks a limit; its optimum was {res.value!r}")
    return run.result(res.parent, Termination.PROVEN, bound=res.value, shortcut="subsets")


#: The share of the time left the subset DP may take (the first version took 20 s at m = 20 movable robots, n = 30).
SUBSETS_SHARE = 0.5


def fewest_hops_by_subsets(
    instance: Instance, root: int, limit: float, start_hops: int, deadline: Deadline
) -> tuple[np.ndarray, int] | None:
    """The tree of fewest hops among those of traffic at most ``limit`` (normalised), by the subset DP.

    Counting hops up to ``start_hops`` (the start tree's, which qualifies): the least
    ``k`` whose traffic is within ``limit`` is the fewest, proven.  ``None`` where the
    DP does not apply (no degree limits: the model is fast there), would not fit half
    the time left, or ran out of it.
    """
    from ..subsets.scope import applies, estimated_seconds

    inst = instance.normalized
    if not inst.has_degree_limits or applies(inst, root, hops=start_hops) is not None:
        return None
    left = deadline.remaining()
    if left is not None and estimated_seconds(inst, root, hops=start_hops) > SUBSETS_SHARE * left:
        return None
    from ..subsets.dp import solve_by_subsets

    try:
        res = solve_by_subsets(
            inst, root, deadline=deadline.share(SUBSETS_SHARE), hops=start_hops, traffic_at_most=limit
        )
    except TimeUp:
        return None
    if res.parent is None or not evaluate(inst, res.parent).feasible:
        raise SolverBug("the subset DP found no tree within the traffic of a tree it should have counted")
    return res.parent, int(res.info["hops"])


def fewest_hops_record(run: MilpRun, optimum: float, start_hops: int) -> Any:
    """:func:`fewest_hops_by_subsets` as the fewest-hops stage's record (``None``: the model's stage runs)."""
    from .fewest_hops import SAME_TRAFFIC_RTOL, FewestHops

    t0 = time.perf_counter()
    limit = optimum / run.instance.flow_scale * (1.0 + SAME_TRAFFIC_RTOL)
    found = fewest_hops_by_subsets(run.instance, run.root, limit, start_hops, run.deadline)
    if found is None:
        return None
    parent, hops = found
    seconds = time.perf_counter() - t0
    return FewestHops(parent, True, hops, float(hops), "subsets", seconds, {"stage_seconds": {"subsets": seconds}})
