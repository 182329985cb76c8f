"""The tree knapsack of the team bound with one robot held moving: what the other robots can still save.

The team bound (:mod:`.team_budget`, ``models/team_budget.md``) bounds every tree's
saving by ``max sum_v G_v(m_v)`` over movement vectors a tree can have: the moving set
closed under ``Gi`` descendants, each descendant ``c`` of a moving ``v`` moving at least
``d_Gi(c, v)`` hops, ``sum_v m_v <= H`` (:func:`~.team_budget.tree_knapsack`, a dynamic
program over ``Gi``).  The MILP's pruning (``exact/milp/prune.py``) needs, for each
robot ``v``, a bound on what the *others* save in a tree where ``v`` moves: ``R_v(b)``,
the largest ``sum_{u != v} G_u(m_u)`` with ``sum_{u != v} m_u <= b`` over those
vectors with ``v`` moving.  The plain knapsack of the others
(:meth:`~.team_budget.TeamGains.placement_bounds`) ignores the tree rules, and is
0.1 (7%) above the tree knapsack on hotspot n = 200 (team budget 20); so it prunes
little.  :func:`others_tables` gives ``R_v`` with the tree rules, for every robot at once:

- ``v``'s strict descendants all move, each at least ``d_Gi(c, v)`` hops: their best
  is the knapsack ``K_v`` of their classes with those least hops (exact for these
  rules);
- the robots outside ``v``'s subtree form a moving set closed under descendants *in
  the tree with ``v``'s subtree deleted* (a moving ancestor of ``v`` brings ``v``'s
  subtree along; dropping that subtree from its rule only relaxes it), so their best
  is the tree knapsack ``O_v`` of ``Gi`` less ``v``'s subtree;
- ``R_v <= K_v (max,+) O_v``: every vector of the rules splits into the two parts.

``O_v`` by an outside pass: the tables ``T_u`` of the dynamic program bottom-up, then
for each ``v`` the path from ``v`` to the root, each ancestor ``p``'s table recomputed
with ``v``'s subtree deleted: the product of its other children's tables (prefix and
suffix products over its children) with the child on the path's new table, and its
move branch with the knapsack of its descendants but ``v``'s subtree (prefix and
suffix knapsacks over its descendants in preorder, where ``v``'s subtree is a range).
``O(depth)`` max-plus products per robot.

Hand-written: max-plus products of short tables and a rerooting pass over a rooted
tree, a few numpy lines each; no library of this field has them.

References
----------
.. [1] ``PROBLEM.md`` section 3 (the non-moving set is closed under ``Gi`` parents) and
   fact 5 (a descendant of a moving robot moves at least its ``Gi`` distance to it).
.. [2] ``models/team_budget.md`` section 3 (the pruning), which this sharpens.
"""

from __future__ import annotations

import functools

import numpy as np

from ..contract.result import Deadline

__all__ = ["max_plus", "add_forced_class", "others_tables", "MAX_OTHERS_WORK"]

#: The outside pass costs about ``3 robots x depth x (H + 1)`` numpy calls (0.27 s for
#: 55,000 at n = 200, team budget 20); past this many ``robots x depth x (H + 1)`` the
#: pruning keeps the plain knapsack's bound on the others (valid, weaker).
MAX_OTHERS_WORK = 400_000


