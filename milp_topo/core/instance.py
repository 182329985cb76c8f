"""Problem instances: the initial tree, the flows, the budgets and the root.

An :class:`Instance` is immutable and keeps the user's node ids; every solver works
on node *indices* ``0..n-1`` (positions in :attr:`Instance.nodes`) and every output
maps them back.  All input paths (JSON instance files, OCST benchmark files, Python
calls) go through one validator, so every bad input gets one
:class:`InstanceError` naming the source, the field and the offending value.

References
----------
.. [1] ``PROBLEM.md`` section 1 (the instance), section 6 (root choice).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InstanceError
from .trees import random_tree_edges, root_tree, spanning_tree_problem, tree_distances

__all__ = [
    "NodeId",
    "Instance",
    "InstanceError",
    "read_instance",
    "read_ocst",
    "read_tree",
    "node_sort_key",
    "SCHEMA_PATH",
]

NodeId = str | int
SCHEMA_PATH = Path(__file__).parent.parent / "schema" / "instance.schema.json"

_TOP_LEVEL_KEYS = {
    "$schema",
    "name",
    "description",
    "nodes",
    "edges",
    "root",
    "flows",
    "budgets",
    "default_budget",
    "generator",
    "known_optimum",
    "max_total_hops",
    "max_degree",
    "default_max_degree",
}
_REQUIRED_KEYS = ("nodes", "edges")
_FLOW_KEYS = {"source", "target", "rate"}


def node_sort_key(node: NodeId) -> tuple[int, int | str]:
    """Order of node ids used for prefix labels: integers numerically, then strings."""
    return (0, node) if isinstance(node, int) else (1, node)


def _is_node_id(value: Any) -> bool:
    return isinstance(value, str | int) and not isinstance(value, bool)


def _check_budget(value: Any, source: str, where: str) -> int | None:
    """A budget is a non-negative integer (``2`` or ``2.0``) or ``None`` (unlimited)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer):
        raise InstanceError(source, where, f"budget must be a non-negative integer or null, got {value!r}")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise InstanceError(source, where, f"budget must be a non-negative integer or null, got {value!r}")
    if value < 0:
        raise InstanceError(source, where, f"budget must be non-negative, got {value!r}")
    return int(value)


