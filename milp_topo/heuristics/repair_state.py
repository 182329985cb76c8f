"""The repair's tree state after one subtree move, updated instead of rebuilt.

Every step of :func:`milp_topo.heuristics.repair.repair` hangs one subtree ``X``
(of ``v``) below another node ``u`` and goes on from the new tree.  Building a
:class:`~milp_topo.core.tree.state.TreeState` from scratch costs Python loops over
every node (child lists, breadth-first order, depths, Algorithm 1) and the
``O(n^2)`` ancestor matrix; a Pareto sweep at n = 200 made some 5000 such steps.
:func:`moved_state` makes the same state from the old one:

- only ``X``'s nodes change ancestors, so only they change depth (all by
  ``d(u) + 1 - d(v)``), non-moving flag, anchor and movement (eq. 5 reads a
  node's anchor and depth), and only the columns ``X`` of the ancestor matrix
  change: ``X`` leaves the rows of ``p``'s ancestors-or-self (``p`` the old
  parent) and joins those of ``u``'s (neither set changes: ``p`` and ``u`` are
  outside ``X``);
- the child lists change at ``p`` and ``u`` only (kept in increasing index order,
  as :func:`~milp_topo.core.tree.parent_array.children_lists` gives them), and
  the breadth-first order is then made from them as ``TreeState`` makes it.

Every field is the one ``TreeState(instance, parent, initial_parent=...)`` gives
(tested field by field in ``tests/test_repair_state.py``); the lazily computed
ones that the move would change (edge traffic, cost, degrees) are left to be
computed again.  Hand-written: no tree library keeps these section-3 facts.
"""

from __future__ import annotations

import bisect

import numpy as np

from ..core.tree.parent_array import bfs_order
from ..core.tree.state import TreeState, anchor_step, movements

__all__ = ["moved_state"]


def moved_state(state: TreeState, v: int, u: int) -> TreeState:
    """The state of ``state``'s tree with ``v``'s subtree hung below ``u`` (``state`` is left as it is).

    Parameters
    ----------
    state : TreeState
    v : int
        A node other than the root.
    u : int
        The new parent: not in ``v``'s subtree, not ``v``'s parent now.

    Returns
    -------
    TreeState
        Equal, field by field, to ``TreeState(state.instance, parent,
        initial_parent=state.initial_parent)`` for the moved ``parent``.
    """
    p = int(state.parent[v])
    if p < 0 or u == p or state.z[v, u]:
        raise ValueError(f"no subtree move: node {v} below {u} (its parent is {p})")
    z_old = state.z
    inside = z_old[v]
    X = np.flatnonzero(inside)
    new = object.__new__(TreeState)
    new.instance = state.instance
    new.initial_parent = state.initial_parent
    new.root = state.root
    new.parent = state.parent.copy()
    new.parent[v] = u
    children = list(state.children)
    children[p] = [c for c in children[p] if c != v]
    children[u] = list(children[u])
    bisect.insort(children[u], v)
    new.children = children
    new.order = bfs_order(new.parent, children)
    new.depth = state.depth.copy()
    new.depth[X] += int(state.depth[u]) + 1 - int(state.depth[v])
    # Algorithm 1 for the subtree's nodes, parents first (their order in the new breadth-first order).
    nonmoving, anchor = state.nonmoving.copy(), state.anchor.copy()
    parent = new.parent
    pi = state.initial_parent
    in_x = inside.tolist()
    for b in new.order:
        if in_x[b]:
            anchor_step(nonmoving, anchor, pi, b, int(parent[b]))
    new.nonmoving, new.anchor = nonmoving, anchor
    new.movement = movements(state.instance.gi_distances, anchor, new.depth)
    z = z_old.copy()
    z[np.ix_(z_old[:, p], inside)] = False
    z[np.ix_(z_old[:, u], inside)] = True
    new.z = z  # the cached property's slot (functools.cached_property reads the instance dict)
    return new
