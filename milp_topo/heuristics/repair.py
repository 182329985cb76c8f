"""Repair: make a tree meet the budgets, the degree limits and the team budget.

Used for the heuristics' start trees (the Gomory-Hu tree, a greedy tree that a
limit stopped) and as their fallback.  Every step re-hangs one subtree; only the
moved nodes change movement (:meth:`~milp_topo.core.tree.state.TreeState.hang`).

References
----------
.. [1] Navaravong et al., eq. 5 (movement); ``PROBLEM.md`` sections 3 and 9.
"""

from __future__ import annotations

import numpy as np

from ..core.contract.result import NEVER, Deadline
from ..core.instance.instance import Instance
from ..core.tree.state import TreeState
from .repair_memo import BUDGET, TEAM, RepairMemo
from .repair_state import moved_state
from .repair_team import best_team_move

__all__ = ["repair", "feasible_or_repaired"]


def repair(
    instance: Instance, parent: np.ndarray, *, max_steps: int | None = None, deadline: Deadline = NEVER
) -> np.ndarray | None:
    """Make a tree feasible by re-hanging subtrees; ``None`` if stuck or out of time.

    In turn, while something is broken:

    1. **budgets**: the shallowest node over its budget has its subtree hung
       where every node of it is within budget at the least traffic (and, under
       degree limits, below a node with a free link).  If no such place exists
       the node alone goes back to its ``Gi`` parent (its children move up to
       its parent first); if that is impossible too, gives up.
    2. **degree limits** (``PROBLEM.md`` section 9): a child subtree of the
       lowest-index node over its limit moves, at the least traffic, below a
       node with a free link, keeping every budget and not raising the team's
       excess.
    3. **team budget**: the subtree move (below a non-moving node or the
       subtree root's ``Gi`` parent) that lowers the team's total the most,
       keeping every budget and degree limit; ties at the least traffic.

    With no degree limits and no team budget only step 1 runs.  At most
    ``max_steps`` steps (default ``4 n``, plus ``4 n`` for the limits), and
    none once ``deadline`` has passed (each step costs ``O(n^2)``: measured, a
    Gomory-Hu tree at n = 1000 took minutes to repair).  In a team budget sweep
    the budget and team steps are kept and followed again from a tree met before
    (:mod:`milp_topo.heuristics.repair_memo`: the same steps).
    """
    work = instance.normalized  # only the traffic order is used, in normalised units
    state = TreeState(work, np.asarray(parent, dtype=np.int64))
    memo = _sweep_memo(instance, state.root)
    steps = 0
    limit = max_steps if max_steps is not None else 4 * instance.n * (2 if instance.has_limits else 1)
    while True:
        if memo is not None:  # the steps kept from this tree earlier in a sweep (repair_memo.py)
            tree = state.parent
            while True:
                known, after = memo.step(tree, work.max_total_hops)
                if not known:
                    break
                steps += 1
                if after is None or steps > limit or deadline.expired():
                    return None
                tree = after
            if tree is not state.parent:
                state = TreeState(work, tree, initial_parent=state.initial_parent)
        kind = None
        bad = state.budget_violators()
        if bad:
            kind, fixed = BUDGET, _fix_budget(state, bad[0])
        elif state.degree_violators():
            fixed = _fix_degree(state, state.degree_violators()[0])  # reads the team budget: not kept
        elif state.team_excess():
            kind, fixed = TEAM, _fix_team(state)
        else:
            return state.parent
        if memo is not None and kind is not None:
            memo.keep(state.parent, kind, state.total_hops, fixed)
        steps += 1
        if fixed is None or steps > limit or deadline.expired():
            return None
        state = _next_state(work, state, fixed)


def _sweep_memo(instance: Instance, root: int) -> RepairMemo | None:
    """The sweep's kept repair steps for this instance and root (``None`` outside a sweep)."""
    sweep = instance.memo.sweep
    if sweep is None:
        return None
    memo = sweep.setdefault("repair", RepairMemo())
    memo.claim(instance, root)
    return memo


def feasible_or_repaired(
    instance: Instance, parent: np.ndarray | None, *, deadline: Deadline = NEVER
) -> np.ndarray | None:
    """``parent`` itself if it meets every limit, else :func:`repair` of it (``None`` if stuck or out of time)."""
    if parent is None:
        return None
    if TreeState(instance.normalized, parent).feasible:
        return np.asarray(parent, dtype=np.int64)
    return repair(instance, parent, deadline=deadline)


def _next_state(work: Instance, state: TreeState, fixed: np.ndarray) -> TreeState:
    """The state of the tree ``fixed``: one subtree move updates ``state`` (:func:`moved_state`), else a rebuild."""
    changed = np.flatnonzero(fixed != state.parent)
    if len(changed) == 1:
        v = int(changed[0])
        return moved_state(state, v, int(fixed[v]))
    return TreeState(work, fixed, initial_parent=state.initial_parent)


def _free_link(state: TreeState) -> np.ndarray:
    """``ok[u]``: ``u`` can take one more neighbour under its degree limit."""
    if not state.instance.has_degree_limits:
        return np.ones(len(state.parent), dtype=bool)
    return state.degree < state.instance.degree_caps()


def _fix_budget(state: TreeState, v: int) -> np.ndarray | None:
    par = state.parent.copy()
    delta = state.move_deltas(v)
    free = _free_link(state)
    for u in np.argsort(delta, kind="stable"):
        if not np.isfinite(delta[u]) or u == state.parent[v] or not free[u]:
            continue
        if state.hang(v, int(u)) is not None:
            par[v] = int(u)
            return par
    g = int(state.initial_parent[v])
    if state.z[v, g]:
        return None
    for c in state.children[v]:
        par[c] = state.parent[v]
    par[v] = g
    return par


def _fix_degree(state: TreeState, w: int) -> np.ndarray | None:
    free = _free_link(state)
    free[w] = False
    team = state.instance.max_total_hops
    best: tuple[float, int, int] | None = None
    for c in state.children[w]:
        delta = state.move_deltas(c)
        before = int(state.movement[state.z[c]].sum())
        for u in np.argsort(delta, kind="stable"):
            d = float(delta[u])
            if not np.isfinite(d) or (best is not None and not d < best[0]):
                break
            if not free[u]:
                continue
            moved = state.hang(c, int(u))
            if moved is None:
                continue
            if team is not None and moved > before and state.total_hops - before + moved > team:
                continue
            best = (d, c, int(u))
            break
    if best is None:
        return None
    par = state.parent.copy()
    par[best[1]] = best[2]
    return par


def _fix_team(state: TreeState) -> np.ndarray | None:
    # Every candidate priced at once (heuristics/repair_team.py): the same move the
    # loop over (moving node, target) pairs chose, at n = 200 some hundred times faster.
    move = best_team_move(state, _free_link(state))
    if move is None:
        return None
    par = state.parent.copy()
    par[move[0]] = move[1]
    return par
