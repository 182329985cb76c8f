"""The state the placements of one search share: incumbent, counters, the stack, the deadline.

Every :class:`~.placement.Placement` of a run counts into one :class:`Search`,
offers its complete trees to it and keeps its open frames on its stack, so that
:func:`~.search.branch_and_bound` can report the counts and, when the deadline
stops it, the least bound over what was not searched yet.
"""

from __future__ import annotations

import numpy as np

from ...core.contract.result import Deadline, TimeUp
from .flows import CutMemo
from .problem import Problem

__all__ = ["Search"]

_INF = np.inf
# Relative tolerance of "the bound reaches the incumbent": a subproblem is pruned
# when its bound is within this of the incumbent, so the proven optimum is exact
# up to this relative amount (far below the 1e-9 that certification compares at).
_PRUNE_RTOL = 1e-12


class Search:
    """Incumbent, counters, the stack of open frames and the deadline shared by the placements.

    The incumbent is only ever a tree that meets every limit; there may be none
    (``best_parent is None``, ``best_cost = inf``) until the search finds one.
    A placement changes this state only through the methods below.
    """

    def __init__(
        self,
        prob: Problem,
        deadline: Deadline,
        parent: np.ndarray | None = None,
        cost: float = _INF,
    ):
        self.prob = prob
        self.best_parent = None if parent is None else parent.copy()
        self.best_cost = cost if parent is not None else _INF
        self.source = "initial" if parent is not None else "none"
        self.deadline = deadline
        self.explored = 0
        self.leaves = 0
        self.pruned_bound = 0
        self.pruned_infeasible = 0
        self.stack: list[list] = []
        # An artificial cutoff below the incumbent for the narrow passes (see
        # branch_and_bound); states above it are left for a later pass.
        self.ceiling = _INF
        # The placements' least cuts and contracted Gomory-Hu values, by their node sets
        # (a placed node's sets repeat from state to state; flows.CutMemo).
        self.cut_memo = CutMemo(prob.S)
        self.tree_memo = CutMemo(prob.S)

    def _beat(self) -> float:
        # Costs are >= 0, so this is the incumbent less a relative tolerance (inf stays inf).
        return self.best_cost * (1.0 - _PRUNE_RTOL)

    def cutoff(self) -> float:
        """States with a bound at or above this are not searched."""
        return min(self._beat(), self.ceiling)

    def offer(self, parent: np.ndarray, cost: float, source: str) -> None:
        if cost < self._beat():
            self.best_cost = cost
            self.best_parent = parent.copy()
            self.source = source

    # -- what a placement reports
    def visit(self) -> None:
        """Count one state bounded; :class:`~milp_topo.core.contract.result.TimeUp` once the deadline has passed."""
        self.explored += 1
        if self.deadline.expired():
            raise TimeUp

    def count_infeasible(self) -> None:
        """A state with no completion that meets the limits."""
        self.pruned_infeasible += 1

    def count_pruned(self) -> None:
        """A state whose bound reaches the cutoff."""
        self.pruned_bound += 1

    def leaf(self, parent: np.ndarray, cost: float) -> None:
        """A complete tree reached by the search: counted and offered as the incumbent."""
        self.leaves += 1
        self.offer(parent, cost, "search")

    def counts(self) -> dict[str, int]:
        """The counters, by name."""
        return {
            "explored": self.explored,
            "pruned_bound": self.pruned_bound,
            "pruned_infeasible": self.pruned_infeasible,
            "leaves": self.leaves,
        }

    # -- the stack of open frames (see pending_bound)
    def push(self, path: float, own: float) -> None:
        """Open a frame: its path bound and its own bound; no sibling pending yet."""
        self.stack.append([path, own, _INF])

    def pop(self) -> None:
        """Close the deepest frame."""
        self.stack.pop()

    def path_bound(self) -> float:
        """The deepest frame's path bound."""
        return self.stack[-1][0]

    def set_pending_sibling(self, bound: float) -> None:
        """The bound of the deepest frame's child still to search (``inf``: none)."""
        self.stack[-1][2] = bound

    def pending_bound(self) -> float:
        """Least bound over the parts of the current placement not yet searched.

        Each frame of the stack is ``[path bound, own bound, pending sibling's
        bound]`` (path bound: the largest bound from the placement's root down to
        the frame, valid for everything below it).  Not yet searched: each
        pending sibling, and the deepest frame's own state.
        """
        out = _INF
        for i, (path, _, sibling) in enumerate(self.stack):
            out = min(out, max(path, sibling))
            if i == len(self.stack) - 1:
                out = min(out, path)
        return out
