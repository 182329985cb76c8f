"""Policies that plan a mission phase by phase: ``myopic``, ``reserve``, ``lookahead`` (and ``exact``).

Each policy chooses the tree of every phase; :func:`run_mission` then replays the
sequence with the one evaluator and the schedule simulator
(:func:`milp_topo.mission.result.replay`), adds the mission's lower bound
(:mod:`milp_topo.mission.bounds`) and sets the status.  Every phase is solved
through :func:`milp_topo.solve` with any method of :data:`milp_topo.METHODS`.

- ``myopic``: each phase solved with everything left (the baseline).
- ``reserve``: each phase may spend at most a fraction of the team's energy left
  (``fraction``, or by default ``d_t / sum_{s >= t} d_s``, the phase's share of
  the time still to come); the last phase may spend everything.
- ``lookahead``: the candidates are the phase's traffic/total-hops Pareto points
  (:func:`milp_topo.experiments.pareto.pareto_frontier`), at most
  ``candidates`` of them spread over the frontier; each is scored by its own
  weighted traffic plus a ``myopic`` roll-out of the later phases; the best is
  kept and the next phase re-plans.
- ``exact``: the optimum over all tree sequences (:mod:`milp_topo.mission.exact`).

References
----------
.. [1] ``PROBLEM.md`` section 10; ``models/mission.md``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.contract.result import Deadline, Status, Termination
from ..core.contract.solution import Solution
from ..core.instance.instance import Instance
from ..core.tree.evaluate import Evaluation, evaluate
from ..dispatch import check_seed, check_time_limit, solve
from ..errors import OptionError
from ..registry import method_spec
from .bounds import mission_lower_bound
from .model import Mission
from .result import BOUND_RTOL, MissionResult, replay

__all__ = ["POLICIES", "POLICY_OPTIONS", "run_mission", "RTOL"]

#: The policies of :func:`run_mission`, by name.
POLICIES = ("myopic", "reserve", "lookahead", "exact")
#: The one rule for policy options: each applies to these policies only (``method`` and the
#: method's own options to every policy that solves phases; ``exact`` enumerates).
POLICY_OPTIONS: dict[str, tuple[str, ...]] = {
    "method": ("myopic", "reserve", "lookahead"),
    "fraction": ("reserve",),
    "candidates": ("lookahead",),
}
#: Traffic equal within this relative tolerance is a tie (``PROBLEM.md`` section 10): the fewer hops win.
RTOL = 1e-9


def run_mission(
    mission: Mission,
    *,
    policy: str = "myopic",
    method: str | None = None,
    time_limit: float | None = None,
    seed: int | None = None,
    fraction: float | None = None,
    candidates: int | None = None,
    tie_break: bool = True,
    **options: Any,
) -> MissionResult:
    """Plan ``mission`` with ``policy``, each phase solved by ``method``.

    Parameters
    ----------
    mission : Mission
    policy : str
        One of :data:`POLICIES`.
    method : str, optional
        The method of every phase's solve (default ``milp``); not with
        ``exact``, which enumerates instead.
    time_limit : float, optional
        Seconds for the whole mission (shared out over the phases).
    seed : int, optional
        Passed to every solve.
    fraction : float, optional
        ``reserve``: the share of the energy left that a phase may spend, in ``(0, 1]``.
    candidates : int, optional
        ``lookahead``: the most Pareto points tried per phase (``>= 1``, default 5).
    tie_break : bool
        With an exact ``method``, re-solve with one hop fewer in all while the
        traffic stays equal (within :data:`RTOL`), so that no hop is spent for
        nothing (``PROBLEM.md`` section 10).  A tree that gains nothing over the
        phase's initial tree is always replaced by it.
    **options
        The method's declared options.

    Returns
    -------
    MissionResult

    Raises
    ------
    OptionError
        On an unknown policy or method, a bad time limit, fraction or candidate
        count, or an option given to a policy that does not use it (one rule,
        :data:`POLICY_OPTIONS`).

    Examples
    --------
    >>> from milp_topo.mission.model import mission_from_dict
    >>> m = mission_from_dict({"nodes": [0, 1, 2], "edges": [[0, 1], [1, 2]], "root": 0, "default_budget": 1,
    ...     "phases": [{"flows": [{"source": 0, "target": 2, "rate": 4.0}]}]})
    >>> r = run_mission(m)
    >>> r.total, str(r.status), r.total_hops
    (4.0, 'optimal', 1)
    """
    t0 = time.perf_counter()
    if not isinstance(mission, Mission):
        raise TypeError(f"run_mission() needs a Mission (see read_mission), got {type(mission).__name__}")
    if policy not in POLICIES:
        raise OptionError("policy", f"unknown policy {policy!r} (choose from {', '.join(POLICIES)})")
    given = {"method": method, "fraction": fraction, "candidates": candidates}
    given.update((k, v) for k, v in options.items())
    for name, value in given.items():
        users = POLICY_OPTIONS.get(name, ("myopic", "reserve", "lookahead"))
        if value is not None and policy not in users:
            names = users[0] if len(users) == 1 else f"{', '.join(users[:-1])} and {users[-1]}"
            plural = "policy" if len(users) == 1 else "policies"
            raise OptionError(name, f"applies to the {names} {plural}, not {policy!r}")
    spec = method_spec("milp" if method is None else method)
    limit = check_time_limit(time_limit)
    seed = check_seed(seed)
    if fraction is not None:
        ok = isinstance(fraction, int | float) and not isinstance(fraction, bool) and 0 < float(fraction) <= 1
        if not ok:
            raise OptionError("fraction", f"expected a number in (0, 1], got {fraction!r}")
    if candidates is None:
        candidates = 5
    if isinstance(candidates, bool) or not isinstance(candidates, int) or candidates < 1:
        raise OptionError("candidates", f"expected an integer >= 1, got {candidates!r}")
    # The policy stops at 85% of the limit (every solve may overrun its share by its final
    # check), less the final replay of every phase, measured on the first phase's initial tree.
    deadline = Deadline.after(None if limit is None else 0.85 * limit - _replay_reserve(mission, limit))
    runner = _Runner(mission, spec.name, spec.exact and tie_break, options, seed, deadline)
    if policy == "exact":
        from .exact import solve_exact

        found = solve_exact(mission, deadline=deadline)
        return _finish(
            mission,
            policy,
            "enumeration",
            found.trees,
            found.reason,
            t0,
            runner,
            proven=found.proven,
            timed_out=found.timed_out,
            info=found.info,
        )
    bound = mission_lower_bound(mission, runner)  # first, so that it has its share of the time
    if policy == "myopic":
        trees, reason = runner.rollout(0, None, None, 0, deadline)
    elif policy == "reserve":
        trees, reason = runner.rollout(0, None, None, 0, deadline, reserve=_reserve_shares(mission, fraction))
    else:
        trees, reason = runner.lookahead(candidates)
    info = (
        {"fraction": fraction} if policy == "reserve" else {"candidates": candidates} if policy == "lookahead" else {}
    )
    return _finish(mission, policy, spec.name, trees, reason, t0, runner, info=info, bound=bound)


def _replay_reserve(mission: Mission, limit: float) -> float:
    """Seconds to keep for the final replay (evaluator and simulator on every phase): at most half the limit."""
    t = time.perf_counter()
    replay(mission, [mission.base.initial_parent(mission.root_index)])
    return min(1.5 * (time.perf_counter() - t) * len(mission.phases), 0.5 * limit)


def _reserve_shares(mission: Mission, fraction: float | None) -> list[float]:
    """The share of the energy left that each phase may spend; the last phase may spend it all."""
    d = mission.durations
    if fraction is not None:
        shares = [float(fraction)] * len(d)
    else:
        shares = [float(d[t] / d[t:].sum()) for t in range(len(d))]
    shares[-1] = 1.0
    return shares


@dataclass
class _Runner:
    """Phase solves through :func:`milp_topo.solve`, with the tie rule and the time shares."""

    mission: Mission
    method: str
    tie_break: bool
    options: dict[str, Any]
    seed: int | None
    deadline: Deadline
    timed_out: bool = False
    solves: int = 0
    _cache: dict = field(default_factory=dict)

    def instance(self, t: int, parent, budgets, spent: int, cap: int | None = None) -> Instance:
        team = self.mission.team_cap(t, spent)
        if cap is not None:
            team = cap if team is None else min(team, cap)
        return self.mission.phase_instance(t, parent, budgets, max_total_hops=team)

    def _solve(self, inst: Instance, deadline: Deadline) -> Solution:
        """``solve`` on the phase's problem; the same problem is solved once (the bound's phase 1 is myopic's)."""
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
        sol = self._solve(inst, deadline)
        if not sol.has_tree:
            return sol
        best = sol
        while self.tie_break and best.status == Status.OPTIMAL and best.total_hops > 0 and not deadline.expired():
            fewer = self._solve(inst.with_limits(max_total_hops=best.total_hops - 1), deadline)
            if fewer.has_tree and fewer.objective <= best.objective * (1 + RTOL):
                best = fewer
            else:
                break
        stay = evaluate(inst, inst.initial_parent(inst.root_index()))
        if stay.feasible and best.objective >= stay.cost * (1 - RTOL):
            return stay  # moving gains nothing: keep the energy
        return best.evaluation

    def rollout(self, t0: int, parent, budgets, spent: int, deadline: Deadline, *, reserve=None):
        """Trees for phases ``t0..P-1`` chosen one by one (``reserve``: per-phase shares of the energy)."""
        trees: list[np.ndarray] = []
        P = len(self.mission.phases)
        n = self.mission.n
        budgets = self.mission.base.budgets if budgets is None else budgets
        root = self.mission.root_index
        for t in range(t0, P):
            if deadline.expired():
                stay = self._stay(t, parent, budgets, spent)
                if stay is not None:  # out of time: the phase keeps its tree (no solve, no hop)
                    self.timed_out = True
                    trees.append(stay.parent)
                    parent = stay.parent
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
            budgets = tuple(None if b is None else b - int(got.movement[v]) for v, b in enumerate(budgets))
            spent += got.total_hops
        return trees, None

    def _stay(self, t: int, parent, budgets, spent: int) -> Evaluation | None:
        """Phase ``t`` keeping its initial tree, when that meets the phase's limits (else ``None``)."""
        inst = self.instance(t, parent, budgets, spent)
        stay = evaluate(inst, inst.initial_parent(inst.root_index()))
        return stay if stay.feasible else None

    def lookahead(self, k: int):
        from ..experiments.pareto import pareto_frontier

        m = self.mission
        P = len(m.phases)
        parent, budgets, spent = None, m.base.budgets, 0
        trees: list[np.ndarray] = []
        for t in range(P):
            if self.deadline.expired():
                # out of time: the later phases as myopic would plan them with none (each keeps its tree)
                rest, why = self.rollout(t, parent, budgets, spent, self.deadline)
                return trees + rest, why
            phase_deadline = self.deadline.share(1.0 / (P - t))
            inst = self.instance(t, parent, budgets, spent)
            if t == P - 1:
                got = self.best_tree(inst, phase_deadline)
                if isinstance(got, Solution):
                    return trees, f"phase {m.phases[t].name!r}: {got.reason or 'no tree'}"
                trees.append(got.parent)
                break
            left = phase_deadline.share(0.3).remaining()
            frontier = pareto_frontier(
                inst, method=self.method, time_limit=None if left is None else max(left, 0.01), **self.options
            )
            self.solves += frontier.solves
            self.timed_out |= not frontier.complete
            points = list(frontier.points)
            if not points:
                return trees, f"phase {m.phases[t].name!r}: no tree meets the phase's limits"
            if len(points) > k:
                points = [points[int(i)] for i in np.unique(np.round(np.linspace(0, len(points) - 1, k)))]
            best = None
            for j, p in enumerate(points):
                if best is not None and phase_deadline.expired():
                    break  # the phase's time is spent: the best candidate scored so far
                ev = p.solution.evaluation
                after = tuple(None if b is None else b - int(ev.movement[v]) for v, b in enumerate(budgets))
                share = phase_deadline.share(1.0 / (len(points) - j))
                later, why = self.rollout(t + 1, ev.parent, after, spent + ev.total_hops, share)
                if why is not None:
                    continue
                score = m.phases[t].duration * ev.cost + _weighted(
                    m, t + 1, ev.parent, after, spent + ev.total_hops, later
                )
                key = (score, ev.total_hops)
                if (
                    best is None
                    or key[0] < best[0][0] * (1 - RTOL)
                    or (key[0] <= best[0][0] * (1 + RTOL) and key[1] < best[0][1])
                ):
                    best = (key, ev, after)
            if best is None:
                return trees, f"phase {m.phases[t].name!r}: no candidate has a feasible continuation"
            _, ev, after = best
            trees.append(ev.parent)
            parent, budgets, spent = ev.parent, after, spent + ev.total_hops
        return trees, None


