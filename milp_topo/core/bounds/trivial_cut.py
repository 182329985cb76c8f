"""A certified flow that proves a trivial cut minimum without a maximum flow.

On dense requirements (uniform traffic) nearly every minimum cut of Gusfield's
program is *trivial*: it puts one of its two ends alone on a side, ``{a}`` with
value ``deg(a) = sum_x S[a, x]``.  Proving that takes a flow of value ``deg(a)``
from ``a`` to the other end ``b``; a general maximum flow on the dense network
costs about 0.1 s at n = 1000 (OR-Tools), ``n - 1`` times.  Most of that flow is
found directly, on paths of at most three edges (:func:`trivial_cut_flow`):

1. the edge ``a b`` itself;
2. ``a x b`` for every other ``x``, carrying ``p_x = min(S[a, x], S[x, b])`` (the
   two-hop flow of :func:`~milp_topo.core.bounds.gomory_hu.two_hop_flows`);
3. what is left: ``x`` still has ``S[a, x] - p_x`` to pass on (the set ``A``) and
   ``y`` can still take ``S[y, b] - p_y`` to ``b`` (the set ``B``; no robot is in
   both), and the edges between ``A`` and ``B``, not used yet, carry it in
   proportional rounds on what each round leaves: ``F[x, y] = min(R[x, y], a_x b_y / sum_B b)``, whose rows
   sum to at most ``a_x`` and, when ``sum_A a <= sum_B b``, columns to at most
   ``b_y``.

The paths of the three kinds use disjoint capacity (each edge ``a x`` and ``x b``
is split between its two-hop path and its share of step 3, and the edges of
step 3 join ``A`` to ``B`` only), so the sum is a feasible flow.  Everything runs on
integers (:class:`IntegerCapacities`: the capacities scaled by a power of two and
rounded *down*, so an integer flow divided by the scale is feasible for the true
capacities, and every sum is exact); a round's shares are rounded down and
checked against their limits before they are used.  When the flow reaches the
trivial cut's value (to the same relative tolerance as
:meth:`~milp_topo.core.bounds.min_cut.FlowNetwork.min_cut`), the cut is minimum by
max-flow min-cut duality; otherwise the caller runs the maximum flow.  Measured
(2026-12-24, a uniform n = 1000 file with unlimited budgets): all of Gusfield's
first 199 cuts proven this way, about 11 ms a cut against about 0.125 s for
OR-Tools' maximum flow; on hotspot traffic, where the cuts are not trivial, none.

Why hand-written: this is a shortcut *in front of* the C max-flow (which still
decides every cut the shortcut cannot prove); no library offers a certificate for
one given cut.
"""

from __future__ import annotations

import math

import numpy as np

from .min_cut import FlowNetwork

__all__ = [
    "IntegerCapacities",
    "trivial_cut_flow",
    "proven_trivial_cut",
    "CutSolver",
    "TRIVIAL_CUT_MIN_N",
    "TRIVIAL_CUT_ROUNDS",
]

#: Gusfield's program tries the shortcut from this many nodes on (below it a maximum
#: flow costs milliseconds and the program's cuts stay the C max-flow's own).
TRIVIAL_CUT_MIN_N = 200
#: Most proportional rounds of step 3 (each sends about three quarters of what is left on
#: dense uniform traffic, n = 60-1000).
TRIVIAL_CUT_ROUNDS = 40
_INT_BITS = 61  # every row sum of the scaled matrix stays below 2^61 < 2^63


class IntegerCapacities:
    """A symmetric capacity matrix scaled by a power of two and rounded down to ``int64``.

    ``scale`` is chosen so that every row sum fits ``2^61``; ``units[x, y] / scale
    <= capacity[x, y]`` exactly (scaling by a power of two is exact in floating
    point, and the floor only lowers).

    Parameters
    ----------
    capacity : numpy.ndarray
        Symmetric non-negative ``n x n`` matrix; the diagonal is ignored.
    """

    def __init__(self, capacity: np.ndarray):
        cap = np.asarray(capacity, dtype=float)
        n = len(cap)
        peak = float(cap.max()) if cap.size else 0.0
        exponent = math.frexp(max(n, 1) * peak)[1] if peak > 0.0 else 0
        self.scale = math.ldexp(1.0, _INT_BITS - exponent)
        units = np.floor(cap * self.scale).astype(np.int64)
        np.fill_diagonal(units, 0)
        self.units = units
        self.degree = units.sum(axis=1)  #: each node's whole capacity, in units

    def to_flow(self, units: int) -> float:
        """``units / scale`` rounded down to a float: a flow value that is still feasible."""
        value = float(units)
        if value > units:  # the conversion rounded up
            value = math.nextafter(value, 0.0)
        return value / self.scale


