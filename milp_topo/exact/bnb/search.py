"""A native branch-and-bound for the rooted constrained problem (eq. 6), independent of the MILP.

The search is written in plain Python with numpy and shares nothing with the
MILP (:mod:`milp_topo.exact.milp`, :mod:`milp_topo.exact.milp.presolve`) beyond the instance and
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
4. *Limits.*  The team movement budget and the degree limits (``PROBLEM.md``
   section 9) are checked at every placement and enter the bounds as
   feasibility; the search works on ``instance.normalized`` with relative
   tolerances only; every stage obeys the deadline, and the open roots are kept
   within a memory allowance (:mod:`.store`).

References
----------
.. [1] Navaravong et al., eq. 1 (aggregate traffic), eq. 5 (movement), eq. 6.
.. [2] ``PROBLEM.md`` section 4, facts 2, 4 and 5.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from ...core.contract.result import NEVER, Deadline, TimeUp
from ...core.instance.instance import Instance
from ...core.tree.parent_array import root_tree
from .counting import counting_bound
from .cuttree import gomory_hu_edges
from .descent import descend, greedy_start
from .placement import Placement
from .polish import local_search
from .problem import Problem
from .shares import shared_stay_detail
from .state import Search
from .staysets import count_stay_sets, forced_of, iter_stay_sets
from .staytree import stay_tree_search
from .store import RootStore, default_memory_limit, entry_bytes, working_bytes

__all__ = ["BnbResult", "branch_and_bound"]

_INF = np.inf
# Relative widths of the narrow passes above the least stay-set bound (then the full pass).
_NARROW_PASSES = (1e-9, 1e-3, 1e-2)
# Share of the time left that the incumbent heuristic may take (the stay sets get the rest),
# unless the stay sets cannot all be bounded in time anyway at this many seconds each
# (a bound costs milliseconds): then the heuristic may use all of it.
_HEURISTIC_SHARE = 0.5
_SECONDS_PER_STAY_SET = 1e-3
# Up to this many stay sets they are listed and searched best-first (with the narrow passes);
# above it the search branches on the stay decisions (staytree.py).
_ENUMERATE_MAX = 2000
# The Gomory-Hu floor and shortcut up to this size (see branch_and_bound).
_CUT_TREE_MAX_N = 100
# After the numpy descent (subtree moves), the one-tree-at-a-time local search (which also moves
# single nodes) runs up to this size.
_SLOW_DESCENT_MAX = 60


@dataclass
class BnbResult:
    """What the search found, in the instance's own units.

    Attributes
    ----------
    parent : numpy.ndarray or None
        The best tree found (parent array over node indices, root ``-1``);
        ``None`` if no tree meeting the limits was found (proven infeasible when
        ``proven``).
    cost : float
        Its aggregate traffic as the search computed it (``inf`` without a tree).
    bound : float
        A proven lower bound on the optimum (equal to ``cost`` when ``proven``).
    proven : bool
        True iff the search finished: ``cost`` is optimal, or no tree exists.
    counts : dict
        Node counts of the search (see :func:`branch_and_bound`).
    incumbent_source : str
        Where the tree came from: ``initial``, ``local_search``, ``search``,
        ``gomory_hu``, or ``none``.
    stopped : str, optional
        Why an unproven search stopped: ``time_limit`` or ``memory_limit``.
    reason : str, optional
        In words: why it stopped, or why there is no tree.
    memory : dict
        The allowance and what the search stored (bytes and roots).
    """

    parent: np.ndarray | None
    cost: float
    bound: float
    proven: bool
    counts: dict[str, int] = field(default_factory=dict)
    incumbent_source: str = "initial"
    stopped: str | None = None
    reason: str | None = None
    memory: dict[str, int] = field(default_factory=dict)


def branch_and_bound(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline = NEVER,
    heuristic: bool = True,
    shortcut: bool = True,
    memory_limit: int | None = None,
) -> BnbResult:
    """Solve the rooted constrained problem exactly by branch-and-bound.

    Parameters
    ----------
    instance : Instance
        Its team movement budget and degree limits (``PROBLEM.md`` section 9)
        are respected exactly.
    root : int
        Root index.
    deadline : Deadline
        The point by which every stage stops: the heuristic, the stay-set
        enumeration and bounding, every bound's max-flows, and the search
        (default :meth:`Deadline.never`).  On expiry the incumbent and a proven
        bound are returned with ``proven=False``.
    heuristic : bool
        Warm-start the incumbent with a feasible local search from the initial
        tree (the initial tree itself is the first incumbent when it meets the
        limits).
    shortcut : bool
        If the Gomory-Hu tree is feasible for this root it is optimal (its cost
        is a lower bound, fact 2): return it without searching.  Tests turn this
        off to exercise the search on unlimited budgets.
    memory_limit : int, optional
        Bytes the search may hold (default: a quarter of physical memory,
        :func:`~.store.default_memory_limit`).  The open stay-set roots are
        kept within what is left after the search's working memory
        (:func:`~.store.working_bytes`); past it the roots with the largest
        bounds are dropped, and if one of them could still hold a better tree
        the result is unproven with ``stopped="memory_limit"``.

    Returns
    -------
    BnbResult
        ``counts`` has ``explored`` (search states bounded, over all passes),
        ``pruned_bound``, ``pruned_infeasible``, ``leaves`` (complete trees
        reached), ``passes`` (narrow passes plus the full one), and for the stay
        sets ``stay_sets``, ``stay_sets_searched``, ``stay_sets_pruned`` (of the
        last pass) and ``stay_sets_dropped`` (not kept, for memory).  ``cost``
        and ``bound`` are in the instance's units; the search itself runs on
        ``instance.normalized``.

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
    # One BLAS thread: the bounds' matrix products are small (n x n at n <= 200), and BLAS's
    # worker threads spin for them; on the shared 2-core machine, with the MILP in the other
    # process of certify, the root stay-state bound of hotspot n = 100, h 10 took 0.42 s of
    # wall (0.28 s of CPU) with OpenBLAS's default threads and 0.18-0.22 s (0.10 s) with one
    # (benchmarks/results/bench_bnb_kernels.md).
    with threadpool_limits(limits=1, user_api="blas"):
        return _branch_and_bound(instance, root, deadline, heuristic, shortcut, memory_limit)


