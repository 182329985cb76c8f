"""Local-search moves for degree limits: make room at a full robot, then hang a subtree below it.

With degree limits (``PROBLEM.md`` section 9) the subtree moves of
:mod:`~milp_topo.heuristics.local` hang a subtree only below a robot with a free
link.  The robot a subtree would gain most below is often *full*: its links are
taken by children that would lose little elsewhere.

:func:`best_freeing_move` tries the move together with the eviction that makes it
possible: the subtree of ``v`` goes below a full robot ``u`` while one child ``c`` of
``u`` goes below a robot ``y`` with a free link after the move: one that has one now,
``v``'s old parent (``v`` leaves it), or ``v`` itself (its degree does not change when
it moves).  ``y = v``'s old parent is the parent swap; ``y = v`` puts ``v`` between ``u``
and ``c``.  The candidates are ranked by the sum of the two moves' changes
(:meth:`~milp_topo.core.tree.state.TreeState.move_delta_matrix`, each as if the other
did not happen; only subtrees whose budgets hold below ``u``) and the best
``CHECKS`` are evaluated in full, every limit included, best first; the first
that is feasible and cheaper is taken.  One pass is ``O(n d F)`` for ``F`` full
robots on the pass's matrices.

Measured (``models/degree_limits.md`` section 4, local search with kicks, with and
without these moves): 1.5% and 4.2% cheaper trees on uniform (h_max 3) and teams
(h_max 10) traffic at n = 20, d = 3, 0.3% on uniform n = 30; equal or within 0.1%
on three other cells; 1.1-4x the search's time.

References
----------
.. [1] Navaravong et al., eq. 1 (edge form of the traffic), eq. 5 (movement).
"""

from __future__ import annotations

import numpy as np

from ..core.tolerances import SEARCH_RTOL
from ..core.tree.state import TreeState

__all__ = ["CHECKS", "best_freeing_move"]

CHECKS = 30  # candidate pairs of moves evaluated in full per pass, best first


def best_freeing_move(state: TreeState, mats: tuple) -> TreeState | None:
    """The tree after the best improving feasible move into a full robot with one eviction; None if there is none.

    ``mats`` are the pass's :meth:`~milp_topo.core.tree.state.TreeState.move_delta_matrix`
    of ``state``.

    Examples
    --------
    >>> from milp_topo.core.instance.instance import Instance
    >>> inst = Instance.create([0, 1, 2, 3], [(0, 1), (0, 2), (2, 3)], root=0, default_budget=3,
    ...                        flows={(3, 0): 5.0, (1, 2): 1.0}, default_max_degree=2)
    >>> st = TreeState(inst, inst.initial_parent(0))  # the root is full: 3 cannot come up alone
    >>> after = best_freeing_move(st, st.move_delta_matrix())
    >>> after.parent.tolist(), st.cost, after.cost  # 3 below the root, 1 below 3's old parent
    ([-1, 2, 0, 0], 12.0, 6.0)
    """
    inst = state.instance
    if not inst.has_degree_limits:
        return None
    delta = mats[0]
    caps = inst.degree_caps()
    degree = state.degree
    full = np.flatnonzero(degree >= caps)
    if len(full) == 0:
        return None
    tol = SEARCH_RTOL * state.cost
    z = state.z
    parent = state.parent
    has_room = degree < caps
    # for each node c: its best new parent among those with a free link now (its changes as if nothing else moved)
    room_delta = np.where(has_room[None, :], delta, np.inf)
    best_y = np.argmin(room_delta, axis=1)
    best_val = room_delta[np.arange(len(parent)), best_y]
    found: list[tuple[float, int, int, int, int]] = []
    for u in full.tolist():
        gains = delta[:, u]
        movers = [v for v in np.flatnonzero(gains < -tol).tolist() if state.hang(v, u) is not None]  # budgets hold
        if not movers:
            continue
        for c in state.children[u]:
            for v in movers:
                if z[c, v]:  # v below c: c's move would carry v along
                    continue
                p = int(parent[v])
                options = [(float(best_val[c]), int(best_y[c])), (float(delta[c, p]), p)]
                if has_room[v]:
                    options.append((float(delta[c, v]), v))
                change, y = min(options)
                if y == u or not np.isfinite(change):
                    continue
                found.append((float(gains[v]) + change, v, u, c, y))
    found.sort()
    for total, v, u, c, y in found[:CHECKS]:
        if total >= -tol:
            break
        trial = parent.copy()
        trial[v], trial[c] = u, y
        if not _is_tree(trial, state.root):
            continue
        cand = TreeState(inst, trial, initial_parent=state.initial_parent)
        if cand.feasible and cand.cost < state.cost - tol:
            return cand
    return None


def _is_tree(parent: np.ndarray, root: int) -> bool:
    """Every node reaches ``root`` by parent steps (no cycle)."""
    n = len(parent)
    seen = np.zeros(n, dtype=np.int8)  # 0 unknown, 1 on the current walk, 2 reaches the root
    seen[root] = 2
    for s in range(n):
        walk = []
        x = s
        while seen[x] == 0:
            seen[x] = 1
            walk.append(x)
            x = int(parent[x])
            if x < 0:
                return False
        if seen[x] == 1:
            return False
        seen[walk] = 2
    return True
