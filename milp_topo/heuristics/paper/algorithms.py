"""The paper's own optimisation algorithms: moving-node selection, branch-and-bound, greedy.

These are the baselines Navaravong et al. report, implemented as ``PROBLEM.md``
section 7 reads them:

- :func:`select_moving_nodes` (Algorithm 2): the active moving set ``A_M``, the
  passive moving set ``P_M`` and the non-moving subgraph ``G'``.
- :func:`paper_branch_and_bound` (Algorithm 3): depth-first branch-and-bound over
  the permutations of ``A_M``, each node attached in turn to a node already in the
  working tree.  With the paper's bound (the default) it is **not** an exact method,
  see :func:`paper_branch_and_bound`.
- :func:`reposition_passive` (Algorithm 4): the passive moving nodes, each where its
  own movement is smallest.
- :func:`greedy_tree` (Algorithm 5): repeatedly attach the feasible (node, parent)
  pair of least aggregate traffic, with incremental cost evaluation (``O(n^3)``).

Both searches only build trees that keep ``G'`` and put ``A_M`` (then ``P_M``)
below it, a smaller space than the problem of ``PROBLEM.md`` section 4, so neither
claims optimality: methods ``greedy`` and ``paper-bnb`` report status ``feasible``
(or ``time_limit``).  During the searches a node's anchor is its nearest ``G'``
ancestor (``PROBLEM.md`` section 7); every final tree is re-evaluated by the one
evaluator (:func:`milp_topo.core.solution.finalize`), which can only lower movements.

References
----------
.. [1] Navaravong et al., Algorithms 2-5, eq. 5 (movement), eq. 7 (passive
   repositioning), eq. 8 (greedy step), eqs. 9-10 (complexity).
.. [2] ``PROBLEM.md`` section 7; ``models/paper_algorithms.md``.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...core.evaluate import traffic
from ...core.instance import Instance
from ...core.trees import bfs_order, children_lists, depths
from ...errors import OptionError

__all__ = [
    "BOUNDS",
    "MovingSets",
    "GreedyResult",
    "BranchAndBoundResult",
    "check_flow",
    "select_moving_nodes",
    "reposition_passive",
    "greedy_tree",
    "paper_branch_and_bound",
]

BOUNDS = ("paper", "corrected")

# Relative tolerance when comparing float traffic values: exact ties stay ties
# whatever order the incremental sums were taken in.
_TOL = 1e-12


# --------------------------------------------------------------------- Algorithm 2
@dataclass(frozen=True, eq=False)
class MovingSets:
    """Algorithm 2's partition of the nodes for one root.

    Attributes
    ----------
    root : int
        Root index.
    initial_parent : numpy.ndarray
        ``Gi`` rooted at :attr:`root`.
    active : tuple of int
        ``A_M``, in increasing index order.
    passive : tuple of int
        ``P_M``, in breadth-first order of ``Gi``.
    kept : numpy.ndarray of bool
        Membership of ``G'`` (``Gi`` minus ``A_M`` and ``P_M``, a rooted subtree).
    """

    root: int
    initial_parent: np.ndarray
    active: tuple[int, ...]
    passive: tuple[int, ...]
    kept: np.ndarray

    @property
    def kept_nodes(self) -> list[int]:
        """Nodes of ``G'`` in increasing index order."""
        return [int(v) for v in np.flatnonzero(self.kept)]

    def to_dict(self, instance: Instance) -> dict[str, Any]:
        """``{"A_M", "P_M", "G_prime": {"nodes", "edges"}}`` in the user's node ids.

        ``G_prime`` edges are ``[parent, child]`` pairs of ``Gi``.
        """
        ids = instance.nodes
        kept = self.kept_nodes
        return {
            "A_M": [ids[v] for v in self.active],
            "P_M": [ids[v] for v in self.passive],
            "G_prime": {
                "nodes": [ids[v] for v in kept],
                "edges": [[ids[int(self.initial_parent[v])], ids[v]] for v in kept if self.initial_parent[v] >= 0],
            },
        }


def check_flow(instance: Instance) -> np.ndarray:
    """``CheckFlow`` of Algorithm 2 for every node: it sends or receives positive flow."""
    return np.asarray(instance.total_flow > 0)