def _branch_and_bound(
    instance: Instance,
    root: int,
    deadline: Deadline,
    heuristic: bool,
    shortcut: bool,
    memory_limit: int | None,
) -> BnbResult:
    """:func:`branch_and_bound` with the BLAS threads limited."""
    if memory_limit is None:
        memory_limit = default_memory_limit()
    scale = instance.flow_scale
    work = instance.normalized
    # On the normalised flows too: whatever the unit, the same tree and floor.  The cut
    # tree costs about n^3 (minutes on dense flows at n = 1000): it gets at most a third of
    # the time, and past that the search goes on without the shortcut and with floor 0.
    # Its own cut tree (networkx), not the MILP's (core.bounds): certify's two proofs share no bound.
    # Above _CUT_TREE_MAX_N the root's stay-state bound (section 3b) is the floor instead: the whole
    # cut tree costs 1-6 s at n = 200 on dense flows (18 s on a loaded machine) and cannot be stopped.
    gh_edges, gh_cost = (None, 0.0)
    if work.n <= _CUT_TREE_MAX_N:
        gh_edges, gh_cost = gomory_hu_edges(work.sym_flows, deadline.share(1 / 3))
    res = _solve(work, root, deadline, gh_edges, gh_cost, heuristic, shortcut, memory_limit)
    res.cost *= scale
    res.bound *= scale
    return res