def max_plus(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``out[t] = max_{k <= t} a[k] + b[t - k]``: two parts of a team sharing ``t`` hops.

    Examples
    --------
    >>> max_plus(np.array([0.0, 1.0, 1.0]), np.array([0.0, 2.0, 2.5])).tolist()
    [0.0, 2.0, 3.0]
    """
    back, ok = _shifts(len(a))
    return np.where(ok, a[:, None] + b[back], -np.inf).max(axis=0)


@functools.lru_cache(maxsize=64)
def _shifts(length: int) -> tuple[np.ndarray, np.ndarray]:
    """``back[k, t] = t - k`` (clipped at 0) and where it is ``>= 0``: the max-plus product as one array operation."""
    t = np.arange(length)
    diff = t[None, :] - t[:, None]
    return np.maximum(diff, 0), diff >= 0


def add_forced_class(best: np.ndarray, g: np.ndarray, lo: int) -> np.ndarray:
    """One more robot that must move at least ``lo`` hops: ``new[b] = max_{lo <= m} best[b - m] + g[m]``.

    Examples
    --------
    >>> add_forced_class(np.array([0.0, -np.inf, -np.inf]), np.array([0.0, 1.0, 3.0]), 1).tolist()
    [-inf, 1.0, 3.0]
    """
    top = min(len(g), len(best))
    if lo >= top:
        return np.full(len(best), -np.inf)
    back, ok = _shifts(len(best))
    gm = np.full(len(best), -np.inf)
    gm[lo:top] = g[lo:top]
    return np.where(ok, gm[:, None] + best[back], -np.inf).max(axis=0)


def _settle(*tables: np.ndarray) -> np.ndarray:
    """The table of a subtree from its branches: at least 0 (nothing moves), non-decreasing in the hops."""
    out = np.maximum.reduce(tables)
    return np.maximum.accumulate(np.maximum(out, 0.0))


def others_tables(
    pi: np.ndarray, D: np.ndarray, robots: list[int], gains: list[np.ndarray], top: int, deadline: Deadline
) -> dict[int, np.ndarray] | None:
    """``R_v[b]``, ``b = 0..top``, for every robot ``v`` that can move (module docstring).

    Parameters
    ----------
    pi : numpy.ndarray
        ``Gi`` as a parent array (one root).
    D : numpy.ndarray
        ``d_Gi``.
    robots, gains : list
        The robots that may move and their gain tables ``G_v(0..cap_v)``
        (:class:`~.team_budget.TeamGains`).
    top : int
        The largest number of hops.
    deadline : Deadline
        Checked once per robot: the robots it leaves have no entry (their placements keep
        the other bounds).

    Returns
    -------
    dict or None
        ``R_v`` per robot whose whole ``Gi`` subtree may move (a robot with a descendant
        that cannot move cannot move either: no entry); ``None`` past :data:`MAX_OTHERS_WORK`
        or when the deadline passes before the tables are built.

    Examples
    --------
    >>> pi = np.array([-1, 0, 1, 0]); D = np.array([[0, 1, 2, 1], [1, 0, 1, 2], [2, 1, 0, 3], [1, 2, 3, 0]])
    >>> gains = [np.array([0.0, 5.0]), np.array([0.0, 1.0]), np.array([0.0, 2.0])]
    >>> R = others_tables(pi, D, [1, 2, 3], gains, 2, Deadline.never())
    >>> R[1].tolist()  # with 1 moving, 2 moves too: 1 hop, 1.0; 3 may take one more, 2.0
    [-inf, 1.0, 3.0]
    >>> R[3].tolist()  # with 3 moving: 2 alone (1 hop) or 1 with 2 (2 hops)
    [0.0, 1.0, 6.0]
    """
    n = len(pi)
    index = {v: i for i, v in enumerate(robots)}
    kids: list[list[int]] = [[] for _ in range(n)]
    roots = [v for v in range(n) if pi[v] < 0]
    for v in range(n):
        if pi[v] >= 0:
            kids[int(pi[v])].append(v)
    pre: list[int] = []  # preorder: each subtree a contiguous range [pos[u], pos[u] + size[u])
    stack = list(reversed(roots))
    while stack:
        u = stack.pop()
        pre.append(u)
        stack.extend(reversed(kids[u]))
    pos = np.empty(n, dtype=np.int64)
    pos[pre] = np.arange(n)
    size = np.ones(n, dtype=np.int64)
    depth = np.zeros(n, dtype=np.int64)
    for u in pre:
        if pi[u] >= 0:
            depth[u] = depth[int(pi[u])] + 1
    for u in reversed(pre):
        if pi[u] >= 0:
            size[int(pi[u])] += size[u]
    if len(robots) * (int(depth.max()) + 2) * (top + 1) > MAX_OTHERS_WORK or deadline.expired():
        return None
    zero = np.zeros(top + 1)
    none = np.full(top + 1, -np.inf)
    none[0] = 0.0
    table: list[np.ndarray] = [zero] * n
    movable = np.zeros(n, dtype=bool)
    # K_u over u's strict descendants in preorder, each held to D(c, u): prefix and suffix knapsacks
    k_pre: dict[int, list[np.ndarray]] = {}
    k_suf: dict[int, list[np.ndarray]] = {}
    for u in reversed(pre):  # children first
        desc = pre[pos[u] + 1 : pos[u] + size[u]]
        stay = zero
        for c in kids[u]:
            stay = max_plus(stay, table[c])
        move = none
        if u in index and all(c in index for c in desc):
            movable[u] = True
            lo = [none]
            for c in desc:
                lo.append(add_forced_class(lo[-1], gains[index[c]], int(D[c, u])))
            hi = [none]
            for c in reversed(desc):
                hi.append(add_forced_class(hi[-1], gains[index[c]], int(D[c, u])))
            hi.reverse()
            k_pre[u], k_suf[u] = lo, hi
            move = add_forced_class(lo[-1], gains[index[u]], 1)
        table[u] = _settle(stay, move)
    # prefix and suffix products of every node's children's tables, for "all children but one"
    c_pre: dict[int, list[np.ndarray]] = {}
    c_suf: dict[int, list[np.ndarray]] = {}
    out: dict[int, np.ndarray] = {}
    for v in robots:
        if deadline.expired():
            break
        if not movable[v]:
            continue
        w_tab = zero  # v's subtree deleted
        x = v
        while pi[x] >= 0:
            p = int(pi[x])
            if p not in c_pre:
                a = [zero]
                for c in kids[p]:
                    a.append(max_plus(a[-1], table[c]))
                b = [zero]
                for c in reversed(kids[p]):
                    b.append(max_plus(b[-1], table[c]))
                b.reverse()
                c_pre[p], c_suf[p] = a, b
            j = kids[p].index(x)
            stay = max_plus(max_plus(c_pre[p][j], c_suf[p][j + 1]), w_tab)
            move = none
            if movable[p]:
                s = int(pos[v] - pos[p] - 1)  # v's subtree within p's descendants
                rest = max_plus(k_pre[p][s], k_suf[p][s + int(size[v])])
                move = add_forced_class(rest, gains[index[p]], 1)
            w_tab = _settle(stay, move)
            x = p
        out[v] = np.maximum.accumulate(max_plus(k_pre[v][-1], w_tab))
    return out
