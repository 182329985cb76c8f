"""Local search over feasible trees: move one subtree, swap two parents.

A primal heuristic for the MILP's warm start and a method of its own
(``--method local``).  From a feasible start (the best of the initial tree, the
Gomory-Hu tree repaired to feasibility and, when installed, the paper's greedy)
it repeats the best improving move until none is left:

- **subtree move**: cut the edge above ``v`` and hang ``v``'s subtree ``X`` below
  any node ``u`` outside it.  Only the edges on the path between the old and the
  new parent change their traffic, so the change of every ``u`` for one ``v``
  is a few matrix-vector products (see :func:`_move_deltas`);
- **parent swap**: two nodes, neither above the other, exchange parents
  (evaluated in full, on a seeded sample when there are many pairs).

Only the nodes of the moved subtrees can change movement, so feasibility is
checked on them alone; every reported tree goes through the one evaluator.

References
----------
.. [1] Navaravong et al., eq. 1 (edge form of the traffic), eq. 5 (movement).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..core.evaluate import evaluate
from ..core.instance import Instance
from ..core.result import Deadline, RawResult, Termination
from ..core.trees import ancestor_matrix, bfs_order, children_lists, root_tree

__all__ = ["LocalResult", "local_search", "repair", "best_start", "solve_local"]

_TOL = 1e-12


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


class _State:
    """A rooted tree with the facts the moves need (rebuilt after each move)."""

    def __init__(self, instance: Instance, parent: np.ndarray):
        self.instance = instance
        self.parent = np.asarray(parent, dtype=np.int64).copy()
        self.children = children_lists(self.parent)
        self.order = bfs_order(self.parent, self.children)
        self.z = ancestor_matrix(self.parent, self.order)  # z[w, b]: w ancestor-or-self of b
        n = len(self.parent)
        self.depth = self.z.sum(axis=0) - 1
        pi = instance.initial_parent(int(self.order[0]))
        self.pi = pi
        nonmoving = np.zeros(n, dtype=bool)
        anchor = np.full(n, -1, dtype=np.int64)
        nonmoving[self.order[0]] = True
        for v in self.order[1:]:
            p = int(self.parent[v])
            if nonmoving[p] and pi[v] == p:
                nonmoving[v] = True
            else:
                anchor[v] = p if nonmoving[p] else anchor[p]
        self.nonmoving, self.anchor = nonmoving, anchor
        zf = self.z.astype(float)
        # traffic of the edge above b: S(sub(b), V - sub(b))
        self.edge = ((zf @ instance.sym_flows) * (1.0 - zf)).sum(axis=1)
        self.edge[self.order[0]] = 0.0
        self.cost = float(self.edge.sum())


def _lean_feasible_under(state: _State, v: int, u: int) -> bool:
    """Would every node of ``v``'s subtree be within budget with ``v`` hung below ``u``?"""
    inst = state.instance
    caps = inst.budget_caps()
    limited = [b is not None for b in inst.budgets]
    dist = inst.gi_distances
    pi = state.pi
    # level below the anchor (0 for non-moving nodes), anchor, non-moving flag
    stay: dict[int, bool] = {}
    lev: dict[int, int] = {}
    anc: dict[int, int] = {}
    u_stays = bool(state.nonmoving[u])
    u_lev = 0 if u_stays else int(state.depth[u] - state.depth[state.anchor[u]])
    u_anchor = u if u_stays else int(state.anchor[u])
    queue = [v]
    head = 0
    while head < len(queue):
        b = queue[head]
        head += 1
        if b == v:
            q, q_stays, q_lev, q_anchor = u, u_stays, u_lev, u_anchor
        else:
            q = int(state.parent[b])
            q_stays, q_lev, q_anchor = stay[q], lev[q], anc[q]
        if q_stays and pi[b] == q:
            stay[b], lev[b], anc[b] = True, 0, b
        else:
            stay[b], lev[b], anc[b] = False, q_lev + 1, (q if q_stays else q_anchor)
            if limited[b] and dist[b, anc[b]] + lev[b] - 2 > caps[b]:
                return False
        queue.extend(state.children[b])
    return True