def select_moving_nodes(instance: Instance, root: int) -> MovingSets:
    """Algorithm 2 (moving-node selection), as ``PROBLEM.md`` section 7 reads it.

    ``v != root`` joins ``A_M`` iff it is active (:func:`check_flow`), ``h(v) >= 1``
    and every ``Gi``-descendant ``c`` of ``v`` has ``h(c) >= d_Gi(v, c)`` (the
    pseudocode's union read as "for all").  Every passive ``Gi``-descendant of an
    ``A_M`` node joins ``P_M``; ``G'`` is the rest.

    Every active descendant of an ``A_M`` node is itself in ``A_M`` (its own
    descendants are nearer to it than to the ``A_M`` ancestor), so ``A_M`` and
    ``P_M`` together are closed under ``Gi``-descendants and ``G'`` is a subtree of
    ``Gi`` that contains the root.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.

    Returns
    -------
    MovingSets

    References
    ----------
    .. [1] Navaravong et al., Algorithm 2 and eq. 4.

    Examples
    --------
    >>> inst = Instance.create(["r", "a", "b"], [("r", "a"), ("a", "b")],
    ...                        flows={("a", "r"): 1.0}, budgets={"a": 1, "b": 1})
    >>> sets = select_moving_nodes(inst, 0)
    >>> sets.to_dict(inst)["A_M"], sets.to_dict(inst)["P_M"]
    (['a'], ['b'])
    """
    n = instance.n
    parent = instance.initial_parent(root)
    children = children_lists(parent)
    order = bfs_order(parent, children)
    active = check_flow(instance)
    caps = instance.budget_caps()
    dist = instance.gi_distances
    # Strict descendants of each node (order[::-1] visits children before parents).
    below: list[list[int]] = [[] for _ in range(n)]
    for v in reversed(order):
        for c in children[v]:
            below[v].append(c)
            below[v].extend(below[c])
    in_am = np.zeros(n, dtype=bool)
    for v in range(n):
        if v == root or not active[v] or caps[v] < 1:
            continue
        if all(caps[c] >= dist[v, c] for c in below[v]):
            in_am[v] = True
    in_pm = np.zeros(n, dtype=bool)
    for v in np.flatnonzero(in_am):
        for c in below[v]:
            if not active[c]:
                in_pm[c] = True
    kept = ~(in_am | in_pm)
    return MovingSets(
        root=root,
        initial_parent=parent,
        active=tuple(int(v) for v in np.flatnonzero(in_am)),
        passive=tuple(v for v in order if in_pm[v]),
        kept=kept,
    )


# ------------------------------------------------------------------ working tree
class _WorkingTree:
    """``G'`` plus the nodes attached so far, with what the searches need in O(1).

    Keeps, for nodes in the tree: the parent, the depth, the nearest ``G'``
    ancestor (``gprime_anchor``; a ``G'`` node is its own) and the tree distances
    between every pair of nodes in the tree (``dist``; rows of nodes not in the
    tree are stale and never read).  Attaching a leaf ``x`` below ``u`` sets
    ``dist[x, w] = dist[u, w] + 1``: ``O(n)``.
    """

    def __init__(self, instance: Instance, sets: MovingSets):
        n = instance.n
        self.parent = np.full(n, -2, dtype=np.int64)
        self.depth = np.zeros(n, dtype=np.int64)
        self.gprime_anchor = np.full(n, -1, dtype=np.int64)
        self.inside = sets.kept.copy()
        kept = np.flatnonzero(sets.kept)
        self.parent[kept] = sets.initial_parent[kept]
        self.depth[:] = depths(sets.initial_parent)
        self.gprime_anchor[kept] = kept
        # G' is a subtree of Gi that contains the root: its distances are Gi's.
        self.dist = np.array(instance.gi_distances, dtype=np.int64)
        self.members = [int(v) for v in kept]

    def movement(self, instance: Instance, x: int) -> np.ndarray:
        """Eq. 5 for ``x`` attached below each member, anchor = nearest ``G'`` ancestor."""
        m = np.asarray(self.members)
        a = self.gprime_anchor[m]
        return instance.gi_distances[x, a] + self.depth[m] - self.depth[a] - 1

    def attach(self, x: int, u: int) -> None:
        self.parent[x] = u
        self.depth[x] = self.depth[u] + 1
        self.gprime_anchor[x] = self.gprime_anchor[u]
        m = self.members
        self.dist[x, m] = self.dist[u, m] + 1
        self.dist[m, x] = self.dist[x, m]
        self.dist[x, x] = 0
        self.inside[x] = True
        m.append(x)

    def detach_last(self) -> None:
        x = self.members.pop()
        self.inside[x] = False
        self.parent[x] = -2


def _tolerance(value: float) -> float:
    return _TOL * max(1.0, abs(value))


