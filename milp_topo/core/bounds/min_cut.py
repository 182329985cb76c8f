"""Certified minimum cuts of an undirected capacity network, on a C max-flow.

A :class:`FlowNetwork` is built once from a symmetric capacity matrix and answers
any number of ``s``-``t`` minimum-cut queries (Gusfield's cut tree asks ``n - 1``).
Each query returns the cut side and a *certified* flow value: the sum of flows
that are feasible for the true float capacities, hence a lower bound on the
minimum cut that needs no floating-point argument.

How: each round scales the residual capacities by a power of two, rounds them
*down* to integers (so the round's flow fits the true capacities) and runs an
integer maximum flow; the next round works on what is left, much finer.  The cut
is the set reachable from ``s`` in the last round's residual network.  Rounds
stop when the cut's true value exceeds the certified flow by at most
``rtol`` relative (or by nothing measurable).

Three C back ends, measured in ``benchmarks/bench_bounds.py``:

- ``"ortools"``: OR-Tools' ``SimpleMaxFlow`` (push-relabel, C++) on 64-bit
  integer capacities, so one round of about ``2^50`` steps is usually enough.  The
  arcs are added once per network and only their capacities change per query.
  Measured on the budget-aware bound at n = 1000 (``bench_bounds.py --part aware``):
  1.73 s against scipy's 3.61 s on hotspot traffic (112 cuts), 0.55 s against 0.84 s
  on mixed; on one dense 1000-node network both take about 0.3 s a cut;
- ``"scipy"``: :func:`scipy.sparse.csgraph.maximum_flow` (Dinic), 32-bit integer
  capacities, so about ``2^30`` steps per round and usually two rounds.
- ``"igraph"``: python-igraph's push-relabel on doubles; integer-valued doubles
  below ``2^50`` are exact, so one round is usually enough.  Optional.

and, for networks of at most :data:`SMALL_NETWORK` nodes, ``"python"``: a
hand-written Edmonds-Karp on the same integer units.  Why hand-written: with
Pyomo loaded, importing scipy runs Pyomo's import hook, which imports
``scipy.stats`` too (0.8 s measured, ``benchmarks/bench_startup.py``); a cold
``milp-topo solve`` of a paper-sized instance then spends most of its time
importing.  On 16 nodes the augmenting paths take milliseconds.  ``"auto"``
(the default) picks ``"python"`` up to :data:`SMALL_NETWORK` nodes, else ``"ortools"``
(``"scipy"`` if OR-Tools cannot be imported).

Capacities are expected normalised (largest entry about 1); nothing overflows for
any finite non-negative input, the tiniest ones are only resolved less finely.
"""

from __future__ import annotations

import math

import numpy as np

from ..tolerances import CUT_SUM_SLACK

__all__ = ["FlowNetwork", "available_backends", "SMALL_NETWORK"]

SMALL_NETWORK = 16  #: "auto" uses the pure-Python max-flow up to this many nodes

_SCIPY_UNITS = 30  # arcs, residuals and flow value < 2^30: scipy's int32 cannot overflow
_IGRAPH_UNITS = 50  # integer-valued doubles below 2^53 add exactly
# OR-Tools' int64: no arc above 2^50, and every excess (at most what leaves s: n arcs) below 2^62
_ORTOOLS_UNITS = 50
_MAX_EXPONENT = 1000  # 2.0 ** 1000 is finite; finer than that nothing matters


def available_backends() -> list[str]:
    """The max-flow back ends importable here, fastest first (see the benchmark)."""
    out = ["scipy", "python"]
    if _has_ortools():
        out = ["ortools", *out]
    try:
        import igraph  # noqa: F401
    except ImportError:  # pragma: no cover - igraph is optional
        return out
    return out + ["igraph"]


def _has_ortools() -> bool:
    try:
        from ortools.graph.python import max_flow  # noqa: F401
    except ImportError:  # pragma: no cover - a core dependency; scipy is the fallback
        return False
    return True


