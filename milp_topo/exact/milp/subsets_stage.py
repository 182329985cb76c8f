"""The policy's stage ``subsets``: the exact subset DP (``exact/subsets``) where degree limits make the model weak."""

from __future__ import annotations

import dataclasses
import multiprocessing
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from ...core.contract.result import Deadline, RawResult, Termination, TimeUp
from ...core.instance.instance import Instance
from ...core.tolerances import agrees
from ...core.tree.evaluate import evaluate, traffic
from ...errors import SolverBug
from .run import MilpRun
from .settings import available_cores

if TYPE_CHECKING:
    from collections.abc import Callable

    from ..subsets.lns import Beside
    from .highs import HighsResult

__all__ = [
    "subsets_applies",
    "subsets_stage",
    "neighbourhoods_apply",
    "neighbourhoods_stage",
    "neighbourhoods_beside",
    "adopt_beside",
    "with_neighbourhoods",
    "fewest_hops_by_subsets",
    "fewest_hops_record",
    "SUBSETS_SHARE",
    "NEIGHBOURHOODS_SHARE",
]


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


def _neighbourhoods_wanted(run: MilpRun) -> bool:
    """The DP's neighbourhoods improve the heuristic start where degree limits hold and the DP did not prove."""
    return (
        run.settings.shortcut
        and run.inst.has_degree_limits
        and run.settings.start_choice == "heuristic"
        and run.best is not None
    )


def _second_core() -> bool:
    """Whether a worker process can run beside this one: two cores, and this process may have children.

    (A daemonic process, such as a ``multiprocessing.Pool`` worker or a Dask worker,
    may not.)
    """
    return available_cores() >= 2 and not multiprocessing.current_process().daemon


def neighbourhoods_apply(run: MilpRun) -> bool:
    """The neighbourhoods run before HiGHS on one core, or where no model will be solved; else beside HiGHS."""
    return _neighbourhoods_wanted(run) and (not _second_core() or run.start_misfit is not None)


def neighbourhoods_beside(run: MilpRun) -> Beside | None:
    """The neighbourhoods on a worker process while HiGHS solves the model (two cores or more), or ``None``.

    HiGHS's root LP at n = 100, d = 4 takes 40-50 s of a 60 s limit on one core; before it
    the search would leave HiGHS short of its root bound (uniform: gap 10.4% with the
    cascade's bound instead of 2.1%), beside it the search costs HiGHS nothing measurable.
    """
    if not _neighbourhoods_wanted(run) or not _second_core():
        return None
    from ..subsets.lns import Beside
    from ..subsets.scope import counted_hops

    left = run.deadline.remaining()
    if left is not None and left < 2 * BESIDE_MARGIN:
        return None
    assert run.best is not None
    seconds = None if left is None else left - BESIDE_MARGIN
    try:
        return Beside(
            run.inst, run.root, run.best, seconds=seconds, seed=run.settings.seed, hops=counted_hops(run.inst)
        )
    except OSError as exc:  # no process to be had (a limit on processes): HiGHS alone
        run.info["neighbourhoods"] = {"beside": False, "stopped": f"no worker process: {exc}"}
        return None


def adopt_beside(run: MilpRun, beside: Beside, raw: RawResult) -> RawResult:
    """HiGHS's result with the worker's tree where that is cheaper (a proof stands as it is).

    The worker is waited for until the deadline (it ends by then); where HiGHS proved
    its tree (or that none exists) the worker is ended at once.
    """
    proven = raw.termination == Termination.PROVEN or raw.parent is None
    left = run.deadline.remaining()
    out = beside.finish(wait=0.0 if proven else (None if left is None else max(BESIDE_GRACE, left)))
    if out is None:
        run.info["neighbourhoods"] = {"beside": True, "stopped": "no answer from the worker"}
        return raw
    cost = traffic(run.inst, raw.parent) if raw.parent is not None else np.inf
    run.info["neighbourhoods"] = {
        **out.info(),
        "beside": True,
        "from": traffic(run.instance, run.best) if run.best is not None else None,
        "to": out.cost * run.scale,
    }
    if proven or not out.cost < cost * (1.0 - 1e-9) or not evaluate(run.inst, out.parent).feasible:
        return dataclasses.replace(raw, info={**raw.info, "neighbourhoods": run.info["neighbourhoods"]})
    run.best = out.parent
    return run.result(out.parent, raw.termination)


def with_neighbourhoods(
    run: MilpRun, solve: Callable[[], HighsResult], outcome: Callable[[HighsResult], RawResult]
) -> RawResult:
    """``outcome(solve())``, with the neighbourhoods' worker beside ``solve`` where it applies."""
    beside = neighbourhoods_beside(run)
    if beside is None:
        return outcome(solve())
    try:
        res = solve()
    except BaseException:
        beside.close()
        raise
    return adopt_beside(run, beside, outcome(res))


#: Seconds of the time left the worker leaves for reading its answer and the final check.
BESIDE_MARGIN = 1.0
#: Seconds the answer is waited for at least, past a deadline HiGHS used up (a DP step may end late).
BESIDE_GRACE = 0.25


def neighbourhoods_stage(run: MilpRun) -> RawResult | None:
    """The heuristic start improved by neighbourhoods the subset DP solves exactly (``exact/subsets/lns.py``).

    With degree limits at n = 100, d = 4 the local search's tree was 0.2-1% above what these
    neighbourhoods reach in 5-8 s, and HiGHS's root, all it reaches in a minute, improves no
    tree (``models/degree_limits.md`` section 9).  It gets :data:`NEIGHBOURHOODS_SHARE` of
    the time left; the tree it keeps is the start and the incumbent the pruning uses.
    """
    from ..subsets.lns import improve_by_subsets
    from ..subsets.scope import counted_hops

    assert run.best is not None
    out = improve_by_subsets(
        run.inst,
        run.root,
        run.best,
        deadline=run.deadline.share(NEIGHBOURHOODS_SHARE),
        seed=run.settings.seed,
        hops=counted_hops(run.inst),
    )
    run.info["neighbourhoods"] = {
        **out.info(),
        "from": traffic(run.instance, run.best),
        "to": out.cost * run.scale,
    }
    if out.better:
        run.best = run.start = out.parent
        run.info["start_cost"] = traffic(run.instance, out.parent)
    return None


#: The share of the time left the neighbourhoods may take (they end sooner: 25 steps without a cheaper tree).
NEIGHBOURHOODS_SHARE = 0.15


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