def _weighted(mission: Mission, t0: int, parent, budgets, spent: int, trees) -> float:
    """``sum_{t >= t0} d_t T_t(G_t)`` in the mission's normalised unit, phase instances rebuilt along the way."""
    total = 0.0
    for k, tree in enumerate(trees):
        t = t0 + k
        inst = mission.phase_instance(t, parent, budgets, max_total_hops=mission.team_cap(t, spent))
        ev = evaluate(inst, tree, root=mission.nodes[mission.root_index])
        total += mission.phases[t].duration * ev.cost
        budgets = tuple(None if b is None else b - int(ev.movement[v]) for v, b in enumerate(budgets))
        parent, spent = ev.parent, spent + ev.total_hops
    return total


def _finish(mission, policy, method, trees, reason, t0, runner, *, proven=False, timed_out=None, info=None, bound=None):
    """Replay the sequence, add the bound, set the status (optimal only when proven)."""
    phases = replay(mission, trees)
    if any(not p.feasible for p in phases):
        from ..errors import SolverBug

        bad = next(p for p in phases if not p.feasible)
        raise SolverBug(f"policy {policy!r} chose an infeasible tree in phase {bad.name!r}")
    timed_out = runner.timed_out or runner.deadline.expired() if timed_out is None else timed_out
    complete = len(phases) == len(mission.phases)
    if proven:
        lower = sum(p.weighted for p in phases) if complete else math.inf
        bound_parts = None
    else:
        lower, bound_parts = bound if bound is not None else mission_lower_bound(mission, runner)
    info = dict(info or {})
    if bound_parts is not None:
        info["bound_parts"] = bound_parts
    info["solves"] = runner.solves
    if not complete:
        status = Status.INFEASIBLE
        termination = Termination.PROVEN if proven else (Termination.TIME_LIMIT if timed_out else Termination.COMPLETED)
    else:
        total = sum(p.weighted for p in phases)
        lower = min(lower, total)
        if proven:
            status, termination = Status.OPTIMAL, Termination.PROVEN
        else:
            termination = Termination.TIME_LIMIT if timed_out else Termination.COMPLETED
            if info.get("stopped") == "node_limit":
                termination = Termination.NODE_LIMIT
            status = Status.OPTIMAL if lower >= total * (1 - BOUND_RTOL) else Status.FEASIBLE
            if status == Status.OPTIMAL:
                info["optimal_by"] = "bound"
    return MissionResult(
        mission=mission,
        policy=policy,
        method=method,
        phases=tuple(phases),
        lower_bound=float(lower),
        status=status,
        termination=termination,
        seconds=time.perf_counter() - t0,
        info=info,
        reason=reason,
    )
