"""The one evaluator: cost, labels, moving nodes, anchors and movements of a tree.

Every method's result is a final tree; :func:`evaluate` is the single place that
turns it into the numbers the package reports (``PROBLEM.md`` sections 2-3), so no
solver's own objective is ever reported unchecked.

References
----------
.. [1] Navaravong et al., eq. 1 (aggregate traffic), eq. 2 (label distance),
   Algorithm 1 (label assignment), eq. 5 (movement).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from ..instance.instance import Instance, InstanceError, node_sort_key
from .cost import edge_traffic, traffic, traffic_by_pairs
from .parent_array import bfs_order, children_lists, parent_to_edges, root_tree, spanning_tree_problem, tree_degrees
from .state import TreeState

if TYPE_CHECKING:
    import networkx as nx

__all__ = [
    "Evaluation",
    "Violation",
    "evaluate",
    "limit_violations",
    "as_parent",
    "traffic",
    "traffic_by_pairs",
    "edge_traffic",
    "prefix_labels",
    "format_label",
    "label_distance",
]

Label = tuple[int, ...]


@dataclass(frozen=True)
class Violation:
    """A broken limit: a node's budget, a node's degree, or the team's movement budget.

    ``kind`` is ``"budget"`` (``value`` = hops moved, ``limit`` = ``h(v)``),
    ``"degree"`` (``value`` = neighbours in ``Gf``, ``limit`` = ``deg_max(v)``) or
    ``"team"`` (``value`` = total hops, ``limit`` = ``H_total``; ``node`` is
    ``None``).  ``node`` is the user's id; ``index`` is internal.
    """

    kind: str
    node: Any
    value: int
    limit: int
    index: int = -1

    @property
    def hops(self) -> int:
        """Hops moved (``budget`` and ``team`` violations)."""
        return self.value

    @property
    def budget(self) -> int:
        """The limit broken."""
        return self.limit

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``{node, hops, budget}``, ``{kind: degree, node, degree, limit}`` or ``{kind: team, ...}``."""
        if self.kind == "budget":
            return {"node": self.node, "hops": self.value, "budget": self.limit}
        if self.kind == "degree":
            return {"kind": "degree", "node": self.node, "degree": self.value, "limit": self.limit}
        return {"kind": "team", "total_hops": self.value, "limit": self.limit}

    def describe(self) -> str:
        """One phrase naming what is broken."""
        if self.kind == "budget":
            return f"{self.node}: moves {self.value} hops, budget {self.limit}"
        if self.kind == "degree":
            return f"{self.node}: degree {self.value}, limit {self.limit}"
        return f"team: {self.value} hops in all, team budget {self.limit}"


def prefix_labels(parent: np.ndarray, nodes: Sequence[Any]) -> list[Label]:
    """Prefix labels of a rooted tree: root ``(0,)``, children suffixed ``1, 2, ...``.

    Children are numbered in order of node id (:func:`~milp_topo.core.instance.checks.node_sort_key`).
    """
    children = children_lists(parent)
    labels: list[Label] = [()] * len(parent)
    order = bfs_order(parent, children)
    labels[order[0]] = (0,)
    for v in order:
        kids = sorted(children[v], key=lambda c: node_sort_key(nodes[c]))
        for k, c in enumerate(kids, start=1):
            labels[c] = labels[v] + (k,)
    return labels


def format_label(label: Label) -> str:
    """A prefix label as text: its numbers joined by dots, ``0.1.1.1`` (the paper's ``0111``).

    One format at any fan-out: the paper writes labels as digit strings, which
    stop being readable once a node has ten children (``01111`` could be
    ``0.1.1.1.1``, ``0.11.1.1`` or ``0.1.1.11``), and a column that switched to dots
    only there would mix two formats.  Every printed label (text, JSON, plan,
    pictures) goes through here.

    Examples
    --------
    >>> format_label((0,)), format_label((0, 1, 1, 1)), format_label((0, 1, 10))
    ('0', '0.1.1.1', '0.1.10')
    """
    return ".".join(map(str, label))


def label_distance(a: Label, b: Label) -> int:
    """Eq. 2: ``L(a) + L(b) - 2 L(a, b)`` with ``L(a, b)`` the common prefix length."""
    common = 0
    for x, y in zip(a, b, strict=False):
        if x != y:
            break
        common += 1
    return len(a) + len(b) - 2 * common