# --------------------------------------------------------------------- Algorithm 4
def reposition_passive(instance: Instance, sets: MovingSets, parent: np.ndarray) -> np.ndarray:
    """Algorithm 4: attach each passive moving node where its own movement is smallest.

    The nodes of ``P_M`` are taken in breadth-first order of ``Gi``; each is
    attached as a leaf below the node of the tree built so far (``G'``, ``A_M`` and
    the passive nodes already placed) that minimises its movement within its own
    budget (the pseudocode's ``h_v`` read as the moving node's budget; ties go to
    the lowest index).  The movement is eq. 5 with the anchor of section 3 of
    ``PROBLEM.md`` on the tree built so far, which is the movement the evaluator
    will report (adding leaves later changes no one's ancestors).  So a passive
    node whose ``Gi`` parent ends up non-moving stays where it is (movement 0):
    the paper's "to conserve energy" and eq. 7.  Attaching it to its nearest
    ``G'`` ancestor ``g`` is always within budget (``d_Gi(v, g) - 1`` hops, and
    Algorithm 2 guarantees ``h(v) >= d_Gi(w, v)`` for the ``A_M`` node ``w``
    below ``g``), so a position always exists.

    Parameters
    ----------
    instance : Instance
    sets : MovingSets
        Algorithm 2's output for the root.
    parent : numpy.ndarray
        Parent array on ``G'`` and ``A_M`` (entries of ``P_M`` are ignored).

    Returns
    -------
    numpy.ndarray
        The complete final tree.

    References
    ----------
    .. [1] Navaravong et al., Algorithm 4 and eq. 7.
    """
    n = instance.n
    par = np.array(parent, dtype=np.int64)
    gi_parent = sets.initial_parent
    dist = instance.gi_distances
    caps = instance.budget_caps()
    inside = np.ones(n, dtype=bool)
    inside[list(sets.passive)] = False
    for v in sets.passive:
        par[v] = -2
    # Section-3 facts of the tree built so far: non-moving flag, nearest
    # non-moving ancestor (itself if non-moving), depth.
    tmp = np.where(inside, par, -2)
    tmp[sets.root] = -1
    order = _order_of(tmp, inside)
    nonmoving = np.zeros(n, dtype=bool)
    anchor = np.full(n, -1, dtype=np.int64)
    depth = np.zeros(n, dtype=np.int64)
    nonmoving[sets.root] = True
    anchor[sets.root] = sets.root
    for v in order[1:]:
        p = int(par[v])
        depth[v] = depth[p] + 1
        nonmoving[v] = bool(nonmoving[p] and gi_parent[v] == p)
        anchor[v] = v if nonmoving[v] else anchor[p]
    for v in sets.passive:
        members = np.flatnonzero(inside)
        a = anchor[members]
        move = dist[v, a] + depth[members] - depth[a] - 1
        stays = nonmoving[members] & (members == gi_parent[v])
        move = np.where(stays, 0, move)
        ok = move <= caps[v]
        if not ok.any():  # cannot happen (see the docstring); kept as a loud check
            raise AssertionError(f"no feasible position for passive node {instance.nodes[v]!r}")
        best = members[ok][int(np.argmin(move[ok]))]
        par[v] = best
        depth[v] = depth[best] + 1
        nonmoving[v] = bool(nonmoving[best] and gi_parent[v] == best)
        anchor[v] = v if nonmoving[v] else anchor[best]
        inside[v] = True
    return par


def _order_of(parent: np.ndarray, inside: np.ndarray) -> list[int]:
    """Breadth-first order of the nodes marked ``inside`` (parents before children)."""
    children: list[list[int]] = [[] for _ in range(len(parent))]
    root = -1
    for v, p in enumerate(parent):
        if not inside[v]:
            continue
        if p < 0:
            root = v
        else:
            children[int(p)].append(v)
    order = [root]
    for v in order:
        order.extend(children[v])
    return order


# --------------------------------------------------------------------- Algorithm 5
@dataclass(frozen=True, eq=False)
class GreedyResult:
    """Algorithm 5's tree and its work counts.

    Attributes
    ----------
    parent : numpy.ndarray
        The final tree (``A_M`` attached greedily, then ``P_M`` by Algorithm 4).
    cost : float
        Its aggregate traffic, from the incremental sums.
    sets : MovingSets
    attach_order : tuple of (int, int)
        The ``(node, parent)`` attachments in the order made.
    cost_evaluations : int
        ``(node, parent)`` pairs whose traffic was evaluated: ``|unplaced| x
        |tree|`` per step, as the paper counts; ``sum_{i=1}^{n-1} i (n - i)``
        (eq. 10) when every non-root node is in ``A_M``.
    feasible_pairs : int
        How many of those pairs were within the node's budget.
    """

    parent: np.ndarray
    cost: float
    sets: MovingSets
    attach_order: tuple[tuple[int, int], ...]
    cost_evaluations: int
    feasible_pairs: int