def trivial_cut_flow(
    caps: IntegerCapacities, a: int, b: int, *, enough: int = 0, rounds: int = TRIVIAL_CUT_ROUNDS
) -> int:
    """A feasible ``a``-``b`` flow in units on paths of at most three edges (see the module).

    Call it with ``caps.degree[a] <= caps.degree[b]``: then step 3's columns cannot
    overflow and the flow can reach ``caps.degree[a]``, the value of the cut ``{a}``.
    The rounds stop when at most ``enough`` units are left to send, when a round sends
    less than a twentieth of what is left (the rest needs longer paths, or the cut is not
    minimum), or after ``rounds``.  The result is never more than the maximum flow (it is
    a flow).
    """
    C = caps.units
    ca = C[a].copy()
    cb = C[b].copy()
    ca[[a, b]] = 0
    cb[[a, b]] = 0
    p = np.minimum(ca, cb)
    total = int(C[a, b]) + int(p.sum())
    supply = ca - p  # what x can still pass on from a
    room = cb - p  # what y can still pass on to b
    A = np.flatnonzero(supply > 0)
    B = np.flatnonzero(room > 0)
    if len(A) == 0 or len(B) == 0:
        return total
    R = C[np.ix_(A, B)]  # a copy: step 3's residual capacities
    av = supply[A]
    bv = room[B]
    for _ in range(rounds):
        want = int(av.sum())
        have = int(bv.sum())
        if want <= enough or have == 0 or want > have:
            break
        share = np.outer(av.astype(float), bv.astype(float) / float(have))
        F = np.floor(np.minimum(share, R.astype(float))).astype(np.int64)
        np.minimum(F, R, out=F)  # the float image of R may round above R
        rows, cols = F.sum(axis=1), F.sum(axis=0)
        if (rows > av).any() or (cols > bv).any():  # float rounding of the shares: never trust, check
            F = np.floor(F * (1.0 - 1e-9)).astype(np.int64)
            rows, cols = F.sum(axis=1), F.sum(axis=0)
            if (rows > av).any() or (cols > bv).any():
                break
        sent = int(rows.sum())
        total += sent
        if 20 * sent < want:
            break
        av = av - rows
        bv = bv - cols
        R = R - F
        keep_a, keep_b = av > 0, bv > 0  # only rows and columns with something left
        if not keep_a.all() or not keep_b.all():
            av, bv, R = av[keep_a], bv[keep_b], R[np.ix_(keep_a, keep_b)]
    return total


def proven_trivial_cut(caps: IntegerCapacities, net: FlowNetwork, s: int, t: int) -> tuple[np.ndarray, float] | None:
    """The cut around the smaller of ``s`` and ``t`` and its certified flow, when short paths prove it least."""
    small, large = (s, t) if caps.degree[s] <= caps.degree[t] else (t, s)
    if caps.degree[small] <= 0:
        return None  # an isolated end: FlowNetwork.min_cut's own case
    enough = int(caps.degree[small] * (0.5 * net.rtol))  # units that may stay unsent
    flow_value = caps.to_flow(trivial_cut_flow(caps, small, large, enough=enough))
    side = np.zeros(len(caps.units), dtype=bool)
    if small == s:
        side[s] = True
    else:
        side[:] = True
        side[t] = False
    cut = net.cut_value(side)
    if cut - flow_value > net.rtol * cut:
        return None
    return side, flow_value


class CutSolver:
    """One process's minimum cuts: a :class:`FlowNetwork`, and the trivial-cut shortcut in front of it."""

    def __init__(self, cap: np.ndarray, *, backend: str, trivial: bool):
        self.net = FlowNetwork(cap, backend=backend)
        self.caps = IntegerCapacities(cap) if trivial else None

    def cut(self, s: int, t: int, try_trivial: bool) -> tuple[np.ndarray, float, float, bool]:
        """A minimum ``s``-``t`` cut: its side, its certified flow, its value, and whether the shortcut proved it."""
        found = proven_trivial_cut(self.caps, self.net, s, t) if try_trivial and self.caps is not None else None
        side, flow_value = found if found is not None else self.net.min_cut(s, t)
        return side, flow_value, self.net.cut_value(side), found is not None
