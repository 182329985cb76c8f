"""What the placement split bound keeps on an instance's memo: its best multipliers and per-placement table.

Its own module so that :mod:`milp_topo.core.bounds.placement_split` (which finds the
multipliers) and :mod:`milp_topo.core.bounds.placement_table` (which turns them into
per-placement bounds) share it without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["PlacementTable"]


@dataclass(frozen=True)
class PlacementTable:
    """The placement split bound with one set of multipliers, and what it says of each node's placement.

    Attributes
    ----------
    value : float
        The bound with ``multipliers``, in normalised units (:attr:`Instance.normalized`).
    multipliers : numpy.ndarray
        ``t``, one entry per group of :func:`~milp_topo.core.bounds.placement_split.pair_groups`.
    lower : dict of int to numpy.ndarray, or None
        ``lower[v][i]``: a lower bound, in normalised units, on the cost of every feasible
        tree that puts ``v`` at its ``i``-th placement of :func:`placements`
        (:func:`placement_lower_bounds`); ``None`` until computed; no entry for nodes
        whose placements the bound does not couple.
    places : list
        :func:`placements` (with the bound's limit), which ``lower`` indexes.
    first : numpy.ndarray or None
        ``S1`` (normalised), the requirement of the first part with these multipliers.
    first_value : float
        The first part's bound on ``T_S1`` (normalised), for every tree.
    first_fixed : dict of int to numpy.ndarray
        ``first_fixed[v][i]``: the first part's bound with ``v`` at its ``i``-th placement
        (``lower`` is this plus the budget-aware bound of ``S - S1``).
    """

    value: float
    multipliers: np.ndarray = field(compare=False, repr=False)
    lower: dict[int, np.ndarray] | None = field(compare=False, repr=False)
    places: list = field(default_factory=list, compare=False, repr=False)
    first: np.ndarray | None = field(default=None, compare=False, repr=False)
    first_value: float = 0.0
    first_fixed: dict[int, np.ndarray] = field(default_factory=dict, compare=False, repr=False)

    def at(self, v: int) -> dict[tuple[int, int], float]:
        """``{(anchor, level): bound}`` for node ``v``'s placements (empty if the table has none for it)."""
        return self._table(v, self.lower)

    def first_at(self, v: int) -> dict[tuple[int, int], float]:
        """``{(anchor, level): bound on T_S1}`` for ``v``'s placements (empty: ``first_value`` for all)."""
        return self._table(v, self.first_fixed)

    def _table(self, v: int, values: dict[int, np.ndarray] | None) -> dict[tuple[int, int], float]:
        if not values or v not in values:
            return {}
        anchors, levels = self.places[v]
        return {(int(a), int(lv)): float(b) for a, lv, b in zip(anchors, levels, values[v], strict=True)}
