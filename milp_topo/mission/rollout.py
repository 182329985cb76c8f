"""``lookahead`` scored by roll-outs of the rolling policy (``score="rolling"``): a fortified roll-out.

At phase ``t`` the candidates are the phase's traffic/total-hops Pareto points (as for
``lookahead``, :func:`milp_topo.mission.lookahead.candidates`) plus the tree the base
policy would choose itself.  The base policy is ``rolling`` (its window and terminal
value, :func:`milp_topo.mission.rolling.plan_rolling`).  Each candidate is scored by
its weighted traffic plus the weighted traffic of the base policy's sequence for the
later phases from the state the candidate leaves: a real, feasible continuation (an
upper bound on what the candidate can reach), not a bound.  The best complete
sequence found so far (the *incumbent*) is kept from phase to phase and followed
unless a candidate's roll-out beats it, so the policy is never worse than the base
policy on the same mission (the fortified roll-out of Bertsekas, Tsitsiklis and Wu,
"Rollout algorithms for combinatorial optimization", J. Heuristics 1997), up to the
time shares.

It is a heuristic: it scores a few trees per phase, never all.  Its first base run
is ``rolling``'s first window, which the result reports as the exact method on the
whole mission (``first_window_exact``) when its window leaves at most one phase out.
Cost: about ``(candidates + 1) x`` the base policy's per phase; every run within the
phase's share of the time limit.

References
----------
.. [1] ``PROBLEM.md`` section 10; ``models/mission.md``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.tolerances import SAME_TRAFFIC_RTOL, cheaper
from ..core.tree.evaluate import evaluate
from .lookahead import candidates
from .rolling import plan_rolling
from .runner import PhaseRunner
from .window import after_move

__all__ = ["plan_rollout"]


def plan_rollout(
    runner: PhaseRunner, k: int, window: int, settings: Any, terminal: str
) -> tuple[list[np.ndarray], str | None, dict[str, Any]]:
    """The fortified roll-out's trees (at most ``k`` Pareto candidates a phase), why it stopped, what it did.

    ``window`` and ``terminal``: the base policy's (``rolling``'s) window and terminal value.
    """
    m = runner.mission
    deadline = runner.deadline
    P = len(m.phases)
    root = m.nodes[m.root_index]
    parent, budgets, spent = m.base.initial_parent(m.root_index), tuple(m.base.budgets), 0
    trees: list[np.ndarray] = []
    incumbent: list[np.ndarray] = []  # a feasible continuation from the current state (phases t ..)
    info: dict[str, Any] = {"base": f"rolling (window {window}, terminal {terminal})", "rollouts": 0}
    info["exact_rest_rollouts"] = 0  # roll-outs whose first window was the exact method on the phases left
    for t in range(P):
        if deadline.expired() and len(incumbent) == P - t:
            runner.timed_out = True
            return trees + incumbent, None, info  # out of time: the incumbent's rest
        share = deadline.share(1.0 / (P - t))
        best: tuple[float, int, list[np.ndarray]] | None = None
        if len(incumbent) == P - t:
            best = (
                runner.weighted(t, parent, budgets, spent, incumbent),
                _hops(runner, t, parent, budgets, spent, incumbent),
                incumbent,
            )
        state = (t, parent, budgets, spent)
        base, why, done = plan_rolling(
            runner, window, settings, terminal, state=state, carry=incumbent, deadline=share.share(0.4)
        )
        info["rollouts"] += 1
        info["exact_rest_rollouts"] += bool(done.get("first_window_exact"))
        if t == 0:
            info["first_window_exact"] = bool(done.get("first_window_exact", False))
            if "bound" in done:
                info["bound"] = done["bound"]
        if why is None and len(base) == P - t:
            best = _better(best, runner, t, parent, budgets, spent, base)
        if t < P - 1 and not share.expired():
            inst = runner.instance(t, parent, budgets, spent)
            points = candidates(runner, inst, share.share(0.2), k)
            for j, p in enumerate(points):
                if share.expired():
                    runner.timed_out = True  # the candidates left are not rolled out: the limit decided
                    break
                ev = p.solution.evaluation
                after = after_move(budgets, ev.movement)
                rest, why, did = plan_rolling(
                    runner,
                    window,
                    settings,
                    terminal,
                    state=(t + 1, ev.parent, after, spent + ev.total_hops),
                    deadline=share.share(1.0 / (len(points) - j)),
                )
                info["rollouts"] += 1
                info["exact_rest_rollouts"] += bool(did.get("first_window_exact"))
                if why is None and len(rest) == P - t - 1:
                    best = _better(best, runner, t, parent, budgets, spent, [ev.parent, *rest])
        if best is None:
            reason = why or f"phase {m.phases[t].name!r}: no candidate has a feasible continuation"
            return trees, reason, info
        seq = best[2]
        ev = evaluate(runner.instance(t, parent, budgets, spent), seq[0], root=root)
        trees.append(ev.parent)
        incumbent = list(seq[1:])
        parent, budgets, spent = ev.parent, after_move(budgets, ev.movement), spent + ev.total_hops
    return trees, None, info


def _hops(runner: PhaseRunner, t: int, parent, budgets, spent: int, seq) -> int:
    """The team's hops of a sequence from a state."""
    m = runner.mission
    total = 0
    for j, tree in enumerate(seq):
        inst = m.phase_instance(t + j, parent, budgets, max_total_hops=m.team_cap(t + j, spent + total))
        ev = evaluate(inst, tree, root=m.nodes[m.root_index])
        total += ev.total_hops
        parent, budgets = ev.parent, after_move(budgets, ev.movement)
    return total


def _better(best, runner: PhaseRunner, t: int, parent, budgets, spent: int, seq):
    """``best`` or the sequence ``seq`` from the state, whichever is cheaper (ties: fewer hops)."""
    cost = runner.weighted(t, parent, budgets, spent, seq)
    if not math.isfinite(cost):
        return best
    hops = _hops(runner, t, parent, budgets, spent, seq)
    if best is None or cheaper(cost, best[0]) or (cost <= best[0] * (1 + SAME_TRAFFIC_RTOL) and hops < best[1]):
        return (cost, hops, [np.asarray(x) for x in seq])
    return best
