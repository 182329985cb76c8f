"""Policies built on the joint MILP: ``rolling`` (the next ``k`` phases together) and ``exact`` (all of them).

- ``rolling``: at phase ``t`` the window of phases ``t .. t + k - 1`` is solved by
  the joint MILP (:func:`milp_topo.mission.joint.solve_window`) from the state the
  earlier phases left; phase ``t``'s tree is kept and the window moves on.  Each
  window starts HiGHS from the previous window's later trees plus a myopic tree for
  each phase it lacks (the first window: a myopic roll-out).  With the terminal
  value (``terminal="bound"``, the default of :func:`~milp_topo.mission.run_mission`)
  every phase after the window is a *tail copy* in the same model, reached from the
  window's last tree with the energy the window leaves: a relaxation of the phases
  left (``models/mission.md``), so energy kept for a later phase counts.  Without it
  (``"none"``) a window spends energy as if the mission ended with it.  A window
  that leaves at most one phase to the tail is the exact method on the phases left
  (``first_window_exact`` says so for the first window); ``k >= P`` is ``exact``.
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


def plan_rolling(
    runner: PhaseRunner,
    k: int,
    settings: Any,
    terminal: str = "none",
    *,
    state: tuple[int, Any, Any, int] | None = None,
    carry: Sequence[np.ndarray] = (),
    deadline: Deadline,
) -> tuple[list[np.ndarray], str | None, dict]:
    """The trees ``rolling`` chooses with windows of ``k`` phases, why it stopped early, and what it did.

    ``terminal``: ``"none"``, the window alone (it spends energy as if the mission
    ended with it); ``"bound"``, every phase after the window is a tail copy of the
    window's joint MILP (``chain = k``), its tree reached from the window's last tree
    with the energy the window leaves: a lower bound on those phases' cost as a
    function of the energy each robot keeps, so energy kept for a later phase counts.
    The first window's dual bound is then a valid bound on the whole mission
    (``info["bound"]``, normalised unit): the model is a relaxation of it.

    ``state``: ``(t0, parent, budgets, spent)`` to plan phases ``t0 ..`` from a state
    (default: the mission's start), ``carry`` a known sequence from it (a start for
    the first window), ``deadline`` its time (the runner's for the policy).  Returns the
    trees of phases ``t0 ..``.
    """
    m = runner.mission
    P = len(m.phases)
    if state is None:
        t0, parent, budgets, spent = 0, m.base.initial_parent(m.root_index), tuple(m.base.budgets), 0
    else:
        t0, parent, budgets, spent = state
        budgets = tuple(m.base.budgets if budgets is None else budgets)
        parent = m.base.initial_parent(m.root_index) if parent is None else parent
    trees: list[np.ndarray] = []
    carry = list(carry)
    proven = 0
    done: dict[str, Any] = {"terminal": terminal}
    for t in range(t0, P):
        if deadline.expired():
            rest, why = runner.rollout(t, parent, budgets, spent, deadline)
            return trees + rest, why, {**done, "windows_proven": proven}
        e = P if terminal == "bound" else min(t + k, P)
        chain = min(k, P - t)
        # each window's share of the time left in proportion to its phases (with tail copies the
        # windows shrink, P - t, P - t - 1, ..., 1 copies: the first gets 2 / (P - t + 1) of it)
        share = deadline.share(2.0 / (P - t + 1) if terminal == "bound" else 1.0 / (P - t))
        start = _start(runner, t, e, parent, budgets, spent, carry, share.share(0.3))
        got = solve_window(
            Window.of_state(m, t, e, parent, budgets, spent),
            deadline=share,
            settings=settings,
            start=start,
            chain=chain,
        )
        if t == t0:
            # every phase left in the window and at most one tail copy (whose move from the chain's
            # last tree is the real one): the first window is the exact method on the rest (said in the output)
            done["first_window_exact"] = e == P and P - t - chain <= 1
        if t == 0 and e == P:  # the first window sees every phase from Gi: its bound is the mission's
            done["bound"] = got.bound
        if got.trees is None:
            if got.infeasible:
                return trees, f"phase {m.phases[t].name!r}: {got.info.get('reason', 'no tree sequence')}", done
            rest, why = runner.rollout(t, parent, budgets, spent, deadline)
            return trees + rest, why, {**done, "windows_proven": proven}
        runner.timed_out |= got.time_limited and not got.proven
        proven += bool(got.proven)
        tree = got.trees[0]
        inst = runner.instance(t, parent, budgets, spent)
        ev = evaluate(inst, tree, root=m.nodes[m.root_index])
        trees.append(ev.parent)
        carry = list(got.trees[1:])
        parent, budgets, spent = ev.parent, after_move(budgets, ev.movement), spent + ev.total_hops
    return trees, None, {**done, "windows_proven": proven, "windows": P}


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