def _solve(
    work: Instance,
    root: int,
    deadline: Deadline,
    gh_edges: list[tuple[int, int]] | None,
    floor: float,
    heuristic: bool,
    shortcut: bool,
    memory_limit: int,
) -> BnbResult:
    """:func:`branch_and_bound` on the normalised instance (largest requirement 1)."""
    prob = Problem(work, root)
    n = prob.n
    search = Search(prob, deadline)
    counts: dict[str, int] = {}
    working = working_bytes(n)
    capacity = max(0, (memory_limit - working) // entry_bytes(n))
    store = RootStore(n, capacity)
    memory = {"limit": int(memory_limit), "working_estimate": working, "roots_capacity": int(capacity)}

    def result(proven: bool, bound: float, stopped: str | None = None, reason: str | None = None) -> BnbResult:
        counts.update(search.counts())
        counts.setdefault("stay_sets_dropped", store.dropped_count)
        memory.update(roots_stored_peak=store.peak, roots_bytes_peak=store.peak * entry_bytes(n))
        best = search.best_cost
        if search.best_parent is None and reason is None:
            where = f"the {prob.limits_text()}"
            reason = (
                f"no spanning tree meets {where} for this root (proven by the search)"
                if proven
                else f"found no tree meeting {where} before the search stopped ({stopped})"
            )
        return BnbResult(
            parent=search.best_parent,
            cost=best,
            bound=best if proven else min(bound, best),
            proven=proven,
            counts=counts,
            incumbent_source=search.source,
            stopped=None if proven else stopped,
            reason=reason,
            memory=memory,
        )

    if n >= 2 and (prob.cap < 1).any():
        zero = work.label(int(np.flatnonzero(prob.cap < 1)[0]))
        counts.update(stay_sets=0, stay_sets_searched=0, stay_sets_pruned=0)
        return result(True, _INF, reason=f"node {zero!r} has degree limit 0, but every node of a tree has a link")
    if prob.cap.min() < n - 1:
        # Degree limits: the counting bound (section 3c) is a floor of its own.
        counted = counting_bound(prob.S, prob.cap)
        if not np.isfinite(counted):
            counts.update(stay_sets=0, stay_sets_searched=0, stay_sets_pruned=0)
            why = "with these degree limits some node cannot be within reach of every other in a tree"
            return result(True, _INF, reason=why)
        floor = max(floor, counted)
    if prob.feasible(prob.pi):
        search.offer(prob.pi, prob.cost(prob.pi), "initial")
        search.source = "initial"
    gh_parent = None if gh_edges is None else root_tree(n, gh_edges, root)
    if shortcut and gh_parent is not None and prob.feasible(gh_parent):
        # The unconstrained optimum is feasible: its cost is a lower bound, so it is optimal
        # (where its own cost meets the floor: the cut tree's flows are floating point).
        search.offer(gh_parent, prob.cost(gh_parent), "gomory_hu")
        if search.cutoff() <= floor:
            counts.update(stay_sets=0, stay_sets_searched=0, stay_sets_pruned=0)
            return result(True, search.best_cost)
    if working > memory_limit:
        counts.update(stay_sets=0, stay_sets_searched=0, stay_sets_pruned=0)
        why = f"memory_limit {memory_limit} bytes is below the search's working memory (about {working} bytes)"
        return result(False, floor, "memory_limit", None if search.best_parent is None else why)
    must = forced_of(prob)
    # Every tree keeps the forced nodes and their Gi edges among them (Lemmas 1 and 3): a forced
    # node with more of those links than its limit admits no tree.  The stay tree starts from
    # this set unchecked, and would have searched (and offered) trees that break the limit.
    inner = must & (prob.pi >= 0)
    links = np.bincount(prob.pi[inner], minlength=n) + inner
    if (links[must] > prob.cap[must]).any():
        over = int(np.flatnonzero(must & (links > prob.cap))[0])
        counts.update(stay_sets=0, stay_sets_searched=0, stay_sets_pruned=0)
        why = (
            f"node {work.label(over)!r} keeps {int(links[over])} links of the initial tree in every tree that "
            f"meets the budgets, more than its degree limit {int(prob.cap[over])}"
        )
        return result(True, _INF, reason=why)
    descended: list[tuple[np.ndarray, float]] = []  # the descent's trees, for the local search
    share = deadline
    if heuristic and search.best_parent is not None:
        left = deadline.remaining()
        many = count_stay_sets(prob, must)
        # Hopeless: the stay sets would be listed, and cannot all be bounded in the time left.
        hopeless = left is not None and many <= _ENUMERATE_MAX and many * _SECONDS_PER_STAY_SET > left
        share = deadline if hopeless else deadline.share(_HEURISTIC_SHARE)
        # Two starts, each descended: the incumbent (Gi, when it meets the limits) and cheapest insertion.
        starts = [(search.best_parent, search.best_cost)]
        built = None if share.expired() else greedy_start(prob, must)
        if built is not None:
            starts.append((built, prob.cost(built)))
        for start, cost in starts:
            p, c = descend(prob, start, cost, share)
            search.offer(p, c, "local_search")
            descended.append((p, c))

    # One recursion level per decision: at most n candidates for each of n nodes.
    sys.setrecursionlimit(max(sys.getrecursionlimit(), n * n + 200))
    # The edge-form bound over the stay decisions, before any stay set is listed (section 3b), its
    # split's shares searched (section 3d: hotspot n = 100, h 3, from 0.20% below the optimum to it).
    try:
        value, root_split = shared_stay_detail(prob, must, np.zeros(n, dtype=bool), deadline, target=search.cutoff())
        root_bound = max(floor, value)
    except TimeUp:
        counts.update(stay_sets=0, stay_sets_searched=0, stay_sets_pruned=0)
        return result(False, floor, "time_limit")
    if root_bound < search.cutoff() and n <= _SLOW_DESCENT_MAX:
        # The one-tree-at-a-time local search (O(n^4) a sweep) from each descended tree, only
        # where the root bound does not already prove the descent's tree (uniform n = 50, h 10:
        # 1.1 s of its 1.2 s).  The root bound is the same either way: short of the cutoff it
        # tried every split, and the cutoff only falls.
        for p, c in descended:
            p, c = local_search(prob, p, c, share)
            search.offer(p, c, "local_search")
    if root_bound >= search.cutoff():
        counts.update(stay_sets=0, stay_sets_searched=0, stay_sets_pruned=0, stay_states=1, stay_states_pruned=1)
        return result(True, search.best_cost)
    if count_stay_sets(prob, must) > _ENUMERATE_MAX:
        counts.update(stay_sets=0, stay_sets_pruned=0)
        # One pass (narrow passes first, as for the listed stay sets, searched the tree twice where
        # the descent's tree was already optimal: hotspot n = 50, h 10, 83 states and no proof in
        # 60 s against 43 states and a proof in 4.5 s).
        counts["passes"] = 1
        finished, bound = stay_tree_search(prob, search, must, root_bound, counts, root_split)
        if not finished:
            return result(False, max(floor, bound), "time_limit")
        return result(True, search.best_cost)
    floor = root_bound
    total = complete = infeasible = 0  # complete: the stay set is the whole tree (Gi itself)
    try:
        for k, stay in enumerate(iter_stay_sets(prob, must, deadline)):
            total += 1
            pl = Placement(prob, stay, search)
            if pl.n_placed == n:
                search.offer(pl.parent, pl.known, "search")
                complete += 1
                continue
            lb = pl.bound() if pl.qi < len(pl.queue) else _INF
            if not np.isfinite(lb):
                infeasible += 1  # no completion: never searched, counted as pruned
                continue
            # Kept as (bound, index, packed set) only: placements are rebuilt when searched.
            store.push(max(lb, floor), k, stay)
    except TimeUp:
        # Not every stay set has a bound yet: only the global floor is proven.
        counts.update(stay_sets=total, stay_sets_searched=0, stay_sets_pruned=0)
        return result(False, floor, "time_limit")
    counts["stay_sets"] = total
    roots = store.ordered()
    dropped = store.dropped  # every tree below a root not kept costs at least this
    # Narrow passes first: only states whose bound is within a small factor of the
    # least stay-set bound.  The bounds are often exact along the optimum's path,
    # so a narrow pass finds it fast; the final pass (no ceiling) is the full
    # search, started from that incumbent, and is the only one that proves.
    low = roots[0][0] if roots else _INF
    ceilings = [low * (1.0 + d) for d in _NARROW_PASSES if low < _INF]
    passes = 0
    searched = pruned = 0
    for ceiling in [*ceilings, _INF]:
        if ceiling < _INF and ceiling >= search.cutoff():
            continue  # the incumbent is already below it: the full pass does the same
        passes += 1
        search.ceiling = ceiling
        searched, pruned = complete, infeasible
        for i, (lb, _, packed) in enumerate(roots):
            if lb >= search.cutoff():
                pruned += len(roots) - i
                break
            searched += 1
            try:
                Placement(prob, store.unpack(packed), search).run()
            except TimeUp:
                counts.update(stay_sets_searched=searched, stay_sets_pruned=pruned, passes=passes)
                rest = [t[0] for t in roots[i + 1 : i + 2]]  # sorted: the next is the least
                pending = max(search.pending_bound(), lb) if search.stack else lb
                # States cut by a ceiling have bounds at or above it.
                return result(False, max(floor, min([pending, ceiling, dropped, *rest])), "time_limit")
            search.stack.clear()
    search.ceiling = _INF
    counts.update(stay_sets_searched=searched, stay_sets_pruned=pruned, passes=passes)
    if dropped < search.cutoff():
        why = (
            f"memory_limit: {store.dropped_count} stay-set roots with bounds from {dropped:.6g} (normalised) "
            f"were dropped to stay within {memory_limit} bytes"
        )
        return result(False, max(floor, dropped), "memory_limit", why)
    return result(True, search.best_cost)