def greedy_tree(instance: Instance, root: int) -> GreedyResult:
    """Algorithm 5 (greedy) with Algorithms 2 and 4, in ``O(n^3)`` time.

    Starting from ``G'``, each step evaluates every unplaced ``A_M`` node ``u``
    below every node ``v`` of the working tree and makes the attachment of least
    aggregate traffic among those within ``u``'s budget (eq. 8; anchor = nearest
    ``G'`` ancestor; ties go to the lowest ``u``, then the lowest ``v``).  The
    traffic counts the flows among the nodes in the working tree.

    Attaching a leaf ``u`` below ``v`` adds only ``u``'s flows:
    ``T(G + u@v) = T(G) + sum_{w in G} S(u, w) (d_G(v, w) + 1)``.  The sums
    ``C[u, v] = sum_{w in G} S(u, w) d_G(v, w)`` are kept for every unplaced ``u``
    and updated in ``O(n)`` per ``u`` when a node joins, so each step costs
    ``O(n^2)`` and the whole greedy ``O(n^3)`` (eq. 10's
    ``sum_{i=1}^{n-1} i (n - i)`` evaluations, each ``O(1)``).

    A feasible attachment always exists: an unplaced ``u`` below its nearest
    ``G'`` ancestor ``g`` moves ``d_Gi(u, g) - 1`` hops, within budget by
    Algorithm 2.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.

    Returns
    -------
    GreedyResult

    References
    ----------
    .. [1] Navaravong et al., Algorithm 5, eq. 8, eq. 10.

    Examples
    --------
    >>> from milp_topo import read_instance
    >>> inst = read_instance("instances/paper_example.json")
    >>> res = greedy_tree(inst, inst.root_index())
    >>> round(res.cost, 6), res.cost_evaluations  # the optimum is 1.85: E grabs F first
    (2.15, 13)
    """
    n = instance.n
    sets = select_moving_nodes(instance, root)
    tree = _WorkingTree(instance, sets)
    S = instance.sym_flows
    caps = instance.budget_caps()
    unplaced = list(sets.active)
    members = np.asarray(tree.members)
    # C[u, v] = sum_{w in tree} S[u, w] * d(v, w); s[u] = sum_{w in tree} S[u, w].
    C = np.zeros((n, n))
    if unplaced:
        C[np.ix_(unplaced, members)] = S[np.ix_(unplaced, members)] @ tree.dist[np.ix_(members, members)]
    s = S[:, members].sum(axis=1)
    cost = _traffic_within(instance, members, tree.dist)
    evaluations = feasible_pairs = 0
    attach_order: list[tuple[int, int]] = []
    while unplaced:
        U = np.asarray(unplaced)
        members = np.asarray(tree.members)
        delta = C[np.ix_(U, members)] + s[U, None]
        a = tree.gprime_anchor[members]
        move = instance.gi_distances[np.ix_(U, a)] + (tree.depth[members] - tree.depth[a] - 1)[None, :]
        ok = move <= caps[U, None]
        # Order the candidates as the pseudocode loops: u by index, then v by index.
        by_u = np.argsort(U, kind="stable")
        by_v = np.argsort(members, kind="stable")
        delta, ok = delta[np.ix_(by_u, by_v)], ok[np.ix_(by_u, by_v)]
        evaluations += delta.size
        feasible_pairs += int(ok.sum())
        masked = np.where(ok, delta, np.inf)
        best = masked.min()
        if not np.isfinite(best):  # impossible by Algorithm 2 (see the docstring)
            raise AssertionError("greedy: no feasible attachment left")
        flat = int(np.flatnonzero(masked.ravel() <= best + _tolerance(cost + best))[0])
        iu, iv = divmod(flat, masked.shape[1])
        u, v = int(U[by_u[iu]]), int(members[by_v[iv]])
        cost += float(delta[iu, iv])
        tree.attach(u, v)
        attach_order.append((u, v))
        unplaced.remove(u)
        if unplaced:
            R = np.asarray(unplaced)
            old = members
            # The new column: d(u, w) = d(v, w) + 1 for w already in the tree.
            C[R, u] = C[R, v] + s[R]
            # Existing columns gain u's term: S[r, u] * d(w, u).
            C[np.ix_(R, old)] += np.outer(S[R, u], tree.dist[u, old])
        s += S[:, u]
    par = tree.parent.copy()
    par[sets.root] = -1
    par = reposition_passive(instance, sets, par)
    return GreedyResult(
        parent=par,
        cost=float(cost),
        sets=sets,
        attach_order=tuple(attach_order),
        cost_evaluations=int(evaluations),
        feasible_pairs=int(feasible_pairs),
    )