def _move_deltas(state: _State, v: int) -> np.ndarray:
    """Change of the traffic if ``v``'s subtree ``X`` is hung below each node ``u``.

    With ``sX = S[X].sum(0)`` and ``A = sub(w)``: an edge above ``w`` whose
    subtree loses ``X`` changes by ``2 S(X, A) - S(X, V) - S(X, X)``; one whose
    subtree gains ``X`` by ``S(X, V) - S(X, X) - 2 S(X, A)``.  The ancestors
    common to the old parent ``p`` and ``u`` are unchanged.  Entries for ``u``
    in ``X`` (and the current parent) are ``inf``.
    """
    z = state.z
    zf = z.astype(float)
    S = state.instance.sym_flows
    inX = z[v]
    sX = S[inX].sum(axis=0)
    tot = float(sX.sum())
    sxx = float(sX[inX].sum())
    a = zf @ sX  # S(X, sub(w)) for every w
    root = int(state.order[0])
    lose = 2.0 * a - tot - sxx
    gain = tot - sxx - 2.0 * a
    lose[root] = gain[root] = 0.0
    p = int(state.parent[v])
    on_p = zf[:, p]  # ancestors-or-self of p
    lose_p = float(lose @ on_p)
    # for each u: sum over w in anc(u) and anc(p) of lose / gain, and over anc(u) of gain
    common_lose = (lose * on_p) @ zf
    common_gain = (gain * on_p) @ zf
    all_gain = gain @ zf
    delta = (lose_p - common_lose) + (all_gain - common_gain)
    delta[inX] = np.inf
    delta[p] = np.inf
    return delta


def local_search(
    instance: Instance,
    parent: np.ndarray,
    *,
    time_limit: float | None = None,
    seed: int | None = 0,
    swaps: bool = True,
    max_swap_pairs: int = 2000,
    start: str = "given",
) -> LocalResult:
    """Improve a feasible tree by subtree moves and parent swaps until none improves.

    Parameters
    ----------
    instance : Instance
    parent : numpy.ndarray
        A feasible parent array (its ``-1`` entry is the root).
    time_limit : float, optional
        Seconds; the best tree so far is returned when it runs out.
    seed : int, optional
        Seeds the sample of swap pairs (all pairs are tried when there are at
        most ``max_swap_pairs``).
    swaps : bool
        Also try parent swaps when no subtree move improves.

    Raises
    ------
    ValueError
        If the start tree is infeasible.
    """
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    ev = evaluate(instance, np.asarray(parent, dtype=np.int64))
    if not ev.feasible:
        raise ValueError("local_search needs a feasible start tree")
    state = _State(instance, ev.parent)
    start_cost = state.cost
    rng = np.random.default_rng(seed)
    n_moves = n_swaps = 0
    timed_out = False
    while True:
        if deadline is not None and time.perf_counter() > deadline:
            timed_out = True
            break
        if _best_subtree_move(state):
            state = _State(instance, state.parent)
            n_moves += 1
            continue
        if swaps and _best_swap(state, rng, max_swap_pairs, deadline):
            state = _State(instance, state.parent)
            n_swaps += 1
            continue
        break
    return LocalResult(
        parent=state.parent,
        cost=state.cost,
        start=start,
        start_cost=start_cost,
        moves=n_moves,
        swaps=n_swaps,
        seconds=time.perf_counter() - t0,
        stopped_by_time=timed_out,
    )


def _best_subtree_move(state: _State) -> bool:
    """Apply the best improving feasible subtree move (in place); False if none."""
    best = (-_TOL * max(1.0, state.cost), -1, -1)
    root = int(state.order[0])
    for v in range(len(state.parent)):
        if v == root:
            continue
        delta = _move_deltas(state, v)
        for u in np.argsort(delta, kind="stable"):
            d = float(delta[u])
            if not d < best[0]:
                break
            if _lean_feasible_under(state, v, int(u)):
                best = (d, v, int(u))
                break
    if best[1] < 0:
        return False
    state.parent[best[1]] = best[2]
    return True


