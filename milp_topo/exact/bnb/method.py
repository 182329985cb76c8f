"""Method ``bnb``: the native branch-and-bound behind the method contract."""

from __future__ import annotations

from ...core.instance import Instance
from ...core.result import Deadline, RawResult, Termination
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
) -> RawResult:
    """Method ``bnb``: :func:`~milp_topo.exact.bnb.search.branch_and_bound` as a raw result.

    ``seed`` is accepted for the common method signature; the search is
    deterministic.  The JSON output carries ``bnb_nodes`` (the search counts) and
    ``bnb_incumbent`` (where the returned tree came from).
    """
    res = branch_and_bound(instance, root, time_limit=deadline.remaining(), heuristic=heuristic, shortcut=shortcut)
    return RawResult(
        parent=res.parent,
        termination=Termination.PROVEN if res.proven else Termination.TIME_LIMIT,
        bound=res.bound,
        objective=res.cost,
        info={"bnb_nodes": dict(res.counts), "bnb_incumbent": res.incumbent_source},
    )
