"""Policies that plan a mission: ``myopic``, ``reserve``, ``lookahead``, ``rolling``, ``exact`` and ``dp``.

Each policy chooses the tree of every phase; :func:`run_mission` then replays the
sequence with the one evaluator and the schedule simulator
(:func:`milp_topo.mission.result.replay`), adds the mission's lower bound
(:mod:`milp_topo.mission.bounds`) and sets the status by the one rule,
:func:`milp_topo.core.contract.solution.decide_status`.  Phases are solved through
:func:`milp_topo.solve` with any method of :data:`milp_topo.METHODS`.

- ``myopic``: each phase solved with everything left (the baseline).
- ``reserve``: each phase may spend at most a fraction of the team's energy left
  (``fraction``, or by default ``d_t / sum_{s >= t} d_s``, the phase's share of
  the time still to come); the last phase may spend everything.
- ``lookahead``: each phase's tree among its traffic/hops Pareto points, scored by
  its weighted traffic plus the bound of the later phases from what it leaves
  (:mod:`milp_topo.mission.lookahead`), or (``score="rolling"``) plus the rolling
  policy's plan of the later phases, keeping the best whole plan found
  (:mod:`milp_topo.mission.rollout`).
- ``rolling``: the next ``window`` phases solved together by the joint MILP, the
  later ones valued by tail copies (``terminal``), the first kept
  (:mod:`milp_topo.mission.rolling`).
- ``exact``: the optimum over all tree sequences by the joint MILP
  (:mod:`milp_topo.mission.joint`), proven when HiGHS proves it, any ``n``.
- ``dp``: the optimum by the dynamic program over (tree, energy left), ``n <= 7``
  (:mod:`milp_topo.mission.exact`): the ground truth the joint MILP is tested against.

References
----------
.. [1] ``PROBLEM.md`` section 10; ``models/mission.md``.
"""

from __future__ import annotations

import math
import time
from typing import Any

from ..core.contract.result import Deadline, Status, Termination
from ..core.contract.solution import decide_status
from ..dispatch import check_seed, check_time_limit
from ..errors import OptionError, SolverBug
from ..registry import method_spec
from .bounds import mission_lower_bound
from .model import Mission
from .result import MissionResult, replay
from .runner import PhaseRunner

__all__ = ["POLICIES", "POLICY_OPTIONS", "SCORES", "SOLVING_POLICIES", "TERMINALS", "run_mission"]

#: The policies of :func:`run_mission`, by name.
POLICIES = ("myopic", "reserve", "lookahead", "rolling", "exact", "dp")
#: The policies that solve phases one at a time with ``method`` (and take the method's options).
SOLVING_POLICIES = ("myopic", "reserve", "lookahead", "rolling")
#: The one rule for policy options, each applying to these policies only (``method`` and the
#: method's own options to every policy that solves phases; ``exact`` and ``dp`` plan the whole mission).
POLICY_OPTIONS: dict[str, tuple[str, ...]] = {
    "method": SOLVING_POLICIES,
    "fraction": ("reserve",),
    "candidates": ("lookahead",),
    "window": ("rolling", "lookahead"),
    "terminal": ("rolling", "lookahead"),
    "score": ("lookahead",),
    "bound_window": SOLVING_POLICIES,
}
#: ``rolling``'s values of the phases after its window (``models/mission.md``).
TERMINALS = ("bound", "none")
#: How ``lookahead`` scores a candidate: the bound of the later phases, or a roll-out of ``rolling``.
SCORES = ("bound", "rolling")
DEFAULT_CANDIDATES = 5
DEFAULT_WINDOW = 2
DEFAULT_TERMINAL = "bound"