def _traffic_within(instance: Instance, nodes: np.ndarray, dist: np.ndarray) -> float:
    """Aggregate traffic of the flows among ``nodes``, given their tree distances ``dist``."""
    m = np.asarray(nodes)
    return float(0.5 * (instance.sym_flows[np.ix_(m, m)] * dist[np.ix_(m, m)]).sum())


# --------------------------------------------------------------------- Algorithm 3
@dataclass(frozen=True, eq=False)
class BranchAndBoundResult:
    """Algorithm 3's best tree and its search counts.

    Attributes
    ----------
    parent : numpy.ndarray
        The best tree found (``Gi`` if no leaf beat it), with ``P_M`` placed by
        Algorithm 4.
    cost : float
        Its aggregate traffic.
    sets : MovingSets
    bound : str
        ``"paper"`` or ``"corrected"``.
    complete : bool
        False if the time limit stopped the search.
    permutations, placements, pruned, infeasible, leaves, improvements : int
        Permutations entered, attachments tried, attachments cut by the bound,
        attachments over budget, complete placements reached, incumbent updates.
    """

    parent: np.ndarray
    cost: float
    sets: MovingSets
    bound: str
    complete: bool
    permutations: int
    placements: int
    pruned: int
    infeasible: int
    leaves: int
    improvements: int

    @property
    def exact_in_search_space(self) -> bool:
        """True iff the result is the optimum over Algorithm 3's own search space.

        That holds only for a finished search with the corrected (valid) bound;
        it is never the optimum of ``PROBLEM.md`` section 4, whose space is larger.
        """
        return self.complete and self.bound == "corrected"


class _TimeUp(Exception):
    pass