def _best_swap(state: _State, rng: np.random.Generator, max_pairs: int, deadline: float | None) -> bool:
    """Apply the best improving feasible parent swap (in place); False if none."""
    inst = state.instance
    n = len(state.parent)
    root = int(state.order[0])
    z = state.z
    pairs = [
        (a, b)
        for a in range(n)
        for b in range(a + 1, n)
        if a != root and b != root and state.parent[a] != state.parent[b] and not z[a, b] and not z[b, a]
    ]
    if len(pairs) > max_pairs:
        pick = rng.choice(len(pairs), size=max_pairs, replace=False)
        pairs = [pairs[i] for i in sorted(pick.tolist())]
    best_cost, best_tree = state.cost - _TOL * max(1.0, state.cost), None
    for a, b in pairs:
        if deadline is not None and time.perf_counter() > deadline:
            break
        trial = state.parent.copy()
        trial[a], trial[b] = state.parent[b], state.parent[a]
        cand = _State(inst, trial)
        if cand.cost < best_cost and _all_feasible(cand):
            best_cost, best_tree = cand.cost, trial
    if best_tree is None:
        return False
    state.parent[:] = best_tree
    return True


def _all_feasible(state: _State) -> bool:
    inst = state.instance
    caps = inst.budget_caps()
    dist = inst.gi_distances
    for v in np.flatnonzero(~state.nonmoving):
        if inst.budgets[v] is None:
            continue
        a = int(state.anchor[v])
        if dist[v, a] + state.depth[v] - state.depth[a] - 2 > caps[v]:
            return False
    return True


def repair(instance: Instance, parent: np.ndarray, *, max_steps: int | None = None) -> np.ndarray | None:
    """Make a tree feasible by re-hanging the subtrees of violating nodes; ``None`` if stuck.

    Repeatedly takes the shallowest node over budget and hangs its subtree where
    every node of it is within budget at the least traffic (the subtree's own
    nodes are the only ones whose movement changes).  If no such place exists
    the node alone goes back to its ``Gi`` parent (its children move up to its
    parent first); if that is impossible too, gives up.
    """
    state = _State(instance, np.asarray(parent, dtype=np.int64))
    steps = 0
    limit = max_steps if max_steps is not None else 4 * instance.n
    while not _all_feasible(state):
        steps += 1
        if steps > limit:
            return None
        caps = instance.budget_caps()
        dist = instance.gi_distances
        bad = [
            v
            for v in state.order
            if not state.nonmoving[v]
            and instance.budgets[v] is not None
            and dist[v, state.anchor[v]] + state.depth[v] - state.depth[state.anchor[v]] - 2 > caps[v]
        ]
        v = bad[0]
        delta = _move_deltas(state, v)
        delta[int(state.parent[v])] = 0.0  # staying put is not a fix, but keep it comparable
        placed = False
        for u in np.argsort(delta, kind="stable"):
            if not np.isfinite(delta[u]) or u == state.parent[v]:
                continue
            if _lean_feasible_under(state, v, int(u)):
                state.parent[v] = int(u)
                placed = True
                break
        if not placed:
            g = int(state.pi[v])
            if state.z[v, g]:
                return None
            for c in state.children[v]:
                state.parent[c] = state.parent[v]
            state.parent[v] = g
        state = _State(instance, state.parent)
    return state.parent


def best_start(instance: Instance, root: int, *, greedy: bool = True) -> tuple[np.ndarray, str, dict[str, float]]:
    """The cheapest feasible start among the initial tree, the repaired Gomory-Hu tree and the greedy.

    Returns the parent array, the name of the winner and every candidate's cost.
    """
    from ..core.bounds import gomory_hu

    cands: dict[str, np.ndarray] = {"initial": instance.initial_parent(root)}
    gh = root_tree(instance.n, gomory_hu(instance).edges, root) if instance.n > 1 else cands["initial"]
    fixed = repair(instance, gh)
    if fixed is not None:
        cands["gomory_hu_repaired"] = fixed
    if greedy:
        try:
            from .paper.algorithms import greedy_tree
        except ImportError:  # pragma: no cover - the greedy is another module's
            greedy_tree = None
        if greedy_tree is not None:
            cands["greedy"] = greedy_tree(instance, root).parent
    costs: dict[str, float] = {}
    for name, par in cands.items():
        ev = evaluate(instance, np.asarray(par, dtype=np.int64))
        if ev.feasible:
            costs[name] = ev.cost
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
    >>> sol.status.value, round(sol.objective, 6)
    ('feasible', 1.85)
    """
    start, name, costs = best_start(instance, root)
    res = local_search(
        instance,
        start,
        time_limit=deadline.remaining(),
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
            "stopped_by_time": res.stopped_by_time,
        }
    }
    return RawResult(
        parent=res.parent,
        termination=Termination.TIME_LIMIT if res.stopped_by_time else Termination.COMPLETED,
        objective=res.cost,
        info=info,
    )