def as_parent(instance: Instance, tree: Any, root: int) -> np.ndarray:
    """Parent array (indices, rooted at ``root``) of a tree given in any accepted form.

    Accepted: a parent array of indices (``numpy`` array, root entry ``-1``), a
    mapping node id -> parent id (root -> ``None``), a sequence of edges given by
    node ids, or an undirected ``networkx.Graph`` on the node ids.

    Raises
    ------
    InstanceError
        If the tree is not a spanning tree of the instance's nodes, or a parent
        array is not a one-dimensional integer array of ``n`` entries, each a node
        index or ``-1`` (the message names the first bad entry).
    """
    n = instance.n
    if isinstance(tree, np.ndarray):
        edges = parent_to_edges(check_parent_array(tree, n))
    elif isinstance(tree, Mapping):
        edges = [
            (instance.resolve(p, where=f"parent.{v}"), instance.resolve(v, where="parent"))
            for v, p in tree.items()
            if p is not None
        ]
    elif _is_networkx_graph(tree):
        edges = [(instance.resolve(u, where="edges"), instance.resolve(v, where="edges")) for u, v in tree.edges]
    else:
        edges = [(instance.resolve(u, where="edges"), instance.resolve(v, where="edges")) for u, v in tree]
    problem = spanning_tree_problem(n, edges)
    if problem is not None:
        raise InstanceError("<tree>", "edges", f"not a spanning tree: {problem}")
    return root_tree(n, edges, root)


