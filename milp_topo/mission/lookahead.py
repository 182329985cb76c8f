"""The ``lookahead`` policy: each phase's tree chosen among its traffic/hops Pareto points by what it leaves.

At phase ``t`` the candidates are the phase's Pareto points of traffic against the
team's total hops (:func:`milp_topo.experiments.pareto.pareto_frontier` with the
policy's method), at most ``candidates`` of them spread over the frontier (the
cheapest, myopic's tree, always among them).  Each is scored by its own weighted
traffic plus the value of the energy it keeps: the mission's phase bound of the
phases still to come from the candidate's tree with the energy left
(:func:`milp_topo.mission.bounds.rest_bound`; valid by the triangle inequality on
movement).  A candidate that spends energy a later phase needs has a higher bound
there, so the score sees what a myopic choice cannot.  The best is kept and the
next phase re-plans from it; the last phase takes its own best tree.

References
----------
.. [1] ``PROBLEM.md`` section 10; ``models/mission.md``.
"""

from __future__ import annotations

import numpy as np

from ..core.contract.result import Termination
from ..core.contract.solution import Solution
from ..core.tolerances import SAME_TRAFFIC_RTOL, cheaper
from .bounds import rest_bound
from .runner import PhaseRunner
from .window import after_move

__all__ = ["plan_lookahead", "candidates"]


def candidates(runner: PhaseRunner, inst, deadline, k: int) -> list:
    """At most ``k`` of the phase's traffic/total-hops Pareto points, spread over the frontier (the cheapest first)."""
    from ..experiments.pareto import pareto_frontier

    left = deadline.remaining()
    frontier = pareto_frontier(
        inst, method=runner.method, time_limit=None if left is None else max(left, 0.01), **runner.options
    )
    runner.solves += frontier.solves
    # cut short: the sweep did not reach its end, or a point's solve was stopped by its share
    runner.timed_out |= not frontier.complete or any(
        p.solution.termination == Termination.TIME_LIMIT for p in frontier.points
    )
    points = list(frontier.points)
    if len(points) > k:
        points = [points[int(i)] for i in np.unique(np.round(np.linspace(0, len(points) - 1, k)))]
    return points


def plan_lookahead(runner: PhaseRunner, k: int) -> tuple[list[np.ndarray], str | None]:
    """The trees ``lookahead`` chooses, with at most ``k`` candidates a phase, and why it stopped early."""
    m = runner.mission
    deadline = runner.deadline
    P = len(m.phases)
    parent, budgets, spent = None, m.base.budgets, 0
    trees: list[np.ndarray] = []
    for t in range(P):
        if deadline.expired():
            # out of time: the later phases as myopic would plan them with none (each keeps its tree)
            rest, why = runner.rollout(t, parent, budgets, spent, deadline)
            return trees + rest, why
        phase_deadline = deadline.share(1.0 / (P - t))
        inst = runner.instance(t, parent, budgets, spent)
        if t == P - 1:
            got = runner.best_tree(inst, phase_deadline)
            if isinstance(got, Solution):
                kept = runner.stay(t, parent, budgets, spent)  # a solve stopped by its share: the kept tree
                if kept is None:
                    return trees, f"phase {m.phases[t].name!r}: {got.reason or 'no tree'}"
                got = kept
            trees.append(got.parent)
            break
        points = candidates(runner, inst, phase_deadline.share(0.3), k)
        if not points:
            # a sweep cut short by its share may have no point; the phase's kept tree is one when it fits
            kept = runner.stay(t, parent, budgets, spent)
            if kept is None:
                return trees, f"phase {m.phases[t].name!r}: no tree meets the phase's limits"
            trees.append(kept.parent)
            parent = kept.parent
            continue
        best = None
        for j, p in enumerate(points):
            if best is not None and phase_deadline.expired():
                runner.timed_out = True  # the candidates left are not scored: the limit decided
                break  # the phase's time is spent: the best candidate scored so far
            ev = p.solution.evaluation
            after = after_move(budgets, ev.movement)
            share = phase_deadline.share(1.0 / (len(points) - j))
            later = rest_bound(runner, t + 1, ev.parent, after, spent + ev.total_hops, share)
            if not np.isfinite(later):
                continue  # no continuation meets the later phases' limits
            score = m.phases[t].duration * ev.cost + later
            key = (score, ev.total_hops)
            if (
                best is None
                or cheaper(key[0], best[0][0])
                or (key[0] <= best[0][0] * (1 + SAME_TRAFFIC_RTOL) and key[1] < best[0][1])
            ):
                best = (key, ev, after)
        if best is None:
            return trees, f"phase {m.phases[t].name!r}: no candidate has a feasible continuation"
        _, ev, after = best
        trees.append(ev.parent)
        parent, budgets, spent = ev.parent, after, spent + ev.total_hops
    return trees, None
