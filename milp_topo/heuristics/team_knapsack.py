"""A tree packed by a knapsack over every robot's best moves from ``Gi``: the team budget spent at once.

With a team budget ``H`` (``PROBLEM.md`` section 9) a tree of least traffic is
usually a handful of robots, each moved once from its ``Gi`` position, whose hops add
up to ``H``.  Local search reaches it only by single moves from a start (the greedy)
that spent the hops on the first moves it found, and a local optimum is then
*hop-bound*: its best moves need hops the team has spent on moves that earn less
(``models/team_budget.md`` section 4).  :func:`knapsack_tree` chooses the moves
together instead:

1. on ``Gi``, every robot's subtree move below every other robot, with its change of
   traffic (:func:`~milp_topo.heuristics.local_matrices.pass_matrices`, ``O(n^2)``)
   and its hops: ``v``'s subtree ``X`` hung below a non-moving ``u`` moves each
   ``b`` in ``X``, ``r_b`` levels below ``v``, ``d_Gi(b, u) + r_b - 1 = 2 r_b +
   d_Gi(v, u) - 1`` hops (eq. 5; the ``Gi`` path from ``b`` to ``u`` passes ``v``),
   ``2 sum_b r_b + |X| (d_Gi(v, u) - 1)`` in all, and the budgets hold iff ``d_Gi(v,
   u) <= min_b (cap_b + 1 - 2 r_b)``;
2. per robot, the best move for each number of hops; then the multiple-choice
   knapsack (one move per robot, hops at most ``H``) of the largest total saving,
   the savings taken as if they added up (they do for robots whose flows to each
   other are light, and for two robots brought closer along their path);
3. the chosen moves applied one by one, largest saving first, each only while it
   still lowers the traffic on the tree so far and keeps every limit (the degree
   limits and the team budget included).

The result is a feasible tree, a start for local search
(:func:`~milp_topo.heuristics.local.local_search` descends from it when its own
local optimum is reached, and keeps the cheaper).  Measured on hotspot n = 200,
team budget 20, ``h ~ U{0..10}``: seed 0 the proven optimum 14.7332 at once (local
search alone 14.8322), seed 1 the optimum 14.4813 with the extractions
(:func:`packed_trees`; local alone 15.0471); 0.03-0.12 s
(``benchmarks/results/bench_team.md``, ``models/team_budget.md`` section 4).

Hand-written: a multiple-choice knapsack with backtracking over at most ``n`` classes
of at most ``H`` items, a few numpy lines; no library of this field has it.

References
----------
.. [1] ``PROBLEM.md`` sections 3 (movement, eq. 5) and 9 (team budget).
.. [2] Navaravong et al., eq. 1 (traffic), eq. 5 (movement).
"""

from __future__ import annotations

import numpy as np

from ..core.bounds.team_budget import team_binds
from ..core.contract.result import Deadline
from ..core.instance.instance import Instance
from ..core.tolerances import SEARCH_RTOL
from ..core.tree.state import TreeState
from .local_deltas import node_move_deltas
from .local_matrices import pass_matrices
from .local_steps import moved_state

__all__ = [
    "knapsack_tree",
    "packed_trees",
    "extraction",
    "gi_move_hops",
    "pick_moves",
    "KNAPSACK_MAX_N",
    "KNAPSACK_MAX_WORK",
    "EXTRACT_MAX_N",
]

#: Up to this many robots: the pass's matrices on ``Gi`` are five ``n x n`` float arrays
#: (local search's own limit, ``local.MATRIX_MAX_N``, for the same reason).
KNAPSACK_MAX_N = 8000
#: The knapsack costs about ``classes x items x (H + 1)`` float operations; past this
#: many (a team budget of thousands of hops, where the row barely binds) no tree is packed.
KNAPSACK_MAX_WORK = 50_000_000
#: Up to this many robots the extractions are offered too: each is a tree of its own, whose
#: ancestor matrix costs ``O(n^2)``, so ``O(n^3)`` in all (0.06 s at n = 200).
EXTRACT_MAX_N = 600