def paper_branch_and_bound(
    instance: Instance, root: int, *, bound: str = "paper", time_limit: float | None = None
) -> BranchAndBoundResult:
    """Algorithm 3: depth-first branch-and-bound over the permutations of ``A_M``.

    For each permutation ``p`` of ``A_M`` (lexicographic in node index), ``p[1]``,
    ``p[2]``, ... are attached in turn below every node already in the working
    tree (``G'`` plus the nodes placed so far, by increasing index).  An
    attachment over the node's budget (anchor = nearest ``G'`` ancestor) is
    skipped, and so is one whose bound ``B_L`` is not below the incumbent
    ``T_min`` (the pseudocode's ``break`` read as "skip this candidate"; the bound
    is re-checked before each child, as the pseudocode does, since ``T_min`` may
    have dropped meanwhile).  ``T_min`` starts at ``T(Gi)`` with ``Gi`` as the
    incumbent; a complete placement replaces it when strictly cheaper.  The best
    tree then gets its passive nodes from Algorithm 4.

    .. warning::
       The paper's bound, ``B_L = T(G'_k) + sum_{j > k} sum_v (f(p[j], v) +
       f(v, p[j]))`` ("placed traffic plus the sum of remaining flows"), is **not a
       valid lower bound**: a flow between two unplaced nodes is counted twice,
       although it can cost a single hop.  It can prune the branch that holds the
       best tree of the search space (``models/paper_algorithms.md`` gives a small
       counterexample), so with ``bound="paper"`` the search is a heuristic even
       when it finishes.  ``bound="corrected"`` subtracts the flows among the
       unplaced nodes once, giving a valid bound: a finished search then returns
       the optimum over its own search space (``G'`` kept, ``A_M`` below it with
       ``G'`` anchors, ``P_M`` by Algorithm 4, or ``Gi``), which is still not the
       optimum of ``PROBLEM.md`` section 4.

    The worst case visits ``((n - 1)!)^2`` attachments (eq. 9): exponential, so
    honour ``time_limit``.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    bound : {"paper", "corrected"}
        Which bound prunes.
    time_limit : float, optional
        Seconds; on expiry the incumbent is returned with ``complete=False``.

    Returns
    -------
    BranchAndBoundResult

    Raises
    ------
    InstanceError
        If ``bound`` is not one of :data:`BOUNDS`.

    References
    ----------
    .. [1] Navaravong et al., Algorithm 3, section IV-A, eq. 9.

    Examples
    --------
    >>> from milp_topo import read_instance
    >>> inst = read_instance("instances/paper_example.json")
    >>> res = paper_branch_and_bound(inst, inst.root_index(), bound="corrected")
    >>> round(res.cost, 6), res.complete, res.exact_in_search_space
    (1.85, True, True)
    """
    if bound not in BOUNDS:
        raise OptionError("bound", f"expected one of {', '.join(BOUNDS)}, got {bound!r}")
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    sets = select_moving_nodes(instance, root)
    tree = _WorkingTree(instance, sets)
    S = instance.sym_flows
    tf = instance.total_flow
    caps = instance.budget_caps()
    gi_parent = sets.initial_parent
    base_cost = _traffic_within(instance, np.asarray(tree.members), tree.dist)
    state = {
        "t_min": traffic(instance, gi_parent),
        "best": None,
        "placements": 0,
        "pruned": 0,
        "infeasible": 0,
        "leaves": 0,
        "improvements": 0,
    }
    k_total = len(sets.active)

    def remaining_flow(perm: tuple[int, ...]) -> list[float]:
        """``rf[k]``: the bound's term for the nodes after position ``k`` of ``perm``.

        Paper: ``sum_{j > k} tf(p[j])`` (a flow between two of them counted twice).
        Corrected: minus ``S`` over the pairs among them (each counted once).
        """
        tail_flow = [0.0] * (k_total + 1)
        tail_pairs = [0.0] * (k_total + 1)
        for j in range(k_total - 1, -1, -1):
            x = perm[j]
            later = list(perm[j + 1 :])
            tail_flow[j] = tail_flow[j + 1] + float(tf[x])
            tail_pairs[j] = tail_pairs[j + 1] + (float(S[x, later].sum()) if later else 0.0)
        if bound == "corrected":
            return [tail_flow[k + 1] - tail_pairs[k + 1] for k in range(k_total)]
        return [tail_flow[k + 1] for k in range(k_total)]

    def dfs(perm: tuple[int, ...], rf: list[float], k: int, cost: float, parent_bound: float) -> None:
        x = perm[k]
        members = list(tree.members)
        m = np.asarray(members)
        add = tree.dist[np.ix_(m, m)] @ S[x, m] + S[x, m].sum()
        move = tree.movement(instance, x)
        for i in np.argsort(m, kind="stable"):
            if k > 0 and not parent_bound < state["t_min"] - _tolerance(state["t_min"]):
                return
            state["placements"] += 1
            if deadline is not None and state["placements"] % 128 == 0 and time.perf_counter() > deadline:
                raise _TimeUp
            if move[i] > caps[x]:
                state["infeasible"] += 1
                continue
            t = cost + float(add[i])
            if k == k_total - 1:
                state["leaves"] += 1
                if t < state["t_min"] - _tolerance(state["t_min"]):
                    tree.attach(x, int(m[i]))
                    best = tree.parent.copy()
                    best[sets.root] = -1
                    state["best"], state["t_min"] = best, t
                    state["improvements"] += 1
                    tree.detach_last()
                continue
            b = t + rf[k]
            if not b < state["t_min"] - _tolerance(state["t_min"]):
                state["pruned"] += 1
                continue
            tree.attach(x, int(m[i]))
            dfs(perm, rf, k + 1, t, b)
            tree.detach_last()

    permutations = 0
    complete = True
    if k_total == 0:
        # One empty permutation: its only leaf is G' itself, which is Gi (P_M is empty).
        permutations, state["leaves"] = 1, 1
    else:
        try:
            for perm in itertools.permutations(sets.active):
                if deadline is not None and time.perf_counter() > deadline:
                    raise _TimeUp
                permutations += 1
                dfs(perm, remaining_flow(perm), 0, base_cost, np.inf)
        except _TimeUp:
            complete = False
    if state["best"] is None:
        parent = gi_parent.copy()
    else:
        parent = reposition_passive(instance, sets, state["best"])
    return BranchAndBoundResult(
        parent=parent,
        cost=float(state["t_min"]),
        sets=sets,
        bound=bound,
        complete=complete,
        permutations=permutations,
        placements=state["placements"],
        pruned=state["pruned"],
        infeasible=state["infeasible"],
        leaves=state["leaves"],
        improvements=state["improvements"],
    )
