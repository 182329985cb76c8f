"""The working tree of Algorithms 3 and 5: ``G'`` plus the nodes attached so far.

During the paper's searches a node's anchor is its nearest ``G'`` ancestor
(``PROBLEM.md`` section 7), which the evaluator can only improve on (fact 4).
The working tree also counts degrees and the team's hops, so the searches can
keep ``PROBLEM.md`` section 9's limits.
"""

from __future__ import annotations

import numpy as np

from ...core.instance.instance import Instance
from ...core.tree.parent_array import depths, tree_degrees
from .selection import MovingSets

__all__ = ["WorkingTree", "traffic_within", "improves", "limit_mask"]

# Relative tolerance on (normalised) traffic: exact ties stay ties whatever order
# the incremental sums were taken in.
RTOL = 1e-12


def improves(value: float, incumbent: float) -> bool:
    """``value`` is below ``incumbent`` by more than the relative tolerance (any ``value`` beats ``inf``)."""
    if not np.isfinite(incumbent):
        return bool(value < incumbent)
    return bool(value < incumbent - RTOL * abs(incumbent))


class WorkingTree:
    """``G'`` plus the nodes attached so far, with what the searches need in O(1).

    Keeps, for nodes in the tree: the parent, the depth, the nearest ``G'``
    ancestor (``gprime_anchor``; a ``G'`` node is its own), the degree, the
    team's hops so far (``G'``-anchored movements of the attached nodes) and the
    tree distances between every pair of nodes in the tree (``dist``; rows of
    nodes not in the tree are stale and never read).  Attaching a leaf ``x``
    below ``u`` sets ``dist[x, w] = dist[u, w] + 1``: ``O(n)``.
    """

    def __init__(self, instance: Instance, sets: MovingSets):
        n = instance.n
        self.parent = np.full(n, -2, dtype=np.int64)
        self.depth = np.zeros(n, dtype=np.int64)
        self.gprime_anchor = np.full(n, -1, dtype=np.int64)
        self.inside = sets.kept.copy()
        kept = np.flatnonzero(sets.kept)
        self.parent[kept] = sets.initial_parent[kept]
        self.depth[:] = depths(sets.initial_parent)
        self.gprime_anchor[kept] = kept
        # G' is a subtree of Gi that contains the root: its distances are Gi's.
        self.dist = np.array(instance.gi_distances, dtype=np.int64)
        self.members = [int(v) for v in kept]
        self.degree = tree_degrees(np.where(sets.kept, self.parent, -1))
        self.hops = 0
        self._moves: list[int] = []

    def movement(self, instance: Instance, x: int) -> np.ndarray:
        """Eq. 5 for ``x`` attached below each member, anchor = nearest ``G'`` ancestor."""
        m = np.asarray(self.members)
        a = self.gprime_anchor[m]
        return instance.gi_distances[x, a] + self.depth[m] - self.depth[a] - 1

    def attach(self, x: int, u: int, move: int = 0, *, distances: bool = True) -> None:
        """Attach the leaf ``x`` below ``u`` (``distances=False``: ``dist`` already holds its entries)."""
        self.parent[x] = u
        self.depth[x] = self.depth[u] + 1
        self.gprime_anchor[x] = self.gprime_anchor[u]
        m = self.members
        if distances:
            self.dist[x, m] = self.dist[u, m] + 1
            self.dist[m, x] = self.dist[x, m]
            self.dist[x, x] = 0
        self.inside[x] = True
        m.append(x)
        self.degree[u] += 1
        self.degree[x] = 1
        self.hops += int(move)
        self._moves.append(int(move))

    def detach_last(self) -> None:
        x = self.members.pop()
        self.degree[self.parent[x]] -= 1
        self.degree[x] = 0
        self.hops -= self._moves.pop()
        self.inside[x] = False
        self.parent[x] = -2

    def gprime_breaks_degree(self, instance: Instance) -> int | None:
        """A ``G'`` node whose ``G'`` links alone exceed its degree limit (then no tree of the space is feasible)."""
        if not instance.has_degree_limits:
            return None
        over = np.flatnonzero(self.inside & (self.degree > instance.degree_caps()))
        return int(over[0]) if len(over) else None


def limit_mask(
    instance: Instance, tree: WorkingTree, xs: np.ndarray, move: np.ndarray, *, team: bool = True
) -> np.ndarray:
    """``ok[i, j]``: ``xs[i]`` below ``tree.members[j]`` keeps the degree limits and the team budget.

    ``team=False`` leaves the team budget out (the greedy's trace counts its pairs per movement).

    ``move`` holds the ``G'``-anchored movements (rows ``xs``, columns the
    members).  A degree limit needs a free link at the new parent and at least
    one at ``x``; the team budget bounds the hops so far plus ``x``'s.
    """
    members = np.asarray(tree.members)
    ok = np.ones(move.shape, dtype=bool)
    if instance.has_degree_limits:
        caps = instance.degree_caps()
        ok &= (tree.degree[members] < caps[members])[None, :]
        ok &= (caps[xs] >= 1)[:, None]
    if team and instance.max_total_hops is not None:
        ok &= tree.hops + move <= instance.max_total_hops
    return ok


def traffic_within(instance: Instance, nodes: np.ndarray, dist: np.ndarray) -> float:
    """Aggregate traffic of the flows among ``nodes``, given their tree distances ``dist``."""
    m = np.asarray(nodes)
    return float(0.5 * (instance.sym_flows[np.ix_(m, m)] * dist[np.ix_(m, m)]).sum())