def _check_limit(value: Any, source: str, where: str, what: str) -> int | None:
    """A limit (team hops, degree) is a non-negative integer (``3`` or ``3.0``) or ``None`` (no limit)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer):
        raise InstanceError(source, where, f"{what} must be a non-negative integer or null, got {value!r}")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise InstanceError(source, where, f"{what} must be a non-negative integer or null, got {value!r}")
    if value < 0:
        raise InstanceError(source, where, f"{what} must be non-negative, got {value!r}")
    return int(value)


_UNCHANGED: Any = object()


def _check_rate(value: Any, source: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InstanceError(source, where, f"rate must be a number, got {value!r}")
    rate = float(value)
    if not math.isfinite(rate):
        raise InstanceError(source, where, f"rate must be finite, got {value!r}")
    if rate < 0:
        raise InstanceError(source, where, f"rate must be non-negative, got {value!r}")
    return rate


@dataclass(frozen=True, eq=False)
class Instance:
    """A rooted movement-constrained topology problem (``PROBLEM.md`` section 1).

    Build one with :meth:`from_dict`, :meth:`create`, :func:`read_instance` or
    :func:`read_ocst`; those validate.  The fields are indices into :attr:`nodes`.

    Attributes
    ----------
    nodes : tuple
        The user's node ids (``str`` or ``int``), in file order.
    edges : tuple of (int, int)
        The initial tree ``Gi`` as index pairs.
    flows : numpy.ndarray
        ``flows[u, v]`` is the rate ``f(u, v)`` from ``u`` to ``v`` (zero diagonal).
    budgets : tuple of (int or None)
        Hop budget ``h(v)`` per node; ``None`` is unlimited.
    root : node id or None
        The root, if the instance fixes one.
    max_total_hops : int or None
        Team movement budget ``H_total``: ``sum m(v) <= H_total`` (``PROBLEM.md``
        section 9); ``None``: no team budget.
    max_degree : tuple of (int or None)
        Degree limit ``deg_max(v)`` per node index (neighbours in ``Gf``);
        ``None``: no limit.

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

    def __post_init__(self) -> None:
        if not self.max_degree:  # built without degree limits
            object.__setattr__(self, "max_degree", (None,) * len(self.nodes))

    # ------------------------------------------------------------------ build
    @classmethod
    def from_dict(cls, data: Any, *, source: str = "<dict>") -> Instance:
        """Validate a decoded instance document (the JSON schema's shape).

        Raises
        ------
        InstanceError
            On any violation of ``instance.schema.json`` or of the tree rules.
        """
        if not isinstance(data, Mapping):
            raise InstanceError(source, "<top level>", f"expected a JSON object, got {type(data).__name__}")
        unknown = sorted(set(data) - _TOP_LEVEL_KEYS)
        if unknown:
            raise InstanceError(
                source,
                unknown[0],
                f"unknown top-level key {unknown[0]!r} (allowed: {', '.join(sorted(_TOP_LEVEL_KEYS))})",
            )
        for key in _REQUIRED_KEYS:
            if key not in data:
                raise InstanceError(source, key, "missing required field")

        raw_nodes = data["nodes"]
        if not isinstance(raw_nodes, list) or not raw_nodes:
            raise InstanceError(source, "nodes", f"expected a non-empty list of node ids, got {raw_nodes!r}")
        index: dict[NodeId, int] = {}
        keys: dict[str, int] = {}
        for i, node in enumerate(raw_nodes):
            if not _is_node_id(node):
                raise InstanceError(source, f"nodes[{i}]", f"node id must be a string or an integer, got {node!r}")
            if node in index or str(node) in keys:
                raise InstanceError(source, f"nodes[{i}]", f"duplicate node {node!r}")
            index[node] = i
            keys[str(node)] = i
        nodes = tuple(raw_nodes)
        n = len(nodes)

        def lookup(value: Any, where: str) -> int:
            if _is_node_id(value) and value in index:
                return index[value]
            raise InstanceError(source, where, f"unknown node {value!r}")

        raw_edges = data["edges"]
        if not isinstance(raw_edges, list):
            raise InstanceError(source, "edges", f"expected a list of [u, v] pairs, got {raw_edges!r}")
        edges: list[tuple[int, int]] = []
        for i, edge in enumerate(raw_edges):
            if not isinstance(edge, list | tuple) or len(edge) != 2:
                raise InstanceError(source, f"edges[{i}]", f"expected a pair [u, v], got {edge!r}")
            u = lookup(edge[0], f"edges[{i}]")
            v = lookup(edge[1], f"edges[{i}]")
            if u == v:
                raise InstanceError(source, f"edges[{i}]", f"self-loop {list(edge)!r}")
            edges.append((u, v))
        problem = spanning_tree_problem(n, edges)
        if problem is not None:
            raise InstanceError(source, "edges", f"not a spanning tree of the nodes: {_named(problem, edges, nodes)}")

        flows = np.zeros((n, n), dtype=float)
        raw_flows = data.get("flows", [])
        if not isinstance(raw_flows, list):
            raise InstanceError(source, "flows", f"expected a list of {{source, target, rate}}, got {raw_flows!r}")
        for i, item in enumerate(raw_flows):
            where = f"flows[{i}]"
            if not isinstance(item, Mapping):
                raise InstanceError(source, where, f"expected {{source, target, rate}}, got {item!r}")
            extra = sorted(set(item) - _FLOW_KEYS)
            if extra:
                raise InstanceError(source, f"{where}.{extra[0]}", f"unknown key {extra[0]!r}")
            for key in ("source", "target", "rate"):
                if key not in item:
                    raise InstanceError(source, f"{where}.{key}", "missing required field")
            s = lookup(item["source"], f"{where}.source")
            t = lookup(item["target"], f"{where}.target")
            if s == t:
                raise InstanceError(source, where, f"flow from node {item['source']!r} to itself")
            if flows[s, t] != 0:
                raise InstanceError(source, where, f"duplicate flow {item['source']!r} -> {item['target']!r}")
            flows[s, t] = _check_rate(item["rate"], source, f"{where}.rate")

        default = _check_budget(data.get("default_budget", 0), source, "default_budget")
        budgets: list[int | None] = [default] * n
        raw_budgets = data.get("budgets", {})
        if not isinstance(raw_budgets, Mapping):
            raise InstanceError(source, "budgets", f"expected an object node -> hops, got {raw_budgets!r}")
        for key, value in raw_budgets.items():
            if str(key) not in keys:
                raise InstanceError(source, f"budgets.{key}", f"unknown node {key!r}")
            budgets[keys[str(key)]] = _check_budget(value, source, f"budgets.{key}")

        root = data.get("root")
        if root is not None:
            root = nodes[lookup(root, "root")]

        max_total_hops = _check_limit(data.get("max_total_hops"), source, "max_total_hops", "team movement budget")
        default_degree = _check_limit(data.get("default_max_degree"), source, "default_max_degree", "degree limit")
        degrees: list[int | None] = [default_degree] * n
        raw_degrees = data.get("max_degree", {})
        if raw_degrees is None:
            raw_degrees = {}
        if not isinstance(raw_degrees, Mapping):
            raise InstanceError(source, "max_degree", f"expected an object node -> degree limit, got {raw_degrees!r}")
        for key, value in raw_degrees.items():
            if str(key) not in keys:
                raise InstanceError(source, f"max_degree.{key}", f"unknown node {key!r}")
            degrees[keys[str(key)]] = _check_limit(value, source, f"max_degree.{key}", "degree limit")

        name = data.get("name", "")
        if not isinstance(name, str):
            raise InstanceError(source, "name", f"expected a string, got {name!r}")
        description = data.get("description", "")
        if isinstance(description, list):
            description = "\n".join(map(str, description))
        if not isinstance(description, str):
            raise InstanceError(source, "description", f"expected a string or list of strings, got {description!r}")
        meta = {k: data[k] for k in ("generator", "known_optimum") if k in data}
        return cls(
            nodes=nodes,
            edges=tuple(edges),
            flows=_frozen(flows),
            budgets=tuple(budgets),
            root=root,
            name=name or Path(source).stem,
            description=description,
            source=source,
            meta=meta,
            max_total_hops=max_total_hops,
            max_degree=tuple(degrees),
        )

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

        ``flows`` is a mapping ``(source, target) -> rate`` or an ``n x n`` matrix
        in node order; ``budgets`` a mapping node -> hops or a sequence in node
        order; ``max_degree`` likewise (``PROBLEM.md`` section 9).  Node ids are
        kept as given.
        """
        nodes = list(nodes)
        doc: dict[str, Any] = {
            "name": name,
            "nodes": nodes,
            "edges": [list(e) for e in edges],
            "default_budget": default_budget,
        }
        matrix = None
        if isinstance(flows, np.ndarray):
            matrix = flows
        elif flows is not None:
            doc["flows"] = [{"source": s, "target": t, "rate": r} for (s, t), r in flows.items()]
        if budgets is not None:
            if isinstance(budgets, Mapping):
                doc["budgets"] = {str(k): v for k, v in budgets.items()}
            else:
                if len(budgets) != len(nodes):
                    raise InstanceError(source, "budgets", f"expected {len(nodes)} budgets, got {len(budgets)}")
                doc["budgets"] = {str(k): v for k, v in zip(nodes, budgets, strict=True)}
        if root is not None:
            doc["root"] = root
        doc["max_total_hops"] = max_total_hops
        doc["default_max_degree"] = default_max_degree
        if max_degree is not None:
            doc["max_degree"] = _per_node(max_degree, nodes, source, "max_degree")
        inst = cls.from_dict(doc, source=source)
        if matrix is not None:
            inst = replace(inst, flows=_check_matrix(matrix, len(nodes), source, "flows"))
        if meta:
            inst = replace(inst, meta=dict(meta))
        return inst

    # ----------------------------------------------------------- conversions
    def to_dict(self) -> dict[str, Any]:
        """The instance as a JSON-able document that :meth:`from_dict` reads back."""
        nodes = list(self.nodes)
        doc: dict[str, Any] = {"name": self.name}
        if self.description:
            doc["description"] = self.description
        doc["nodes"] = nodes
        doc["edges"] = [[nodes[u], nodes[v]] for u, v in self.edges]
        if self.root is not None:
            doc["root"] = self.root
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

    def to_json(self, path: str | Path) -> None:
        """Write :meth:`to_dict` to ``path``."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")

    def with_root(self, root: NodeId) -> Instance:
        """The same instance with root ``root`` (validated)."""
        return replace(self, root=self.nodes[self.resolve(root, where="root")])

    def with_budgets(self, budgets: Mapping[NodeId, int | None] | Sequence[int | None]) -> Instance:
        """A copy with the given budgets (a mapping overrides; a sequence replaces)."""
        if isinstance(budgets, Mapping):
            new = list(self.budgets)
            for k, v in budgets.items():
                new[self.resolve(k, where=f"budgets.{k}")] = _check_budget(v, self.source, f"budgets.{k}")
        else:
            if len(budgets) != self.n:
                raise InstanceError(self.source, "budgets", f"expected {self.n} budgets, got {len(budgets)}")
            new = [_check_budget(v, self.source, f"budgets[{i}]") for i, v in enumerate(budgets)]
        return replace(self, budgets=tuple(new))

    def with_limits(
        self,
        *,
        max_total_hops: int | None = _UNCHANGED,
        max_degree: Mapping[NodeId, int | None] | Sequence[int | None] | None = _UNCHANGED,
        default_max_degree: int | None = _UNCHANGED,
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
        if max_total_hops is not _UNCHANGED:
            hops = _check_limit(max_total_hops, self.source, "max_total_hops", "team movement budget")
        degrees = list(self.max_degree)
        if default_max_degree is not _UNCHANGED:
            d = _check_limit(default_max_degree, self.source, "default_max_degree", "degree limit")
            degrees = [d] * self.n
        if max_degree is not _UNCHANGED:
            if max_degree is None:
                degrees = [None] * self.n
            elif isinstance(max_degree, Mapping):
                for k, v in max_degree.items():
                    degrees[self.resolve(k, where=f"max_degree.{k}")] = _check_limit(
                        v, self.source, f"max_degree.{k}", "degree limit"
                    )
            else:
                if isinstance(max_degree, str | bytes) or len(max_degree) != self.n:
                    raise InstanceError(
                        self.source, "max_degree", f"expected {self.n} degree limits, got {max_degree!r}"
                    )
                degrees = [
                    _check_limit(v, self.source, f"max_degree[{i}]", "degree limit") for i, v in enumerate(max_degree)
                ]
        return replace(self, max_total_hops=hops, max_degree=tuple(degrees))

    # ---------------------------------------------------------------- facts
    @property
    def has_degree_limits(self) -> bool:
        """True if some node has a degree limit."""
        return any(d is not None for d in self.max_degree)

    @property
    def has_limits(self) -> bool:
        """True if a team movement budget or a degree limit applies (``PROBLEM.md`` section 9)."""
        return self.max_total_hops is not None or self.has_degree_limits

    def degree_caps(self) -> np.ndarray:
        """Degree limits as integers, no limit replaced by ``n`` (a tree degree is at most ``n - 1``)."""
        return np.array([self.n if d is None else min(d, self.n) for d in self.max_degree], dtype=np.int64)

    @cached_property
    def flow_scale(self) -> float:
        """A positive magnitude of the flows: the largest symmetric requirement (1.0 when all are zero).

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
        return replace(self, flows=_frozen(self.flows / self.flow_scale))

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
        if _is_node_id(node) and node in self.index:
            return self.index[node]
        by_key = self._key_index.get(str(node)) if _is_node_id(node) else None
        if by_key is None:
            raise InstanceError(self.source, where, f"unknown node {node!r}")
        return by_key

    @cached_property
    def _key_index(self) -> dict[str, int]:
        return {str(node): i for i, node in enumerate(self.nodes)}

    @cached_property
    def sym_flows(self) -> np.ndarray:
        """Symmetric requirement ``S = f + f^T`` (zero diagonal)."""
        return _frozen(self.flows + self.flows.T)

    @cached_property
    def total_flow(self) -> np.ndarray:
        """``total_flow[v] = sum_u S[u, v]``: what ``v`` sends plus receives."""
        return _frozen(self.sym_flows.sum(axis=1))

    @cached_property
    def gi_distances(self) -> np.ndarray:
        """All-pairs hop distances in the initial tree ``Gi``."""
        return _frozen(tree_distances(self.n, self.edges))

    def budget_caps(self) -> np.ndarray:
        """Budgets as integers, unlimited replaced by ``2n`` (no movement exceeds ``2n-4``)."""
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
        """Parent array of ``Gi`` rooted at index ``root``."""
        return root_tree(self.n, self.edges, root)

    def label(self, i: int) -> NodeId:
        """The user's id of node index ``i``."""
        return self.nodes[i]


def _named(problem: str, edges: list[tuple[int, int]], nodes: tuple[NodeId, ...]) -> str:
    """Replace index pairs in a tree diagnostic with the user's ids."""
    for u, v in edges:
        problem = problem.replace(f"({u}, {v})", f"[{nodes[u]!r}, {nodes[v]!r}]")
        problem = problem.replace(f"({min(u, v)}, {max(u, v)})", f"[{nodes[u]!r}, {nodes[v]!r}]")
    return re.sub(r"node index (\d+)", lambda m: f"node {nodes[int(m.group(1))]!r}", problem)


def _per_node(values: Any, nodes: list[NodeId], source: str, where: str) -> dict[str, Any]:
    """A mapping or a node-order sequence of per-node values, as the document's ``{id: value}``."""
    if isinstance(values, Mapping):
        return {str(k): v for k, v in values.items()}
    if isinstance(values, str | bytes) or not isinstance(values, Sequence) or len(values) != len(nodes):
        raise InstanceError(source, where, f"expected a mapping or {len(nodes)} values in node order, got {values!r}")
    return {str(k): v for k, v in zip(nodes, values, strict=True)}


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


def _check_matrix(matrix: Any, n: int, source: str, where: str) -> np.ndarray:
    a = np.asarray(matrix, dtype=float)
    if a.shape != (n, n):
        raise InstanceError(source, where, f"expected a {n} x {n} matrix, got shape {a.shape}")
    bad = np.argwhere(~np.isfinite(a))
    if len(bad):
        i, j = bad[0]
        raise InstanceError(source, f"{where}[{i}][{j}]", f"rate must be finite, got {a[i, j]!r}")
    bad = np.argwhere(a < 0)
    if len(bad):
        i, j = bad[0]
        raise InstanceError(source, f"{where}[{i}][{j}]", f"rate must be non-negative, got {a[i, j]!r}")
    a = a.copy()
    np.fill_diagonal(a, 0.0)
    return _frozen(a)


def _load_json(path: str | Path, what: str) -> Any:
    source = str(path)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise InstanceError(source, "<file>", f"cannot read {what}: {exc.strerror or exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InstanceError(
            source, "<file>", f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None


def read_instance(path: str | Path) -> Instance:
    """Read and validate a JSON instance file.

    Raises
    ------
    InstanceError
        If the file cannot be read, is not JSON, or breaks a rule of the schema.
    """
    return Instance.from_dict(_load_json(path, "instance"), source=str(path))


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
        If the file is not ``n`` followed by two ``n x n`` matrices of numbers.
    """
    source = str(path)
    try:
        tokens = Path(path).read_text().split()
    except OSError as exc:
        raise InstanceError(source, "<file>", f"cannot read OCST file: {exc.strerror or exc}") from None
    if not tokens:
        raise InstanceError(source, "n", "empty file")
    try:
        n = int(tokens[0])
    except ValueError:
        raise InstanceError(source, "n", f"expected the node count, got {tokens[0]!r}") from None
    if n < 1:
        raise InstanceError(source, "n", f"node count must be positive, got {n}")
    if len(tokens) != 1 + 2 * n * n:
        raise InstanceError(
            source, "<file>", f"expected n={n} then two {n}x{n} matrices ({1 + 2 * n * n} numbers), got {len(tokens)}"
        )
    try:
        values = np.array([float(t) for t in tokens[1:]], dtype=float)
    except ValueError as exc:
        raise InstanceError(source, "<file>", f"non-numeric entry: {exc}") from None
    req = values[n * n :].reshape(n, n)
    flows = _check_matrix(req, n, source, "requirements")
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


def read_tree(path: str | Path, instance: Instance) -> tuple[list[tuple[NodeId, NodeId]], NodeId | None]:
    """Read a final tree: a JSON object with ``edges`` or with ``parent``.

    ``parent`` maps node -> parent (root -> ``null``), as ``solve --json`` writes
    it; the whole ``solve --json`` output is accepted.  Returns the tree's edges
    and the root the file names (``root`` key or the
    ``parent`` entry that is ``null``), or ``None``; both in the user's node ids.

    Raises
    ------
    InstanceError
        If the file is not a spanning tree of the instance's nodes.
    """
    source = str(path)
    doc = _load_json(path, "tree")
    return tree_from_document(doc, instance, source=source)


def tree_from_document(
    doc: Any, instance: Instance, *, source: str = "<tree>"
) -> tuple[list[tuple[NodeId, NodeId]], NodeId | None]:
    """Validate a decoded tree document; see :func:`read_tree`."""
    if not isinstance(doc, Mapping) or ("edges" not in doc and "parent" not in doc):
        raise InstanceError(source, "<top level>", "expected a JSON object with 'edges' or 'parent'")

    def lookup(value: Any, where: str) -> int:
        try:
            return instance.resolve(value, where=where)
        except InstanceError as exc:
            raise InstanceError(source, where, exc.problem) from None

    root: int | None = None
    edges: list[tuple[int, int]] = []
    if "parent" in doc:
        parent = doc["parent"]
        if not isinstance(parent, Mapping):
            raise InstanceError(source, "parent", f"expected an object node -> parent, got {parent!r}")
        seen: set[int] = set()
        for key, value in parent.items():
            v = lookup(key, f"parent.{key}")
            if v in seen:
                raise InstanceError(source, f"parent.{key}", f"duplicate node {key!r}")
            seen.add(v)
            if value is None:
                if root is not None:
                    raise InstanceError(source, f"parent.{key}", "a second node with parent null (two roots)")
                root = v
            else:
                u = lookup(value, f"parent.{key}")
                if u == v:
                    raise InstanceError(source, f"parent.{key}", f"self-loop: {key!r} is its own parent")
                edges.append((u, v))
        missing = [instance.nodes[i] for i in range(instance.n) if i not in seen]
        if missing:
            raise InstanceError(source, "parent", f"missing node {missing[0]!r}")
    else:
        raw = doc["edges"]
        if not isinstance(raw, list):
            raise InstanceError(source, "edges", f"expected a list of [u, v] pairs, got {raw!r}")
        for i, edge in enumerate(raw):
            if not isinstance(edge, list | tuple) or len(edge) != 2:
                raise InstanceError(source, f"edges[{i}]", f"expected a pair [u, v], got {edge!r}")
            u, v = lookup(edge[0], f"edges[{i}]"), lookup(edge[1], f"edges[{i}]")
            if u == v:
                raise InstanceError(source, f"edges[{i}]", f"self-loop {list(edge)!r}")
            edges.append((u, v))
    problem = spanning_tree_problem(instance.n, edges)
    if problem is not None:
        raise InstanceError(
            source,
            "parent" if "parent" in doc else "edges",
            f"not a spanning tree of the instance's nodes: {_named(problem, edges, instance.nodes)}",
        )
    if "root" in doc and doc["root"] is not None:
        named = lookup(doc["root"], "root")
        if root is not None and named != root:
            raise InstanceError(source, "root", f"root {doc['root']!r} differs from the parent map's root")
        root = named
    nodes = instance.nodes
    return [(nodes[u], nodes[v]) for u, v in edges], (None if root is None else nodes[root])
