"""Problem instances: the initial tree, the flows, the budgets and the root.

An :class:`Instance` is immutable and keeps the user's node ids; every solver works
on node *indices* ``0..n-1`` (positions in :attr:`Instance.nodes`) and every output
maps them back.  All input paths (JSON instance files, OCST benchmark files, Python
calls, ``dataclasses.replace``) end in one validator, ``Instance.__post_init__``,
so every bad input gets one :class:`InstanceError` naming the source, the field
and the offending value, never a traceback: bad bytes, empty files, directories,
deep nesting and extreme numbers included.

Dense flows can be given as ``flow_matrix``: ``n`` rows in node order inline, or
a ``.npy``/``.csv`` side file next to the instance file, read without one Python
object per rate.

This module is the class and the public face of the instance layer; the rules live
in one module each, and their public names are importable from here as well:
:mod:`~milp_topo.core.instance.limits` (limits, schema keys), :mod:`~milp_topo.core.instance.checks`
(scalar rules), :mod:`~milp_topo.core.instance.flow_values` (rate rules, the list fast path),
:mod:`~milp_topo.core.instance.flow_files` (side files), :mod:`~milp_topo.core.instance.files` (file
I/O), :mod:`~milp_topo.core.instance.document` (document -> fields),
:mod:`~milp_topo.core.instance.ocst` (the OCST format), :mod:`~milp_topo.core.instance.tree_file`
(final trees) and :mod:`~milp_topo.core.instance.memo` (what an instance keeps).

References
----------
.. [1] ``PROBLEM.md`` section 1 (the instance), section 6 (root choice).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import InstanceError
from ..tree.parent_array import random_tree_edges, root_tree, spanning_tree_problem, tree_distances
from .checks import (
    UNCHANGED,
    NodeId,
    check_limit,
    frozen,
    is_integral,
    is_node_id,
    name_nodes,
    node_index,
    node_sort_key,
    per_node,
    show,
)
from .copies import limits_copy
from .document import document_from_python, fields_from_document
from .files import load_json
from .flow_values import checked_flows
from .limits import MAX_LIMIT, MAX_NODES, MAX_RATE_RATIO, SCHEMA_PATH, SMALLEST_RATE
from .memo import InstanceMemo
from .ocst import read_ocst_requirements
from .tree_file import read_tree, tree_from_document

__all__ = [
    "NodeId",
    "Instance",
    "InstanceError",
    "read_instance",
    "read_ocst",
    "read_tree",
    "tree_from_document",
    "load_json",
    "node_sort_key",
    "SCHEMA_PATH",
    "SMALLEST_RATE",
    "MAX_RATE_RATIO",
    "MAX_LIMIT",
    "MAX_NODES",
]


#: How many roots' parent arrays of ``Gi`` an instance keeps (:meth:`Instance.initial_parent`).
_KEPT_PARENTS = 8


@dataclass(frozen=True, eq=False)
class Instance:
    """A rooted movement-constrained topology problem (``PROBLEM.md`` section 1).

    Build one with :meth:`from_dict`, :meth:`create`, :func:`read_instance` or
    :func:`read_ocst`; those validate.  The fields are indices into :attr:`nodes`.

    Attributes
    ----------
    nodes : tuple
        The user's node ids (``str`` or ``int``), in file order.
    edges : tuple of tuple of int
        The initial tree ``Gi`` as index pairs.
    flows : numpy.ndarray
        ``flows[u, v]`` is the rate ``f(u, v)`` from ``u`` to ``v`` (zero diagonal).
    budgets : tuple of int or None
        Hop budget ``h(v)`` per node; ``None`` is unlimited.
    root : node id or None
        The root, if the instance fixes one.
    max_total_hops : int or None
        Team movement budget ``H_total``: ``sum m(v) <= H_total`` (``PROBLEM.md``
        section 9); ``None``: no team budget.
    max_degree : tuple of int or None
        Degree limit ``deg_max(v)`` per node index (neighbours in ``Gf``);
        ``None``: no limit.
    memo : InstanceMemo
        What is computed once for this instance and kept (:mod:`milp_topo.core.instance.memo`);
        not an argument, not compared, not pickled.

    Notes
    -----
    Every way of building one, :func:`dataclasses.replace` included, checks all
    invariants in ``__post_init__`` (``O(n^2)`` numpy for the flows).  Rates must
    fit a double with room to spare: each is finite, non-negative, and 0 or at
    least :data:`SMALLEST_RATE` (no subnormals); ``n * sum(f + f^T)`` is at most
    the largest double, so no tree's cost (at most ``(n - 1) * sum_{u<v} S``)
    can overflow; and no positive rate is more than :data:`MAX_RATE_RATIO`
    times smaller than the largest requirement, so :attr:`normalized` keeps
    every rate a normal double.  Budgets and limits are at most :data:`MAX_LIMIT`.

    Examples
    --------
    >>> inst = Instance.create(["a", "b", "c"], [("a", "b"), ("b", "c")],
    ...                        flows={("a", "c"): 1.0}, root="a")
    >>> inst.n, inst.root, inst.budgets
    (3, 'a', (0, 0, 0))
    """

    nodes: tuple[NodeId, ...]
    edges: tuple[tuple[int, int], ...]
    flows: np.ndarray
    budgets: tuple[int | None, ...]
    root: NodeId | None = None
    name: str = ""
    description: str = ""
    source: str = "<instance>"
    meta: Mapping[str, Any] = field(default_factory=dict)
    max_total_hops: int | None = None
    max_degree: tuple[int | None, ...] = ()
    memo: InstanceMemo = field(default_factory=InstanceMemo, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Check every invariant, however the instance was built (``dataclasses.replace`` too): the one validator.

        Costs ``O(n^2)`` numpy work for the flows (skipped when they are an array
        :mod:`~milp_topo.core.instance.flow_values` already checked) and ``O(n)`` Python work for the rest.
        """
        source = self.source
        if not isinstance(source, str):
            raise InstanceError("<instance>", "source", f"expected a string, got {show(source)}")
        nodes = self.nodes
        if isinstance(nodes, str | bytes) or not isinstance(nodes, Sequence) or not nodes:
            raise InstanceError(source, "nodes", f"expected a non-empty sequence of node ids, got {show(nodes)}")
        node_index(nodes, source)
        nodes = tuple(nodes)
        n = len(nodes)
        edges: list[tuple[int, int]] = []
        for i, edge in enumerate(self.edges):
            if not isinstance(edge, tuple | list) or len(edge) != 2 or not all(is_integral(x) for x in edge):
                raise InstanceError(source, f"edges[{i}]", f"expected a pair of node indices, got {show(edge)}")
            u, v = int(edge[0]), int(edge[1])
            if not (0 <= u < n and 0 <= v < n):
                raise InstanceError(source, f"edges[{i}]", f"node index out of range 0..{n - 1}: {show(edge)}")
            edges.append((u, v))
        problem = spanning_tree_problem(n, edges)
        if problem is not None:
            problem = name_nodes(problem, edges, nodes)
            raise InstanceError(source, "edges", f"not a spanning tree of the nodes: {problem}")
        flows = checked_flows(self.flows, n, source, "flows")
        budgets = self._per_node_field("budgets", "budget", self.budgets, nodes)
        if self.root is not None and not (is_node_id(self.root) and self.root in set(nodes)):
            raise InstanceError(source, "root", f"unknown node {show(self.root)}")
        for name in ("name", "description"):
            if not isinstance(getattr(self, name), str):
                raise InstanceError(source, name, f"expected a string, got {show(getattr(self, name))}")
        if not isinstance(self.meta, Mapping):
            raise InstanceError(source, "meta", f"expected a mapping, got {show(self.meta)}")
        hops = check_limit(self.max_total_hops, source, "max_total_hops", "team movement budget")
        degrees = self.max_degree
        if isinstance(degrees, Sequence) and not isinstance(degrees, str | bytes) and not degrees:
            degrees = (None,) * n  # built without degree limits
        degrees = self._per_node_field("max_degree", "degree limit", degrees, nodes)
        for name, value in (
            ("nodes", nodes),
            ("edges", tuple(edges)),
            ("flows", flows),
            ("budgets", budgets),
            ("max_total_hops", hops),
            ("max_degree", degrees),
        ):
            object.__setattr__(self, name, value)

    def _per_node_field(self, name: str, what: str, values: Any, nodes: tuple[NodeId, ...]) -> tuple[int | None, ...]:
        """A per-node field in node order, each value a limit named ``name.<node id>``."""
        n = len(nodes)
        if isinstance(values, str | bytes) or not isinstance(values, Sequence) or len(values) != n:
            raise InstanceError(self.source, name, f"expected {n} {what}s in node order, got {show(values)}")
        return tuple(check_limit(v, self.source, f"{name}.{nodes[i]}", what) for i, v in enumerate(values))

    # ------------------------------------------------------------------ build
    @classmethod
    def from_dict(cls, data: Any, *, source: str = "<dict>", base_dir: str | Path | None = None) -> Instance:
        """Validate a decoded instance document (the JSON schema's shape).

        ``base_dir`` is where a ``flow_matrix`` side file (``"rates.npy"``) is
        looked up; default: the directory of ``source`` when it is a path, else
        the current directory.

        Raises
        ------
        InstanceError
            On any violation of ``instance.schema.json`` or of the tree rules.
        """
        return cls(**fields_from_document(data, source=source, base_dir=base_dir))

    @classmethod
    def create(
        cls,
        nodes: Sequence[NodeId],
        edges: Iterable[tuple[NodeId, NodeId]],
        *,
        flows: Mapping[tuple[NodeId, NodeId], float] | np.ndarray | None = None,
        budgets: Mapping[NodeId, int | None] | Sequence[int | None] | None = None,
        default_budget: int | None = 0,
        root: NodeId | None = None,
        name: str = "",
        source: str = "<instance>",
        meta: Mapping[str, Any] | None = None,
        max_total_hops: int | None = None,
        max_degree: Mapping[NodeId, int | None] | Sequence[int | None] | None = None,
        default_max_degree: int | None = None,
    ) -> Instance:
        """Build and validate an instance from Python objects.

        ``flows`` is a mapping ``(source, target) -> rate`` (keys are pairs) or an
        ``n x n`` matrix in node order (a numpy array or a list of rows; its
        diagonal is ignored, as it carries no cost); ``budgets`` a mapping node ->
        hops or a sequence in node order; ``max_degree`` likewise (``PROBLEM.md``
        section 9).  Node ids are kept as given (numpy integers become ``int``).

        Raises
        ------
        InstanceError
            For any bad argument: a string as ``nodes`` or as an edge, a flow key
            that is not a pair, a bool, complex, NaN, infinite, negative or
            subnormal rate, rates whose sum could overflow, a wrong shape.
        """
        doc, matrix = document_from_python(
            nodes,
            edges,
            flows=flows,
            budgets=budgets,
            default_budget=default_budget,
            root=root,
            name=name,
            source=source,
            max_total_hops=max_total_hops,
            max_degree=max_degree,
            default_max_degree=default_max_degree,
        )
        fields = fields_from_document(doc, source=source, flows=matrix)
        if meta is not None:
            fields["meta"] = dict(meta) if isinstance(meta, Mapping) else meta  # the instance refuses a non-mapping
        return cls(**fields)

    # ----------------------------------------------------------- conversions
    def to_dict(self, *, flows_as: str = "list") -> dict[str, Any]:
        """The instance as a JSON-able document that :meth:`from_dict` reads back.

        ``flows_as="list"`` writes ``flows`` (one ``{source, target, rate}`` per
        positive rate); ``"matrix"`` writes ``flow_matrix`` (``n`` rows of ``n``
        rates, node order), smaller for dense flows.
        """
        if flows_as not in ("list", "matrix"):
            raise ValueError(f"flows_as must be 'list' or 'matrix', got {flows_as!r}")
        return self._document(flows_as)

    def _document(self, flows_as: str, side_file: str = "") -> dict[str, Any]:
        nodes = list(self.nodes)
        doc: dict[str, Any] = {"name": self.name}
        if self.description:
            doc["description"] = self.description
        doc["nodes"] = nodes
        doc["edges"] = [[nodes[u], nodes[v]] for u, v in self.edges]
        if self.root is not None:
            doc["root"] = self.root
        if side_file:
            doc["flow_matrix"] = side_file
        elif flows_as == "matrix":
            doc["flow_matrix"] = self.flows.tolist()
        else:
            src, dst = np.nonzero(self.flows)
            doc["flows"] = [
                {"source": nodes[s], "target": nodes[t], "rate": float(self.flows[s, t])}
                for s, t in zip(src.tolist(), dst.tolist(), strict=True)
            ]
        doc["budgets"] = {str(nodes[i]): b for i, b in enumerate(self.budgets)}
        doc["default_budget"] = 0
        if self.max_total_hops is not None:
            doc["max_total_hops"] = self.max_total_hops
        if self.has_degree_limits:
            doc["max_degree"] = {str(nodes[i]): d for i, d in enumerate(self.max_degree) if d is not None}
        doc.update(self.meta)
        return doc

    def to_json(self, path: str | Path, *, flows_as: str = "list") -> None:
        """Write :meth:`to_dict` to ``path``.

        ``flows_as="npy"`` writes the flows to a side file ``<stem>.flows.npy``
        beside ``path`` and names it in ``flow_matrix``; ``"list"`` and
        ``"matrix"`` are as in :meth:`to_dict`.
        """
        path = Path(path)
        if flows_as == "npy":
            side = path.with_name(f"{path.stem}.flows.npy")
            np.save(side, np.asarray(self.flows), allow_pickle=False)
            doc = self._document("npy", side_file=side.name)
        else:
            doc = self.to_dict(flows_as=flows_as)
        path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")

    def with_root(self, root: NodeId) -> Instance:
        """The same instance with root ``root`` (validated)."""
        return replace(self, root=self.nodes[self.resolve(root, where="root")])

    def with_budgets(self, budgets: Mapping[NodeId, int | None] | Sequence[int | None]) -> Instance:
        """A copy with the given budgets (a mapping overrides; a sequence replaces)."""
        new = per_node(budgets, self.budgets, self._resolver, source=self.source, field="budgets", what="budget")
        return replace(self, budgets=new)

    def with_limits(
        self,
        *,
        max_total_hops: int | None = UNCHANGED,
        max_degree: Mapping[NodeId, int | None] | Sequence[int | None] | None = UNCHANGED,
        default_max_degree: int | None = UNCHANGED,
    ) -> Instance:
        """A copy with other team/degree limits (``PROBLEM.md`` section 9); arguments left out are kept.

        ``max_degree`` as a mapping overrides the given nodes, as a sequence
        replaces all; ``default_max_degree`` first sets every node's limit.

        Examples
        --------
        >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)])
        >>> lim = inst.with_limits(max_total_hops=3, default_max_degree=2, max_degree={1: None})
        >>> lim.max_total_hops, lim.max_degree
        (3, (2, None, 2))
        """
        hops = self.max_total_hops
        if max_total_hops is not UNCHANGED:
            hops = check_limit(max_total_hops, self.source, "max_total_hops", "team movement budget")
        degrees = self.max_degree
        if default_max_degree is not UNCHANGED:
            d = check_limit(default_max_degree, self.source, "default_max_degree", "degree limit")
            degrees = (d,) * self.n
        if max_degree is None:
            degrees = (None,) * self.n
        elif max_degree is not UNCHANGED:
            degrees = per_node(
                max_degree,
                degrees,
                self._resolver,
                source=self.source,
                field="max_degree",
                what="degree limit",
                hint=" (one limit for every node: default_max_degree=...)",
            )
        return limits_copy(self, hops, degrees)  # only the limits checked: a sweep makes one per point

    def _resolver(self, key: Any, where: str) -> int:
        return self.resolve(key, where=where)

    # ---------------------------------------------------------------- facts
    @cached_property
    def has_degree_limits(self) -> bool:
        """True if some node has a degree limit."""
        # cached: local search asks at every candidate move (29 M generator steps in a pass at n = 1000)
        return any(d is not None for d in self.max_degree)

    @property
    def has_limits(self) -> bool:
        """True if a team movement budget or a degree limit applies (``PROBLEM.md`` section 9)."""
        return self.max_total_hops is not None or self.has_degree_limits

    def degree_caps(self) -> np.ndarray:
        """Degree limits as integers, no limit replaced by ``n`` (a tree degree is at most ``n - 1``); a fresh copy."""
        return self._degree_caps.copy()

    @cached_property
    def _degree_caps(self) -> np.ndarray:
        return np.array([self.n if d is None else min(d, self.n) for d in self.max_degree], dtype=np.int64)

    @cached_property
    def flow_scale(self) -> float:
        """The largest symmetric requirement, a positive magnitude of the flows (1.0 when all are zero).

        Methods solve :meth:`normalized` (flows divided by this) so that no
        tolerance meets the user's unit, and scale values back by it.
        """
        top = float(self.sym_flows.max()) if self.n > 1 else 0.0
        return top if top > 0 and math.isfinite(top) else 1.0

    @cached_property
    def normalized(self) -> Instance:
        """The same instance with every flow divided by :attr:`flow_scale` (largest requirement 1)."""
        if self.flow_scale == 1.0:
            return self
        unit = replace(self, flows=frozen(self.flows / self.flow_scale))
        unit.memo.tree = self.memo.tree  # same tree: one copy of its distances
        return unit

    @property
    def n(self) -> int:
        """Number of nodes."""
        return len(self.nodes)

    @cached_property
    def index(self) -> dict[NodeId, int]:
        """Node id -> index."""
        return {node: i for i, node in enumerate(self.nodes)}

    def resolve(self, node: Any, *, where: str = "node") -> int:
        """Index of a node given by id, or by its string form (JSON object keys)."""
        if is_node_id(node) and node in self.index:
            return self.index[node]
        by_key = self._key_index.get(str(node)) if is_node_id(node) else None
        if by_key is None:
            raise InstanceError(self.source, where, f"unknown node {show(node)}")
        return by_key

    @cached_property
    def _key_index(self) -> dict[str, int]:
        return {str(node): i for i, node in enumerate(self.nodes)}

    @cached_property
    def sym_flows(self) -> np.ndarray:
        """Symmetric requirement ``S = f + f^T`` (zero diagonal)."""
        return frozen(self.flows + self.flows.T)

    @cached_property
    def total_flow(self) -> np.ndarray:
        """``total_flow[v] = sum_u S[u, v]``: what ``v`` sends plus receives."""
        return frozen(self.sym_flows.sum(axis=1))

    @cached_property
    def gi_distances(self) -> np.ndarray:
        """All-pairs hop distances in the initial tree ``Gi``."""
        tree = self.memo.tree
        if tree.gi_distances is None:
            tree.gi_distances = frozen(tree_distances(self.n, self.edges))
        return tree.gi_distances

    def budget_caps(self) -> np.ndarray:
        """Budgets as integers, unlimited replaced by ``2n`` (no movement exceeds ``2n-4``); a fresh copy."""
        return self._budget_caps.copy()

    @cached_property
    def _budget_caps(self) -> np.ndarray:
        # built once: local search asks for it at every move (3 ms a call at n = 5000)
        cap = 2 * self.n
        return np.array([cap if b is None else min(b, cap) for b in self.budgets], dtype=np.int64)

    def root_index(self, root: NodeId | None = None) -> int:
        """Index of ``root`` (default: the instance's root)."""
        if root is None:
            root = self.root
        if root is None:
            raise InstanceError(self.source, "root", "the instance names no root; pass one (--root ID|random|best)")
        return self.resolve(root, where="root")

    def initial_parent(self, root: int) -> np.ndarray:
        """Parent array of ``Gi`` rooted at index ``root`` (a fresh copy; the last few roots' are kept in the memo)."""
        kept = self.memo.tree.parents
        if root not in kept:
            if len(kept) >= _KEPT_PARENTS:  # root="best" asks for many roots: keep memory O(n)
                del kept[next(iter(kept))]
            kept[root] = frozen(root_tree(self.n, self.edges, root))
        return kept[root].copy()

    def label(self, i: int) -> NodeId:
        """The user's id of node index ``i``."""
        return self.nodes[i]

    # ------------------------------------------------------------ for people
    def __repr__(self) -> str:
        """Name, size, root and source; never the flows (``str()`` says more)."""
        return f"Instance(name={self.name!r}, n={self.n}, root={self.root!r}, source={self.source!r})"

    def __str__(self) -> str:
        """A few lines: the nodes, the root, the budgets, the limits, the flows' total (never the matrix), the file.

        Examples
        --------
        >>> print(Instance.create(["a", "b", "c"], [("a", "b"), ("b", "c")], flows={("a", "c"): 1.5},
        ...                       budgets={"c": 2}, root="a", name="line"))
        Instance line (n = 3)
          nodes    3: a, b, c
          root     a
          budgets  0 to 2 hops
          limits   none
          flows    total 1.5 over 1 positive rates
        """
        from ...present.text import instance_rows, text_block

        return text_block(f"Instance {self.name or self.source} (n = {self.n})", instance_rows(self))

    def _repr_html_(self) -> str:
        """Jupyter's display: :meth:`__str__`'s facts as a small table."""
        from ...present.text import html_block, instance_rows

        return html_block(f"Instance {self.name or self.source} (n = {self.n})", instance_rows(self))


