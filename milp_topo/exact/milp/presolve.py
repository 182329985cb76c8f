"""Reductions implied by the budgets, shared by the exact methods.

Everything here is a *sound* consequence of ``PROBLEM.md`` sections 3-4 and 9: a
node forced to stay, an anchor or parent that no feasible tree can use, an
ancestor relation that cannot occur.  Removing them never removes a feasible
tree, so the optimum is unchanged (the tests check this against enumeration).

Every reduction rests on the per-node budgets and the team budget alone, never on
the initial tree being feasible: with degree limits ``Gi`` itself may break a
limit.  Degree limits only add the fixed part of each node's degree
(:attr:`Reductions.fixed_degree`) and, when that part alone breaks a limit, a
proof that no tree exists (:attr:`Reductions.infeasible`).

References
----------
.. [1] ``PROBLEM.md`` section 4, facts 4 and 5, section 9; Navaravong et al., eq. 5, eq. 7.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ...core.contract.result import NEVER, Deadline
from ...core.instance.instance import Instance
from ...core.tree.parent_array import ancestor_matrix, bfs_order, children_lists
from ...errors import OptionError

__all__ = ["Reductions", "candidate_parents", "reduce"]


@dataclass(frozen=True, eq=False)
class Reductions:
    """Candidate sets for one instance and root.

    Attributes
    ----------
    root : int
    initial_parent : numpy.ndarray
        ``Gi`` rooted at :attr:`root`.
    forced : numpy.ndarray of bool
        Nodes that are non-moving in every feasible tree (the root, budget-0
        nodes, nodes with a descendant too weak to follow them, and the ``Gi``
        ancestors of all of these).
    anchors : dict of int to list of int
        For each movable node ``v``: the nodes that can be its anchor (not in
        ``v``'s ``Gi`` subtree, within ``h(v) + 1`` hops of ``v`` in ``Gi``).
    level_cap : dict of tuple to int
        ``L(v, w) = h(v) + 2 - d_Gi(v, w)`` per pair ``(v, w)``: the deepest ``v``
        may sit below anchor ``w`` (eq. 5).
    parents : list of list of int
        Candidate ``Gf`` parents of each non-root node.
    ancestors : list of set of int
        Candidate proper ``Gf`` ancestors of each node, root excluded.
    stats : dict
        How many nodes, anchors and arcs each reduction removed (see
        :func:`reduce`).
    moving_parents : list of list of int
        For a movable ``v``: the movable candidate parents ``u`` that may be
        ``v``'s parent *while moving themselves* (they share a candidate anchor
        ``w`` with ``L(v, w) >= 2``).  Any other candidate parent is the parent
        of ``v`` only while it stays.
    moving_ancestors : list of set of int
        For a movable ``v``: the nodes that may be a *moving* proper ancestor of
        ``v`` (closure of :attr:`moving_parents`, kept only when they share a
        candidate anchor with ``v`` deep enough for ``v`` to sit below them).
    fixed_degree : numpy.ndarray of int
        The part of each node's ``Gf`` degree every candidate tree has: its
        parent arc (unless it is the root) and the arcs from its forced
        children, which keep their ``Gi`` parent.
    infeasible : str, optional
        Why no tree meets the limits, when the reductions alone prove it (a
        fixed degree above its limit); ``None`` otherwise.
    """

    root: int
    initial_parent: np.ndarray
    forced: np.ndarray
    anchors: dict[int, list[int]]
    level_cap: dict[tuple[int, int], int]
    parents: list[list[int]]
    ancestors: list[set[int]]
    stats: dict[str, int] = field(default_factory=dict)
    moving_parents: list[list[int]] = field(default_factory=list)
    moving_ancestors: list[set[int]] = field(default_factory=list)
    fixed_degree: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    infeasible: str | None = None

    @property
    def movable(self) -> list[int]:
        """Nodes that some feasible tree may move."""
        return [v for v in range(len(self.forced)) if not self.forced[v]]


def reduce(
    instance: Instance,
    root: int,
    *,
    enabled: bool = True,
    fixed_parents: Mapping[int, int] | None = None,
    deadline: Deadline = NEVER,
) -> Reductions:
    """Compute the candidate sets for ``instance`` rooted at index ``root``.

    With ``enabled=False`` only the root is forced and every structurally
    possible anchor and parent is kept (the unreduced model, for comparison).
    ``fixed_parents`` (node index -> parent index) restricts the problem: each
    such node keeps that ``Gf`` parent, and the forced set, anchors and every
    relation derived from them shrink accordingly (see ``_restrict``; used
    by the large-neighbourhood search to re-solve a neighbourhood).

    With a team budget ``H`` (``instance.max_total_hops``) two more reductions
    apply: no node moves more than ``H`` hops, so ``min(h(v), H)`` replaces
    ``h(v)``; and a node ``v`` whose move would cost the team more than ``H`` is
    forced to stay.  If ``v`` moves it moves at least one hop (it cannot keep
    its ``Gi`` parent as a non-moving parent) and each ``Gi`` descendant ``c``
    at least ``d_Gi(c, v)`` hops (fact 5), so the team moves at least
    ``1 + sum_c d_Gi(c, v)``.

    The candidate parent sets cost up to ``O(n^3)`` (minutes at n = 2000): the
    loops check ``deadline`` and raise :class:`~milp_topo.core.contract.result.TimeUp`
    once it passes.

    The sets :func:`~milp_topo.exact.milp.prune.prune` shrinks further, given an
    incumbent's cost, are these (anchors, level caps, forced nodes), and the
    parent and ancestor sets follow from them by the same rules
    (:func:`candidate_parents`).
    """
    check = deadline.check
    n = instance.n
    pi = instance.initial_parent(root)
    h = instance.budget_caps()
    team = instance.max_total_hops
    if enabled and team is not None:
        h = np.minimum(h, team)
    dist = instance.gi_distances
    children = children_lists(pi)
    order = bfs_order(pi, children)
    zi = ancestor_matrix(pi, order)  # zi[w, v]: w is a Gi ancestor-or-self of v

    forced = np.zeros(n, dtype=bool)
    forced[root] = True
    by_team = 0
    if enabled:
        forced |= h == 0
        # Fact 5: if v moves, every Gi descendant c moves >= d_Gi(c, v) hops.
        for v in range(n):
            desc = np.flatnonzero(zi[v])
            if np.any(h[desc] < dist[desc, v]):
                forced[v] = True
            elif team is not None and not forced[v] and 1 + int(dist[desc, v].sum()) > team:
                forced[v] = True
                by_team += 1
        for v in reversed(order):  # close under Gi ancestors
            if forced[v] and pi[v] >= 0:
                forced[pi[v]] = True

    anchors: dict[int, list[int]] = {}
    level_cap: dict[tuple[int, int], int] = {}
    for v in range(n):
        check()
        if forced[v]:
            continue
        outside = ~zi[v]
        if enabled:
            cand = np.flatnonzero(outside & (dist[v] <= h[v] + 1))
        else:
            cand = np.flatnonzero(outside)
        anchors[v] = cand.tolist()
        for w in anchors[v]:
            level_cap[v, w] = int(h[v] + 2 - dist[v, w])

    if enabled:
        parents = candidate_parents(pi, forced, anchors, level_cap, check)
    else:
        parents = [
            [] if v == root else [int(pi[v])] if forced[v] else [u for u in range(n) if u != v] for v in range(n)
        ]
    if fixed_parents is not None:
        forced, anchors, level_cap, parents = _restrict(pi, order, forced, anchors, level_cap, parents, fixed_parents)

    check()
    ancestors = candidate_ancestors(n, root, parents)
    check()
    arcs = sum(len(p) for p in parents)
    n_forced = int(forced.sum()) - 1
    n_movable = int((~forced).sum())
    movable_arcs = sum(len(parents[v]) for v in range(n) if not forced[v])
    # Variables each reduction removes, against the unreduced model (the root the
    # only fixed node, every node outside v's Gi subtree a candidate anchor of v,
    # every other node a candidate parent), each counted once, in this order.
    outside = {v: int((~zi[v]).sum()) for v in range(n) if v != root}
    anchor_pairs = sum(len(a) for a in anchors.values())
    stats = {
        "forced_nonmoving": n_forced,
        "movable": n_movable,
        "parent_arcs": arcs,
        "parent_arcs_removed": (n - 1) * (n - 1) - arcs,
        "anchor_pairs": anchor_pairs,
        "removed_by_forcing": sum(n - 1 + outside[v] + 1 for v in outside if forced[v]),
        "removed_anchors_by_reach": sum(outside[v] for v in outside if not forced[v]) - anchor_pairs,
        "removed_parents_by_depth_reach": n_movable * (n - 1) - movable_arcs,
        "moving_parent_arcs": 0,
        "moving_ancestor_pairs": 0,
    }
    if team is not None:
        stats["forced_by_team_budget"] = by_team
    moving_parents, moving_ancestors = moving_relations(n, forced, anchors, level_cap, parents, check)
    stats["moving_parent_arcs"] = sum(len(p) for p in moving_parents)
    stats["moving_ancestor_pairs"] = sum(len(a) for a in moving_ancestors)
    if fixed_parents is not None:
        stats["fixed_parents"] = len(fixed_parents)
    fixed_degree, infeasible = fixed_degrees(instance, root, pi, forced)
    return Reductions(
        root,
        pi,
        forced,
        anchors,
        level_cap,
        parents,
        ancestors,
        stats,
        moving_parents,
        moving_ancestors,
        fixed_degree,
        infeasible,
    )


def candidate_parents(
    pi: np.ndarray,
    forced: np.ndarray,
    anchors: Mapping[int, list[int]],
    level_cap: Mapping[tuple[int, int], int],
    check: Callable[[], None] = lambda: None,
) -> list[list[int]]:
    """The candidate ``Gf`` parents of every node, from the forced set, the anchors and the level caps.

    A forced node keeps its ``Gi`` parent.  A movable ``v`` either stays (parent
    ``pi(v)``) or hangs directly below its anchor, or below a moving ``u`` sharing
    its anchor ``w``, deep enough for two levels (``u`` at level ``>= 1``, ``v`` one
    below: ``L(v, w) >= 2``).  So the rule is sound for any sets that contain
    every placement of the trees considered: :func:`reduce`'s (every feasible
    tree) and :func:`~milp_topo.exact.milp.prune.prune`'s (every tree within the
    incumbent's cost).
    """
    n = len(pi)
    parents: list[list[int]] = [[] for _ in range(n)]
    for v in range(n):
        check()
        if pi[v] < 0:
            continue
        if forced[v]:
            parents[v] = [int(pi[v])]
            continue
        cand = set(anchors[v])
        cand.add(int(pi[v]))
        deep = {w for w in anchors[v] if level_cap[v, w] >= 2}
        for u in anchors:
            if u != v and not forced[u] and deep.intersection(anchors[u]):
                cand.add(u)
        parents[v] = sorted(cand)
    return parents


def fixed_degrees(instance: Instance, root: int, pi: np.ndarray, forced: np.ndarray) -> tuple[np.ndarray, str | None]:
    """Each node's degree common to every candidate tree, and a reason if that alone breaks a limit."""
    fixed = (pi >= 0).astype(np.int64)  # the parent arc of every non-root node
    kept = np.flatnonzero(forced & (pi >= 0))
    np.add.at(fixed, pi[kept], 1)  # a forced child keeps its Gi parent
    caps = instance.degree_caps()
    over = np.flatnonzero(fixed > caps)
    if len(over) == 0:
        return fixed, None
    v = int(over[0])
    node = instance.nodes[v]
    what = "its parent link" if fixed[v] == 1 and v != root else f"{int(fixed[v])} links that cannot change"
    return fixed, f"no tree meets the degree limits: node {node!r} has {what} but max_degree {int(caps[v])}"