def gi_move_hops(state: TreeState, v: int) -> np.ndarray:
    """Hops of ``v``'s subtree hung below each ``u`` on ``Gi`` (``state`` is ``Gi``); ``inf`` where a budget breaks.

    Module docstring, step 1: ``2 sum_b r_b + |X| (d_Gi(v, u) - 1)``, the budgets
    holding iff ``d_Gi(v, u) <= min_b (cap_b + 1 - 2 r_b)``; ``inf`` for ``u`` in the
    subtree and for ``v``'s own parent (no move).

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], flows={(0, 3): 1.0},
    ...                        budgets=[0, 0, 5, 3], root=0)
    >>> gi_move_hops(TreeState(inst, np.array([-1, 0, 1, 2])), 2).tolist()  # 2 and 3 below 0: 1 + 3 hops
    [4.0, inf, inf, inf]
    """
    inst = state.instance
    X = np.flatnonzero(state.z[v])
    rd = state.depth[X] - state.depth[v]
    dist = inst.gi_distances[v].astype(float)
    hops = 2.0 * float(rd.sum()) + len(X) * (dist - 1.0)
    reach = float((inst.budget_caps()[X] + 1 - 2 * rd).min())
    hops[dist > reach] = np.inf
    hops[X] = np.inf
    if state.parent[v] >= 0:
        hops[state.parent[v]] = np.inf  # its Gi parent: no move
    return hops


def pick_moves(items: list[tuple[np.ndarray, np.ndarray]], budget: int) -> list[tuple[int, int]]:
    """The multiple-choice knapsack: one item (or none) per class, hops at most ``budget``, largest gain.

    ``items[i] = (hops, gains)`` of class ``i`` (positive gains, hops ``1..budget``).
    Returns ``(class, item)`` pairs of an optimal choice.

    Examples
    --------
    >>> pick_moves([(np.array([1, 2]), np.array([3.0, 4.0])), (np.array([1]), np.array([2.0]))], 2)
    [(1, 0), (0, 0)]
    """
    value = np.zeros(budget + 1)
    choice: list[np.ndarray] = []
    for hops, gains in items:
        new = value.copy()
        pick = np.full(budget + 1, -1)
        for j, (m, g) in enumerate(zip(hops.tolist(), gains.tolist(), strict=True)):
            cand = np.full(budget + 1, -np.inf)
            cand[m:] = value[: budget + 1 - m] + g
            better = cand > new
            new[better] = cand[better]
            pick[better] = j
        choice.append(pick)
        value = new
    out: list[tuple[int, int]] = []
    b = budget
    for i in range(len(items) - 1, -1, -1):
        j = int(choice[i][b])
        if j >= 0:
            out.append((i, j))
            b -= int(items[i][0][j])
    return out


def extraction(state: TreeState, v: int) -> tuple[TreeState, np.ndarray, np.ndarray] | None:
    """``v`` moved alone: its children re-hung below its parent, then ``v`` as a leaf below each ``u``.

    ``state`` is ``Gi`` (the hops are counted for it; on another tree they are a guide).

    Returns the tree with the children re-hung, and per ``u`` the hops and the change of
    traffic (from ``state``) of the whole step; ``None`` for a leaf, the root, or when a
    descendant's budget breaks.  Hops (eq. 5, module docstring): a descendant ``b``,
    ``r_b >= 1`` levels below ``v``, hangs ``r_b`` levels below ``v``'s parent, ``r_b + 1``
    from it in ``Gi``: ``2 r_b - 1``; ``v`` below a non-moving ``u``: ``d_Gi(v, u) - 1``.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (0, 3)], flows={(2, 3): 1.0},
    ...                        budgets=[0, 2, 1, 0], root=0)
    >>> rest, hops, delta = extraction(TreeState(inst, np.array([-1, 0, 1, 0])), 1)
    >>> rest.parent.tolist(), hops.tolist(), delta.tolist()  # 2 below 0 (1 hop), then 1 below 3 (1 hop)
    ([-1, 0, 0, 0], [inf, inf, inf, 2.0], [inf, inf, inf, -1.0])
    """
    p = int(state.parent[v])
    if p < 0 or not state.children[v]:
        return None
    caps = state.instance.budget_caps()
    X = np.flatnonzero(state.z[v])
    rd = state.depth[X] - state.depth[v]
    below, r = X[rd > 0], rd[rd > 0]
    if ((2 * r - 1) > caps[below]).any():
        return None
    rest = state
    for c in list(state.children[v]):
        rest = moved_state(rest, c, p)
    dist = state.instance.gi_distances[v].astype(float)
    hops = float((2 * r - 1).sum()) + dist - 1.0
    delta = node_move_deltas(rest, v) + (rest.cost - state.cost)
    bad = (dist - 1 > caps[v]) | ~np.isfinite(delta)
    bad[X] = True
    bad[p] = True
    hops[bad] = np.inf
    delta[bad] = np.inf
    return rest, hops, delta