def run_mission(
    mission: Mission,
    *,
    policy: str = "myopic",
    method: str | None = None,
    time_limit: float | None = None,
    seed: int | None = None,
    fraction: float | None = None,
    candidates: int | None = None,
    window: int | None = None,
    terminal: str | None = None,
    score: str | None = None,
    bound_window: int | None = None,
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
        The method of every phase's solve (default ``milp``), for the policies of
        :data:`SOLVING_POLICIES`.
    time_limit : float, optional
        Seconds for the whole mission (shared out over the bound and the phases).
    seed : int, optional
        Passed to every solve.
    fraction : float, optional
        ``reserve``: the share of the energy left that a phase may spend, in ``(0, 1]``.
    candidates : int, optional
        ``lookahead``: the most Pareto points tried per phase (``>= 1``, default 5).
    window : int, optional
        ``rolling``: the phases solved together (``>= 1``, default 2); ``lookahead``
        with ``score="rolling"``: the base policy's (default ``max(1, min(2, P - 2))``,
        so that its first window leaves two phases to the tail).
    terminal : str, optional
        ``rolling``: how the phases after the window count (one of :data:`TERMINALS`):
        ``"bound"`` (default), each of them a tail copy of the window's joint MILP
        reached from the window's last tree with the energy the window leaves (a lower
        bound on their cost as a function of the energy kept); ``"none"``, not at all.
        ``lookahead`` with ``score="rolling"``: the base policy's.
    score : str, optional
        ``lookahead``: how a candidate is scored (one of :data:`SCORES`): ``"bound"``
        (default), its traffic plus the bound of the later phases from what it leaves;
        ``"rolling"``, its traffic plus the ``rolling`` policy's sequence of the later
        phases from there (a fortified roll-out, :mod:`milp_topo.mission.rollout`).
    bound_window : int, optional
        Phases per run of the mission's lower bound (``>= 1``, default 1: each phase
        from ``Gi`` alone; more: runs solved by the joint MILP, a stronger bound).
    tie_break : bool
        With an exact ``method``, re-solve with one hop fewer in all while the
        traffic stays equal, so that no hop is spent for nothing (``PROBLEM.md``
        section 10).  A tree that gains nothing over the phase's initial tree is
        always replaced by it.
    **options
        The method's declared options.

    Returns
    -------
    MissionResult

    Raises
    ------
    OptionError
        On an unknown policy or method, a bad time limit, fraction, candidate count
        or window, or an option given to a policy that does not use it (one rule,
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
    given = {"method": method, "fraction": fraction, "candidates": candidates, "window": window}
    given["terminal"] = terminal
    given["score"] = score
    given["bound_window"] = bound_window
    given.update((k, v) for k, v in options.items())
    for name, value in given.items():
        users = POLICY_OPTIONS.get(name, SOLVING_POLICIES)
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
    candidates = _count("candidates", DEFAULT_CANDIDATES if candidates is None else candidates)
    if window is None and policy == "lookahead":
        # the base policy's largest window (at most 2) that leaves two phases to the tail copies, so
        # that its first window is never the exact method on the whole mission
        window = max(1, min(DEFAULT_WINDOW, len(mission.phases) - 2))
    window = _count("window", DEFAULT_WINDOW if window is None else window)
    if terminal is not None and terminal not in TERMINALS:
        raise OptionError("terminal", f"expected one of {', '.join(TERMINALS)}, got {terminal!r}")
    terminal = DEFAULT_TERMINAL if terminal is None else terminal
    if score is not None and score not in SCORES:
        raise OptionError("score", f"expected one of {', '.join(SCORES)}, got {score!r}")
    if policy == "lookahead" and score != "rolling":
        for name, value in (("window", given["window"]), ("terminal", given["terminal"])):
            if value is not None:
                raise OptionError(name, "applies to lookahead only with score 'rolling' (its base policy)")
    bound_window = _count("bound_window", 1 if bound_window is None else bound_window)
    # The policy stops at 85% of the limit (every solve may overrun its share by its final
    # check), less the final replay of every phase, measured on the first phase's initial tree.
    deadline = Deadline.after(None if limit is None else 0.85 * limit - _replay_reserve(mission, limit))
    runner = PhaseRunner(mission, spec.name, spec.exact and tie_break, options, seed, deadline)
    settings = _settings(seed)
    if policy == "dp":
        from .exact import solve_exact

        found = solve_exact(mission, deadline=deadline)
        info = dict(found.info)
        lower = None
        if not found.proven:  # stopped by its work or time limit: the phase bound says how far it may be
            lower, parts, _ = mission_lower_bound(mission, runner, Deadline.after(5.0))
            info["bound_parts"] = parts
        return _finish(mission, policy, "enumeration", found.trees, found.reason, t0, runner, found.proven, info, lower)
    share = deadline.share(0.25 if policy in ("exact", "lookahead", "rolling") else 0.4)
    lower, parts, lbs = mission_lower_bound(mission, runner, share, window=bound_window, settings=settings)
    info: dict[str, Any] = {"bound_parts": parts}
    if policy == "exact":
        from .rolling import plan_exact

        got, start = plan_exact(runner, settings, lbs)
        info.update(joint=got.info, bound_window=len(mission.phases))
        trees = got.trees if got.trees is not None else (start or [])
        lower = max(lower, got.bound * mission.flow_scale)
        reason = got.info.get("reason") if got.trees is None else None
        runner.timed_out |= got.time_limited and not got.proven
        return _finish(mission, policy, "joint-milp", trees, reason, t0, runner, got.proven, info, lower)
    info["bound_window"] = bound_window
    if policy == "myopic":
        trees, reason = runner.rollout(0, None, None, 0, deadline)
    elif policy == "reserve":
        trees, reason = runner.rollout(0, None, None, 0, deadline, reserve=_reserve_shares(mission, fraction))
        info["fraction"] = fraction
    elif policy == "lookahead" and score == "rolling":
        from .rollout import plan_rollout

        trees, reason, done = plan_rollout(runner, candidates, window, settings, terminal)
        first = done.pop("bound", None)
        info.update(candidates=candidates, score=score, window=window, terminal=terminal, **done)
        lower = _first_window_bound(mission, info, lower, first)
    elif policy == "lookahead":
        from .lookahead import plan_lookahead

        trees, reason = plan_lookahead(runner, candidates)
        info.update(candidates=candidates, score="bound")
    else:
        from .rolling import plan_rolling

        trees, reason, done = plan_rolling(runner, window, settings, terminal, deadline=runner.deadline)
        first = done.pop("bound", None)
        info.update(window=window, **done)
        lower = _first_window_bound(mission, info, lower, first)
    return _finish(mission, policy, spec.name, trees, reason, t0, runner, False, info, lower)


def _first_window_bound(mission: Mission, info: dict, lower: float, first: float | None) -> float:
    """The mission's bound raised by rolling's first window (normalised ``first``), which sees every phase from Gi.

    Its model (the window's chain, each later phase a tail copy from the chain's last
    tree) is a relaxation of the mission (``models/mission.md``), so its dual bound holds.
    """
    if first is None or not math.isfinite(first) or first * mission.flow_scale <= lower:
        return lower
    value = float(first) * mission.flow_scale
    info["bound_parts"].append(
        {
            "phases": [p.name for p in mission.phases],
            "weighted_bound": value,
            "source": "rolling's first window and its tail copies (joint MILP)",
        }
    )
    return value


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise OptionError(name, f"expected an integer >= 1, got {value!r}")
    return int(value)


def _settings(seed: int | None) -> Any:
    """The joint MILP's HiGHS settings (the seed of the run; HiGHS's own threads)."""
    from ..exact.milp.settings import MilpSettings

    return MilpSettings.checked(seed=0 if seed is None else seed)


def _replay_reserve(mission: Mission, limit: float | None) -> float:
    """Seconds to keep for the final replay (evaluator and simulator on every phase): at most half the limit."""
    if limit is None:
        return 0.0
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


def _finish(mission, policy, method, trees, reason, t0, runner, proven, info, bound=None) -> MissionResult:
    """Replay the sequence, add the bound, set the status by the one rule (``decide_status``)."""
    phases = replay(mission, trees)
    if any(not p.feasible for p in phases):
        bad = next(p for p in phases if not p.feasible)
        raise SolverBug(f"policy {policy!r} chose an infeasible tree in phase {bad.name!r}")
    complete = len(phases) == len(mission.phases)
    total = sum(p.weighted for p in phases) if complete else math.inf
    if proven:
        termination = Termination.PROVEN
        lower = total
    else:
        lower = 0.0 if bound is None else float(bound)
        termination = Termination.TIME_LIMIT if runner.timed_out or runner.deadline.expired() else Termination.COMPLETED
        if info.get("stopped") in ("node_limit", "time_limit"):
            termination = Termination(info["stopped"])
    if complete:
        lower = min(lower, total)
    status = decide_status(has_tree=complete, termination=termination, objective=total, bound=lower)
    if status == Status.OPTIMAL and not proven:
        info["optimal_by"] = "bound"
    info["solves"] = runner.solves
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