def moving_relations(
    n: int,
    forced: np.ndarray,
    anchors: dict[int, list[int]],
    level_cap: dict[tuple[int, int], int],
    parents: list[list[int]],
    check: Callable[[], None] = lambda: None,
) -> tuple[list[list[int]], list[set[int]]]:
    """Which movable nodes may be a moving parent / moving ancestor of each movable node.

    A moving parent ``u`` of ``v`` shares ``v``'s anchor ``w`` and sits at level
    ``>= 1`` below it, so ``v`` sits at level ``>= 2``: it needs a common
    candidate anchor with ``L(v, w) >= 2``.  Moving ancestors are chains of
    moving parents (one anchor for the whole chain), so the closure of that
    relation, restricted to nodes sharing such an anchor with ``v``, contains
    them all.
    """
    movable = np.flatnonzero(~forced)
    cand = np.zeros((n, n), dtype=bool)  # cand[v, w]: w is a candidate anchor of v
    deep = np.zeros((n, n), dtype=bool)  # deep[v, w]: ... with L(v, w) >= 2
    for v in movable.tolist():
        for w in anchors[v]:
            cand[v, w] = True
            deep[v, w] = level_cap[v, w] >= 2
    # Boolean products through float64 BLAS (exact: the sums are at most n); numpy's
    # integer matmul has no BLAS and took a minute at n = 2000.
    share = (deep.astype(np.float64) @ cand.T.astype(np.float64)) > 0  # share[v, u]
    np.fill_diagonal(share, False)
    share[:, forced] = False
    share[forced, :] = False
    moving_parents = [[] for _ in range(n)]
    step = np.zeros((n, n), dtype=bool)
    for v in movable.tolist():
        moving_parents[v] = [u for u in parents[v] if share[v, u]]
        step[v, moving_parents[v]] = True
    reach = step.copy()
    while True:  # transitive closure by repeated squaring
        check()
        r = reach.astype(np.float64)
        nxt = reach | ((r @ r) > 0)
        if (nxt == reach).all():
            break
        reach = nxt
    reach &= share
    moving_ancestors = [set(np.flatnonzero(reach[v]).tolist()) - {v} for v in range(n)]
    return moving_parents, moving_ancestors


