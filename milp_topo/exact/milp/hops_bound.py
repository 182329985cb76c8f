"""A lower bound on the total movement of every tree within a traffic, from the pruning's placement bounds.

The fewest-hops stage (:mod:`.fewest_hops`) prunes by the proven traffic ``U = T*
(1 + SAME_TRAFFIC_RTOL)``: what is left of each movable node ``v`` is its staying and
the placements ``(w, l)`` whose lower bound on the traffic is at most ``U``
(:func:`~.prune.prune`).  The same bounds give the movement a lower bound
(``models/milp_formulations.md``, "Fewest hops", proof there):

- *staying*: with ``v`` staying (so its ``Gi`` ancestors too) the distances from ``v``
  are bounded below by :func:`~.prune.placement_distances` with ``stay=True`` (the
  staying case of the same case analysis), and the distance, split and node-row
  bounds of the pruning, with ``v``'s row at these distances, bound the traffic.
  When that bound exceeds ``U``, ``v`` moves in every tree of traffic at most ``U``;
  so does every node of ``v``'s ``Gi`` subtree (the non-moving set is closed under
  ``Gi`` parents);
- *moving*: a moving ``v`` at ``(w, l)`` moves ``d_Gi(v, w) + l - 2`` hops (eq. 5 with
  fact 4), and ``(pi(v), 1)`` is no placement of a moving node (it would stay); so
  ``v`` moves at least the least of these over its placements whose bound is at
  most ``U``.

The sum over the nodes that must move bounds ``sum_v m(v)`` below in every tree of
traffic at most ``U``.  When it meets the start tree's hops (the cost-neutral pass's),
the start is proven to have the fewest, and no model is built.
"""

from __future__ import annotations

import numpy as np

from ...core.contract.result import NEVER, Deadline
from ...errors import SolverBug
from .presolve import Reductions
from .prune import IMPOSSIBLE_DISTANCE, placement_distances

__all__ = ["least_hops"]


def least_hops(bounds: object, red: Reductions, threshold: float, *, deadline: Deadline = NEVER) -> tuple[int, int]:
    """``(bound, must_move)``: a lower bound on the total movement of every tree of traffic ``<= threshold``.

    Parameters
    ----------
    bounds : object
        The placement bounds :func:`~.prune.prune_keeping_bounds` returned with ``red``.
    red : Reductions
        The pruned sets (every tree of traffic at most ``threshold`` is in them).
    threshold : float
        The traffic (normalised units, as the pruning's) the trees stay within.
    deadline : Deadline, optional
        Checked between nodes; once it passes, the nodes not yet examined count 0
        (a smaller sum, still a lower bound).

    Returns
    -------
    bound : int
        The sum over the nodes that must move of their least movement.
    must_move : int
        How many nodes must move.

    Raises
    ------
    SolverBug
        If a node must move but has no placement left (no tree within ``threshold``:
        the caller's start tree says there is one).
    """
    pb = bounds
    forced, anchors, cap = red.forced, red.anchors, red.level_cap
    inA, CAP, E = pb.sets(forced, anchors, cap)  # type: ignore[attr-defined]
    must = np.zeros(len(forced), dtype=bool)
    for v in red.movable:
        if deadline.expired():
            break
        if _stay_bound(pb, v, forced, inA, CAP, E) > threshold:
            must[v] = True
    zi = pb.zi  # type: ignore[attr-defined]  # zi[a, x]: a is a Gi ancestor-or-self of x
    must = zi[must].any(axis=0) & ~forced
    pi = red.initial_parent
    D = pb.D  # type: ignore[attr-defined]
    total = 0
    for v in np.flatnonzero(must).tolist():
        if deadline.expired():
            break
        lb, _ = pb._bounds(v, forced, inA, CAP, E, anchors[v], cap)  # type: ignore[attr-defined]
        best = None
        for i, w in enumerate(anchors[v]):
            levels = np.flatnonzero(lb[i] <= threshold) + 1
            if w == pi[v]:
                levels = levels[levels >= 2]
            if len(levels):
                hops = int(D[v, w]) + int(levels[0]) - 2
                best = hops if best is None else min(best, hops)
        if best is None:
            raise SolverBug(f"fewest hops: node index {v} must move but the pruning left it no placement")
        total += best
    return total, int(must.sum())


def _stay_bound(pb: object, v: int, forced, inA, CAP, E) -> float:
    """A lower bound on the traffic of every tree of the sets in which ``v`` stays (``inf``: none exists).

    The pruning's distance, split and node-row bounds (``prune._PlacementBounds._bounds``)
    with ``v``'s distances those of staying.
    """
    S, Lb = pb.S, pb.Lb  # type: ignore[attr-defined]
    ell = placement_distances(v, [v], [0], forced, inA, CAP, E, pb.D, pb.zi, Lb, stay=True)[0, 0]  # type: ignore[attr-defined]
    if ell.max() >= IMPOSSIBLE_DISTANCE:
        return np.inf
    Sv = S[v]
    lb = pb.base_dist + float((np.maximum(ell, 2) - np.maximum(Lb[v], 2)) @ Sv)  # type: ignore[attr-defined]
    for value, heavy, _ in pb.splits:  # type: ignore[attr-defined]
        lb = max(lb, value + float((ell - Lb[v]) @ heavy[v]))
    if v in pb.row_base:  # type: ignore[attr-defined]
        if pb.table is None:  # type: ignore[attr-defined]
            lb = max(lb, pb.row_base[v] + float(ell @ Sv))  # type: ignore[attr-defined]
        else:  # T_S1 at its value for every tree, v's other pairs at ell, the rest's budget-aware bound
            rv = Sv - pb.S1[v]  # type: ignore[attr-defined]
            lb = max(lb, pb.row_base[v] + pb.first_value + float(ell @ rv))  # type: ignore[attr-defined]
    return lb
