"""The unconstrained optimum (eq. 3) and the global lower bound it gives.

With unit edge lengths, the Gomory-Hu cut tree of the symmetric requirement
``S = f + f^T`` is an optimum requirement spanning tree (Hu 1974), so its cost is
the optimum of eq. 3 and a lower bound for every budget and every root
(``PROBLEM.md`` section 4, fact 2).

References
----------
.. [1] T. C. Hu, "Optimum communication spanning trees", SIAM J. Comput. 3 (1974).
.. [2] Navaravong et al., eq. 3.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..contract.result import NEVER, Deadline, TimeUp
from ..instance.instance import Instance
from ..tolerances import MAX_FLOW_RTOL
from .min_cut import FlowNetwork
from .trivial_cut import TRIVIAL_CUT_MIN_N, CutSolver

__all__ = [
    "GOMORY_HU_CHEAP_SECONDS",
    "GOMORY_HU_SECONDS_PER_CUBE",
    "gomory_hu_seconds",
    "worth_computing_first",
    "GomoryHu",
    "gomory_hu",
    "gomory_hu_of",
    "gusfield_cut_tree",
    "gusfield_cut_tree_exact",
    "gusfield_relink",
    "certified_min_cut",
    "two_hop_flows",
    "CutTreeBound",
    "cut_workers",
]

#: Processes for the Gomory-Hu tree's cuts, set by :func:`cut_workers` (``solve(..., workers=N)``).
_CUT_WORKERS: ContextVar[int] = ContextVar("milp_topo_cut_workers", default=1)


@contextlib.contextmanager
def cut_workers(workers: int) -> Iterator[None]:
    """Within the block, :func:`gomory_hu` cuts on ``workers`` processes (from
    :data:`~milp_topo.core.bounds.cut_workers.CUT_WORKERS_MIN_N` nodes on)."""
    token = _CUT_WORKERS.set(max(1, int(workers)))
    try:
        yield
    finally:
        _CUT_WORKERS.reset(token)


@dataclass(frozen=True)
class GomoryHu:
    """The Gomory-Hu tree of ``S`` and its aggregate traffic.

    Attributes
    ----------
    edges : list of tuple of int
        Tree edges as node indices.
    cost : float
        Its aggregate traffic: the unconstrained optimum.
    cut_sum : float
        The sum of its cut weights (equal to ``cost`` for a cut tree; kept as a
        check).
    flow_bound : float
        The sum of the certified maximum-flow values behind the tree's edges: a
        lower bound on the optimum of eq. 3 that needs no floating-point
        argument (each flow is feasible for the true capacities).  ``cost -
        flow_bound`` is the whole numerical uncertainty (<= 1e-12 relative, else
        the exact routine is used).
    """

    edges: list[tuple[int, int]]
    cost: float
    cut_sum: float
    flow_bound: float = 0.0


def gomory_hu(instance: Instance, *, deadline: Deadline = NEVER, backend: str | None = None) -> GomoryHu:
    """Gomory-Hu cut tree of the instance's symmetric flows, kept in the instance's memo.

    Gusfield's cut-tree algorithm ([3]_, program MGH) with ``n - 1`` certified
    minimum cuts (:class:`~milp_topo.core.bounds.min_cut.FlowNetwork`, a C max-flow on
    integer-rounded capacities); if the certified flows do not reach the tree's
    cost to 1e-12 relative, the exact-integer networkx routine
    (:func:`gusfield_cut_tree_exact`) is used instead.  Everything runs on
    :attr:`Instance.normalized` (largest requirement 1), so no tolerance meets
    the user's unit and nothing overflows; the values are scaled back by
    :attr:`Instance.flow_scale`.  The cost is evaluated on the tree itself (edge
    form) and equals the sum of its cut weights.

    Parameters
    ----------
    instance : Instance
    deadline : Deadline, optional
        Checked between minimum cuts (default: never); nothing is kept when it passes.
    backend : {"auto", "scipy", "igraph", "python"}, optional
        The max-flow back end (default ``"auto"``: the pure-Python one on tiny
        networks, where importing scipy costs more than the cuts; else scipy's,
        the faster one measured; see :mod:`milp_topo.core.bounds.min_cut`).

    Raises
    ------
    TimeUp
        If ``deadline`` passes first (the caller falls back to a cheaper bound,
        see :func:`milp_topo.core.bounds.cascade.reported_bound`).

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], flows={(0, 2): 1.0})
    >>> gomory_hu(inst).cost
    1.0

    References
    ----------
    .. [3] D. Gusfield, "Very simple methods for all pairs network flow
       analysis", SIAM J. Comput. 19 (1990), section 3.
    """
    if instance.memo.gomory_hu is not None:
        return instance.memo.gomory_hu
    unit = instance.normalized
    base = unit.memo.gomory_hu
    if base is None:
        base = _normalised_gomory_hu(unit, deadline, backend or DEFAULT_BACKEND)
        unit.memo.gomory_hu = base
    result = base if unit is instance else _scaled(base, instance.flow_scale)
    instance.memo.gomory_hu = result
    return result


def _scaled(gh: GomoryHu, scale: float) -> GomoryHu:
    return GomoryHu(list(gh.edges), gh.cost * scale, gh.cut_sum * scale, gh.flow_bound * scale)


def _normalised_gomory_hu(unit: Instance, deadline: Deadline, backend: str) -> GomoryHu:
    """:func:`gomory_hu` on an instance whose largest requirement is 1 (or all are 0)."""
    from ..tree.cost import traffic
    from ..tree.parent_array import root_tree

    n = unit.n
    if n == 1:
        return GomoryHu([], 0.0, 0.0, 0.0)
    from .cut_workers import CUT_WORKERS_MIN_N

    S = unit.sym_flows
    workers = _CUT_WORKERS.get() if n >= CUT_WORKERS_MIN_N else 1
    parent, weight, flow = gusfield_cut_tree(S, certified=True, deadline=deadline, backend=backend, workers=workers)
    edges = [(v, int(parent[v])) for v in range(1, n)]
    cost = traffic(unit, root_tree(n, edges, 0))
    if cost - float(flow.sum()) > MAX_FLOW_RTOL * cost:
        # the certificate is too loose to call the tree optimal: exact arithmetic
        parent, weight = gusfield_cut_tree_exact(S, deadline=deadline)
        edges = [(v, int(parent[v])) for v in range(1, n)]
        cost = traffic(unit, root_tree(n, edges, 0))
        flow = weight
    return GomoryHu(edges, cost, float(sum(weight[1:])), float(min(flow.sum(), cost)))


DEFAULT_BACKEND = "auto"


# Per edge: building the network (measured 0.47 us at n = 5000 dense: 5.9 s), and one
# max-flow touching every edge at least once (scipy's Dinic: 0.1-0.5 us per edge per
# cut measured at n = 1000); the lower ends, so that only hopeless cases are skipped.
_BUILD_SECONDS_PER_EDGE = 2e-7
_CUT_SECONDS_PER_EDGE = 5e-8


GIVE_UP_AFTER = 3  #: cuts timed before gusfield_cut_tree projects the rest
GIVE_UP_FACTOR = 2.0  #: ... and gives up when the projection exceeds this many times the time left


#: Seconds of the Gomory-Hu tree per ``n**3`` (``n - 1`` dense maximum flows) on one
#: core: n = 1000 took 96-106 s on an idle 2-core machine (issue 25's measurement);
#: n = 100-500 took 1.7e-7-2.9e-7 s per n^3 on a machine loaded five times over.
GOMORY_HU_SECONDS_PER_CUBE = 1e-7
#: Below this estimate the Gomory-Hu tree is computed first whatever the budgets (its
#: value, row and repaired tree cost next to nothing; about n = 100).
GOMORY_HU_CHEAP_SECONDS = 0.1


def gomory_hu_seconds(n: int) -> float:
    """The estimated seconds of the Gomory-Hu tree of ``n`` nodes."""
    return GOMORY_HU_SECONDS_PER_CUBE * float(n) ** 3


def worth_computing_first(instance: Instance, root: int) -> bool:
    """Whether a method computes the Gomory-Hu tree before it knows it needs it: the one rule.

    Where it may well be the answer: its tree is optimal when it meets every limit,
    which it can only do when no node but the root is forced to stay
    (:func:`~milp_topo.core.bounds.nonmoving.forced_nonmoving`) and there are no
    limits of ``PROBLEM.md`` section 9; or where it costs next to nothing (below
    :data:`GOMORY_HU_CHEAP_SECONDS`).  Elsewhere the budget-aware bound, at a
    hundredth of its cost where budgets bind, proves most trees (n = 1000, h_max 10:
    2 s against minutes), and a repaired Gomory-Hu tree is seldom the best start (at
    n = 500, h_max 10 it could not be repaired, after 80% of ``local``'s time).
    """
    from .nonmoving import forced_nonmoving

    if gomory_hu_seconds(instance.n) <= GOMORY_HU_CHEAP_SECONDS:
        return True
    return not instance.has_limits and int(forced_nonmoving(instance, root).sum()) <= 1


def optimistic_seconds(n: int, edges: int) -> float:
    """A lower estimate of :func:`gusfield_cut_tree`'s seconds: the build and ``n - 1`` cuts of ``edges`` edges."""
    return edges * (_BUILD_SECONDS_PER_EDGE + _CUT_SECONDS_PER_EDGE * max(n - 1, 0))


def gusfield_cut_tree(
    capacity: np.ndarray,
    *,
    certified: bool = False,
    deadline: Deadline = NEVER,
    backend: str = DEFAULT_BACKEND,
    trivial_cuts: bool | None = None,
    workers: int = 1,
):
    """Gomory-Hu cut tree of a symmetric capacity matrix (Gusfield's program MGH).

    Returns ``parent`` (node ``0`` is the root) and ``weight[v]``, the value of
    the cut between ``v`` and ``parent[v]``; removing edge ``(v, parent[v])``
    splits the nodes along that cut.  The ``n - 1`` minimum cuts come from one
    :class:`~milp_topo.core.bounds.min_cut.FlowNetwork` (a C max-flow on rounded-down
    integer capacities, refined until exact to the last bits of the floats);
    with ``certified=True`` the certified flow values are returned as a third
    array.  Their sum is a lower bound on the optimum of eq. 3 whatever the
    rounding: the pairs ``(s, parent[s])`` at the time of each cut form a
    spanning tree, whose minimum-cut values sum to at most the maximum spanning
    tree of minimum cuts, which is the Gomory-Hu value.  Capacities should be
    normalised (largest about 1).  ``deadline`` is checked before each cut, and
    before building the network: :class:`TimeUp` at once when even an optimistic
    estimate of the work (:func:`optimistic_seconds`) does not fit the time left,
    and after :data:`GIVE_UP_AFTER` cuts as soon as their mean seconds times the
    cuts left exceed :data:`GIVE_UP_FACTOR` times the time left.

    ``trivial_cuts`` (default: from :data:`~milp_topo.core.bounds.trivial_cut.TRIVIAL_CUT_MIN_N`
    nodes on): each cut is first tried as a trivial one, its smaller end alone, proven by a
    flow on short paths (:mod:`milp_topo.core.bounds.trivial_cut`); the max-flow decides the
    rest.  Gusfield's program is correct with any minimum cut, so the tree is a cut tree
    either way (where the larger end is ``s``'s partner, its side is every node but the
    partner, which may differ from the max-flow's side: another cut tree of the same value).
    After :data:`TRIVIAL_CUT_PROBE` tries the shortcut is tried only while at least a tenth
    of the tries so far proved their cut (on hotspot traffic none does).

    ``workers`` (default 1): with more, the cuts of the next nodes run ahead of their turn
    on that many processes (:mod:`milp_topo.core.bounds.cut_workers`); a node whose partner
    changed meanwhile is cut again, so the tree is the program's own with those cuts.
    """
    n = len(capacity)
    cap = np.asarray(capacity, dtype=float)
    if deadline.limited:
        edges = int(np.count_nonzero(np.triu(cap, k=1)))
        if optimistic_seconds(n, edges) > deadline.remaining():
            raise TimeUp
    trivial = n >= TRIVIAL_CUT_MIN_N if trivial_cuts is None else trivial_cuts
    parent = np.zeros(n, dtype=np.int64)
    weight = np.zeros(n, dtype=float)
    flows = np.zeros(n, dtype=float)
    rule = _ShortcutRule()
    started = time.perf_counter()
    first = 1  # the first node this process cuts itself
    if workers > 1 and n > 2:
        from .cut_workers import CutWorkers, WorkerLost

        try:
            with CutWorkers(cap, backend=backend, trivial=trivial, workers=workers) as pool:
                first = _gusfield_ahead(pool, workers, rule, parent, weight, flows, deadline, started)
        except WorkerLost as lost:  # a worker died (memory, a signal): the rest here, one cut at a time
            first = lost.node
    if first < n:
        cuts = CutSolver(cap, backend=backend, trivial=trivial)
        for s in range(first, n):
            _check_time(deadline, started, s, n)
            t = int(parent[s])
            side, flow_value, value, proved = cuts.cut(s, t, rule.worth_trying())
            rule.count(proved)
            _record(parent, weight, flows, s, t, side, flow_value, value)
    if certified:
        return parent, weight, flows
    return parent, weight


TRIVIAL_CUT_PROBE = 20  #: tries of the trivial-cut shortcut before its success rate decides


class _ShortcutRule:
    """Whether the next cut tries the shortcut: the first :data:`TRIVIAL_CUT_PROBE`, then while a tenth succeed."""

    def __init__(self) -> None:
        self.tried = self.proved = 0

    def worth_trying(self) -> bool:
        return self.tried < TRIVIAL_CUT_PROBE or 10 * self.proved >= self.tried

    def count(self, proved: bool) -> None:
        self.tried += 1
        self.proved += proved


def _check_time(deadline: Deadline, started: float, s: int, n: int) -> None:
    """The deadline before cut ``s``, and :data:`GIVE_UP_AFTER`'s projection of the cuts left."""
    deadline.check()
    if deadline.limited and s > GIVE_UP_AFTER:
        # the cuts so far say the rest cannot fit: stop now rather than at the deadline
        # (dense n = 1000: 0.3 s a cut, 5 minutes in all, against a 60 s limit)
        per_cut = (time.perf_counter() - started) / (s - 1)
        if per_cut * (n - s) > GIVE_UP_FACTOR * deadline.remaining():
            raise TimeUp


def _record(parent, weight, flows, s: int, t: int, side: np.ndarray, flow_value: float, value: float) -> None:
    """Cut ``s`` from ``t`` into the program's arrays (Gusfield's relink and the edge values)."""
    weight[s] = value
    flows[s] = flow_value
    if gusfield_relink(parent, side, s, t):
        weight[s], weight[t] = weight[t], value
        flows[s], flows[t] = flows[t], flow_value


def _gusfield_ahead(pool, workers: int, rule, parent, weight, flows, deadline: Deadline, started: float) -> int:
    """Gusfield's program with the next nodes' cuts computed ahead on ``pool`` (see :mod:`.cut_workers`).

    Returns ``n`` (every node cut); :class:`~.cut_workers.WorkerLost` carries the node to go on from.
    """
    n = len(parent)
    pending: dict[int, tuple[int, bool, object]] = {}  # node -> (partner, shortcut tried, its cut)
    ahead = 2 * workers
    next_node = 1
    for s in range(1, n):
        _check_time(deadline, started, s, n)
        while next_node < n and next_node < s + ahead:
            pending[next_node] = (int(parent[next_node]), rule.worth_trying(), None)
            next_node += 1
        for v, (t_v, flag, job) in pending.items():
            if job is None:
                pending[v] = (t_v, flag, pool.submit(v, t_v, flag))
        t = int(parent[s])
        t_s, flag, job = pending.pop(s)
        if t_s != t:  # its partner changed since: cut again
            job = pool.submit(s, t, flag)
        side, flow_value, value, proved = pool.wait(job, deadline, node=s)
        rule.count(proved)
        _record(parent, weight, flows, s, t, side, flow_value, value)
        for v, (t_v, flag_v, _) in list(pending.items()):
            if int(parent[v]) != t_v:
                pending[v] = (int(parent[v]), flag_v, None)  # resubmitted at the next step
    return n


def gusfield_relink(parent: np.ndarray, side: np.ndarray, s: int, t: int) -> bool:
    """One step of Gusfield's program after the cut ``side`` between ``s`` and its partner ``t`` (in place).

    The nodes on ``s``'s side that hung below ``t`` hang below ``s``; if ``t``'s own
    partner is on ``s``'s side too, ``s`` takes it and ``t`` hangs below ``s``.  Returns
    whether that last exchange happened (the caller swaps the two edges' values).
    """
    move = side & (parent == t)
    move[s] = False
    parent[move] = s
    if side[parent[t]] and t != 0:
        parent[s] = parent[t]
        parent[t] = s
        return True
    return False


def certified_min_cut(capacity: np.ndarray, s: int, t: int, *, rounds: int = 4) -> tuple[np.ndarray, float]:
    """A minimum ``s``-``t`` cut of an undirected capacity matrix, with a certified flow.

    One query on a fresh :class:`~milp_topo.core.bounds.min_cut.FlowNetwork` (build one
    network for many queries).

    Returns
    -------
    side : numpy.ndarray of bool
        ``side[v]``: ``v`` is on ``s``'s side.
    flow_value : float
        The total certified flow (a lower bound on the minimum cut value).
    """
    return FlowNetwork(capacity, rounds=rounds).min_cut(s, t)


def gusfield_cut_tree_exact(capacity: np.ndarray, *, deadline: Deadline = NEVER) -> tuple[np.ndarray, np.ndarray]:
    """:func:`gusfield_cut_tree` with networkx minimum cuts on exact integers (slow reference)."""
    import networkx as nx

    n = len(capacity)
    exact = _exact_integers(capacity)
    g = nx.Graph()
    g.add_nodes_from(range(n))
    iu, ju = np.nonzero(np.triu(capacity, k=1))
    g.add_weighted_edges_from(((int(i), int(j), exact[i][j]) for i, j in zip(iu, ju, strict=True)), weight="capacity")
    parent = np.zeros(n, dtype=np.int64)
    weight = np.zeros(n, dtype=float)
    for s in range(1, n):
        deadline.check()
        t = int(parent[s])
        exact_value, (side_s, _) = nx.minimum_cut(g, s, t, capacity="capacity")
        value = float(capacity[np.ix_(sorted(side_s), [i for i in range(n) if i not in side_s])].sum())
        weight[s] = value
        for i in range(n):
            if i != s and i in side_s and parent[i] == t:
                parent[i] = s
        if parent[t] in side_s and t != 0:
            parent[s] = parent[t]
            parent[t] = s
            weight[s] = weight[t]
            weight[t] = value
    return parent, weight


def _exact_integers(a: np.ndarray) -> list[list[int]]:
    """The matrix scaled by one power of two so that every entry is an exact integer.

    networkx's minimum cut reads the cut off saturated arcs (``flow ==
    capacity``); with float capacities rounding hides saturation and returns a
    side that is not a minimum cut.  Python integers are exact at any size.
    """
    finite = a[a > 0]
    if finite.size == 0:
        return [[0] * len(a) for _ in range(len(a))]
    shift = max(53 - math.frexp(float(x))[1] for x in np.unique(finite))
    shift = max(shift, 0)
    return [[int(Fraction(float(x)) * (1 << shift)) for x in row] for row in a]


def two_hop_flows(cap: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Per pair, ``cap[s, t] + sum_w min(cap[s, w], cap[w, t])``: a flow on the direct edge and every two-hop path.

    The paths share no edge, so this is a feasible ``s``-``t`` flow, at most the minimum
    cut (the diagonal must be 0).  ``O(n)`` per pair, in chunks of rows.
    """
    out = np.empty(len(s))
    chunk = max(1, (1 << 22) // max(len(cap), 1))
    for a in range(0, len(s), chunk):
        ss, tt = s[a : a + chunk], t[a : a + chunk]
        out[a : a + chunk] = cap[ss, tt] + np.minimum(cap[ss], cap[tt]).sum(axis=1)
    return out


class CutTreeBound:
    """A spanning-tree bound on the Gomory-Hu value of ``cap``, raised one cut at a time.

    Node ``s`` pairs with a smaller partner and holds ``low[s]``, a flow between them:
    first the two-hop flow to node 0, then the certified flow of Gusfield's cut of ``s``
    when larger.  Any smaller partner per node makes a spanning tree, and a Gusfield
    partner is always smaller (0 or a node already cut), so ``low.sum()`` is a lower
    bound on the Gomory-Hu value at every step.  The nodes (node 0 stays first) are
    renumbered in the order of what a cut can add (``gap``: the two-hop flow's shortfall
    against the node's whole traffic, which bounds every cut around it; any numbering
    is a valid program); once the next node's two-hop flow is its whole traffic no cut
    can add anything, and the sum is the Gomory-Hu value: the full program's sum with
    these maxima is at most the Gomory-Hu value and at least it.

    ``saturated_rtol``: a node whose two-hop flow is this close to its whole traffic
    is not cut (nothing is left to refine).  Used by
    :func:`milp_topo.core.bounds.budget_aware.partial_budget_aware_bound`.
    """

    def __init__(self, cap: np.ndarray, backend: str, *, saturated_rtol: float = MAX_FLOW_RTOL):
        n = len(cap)
        low = np.zeros(n)
        if n > 1:
            low[1:] = two_hop_flows(cap, np.arange(1, n), np.zeros(n - 1, dtype=np.int64))
        gap = cap.sum(axis=1) - low
        gap[0] = 0.0
        perm = np.concatenate([[0], 1 + np.argsort(-gap[1:], kind="stable")])
        self.cap = cap[np.ix_(perm, perm)]
        self.low = low[perm]
        self.gap = gap[perm]
        self.backend = backend
        self.parent = np.zeros(n, dtype=np.int64)
        self.next = 1
        self.net: FlowNetwork | None = None
        self.finished = n <= 1
        self.saturated_rtol = saturated_rtol

    def next_gap(self) -> float | None:
        """What the next cut can add at most; None when the sum is the Gomory-Hu value."""
        if self.finished or self.next >= len(self.cap):
            self.finished = True
            return None
        s = self.next
        if self.gap[s] <= self.saturated_rtol * self.low[s]:
            self.finished = True
            return None
        return float(self.gap[s])

    def step(self, deadline: Deadline) -> bool:
        """Cut the next node (False if the network would not be built in time)."""
        if self.net is None:
            edges = int(np.count_nonzero(np.triu(self.cap, k=1)))
            if deadline.limited and edges * _BUILD_SECONDS_PER_EDGE > deadline.remaining():
                return False
            self.net = FlowNetwork(self.cap, backend=self.backend)
        s = self.next
        parent = self.parent
        t = int(parent[s])
        side, flow_value = self.net.min_cut(s, t)
        self.low[s] = max(self.low[s], flow_value)
        gusfield_relink(parent, side, s, t)
        self.next += 1
        return True

    def value(self) -> float:
        """The bound now: the nodes not cut yet take the two-hop flow to their partner of the moment if larger."""
        n = len(self.cap)
        if self.next < n:
            rest = np.arange(self.next, n)
            partner = np.where(self.parent[rest] < rest, self.parent[rest], 0)
            self.low[rest] = np.maximum(self.low[rest], two_hop_flows(self.cap, rest, partner))
        return float(self.low.sum())


def gomory_hu_of(
    instance: Instance, deadline: Deadline = NEVER
) -> tuple[list[tuple[int, int]] | None, float, Instance]:
    """The Gomory-Hu tree's edges, its cost in normalised units, and the instance it is cached on.

    Computed on the user's instance, where it is cached and shared with the
    solution layer and the heuristics (one computation per solve); the tree does
    not depend on the unit.  If that overflows (flows near the ends of the float
    range), the normalised instance is used instead.  If ``deadline`` passes
    first, the edges are ``None`` and the cost ``-inf`` (no bound from it).
    """
    try:
        try:
            gh = gomory_hu(instance, deadline=deadline)
            return gh.edges, gh.cost / instance.flow_scale, instance
        except (OverflowError, FloatingPointError):
            gh = gomory_hu(instance.normalized, deadline=deadline)
            return gh.edges, gh.cost, instance.normalized
    except TimeUp:
        return None, -np.inf, instance
