"""Team-aware moves for the local search: free the hops of a move that earns little for one that earns more.

With a team budget (``PROBLEM.md`` section 9) a local optimum of the subtree moves is
often only *hop-bound*: the best re-attachments it cannot make are improving but need
more hops than the team has left, while some earlier move holds hops for a small gain
(the greedy start spends the budget on the first moves it finds).  A single subtree
move cannot trade them; :func:`best_team_exchange` does, in one step:

1. put one moved robot ``x`` back under its ``Gi`` parent (its subtree follows, so the
   hops of every robot whose link is then its ``Gi`` link again are freed);
2. on that tree, make the best feasible subtree move of one of the robots whose
   improving moves the team budget blocked (the rows of the pass's move matrix with an
   improving entry: none of them was feasible, or the pass would have made it).

The pair is kept when it lowers the traffic; the best pair over every ``x`` is applied,
and the local search descends again from it.  Measured in
``benchmarks/results/bench_team.md``.

References
----------
.. [1] ``PROBLEM.md`` sections 3 (movement, eq. 5) and 9 (team budget).
"""

from __future__ import annotations

import numpy as np

from ..core.contract.result import Deadline
from ..core.tolerances import SEARCH_RTOL
from ..core.tree.state import TreeState

__all__ = ["best_team_exchange", "EXCHANGE_TARGETS", "EXCHANGE_RETURNS"]

#: Robots whose blocked moves are tried after each return (the most improving first).
EXCHANGE_TARGETS = 12
#: Moved robots tried for a return, the most hops first.
EXCHANGE_RETURNS = 40


def best_team_exchange(state: TreeState, delta: np.ndarray, deadline: Deadline) -> TreeState | None:
    """The best "return one moved robot, then move a hop-blocked one" pair that lowers the traffic, or None.

    Parameters
    ----------
    state : TreeState
        A feasible tree on which no single subtree move improves.
    delta : numpy.ndarray
        ``delta[v, u]``: the change of traffic of hanging ``v``'s subtree below ``u`` on
        ``state`` (:meth:`~milp_topo.core.tree.state.TreeState.move_delta_matrix`).
    deadline : Deadline
        Checked before each return tried; the best pair so far is returned when it passes.

    Returns
    -------
    TreeState or None
        The tree after the best pair (feasible: every limit is checked), or ``None``
        when there is no team budget, nothing moved, or no pair improves.

    Examples
    --------
    >>> from milp_topo.core.instance.instance import Instance
    >>> inst = Instance.create([0, 1, 2, 3, 4], [(0, 1), (1, 2), (0, 3), (3, 4)],
    ...                        flows={(0, 2): 1.0, (0, 4): 5.0}, budgets=[0, 0, 1, 0, 1],
    ...                        root=0, max_total_hops=1)
    >>> st = TreeState(inst, np.array([-1, 0, 0, 0, 3]))  # node 2 took the one hop, for the light flow
    >>> best = best_team_exchange(st, st.move_delta_matrix()[0], Deadline.never())
    >>> best.parent.tolist(), best.cost, st.cost
    ([-1, 0, 1, 0, 0], 7.0, 11.0)
    """
    inst = state.instance
    H = inst.max_total_hops
    if H is None:
        return None
    pi = state.initial_parent
    tol = SEARCH_RTOL * state.cost
    free = TreeState(inst.with_limits(max_total_hops=None), state.parent, initial_parent=pi)
    moved = [int(x) for x in np.flatnonzero((state.parent != pi) & (state.parent >= 0))]
    if not moved:
        return None
    # What returning each moved robot costs per hop it frees (on this tree, one at a time).
    freed = {x: int(state.movement[state.z[x]].sum()) for x in moved}
    price = {x: float(delta[x, pi[x]]) / max(freed[x], 1) for x in moved if np.isfinite(delta[x, pi[x]])}
    returns = sorted(price, key=lambda x: price[x])[:EXCHANGE_RETURNS]
    targets = []
    for v in range(len(state.parent)):
        if v == state.root:
            continue
        row = np.where(free.move_feasible_mask(v), delta[v], np.inf)
        u = int(np.argmin(row))
        if row[u] < -tol:
            targets.append((float(row[u]), v, u))
    targets.sort()
    best: TreeState | None = None
    best_cost = state.cost - tol
    for gain, v, u in targets[:EXCHANGE_TARGETS]:
        if deadline.expired():
            break
        hung = free.hang(v, u)
        if hung is None:
            continue
        need = state.total_hops - int(state.movement[state.z[v]].sum()) + hung - int(H)
        cur, est = state, state.cost  # est: the returns' costs from this tree's matrix (a guide; checked below)
        for x in returns:
            if need <= 0 or est + gain >= best_cost:
                break
            if cur.z[x, v] or cur.z[v, x] or cur.z[x, u] or cur.z[x, int(pi[x])]:
                continue  # v's subtree, its target or x's own Gi parent would move with x
            parent = cur.parent.copy()
            parent[x] = int(pi[x])
            back = TreeState(inst, parent, initial_parent=pi)
            if back.total_hops >= cur.total_hops or back.budget_violators() or back.degree_violators():
                continue
            need -= cur.total_hops - back.total_hops
            cur, est = back, est + float(delta[x, pi[x]])
        if cur is state:
            continue
        d = cur.move_deltas(v)
        ok = np.isfinite(d) & cur.move_feasible_mask(v)
        if not ok.any():
            continue
        w = int(np.flatnonzero(ok)[np.argmin(d[ok])])
        if cur.cost + float(d[w]) < best_cost:
            after = cur.parent.copy()
            after[v] = w
            cand = TreeState(inst, after, initial_parent=pi)
            if cand.feasible and cand.cost < best_cost:
                best, best_cost = cand, cand.cost
    return best
