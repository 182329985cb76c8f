"""The policy's stage ``subsets``: the exact subset DP (``exact/subsets``) where degree limits make the model weak."""

from __future__ import annotations

from ...core.contract.result import RawResult, Termination, TimeUp
from ...core.tolerances import agrees
from ...core.tree.evaluate import evaluate, traffic
from ...errors import SolverBug
from .run import MilpRun

__all__ = ["subsets_applies", "subsets_stage", "SUBSETS_SHARE"]


def subsets_applies(run: MilpRun) -> bool:
    """The subset DP runs with degree limits, where few robots can move and no team budget binds."""
    if not (run.settings.shortcut and run.inst.has_degree_limits):  # the MILP alone never runs it
        return False
    from ..subsets.scope import applies

    return applies(run.inst, run.root) is None


def subsets_stage(run: MilpRun) -> RawResult | None:
    """The exact subset DP (``exact/subsets``): the optimum, or the proof that no tree meets the limits.

    With degree limits the model's LP is weak (``models/degree_limits.md`` section 1)
    and HiGHS ended a minute at 2-12% gaps where the DP proves the optimum in well
    under a second (n = 20-30, up to 16 movable robots; section 8).  It gets
    :data:`SUBSETS_SHARE` of the time left; past that the policy goes on without it.
    """
    from ..subsets.scope import estimated_seconds

    left = run.deadline.remaining()
    estimate = estimated_seconds(run.inst, run.root)
    if left is not None and estimate > SUBSETS_SHARE * left:
        run.info["subsets"] = {"skipped": f"estimated {estimate:.1f} s, more than its share of the {left:.1f} s left"}
        return None
    from ..subsets.dp import solve_by_subsets  # numba, loaded only where the DP runs

    try:
        res = solve_by_subsets(run.inst, run.root, deadline=run.deadline.share(SUBSETS_SHARE))
    except TimeUp:
        run.info["subsets"] = {"stopped": f"its share of the time limit ({SUBSETS_SHARE:g} of what was left)"}
        return None
    run.info["subsets"] = {"movable": res.movable, "seconds": res.seconds}
    if res.parent is None:
        return run.infeasible(
            "no tree meets the budgets and the degree limits (proven by the subset DP)", shortcut="subsets"
        )
    objective = traffic(run.inst, res.parent)
    if not evaluate(run.inst, res.parent).feasible or not agrees(res.value, objective):
        raise SolverBug(f"the subset DP's tree costs {objective!r} or breaks a limit; its optimum was {res.value!r}")
    return run.result(res.parent, Termination.PROVEN, bound=res.value, shortcut="subsets")


#: The share of the time left the subset DP may take (at m = 20 movable robots, n = 30, it took 20 s).
SUBSETS_SHARE = 0.5