def check_parent_array(tree: np.ndarray, n: int) -> np.ndarray:
    """``tree`` as an int64 parent array, or :class:`InstanceError` naming the bad entry.

    Examples
    --------
    >>> check_parent_array(np.array([-1, 0, 7]), 3)
    Traceback (most recent call last):
    ...
    milp_topo.errors.InstanceError: <tree>: parent[2]: 7 is not a node index (expected -1 at the root or 0..2)
    """
    if tree.ndim != 1:
        raise InstanceError("<tree>", "parent", f"expected a one-dimensional array, got shape {tree.shape}")
    if len(tree) != n:
        raise InstanceError("<tree>", "parent", f"expected {n} entries, got {len(tree)}")
    if tree.dtype.kind in "fc":
        values = tree.tolist()
        odd = [v for v, p in enumerate(values) if not (np.isfinite(p) and p == int(np.real(p)))]
        v = odd[0] if odd else 0
        raise InstanceError(
            "<tree>", f"parent[{v}]", f"expected integer node indices, got {values[v]!r} (dtype {tree.dtype})"
        )
    if not np.issubdtype(tree.dtype, np.integer):
        for v, p in enumerate(tree.tolist()):
            if isinstance(p, bool) or not isinstance(p, int):
                raise InstanceError("<tree>", f"parent[{v}]", f"expected an integer node index, got {p!r}")
    out = np.asarray(tree.tolist() if tree.dtype == object else tree, dtype=np.int64)
    bad = np.flatnonzero((out < -1) | (out >= n))
    if len(bad):
        v = int(bad[0])
        raise InstanceError(
            "<tree>",
            f"parent[{v}]",
            f"{int(out[v])} is not a node index (expected -1 at the root or 0..{n - 1})",
        )
    return out


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Everything ``PROBLEM.md`` sections 2-3 say about one final tree.

    Attributes
    ----------
    parent, initial_parent : numpy.ndarray
        ``Gf`` and ``Gi`` as parent arrays rooted at :attr:`root`.
    cost, initial_cost : float
        Aggregate traffic of ``Gf`` and ``Gi`` (edge form).
    nonmoving : numpy.ndarray of bool
        The non-moving set ``N``.
    anchor : numpy.ndarray of int
        Anchor index of each moving node (``-1`` for non-moving nodes).
    movement : numpy.ndarray of int
        ``m(v)`` of eq. 5 (0 for non-moving nodes).
    labels, initial_labels : list of tuple
        Prefix labels in ``Gf`` (desired labels for moving nodes) and in ``Gi``.
    violations : tuple of Violation
        Every broken limit (budgets, degree limits, the team budget); empty iff feasible.
    """

    instance: Instance
    root_index: int
    parent: np.ndarray
    initial_parent: np.ndarray
    cost: float
    initial_cost: float
    nonmoving: np.ndarray
    anchor: np.ndarray
    movement: np.ndarray
    labels: list[Label]
    initial_labels: list[Label]
    moving_order: list[int]
    violations: tuple[Violation, ...]

    @property
    def root(self) -> Any:
        """The root's node id."""
        return self.instance.nodes[self.root_index]

    @property
    def feasible(self) -> bool:
        """True iff no limit is broken (budgets, degree limits, team budget)."""
        return not self.violations

    @property
    def moving(self) -> list[Any]:
        """Ids of the moving nodes in breadth-first order of ``Gf`` (Algorithm 1's order).

        :attr:`moving_order` holds the same nodes as indices.
        """
        return [self.instance.nodes[v] for v in self.moving_order]

    @property
    def total_hops(self) -> int:
        """Sum of all movements."""
        return int(self.movement.sum())

    @cached_property
    def final_edges(self) -> list[tuple[int, int]]:
        """``Gf`` edges ``(parent, child)`` as indices."""
        return parent_to_edges(self.parent)

    def moves(self) -> list[dict[str, Any]]:
        """The moving nodes as ``{node, anchor, anchor_label, desired_label, hops}``."""
        nodes = self.instance.nodes
        return [
            {
                "node": nodes[v],
                "anchor": nodes[int(self.anchor[v])],
                "anchor_label": format_label(self.labels[int(self.anchor[v])]),
                "initial_label": format_label(self.initial_labels[v]),
                "desired_label": format_label(self.labels[v]),
                "hops": int(self.movement[v]),
            }
            for v in self.moving_order
        ]

    def parent_ids(self) -> dict[str, Any]:
        """``Gf`` as node -> parent id (root -> ``None``), keys as strings (JSON)."""
        nodes = self.instance.nodes
        return {str(nodes[v]): (None if p < 0 else nodes[int(p)]) for v, p in enumerate(self.parent)}

    def label_ids(self) -> dict[str, str]:
        """Final prefix label of every node, keyed by the node id as a string."""
        return {str(node): format_label(self.labels[i]) for i, node in enumerate(self.instance.nodes)}

    def __repr__(self) -> str:
        """The key figures; never the arrays (``str()`` says more)."""
        return (
            f"Evaluation(instance={self.instance.name!r}, root={self.root!r}, cost={self.cost!r}, "
            f"initial_cost={self.initial_cost!r}, feasible={self.feasible}, moving={len(self.moving_order)}, "
            f"total_hops={self.total_hops})"
        )

    def __str__(self) -> str:
        """A few lines: traffic before and after, feasibility, the moves (node ids as the user's).

        Examples
        --------
        >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("A", "C")],
        ...                        flows={("B", "C"): 1.0}, budgets={"C": 1}, root="A", name="v")
        >>> print(evaluate(inst, [("A", "B"), ("B", "C")]))
        Evaluation for v (n = 3, root A)
          traffic  2 -> 1  (reduction 50.00%)
          limits   feasible
          moves    1 node, 1 hop: C (1 hop)
        """
        from ...present.text import evaluation_rows, text_block, title_of

        return text_block(title_of("Evaluation", self.instance, root=self.root), evaluation_rows(self))

    def _repr_html_(self) -> str:
        """Jupyter's display: :meth:`__str__`'s facts as a small table."""
        from ...present.text import evaluation_rows, html_block, title_of

        return html_block(title_of("Evaluation", self.instance, root=self.root), evaluation_rows(self))

    def to_networkx(self) -> nx.DiGraph:
        """``Gf`` as a directed tree (parent -> child) on the user's ids with attributes."""
        import networkx as nx

        nodes = self.instance.nodes
        g = nx.DiGraph()
        carried = edge_traffic(self.instance, self.parent)
        for v, node in enumerate(nodes):
            g.add_node(
                node,
                label=format_label(self.labels[v]),
                initial_label=format_label(self.initial_labels[v]),
                moving=not bool(self.nonmoving[v]),
                hops=int(self.movement[v]),
                budget=self.instance.budgets[v],
            )
        for v, p in enumerate(self.parent):
            if p >= 0:
                g.add_edge(nodes[int(p)], nodes[v], traffic=float(carried[v]))
        return g