def read_instance(path: str | Path) -> Instance:
    """Read and validate a JSON instance file.

    A ``flow_matrix`` side file is looked up relative to the instance file.

    Raises
    ------
    InstanceError
        If the file cannot be read, is not JSON, or breaks a rule of the schema.
    """
    return Instance.from_dict(load_json(path, "instance"), source=str(path), base_dir=Path(path).parent)


def read_ocst(
    path: str | Path,
    *,
    tree: Sequence[tuple[int, int]] | None = None,
    root: int | str | None = None,
    budgets: Sequence[int | None] | int | None = None,
    hmax: int | None = None,
    seed: int = 0,
) -> Instance:
    """Read an OCST benchmark file (``n``, lengths, requirements) as an instance.

    The requirement matrix becomes the flows (the lengths are ignored: links count
    one hop).  Nodes are ``0..n-1``.  What the file lacks is given or drawn with
    ``seed``: ``tree`` (edges; default a uniform random tree), ``root`` (an id,
    ``"random"``, or ``None`` to leave it open), ``budgets`` (one value for all,
    or one per node; default: ``U{0..hmax}`` i.i.d. when ``hmax`` is given, else
    unlimited).

    Raises
    ------
    InstanceError
        If the file cannot be read as UTF-8 text, is not ``n`` followed by two
        ``n x n`` matrices of numbers, or a requirement breaks a rate rule
        (finite, non-negative, normal, no overflow: see :class:`Instance`).
    """
    source = str(path)
    flows = read_ocst_requirements(path)
    n = len(flows)
    rng = np.random.default_rng(seed)
    edges = list(tree) if tree is not None else random_tree_edges(n, rng)
    if root == "random":
        root = int(rng.integers(n))
    if budgets is None:
        if hmax is None:
            budget_list: list[int | None] = [None] * n
        else:
            budget_list = [int(b) for b in rng.integers(0, hmax + 1, size=n)]
    elif isinstance(budgets, int):
        budget_list = [budgets] * n
    else:
        budget_list = list(budgets)
    gen = {"generator": {"kind": "ocst", "file": Path(path).name, "seed": seed, "hmax": hmax}}
    return Instance.create(
        list(range(n)),
        edges,
        flows=flows,
        budgets=budget_list,
        root=root,
        name=Path(path).stem,
        source=source,
        meta=gen,
    )
