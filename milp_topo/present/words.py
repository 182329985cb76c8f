"""The words of a result, one vocabulary for the command line, ``str(sol)`` and Jupyter's table.

What a :class:`~milp_topo.core.contract.solution.Solution` says of itself is
written here once: the status line (:func:`status_text`: the status, then the
termination in its JSON word, or, for a tree a bound proves, which bound and how
the method stopped), the traffic line (:func:`~milp_topo.present.text.traffic_change`), the bound line
(:func:`bound_text`) and percentages (:func:`~milp_topo.present.text.percent2`: two decimals, so a gap of
``3.9e-14`` is ``0.00%``, as the command line always printed it).  The command
line adds the instance, the method and the wall time; ``str()`` and the HTML form
leave the time out (the same solve prints the same lines: notebooks store them).

The scheme of ``optimal_by`` (set by the solution layer,
:func:`milp_topo.core.contract.solution.settle`): ``"bound"`` on a tree that a
valid bound proves optimal, whatever the method (``bound_source`` names the
bound); absent on a tree whose method's own search proved it (``termination``
``proven``, ``bound_source`` ``proof``) and on every unproven result.
"""

from __future__ import annotations

import math
from typing import Any

from ..core.contract.result import Status, Termination
from .text import moves_text, number, percent2, traffic_change, violations_text

__all__ = [
    "TERMINATION_TEXT",
    "BOUND_TEXT",
    "status_text",
    "bound_text",
    "summary_rows",
    "solution_rows",
]

#: What each :class:`~milp_topo.core.contract.result.Termination` means, in the words the text report prints.
TERMINATION_TEXT: dict[Termination, str] = {
    Termination.PROVEN: "the search finished",
    Termination.COMPLETED: "the method ran to its end",
    Termination.TIME_LIMIT: "the method stopped on its time limit",
    Termination.NODE_LIMIT: "the method stopped on its node or memory allowance",
    Termination.INTERRUPTED: "the method was interrupted",
}

#: The bound sources (``bound_source`` in the JSON) in words, for the status and bound lines.
BOUND_TEXT: dict[str, str] = {
    "proof": "the search's proof",
    "max_spanning_tree": "the spanning-tree bound",
    "distance": "the distance bound",
    "budget_aware": "the budget-aware bound",
    "split": "the split bound",
    "degree_counting": "the degree counting bound",
    "team_budget": "the team-budget bound",
    "gomory_hu": "the Gomory-Hu value",
    "placement_split": "the placement-split bound",
    "method": "the method's own bound",
}


def _bound_words(source: str) -> str:
    return BOUND_TEXT.get(source, f"the bound {source}" if source else "a valid bound")


def status_text(sol: Any) -> str:
    """The status line: the :class:`Status`, then why (the :class:`Termination`, or the bound that proves the tree).

    A tree a valid bound proves optimal (``info["optimal_by"] == "bound"``) names
    that bound and how the method stopped (:data:`TERMINATION_TEXT`); for
    ``evaluate``, which runs no method, and for a method that stopped because the
    bound proved its tree (termination ``proven``: ``milp``'s shortcut), the bound
    alone.  Anything else prints its status and its termination word, as the JSON
    has them.

    Examples
    --------
    >>> from types import SimpleNamespace as S
    >>> status_text(S(method="milp", status=Status.OPTIMAL, termination=Termination.PROVEN, info={}))
    'optimal (proven)'
    >>> status_text(S(method="milp", status=Status.OPTIMAL, termination=Termination.TIME_LIMIT,
    ...               info={"optimal_by": "bound", "bound_source": "budget_aware"}))
    'optimal (proven by the budget-aware bound; the method stopped on its time limit)'
    >>> status_text(S(method="milp", status=Status.OPTIMAL, termination=Termination.PROVEN,
    ...               info={"optimal_by": "bound", "bound_source": "split"}))
    'optimal (proven by the split bound)'
    >>> status_text(S(method="milp", status=Status.FEASIBLE, termination=Termination.TIME_LIMIT, info={}))
    'feasible (time_limit)'
    """
    if sol.status == Status.OPTIMAL and sol.info.get("optimal_by") == "bound":
        bound = _bound_words(sol.info.get("bound_source", ""))
        if sol.method == "evaluate" or sol.termination == Termination.PROVEN:
            return f"{sol.status} (proven by {bound})"
        return f"{sol.status} (proven by {bound}; {TERMINATION_TEXT[sol.termination]})"
    return f"{sol.status} ({sol.termination})"


def bound_text(sol: Any) -> str:
    """The bound line: the value, the gap, which bound, and the unconstrained optimum.

    ``none`` when no valid bound is known (``lower_bound`` ``-inf``, which the JSON
    writes as ``null``: e.g. ``root="best"`` with roots the time did not reach).
    """
    value = sol.lower_bound
    if not math.isfinite(value):
        return "none: no valid bound was computed in the time (lower_bound null in the JSON)"
    source = _bound_words(sol.info.get("bound_source", ""))
    u = sol.unconstrained_optimum
    known = (
        f"unconstrained optimum {number(u)}"
        if math.isfinite(u)
        else "unconstrained optimum not computed: not needed, or no time for it"
    )
    return f"{number(value)}  (gap {percent2(sol.gap)}, from {source}; {known})"


def summary_rows(sol: Any) -> list[tuple[str, str]]:
    """The status, traffic and bound rows every readable form of a solution starts with.

    Without a tree: the status, the initial traffic and the reason.
    """
    rows = [("status", status_text(sol))]
    if sol.has_tree:
        rows.append(("traffic", traffic_change(sol.initial_objective, sol.objective)))
        rows.append(("bound", bound_text(sol)))
    else:
        rows.append(("traffic", f"initial {number(sol.initial_objective)}, no final tree"))
        rows.append(("reason", str(sol.reason)))
    return rows


def solution_rows(sol: Any) -> list[tuple[str, str]]:
    """What ``str(sol)`` and the HTML form say: :func:`summary_rows`, then the limits broken and the moves."""
    rows = summary_rows(sol)
    if sol.has_tree:
        ev = sol.evaluation
        if not ev.feasible:
            rows.append(("limits", violations_text(ev)))
        rows.append(("moves", moves_text(ev)))
    return rows  # no wall time: the same solve prints the same lines (notebooks store them)
