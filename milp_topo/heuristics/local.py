"""Local search over feasible trees: move one subtree, swap two parents.

A primal heuristic for the MILP's warm start and a method of its own
(``--method local``).  From a feasible start (the best of the initial tree, the
Gomory-Hu tree repaired to feasibility and, when installed, the paper's greedy)
it repeats the best improving move until none is left:

- **subtree move**: cut the edge above ``v`` and hang ``v``'s subtree ``X`` below
  any node ``u`` outside it.  Only the edges on the path between the old and the
  new parent change their traffic, so the change of every ``u`` for one ``v``
  is a few matrix-vector products
  (:meth:`~milp_topo.core.treestate.TreeState.move_deltas`);
- **parent swap**: two nodes, neither above the other, exchange parents
  (evaluated in full, on a seeded sample when there are many pairs).

Only the nodes of the moved subtrees can change movement, so feasibility is
checked on them alone (and on the new parent's degree and the team total, when
``PROBLEM.md`` section 9's limits are set): every move keeps the tree feasible.
The search runs on :attr:`~milp_topo.core.instance.Instance.normalized` (largest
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

from ..core.evaluate import as_parent
from ..core.instance import Instance
from ..core.result import Deadline, RawResult, Termination, TimeUp
from ..core.trees import root_tree
from ..core.treestate import TreeState
from .repair import feasible_or_repaired, repair

__all__ = ["LocalResult", "NoFeasibleStart", "local_search", "repair", "best_start", "solve_local"]

# A move must improve the traffic by this fraction of the current (normalised) cost.
_RTOL = 1e-12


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
    work = instance.normalized
    start_parent = as_parent(instance, np.asarray(parent), _root_of(parent))
    state = TreeState(work, start_parent)
    if not state.feasible:
        raise ValueError("local_search needs a feasible start tree")
    start_cost = state.cost
    rng = np.random.default_rng(seed)
    n_moves = n_swaps = 0
    timed_out = False
    while True:
        if deadline is not None and time.perf_counter() > deadline:
            timed_out = True
            break
        moved, late = _best_subtree_move(state, deadline)
        if moved:
            state = TreeState(work, state.parent, initial_parent=state.initial_parent)
            n_moves += 1
        if late:
            timed_out = True
            break
        if moved:
            continue
        if swaps and _best_swap(state, rng, max_swap_pairs, deadline):
            state = TreeState(work, state.parent, initial_parent=state.initial_parent)
            n_swaps += 1
            continue
        break
    scale = instance.flow_scale
    return LocalResult(
        parent=state.parent,
        cost=state.cost * scale,
        start=start,
        start_cost=start_cost * scale,
        moves=n_moves,
        swaps=n_swaps,
        seconds=time.perf_counter() - t0,
        stopped_by_time=timed_out,
    )


def _root_of(parent: np.ndarray) -> int:
    roots = np.flatnonzero(np.asarray(parent) < 0)
    return int(roots[0]) if len(roots) else 0


def _best_subtree_move(state: TreeState, deadline: float | None = None) -> tuple[bool, bool]:
    """Apply the best improving feasible subtree move (in place).

    Returns (whether a move was made, whether the deadline cut the pass short).  A
    pass costs ``O(n^3)``, so the clock is read for every node: a pass the deadline
    interrupts still applies the best move found so far.
    """
    best = (-_RTOL * state.cost, -1, -1)
    late = False
    for v in range(len(state.parent)):
        if v == state.root:
            continue
        if deadline is not None and time.perf_counter() > deadline:
            late = True
            break
        delta = state.move_deltas(v)
        for u in np.argsort(delta, kind="stable"):
            d = float(delta[u])
            if not d < best[0]:
                break
            if state.feasible_after_move(v, int(u)):
                best = (d, v, int(u))
                break
    if best[1] < 0:
        return False, late
    state.parent[best[1]] = best[2]
    return True, late


def _best_swap(state: TreeState, rng: np.random.Generator, max_pairs: int, deadline: float | None) -> bool:
    """Apply the best improving feasible parent swap (in place); False if none."""
    n = len(state.parent)
    root = state.root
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
    best_cost, best_tree = state.cost - _RTOL * state.cost, None
    for a, b in pairs:
        if deadline is not None and time.perf_counter() > deadline:
            break
        trial = state.parent.copy()
        trial[a], trial[b] = state.parent[b], state.parent[a]
        cand = TreeState(state.instance, trial, initial_parent=state.initial_parent)
        if cand.cost < best_cost and cand.feasible:
            best_cost, best_tree = cand.cost, trial
    if best_tree is None:
        return False
    state.parent[:] = best_tree
    return True


def best_start(
    instance: Instance, root: int, *, greedy: bool = True, deadline: Deadline | None = None
) -> tuple[np.ndarray, str, dict[str, float]]:
    """The cheapest feasible start among the initial tree, the repaired Gomory-Hu tree and the greedy.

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
    from ..core.bounds import gomory_hu

    work = instance.normalized
    initial = instance.initial_parent(root)
    cands: dict[str, np.ndarray | None] = {"initial": initial}
    if instance.has_limits and not TreeState(work, initial).feasible:
        cands["initial_repaired"] = repair(instance, initial, deadline=deadline)
    # The greedy first: O(n^3) in cheap steps, where Gomory-Hu may take all the time
    # (measured: convergecast n = 200, a 10 s share spent on Gomory-Hu left the greedy
    # none, and local search then started from a tree 39% worse than the greedy's).
    if greedy:
        try:
            from .paper.greedy import greedy_tree
        except ImportError:  # pragma: no cover - the greedy is another module's
            greedy_tree = None
        if greedy_tree is not None:
            tree = greedy_tree(work, root, deadline=deadline).parent
            cands["greedy"] = feasible_or_repaired(instance, tree, deadline=deadline) if instance.has_limits else tree
    try:
        gh = root_tree(instance.n, gomory_hu(work, deadline=deadline).edges, root) if instance.n > 1 else initial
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
    try:
        start, name, costs = best_start(instance, root, deadline=deadline.share(0.5))
    except NoFeasibleStart as exc:
        return RawResult(parent=None, termination=Termination.COMPLETED, reason=f"local found no tree: {exc}")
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