def packed_trees(instance: Instance, root: int, deadline: Deadline) -> list[TreeState]:
    """:func:`knapsack_tree` with subtree moves only, and with extractions too (up to
    :data:`EXTRACT_MAX_N` robots): the distinct trees found, for local search to descend from.

    Neither is always the better start: on hotspot n = 200, team budget 20, seed 1 only
    the extractions reach the optimum (a robot moves while its child takes its place);
    on uniform seed 0 the subtree moves alone descend to the cheaper tree.
    """
    out: list[TreeState] = []
    for extract in (False, True):
        if extract and instance.n > EXTRACT_MAX_N:
            break
        found = knapsack_tree(instance, root, deadline, extract=extract)
        if found is not None and not any(np.array_equal(found.parent, t.parent) for t in out):
            out.append(found)
    return out


def knapsack_tree(instance: Instance, root: int, deadline: Deadline, *, extract: bool = False) -> TreeState | None:
    """The tree of the best knapsack of single moves from ``Gi`` (module docstring), or ``None``.

    Parameters
    ----------
    instance : Instance
        The instance the search works on (local search's normalised copy).
    root : int
        Root index.
    deadline : Deadline
        Checked between the steps; ``None`` when it passes first.
    extract : bool
        Also offer each robot's :func:`extraction` (it moves alone, its children take
        its place below its parent) as an item of its class.

    Returns
    -------
    TreeState or None
        A feasible tree (every limit checked at each move), or ``None`` without a team
        budget that binds (:func:`~milp_topo.core.bounds.team_budget.team_binds`), when
        ``Gi`` itself breaks a limit, when no move from ``Gi`` improves,
        or when the instance is past :data:`KNAPSACK_MAX_N` or the knapsack past
        :data:`KNAPSACK_MAX_WORK`.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2, 3, 4], [(0, 1), (1, 2), (0, 3), (3, 4)],
    ...                        flows={(0, 2): 1.0, (0, 4): 5.0}, budgets=[0, 0, 1, 0, 1],
    ...                        root=0, max_total_hops=1)
    >>> found = knapsack_tree(inst, 0, Deadline.never())  # the one hop goes to the heavy flow
    >>> found.parent.tolist(), found.cost
    ([-1, 0, 1, 0, 0], 7.0)
    """
    H = instance.max_total_hops
    n = instance.n
    if not team_binds(instance) or H is None or H < 1 or n <= 2 or n > KNAPSACK_MAX_N or deadline.expired():
        return None  # (a team budget that cannot bind leaves the plain local search as it was)
    pi = instance.initial_parent(root)
    state = TreeState(instance, pi)
    if not state.feasible:
        return None
    initial_cost = state.cost
    delta = pass_matrices(state)[0]
    tol = SEARCH_RTOL * state.cost
    classes: list[int] = []
    items: list[tuple[np.ndarray, np.ndarray]] = []
    targets: list[tuple[np.ndarray, np.ndarray]] = []  # per item: the new parent, and 1 for an extraction
    for v in range(n):
        if v == root:
            continue
        offers = [(gi_move_hops(state, v), delta[v], 0)]
        found = extraction(state, v) if extract and not deadline.expired() else None
        if found is not None:
            offers.append((found[1], found[2], 1))
        hops = np.concatenate([h for h, _, _ in offers])
        d = np.concatenate([x for _, x, _ in offers])
        kind = np.repeat([k for _, _, k in offers], n)
        ok = np.isfinite(d) & (hops >= 1) & (hops <= H) & (d < -tol)
        if not ok.any():
            continue
        at = np.flatnonzero(ok)
        m = hops[at].astype(np.int64)
        g = -d[at]
        rank = np.lexsort((-g, m))  # by hops, the largest saving first within each
        first = np.r_[True, m[rank][1:] != m[rank][:-1]]
        keep = at[rank[first]]
        classes.append(v)
        items.append((hops[keep].astype(np.int64), -d[keep]))
        targets.append((keep % n, kind[keep]))
    if not items or sum(len(h) for h, _ in items) * (int(H) + 1) > KNAPSACK_MAX_WORK or deadline.expired():
        return None
    chosen = [
        (float(items[i][1][j]), classes[i], int(targets[i][0][j]), int(targets[i][1][j]))
        for i, j in pick_moves(items, int(H))
    ]
    chosen.sort(key=lambda t: -t[0])
    for _, v, u, kind in chosen:
        if deadline.expired():
            return None
        if state.z[v, u]:
            continue  # u moved into v's subtree with an earlier move
        if kind:  # the children re-hung first; the whole step checked on the tree it makes
            found = extraction(state, v)
            if found is not None and found[2][u] < -tol:
                after = moved_state(found[0], v, u)
                state = after if after.feasible else state
            continue
        d = node_move_deltas(state, v)
        if np.isfinite(d[u]) and d[u] < -tol and state.feasible_after_move(v, u):
            state = moved_state(state, v, u)
    return state if state.cost < initial_cost - tol else None
