"""Parent swaps for local search: two nodes, neither above the other, exchange parents.

Split from :mod:`~milp_topo.heuristics.local` (its module docstring has the search):
:func:`best_matrix_swap` evaluates every pair at once on a pass's matrices,
:func:`best_sampled_swap` a seeded sample of pairs in full (above
``MATRIX_MAX_N`` of :mod:`milp_topo.heuristics.local` nodes).
"""

from __future__ import annotations

import numpy as np

from ..core.contract.result import Deadline
from ..core.tolerances import SEARCH_RTOL
from ..core.tree.state import TreeState

__all__ = ["SWAP_CHECKS", "best_matrix_swap", "best_sampled_swap", "swap_deltas"]

SWAP_CHECKS = 20  # improving swaps checked against the limits per pass, best first


def best_matrix_swap(state: TreeState, mats: tuple) -> TreeState | None:
    """The tree after the best improving feasible parent swap, every pair evaluated at once; None if there is none.

    Swapping the parents ``p_a``, ``p_b`` of ``a`` and ``b`` (neither above the other)
    changes the traffic by ``delta[a, p_b] + delta[b, p_a] + 2 S(X_a, X_b) d(p_a, p_b)``:
    each subtree's move as if the other stayed, plus the pair's own traffic, whose
    distance the two single moves count as shrinking by ``d(p_a, p_b)`` each while it
    stays the same (``d`` the tree distance; checked against full evaluations in
    ``tests/test_local.py``).  So a pass is ``O(n^2)`` on the matrices of
    :meth:`~milp_topo.core.tree.state.TreeState.move_delta_matrix`; the best
    ``SWAP_CHECKS`` improving swaps are checked against the limits with a full
    :class:`TreeState`, best first.  (It replaced a seeded sample of
    ``max_swap_pairs`` full evaluations: 2000 of the 500 000 pairs at n = 1000, 20 s.)
    """
    w = swap_deltas(state, mats)
    tol = SEARCH_RTOL * state.cost
    flat = np.flatnonzero(w < -tol)
    if len(flat) == 0:
        return None
    flat = flat[np.argsort(w.ravel()[flat], kind="stable")[:SWAP_CHECKS]]
    for a, b in zip(*np.unravel_index(flat, w.shape), strict=True):
        trial = state.parent.copy()
        trial[a], trial[b] = state.parent[b], state.parent[a]
        cand = TreeState(state.instance, trial, initial_parent=state.initial_parent)
        if cand.feasible and cand.cost < state.cost - tol:
            return cand
    return None


def swap_deltas(state: TreeState, mats: tuple) -> np.ndarray:
    """``w[a, b]`` (``a < b``): the traffic's change if ``a`` and ``b`` swap parents; ``inf`` where they may not."""
    delta, A, common = mats
    n = len(state.parent)
    root = state.root
    p = np.where(state.parent >= 0, state.parent, root)
    depth = state.depth.astype(float)
    d_parents = depth[p][:, None] + depth[p][None, :] - 2.0 * common[np.ix_(p, p)]
    to_other = delta[:, p]  # [a, b]: a's subtree below b's parent
    w = to_other + to_other.T + 2.0 * A * d_parents
    z = state.z
    bad = z | z.T | (p[:, None] == p[None, :])
    bad[root] = True
    bad[:, root] = True
    w[bad] = np.inf
    w[np.tril_indices(n)] = np.inf  # each pair once
    return w


def best_sampled_swap(
    state: TreeState, rng: np.random.Generator, max_pairs: int, deadline: Deadline
) -> tuple[bool, bool]:
    """Apply the best improving feasible parent swap (in place).

    Returns (whether a swap was made, whether the deadline cut the pass short);
    a pass the deadline interrupts still applies the best swap found so far.
    """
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
    best_cost, best_tree = state.cost - SEARCH_RTOL * state.cost, None
    late = False
    for a, b in pairs:
        if deadline.expired():
            late = True
            break
        trial = state.parent.copy()
        trial[a], trial[b] = state.parent[b], state.parent[a]
        cand = TreeState(state.instance, trial, initial_parent=state.initial_parent)
        if cand.cost < best_cost and cand.feasible:
            best_cost, best_tree = cand.cost, trial
    if best_tree is None:
        return False, late
    state.parent[:] = best_tree
    return True, late
