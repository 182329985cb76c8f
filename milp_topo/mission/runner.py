"""Phase solves for the mission policies: one rooted problem at a time, through :func:`milp_topo.solve`.

:class:`PhaseRunner` builds phase ``t``'s rooted problem from a state (tree, energy
left, team hops spent), solves it with the policy's method (each problem once: a
cache), applies the rule of moves that gain nothing (``PROBLEM.md`` section 10) and
rolls phases forward one by one (``myopic``, ``reserve`` and the starts of the
joint MILP).  Every policy shares one runner, so the mission's bound and the
policy solve a problem they share once.

References
----------
.. [1] ``PROBLEM.md`` section 10; ``models/mission.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.contract.result import Deadline, Status, Termination
from ..core.contract.solution import Solution
from ..core.instance.instance import Instance
from ..core.tolerances import SAME_TRAFFIC_RTOL
from ..core.tree.evaluate import Evaluation, evaluate
from ..dispatch import solve
from .model import Mission
from .window import after_move

__all__ = ["PhaseRunner"]


@dataclass
class PhaseRunner:
    """Phase solves through :func:`milp_topo.solve`, with the tie rule and the time shares.

    Attributes
    ----------
    mission : Mission
    method : str
        The method of every phase's solve.
    tie_break : bool
        With an exact method, re-solve a proven phase with one hop fewer in all while
        the traffic stays equal (:data:`~milp_topo.core.tolerances.SAME_TRAFFIC_RTOL`).
    options : dict
        The method's options.
    seed : int or None
    deadline : Deadline
        The policy's whole time.
    timed_out : bool
        Some stage stopped on its time share.
    solves : int
        Solves run (a cached problem counts once).
    """

    mission: Mission
    method: str
    tie_break: bool
    options: dict[str, Any]
    seed: int | None
    deadline: Deadline
    timed_out: bool = False
    solves: int = 0
    floors: dict = field(default_factory=dict)  # each phase's Gomory-Hu value, once
    _cache: dict = field(default_factory=dict)

    def instance(self, t: int, parent, budgets, spent: int, cap: int | None = None) -> Instance:
        """Phase ``t``'s rooted problem from ``parent``, ``budgets`` left, ``spent`` team hops (``cap``: tighter)."""
        team = self.mission.team_cap(t, spent)
        if cap is not None:
            team = cap if team is None else min(team, cap)
        return self.mission.phase_instance(t, parent, budgets, max_total_hops=team)

    def solve(self, inst: Instance, deadline: Deadline) -> Solution:
        """``solve`` on a phase's problem; the same problem is solved once."""
        key = (inst.name, inst.edges, inst.budgets, inst.max_total_hops, inst.max_degree)
        if key in self._cache:
            return self._cache[key]
        left = deadline.remaining()
        self.solves += 1
        sol = solve(
            inst,
            method=self.method,
            seed=self.seed,
            time_limit=None if left is None else max(left, 0.01),
            **self.options,
        )
        if sol.termination == Termination.TIME_LIMIT:
            self.timed_out = True
        self._cache[key] = sol
        return sol

    def best_tree(self, inst: Instance, deadline: Deadline) -> Evaluation | Solution:
        """The phase's preferred tree (an Evaluation), or the Solution without a tree."""
        sol = self.solve(inst, deadline)
        if not sol.has_tree:
            return sol
        best = sol
        while self.tie_break and best.status == Status.OPTIMAL and best.total_hops > 0 and not deadline.expired():
            fewer = self.solve(inst.with_limits(max_total_hops=best.total_hops - 1), deadline)
            if fewer.has_tree and fewer.objective <= best.objective * (1 + SAME_TRAFFIC_RTOL):
                best = fewer
            else:
                break
        stay = evaluate(inst, inst.initial_parent(inst.root_index()))
        if stay.feasible and best.objective >= stay.cost * (1 - SAME_TRAFFIC_RTOL):
            return stay  # moving gains nothing: keep the energy
        return best.evaluation

    def stay(self, t: int, parent, budgets, spent: int) -> Evaluation | None:
        """Phase ``t`` keeping its initial tree, when that meets the phase's limits (else ``None``)."""
        inst = self.instance(t, parent, budgets, spent)
        kept = evaluate(inst, inst.initial_parent(inst.root_index()))
        return kept if kept.feasible else None

    def rollout(
        self, t0: int, parent, budgets, spent: int, deadline: Deadline, *, reserve=None, stop: int | None = None
    ) -> tuple[list[np.ndarray], str | None]:
        """Trees for phases ``t0`` to ``stop - 1`` (default: to the end) chosen one by one.

        ``reserve``: per-phase shares of the team's energy left (the ``reserve`` policy).
        Out of time, a phase keeps its tree when that meets its limits.  Returns the
        trees and, when some phase has none, why.
        """
        trees: list[np.ndarray] = []
        P = len(self.mission.phases) if stop is None else stop
        n = self.mission.n
        budgets = self.mission.base.budgets if budgets is None else budgets
        root = self.mission.root_index
        for t in range(t0, P):
            if deadline.expired():
                kept = self.stay(t, parent, budgets, spent)
                if kept is not None:  # out of time: the phase keeps its tree (no solve, no hop)
                    self.timed_out = True
                    trees.append(kept.parent)
                    parent = kept.parent
                    continue
            cap = None
            if reserve is not None:
                energy = sum(2 * n if b is None else b for v, b in enumerate(budgets) if v != root)
                cap = math.floor(reserve[t] * energy)
            inst = self.instance(t, parent, budgets, spent, cap)
            got = self.best_tree(inst, deadline.share(1.0 / (P - t)))
            if isinstance(got, Solution):
                return trees, f"phase {self.mission.phases[t].name!r}: {got.reason or 'no tree'}"
            trees.append(got.parent)
            parent = got.parent
            budgets = after_move(budgets, got.movement)
            spent += got.total_hops
        return trees, None

    def weighted(self, t0: int, parent, budgets, spent: int, trees) -> float:
        """``sum_{t >= t0} d_t T_t(G_t)`` of ``trees`` from a state, in the mission's normalised unit."""
        m = self.mission
        total = 0.0
        budgets = m.base.budgets if budgets is None else budgets
        for k, tree in enumerate(trees):
            t = t0 + k
            inst = m.phase_instance(t, parent, budgets, max_total_hops=m.team_cap(t, spent))
            ev = evaluate(inst, tree, root=m.nodes[m.root_index])
            total += m.phases[t].duration * ev.cost
            budgets = after_move(budgets, ev.movement)
            parent, spent = ev.parent, spent + ev.total_hops
        return total
