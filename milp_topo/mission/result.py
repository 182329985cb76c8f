"""A mission's result: the tree of every phase, replayed and checked, with the mission's bound.

:func:`replay` is the one place a sequence of trees becomes numbers: phase ``t``
starts from phase ``t-1``'s final tree (the same root) with the budgets left,
``h_t(v) = h(v) - sum_{s<t} m_s(v)``; each phase's tree is checked by the one
evaluator (:func:`milp_topo.core.tree.evaluate.evaluate`) and each reconfiguration is
replayed hop by hop by the schedule simulator (:func:`milp_topo.plan.simulate`).

References
----------
.. [1] ``PROBLEM.md`` section 10; ``models/mission.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.contract.result import Status, Termination
from ..core.tree.evaluate import Evaluation, evaluate
from ..plan import Plan, build_plan, simulate
from .model import Mission

__all__ = ["PhaseResult", "MissionResult", "replay", "BOUND_RTOL"]

#: A bound within this relative distance of the total proves the sequence optimal (as for ``solve``).
BOUND_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class PhaseResult:
    """One phase, checked.

    Attributes
    ----------
    name : str
    duration : float
    evaluation : Evaluation
        The evaluator's verdict on ``G_t`` for the phase's problem (initial tree
        ``G_{t-1}``, budgets ``h_t``, the phase's limits; flows in the mission's
        normalised unit: use :attr:`traffic` for the user's).
    plan : Plan
        The reconfiguration ``G_{t-1} -> G_t``, replayed by the simulator.
    traffic : float
        ``T_{f_t}(G_t)`` in the user's units.
    initial_traffic : float
        ``T_{f_t}(G_{t-1})`` in the user's units.
    budgets_before : tuple of int or None
        ``h_t(v)`` in node order (``None``: unlimited).
    budgets_after : tuple of int or None
        ``h_{t+1}(v)`` in node order (``None``: unlimited).
    """

    name: str
    duration: float
    evaluation: Evaluation
    plan: Plan
    traffic: float
    initial_traffic: float
    budgets_before: tuple[int | None, ...]
    budgets_after: tuple[int | None, ...]

    @property
    def weighted(self) -> float:
        """``d_t T_{f_t}(G_t)``: the phase's share of the objective."""
        return self.duration * self.traffic

    @property
    def hops(self) -> int:
        """The team's hops in this phase, ``sum_v m_t(v)``."""
        return self.evaluation.total_hops

    @property
    def feasible(self) -> bool:
        return self.evaluation.feasible

    def remaining_energy(self) -> int | None:
        """The team's energy left after the phase: the finite budgets of every robot but the root.

        The root never moves, so its budget is no energy the team can spend (the
        reserve policy's ``E_t`` leaves it out too).  ``None`` if every other
        robot's budget is unlimited.
        """
        root = self.evaluation.root_index
        finite = [b for v, b in enumerate(self.budgets_after) if b is not None and v != root]
        return int(sum(finite)) if finite else None

    def to_dict(self) -> dict[str, Any]:
        ev = self.evaluation
        nodes = ev.instance.nodes
        return {
            "name": self.name,
            "duration": self.duration,
            "traffic": self.traffic,
            "initial_traffic": self.initial_traffic,
            "weighted_traffic": self.weighted,
            "hops": self.hops,
            "rounds": self.plan.num_rounds,
            "remaining_energy": self.remaining_energy(),
            "budgets_after": {str(nodes[i]): b for i, b in enumerate(self.budgets_after)},
            "parent": ev.parent_ids(),
            "moves": ev.moves(),
            "feasible": ev.feasible,
        }


@dataclass(frozen=True, eq=False)
class MissionResult:
    """A policy's answer for a whole mission.

    ``status`` is ``optimal`` only when proven: by the exact policy's finished
    search, or because the mission's lower bound meets the total.  ``infeasible``
    when some phase has no tree meeting its limits (``reason`` says which).
    """

    mission: Mission
    policy: str
    method: str
    phases: tuple[PhaseResult, ...]
    lower_bound: float
    status: Status
    termination: Termination
    seconds: float
    info: dict[str, Any] = field(default_factory=dict)
    reason: str | None = None

    @property
    def total(self) -> float:
        """``sum_t d_t T_{f_t}(G_t)`` in the user's units (``inf`` if some phase has no tree)."""
        if len(self.phases) < len(self.mission.phases):
            return math.inf
        return float(sum(p.weighted for p in self.phases))

    @property
    def gap(self) -> float:
        """``(total - lower_bound) / total`` (0 when both are 0; ``nan`` without a full sequence)."""
        total = self.total
        if not math.isfinite(total):
            return math.nan
        if total == 0:
            return 0.0
        return max(0.0, (total - self.lower_bound) / abs(total))

    @property
    def total_hops(self) -> int:
        return int(sum(p.hops for p in self.phases))

    @property
    def trees(self) -> list[np.ndarray]:
        """``G_1 .. G_P`` as parent arrays (node indices, root ``-1``)."""
        return [p.evaluation.parent for p in self.phases]

    SHOWN_PHASES = 6  # phases that str() and the HTML table list; the rest are counted

    def __repr__(self) -> str:
        """The key figures; never the mission's flows (``str()`` says more)."""
        return (
            f"MissionResult(mission={self.mission.name!r}, policy={self.policy!r}, status={str(self.status)!r}, "
            f"total={self.total!r}, lower_bound={self.lower_bound!r}, phases={len(self.phases)}, "
            f"total_hops={self.total_hops})"
        )

    def _rows(self) -> list[tuple[str, str]]:
        """(key, value) rows of :meth:`__str__` and :meth:`_repr_html_`: status, total, bound, each phase."""
        from ..present.text import hops, number, percent

        rows = [
            ("status", f"{self.status} ({self.termination})"),
            ("total", f"{number(self.total)}, bound {number(self.lower_bound)}, gap {percent(self.gap)}"),
            ("hops", f"{hops(self.total_hops)} in all"),
        ]
        for k, p in enumerate(self.phases[: self.SHOWN_PHASES], start=1):
            text = f"{p.name}: traffic {number(p.initial_traffic)} -> {number(p.traffic)}, {hops(p.hops)}"
            rows.append((f"phase {k}", text if p.feasible else text + ", infeasible"))
        rest = len(self.phases) - self.SHOWN_PHASES
        if rest > 0:
            rows.append(("...", f"and {rest} more phase{'' if rest == 1 else 's'}"))
        if self.reason:
            rows.append(("reason", self.reason))
        return rows

    def _title(self) -> str:
        m = self.mission
        return f"Mission {m.name} by {self.policy} ({self.method}; n = {m.n}, {len(m.phases)} phases)"

    def __str__(self) -> str:
        """A few lines: status, the weighted total with its bound and gap, the hops, and each phase's traffic."""
        from ..present.text import text_block

        return text_block(self._title(), self._rows())

    def _repr_html_(self) -> str:
        """Jupyter's display: :meth:`__str__`'s facts as a small table."""
        from ..present.text import html_block

        return html_block(self._title(), self._rows())

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary; node ids are the user's."""
        m = self.mission
        total = self.total
        return {
            "mission": m.name,
            "n": m.n,
            "root": m.base.root,
            "policy": self.policy,
            "method": self.method,
            "status": str(self.status),
            "termination": str(self.termination),
            "objective": total if math.isfinite(total) else None,
            "lower_bound": self.lower_bound if math.isfinite(self.lower_bound) else None,
            "gap": None if math.isnan(self.gap) else self.gap,
            "total_hops": self.total_hops,
            "phases": [p.to_dict() for p in self.phases],
            "solve_seconds": self.seconds,
            "reason": self.reason,
            **self.info,
        }


def replay(mission: Mission, trees: Sequence[Any]) -> list[PhaseResult]:
    """Check a sequence of final trees phase by phase; stops at the first infeasible phase.

    Parameters
    ----------
    mission : Mission
    trees : sequence
        ``G_1 .. G_k`` (``k <= P``), each in any form the evaluator accepts
        (parent arrays of indices, edge lists or parent maps of ids).

    Returns
    -------
    list of PhaseResult
        One per phase replayed; the last one is infeasible if some tree breaks
        a limit of its phase (see its ``evaluation.violations``).

    Examples
    --------
    >>> from milp_topo.mission.model import mission_from_dict
    >>> m = mission_from_dict({"nodes": [0, 1, 2], "edges": [[0, 1], [1, 2]], "root": 0, "default_budget": 1,
    ...     "phases": [{"flows": [{"source": 0, "target": 2, "rate": 4.0}]}]})
    >>> [(p.traffic, p.hops, p.budgets_after) for p in replay(m, [[(0, 1), (0, 2)]])]
    [(4.0, 1, (1, 1, 0))]
    """
    root = mission.root_index
    scale = mission.flow_scale
    parent = mission.base.initial_parent(root)
    budgets = tuple(mission.base.budgets)
    spent = 0
    out: list[PhaseResult] = []
    for t, tree in enumerate(trees):
        phase = mission.phases[t]
        inst = mission.phase_instance(t, parent, budgets, max_total_hops=mission.team_cap(t, spent))
        ev = evaluate(inst, tree, root=mission.nodes[root])
        plan = build_plan(ev)
        simulate(ev, plan.rounds)  # the simulator replays every hop (build_plan checks it too)
        after = tuple(None if b is None else b - int(ev.movement[v]) for v, b in enumerate(budgets))
        out.append(
            PhaseResult(
                name=phase.name,
                duration=phase.duration,
                evaluation=ev,
                plan=plan,
                traffic=ev.cost * scale,
                initial_traffic=ev.initial_cost * scale,
                budgets_before=budgets,
                budgets_after=after,
            )
        )
        if not ev.feasible:
            break
        parent, budgets, spent = ev.parent, after, spent + ev.total_hops
    return out
