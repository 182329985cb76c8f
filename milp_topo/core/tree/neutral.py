"""The cost-neutral pass: put back every move that gains nothing.

A method may return a final tree ``Gf`` that moves robots for no gain in traffic
(the MILP, say, picks one of several optimal trees at random).  Every hop costs
energy, so :func:`undo_neutral_moves` puts moves back wherever that changes
neither the traffic (relative :data:`~milp_topo.core.tolerances.SAME_TRAFFIC_RTOL`) nor feasibility.

**Undoing a move.**  A node ``v`` moves when its ``Gf`` parent differs from its
``Gi`` parent ``pi(v)``, or when a ``Gf`` ancestor moves (``PROBLEM.md`` section 3).
The moves a tree makes are thus the nodes ``C = {v : Gf(v) != pi(v)}``; the
others only ride along with a moved ancestor.  Undoing the moves of a set
``U`` of them gives the tree with parent ``pi(u)`` for ``u`` in ``U`` and
``Gf(u)`` for everyone else, when that is a tree.  Undoing one node ``v`` puts its
whole ``Gf`` subtree back below ``pi(v)`` (a subtree move); undoing the changed
nodes of ``v``'s ``Gi`` subtree restores that subtree as it was (in the paper
example with degree limit 2, the MILP swaps D and E below B: putting back D
alone breaks B's degree limit, E alone makes a cycle, both together give ``Gi``).

**The pass.**  An undo is taken when the tree it gives is feasible, has the same
traffic as the tree handed in (relative :data:`~milp_topo.core.tolerances.SAME_TRAFFIC_RTOL` of its cost, never of
the current one, so that no drift accumulates) and strictly fewer total hops
``sum m(v)`` (eq. 5).  When ``C`` is small (:func:`exhaustive_fits`), every subset
``U`` of ``C`` is tried and the neutral one with the fewest hops is kept: the
result then has the fewest hops of all trees of the same traffic reachable by
undoing moves.  Otherwise the pass repeats, until none applies, the best of these
undos: each node of ``C`` alone, the changed nodes of each moving node's ``Gi``
subtree, and of its ``Gf`` subtree when they are few; all of ``C`` (which gives
``Gi``) is tried first.  Either way
the result is re-checked by the one evaluator.  The exact answer over *all* trees
of optimal traffic is the second MILP stage,
:func:`milp_topo.exact.milp.fewest_hops.fewest_hops`.

References
----------
.. [1] ``PROBLEM.md`` section 3 (moving nodes, eq. 5) and section 10 ("moves that
   gain nothing").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import InstanceError, SolverBug
from ..contract.result import NEVER, Deadline
from ..instance.instance import Instance
from ..tolerances import FILTER_RTOL, SAME_TRAFFIC_RTOL
from .cost import traffic
from .evaluate import Evaluation, check_parent_array, evaluate
from .parent_array import ancestor_matrix, depths, is_rooted_tree, preorder
from .state import TreeState

__all__ = ["undo_neutral_moves", "neutral_pass", "exhaustive_fits", "changed_nodes", "PreorderTree"]

# Every subset of the changed nodes is tried when 2^|C| * n^2 (about the work of pricing
# them all) is at most this, and |C| at most _EXHAUSTIVE_MAX_CHANGED.
_EXHAUSTIVE_WORK = 1_000_000
_EXHAUSTIVE_MAX_CHANGED = 12

# A group of at most this many undos is priced as subtree moves one after another (two
# breadth-first searches each); a larger one by building its tree (O(n^2) for the traffic).
_SMALL_GROUP = 4


def changed_nodes(parent: np.ndarray, initial_parent: np.ndarray) -> list[int]:
    """The nodes whose ``Gf`` parent differs from their ``Gi`` parent (the moves a tree makes).

    Examples
    --------
    >>> changed_nodes(np.array([-1, 0, 0, 2]), np.array([-1, 0, 1, 2]))
    [2]
    """
    return [int(v) for v in np.flatnonzero(np.asarray(parent) != np.asarray(initial_parent))]


def exhaustive_fits(n: int, changed: int) -> bool:
    """True when every subset of ``changed`` moves can be tried (about ``2^changed * n^2`` work).

    Examples
    --------
    >>> exhaustive_fits(7, 6), exhaustive_fits(1000, 6)
    (True, False)
    """
    return changed <= _EXHAUSTIVE_MAX_CHANGED and (1 << changed) * n * n <= _EXHAUSTIVE_WORK


def undo_neutral_moves(
    instance: Instance, parent: np.ndarray, root: int, *, deadline: Deadline = NEVER
) -> tuple[np.ndarray, dict[str, Any]]:
    """Put back every move that changes neither the traffic nor feasibility.

    Parameters
    ----------
    instance : Instance
    parent : numpy.ndarray
        The final tree ``Gf``: a parent array of node indices rooted at ``root``.
    root : int
        The root's index.
    deadline : Deadline, optional
        When it passes, the pass stops with the undos taken so far (each of
        which was checked); ``info["stopped"]`` then says so.

    Returns
    -------
    parent : numpy.ndarray
        The tree after the pass (a new array: a copy of ``Gf`` if no undo applies).
    info : dict
        ``hops_before`` and ``hops_after`` (total hops), ``undone`` (the ids of
        the nodes put back below their ``Gi`` parent), ``search``
        (``"exhaustive"``: the fewest hops over every set of undos;
        ``"local"``: until none of the structured undos applies; ``"initial"``: the initial
        tree, when it is feasible and of the same traffic; ``"none"``: the tree moves
        nobody, or it is infeasible and is returned as it is), and ``stopped``
        when the deadline cut the pass short.

    Raises
    ------
    InstanceError
        If ``parent`` is not a parent array of the instance rooted at ``root``.
    SolverBug
        If the evaluator contradicts the pass (its tree costs more, breaks a
        limit or moves more).

    Examples
    --------
    The paper example with degree limit 2: D and E swapped below B (2 hops, the
    initial tree's traffic) go back.

    >>> from milp_topo.core.instance.instance import read_instance
    >>> inst = read_instance("instances/paper_example.json").with_limits(default_max_degree=2)
    >>> swapped = np.array([-1, 0, 0, 4, 1, 2])          # A B C D E F: D below E, E below B
    >>> tree, info = undo_neutral_moves(inst, swapped, 0)
    >>> tree.tolist(), info["hops_before"], info["hops_after"], info["undone"]
    ([-1, 0, 0, 1, 3, 2], 2, 0, ['D', 'E'])
    """
    kept, info, _ = neutral_pass(instance, parent, root, deadline=deadline)
    return kept, info


def neutral_pass(
    instance: Instance,
    parent: np.ndarray,
    root: int,
    *,
    deadline: Deadline = NEVER,
    evaluation: Evaluation | None = None,
) -> tuple[np.ndarray, dict[str, Any], Evaluation | None]:
    """:func:`undo_neutral_moves`, with the evaluator's check of the result returned too.

    Parameters
    ----------
    instance, parent, root, deadline
        As for :func:`undo_neutral_moves`.
    evaluation : Evaluation, optional
        The evaluator's evaluation of ``parent`` (at ``root``), when the caller
        has one: its traffic is then the reference (the same float the pass
        would compute, ``TreeState(instance, parent).cost``), not summed again.

    Returns
    -------
    parent : numpy.ndarray
        As for :func:`undo_neutral_moves`.
    info : dict
        As for :func:`undo_neutral_moves`.
    checked : Evaluation or None
        The evaluator's evaluation of the returned tree when the pass changed
        it (the check it made), else ``None``: the tree is ``parent`` itself.
    """
    p0 = check_parent_array(np.asarray(parent), instance.n)
    if not (0 <= root < instance.n) or p0[root] != -1 or not is_rooted_tree(p0):
        raise InstanceError("<tree>", "parent", f"not a tree rooted at node index {root}")
    if evaluation is not None and (evaluation.root_index != root or not np.array_equal(evaluation.parent, p0)):
        raise ValueError("the evaluation given is not of this tree")
    pi = instance.initial_parent(root)
    start = TreeState(instance, p0, initial_parent=pi)
    info: dict[str, Any] = {"hops_before": start.total_hops, "hops_after": start.total_hops, "undone": []}
    changed = changed_nodes(p0, pi)
    if not changed or not start.feasible:
        info["search"] = "none"
        return p0.copy(), info, None
    if evaluation is not None:
        start.cost = evaluation.cost  # the float the cached property would compute: the same sum on the same tree
    ref = start.cost
    tol = SAME_TRAFFIC_RTOL * abs(ref)
    if _initial_tree_fits(instance, root, pi, ref, tol):
        best = pi  # every move goes back: nothing can move fewer than 0 hops
        info["search"] = "initial"
    elif exhaustive_fits(instance.n, len(changed)):
        info["search"] = "exhaustive"
        best = _best_subset(instance, p0, pi, changed, start.total_hops, ref, tol, deadline, info)
    else:
        info["search"] = "local"
        best = _local(instance, p0, pi, start, ref, tol, deadline, info)
    if np.array_equal(best, p0):
        return p0.copy(), info, None  # nothing undone: the tree handed in, as it was checked
    ev = evaluate(instance, best)
    if not ev.feasible or abs(ev.cost - ref) > tol or ev.total_hops > start.total_hops:
        raise SolverBug(
            f"the cost-neutral pass gave a tree of traffic {ev.cost!r} (was {ref!r}), "
            f"{ev.total_hops} hops (was {start.total_hops}), feasible {ev.feasible}"
        )
    info["hops_after"] = ev.total_hops
    info["undone"] = [instance.nodes[v] for v in changed if best[v] != p0[v]]
    return best, info, ev


def _initial_tree_fits(instance: Instance, root: int, pi: np.ndarray, ref: float, tol: float) -> bool:
    """``Gi`` meets every limit and has the traffic ``ref`` (within ``tol``).

    The same answer as :func:`evaluate` of ``Gi`` (its feasibility is
    :class:`TreeState`'s; its traffic the evaluator's ``T(Gi)``, kept on the
    instance's memo by the evaluator, the same float: ``traffic`` sums the same
    edge flows as ``TreeState.cost``), without the evaluator's labels: a Pareto
    sweep asked this of the same ``Gi`` at every point.
    """
    memo = instance.memo.initial_cost  # filled as the evaluator fills it (evaluate.py, _initial_cost)
    if root not in memo:
        memo[root] = traffic(instance, pi)
    return abs(memo[root] - ref) <= tol and TreeState(instance, pi, initial_parent=pi).feasible


def _undo(parent: np.ndarray, pi: np.ndarray, nodes: Any) -> np.ndarray | None:
    """``parent`` with ``nodes`` put back below their ``Gi`` parents, or ``None`` if that is no tree."""
    out = parent.copy()
    idx = np.fromiter(nodes, dtype=np.int64)
    out[idx] = pi[idx]
    return out if is_rooted_tree(out) else None


def _best_subset(
    instance: Instance,
    p0: np.ndarray,
    pi: np.ndarray,
    changed: list[int],
    hops0: int,
    ref: float,
    tol: float,
    deadline: Deadline,
    info: dict[str, Any],
) -> np.ndarray:
    """The neutral feasible tree of fewest hops over every set of undos (``p0`` if none has fewer)."""
    k = len(changed)
    found: list[tuple[int, int, TreeState]] = []
    for mask in range(1, 1 << k):
        if mask & 63 == 0 and deadline.expired():
            info["stopped"] = "time_limit"
            break
        tree = _undo(p0, pi, (changed[i] for i in range(k) if mask >> i & 1))
        if tree is None:
            continue
        state = TreeState(instance, tree, initial_parent=pi)
        if state.total_hops < hops0 and state.feasible:
            found.append((state.total_hops, mask, state))
    found.sort(key=lambda item: (item[0], item[1]))
    for _, _, state in found:
        if abs(state.cost - ref) <= tol:
            return state.parent
    return p0.copy()


def _local(
    instance: Instance,
    p0: np.ndarray,
    pi: np.ndarray,
    start: TreeState,
    ref: float,
    tol: float,
    deadline: Deadline,
    info: dict[str, Any],
) -> np.ndarray:
    """Take neutral undos among the structured ones, fewest hops first, until none applies.

    Each round prices every candidate on the current tree, then takes the
    neutral ones in order of hops, each re-checked in full on the tree the
    previous ones left (so one round can take many independent undos).
    """
    state = start
    rounds = 0
    zi = ancestor_matrix(pi)  # zi[v, b]: b lies in v's Gi subtree
    while not deadline.expired():
        taken = False
        for group in _neutral_undos(instance, state, pi, zi, ref, deadline):
            tree = _undo(state.parent, pi, group)
            if tree is None:
                continue
            after = TreeState(instance, tree, initial_parent=pi)
            if after.total_hops < state.total_hops and after.feasible and abs(after.cost - ref) <= tol:
                state, taken = after, True
        if not taken:
            break
        rounds += 1
    if deadline.expired():
        info["stopped"] = "time_limit"
    info["rounds"] = rounds
    return state.parent


def _neutral_undos(
    instance: Instance,
    state: TreeState,
    pi: np.ndarray,
    zi: np.ndarray,
    ref: float,
    deadline: Deadline,
) -> list[tuple[int, ...]]:
    """The undos whose traffic is near ``ref`` on the current tree, fewest hops first.

    Priced without building their trees: a single node's hops with
    :meth:`TreeState.hang` and limits with :meth:`TreeState.feasible_after_move`;
    every traffic change from distances (:func:`_move_delta`, or
    :func:`_group_delta` for a small group, one subtree move after another).
    A larger group's tree is built.  The caller re-checks each in full.
    """
    parent = state.parent
    total = state.total_hops
    changed = changed_nodes(parent, pi)
    z = state.z
    S = instance.sym_flows
    near = FILTER_RTOL * max(abs(ref), abs(state.cost))
    lca = _LcaDepths(state)
    found: list[tuple[int, tuple[int, ...]]] = []
    for v in changed:
        u = int(pi[v])
        if u < 0 or z[v, u] or not state.feasible_after_move(v, u):
            continue
        after = total - int(state.movement[z[v]].sum()) + int(state.hang(v, u))
        if after < total and abs(state.cost + _move_delta(state, lca, S, v, u) - ref) <= near:
            found.append((after, (v,)))
    in_changed = np.zeros(len(parent), dtype=bool)
    in_changed[changed] = True
    # (Undoing all of C gives Gi, which the caller has checked.)  A Gf subtree's group is
    # kept only when small: a large one is mostly the Gi groups' nodes again.
    groups: set[tuple[int, ...]] = set()
    for v in np.flatnonzero(~state.nonmoving):
        for members, most in ((zi[v] & in_changed, len(changed) - 1), (z[v] & in_changed, _SMALL_GROUP)):
            group = tuple(int(x) for x in np.flatnonzero(members))
            if 1 < len(group) <= most:
                groups.add(group)
    base = PreorderTree(parent) if groups else None
    for group in sorted(groups, key=lambda g: (len(g), g)):
        if deadline.expired():
            break
        if len(group) <= _SMALL_GROUP:
            delta = _group_delta(parent, pi, group, S, base)
            if delta is None or abs(state.cost + delta - ref) > near:
                continue
        tree = _undo(parent, pi, group)
        if tree is None:
            continue
        if len(group) > _SMALL_GROUP and not _may_be_near(tree, S, ref, near):
            continue  # its traffic is provably not near ref: the check below would fail
        after = TreeState(instance, tree, initial_parent=pi)
        if after.total_hops < total and after.feasible and abs(after.cost - ref) <= near:
            found.append((after.total_hops, group))
    found.sort()
    return [group for after, group in found if after < total]


def _may_be_near(parent: np.ndarray, S: np.ndarray, ref: float, near: float) -> bool:
    """False only if the tree's traffic (:attr:`TreeState.cost`) is surely more than ``near`` from ``ref``.

    The traffic in edge form, ``sum_v S(sub(v), V - sub(v))``, with every subtree
    a run ``[i, e)`` of the preorder: on ``P = S`` in preorder and its 2-D prefix
    sums ``C``, a cut is ``(C[e, n] - C[i, n]) - (C[e, e] - C[i, e] - C[e, i] + C[i, i])``,
    so the whole tree costs ``O(n^2)`` whole-array steps and one preorder, with no
    Python loop over the nodes (a sweep at n = 200 asks some 600 such trees, nearly
    all far from ``ref``).  Rounding: every prefix sum adds at most ``2n``
    non-negative terms, so each is within ``2 n eps C[n, n]`` of its value; a cut
    combines six with five subtractions, so it is within ``(12 n + 5) eps C[n, n]``,
    and the ``n - 1`` cuts' sum within ``(12 n^2 + 6 n) eps C[n, n]``;
    :attr:`TreeState.cost` (non-negative row sums, then ``n`` edges) is within
    ``3 n eps T`` of the same value, and ``T <= (n - 1) C[n, n] / 2`` (no distance
    exceeds ``n - 1``).  So the two differ by less than ``20 n^2 eps C[n, n]``, and a
    margin of ``32 n^2 eps C[n, n]`` covers it.
    """
    n = len(parent)
    order, first, end = preorder(parent)
    C = np.zeros((n + 1, n + 1))
    np.cumsum(S[np.ix_(order, order)], axis=0, out=C[1:, 1:])
    np.cumsum(C[1:, 1:], axis=1, out=C[1:, 1:])
    below = parent >= 0
    i, e = first[below], end[below]
    cuts = (C[e, n] - C[i, n]) - (C[e, e] - C[i, e] - C[e, i] + C[i, i])
    traffic = float(cuts.sum())
    margin = 32.0 * n * n * np.finfo(float).eps * float(C[n, n])
    return abs(traffic - ref) <= near + margin


class _LcaDepths:
    """Hop distances from single nodes to every node of one tree, by common ancestors."""

    def __init__(self, state: TreeState) -> None:
        self.z = state.z
        self.depth = state.depth
        self.cache: dict[int, np.ndarray] = {}

    def distances(self, u: int) -> np.ndarray:
        """Hop distance from ``u`` to every node."""
        if u not in self.cache:
            ancestors = np.flatnonzero(self.z[:, u])
            lca = (self.z[ancestors] * self.depth[ancestors][:, None]).max(axis=0)
            self.cache[u] = self.depth[u] + self.depth - 2 * lca
        return self.cache[u]


def _move_delta(state: TreeState, lca: _LcaDepths, S: np.ndarray, v: int, u: int) -> float:
    """Traffic change when ``v``'s subtree ``X`` is hung below ``u`` (outside ``X``).

    Paths between two nodes outside ``X`` do not enter ``X``, and a path from
    ``x`` in ``X`` to ``y`` outside leaves through ``v``'s parent ``p``, so only
    ``d(p, y)`` becomes ``d(u, y)``: ``sum_{y not in X} S(X, y) (d(u, y) - d(p, y))``.
    """
    inside = state.z[v]
    outside = ~inside
    sx = S[inside].sum(axis=0)[outside]
    p = int(state.parent[v])
    return float(sx @ (lca.distances(u)[outside] - lca.distances(p)[outside]))


def _group_delta(
    parent: np.ndarray, pi: np.ndarray, group: tuple[int, ...], S: np.ndarray, base: PreorderTree | None = None
) -> float | None:
    """Traffic change of putting back ``group``, as subtree moves one after another (``None``: no order works).

    Each step is :func:`_move_delta`'s formula on the tree the steps before left,
    with the subtree and the distances from the tree kept in preorder
    (:class:`PreorderTree`, ``base``: ``parent``'s, built once per round).  The
    same numbers as the breadth-first searches it replaced (integer distances,
    then the same float products in the same order; tested against them in
    ``tests/test_neutral_group.py``), without a Python loop over the nodes.
    """
    tree = (PreorderTree(parent) if base is None else base).copy()
    todo = list(group)
    delta = 0.0
    while todo:
        progress = False
        for v in list(todo):
            u, p = int(pi[v]), int(tree.parent[v])
            if tree.contains(v, u):
                continue
            inside = tree.inside(v)
            outside = ~inside
            sx = S[inside].sum(axis=0)[outside]
            delta += float(sx @ (tree.distances(u)[outside] - tree.distances(p)[outside]))
            todo.remove(v)
            if todo:  # the last move's tree is never read
                tree.move(v, u)
            progress = True
        if not progress:
            return None
    return delta


class PreorderTree:
    """A rooted tree kept in depth-first preorder, for subtree moves one after another.

    A subtree is a contiguous run of the preorder (:func:`~milp_topo.core.tree.parent_array.preorder`),
    so its members, and the depth of every node's lowest common ancestor with a
    source (the source's root path marks nested runs), are numpy slices: no Python
    loop over the nodes, only over one root path.  Hanging a subtree below another
    node moves its run right after that node's position.
    """

    def __init__(self, parent: np.ndarray) -> None:
        self.parent = np.array(parent, dtype=np.int64)
        self.order, self.first, end = preorder(self.parent)
        self.size = end - self.first
        self.depth = depths(self.parent)
        # Distances from sources asked while the tree is unchanged (read-only arrays), shared
        # with copies until they move: a round's groups start from one tree and ask it about
        # the same nodes again and again.
        self.known: dict[int, np.ndarray] = {}

    def copy(self) -> PreorderTree:
        out = object.__new__(PreorderTree)
        out.parent, out.order, out.first = self.parent.copy(), self.order.copy(), self.first.copy()
        out.size, out.depth = self.size.copy(), self.depth.copy()
        out.known = self.known  # the same tree: the same distances, until one of them moves
        return out

    def contains(self, v: int, b: int) -> bool:
        """``b`` is in ``v``'s subtree."""
        return bool(self.first[v] <= self.first[b] < self.first[v] + self.size[v])

    def inside(self, v: int) -> np.ndarray:
        """The membership mask of ``v``'s subtree."""
        mask = np.zeros(len(self.parent), dtype=bool)
        mask[self.order[self.first[v] : self.first[v] + self.size[v]]] = True
        return mask

    def _root_path(self, v: int) -> list[int]:
        path = []
        while v >= 0:
            path.append(v)
            v = int(self.parent[v])
        return path

    def distances(self, src: int) -> np.ndarray:
        """Hop distance from ``src`` to every node (``int64``, read-only): ``d(src) + d(w) - 2 d(lca)``."""
        out = self.known.get(src)
        if out is None:
            lca = np.zeros(len(self.parent), dtype=np.int64)  # by preorder position
            for a in reversed(self._root_path(src)):  # outermost run first, the deepest ancestor last
                lca[self.first[a] : self.first[a] + self.size[a]] = self.depth[a]
            out = self.depth[src] + self.depth - 2 * lca[self.first]
            out.setflags(write=False)
            self.known[src] = out
        return out

    def move(self, v: int, u: int) -> None:
        """Hang ``v``'s subtree below ``u`` (not inside it)."""
        self.known = {}  # a new tree (the copies it shared distances with keep theirs)
        lo, k = int(self.first[v]), int(self.size[v])
        block = self.order[lo : lo + k]
        rest = np.concatenate((self.order[:lo], self.order[lo + k :]))
        at = int(self.first[u]) + 1 - (k if self.first[u] > lo else 0)
        self.order = np.concatenate((rest[:at], block, rest[at:]))
        self.depth[block] += self.depth[u] + 1 - self.depth[v]
        self.size[self._root_path(int(self.parent[v]))] -= k
        self.size[self._root_path(u)] += k
        self.parent[v] = u
        self.first[self.order] = np.arange(len(self.order))
