"""Local search over feasible trees: move one subtree, swap two parents, move a hub's children.

A primal heuristic for the MILP's warm start and a method of its own
(``--method local``).  From a feasible start (the best of the initial tree, the
Gomory-Hu tree repaired to feasibility and, when installed, the paper's greedy)
it improves the tree until no move of these kinds improves it:

- **subtree move**: cut the edge above ``v`` and hang ``v``'s subtree ``X`` below
  any node ``u`` outside it.  Only the edges on the path between the old and the
  new parent change their traffic, so the change of every ``u`` for one ``v``
  is a few matrix-vector products
  (:meth:`~milp_topo.core.tree.state.TreeState.move_deltas`).  A pass visits
  every node and applies its best improving move at once;
- **hub move**: several children of one node hang below one other node at
  once (``_best_hub_move``; only the edges on the path between the old and
  the new hub change their traffic, and one minimum cut picks the best set of
  children), tried when no subtree move improves;
- **parent swap**: two nodes, neither above the other, exchange parents
  (evaluated in full, on a seeded sample when there are many pairs), tried
  last; the best hub move or swap is applied.

Only the nodes of the moved subtrees can change movement, so feasibility is
checked on them alone (and on the new parent's degree and the team total, when
``PROBLEM.md`` section 9's limits are set): every move keeps the tree feasible.
The search runs on :attr:`~milp_topo.core.instance.instance.Instance.normalized` (largest
requirement 1), so its relative tolerance means the same in every unit; every
reported tree goes through the one evaluator.

References
----------
.. [1] Navaravong et al., eq. 1 (edge form of the traffic), eq. 5 (movement).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..core.contract import progress
from ..core.contract.result import NEVER, Deadline, RawResult, Termination, TimeUp
from ..core.instance.instance import Instance
from ..core.tolerances import SEARCH_RTOL
from ..core.tree.evaluate import as_parent
from ..core.tree.parent_array import root_tree
from ..core.tree.state import TreeState
from .degree_moves import best_freeing_move
from .final_check import before_final_check
from .kicks import kicked_search
from .local_deltas import node_move_deltas
from .local_matrices import PassMatrices, pass_matrices
from .local_steps import feasible_among, moved_state
from .paper.greedy import greedy_tree
from .repair import feasible_or_repaired, repair
from .swaps import best_matrix_swap, best_sampled_swap
from .team_knapsack import packed_trees
from .team_moves import best_team_exchange

__all__ = [
    "LocalResult",
    "NoFeasibleStart",
    "local_search",
    "repair",
    "best_start",
    "solve_local",
]


class NoFeasibleStart(ValueError):
    """No start candidate meets the limits (and none could be repaired)."""


@dataclass(frozen=True)
class LocalResult:
    """A local optimum and how it was reached."""

    parent: np.ndarray
    cost: float
    start: str
    start_cost: float
    moves: int
    swaps: int
    seconds: float
    stopped_by_time: bool
    hub_moves: int = 0
    freeing_moves: int = 0
    kicks: int = 0
    team_exchanges: int = 0


def local_search(
    instance: Instance,
    parent: np.ndarray,
    *,
    deadline: Deadline = NEVER,
    seed: int | None = 0,
    swaps: bool = True,
    max_swap_pairs: int = 2000,
    start: str = "given",
    hubs: bool = True,
    progress_scale: float | None = None,
    kicks: bool | None = None,
    team: bool = True,
    repack: bool = True,
) -> LocalResult:
    """Improve a feasible tree by subtree moves, parent swaps and hub moves until none improves.

    Parameters
    ----------
    instance : Instance
    parent : numpy.ndarray
        A feasible parent array (its ``-1`` entry is the root).
    deadline : Deadline
        The best tree so far is returned when it passes (default: never).
    seed : int, optional
        Seeds the sample of swap pairs (all pairs are tried when there are at
        most ``max_swap_pairs``).
    swaps : bool
        Also try parent swaps when no subtree move improves.
    hubs : bool
        Also try hub moves (``_best_hub_move``) when no subtree move
        improves (before the swaps).
    progress_scale : float, optional
        Turns ``instance``'s costs into the user's units for the progress line
        (:mod:`milp_topo.core.contract.progress`; default ``1``: ``instance`` is the
        user's).  A caller that searches a normalised copy passes its scale.
    team : bool
        Under a team budget, also try exchanges that free hops from a move that earns
        less (:func:`~milp_topo.heuristics.team_moves.best_team_exchange`), before the swaps;
        with ``repack``, at the local optimum descend from :func:`~.team_knapsack.packed_trees` too.
    kicks : bool, optional
        Then kick the local optimum and descend again
        (:func:`~milp_topo.heuristics.kicks.kicked_search`).  Default: only with
        degree limits that bind (a robot of the local optimum is full), where
        single moves stop far from the best tree.

    Raises
    ------
    ValueError
        If the start tree is infeasible.
    """
    t0 = time.perf_counter()
    work = instance.normalized
    start_parent = as_parent(instance, np.asarray(parent), _root_of(parent))
    state = TreeState(work, start_parent)
    if not state.feasible:
        raise ValueError("local_search needs a feasible start tree")
    start_cost = state.cost
    rng = np.random.default_rng(seed)
    n_moves = n_swaps = n_hubs = n_freeing = n_team = 0
    timed_out = False
    # state.cost is the normalised instance's: times its flow scale, instance's units; times progress_scale, the user's
    to_user = instance.flow_scale * (1.0 if progress_scale is None else progress_scale)
    passes = 0
    while True:
        progress.update(f"local search: pass {passes + 1}", best=state.cost * to_user)
        passes += 1
        if deadline.expired():
            timed_out = True
            break
        state, moved, late, mats = _subtree_move_sweep(state, deadline)
        n_moves += moved
        if late:
            timed_out = True
            break
        if moved:
            continue
        # hub moves before swaps: a pass is a few products, a swap pass up to max_swap_pairs evaluations (20 s at 1000)
        moved_hub = _best_hub_move(state, deadline, mats) if hubs else None
        if moved_hub is not None:
            state = moved_hub
            n_hubs += 1
            continue
        if team and mats is not None and work.max_total_hops is not None:  # hops freed from a move that earns less
            exchanged = best_team_exchange(state, mats[0], deadline)
            if exchanged is not None:
                state, n_team = exchanged, n_team + 1
                continue
        if swaps and mats is not None:  # every pair, by formula, on the pass's matrices
            swapped_state = best_matrix_swap(state, mats)
            if swapped_state is not None:
                state = swapped_state
                n_swaps += 1
                continue
        elif swaps:
            swapped, late = best_sampled_swap(state, rng, max_swap_pairs, deadline)
            if swapped:
                state = TreeState(work, state.parent, initial_parent=state.initial_parent)
                n_swaps += 1
                continue
            if late:
                timed_out = True
        if mats is not None and not timed_out and work.has_degree_limits:  # make room at a full robot
            freed = best_freeing_move(state, mats)
            if freed is not None:
                state, n_freeing = freed, n_freeing + 1
                continue
        break
    again = dict(seed=seed, swaps=swaps, max_swap_pairs=max_swap_pairs, hubs=hubs, team=team, kicks=False, repack=False)
    if team and repack and not timed_out and work.max_total_hops is not None:  # the team budget spent at once
        for packed in packed_trees(work, state.root, deadline):
            other = local_search(instance, packed.parent, deadline=deadline, **again)
            if other.cost < state.cost * instance.flow_scale * (1 - SEARCH_RTOL):
                state, n_team = TreeState(work, other.parent, initial_parent=state.initial_parent), n_team + 1
            timed_out = timed_out or other.stopped_by_time
    n_kicks = 0
    if kicks is None:  # degree limits that bind: some robot of the local optimum is full
        kicks = work.has_degree_limits and bool((state.degree >= work.degree_caps()).any())
    if kicks and not timed_out:

        def descend(tree: np.ndarray, left: Deadline) -> tuple[np.ndarray, float]:
            found = local_search(instance, tree, deadline=left, **again)
            return found.parent, found.cost / instance.flow_scale

        kicked, _, n_kicks, timed_out = kicked_search(work, state.parent, state.cost, descend, deadline, seed)
        state = TreeState(work, kicked, initial_parent=state.initial_parent)
    scale = instance.flow_scale
    return LocalResult(
        parent=state.parent,
        cost=state.cost * scale,
        start=start,
        start_cost=start_cost * scale,
        moves=n_moves,
        swaps=n_swaps,
        hub_moves=n_hubs,
        freeing_moves=n_freeing,
        kicks=n_kicks,
        team_exchanges=n_team,
        seconds=time.perf_counter() - t0,
        stopped_by_time=timed_out,
    )


def _root_of(parent: np.ndarray) -> int:
    roots = np.flatnonzero(np.asarray(parent) < 0)
    return int(roots[0]) if len(roots) else 0


# nodes up to which a pass has every node's deltas at once (local_matrices: O(n^2), five n x n arrays: 1 GB at n = 5000)
MATRIX_MAX_N = 8000


def _subtree_move_sweep(state: TreeState, deadline: Deadline) -> tuple[TreeState, int, bool, PassMatrices | None]:
    """One pass over the nodes, applying each node's best improving feasible subtree move at once.

    Returns (the tree after the pass, the moves made, whether the deadline cut it
    short, and when the pass made no move and had them: the matrices of
    :meth:`~milp_topo.core.tree.state.TreeState.move_delta_matrix` for the swaps).

    Up to :data:`MATRIX_MAX_N` nodes the pass starts from every node's deltas at once
    (:func:`~milp_topo.heuristics.local_matrices.pass_matrices`, ``O(n^2)``; three
    ``O(n^3)`` BLAS products before, 5 s of each pass at n = 2000) and visits only the
    nodes with an improving move there, best first; after a move a node's deltas are
    computed again on the new tree
    (:func:`~milp_topo.heuristics.local_deltas.node_move_deltas`, sums along the tree:
    2.4 ms at n = 2000 where four ``O(n^2)`` products took 38-52 ms).  A node that the
    pass's moves make improving waits for the next pass, so the search stops only
    after a pass that found nothing on an unchanged tree.  Larger trees visit every
    node with fresh deltas.  (The first version visited every node with fresh deltas
    and checked each candidate parent's limits one by one: 12 s a pass at n = 1000,
    7 s of it in the deltas and 3.7 s in the limit checks, now one vectorised mask
    per node.)
    """
    moves = 0
    n = len(state.parent)
    if n <= MATRIX_MAX_N:
        try:
            mats = pass_matrices(state, check=lambda: _check(deadline))
        except TimeUp:
            return state, 0, True, None
        delta_all = mats[0]
        tol = SEARCH_RTOL * state.cost
        best = delta_all.min(axis=1)
        visit = np.flatnonzero(best < -tol)
        visit = visit[np.argsort(best[visit], kind="stable")]
    else:
        mats, visit = None, np.array([v for v in range(n) if v != state.root])
    for v in visit.tolist():
        if deadline.expired():
            return state, moves, True, None
        delta = mats[0][v] if (mats is not None and moves == 0) else node_move_deltas(state, v)
        u = _best_feasible_move(state, v, delta)
        if u is not None:
            state = moved_state(state, v, u)  # the edges off the move's path carried over
            moves += 1
    return state, moves, False, (mats if moves == 0 else None)


def _best_feasible_move(state: TreeState, v: int, delta: np.ndarray) -> int | None:
    """The new parent of least ``delta`` among the improving moves of ``v`` that keep every limit, or None."""
    improving = np.flatnonzero(delta < -SEARCH_RTOL * state.cost)
    if len(improving) == 0:
        return None
    # Best first (stable: ties by index): the first feasible is the answer, so a first few are checked
    # alone before the rest (n = 5000: 1800 checks of every improving parent took 13 s of a 120 s limit).
    ranked = improving[np.argsort(delta[improving], kind="stable")]
    for chunk in (ranked[:FIRST_CHECKS], ranked[FIRST_CHECKS:]):
        if len(chunk):
            ok = feasible_among(state, v, chunk)  # the limits of these moves only
            if ok.any():
                return int(chunk[np.argmax(ok)])
    return None


FIRST_CHECKS = 32  # improving parents of a node checked against the limits before the rest


def _check(deadline: Deadline) -> None:
    if deadline.expired():
        raise TimeUp


HUB_TARGETS = 16  # per hub, besides its parent and children: the new hubs for which moving every child gains most
HUB_CHECKS = 20  # improving hub moves checked against the limits per pass, best first


def _best_hub_move(state: TreeState, deadline: Deadline, mats: PassMatrices | None = None) -> TreeState | None:
    """The tree after the best improving feasible hub move; None if there is none.

    A hub move hangs several children ``S`` of one node ``x`` below one other
    node ``y`` at once (``y`` becomes their new hub).  Seen on teams and mixed
    traffic (``bench_traffic.py quality`` and ``scale``): the optimum moved 9
    and 20 children of a hub below one of their siblings at n = 40, and 9 leaves
    of a hub below a node elsewhere at n = 200; gains of 2.2%, 1.2% and 0.008%
    that no single subtree move or swap could start, since each child moved
    alone is worse off away from its siblings.

    Every moved subtree keeps its own cut.  With ``B`` the moved nodes and ``L``
    the nearest common ancestor of ``x`` and ``y``, an edge between ``x`` and
    ``L`` (subtree ``A``, which loses ``B``) changes by ``2 F(A, B) - 2 F(B, B) -
    cut(B)`` and one between ``y`` and ``L`` (subtree ``A'``, which gains it) by
    ``cut(B) - 2 F(A', B)``, where ``F`` sums the flows between two sets.  Summed
    over the two paths (``P_x`` and ``P_y`` edges) the fall of the traffic is
    ``gain(S) = sum_c w(y, c) + sum_{c < c'} 2 (P_x + P_y) F(c, c')``, per child
    a linear term plus pair terms that are never negative: supermodular in
    ``S``, so one minimum cut maximises it.  See :func:`_hub_candidates` for how
    ``S`` and ``y`` are chosen.
    Candidates are checked against the limits (budgets, ``y``'s degree, the
    team total) by a full :class:`TreeState`, best first.  A pass costs three
    ``O(n^2 k)`` products per node with ``k >= 3`` children, or, given the pass's
    matrices ``mats`` of ``state`` (:func:`~milp_topo.heuristics.local_matrices.pass_matrices`),
    ``O(n k)`` read from them.
    """
    children = state.children
    hubs = [x for x in range(len(state.parent)) if len(children[x]) >= 3]
    tol = SEARCH_RTOL * state.cost
    found: list[tuple[float, int, int, tuple[int, ...]]] = []
    for x in hubs:
        if deadline.expired():
            break
        found += [(gain, x, y, moved) for gain, y, moved in _hub_candidates(state, x, mats) if gain > tol]
    found.sort(key=lambda t: (-t[0], t[1], t[2]))
    for _, _, y, moved in found[:HUB_CHECKS]:
        after = _feasible_hub_move(state, y, list(moved))
        if after is not None:
            return after
    return None


def _hub_candidates(
    state: TreeState, x: int, mats: PassMatrices | None = None
) -> list[tuple[float, int, tuple[int, ...]]]:
    """Hub moves of ``x``'s children, as ``(gain, y, S)`` (limits not checked).

    Targets ``y``: ``x``'s parent and children, and the :data:`HUB_TARGETS` nodes
    for which moving every child gains most.  Per target, ``S`` is the set of
    largest ``gain`` (:func:`_best_hub_move`; exact, :func:`_best_subset`) among
    the children that may hang below ``y``: not ``y``'s ancestor-or-self, and
    within their budgets there (a child's movements below ``y`` do not depend on
    which siblings move with it).  ``mats`` (the pass's matrices of ``state``, optional)
    give ``F(subtree of w, C_c) = A[w, c]`` and its sums over ancestors ``q[c, v]``
    without the products.
    """
    kids = np.array(state.children[x], dtype=np.int64)
    if len(kids) < 3:
        return []
    z, depth = state.z, state.depth
    if mats is not None:
        flows_to = mats[1][:, kids]  # [w, c]: F(subtree of w, C_c)
        above = mats.q[kids].T  # [v, c]: the sum of flows_to over v's ancestors-or-self
    else:
        zf = state.zf
        flows_to = zf @ (state.instance.sym_flows @ zf[kids].T)
        above = zf.T @ flows_to
    f = flows_to[kids]  # [c', c]: F(C_c', C_c); on the diagonal the flows inside C_c (both orders)
    inner = np.diag(f).copy()
    between = f - np.diag(inner)
    cut = state.edge[kids]
    # the nearest common ancestor of x and every node: the deepest ancestor of x above it
    up = [x]
    while state.parent[up[-1]] >= 0:
        up.append(int(state.parent[up[-1]]))
    lca = np.asarray(up)[np.argmax(z[up], axis=0)]
    px = (depth[x] - depth[lca]).astype(float)
    py = (depth - depth[lca]).astype(float)
    loss = 2.0 * (above[x][None, :] - above[lca]) - 2.0 * px[:, None] * inner[None, :]
    gainside = 2.0 * (above - above[lca])
    w = gainside - loss - (py - px)[:, None] * cut[None, :]  # [y, c]: the linear term of gain
    movable = ~z[kids].T  # [y, c]: y is not in C_c
    movable[x] = False
    pair = 2.0 * (px + py)  # [y]: the pair terms' factor
    mf = movable.astype(float)
    whole = (w * mf).sum(axis=1) + 0.5 * pair * ((mf @ between) * mf).sum(axis=1)  # [y]: gain of moving all
    whole[x] = -np.inf
    ranked = np.argsort(-whole, kind="stable")[:HUB_TARGETS].tolist()
    targets = list(dict.fromkeys([*ranked, *kids.tolist(), int(state.parent[x])]))
    out = []
    for y in targets:
        if y < 0 or y == x:
            continue
        # a child's budgets below y do not depend on which siblings move with it: check them one by one
        keep = np.array([bool(movable[y, i]) and state.hang(int(c), y) is not None for i, c in enumerate(kids)])
        if keep.sum() < 2:
            continue
        wy, q = w[y], pair[y] * between
        gain, best = _best_subset(wy, q, keep)
        if best.sum() >= 2:  # one child: a subtree move, already tried
            out.append((gain, int(y), tuple(kids[best].tolist())))
    return out


def _set_gain(w: np.ndarray, q: np.ndarray, keep: np.ndarray) -> float:
    """``sum_S w + sum_{c < c' in S} q`` for the set ``S`` marked by ``keep`` (``q`` symmetric, zero diagonal)."""
    return float(w[keep].sum() + 0.5 * q[np.ix_(keep, keep)].sum())


def _best_subset(w: np.ndarray, q: np.ndarray, allowed: np.ndarray) -> tuple[float, np.ndarray]:
    """The allowed set ``S`` of largest ``sum_S w + sum_{c < c' in S} q``, exactly, by one minimum cut.

    With ``q >= 0`` the gain is supermodular, so its negative is a graph-cut
    energy: ``-gain = sum_c b_c x_c + sum_{c < c'} (q/2) [x_c != x_c']`` with
    ``b_c = -w_c - sum_c' q_cc' / 2``; a positive ``b_c`` is an edge from ``c`` to
    the sink, a negative one from the source, and the source side of a minimum
    cut is ``S`` (:class:`~milp_topo.core.bounds.min_cut.FlowNetwork`).  Greedy ends
    (drop from all, grow from a pair) missed it: on teams n = 200, moving 9 of
    17 allowed leaves gains 3.3 and both stopped at a loss.
    """
    from ..core.bounds.min_cut import FlowNetwork

    keep = np.zeros(len(w), dtype=bool)
    idx = np.flatnonzero(allowed)
    m = len(idx)
    if m < 2:
        return -np.inf, keep
    qs = q[np.ix_(idx, idx)]
    b = -w[idx] - 0.5 * qs.sum(axis=1)
    cap = np.zeros((m + 2, m + 2))
    cap[:m, :m] = 0.5 * qs
    src, sink = m, m + 1
    cap[src, :m] = cap[:m, src] = np.maximum(-b, 0.0)
    cap[sink, :m] = cap[:m, sink] = np.maximum(b, 0.0)
    np.fill_diagonal(cap, 0.0)
    if not cap.any():
        return -np.inf, keep
    side, _ = FlowNetwork(cap).min_cut(src, sink)
    keep[idx[np.asarray(side[:m], dtype=bool)]] = True
    return _set_gain(w, q, keep), keep


def _feasible_hub_move(state: TreeState, y: int, moved: list[int]) -> TreeState | None:
    """The tree with ``moved`` hung below ``y``, less the children that break a limit; None if no gain is left.

    A child whose subtree holds a node over its budget stays where it is; when
    ``y``'s degree or the team total is exceeded, the last children (the move
    lists them by index) stay too.  Each try is a full :class:`TreeState`.
    """
    tol = SEARCH_RTOL * state.cost
    z = state.z
    while len(moved) >= 2:
        trial = state.parent.copy()
        trial[moved] = y
        cand = TreeState(state.instance, trial, initial_parent=state.initial_parent)
        if cand.feasible:
            return cand if cand.cost < state.cost - tol else None
        over = cand.budget_violators()
        keep = [c for c in moved if not any(z[c, b] for b in over)]  # z: the subtrees have not changed
        if len(keep) == len(moved):  # a degree limit or the team total: one child fewer
            keep = moved[:-1]
        moved = keep
    return None


def best_start(
    instance: Instance, root: int, *, greedy: bool = True, gomory_hu: bool | None = None, deadline: Deadline = NEVER
) -> tuple[np.ndarray, str, dict[str, float]]:
    """The cheapest feasible start among the initial tree, the repaired Gomory-Hu tree and the greedy.

    ``gomory_hu=False``: the Gomory-Hu tree only if it is already known (kept on the
    instance), never computed here (``n - 1`` maximum flows: at n = 1000 minutes,
    where the greedy takes seconds); ``None`` (the default): also computed where the
    package's one rule says it is worth it
    (:func:`~milp_topo.core.bounds.gomory_hu.worth_computing_first`).

    Every candidate must meet every limit (budgets, and the degree limits and
    team budget of ``PROBLEM.md`` section 9); one that does not is repaired
    (:func:`~milp_topo.heuristics.repair.repair`) or dropped.  Returns the parent
    array, the name of the winner and every feasible candidate's cost (in the
    instance's units).

    Raises
    ------
    NoFeasibleStart
        If no candidate meets the limits (the initial tree breaks a degree limit
        and neither it nor the others could be repaired).
    """
    from ..core.bounds.gomory_hu import gomory_hu as cut_tree
    from ..core.bounds.gomory_hu import worth_computing_first

    if gomory_hu is None:
        gomory_hu = worth_computing_first(instance, root)

    work = instance.normalized
    initial = instance.initial_parent(root)
    cands: dict[str, np.ndarray | None] = {"initial": initial}
    if instance.has_limits and not TreeState(work, initial).feasible:
        cands["initial_repaired"] = repair(instance, initial, deadline=deadline)
    # The greedy first: O(n^3) in cheap steps, where Gomory-Hu may take all the time (measured: convergecast
    # n = 200, a 10 s share spent on Gomory-Hu left the greedy none: local then started 39% above the greedy).
    if greedy:
        tree = greedy_tree(work, root, deadline=deadline).parent
        cands["greedy"] = feasible_or_repaired(instance, tree, deadline=deadline) if instance.has_limits else tree
    known = work.memo.gomory_hu is not None or instance.memo.gomory_hu is not None
    try:
        if gomory_hu or known:
            edges = cut_tree(work, deadline=deadline).edges
            gh = root_tree(instance.n, edges, root) if instance.n > 1 else initial
            cands["gomory_hu_repaired"] = repair(instance, gh, deadline=deadline)
    except TimeUp:
        pass
    costs: dict[str, float] = {}
    for name, par in cands.items():
        if par is None:
            continue
        state = TreeState(work, par)
        if state.feasible:
            costs[name] = state.cost * instance.flow_scale
    if not costs:
        raise NoFeasibleStart(
            "no start tree meets the limits: the initial tree, the Gomory-Hu tree and the greedy's "
            "could not be repaired"
        )
    name = min(costs, key=lambda k: (costs[k], k))
    return np.asarray(cands[name], dtype=np.int64), name, costs


def solve_local(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline,
    seed: int | None = None,
    swaps: bool = True,
    max_swap_pairs: int = 2000,
) -> RawResult:
    """Method ``local``: :func:`best_start`, then :func:`local_search`; status ``feasible``.

    Options: ``swaps`` (bool, default True), ``max_swap_pairs`` (int, default 2000).

    Examples
    --------
    >>> from milp_topo import read_instance, solve
    >>> sol = solve(read_instance("instances/paper_example.json"), method="local")
    >>> sol.termination.value, round(sol.objective, 6), sol.status.value, sol.info["optimal_by"]
    ('completed', 1.85, 'optimal', 'bound')

    (The heuristic proves nothing; the budget-aware bound meets its cost.)
    """
    deadline = before_final_check(deadline, instance.n)
    try:
        start, name, costs = best_start(instance, root, deadline=deadline.share(0.5))
    except NoFeasibleStart as exc:
        return RawResult(parent=None, termination=Termination.COMPLETED, reason=f"local found no tree: {exc}")
    res = local_search(
        instance,
        start,
        deadline=deadline,
        seed=0 if seed is None else seed,
        start=name,
        swaps=swaps,
        max_swap_pairs=max_swap_pairs,
    )
    info = {
        "local": {
            "start": name,
            "start_costs": costs,
            "moves": res.moves,
            "swaps": res.swaps,
            "hub_moves": res.hub_moves,
            "freeing_moves": res.freeing_moves,
            "kicks": res.kicks,
            "stopped_by_time": res.stopped_by_time,
        }
    }
    return RawResult(
        parent=res.parent,
        termination=Termination.TIME_LIMIT if res.stopped_by_time else Termination.COMPLETED,
        objective=res.cost,
        info=info,
    )