class FlowNetwork:
    """An undirected network with certified minimum ``s``-``t`` cuts.

    Parameters
    ----------
    capacity : numpy.ndarray
        Symmetric non-negative ``n x n`` matrix (the diagonal is ignored).
    backend : {"auto", "ortools", "scipy", "igraph", "python"}
        Which max-flow to use (default ``"auto"``: ``"python"`` up to
        :data:`SMALL_NETWORK` nodes, else ``"ortools"``, the fastest C one measured).
    rtol : float
        Relative gap between the cut and its certified flow at which a query stops.
    rounds : int
        Most refinement rounds per query.

    Examples
    --------
    >>> cap = np.array([[0, 2, 1], [2, 0, 3], [1, 3, 0]], dtype=float)
    >>> side, flow = FlowNetwork(cap).min_cut(0, 2)
    >>> side.tolist(), flow
    ([True, False, False], 3.0)
    """

    def __init__(self, capacity: np.ndarray, *, backend: str = "auto", rtol: float = 4e-13, rounds: int = 4):
        if backend not in ("auto", "ortools", "scipy", "igraph", "python"):
            raise ValueError(f"backend must be 'auto', 'ortools', 'scipy', 'igraph' or 'python', got {backend!r}")
        cap = np.asarray(capacity, dtype=float)
        n = len(cap)
        if backend == "auto":
            backend = "python" if n <= SMALL_NETWORK else ("ortools" if _has_ortools() else "scipy")
        self.n = n
        self.backend = backend
        self.rtol = rtol
        self.rounds = rounds
        iu, ju = np.nonzero(np.triu(cap, k=1))
        self.eu = iu.astype(np.int64)  # edge e joins eu[e] < ev[e]
        self.ev = ju.astype(np.int64)
        self.w = cap[iu, ju]
        m = len(self.w)
        self.total = np.bincount(self.eu, self.w, n) + np.bincount(self.ev, self.w, n)
        # Arcs: both directions of every edge, in CSR order (row, then column).
        rows = np.concatenate([self.eu, self.ev])
        cols = np.concatenate([self.ev, self.eu])
        order = np.lexsort((cols, rows))
        self.arc_row = rows[order]
        self.arc_col = cols[order]
        self.arc_edge = np.concatenate([np.arange(m), np.arange(m)])[order]
        self.arc_sign = np.concatenate([np.ones(m), -np.ones(m)])[order]  # +1: along eu -> ev
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(np.int32)
        self.indices = self.arc_col.astype(np.int32)
        self._forward = np.flatnonzero(self.arc_sign > 0)  # arc index of each edge's eu -> ev direction
        self._forward = self._forward[np.argsort(self.arc_edge[self._forward])]
        self._graph = None
        self._solver = None
        if backend == "igraph":
            import igraph

            self._graph = igraph.Graph(n=n, edges=np.column_stack([self.eu, self.ev]).tolist(), directed=False)

    def cut_value(self, side: np.ndarray) -> float:
        """The total capacity of the edges with exactly one end in ``side``."""
        cross = side[self.eu] != side[self.ev]
        return float(self.w[cross].sum())

    def min_cut(self, s: int, t: int) -> tuple[np.ndarray, float]:
        """A minimum ``s``-``t`` cut and its certified flow value.

        Returns
        -------
        side : numpy.ndarray of bool
            ``side[v]``: ``v`` is on ``s``'s side (``side[s]`` true, ``side[t]`` false).
        flow_value : float
            Total flow of the rounds, feasible for the true capacities: a lower
            bound on the minimum cut value.
        """
        n = self.n
        net = np.zeros(len(self.w))  # net flow along eu -> ev, |net| <= w
        total = 0.0
        side = np.zeros(n, dtype=bool)
        side[s] = True
        # No arc of a maximum flow (in an acyclic decomposition) carries more than
        # the flow value, so capping arcs at an upper bound on the minimum cut
        # changes no flow value and lets the rounds be finer.
        missing = float(min(self.total[s], self.total[t]))
        if missing <= 0.0:  # an isolated end: the cut around it is empty
            if self.total[s] > 0.0:
                side[:] = True
                side[t] = False
            return side, 0.0
        units_max = {"igraph": _IGRAPH_UNITS, "ortools": _ORTOOLS_UNITS}.get(self.backend, _SCIPY_UNITS)
        for k in range(self.rounds):
            if k == 0:
                up = down = np.minimum(self.w, missing)  # nothing used yet: exact
            else:
                # an absolute margin against the rounding of `w -+ net`
                margin = 4.0 * np.spacing(np.maximum(self.w, np.abs(net)))
                up = np.clip(self.w - net - margin, 0.0, missing)  # residual along eu -> ev
                down = np.clip(self.w + net - margin, 0.0, missing)  # along ev -> eu
            if self.backend == "igraph":
                # push-relabel piles excess up to what leaves s: bound every node total
                peak = float((np.bincount(self.eu, up, n) + np.bincount(self.ev, down, n)).max())
            else:
                # Dinic only moves path flows: arcs, residuals (<= 2 arcs) and the
                # value (<= missing) must fit in int32; node totals may not.  OR-Tools'
                # excesses are at most what leaves s, n arcs of at most 2^50: int64 holds it.
                peak = 2.0 * missing
            if peak <= 0.0:
                break
            scale = math.ldexp(1.0, min(units_max - math.frexp(peak)[1], _MAX_EXPONENT))
            value, side, edge_flow = self._max_flow(s, t, np.floor(up * scale), np.floor(down * scale))
            if value == 0:
                break
            total += value / scale
            cut = self.cut_value(side)
            missing = cut - total
            if missing <= self.rtol * cut or k + 1 == self.rounds:
                break
            net += edge_flow() / scale
            missing *= 1.0 + CUT_SUM_SLACK  # the float sum `cut` may be a little low
        return side, total

    def _max_flow(self, s: int, t: int, units_up: np.ndarray, units_down: np.ndarray):
        """One integer max-flow round: its value, the source side and a function giving the flow per edge."""
        if self.backend == "igraph":
            return self._max_flow_igraph(s, t, units_up, units_down)
        if self.backend == "python":
            return self._max_flow_python(s, t, units_up, units_down)
        if self.backend == "ortools":
            return self._max_flow_ortools(s, t, units_up, units_down)
        return self._max_flow_scipy(s, t, units_up, units_down)

    def _max_flow_ortools(self, s, t, units_up, units_down):
        """OR-Tools' push-relabel; its arcs ``eu -> ev`` then ``ev -> eu`` are added once per network."""
        from ortools.graph.python import max_flow

        m = len(self.w)
        if self._solver is None:
            self._solver = max_flow.SimpleMaxFlow()
            tails = np.concatenate([self.eu, self.ev]).astype(np.int32)
            heads = np.concatenate([self.ev, self.eu]).astype(np.int32)
            self._arcs = np.asarray(
                self._solver.add_arcs_with_capacity(tails, heads, np.zeros(2 * m, dtype=np.int64)), dtype=np.int32
            )
        solver = self._solver
        solver.set_arcs_capacity(self._arcs, np.concatenate([units_up, units_down]).astype(np.int64))
        status = solver.solve(int(s), int(t))
        if status != solver.OPTIMAL:  # pragma: no cover - the units keep every excess inside int64
            raise RuntimeError(f"OR-Tools max-flow ended with status {status}")
        side = np.zeros(self.n, dtype=bool)
        side[solver.get_source_side_min_cut()] = True

        def edge_flow() -> np.ndarray:  # net flow along eu -> ev
            arc = np.asarray(solver.flows(self._arcs), dtype=float)
            return arc[:m] - arc[m:]

        return float(solver.optimal_flow()), side, edge_flow

    def _max_flow_python(self, s, t, units_up, units_down):
        """Edmonds-Karp (shortest augmenting paths) on exact Python integers, for small networks."""
        n = self.n
        eu, ev = self.eu.tolist(), self.ev.tolist()
        m = len(eu)
        # residual capacity of arc 2e (eu -> ev) and 2e + 1 (ev -> eu)
        res = [0] * (2 * m)
        adj: list[list[int]] = [[] for _ in range(n)]
        for e, (a, b, up, down) in enumerate(zip(eu, ev, units_up.tolist(), units_down.tolist(), strict=True)):
            res[2 * e], res[2 * e + 1] = int(up), int(down)
            adj[a].append(2 * e)
            adj[b].append(2 * e + 1)
        head = [0] * (2 * m)
        for e in range(m):
            head[2 * e], head[2 * e + 1] = ev[e], eu[e]
        cap0 = list(res)
        value = 0
        while True:
            via = [-1] * n  # the arc by which the BFS reached each node
            seen = [False] * n
            seen[s] = True
            queue = [s]
            for u in queue:
                for arc in adj[u]:
                    w = head[arc]
                    if not seen[w] and res[arc] > 0:
                        seen[w], via[w] = True, arc
                        queue.append(w)
                if seen[t]:
                    break
            if not seen[t]:
                break
            push, w = None, t
            while w != s:
                arc = via[w]
                push = res[arc] if push is None else min(push, res[arc])
                w = head[arc ^ 1]
            w = t
            while w != s:
                arc = via[w]
                res[arc] -= push
                res[arc ^ 1] += push
                w = head[arc ^ 1]
            value += push
        side = np.asarray(seen, dtype=bool)  # reachable in the last residual network

        def edge_flow() -> np.ndarray:  # net flow along eu -> ev
            return np.array([cap0[2 * e] - res[2 * e] for e in range(m)], dtype=float)

        return float(value), side, edge_flow

    def _max_flow_scipy(self, s, t, units_up, units_down):
        import scipy.sparse as sp
        from scipy.sparse.csgraph import breadth_first_order, maximum_flow

        n = self.n
        data = np.where(self.arc_sign > 0, units_up[self.arc_edge], units_down[self.arc_edge]).astype(np.int32)
        result = maximum_flow(sp.csr_array((data, self.indices, self.indptr), shape=(n, n)), s, t)
        flow = result.flow
        if np.array_equal(flow.indptr, self.indptr) and np.array_equal(flow.indices, self.indices):
            arc_flow = np.asarray(flow.data, dtype=np.int64)
        else:  # pragma: no cover - scipy keeps a symmetric sorted pattern as it is
            arc_flow = np.asarray(flow[self.arc_row, self.arc_col], dtype=np.int64).ravel()
        keep = np.flatnonzero(data.astype(np.int64) - arc_flow > 0)  # arcs left in the residual network
        indptr = np.concatenate([[0], np.cumsum(np.bincount(self.arc_row[keep], minlength=n))])
        residual = sp.csr_array((np.ones(len(keep), dtype=np.int8), self.indices[keep], indptr), shape=(n, n))
        side = np.zeros(n, dtype=bool)
        side[breadth_first_order(residual, s, directed=True, return_predecessors=False)] = True
        return float(result.flow_value), side, lambda: arc_flow[self._forward].astype(float)

    def _max_flow_igraph(self, s, t, units_up, units_down):
        n = self.n
        m = len(units_up)
        if np.array_equal(units_up, units_down):
            graph, capacity = self._graph, units_up.tolist()
        else:
            # igraph's undirected edge has one capacity for both directions; the
            # residual rounds need two, so they run on the directed pair of arcs.
            graph, capacity = self._directed(), np.concatenate([units_up, units_down]).tolist()
        cut = graph.mincut(s, t, capacity=capacity)
        side = np.zeros(n, dtype=bool)
        side[cut.partition[0]] = True
        if not side[s]:  # pragma: no cover - igraph lists the source's side first
            side = ~side

        def edge_flow() -> np.ndarray:  # only a refinement round needs the flow itself
            arc = np.asarray(graph.maxflow(s, t, capacity=capacity).flow, dtype=float)
            return arc if len(arc) == m else arc[:m] - arc[m:]

        return float(cut.value), side, edge_flow

    def _directed(self):
        if getattr(self, "_digraph", None) is None:
            import igraph

            arcs = np.concatenate([np.column_stack([self.eu, self.ev]), np.column_stack([self.ev, self.eu])])
            self._digraph = igraph.Graph(n=self.n, edges=arcs.tolist(), directed=True)
        return self._digraph
