"""Least cuts between two node sets, for the branch-and-bound's edge-form bounds (igraph's max-flow).

The bnb's bounds bound each tree edge's traffic from below by a least cut
``lambda(A, B) = min { S(X, V - X) : A <= X, X disjoint from B }``.  By weak
duality any flow from ``A`` to ``B`` is at most that, so every value here is a
flow (never a cut): rounding or an early stop can only weaken the bound.

Two steps, the cheap one first:

1. the *two-hop flow* on the graph with ``A`` and ``B`` contracted: the direct
   edge plus, through every free node ``w``, ``min(c(A, w), c(w, B))`` (paths
   that share no edge, so together a flow).  When it meets the trivial cut
   ``min(S(A, V - A), S(B, V - B))`` it is the least cut and nothing else runs;
2. otherwise a maximum flow by python-igraph (push-relabel in C), a library the
   MILP's path does not use for its cuts (that path uses OR-Tools,
   ``core/bounds/min_cut.py``), so a bug in one cannot hide in both.

A search asks for the same least cut again and again: a placed node's sets change only
when a placement below it or near it does.  :class:`CutMemo` keeps the maximum flows of
one requirement matrix by their two sets, so each is run once (hotspot ``n = 100``,
``h_max`` 10, 30 s of search: 52 287 maximum flows asked for, 3 640 different).  The
memo is bounded; the value of a pair of sets is a function of the sets and ``S`` alone,
so a remembered value is the value the flow would give again.

igraph computes in floating point; its value is multiplied by ``1 - FLOW_RTOL``
so that its rounding (of the order of ``n`` ulps of the total capacity) cannot
put it above the true least cut.  ``FLOW_RTOL`` is far below the search's
pruning tolerance (``1e-12``), so a bound that is exact still prunes.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from ...core.contract.result import Deadline, TimeUp
from ._igraph import igraph

__all__ = ["least_cut", "least_cuts", "FLOW_RTOL", "FlowCounter", "CutMemo"]

FLOW_RTOL = 1e-13
# What one memo may hold: about 16 MB of keys and values whatever ``n`` (a search keeps
# two, and the placement being searched two more: ``store.working_bytes`` counts four).
MEMO_BYTES = 16 << 20


class CutMemo:
    """Values already computed for one requirement matrix ``S``, by the node sets that define them.

    A bounded least-recently-used map from a key (the packed bits of the sets) to a
    value.  It belongs to one matrix: :func:`least_cuts` refuses a memo of another.
    ``hits`` and ``misses`` count its use.

    Examples
    --------
    >>> S = np.array([[0.0, 1.0], [1.0, 0.0]])
    >>> memo = CutMemo(S)
    >>> memo.get(b"k") is None, memo.put(b"k", 2.0), memo.get(b"k")
    (True, None, 2.0)
    """

    def __init__(self, S: np.ndarray, max_bytes: int = MEMO_BYTES):
        self.S = S
        # A key is two packed sets; an entry costs about 160 bytes besides it.
        self.capacity = max(1024, max_bytes // (2 * ((len(S) + 7) // 8) + 160))
        self._values: OrderedDict[bytes, float] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def check(self, S: np.ndarray) -> None:
        """``ValueError`` unless this memo is ``S``'s."""
        if self.S is not S:
            raise ValueError("the memo of least cuts belongs to another requirement matrix")

    def get(self, key: bytes) -> float | None:
        value = self._values.get(key)
        if value is None:
            self.misses += 1
        else:
            self.hits += 1
            self._values.move_to_end(key)
        return value

    def put(self, key: bytes, value: float) -> None:
        self._values[key] = value
        if len(self._values) > self.capacity:
            self._values.popitem(last=False)

    def __len__(self) -> int:
        return len(self._values)


class FlowCounter:
    """How many least cuts were asked for, and how many needed a maximum flow."""

    def __init__(self) -> None:
        self.cuts = 0
        self.max_flows = 0


_COUNT = FlowCounter()


def least_cut(S: np.ndarray, inside: np.ndarray, outside: np.ndarray, deadline: Deadline) -> float:
    """A flow from the node set ``inside`` to ``outside`` in the graph ``S``: at most their least cut.

    Equal to the least cut up to ``FLOW_RTOL`` (relative), below it never.
    Raises :class:`~milp_topo.core.contract.result.TimeUp` once ``deadline`` has passed
    (checked before a maximum flow).

    Examples
    --------
    >>> S = np.array([[0.0, 2.0, 0.0], [2.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    >>> least_cut(S, np.array([True, False, False]), np.array([False, False, True]), Deadline.never())
    1.0
    """
    _COUNT.cuts += 1
    free = np.flatnonzero(~inside & ~outside)
    a_row = S[inside].sum(axis=0)
    b_row = S[outside].sum(axis=0)
    direct = float(a_row[outside].sum())
    if len(free) == 0:
        return direct
    ca = a_row[free]
    cb = b_row[free]
    two_hop = direct + float(np.minimum(ca, cb).sum())
    # The trivial cuts X = A and X = V - B in the contracted graph.
    trivial = direct + min(float(ca.sum()), float(cb.sum()))
    if two_hop >= trivial:
        return two_hop
    return _max_flow(S, free, ca, cb, direct, two_hop, deadline)


