"""Policies built on the joint MILP: ``rolling`` (the next ``k`` phases together) and ``exact`` (all of them).

- ``rolling``: at phase ``t`` the window of phases ``t .. t + k - 1`` is solved by
  the joint MILP (:func:`milp_topo.mission.joint.solve_window`) from the state the
  earlier phases left; phase ``t``'s tree is kept and the window moves on.  Each
  window starts HiGHS from the previous window's later trees plus a myopic tree for
  its new last phase (the first window: a myopic roll-out).  It spends energy as if
  the mission ended with the window, so ``k`` trades time for foresight; ``k >= P``
  is ``exact``.
- ``exact``: one window of every phase from ``Gi``, started from the myopic
  sequence, the phases' bounds from ``Gi`` as its rows and pruning bounds; proven
  when HiGHS proves it, else the best sequence found with HiGHS's bound.

References
----------
.. [1] ``PROBLEM.md`` section 10; ``models/mission.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.contract.result import Deadline
from ..core.tree.evaluate import evaluate
from .joint import JointResult, solve_window
from .runner import PhaseRunner
from .window import Window, after_move

__all__ = ["plan_rolling", "plan_exact"]


def plan_rolling(runner: PhaseRunner, k: int, settings: Any) -> tuple[list[np.ndarray], str | None, dict]:
    """The trees ``rolling`` chooses with windows of ``k`` phases, why it stopped early, and what it did."""
    m = runner.mission
    deadline = runner.deadline
    P = len(m.phases)
    parent = m.base.initial_parent(m.root_index)
    budgets, spent = tuple(m.base.budgets), 0
    trees: list[np.ndarray] = []
    carry: list[np.ndarray] = []
    proven = 0
    for t in range(P):
        if deadline.expired():
            rest, why = runner.rollout(t, parent, budgets, spent, deadline)
            return trees + rest, why, {"windows_proven": proven}
        e = min(t + k, P)
        share = deadline.share(1.0 / (P - t))
        start = _start(runner, t, e, parent, budgets, spent, carry, share.share(0.3))
        got = solve_window(
            Window.of_state(m, t, e, parent, budgets, spent), deadline=share, settings=settings, start=start
        )
        if got.trees is None:
            if got.infeasible:
                return trees, f"phase {m.phases[t].name!r}: {got.info.get('reason', 'no tree sequence')}", {}
            rest, why = runner.rollout(t, parent, budgets, spent, deadline)
            return trees + rest, why, {"windows_proven": proven}
        runner.timed_out |= got.time_limited and not got.proven
        proven += bool(got.proven)
        tree = got.trees[0]
        inst = runner.instance(t, parent, budgets, spent)
        ev = evaluate(inst, tree, root=m.nodes[m.root_index])
        trees.append(ev.parent)
        carry = list(got.trees[1:])
        parent, budgets, spent = ev.parent, after_move(budgets, ev.movement), spent + ev.total_hops
    return trees, None, {"windows_proven": proven, "windows": P}


def _start(
    runner: PhaseRunner, t: int, e: int, parent, budgets, spent: int, carry: Sequence[np.ndarray], deadline: Deadline
) -> list[np.ndarray] | None:
    """A feasible sequence of the window ``t`` to ``e - 1``: the carried trees, then myopic trees to its end."""
    m = runner.mission
    seq = [np.asarray(x) for x in carry[: e - t]]
    p, b, s = parent, budgets, spent
    for j, tree in enumerate(seq):  # the state after the carried trees
        ev = evaluate(runner.instance(t + j, p, b, s), tree, root=m.nodes[m.root_index])
        if not ev.feasible:
            seq = seq[:j]
            break
        p, b, s = ev.parent, after_move(b, ev.movement), s + ev.total_hops
    if len(seq) < e - t:
        more, why = runner.rollout(t + len(seq), p, b, s, deadline, stop=e)
        if why is not None:
            return None
        seq += more
    return seq


def plan_exact(
    runner: PhaseRunner, settings: Any, phase_bounds: Sequence[float] | None
) -> tuple[JointResult, list[np.ndarray] | None]:
    """The joint MILP over the whole mission from ``Gi``, started from the myopic sequence."""
    m = runner.mission
    deadline = runner.deadline
    P = len(m.phases)
    start, why = runner.rollout(0, None, None, 0, deadline.share(0.3))
    seq = start if why is None and len(start) == P else None
    got = solve_window(
        Window.of_state(m, 0, P, None, None, 0),
        deadline=deadline,
        settings=settings,
        start=seq,
        phase_bounds=phase_bounds,
    )
    return got, seq
