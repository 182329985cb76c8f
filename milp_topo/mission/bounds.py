"""Lower bounds on a mission's optimum, valid whatever the policy: each phase from ``Gi``, and windows.

The triangle inequality on movement (``models/mission.md``, proven there): for trees
``A, B, C`` with one root and every robot ``v``, ``m(A -> C)(v) <= m(A -> B)(v) +
m(B -> C)(v)``.  By induction, the tree ``G_t`` of any feasible sequence is a
feasible final tree of phase ``t``'s rooted problem **from** ``Gi`` **with the whole
energy** ``h`` (and the mission's team energy; phase ``t``'s own team budget only for
``t = 1``, since it caps ``m_t`` alone).  So:

- **phases** (:func:`mission_lower_bound` with ``window = 1``): ``sum_t d_t LB_t``,
  ``LB_t`` any valid bound on that problem (the phase solve's ``lower_bound``: its
  optimum when proven, else the bound cascade's), at least the phase's Gomory-Hu
  value (eq. 3, valid for every tree);
- **windows** (``window = k``): the phases split into runs of ``k``; the trees of a run
  ``s .. e`` of any feasible sequence are a feasible sequence of the run *from*
  ``Gi`` *with the whole energy* (the move into ``G_s`` costs at most the moves before
  it, by the triangle inequality), so the run's optimum (the joint MILP,
  :mod:`milp_topo.mission.joint`, or its dual bound) bounds its part.  One run of all
  phases is the mission itself.

The window bound is at least the phase bound (a run's part is raised only where the
joint MILP's bound is higher).  Lagrangian multipliers on the shared energy are not
implemented (``models/mission.md``).

:func:`rest_bound` is the phase bound of the phases still to come from a state (a
tree and the energy left): the value ``lookahead`` gives the energy it keeps.

References
----------
.. [1] ``PROBLEM.md`` sections 4, 9 and 10; ``models/mission.md``; T. C. Hu,
   "Optimum communication spanning trees", SIAM J. Comput. 1974.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.bounds.gomory_hu import gomory_hu
from ..core.contract.result import Deadline, Status
from .model import Mission
from .runner import PhaseRunner
from .window import Window

__all__ = ["mission_lower_bound", "phase_floor", "phase_bound", "rest_bound"]


def phase_floor(mission: Mission, t: int, cache: dict | None = None) -> float:
    """The unconstrained optimum of phase ``t``'s flows, in the mission's normalised unit (kept in ``cache``)."""
    if cache is not None and t in cache:
        return cache[t]
    inst = mission.phase_instance(t)
    if inst.n <= 1 or not inst.flows.any():
        value = 0.0
    else:
        gh = gomory_hu(inst)
        value = float(min(gh.cost, gh.cut_sum))
    if cache is not None:
        cache[t] = value
    return value


def phase_bound(window: Window, runner: PhaseRunner, deadline: Deadline) -> tuple[float, str]:
    """A valid bound on the traffic of a one-phase window's tree (normalised unit) and where it comes from.

    The window's rooted problem solved by the runner's method; its ``lower_bound`` holds
    even when the solve stops early.  ``inf`` when the solve proves that no tree exists.
    """
    sol = runner.solve(window.instance(0), deadline)
    if sol.status == Status.INFEASIBLE and not math.isfinite(sol.lower_bound):
        return math.inf, f"phase alone ({sol.method}): no tree"
    proven = sol.status == Status.OPTIMAL
    return float(sol.lower_bound), f"phase alone ({sol.method}, {'optimum' if proven else 'bound'})"


def relaxed_phase_bounds(mission: Mission, runner: PhaseRunner, deadline: Deadline) -> tuple[list[float], list[str]]:
    """Each phase's bound from ``Gi`` with the whole energy (at least its Gomory-Hu value), normalised.

    Once ``deadline`` has passed, the phases left get their Gomory-Hu value alone (no solve).
    """
    P = len(mission.phases)
    values, sources = [], []
    for t in range(P):
        if deadline.expired():
            values.append(phase_floor(mission, t, runner.floors))
            sources.append("gomory-hu (out of time)")
            continue
        value, source = phase_bound(Window.relaxed(mission, t, t + 1), runner, deadline.share(1.0 / (P - t)))
        floor = phase_floor(mission, t, runner.floors)
        if floor > value:
            value, source = floor, "gomory-hu"
        values.append(value)
        sources.append(source)
    return values, sources


def mission_lower_bound(
    mission: Mission, runner: PhaseRunner, deadline: Deadline, *, window: int = 1, settings: Any = None
) -> tuple[float, list[dict[str, Any]], list[float]]:
    """The mission's bound in the user's units, its parts, and each phase's own bound (normalised).

    The parts: one per phase (``phase``, ``bound``: its traffic bound in the user's unit,
    ``source``), then one per run of the window bound that raised the sum (``phases``,
    ``weighted_bound``: the run's bound on ``sum d_t T_t``, ``source``).

    ``window``: phases per run of the window bound (1: the phase bound alone); runs
    of two or more phases are solved by the joint MILP within ``deadline`` (each keeps
    the larger of its dual bound and its phases' bounds).  ``inf`` when some phase
    has no tree.
    """
    scale = mission.flow_scale
    P = len(mission.phases)
    d = mission.durations
    share = deadline.share(0.5) if window > 1 else deadline
    lbs, sources = relaxed_phase_bounds(mission, runner, share)
    parts = [{"phase": mission.phases[t].name, "bound": lbs[t] * scale, "source": sources[t]} for t in range(P)]
    if any(math.isinf(b) for b in lbs):
        return math.inf, parts, lbs
    total = float(np.dot(d, lbs))
    if window > 1:
        from .joint import solve_window

        runs = [(s, min(s + window, P)) for s in range(0, P, window)]
        for k, (s, e) in enumerate(runs):
            if e - s < 2 or deadline.expired():
                continue
            got = solve_window(
                Window.relaxed(mission, s, e),
                deadline=deadline.share(1.0 / (len(runs) - k)),
                settings=settings,
                phase_bounds=lbs[s:e],
            )
            own = float(np.dot(d[s:e], lbs[s:e]))
            if got.bound > own:
                total += got.bound - own
                parts.append(
                    {
                        "phases": [p.name for p in mission.phases[s:e]],
                        "weighted_bound": got.bound * scale,
                        "source": f"joint MILP over {e - s} phases ({'optimum' if got.proven else 'bound'})",
                    }
                )
    return total * scale, parts, lbs


def rest_bound(runner: PhaseRunner, t0: int, parent, budgets, spent: int, deadline: Deadline) -> float:
    """A valid bound on ``sum_{t >= t0} d_t T_t`` of every continuation of a state (normalised unit).

    Each later phase from the state's tree with the energy left (the triangle
    inequality, as for the mission's phase bound); ``inf`` if some phase has no tree.
    """
    m = runner.mission
    P = len(m.phases)
    total = 0.0
    for t in range(t0, P):
        if deadline.expired():  # out of time: the Gomory-Hu value alone, valid from every state
            total += m.phases[t].duration * phase_floor(m, t, runner.floors)
            continue
        w = Window.of_state(m, t, t + 1, parent, budgets, spent)
        w = Window(m, t, t + 1, w.start, w.budgets, w.team_left, first_cap=t == t0)
        value, _ = phase_bound(w, runner, deadline.share(1.0 / (P - t)))
        total += m.phases[t].duration * max(value, phase_floor(m, t, runner.floors))
    return total
