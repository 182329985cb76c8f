"""Method ``bnb``: the native branch-and-bound behind the method contract."""

from __future__ import annotations

import math

from ...core.contract.result import Deadline, RawResult, Termination
from ...core.instance.instance import Instance
from .search import branch_and_bound

__all__ = ["solve_bnb"]


def solve_bnb(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline,
    seed: int | None = None,
    heuristic: bool = True,
    shortcut: bool = True,
    memory_limit: int | None = None,
) -> RawResult:
    """Method ``bnb``: :func:`~milp_topo.exact.bnb.search.branch_and_bound` as a raw result.

    ``seed`` is accepted for the common method signature; the search is
    deterministic.  Termination: ``proven`` when the search finished (optimal,
    or no tree meets the limits), ``time_limit`` when the deadline stopped it,
    ``node_limit`` when ``memory_limit`` did.  The JSON output carries
    ``bnb_nodes`` (the search counts), ``bnb_incumbent`` (where the returned tree
    came from), ``bnb_memory`` (the allowance and what was stored), ``bnb_bound`` (its
    own proven bound, in the instance's units) and, when it stopped early,
    ``bnb_stopped`` (why).
    """
    res = branch_and_bound(
        instance, root, deadline=deadline, heuristic=heuristic, shortcut=shortcut, memory_limit=memory_limit
    )
    if res.proven:
        termination = Termination.PROVEN
    elif res.stopped == "memory_limit":
        termination = Termination.NODE_LIMIT
    else:
        termination = Termination.TIME_LIMIT
    info = {
        "bnb_nodes": dict(res.counts),
        "bnb_incumbent": res.incumbent_source,
        "bnb_memory": dict(res.memory),
        # Its own bound, apart from the shared cascade the solution layer adds (certify reports this one).
        "bnb_bound": res.bound if math.isfinite(res.bound) else None,
    }
    if res.stopped is not None:
        info["bnb_stopped"] = res.reason or res.stopped
    has_tree = res.parent is not None
    return RawResult(
        parent=res.parent,
        termination=termination,
        bound=res.bound if math.isfinite(res.bound) else None,
        objective=res.cost if has_tree else None,
        info=info,
        reason=None if has_tree else res.reason,
    )
