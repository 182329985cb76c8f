"""Branching on stay decisions, each state bounded before its stay sets are listed (``models/bnb.md`` section 1b).

The stay sets are exponentially many (``2^(n-1)`` for a ``Gi`` star with
unlimited budgets; ``1e4`` at ``n = 50`` and far more at ``n = 100`` on the
paper's instances).  Instead of listing them all and bounding each, the search
decides them one node at a time, depth first: a state is a set that stays
(closed under ``Gi`` parents) and a set that moves (closed under ``Gi``
children), and the node decided next is an undecided node whose ``Gi`` parent
stays.  Every state gets :func:`~.shares.shared_stay_detail`, valid for every
tree whose stay set the state allows, and is pruned when that reaches the
incumbent; the child with the lower bound is searched first.  A state with
nothing left to decide is one stay set, searched by the placement search.

The section 9 limits prune as in the enumeration (:func:`~.staysets.iter_stay_sets`):
a node may stay only while its ``Gi`` parent has room for the edge, and the least
movements of the moving nodes (``max(1, d_Gi(x, q) - 1)``, ``q`` the nearest
``Gi`` ancestor that stays) must fit the team budget.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.contract.result import Deadline, TimeUp
from .placement import Placement
from .problem import Problem
from .shares import CHILD_GRID, CHILD_STEPS, shared_stay_detail
from .state import Search

__all__ = ["StayState", "stay_tree_search"]

_INF = np.inf


@dataclass
class StayState:
    """Nodes decided to stay, decided to move, the least movement of those that move, and a bound."""

    stay: np.ndarray
    move: np.ndarray
    moved: int
    bound: float
    split: np.ndarray | None = None  # the shares of the split that gave the bound (shares.py)


def _children(prob: Problem, state: StayState, u: int, must: np.ndarray) -> list[StayState]:
    """The two decisions on ``u`` (its ``Gi`` parent stays), those the limits allow, not yet bounded."""
    out = []
    p = prob.pi[u]
    # Stay: the edge to p is a tree edge; p's degree counts its staying children and its own parent.
    stay_degree = int(state.stay[prob.gi_children[p]].sum()) + (p != prob.root)
    if stay_degree + 1 <= prob.cap[p] and prob.cap[u] >= 1:
        stay = state.stay.copy()
        stay[u] = True
        out.append(StayState(stay, state.move, state.moved, state.bound, state.split))
    if not must[u]:
        sub = prob.gi_desc[u]
        least = int(np.maximum(prob.dgi[sub, p] - 1, 1).sum())
        if state.moved + least <= prob.hops:
            move = state.move | sub
            out.append(StayState(state.stay, move, state.moved + least, state.bound, state.split))
    return out


def stay_tree_search(
    prob: Problem,
    search: Search,
    must: np.ndarray,
    root_bound: float,
    counts: dict[str, int],
    root_split: np.ndarray | None = None,
) -> tuple[bool, float]:
    """Search every stay state below the root state (``must`` stays, nothing moves yet).

    Returns ``(finished, bound)``: ``finished`` when every state was searched or
    pruned (the incumbent is then optimal, or no tree exists), else ``bound`` is
    the least bound over what was not searched when the deadline stopped it.
    Counts ``stay_states`` (bounded), ``stay_states_pruned`` and
    ``stay_sets_searched`` (placement searches run) into ``counts``.
    """
    deadline: Deadline = search.deadline
    n = prob.n
    stack = [StayState(must.copy(), np.zeros(n, dtype=bool), 0, root_bound, root_split)]
    counts.setdefault("stay_states", 1)
    counts.setdefault("stay_states_pruned", 0)
    counts.setdefault("stay_sets_searched", 0)
    while stack:
        state = stack.pop()
        if state.bound >= search.cutoff():
            counts["stay_states_pruned"] += 1
            continue
        undecided = ~state.stay & ~state.move
        frontier = np.flatnonzero(undecided & (prob.pi >= 0) & state.stay[np.maximum(prob.pi, 0)])
        try:
            if len(frontier) == 0:
                counts["stay_sets_searched"] += 1
                pl = Placement(prob, state.stay, search, state.move, state.split)
                if pl.n_placed == n:
                    if prob.feasible(pl.parent):  # Gi itself: a guard, the limits were checked on the way
                        search.offer(pl.parent, pl.known, "search")
                else:
                    pl.run()
                search.stack.clear()
                continue
            # The heaviest undecided node first: its decision moves the bound most.
            u = int(frontier[np.argmax(prob.total[frontier])])
            kids = _children(prob, state, u, must)
            for kid in kids:
                counts["stay_states"] += 1
                if deadline.expired():
                    raise TimeUp
                # Every fixed split: trying only the parent's best one halved the cost of a state but
                # doubled the states on hotspot n = 50 (85 against 43).  Then the parent's shares and
                # a few steps around them (section 3d).
                value, kid.split = shared_stay_detail(
                    prob,
                    kid.stay,
                    kid.move,
                    deadline,
                    start=state.split,
                    steps=CHILD_STEPS,
                    grid=CHILD_GRID,
                    target=search.cutoff(),
                )
                kid.bound = max(state.bound, value)
        except TimeUp:
            pending = search.pending_bound() if search.stack else state.bound
            rest = [s.bound for s in stack]
            search.stack.clear()
            return False, min([max(state.bound, pending), *rest])
        kids.sort(key=lambda s: -s.bound)  # the lower bound is popped first
        stack.extend(k for k in kids if k.bound < search.cutoff())
        counts["stay_states_pruned"] += sum(k.bound >= search.cutoff() for k in kids)
    return True, search.best_cost