def evaluate(instance: Instance, tree: Any, *, root: int | Any | None = None) -> Evaluation:
    """Evaluate a final tree against ``instance`` for the given root.

    Parameters
    ----------
    instance : Instance
    tree : array, mapping, list of tuple or networkx.Graph
        The final tree ``Gf`` (any form :func:`as_parent` accepts).
    root : node id, optional
        The root.  Default: a parent array's own root (its ``-1`` entry), else
        the instance's root.

    Returns
    -------
    Evaluation

    Examples
    --------
    >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("A", "C")],
    ...                        flows={("B", "C"): 1.0}, budgets={"C": 1}, root="A")
    >>> ev = evaluate(inst, [("A", "B"), ("B", "C")])
    >>> ev.cost, ev.feasible, [m["desired_label"] for m in ev.moves()]
    (1.0, True, ['0.1.1'])
    """
    r = _root_index(instance, tree, root)
    parent_f = as_parent(instance, tree, r)
    parent_i = instance.initial_parent(r)
    n = instance.n
    nodes = instance.nodes

    state = TreeState(instance, parent_f, initial_parent=parent_i)
    children_f, order_f = state.children, state.order
    nonmoving, anchor, movement = state.nonmoving, state.anchor, state.movement
    moving_order = state.moving_order
    initial_labels = prefix_labels(parent_i, nodes)

    labels: list[Label] = [()] * n
    labels[r] = initial_labels[r]
    for v in order_f:
        kids = children_f[v]
        used = {initial_labels[c][-1] for c in kids if nonmoving[c]}
        suffix = 0
        for c in sorted(kids, key=lambda c: node_sort_key(nodes[c])):
            if nonmoving[c]:
                labels[c] = initial_labels[c]
                continue
            suffix += 1
            while suffix in used:
                suffix += 1
            labels[c] = labels[v] + (suffix,)

    violations = limit_violations(instance, parent_f, movement, moving_order)
    return Evaluation(
        instance=instance,
        root_index=r,
        parent=parent_f,
        initial_parent=parent_i,
        cost=state.cost,
        initial_cost=_initial_cost(instance, r, parent_i),
        nonmoving=nonmoving,
        anchor=anchor,
        movement=movement,
        labels=labels,
        initial_labels=initial_labels,
        moving_order=moving_order,
        violations=violations,
    )


def limit_violations(
    instance: Instance, parent: np.ndarray, movement: np.ndarray, moving_order: Sequence[int]
) -> tuple[Violation, ...]:
    """Every limit the tree breaks: per-node budgets (eq. 5), degree limits, the team budget (section 9)."""
    nodes = instance.nodes
    caps = instance.budget_caps()
    out = [
        Violation("budget", nodes[v], int(movement[v]), int(caps[v]), v)
        for v in moving_order
        if instance.budgets[v] is not None and movement[v] > caps[v]
    ]
    if instance.has_degree_limits:
        degree = tree_degrees(parent)
        for v, limit in enumerate(instance.max_degree):
            if limit is not None and degree[v] > limit:
                out.append(Violation("degree", nodes[v], int(degree[v]), int(limit), v))
    total = int(movement.sum())
    if instance.max_total_hops is not None and total > instance.max_total_hops:
        out.append(Violation("team", None, total, int(instance.max_total_hops)))
    return tuple(out)


def _root_index(instance: Instance, tree: Any, root: Any) -> int:
    """The root's index: given by id, else a parent array's own root, else the instance's."""
    if root is not None:
        return instance.resolve(root, where="root")
    if isinstance(tree, np.ndarray):
        roots = np.flatnonzero(check_parent_array(tree, instance.n) < 0)
        if len(roots) != 1:
            raise InstanceError("<tree>", "parent", f"a parent array needs exactly one root (-1), got {len(roots)}")
        return int(roots[0])
    return instance.root_index()


def _initial_cost(instance: Instance, root: int, parent_i: np.ndarray) -> float:
    """``T(Gi)``, once per instance and root (an ``O(n^2)`` sum the evaluator would repeat for every tree)."""
    memo = instance.memo.initial_cost  # at most n entries, one per root
    if root not in memo:
        memo[root] = traffic(instance, parent_i)
    return memo[root]


def _is_networkx_graph(tree: Any) -> bool:
    """``tree`` is a networkx graph; networkx is imported only by whoever made one (0.15 s saved at start-up)."""
    nx = sys.modules.get("networkx")
    return nx is not None and isinstance(tree, nx.Graph)
