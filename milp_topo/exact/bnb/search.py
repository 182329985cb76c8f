"""A native branch-and-bound for the rooted constrained problem (eq. 6), independent of the MILP.

The search is written in plain Python with numpy and shares nothing with the
MILP (:mod:`milp_topo.milp`, :mod:`milp_topo.presolve`) beyond the instance and
the evaluator, so that a modelling error in one exact method cannot hide in both
(``milp-topo certify`` runs the two side by side).  The search, the bounds and
the proofs that they are valid are written out in ``models/bnb.md``.

Outline
-------
1. *Stay sets.*  Every feasible final tree ``Gf`` has a non-moving set ``N``: a
   subtree of ``Gi`` that contains the root and is closed under ``Gi`` parents
   (``PROBLEM.md`` section 3).  Nodes that cannot move (budget 0, or a ``Gi``
   descendant ``c`` with ``h(c) < d_Gi(c, v)``, fact 5) are in every ``N``.  All
   admissible stay sets are enumerated; each gets a lower bound and they are
   searched in increasing order of it.
2. *Placement.*  For a fixed ``N`` the ``Gi`` edges inside ``N`` are fixed and the
   moving nodes are hung below it.  The tree is generated node by node: each
   node in turn (``N`` in ``Gi`` breadth-first order, then the placed moving nodes
   first in, first out) decides, candidate by candidate, which unplaced moving
   nodes become its children.  Every tree with non-moving set exactly ``N`` is
   generated exactly once, and each placement is checked against eq. 5 at once.
   Of the two children of a state, the one with the lower bound is searched first.
3. *Bounds.*  The larger of two: (a) exact traffic among placed nodes, plus for
   every other pair a valid minimum distance derived from where each unplaced
   node can still hang (its movement budget included), sharpened by a degree
   argument per node (a node adjacent to ``k`` partners sees the rest at
   distance ``>= 2``); (b) the edge form: every tree edge carries the cut of the
   subtree below it, and each subtree is bounded by an exact least cut over the
   sets it can still be.  The Gomory-Hu value (fact 2) is a global floor.

References
----------
.. [1] Navaravong et al., eq. 1 (aggregate traffic), eq. 5 (movement), eq. 6.
.. [2] ``PROBLEM.md`` section 4, facts 2, 4 and 5.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ...core.bounds import gomory_hu
from ...core.instance import Instance
from ...core.result import TimeUp
from ...core.trees import root_tree
from .placement import Placement
from .polish import local_search
from .problem import Problem
from .staysets import enumerate_stay_sets, forced_of

__all__ = ["BnbResult", "Search", "branch_and_bound"]

_INF = np.inf
# Relative tolerance of "the bound reaches the incumbent": a subproblem is pruned
# when its bound is within this of the incumbent, so the proven optimum is exact
# up to this relative amount (far below the 1e-9 that certification compares at).
_PRUNE_RTOL = 1e-12
# Relative widths of the narrow passes above the least stay-set bound (then the full pass).
_NARROW_PASSES = (1e-9, 1e-3, 1e-2)


@dataclass
class BnbResult:
    """What the search found.

    Attributes
    ----------
    parent : numpy.ndarray
        The best tree found (parent array over node indices, root ``-1``).
    cost : float
        Its aggregate traffic as the search computed it.
    bound : float
        A proven lower bound on the optimum (equal to ``cost`` when ``proven``).
    proven : bool
        True iff the search finished: ``cost`` is optimal.
    counts : dict
        Node counts of the search (see :func:`branch_and_bound`).
    """

    parent: np.ndarray
    cost: float
    bound: float
    proven: bool
    counts: dict[str, int] = field(default_factory=dict)
    incumbent_source: str = "initial"


class Search:
    """Incumbent, counters and the time limit shared by the placements."""

    def __init__(self, prob: Problem, parent: np.ndarray, cost: float, deadline: float | None):
        self.prob = prob
        self.best_parent = parent.copy()
        self.best_cost = cost
        self.source = "initial"
        self.deadline = deadline
        self.explored = 0
        self.leaves = 0
        self.pruned_bound = 0
        self.pruned_infeasible = 0
        self.stack: list[list] = []
        # An artificial cutoff below the incumbent for the narrow passes (see
        # branch_and_bound); states above it are left for a later pass.
        self.ceiling = _INF

    def cutoff(self) -> float:
        """States with a bound at or above this are not searched."""
        return min(self.best_cost - _PRUNE_RTOL * max(1.0, abs(self.best_cost)), self.ceiling)

    def offer(self, parent: np.ndarray, cost: float, source: str) -> None:
        if cost < self.best_cost - _PRUNE_RTOL * max(1.0, abs(self.best_cost)):
            self.best_cost = cost
            self.best_parent = parent.copy()
            self.source = source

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


def branch_and_bound(
    instance: Instance,
    root: int,
    *,
    time_limit: float | None = None,
    heuristic: bool = True,
    shortcut: bool = True,
) -> BnbResult:
    """Solve the rooted constrained problem exactly by branch-and-bound.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    time_limit : float, optional
        Seconds; on expiry the incumbent and a proven bound are returned with
        ``proven=False``.
    heuristic : bool
        Warm-start the incumbent with a feasible local search from the initial
        tree (the initial tree itself is always the first incumbent).
    shortcut : bool
        If the Gomory-Hu tree is feasible for this root it is optimal (its cost
        is a lower bound, fact 2): return it without searching.  Tests turn this
        off to exercise the search on unlimited budgets.

    Returns
    -------
    BnbResult
        ``counts`` has ``explored`` (search states bounded, over all passes),
        ``pruned_bound``, ``pruned_infeasible``, ``leaves`` (complete trees
        reached), ``passes`` (narrow passes plus the full one), and for the stay
        sets ``stay_sets``, ``stay_sets_searched``, ``stay_sets_pruned`` (of the
        last pass).

    Examples
    --------
    >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("B", "C")],
    ...                        flows={("A", "C"): 1.0}, default_budget=None, root="A")
    >>> res = branch_and_bound(inst, 0)
    >>> res.proven, res.cost
    (True, 1.0)

    References
    ----------
    .. [1] ``models/bnb.md``; Navaravong et al., eq. 6.
    """
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    prob = Problem(instance, root)
    gh = gomory_hu(instance)
    parent0 = prob.pi.copy()
    search = Search(prob, parent0, prob.cost(parent0), deadline)
    counts: dict[str, int] = {}

    def result(proven: bool, bound: float) -> BnbResult:
        counts.update(
            explored=search.explored,
            pruned_bound=search.pruned_bound,
            pruned_infeasible=search.pruned_infeasible,
            leaves=search.leaves,
        )
        best = search.best_cost
        return BnbResult(
            parent=search.best_parent,
            cost=best,
            bound=best if proven else min(bound, best),
            proven=proven,
            counts=counts,
            incumbent_source=search.source,
        )

    gh_parent = root_tree(prob.n, gh.edges, root)
    if shortcut and prob.feasible(gh_parent):
        # The unconstrained optimum is feasible: its cost is a lower bound, so it is optimal.
        search.offer(gh_parent, prob.cost(gh_parent), "gomory_hu")
        counts.update(stay_sets=0, stay_sets_searched=0, stay_sets_pruned=0)
        return result(True, search.best_cost)
    floor = gh.cost
    if heuristic:
        p, c = local_search(prob, parent0, search.best_cost, deadline)
        search.offer(p, c, "local_search")

    # One recursion level per decision: at most n candidates for each of n nodes.
    sys.setrecursionlimit(max(sys.getrecursionlimit(), prob.n * prob.n + 200))
    must = forced_of(prob)
    sets = enumerate_stay_sets(prob, must)
    counts["stay_sets"] = len(sets)
    roots: list[tuple[float, int]] = []
    complete = 0  # stay sets that are the whole tree: Gi itself, nothing to place
    for k, stay in enumerate(sets):
        if deadline is not None and time.perf_counter() > deadline:
            # Not every stay set has a bound yet: only the global floor is proven.
            counts.update(stay_sets_searched=0, stay_sets_pruned=0)
            return result(False, floor)
        pl = Placement(prob, stay, search)
        lb = pl.bound() if pl.qi < len(pl.queue) or pl.n_placed == prob.n else _INF
        if pl.n_placed == prob.n:
            search.offer(pl.parent, pl.known, "search")
            complete += 1
            continue
        # Kept as (bound, index) only: placements are rebuilt when searched (memory).
        roots.append((max(lb, floor), k))
    roots.sort()
    # Narrow passes first: only states whose bound is within a small factor of the
    # least stay-set bound.  The bounds are often exact along the optimum's path,
    # so a narrow pass finds it fast; the final pass (no ceiling) is the full
    # search, started from that incumbent, and is the only one that proves.
    low = roots[0][0] if roots else _INF
    ceilings = [low * (1.0 + d) for d in _NARROW_PASSES]
    passes = 0
    for ceiling in [*ceilings, _INF]:
        if ceiling < _INF and ceiling >= search.cutoff():
            continue  # the incumbent is already below it: the full pass does the same
        passes += 1
        search.ceiling = ceiling
        searched, pruned = complete, 0
        for i, (lb, k) in enumerate(roots):
            if lb >= search.cutoff():
                pruned += len(roots) - i
                break
            searched += 1
            try:
                Placement(prob, sets[k], search).run()
            except TimeUp:
                counts.update(stay_sets_searched=searched, stay_sets_pruned=pruned, passes=passes)
                rest = [t[0] for t in roots[i + 1 :]]
                pending = max(search.pending_bound(), lb) if search.stack else lb
                # States cut by a ceiling have bounds at or above it.
                return result(False, max(floor, min([pending, ceiling, *rest])))
            search.stack.clear()
    search.ceiling = _INF
    counts.update(stay_sets_searched=searched, stay_sets_pruned=pruned, passes=passes)
    return result(True, search.best_cost)
