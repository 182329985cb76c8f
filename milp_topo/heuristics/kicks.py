"""Kicks for local search under degree limits: a few random feasible moves, then descend again.

With degree limits (``PROBLEM.md`` section 9) a local optimum of subtree, hub and
swap moves is often far from the best tree: the robots a subtree would gain most
below are full, and the improving restructurings move many robots at once (on
hotspot traffic, n = 50, d = 4, h_max 10, HiGHS's better tree changed 18 parents
and brought one heavy pair two hops closer).  :func:`kicked_search` is an iterated
local search: from the best tree so far it makes ``KICK_MOVES`` random subtree
moves that keep every limit (each below a robot with a free link and within every
budget, :meth:`~milp_topo.core.tree.state.TreeState.move_feasible_mask`), descends
with the plain local search, and keeps the result only when it is cheaper.  It stops after
``KICK_STALL`` kicks in a row that found nothing, at the deadline, or, without
a time limit, after ``KICK_ROUNDS`` kicks.  (Kicking until the deadline was
measured too: ``milp``'s start has a tenth of the time left, and on teams traffic,
n = 20, d = 3, h_max 3, whose model HiGHS proves in about a second, the command then
took a median 8.8 s instead of 4.8 s before this module.)  Every kick is drawn from one seeded
generator, so the same seed gives the same tree.

Measured (``models/degree_limits.md`` section 4, seed 0, local search with its
freeing moves, without and with kicks): 0.4-4.7% cheaper trees on six cells of
uniform, hotspot and teams traffic at n = 20-50, d = 3-4, for 1-7 s instead of
0.1-0.2 s.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..core.contract.result import Deadline
from ..core.instance.instance import Instance
from ..core.tolerances import SEARCH_RTOL
from ..core.tree.state import TreeState

__all__ = ["KICK_MOVES", "KICK_ROUNDS", "KICK_STALL", "kicked_search"]

KICK_MOVES = 3  # random feasible subtree moves per kick
KICK_ROUNDS = 40  # kicks at most
KICK_STALL = 12  # kicks in a row without a cheaper tree before it stops


def kicked_search(
    instance: Instance,
    parent: np.ndarray,
    cost: float,
    descend: Callable[[np.ndarray, Deadline], tuple[np.ndarray, float]],
    deadline: Deadline,
    seed: int | None,
) -> tuple[np.ndarray, float, int, bool]:
    """Iterated local search from the feasible ``parent`` of cost ``cost`` (``instance``'s units).

    ``descend(tree, deadline) -> (tree, cost)`` is the plain local search.  Returns the
    best tree, its cost, the number of kicks that found a cheaper tree, and whether
    the deadline stopped it.
    """
    rng = np.random.default_rng(0 if seed is None else seed)
    best, best_cost = np.asarray(parent, dtype=np.int64), float(cost)
    initial = instance.initial_parent(int(np.flatnonzero(best < 0)[0]))
    improved = stall = rounds = 0
    while deadline.limited or rounds < KICK_ROUNDS:
        rounds += 1
        if deadline.expired():
            return best, best_cost, improved, True
        tree = _kick(instance, best, initial, rng)
        if tree is None:
            break
        found, found_cost = descend(tree, deadline)
        if found_cost < best_cost - SEARCH_RTOL * best_cost:
            best, best_cost, stall = np.asarray(found, dtype=np.int64), float(found_cost), 0
            improved += 1
        else:
            stall += 1
            if stall >= KICK_STALL:
                break
    return best, best_cost, improved, deadline.expired()


def _kick(instance: Instance, parent: np.ndarray, initial: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
    """``parent`` after ``KICK_MOVES`` random subtree moves that keep every limit (None if none is possible)."""
    tree = parent.copy()
    n = len(tree)
    made = 0
    for _ in range(4 * KICK_MOVES):
        if made == KICK_MOVES:
            break
        state = TreeState(instance, tree, initial_parent=initial)
        v = int(rng.integers(n))
        if v == state.root:
            continue
        ok = state.move_feasible_mask(v)
        ok[tree[v]] = False
        targets = np.flatnonzero(ok)
        if len(targets) == 0:
            continue
        tree = tree.copy()
        tree[v] = int(rng.choice(targets))
        made += 1
    return tree if made else None