def least_cuts(
    S: np.ndarray, inside: np.ndarray, outside: np.ndarray, deadline: Deadline, memo: CutMemo | None = None
) -> np.ndarray:
    """:func:`least_cut` for many pairs of sets at once: row ``i`` of ``inside`` against row ``i`` of ``outside``.

    The two-hop flows and the trivial cuts of all rows are a few matrix products
    (one Python call instead of one per cut: at ``n = 100`` a stay-state bound asks
    for 50-100 cuts, of which 95% are settled by the two-hop flow, and each call's
    numpy overhead was most of the bound's time); only the rows where the two-hop
    flow falls short of the trivial cut get a maximum flow, exactly as
    :func:`least_cut` does.  Every value is a flow, at most its least cut.  With a
    ``memo`` (of this ``S``) a maximum flow already run for the same two sets is not run
    again.

    Examples
    --------
    >>> S = np.array([[0.0, 2.0, 0.0], [2.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    >>> least_cuts(S, np.array([[True, False, False]]), np.array([[False, False, True]]), Deadline.never())
    array([1.])
    """
    if memo is not None:
        memo.check(S)
    inside = np.asarray(inside, dtype=bool)
    outside = np.asarray(outside, dtype=bool)
    k = len(inside)
    if k == 0:
        return np.zeros(0)
    _COUNT.cuts += k
    A = inside.astype(float) @ S  # [i, w] = S(A_i, w)
    B = outside.astype(float) @ S
    direct = (A * outside).sum(axis=1)
    free = ~inside & ~outside
    ca = np.where(free, A, 0.0)
    cb = np.where(free, B, 0.0)
    two_hop = direct + np.minimum(ca, cb).sum(axis=1)
    trivial = direct + np.minimum(ca.sum(axis=1), cb.sum(axis=1))
    out = two_hop.copy()
    rows = np.flatnonzero((two_hop < trivial) & free.any(axis=1))
    if memo is None or not len(rows):
        for i in rows:
            f = np.flatnonzero(free[i])
            out[i] = _max_flow(S, f, ca[i, f], cb[i, f], float(direct[i]), float(two_hop[i]), deadline)
        return out
    keys = np.concatenate([np.packbits(inside[rows], axis=1), np.packbits(outside[rows], axis=1)], axis=1)
    for i, key in zip(rows, keys, strict=True):
        key = key.tobytes()
        value = memo.get(key)
        if value is None:
            f = np.flatnonzero(free[i])
            value = _max_flow(S, f, ca[i, f], cb[i, f], float(direct[i]), float(two_hop[i]), deadline)
            memo.put(key, value)
        out[i] = value
    return out


def _max_flow(
    S: np.ndarray, free: np.ndarray, ca: np.ndarray, cb: np.ndarray, direct: float, two_hop: float, deadline: Deadline
) -> float:
    """The least cut's flow by igraph: ``S`` over ``free``, the two sides contracted (capacities ``ca``, ``cb``)."""
    if deadline.expired():
        raise TimeUp
    _COUNT.max_flows += 1
    sub = S[np.ix_(free, free)]
    k = len(free)
    iu, ju = np.nonzero(np.triu(sub, 1) > 0)
    src, snk = k, k + 1
    ia = np.flatnonzero(ca > 0)
    ib = np.flatnonzero(cb > 0)
    edges = np.concatenate(
        [
            np.column_stack([iu, ju]),
            np.column_stack([np.full(len(ia), src), ia]),
            np.column_stack([ib, np.full(len(ib), snk)]),
        ]
    )
    caps = np.concatenate([sub[iu, ju], ca[ia], cb[ib]])
    graph = igraph.Graph(n=k + 2, edges=edges, directed=False)
    flow = graph.maxflow_value(src, snk, capacity=caps.tolist())
    return direct + max(two_hop - direct, float(flow) * (1.0 - FLOW_RTOL))


def counts() -> dict[str, int]:
    """The least cuts asked for and the maximum flows run, since the process started."""
    return {"cuts": _COUNT.cuts, "max_flows": _COUNT.max_flows}
