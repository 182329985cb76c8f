"""The instance facts the branch-and-bound reads for one root, and its own cost and eq. 5 check.

Everything here is written again on purpose rather than taken from
:mod:`milp_topo.core.tree.evaluate`: the branch-and-bound certifies the MILP, so it
shares no modelling code with the rest of the package (``models/bnb.md``).
"""

from __future__ import annotations

import numpy as np

from ...core.instance.instance import Instance
from ...core.tree.parent_array import bfs_order, children_lists, tree_distance_matrix

__all__ = ["Problem"]


class Problem:
    """The instance facts the search reads, for one root (all in node indices)."""

    def __init__(self, instance: Instance, root: int):
        n = instance.n
        self.n = n
        self.root = root
        self.S = np.asarray(instance.sym_flows, dtype=float)
        self.total = self.S.sum(axis=1)
        self.pi = instance.initial_parent(root)
        self.dgi = np.asarray(instance.gi_distances, dtype=np.int64)
        # Unlimited budgets as a value no movement reaches (movements are <= 2n - 4).
        self.h = np.array([4 * n + 4 if b is None else b for b in instance.budgets], dtype=np.int64)
        self.gi_children = children_lists(self.pi)
        self.gi_order = bfs_order(self.pi, self.gi_children)
        # Gi descendants (or self) of every node, as a boolean matrix desc[v, c].
        desc = np.zeros((n, n), dtype=bool)
        for v in reversed(self.gi_order):
            desc[v, v] = True
            for c in self.gi_children[v]:
                desc[v] |= desc[c]
        self.gi_desc = desc
        # PROBLEM.md section 9.  No degree limit is n (a tree degree is at most n - 1); no
        # team budget is a total no tree reaches (each movement is below 4n + 4).
        self.cap = np.asarray(instance.degree_caps(), dtype=np.int64)
        self.hops = (4 * n + 4) * n if instance.max_total_hops is None else int(instance.max_total_hops)
        self.hops_limited = instance.max_total_hops is not None
        self.limited = instance.has_limits
        # Some limit can bind: a tree's degree is at most n - 1.
        self.degree_limited = bool((self.cap < n - 1).any())
        self._limits = (instance.max_total_hops, sum(d is not None for d in instance.max_degree))
        self.gi_degree = np.array([len(c) for c in self.gi_children], dtype=np.int64) + (np.arange(n) != root)

    def cost(self, parent: np.ndarray) -> float:
        """Aggregate traffic of a tree in pair form (eq. 1), from its own distances."""
        dist = tree_distance_matrix(parent)
        return float(0.5 * (self.S * dist).sum())

    def feasible(self, parent: np.ndarray) -> bool:
        """Eq. 5 for every node and the limits of section 9, computed here (not by the evaluator)."""
        n = self.n
        children = children_lists(parent)
        order = bfs_order(parent, children)
        if len(order) != n or order[0] != self.root:
            return False
        if self.limited:
            degree = np.array([len(c) for c in children], dtype=np.int64) + (np.arange(n) != self.root)
            if (degree > self.cap).any():
                return False
        moved = 0
        stays = np.zeros(n, dtype=bool)
        stays[self.root] = True
        anchor = np.full(n, -1, dtype=np.int64)
        kdep = np.zeros(n, dtype=np.int64)
        for v in order[1:]:
            p = parent[v]
            if stays[p] and self.pi[v] == p:
                stays[v] = True
                continue
            a = p if stays[p] else anchor[p]
            anchor[v] = a
            kdep[v] = 1 if stays[p] else kdep[p] + 1
            m = self.dgi[v, a] + kdep[v] - 2
            moved += m
            if m > self.h[v] or moved > self.hops:
                return False
        return True

    def limits_text(self) -> str:
        """The section 9 limits of this problem, for a reason that no tree meets them."""
        parts = []
        hops, limited = self._limits
        if hops is not None:
            parts.append(f"team movement budget {hops}")
        if limited:
            parts.append(f"degree limits on {limited} node{'s' if limited != 1 else ''}")
        return "movement budgets" + "".join(f", {p}" for p in parts[:-1]) + (f" and {parts[-1]}" if parts else "")