def candidate_ancestors(n: int, root: int, parents: list[list[int]]) -> list[set[int]]:
    """Transitive closure of the candidate-parent relation (root and self excluded)."""
    out: list[set[int]] = []
    for v in range(n):
        seen: set[int] = set()
        stack = list(parents[v])
        while stack:
            u = stack.pop()
            if u in seen or u == root:
                continue
            seen.add(u)
            stack.extend(parents[u])
        seen.discard(v)
        out.append(seen)
    return out


def _restrict(
    pi: np.ndarray,
    order: list[int],
    forced: np.ndarray,
    anchors: dict[int, list[int]],
    level_cap: dict[tuple[int, int], int],
    parents: list[list[int]],
    fixed_parents: Mapping[int, int],
) -> tuple[np.ndarray, dict[int, list[int]], dict[tuple[int, int], int], list[list[int]]]:
    """The candidate sets of the problem in which each ``v`` of ``fixed_parents`` has parent ``fixed_parents[v]``.

    Sound consequences of the restriction, applied until nothing changes:

    - ``v`` fixed below its ``Gi`` parent ``p`` stays if ``p`` is forced to stay
      (``N`` is the *largest* set closed under the ``Gf`` parent);
    - ``v`` fixed below ``p != pi(v)``, or below ``pi(v)`` when ``pi(v)``
      certainly moves, certainly moves, so it is nobody's anchor;
    - a moving ``v`` fixed below ``p`` is anchored at ``p`` (if ``p`` stays) or
      at ``p``'s anchor, so its candidate anchors are ``{p} | anchors[p]``
      (``anchors[p]`` alone when ``p = pi(v)``: then ``p`` staying keeps ``v``);
    - a node left without a candidate anchor cannot move: it is forced to stay.

    A fixed node's candidate parents are its fixed parent, plus its ``Gi``
    parent as a *structural* arc when the two differ (both formulations define
    non-moving through the ``Gi`` arc, and read a ``Gi`` parent that is no
    candidate anchor as one that moves, so such a parent stays a candidate
    anchor unless it certainly moves);
    :func:`~.model.build_model` fixes that arc's variable to 0.  Free nodes keep the parents the refined anchors
    allow.  ``ValueError`` if the restriction admits no feasible tree.
    """
    n = len(pi)
    fixed = {int(v): int(p) for v, p in fixed_parents.items()}
    for v, p in fixed.items():
        if not (0 <= v < n and 0 <= p < n) or v == p or pi[v] < 0:
            raise OptionError("fixed_parents", f"{v} -> {p} is not an arc to a non-root node")
        if p not in parents[v]:
            raise OptionError("fixed_parents", f"no feasible tree has the arc {p} -> {v}")
    forced = forced.copy()
    anchors = {v: list(a) for v, a in anchors.items()}
    gi_order = {v: i for i, v in enumerate(order)}
    while True:
        # forced nodes spread down fixed Gi arcs
        for v in order:
            if not forced[v] and fixed.get(v) == pi[v] and forced[pi[v]]:
                forced[v] = True
        for v, p in fixed.items():
            if forced[v] and p != pi[v]:
                raise OptionError("fixed_parents", f"node {v} must stay, so it cannot have parent {p}")
        moves = np.zeros(n, dtype=bool)
        changed = True
        while changed:  # fixed chains that leave Gi certainly move
            changed = False
            for v, p in fixed.items():
                if not moves[v] and (p != pi[v] or moves[p]):
                    moves[v] = changed = True
        changed = True
        while changed:
            changed = False
            for v in sorted(anchors, key=gi_order.__getitem__):
                if forced[v]:
                    continue
                keep = [w for w in anchors[v] if not moves[w]]
                p = fixed.get(v)
                if p is not None:
                    allowed = set() if forced[p] else set(anchors.get(p, ()))
                    if p != pi[v]:
                        allowed.add(p)
                    keep = [w for w in keep if w in allowed]
                if len(keep) != len(anchors[v]):
                    anchors[v] = keep
                    changed = True
        stuck = [v for v in anchors if not forced[v] and not anchors[v]]
        if not stuck:
            break
        for v in stuck:  # it cannot move: it stays, and so does its Gi parent chain
            while v >= 0 and not forced[v]:
                if moves[v]:
                    raise OptionError("fixed_parents", f"node {v} must move but has no feasible anchor")
                forced[v] = True
                v = int(pi[v])
    anchors = {v: a for v, a in anchors.items() if not forced[v]}
    for v, a in anchors.items():
        g = int(pi[v])
        if not moves[g] and g not in a:
            a.append(g)  # both formulations read "pi(v) is no candidate anchor" as "pi(v) moves"
    level_cap = {(v, w): c for (v, w), c in level_cap.items() if v in anchors and w in anchors[v]}
    deep = {v: {w for w in a if level_cap[v, w] >= 2} for v, a in anchors.items()}
    out: list[list[int]] = []
    for v in range(n):
        if pi[v] < 0:
            out.append([])
        elif forced[v]:
            out.append([int(pi[v])])
        elif v in fixed:
            out.append(sorted({fixed[v], int(pi[v])}))
        else:
            allowed = set(anchors[v]) | {int(pi[v])}
            allowed |= {u for u in anchors if u != v and deep[v].intersection(anchors[u])}
            out.append([u for u in parents[v] if u in allowed])
    return forced, anchors, level_cap, out
