"""Problem instances: the initial tree, the flows, the budgets and the root.

An :class:`Instance` is immutable and keeps the user's node ids; every solver works
on node *indices* ``0..n-1`` (positions in :attr:`Instance.nodes`) and every output
maps them back.  All input paths (JSON instance files, OCST benchmark files, Python
calls, ``dataclasses.replace``) go through one validator, so every bad input gets
one :class:`InstanceError` naming the source, the field and the offending value,
never a traceback: bad bytes, empty files, directories, deep nesting and extreme
numbers included.

Dense flows can be given as ``flow_matrix``: ``n`` rows in node order inline, or
a ``.npy``/``.csv`` side file next to the instance file, read without one Python
object per rate.

References
----------
.. [1] ``PROBLEM.md`` section 1 (the instance), section 6 (root choice).
"""

from __future__ import annotations

import json
import math
import re
import reprlib
import sys
import warnings
import weakref
from collections.abc import Callable, Iterable, Mapping, Sequence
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
    "load_json",
    "node_sort_key",
    "SCHEMA_PATH",
    "SMALLEST_RATE",
    "MAX_RATE_RATIO",
    "MAX_LIMIT",
    "MAX_NODES",
]

NodeId = str | int
SCHEMA_PATH = Path(__file__).parent.parent / "schema" / "instance.schema.json"

#: The smallest positive rate accepted: the smallest normal double (``2.2e-308``).
#: Subnormal rates have fewer significant bits than any other rate, so scaling
#: them (see :attr:`Instance.normalized`) would change their value.
SMALLEST_RATE = sys.float_info.min
#: Largest ratio of the largest requirement ``max S`` to the smallest positive
#: rate: ``1 / SMALLEST_RATE`` (``4.5e307``), so that every rate divided by
#: ``max S`` is still a normal double.
MAX_RATE_RATIO = 1.0 / SMALLEST_RATE
#: Largest integer budget or limit: ``2**53``, the last integer every solver's
#: double holds exactly (use ``null`` for "no limit").
MAX_LIMIT = 2**53
#: Largest team accepted: every method holds a few ``n x n`` matrices (flows, the
#: symmetric requirement, Gi's distances, ancestor matrices), 200 MB each at
#: ``n = 5000``; past that the 24 GB machines this is built for would not hold them.
MAX_NODES = 5000

_TOP_LEVEL_KEYS = {
    "$schema",
    "name",
    "description",
    "nodes",
    "edges",
    "root",
    "flows",
    "flow_matrix",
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
_MATRIX_FILES = (".npy", ".csv")

_repr = reprlib.Repr()
_repr.maxlevel = 3
_repr.maxstring = 60
_repr.maxlong = 40
_repr.maxother = 60


def _show(value: Any) -> str:
    """A short, bounded ``repr`` for messages (never deep recursion, never a huge line)."""
    if isinstance(value, np.generic):
        value = value.item()
    return _repr.repr(value)


def node_sort_key(node: NodeId) -> tuple[int, int | str]:
    """Order of node ids used for prefix labels: integers numerically, then strings."""
    return (0, node) if isinstance(node, int) else (1, node)


def _is_node_id(value: Any) -> bool:
    return isinstance(value, str | int) and not isinstance(value, bool)


def _is_integral(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _check_budget(value: Any, source: str, where: str) -> int | None:
    """A budget is a non-negative integer (``2`` or ``2.0``) or ``None`` (unlimited)."""
    return _check_limit(value, source, where, "budget")


def _check_limit(value: Any, source: str, where: str, what: str) -> int | None:
    """A limit (budget, team hops, degree): a non-negative integer (``3`` or ``3.0``) up to
    :data:`MAX_LIMIT`, or ``None`` (no limit)."""
    if value is None:
        return None
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer):
        raise InstanceError(source, where, f"{what} must be a non-negative integer or null, got {_show(value)}")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise InstanceError(source, where, f"{what} must be a non-negative integer or null, got {_show(value)}")
    if value < 0:
        raise InstanceError(source, where, f"{what} must be non-negative, got {_show(value)}")
    if value > MAX_LIMIT:
        raise InstanceError(source, where, f"{what} must be at most 2**53 (null for no limit), got {_show(value)}")
    return int(value)


_UNCHANGED: Any = object()


def _check_rate(value: Any, source: str, where: str) -> float:
    """One rate: a real, finite, non-negative number that is 0 or a normal double."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
        raise InstanceError(source, where, f"rate must be a number, got {_show(value)}")
    try:
        rate = float(value)
    except OverflowError:  # an integer past 1.8e308
        raise InstanceError(source, where, f"rate must be finite, got {_show(value)}") from None
    if not math.isfinite(rate):
        raise InstanceError(source, where, f"rate must be finite, got {_show(value)}")
    if rate < 0:
        raise InstanceError(source, where, f"rate must be non-negative, got {_show(value)}")
    if 0 < rate < SMALLEST_RATE:
        raise InstanceError(
            source,
            where,
            f"rate {_show(rate)} is below the smallest normal float {SMALLEST_RATE!r} (give 0 or scale up)",
        )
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

    def __post_init__(self) -> None:
        """Check every invariant, however the instance was built (``dataclasses.replace`` too).

        Costs ``O(n^2)`` numpy work for the flows (skipped when they are an array
        this module already checked) and ``O(n)`` Python work for the rest.
        """
        source = self.source
        if not isinstance(source, str):
            raise InstanceError("<instance>", "source", f"expected a string, got {_show(source)}")
        nodes = self.nodes
        if isinstance(nodes, str | bytes) or not isinstance(nodes, Sequence) or not nodes:
            raise InstanceError(source, "nodes", f"expected a non-empty sequence of node ids, got {_show(nodes)}")
        keys: set[str] = set()
        for i, node in enumerate(nodes):
            if not _is_node_id(node):
                raise InstanceError(source, f"nodes[{i}]", f"node id must be a string or an integer, got {_show(node)}")
            if str(node) in keys:
                raise InstanceError(source, f"nodes[{i}]", f"duplicate node {_show(node)}")
            keys.add(str(node))
        nodes = tuple(nodes)
        n = len(nodes)
        if n > MAX_NODES:
            raise InstanceError(
                source,
                "nodes",
                f"{n} nodes: at most {MAX_NODES} are supported (each n x n matrix would take "
                f"{8 * n * n / 2**30:.1f} GiB)",
            )
        edges: list[tuple[int, int]] = []
        for i, edge in enumerate(self.edges):
            if not isinstance(edge, tuple | list) or len(edge) != 2 or not all(_is_integral(x) for x in edge):
                raise InstanceError(source, f"edges[{i}]", f"expected a pair of node indices, got {_show(edge)}")
            u, v = int(edge[0]), int(edge[1])
            if not (0 <= u < n and 0 <= v < n):
                raise InstanceError(source, f"edges[{i}]", f"node index out of range 0..{n - 1}: {_show(edge)}")
            edges.append((u, v))
        problem = spanning_tree_problem(n, edges)
        if problem is not None:
            raise InstanceError(source, "edges", f"not a spanning tree of the nodes: {_named(problem, edges, nodes)}")
        flows = _checked_flows(self.flows, n, source, "flows")
        budgets = self.budgets
        if isinstance(budgets, str | bytes) or not isinstance(budgets, Sequence) or len(budgets) != n:
            raise InstanceError(source, "budgets", f"expected {n} budgets in node order, got {_show(budgets)}")
        budgets = tuple(_check_budget(b, source, f"budgets.{nodes[i]}") for i, b in enumerate(budgets))
        if self.root is not None and not (_is_node_id(self.root) and self.root in set(nodes)):
            raise InstanceError(source, "root", f"unknown node {_show(self.root)}")
        for name in ("name", "description"):
            if not isinstance(getattr(self, name), str):
                raise InstanceError(source, name, f"expected a string, got {_show(getattr(self, name))}")
        if not isinstance(self.meta, Mapping):
            raise InstanceError(source, "meta", f"expected a mapping, got {_show(self.meta)}")
        hops = _check_limit(self.max_total_hops, source, "max_total_hops", "team movement budget")
        degrees = self.max_degree
        if isinstance(degrees, Sequence) and not isinstance(degrees, str | bytes) and not degrees:
            degrees = (None,) * n  # built without degree limits
        if isinstance(degrees, str | bytes) or not isinstance(degrees, Sequence) or len(degrees) != n:
            raise InstanceError(source, "max_degree", f"expected {n} degree limits in node order, got {_show(degrees)}")
        degrees = tuple(
            _check_limit(d, source, f"max_degree.{nodes[i]}", "degree limit") for i, d in enumerate(degrees)
        )
        for name, value in (
            ("nodes", nodes),
            ("edges", tuple(edges)),
            ("flows", flows),
            ("budgets", budgets),
            ("max_total_hops", hops),
            ("max_degree", degrees),
        ):
            object.__setattr__(self, name, value)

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
        if not isinstance(data, Mapping):
            raise InstanceError(source, "<top level>", f"expected a JSON object, got {type(data).__name__}")
        unknown = sorted(set(data) - _TOP_LEVEL_KEYS)
        if unknown:
            raise InstanceError(
                source,
                unknown[0],
                f"unknown top-level key {_show(unknown[0])} (allowed: {', '.join(sorted(_TOP_LEVEL_KEYS))})",
            )
        for key in _REQUIRED_KEYS:
            if key not in data:
                raise InstanceError(source, key, "missing required field")

        raw_nodes = data["nodes"]
        if not isinstance(raw_nodes, list) or not raw_nodes:
            raise InstanceError(source, "nodes", f"expected a non-empty list of node ids, got {_show(raw_nodes)}")
        if len(raw_nodes) > MAX_NODES:
            raise InstanceError(source, "nodes", f"{len(raw_nodes)} nodes: at most {MAX_NODES} are supported")
        index: dict[NodeId, int] = {}
        keys: dict[str, int] = {}
        for i, node in enumerate(raw_nodes):
            if not _is_node_id(node):
                raise InstanceError(source, f"nodes[{i}]", f"node id must be a string or an integer, got {_show(node)}")
            if node in index or str(node) in keys:
                raise InstanceError(source, f"nodes[{i}]", f"duplicate node {_show(node)}")
            index[node] = i
            keys[str(node)] = i
        nodes = tuple(raw_nodes)
        n = len(nodes)

        def lookup(value: Any, where: str) -> int:
            if _is_node_id(value) and value in index:
                return index[value]
            raise InstanceError(source, where, f"unknown node {_show(value)}")

        raw_edges = data["edges"]
        if not isinstance(raw_edges, list):
            raise InstanceError(source, "edges", f"expected a list of [u, v] pairs, got {_show(raw_edges)}")
        edges: list[tuple[int, int]] = []
        for i, edge in enumerate(raw_edges):
            if not isinstance(edge, list | tuple) or len(edge) != 2:
                raise InstanceError(source, f"edges[{i}]", f"expected a pair [u, v], got {_show(edge)}")
            u = lookup(edge[0], f"edges[{i}]")
            v = lookup(edge[1], f"edges[{i}]")
            if u == v:
                raise InstanceError(source, f"edges[{i}]", f"self-loop {_show(list(edge))}")
            edges.append((u, v))
        problem = spanning_tree_problem(n, edges)
        if problem is not None:
            raise InstanceError(source, "edges", f"not a spanning tree of the nodes: {_named(problem, edges, nodes)}")

        if "flows" in data and "flow_matrix" in data:
            raise InstanceError(source, "flow_matrix", "give either flows or flow_matrix, not both")
        if "flow_matrix" in data:
            if base_dir is None:
                base_dir = Path(source).parent if not source.startswith("<") else Path()
            flows = _flow_matrix_field(data["flow_matrix"], n, source, Path(base_dir))
        else:
            flows = _flow_list_field(data.get("flows", []), n, source, index, lookup)

        default = _check_budget(data.get("default_budget", 0), source, "default_budget")
        budgets: list[int | None] = [default] * n
        raw_budgets = data.get("budgets", {})
        if not isinstance(raw_budgets, Mapping):
            raise InstanceError(source, "budgets", f"expected an object node -> hops, got {_show(raw_budgets)}")
        for key, value in raw_budgets.items():
            if str(key) not in keys:
                raise InstanceError(source, f"budgets.{key}", f"unknown node {_show(key)}")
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
            raise InstanceError(
                source, "max_degree", f"expected an object node -> degree limit, got {_show(raw_degrees)}"
            )
        for key, value in raw_degrees.items():
            if str(key) not in keys:
                raise InstanceError(source, f"max_degree.{key}", f"unknown node {_show(key)}")
            degrees[keys[str(key)]] = _check_limit(value, source, f"max_degree.{key}", "degree limit")

        name = data.get("name", "")
        if not isinstance(name, str):
            raise InstanceError(source, "name", f"expected a string, got {_show(name)}")
        description = data.get("description", "")
        if isinstance(description, list):
            description = "\n".join(map(str, description))
        if not isinstance(description, str):
            raise InstanceError(
                source, "description", f"expected a string or list of strings, got {_show(description)}"
            )
        meta = {k: data[k] for k in ("generator", "known_optimum") if k in data}
        return cls(
            nodes=nodes,
            edges=tuple(edges),
            flows=flows,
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
        if isinstance(nodes, str | bytes) or not isinstance(nodes, Iterable):
            raise InstanceError(source, "nodes", f"expected a sequence of node ids, got {_show(nodes)}")
        nodes = [_plain(v) for v in nodes]
        doc: dict[str, Any] = {
            "name": name,
            "nodes": nodes,
            "edges": [[_plain(x) for x in e] if isinstance(e, list | tuple | np.ndarray) else e for e in edges],
            "default_budget": default_budget,
        }
        matrix = None
        if flows is None:
            pass
        elif isinstance(flows, Mapping):
            items = []
            for key, rate in flows.items():
                if not isinstance(key, tuple | list) or len(key) != 2:
                    raise InstanceError(
                        source, f"flows[{_show(key)}]", f"expected a (source, target) pair as key, got {_show(key)}"
                    )
                _check_rate(rate, source, f"flows[{_show(key)}]")
                items.append({"source": _plain(key[0]), "target": _plain(key[1]), "rate": rate})
            doc["flows"] = items
        elif isinstance(flows, np.ndarray) or (isinstance(flows, Sequence) and not isinstance(flows, str | bytes)):
            a = _array_from_any(flows, len(nodes), source, "flows")
            np.fill_diagonal(a, 0.0)
            matrix = _check_flow_values(a, source, _matrix_namer("flows"))
        else:
            raise InstanceError(
                source, "flows", f"expected a mapping (source, target) -> rate or an n x n matrix, got {_show(flows)}"
            )
        if budgets is not None:
            doc["budgets"] = _per_node(budgets, nodes, source, "budgets")
        if root is not None:
            doc["root"] = _plain(root)
        doc["max_total_hops"] = max_total_hops
        doc["default_max_degree"] = default_max_degree
        if max_degree is not None:
            doc["max_degree"] = _per_node(max_degree, nodes, source, "max_degree")
        if meta is not None and not isinstance(meta, Mapping):
            raise InstanceError(source, "meta", f"expected a mapping, got {_show(meta)}")
        inst = cls.from_dict(doc, source=source)
        if matrix is not None or meta:
            inst = replace(
                inst,
                flows=inst.flows if matrix is None else matrix,
                meta=dict(meta) if meta else inst.meta,
            )
        return inst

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
                if not isinstance(max_degree, Sequence | np.ndarray):
                    raise InstanceError(
                        self.source,
                        "max_degree",
                        f"expected a mapping or a sequence of {self.n} degree limits, got {_show(max_degree)}"
                        " (one limit for every node: default_max_degree=...)",
                    )
                if isinstance(max_degree, str | bytes) or len(max_degree) != self.n:
                    raise InstanceError(
                        self.source, "max_degree", f"expected {self.n} degree limits, got {_show(max_degree)}"
                    )
                degrees = [
                    _check_limit(v, self.source, f"max_degree[{i}]", "degree limit") for i, v in enumerate(max_degree)
                ]
        return replace(self, max_total_hops=hops, max_degree=tuple(degrees))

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
        unit = replace(self, flows=_frozen(self.flows / self.flow_scale))
        unit.__dict__["_tree_facts"] = self._tree_facts  # same tree: one copy of its distances
        return unit

    @cached_property
    def _tree_facts(self) -> dict[str, np.ndarray]:
        """Facts of ``Gi`` alone, shared with :attr:`normalized` (whose tree is the same)."""
        return {}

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
            raise InstanceError(self.source, where, f"unknown node {_show(node)}")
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
        facts = self._tree_facts
        if "gi_distances" not in facts:
            facts["gi_distances"] = _frozen(tree_distances(self.n, self.edges))
        return facts["gi_distances"]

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
        """Parent array of ``Gi`` rooted at index ``root``."""
        return root_tree(self.n, self.edges, root)

    def label(self, i: int) -> NodeId:
        """The user's id of node index ``i``."""
        return self.nodes[i]


def _named(problem: str, edges: list[tuple[int, int]], nodes: tuple[NodeId, ...]) -> str:
    """Replace index pairs in a tree diagnostic with the user's ids."""
    for u, v in edges:
        problem = problem.replace(f"({u}, {v})", f"[{_show(nodes[u])}, {_show(nodes[v])}]")
        problem = problem.replace(f"({min(u, v)}, {max(u, v)})", f"[{_show(nodes[u])}, {_show(nodes[v])}]")
    return re.sub(r"node index (\d+)", lambda m: f"node {_show(nodes[int(m.group(1))])}", problem)


def _plain(value: Any) -> Any:
    """numpy scalars as Python ones (``np.int64(3)`` -> ``3``), so they are valid node ids."""
    return value.item() if isinstance(value, np.integer | np.str_) else value


def _per_node(values: Any, nodes: list[NodeId], source: str, where: str) -> dict[str, Any]:
    """A mapping or a node-order sequence of per-node values, as the document's ``{id: value}``."""
    if isinstance(values, Mapping):
        return {str(k): v for k, v in values.items()}
    if isinstance(values, str | bytes) or not isinstance(values, Sequence) or len(values) != len(nodes):
        raise InstanceError(
            source, where, f"expected a mapping or {len(nodes)} values in node order, got {_show(values)}"
        )
    return {str(k): v for k, v in zip(nodes, values, strict=True)}


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------- flow matrices
# Flow arrays this module has checked, by id (ndarrays are not hashable, so no
# WeakSet); `replace(inst, root=...)` then costs no O(n^2) re-check.
_CHECKED: dict[int, weakref.ref] = {}


def _mark_checked(a: np.ndarray) -> np.ndarray:
    key = id(a)
    _CHECKED[key] = weakref.ref(a, lambda _ref, key=key: _CHECKED.pop(key, None))
    return a


def _was_checked(a: Any) -> bool:
    ref = _CHECKED.get(id(a))
    return ref is not None and ref() is a and not a.flags.writeable


Namer = Callable[[int, int], str]


def _matrix_namer(where: str) -> Namer:
    return lambda i, j: f"{where}[{i}][{j}]"


def _checked_flows(flows: Any, n: int, source: str, where: str) -> np.ndarray:
    """The invariant of :attr:`Instance.flows`: a read-only float ``n x n`` array of valid rates, zero diagonal."""
    if _was_checked(flows) and flows.shape == (n, n):
        return flows
    a = _array_from_any(flows, n, source, where)
    diagonal = np.flatnonzero(np.diagonal(a))
    if len(diagonal):
        i = int(diagonal[0])
        raise InstanceError(source, f"{where}[{i}][{i}]", f"flow from a node to itself must be 0, got {_show(a[i, i])}")
    return _check_flow_values(a, source, _matrix_namer(where))


def _array_from_any(matrix: Any, n: int, source: str, where: str) -> np.ndarray:
    """A fresh float64 ``n x n`` array from an ndarray or from rows of numbers (bools, complex, text refused)."""
    if isinstance(matrix, np.ndarray):
        return _array_from_ndarray(matrix, n, source, where)
    if isinstance(matrix, str | bytes) or not isinstance(matrix, Sequence):
        raise InstanceError(source, where, f"expected a {n} x {n} matrix (rows in node order), got {_show(matrix)}")
    return _array_from_rows(matrix, n, source, where)


def _array_from_ndarray(a: np.ndarray, n: int, source: str, where: str) -> np.ndarray:
    if a.shape != (n, n):
        raise InstanceError(source, where, f"expected a {n} x {n} matrix, got shape {a.shape}")
    bad = np.argwhere(a.imag != 0) if a.dtype.kind == "c" else ()
    if len(bad):
        i, j = bad[0]
        raise InstanceError(source, f"{where}[{i}][{j}]", f"rate must be a real number, got {_show(a[i, j])}")
    if a.dtype.kind not in "fiu":
        raise InstanceError(source, where, f"rates must be real numbers, got an array of {a.dtype}")
    with np.errstate(over="ignore", invalid="ignore"):
        return np.array(a, dtype=np.float64, copy=True)


def _array_from_rows(rows: Sequence[Any], n: int, source: str, where: str) -> np.ndarray:
    """Rows of Python numbers (a JSON ``flow_matrix`` or a list of lists) as a float64 array.

    The element types are checked row by row with ``map(type, row)`` (C speed):
    numpy would read ``True`` as ``1.0`` and a string of digits as a number.
    """
    if len(rows) != n:
        raise InstanceError(source, where, f"expected {n} rows (one per node), got {len(rows)}")
    numeric = (int, float)
    for i, row in enumerate(rows):
        if isinstance(row, str | bytes) or not isinstance(row, Sequence):
            raise InstanceError(source, f"{where}[{i}]", f"expected a row of {n} rates, got {_show(row)}")
        if len(row) != n:
            raise InstanceError(source, f"{where}[{i}]", f"expected {n} rates, got {len(row)}")
        if not all(t in numeric for t in set(map(type, row))):
            for j, value in enumerate(row):
                _check_rate(value, source, f"{where}[{i}][{j}]")
    try:
        return np.array(rows, dtype=np.float64)
    except OverflowError:  # an integer past 1.8e308
        for i, row in enumerate(rows):
            for j, value in enumerate(row):
                _check_rate(value, source, f"{where}[{i}][{j}]")
        raise  # pragma: no cover - _check_rate names the entry


def _check_flow_values(a: np.ndarray, source: str, name: Namer) -> np.ndarray:
    """Check the rates of a float64 flow matrix and return it read-only (marked as checked).

    The rules, all relative to a double's range:

    - every rate is finite and non-negative, and 0 or a normal double
      (``>= SMALLEST_RATE``);
    - ``n * sum(S)``, with ``S = f + f^T``, is at most the largest double.  A
      tree's cost is ``sum_{u<v} S[u,v] d(u,v)`` with ``d <= n - 1``, so this keeps
      every tree's cost, twice it, and every partial sum on the way, finite;
    - ``max(S) / min(positive f) <= MAX_RATE_RATIO``: every rate divided by
      ``max(S)`` (:attr:`Instance.normalized`) is still a normal double.
    """
    n = a.shape[0]
    with np.errstate(invalid="ignore"):
        good = (a == 0) | ((a >= SMALLEST_RATE) & (a <= sys.float_info.max))  # False for NaN
    if not good.all():
        i, j = np.argwhere(~good)[0]
        _check_rate(float(a[i, j]), source, name(i, j))  # raises with the rule that failed
        raise InstanceError(source, name(i, j), f"invalid rate {_show(a[i, j])}")  # pragma: no cover
    del good
    with np.errstate(over="ignore", invalid="ignore"):
        total = float(a.sum())
        within = total <= sys.float_info.max / (2 * n)
    if not within:
        i, j = np.unravel_index(int(np.argmax(a)), a.shape)
        raise InstanceError(
            source,
            name(i, j),
            f"rates too large: n * sum of requirements f + f^T exceeds the largest float {sys.float_info.max:.4g}, "
            f"so a tree's cost could overflow (largest rate {_show(a[i, j])}); scale the rates down",
        )
    if total > 0:
        rows = max(1, 2**20 // n)  # blocks of S = f + f^T: bounded temporary memory
        top = max(float((a[k : k + rows] + a[:, k : k + rows].T).max()) for k in range(0, n, rows))
        low = float(np.min(a, where=a > 0, initial=np.inf))
        if low / top < SMALLEST_RATE:
            i, j = np.argwhere(a == low)[0]
            raise InstanceError(
                source,
                name(i, j),
                f"rate {_show(a[i, j])} is more than {MAX_RATE_RATIO:.3g} times smaller than the largest requirement "
                f"{top!r}: divided by it (normalisation) it falls below the smallest normal float; "
                "give 0 or narrow the range",
            )
    a.setflags(write=False)
    return _mark_checked(a)


def _flow_item(item: Any, where: str, source: str, lookup: Callable[[Any, str], int]) -> tuple[int, int, float]:
    """One ``{source, target, rate}`` entry, fully checked (the slow path of :func:`_flow_list_field`)."""
    if not isinstance(item, Mapping):
        raise InstanceError(source, where, f"expected {{source, target, rate}}, got {_show(item)}")
    extra = sorted(map(str, set(item) - _FLOW_KEYS))
    if extra:
        raise InstanceError(source, f"{where}.{extra[0]}", f"unknown key {_show(extra[0])}")
    for key in ("source", "target", "rate"):
        if key not in item:
            raise InstanceError(source, f"{where}.{key}", "missing required field")
    s = lookup(item["source"], f"{where}.source")
    t = lookup(item["target"], f"{where}.target")
    return s, t, _check_rate(item["rate"], source, f"{where}.rate")


def _flow_list_field(
    raw_flows: Any, n: int, source: str, index: Mapping[Any, int], lookup: Callable[[Any, str], int]
) -> np.ndarray:
    """The document's ``flows``: a list of ``{source, target, rate}``.

    Plain entries (a dict of exactly the three keys, ``str``/``int`` ids, a
    ``float``/``int`` rate) take a fast path and are checked together with numpy
    afterwards; anything else gets the full per-entry check.  A million entries
    thus cost a few seconds, not a minute.
    """
    if not isinstance(raw_flows, list):
        raise InstanceError(source, "flows", f"expected a list of {{source, target, rate}}, got {_show(raw_flows)}")
    m = len(raw_flows)
    src = np.empty(m, dtype=np.int64)
    dst = np.empty(m, dtype=np.int64)
    rate = np.empty(m, dtype=np.float64)
    ids, numbers = (str, int), (float, int)
    for k, item in enumerate(raw_flows):
        try:
            if type(item) is not dict or len(item) != 3:
                raise KeyError
            a, b, r = item["source"], item["target"], item["rate"]
            if type(a) not in ids or type(b) not in ids or type(r) not in numbers:
                raise KeyError
            src[k], dst[k], rate[k] = index[a], index[b], r
        except (KeyError, OverflowError, TypeError):
            src[k], dst[k], rate[k] = _flow_item(item, f"flows[{k}]", source, lookup)

    def item_name(k: int) -> tuple[str, Any, Any]:
        item = raw_flows[k]
        return f"flows[{k}]", item["source"], item["target"]

    loops = np.flatnonzero(src == dst)
    if len(loops):
        where, a, _ = item_name(int(loops[0]))
        raise InstanceError(source, where, f"flow from node {_show(a)} to itself")
    keys = src * n + dst
    order = np.argsort(keys, kind="stable")
    repeated = order[1:][keys[order[1:]] == keys[order[:-1]]]
    if len(repeated):
        k = int(repeated.min())
        first = int(np.flatnonzero(keys == keys[k])[0])
        where, a, b = item_name(k)
        raise InstanceError(source, where, f"duplicate flow {_show(a)} -> {_show(b)} (first at flows[{first}])")
    with np.errstate(invalid="ignore"):
        good = (rate == 0) | ((rate >= SMALLEST_RATE) & (rate <= sys.float_info.max))
    if not good.all():
        k = int(np.flatnonzero(~good)[0])
        _check_rate(raw_flows[k]["rate"], source, f"flows[{k}].rate")  # raises
    flows = np.zeros((n, n), dtype=np.float64)
    flows[src, dst] = rate

    def name(s: int, t: int) -> str:
        hits = np.flatnonzero(keys == s * n + t)
        return "flows" if not len(hits) else f"flows[{int(hits[0])}].rate"

    return _check_flow_values(flows, source, name)


def _flow_matrix_field(raw: Any, n: int, source: str, base_dir: Path) -> np.ndarray:
    """The document's ``flow_matrix``: rows in node order, or the name of a ``.npy``/``.csv`` side file."""
    where = "flow_matrix"
    if isinstance(raw, str):
        a, note = _read_matrix_file(base_dir / raw, n, source), f" (in {raw})"
    elif isinstance(raw, list):
        a, note = _array_from_rows(raw, n, source, where), ""
    else:
        raise InstanceError(
            source, where, f"expected {n} rows of {n} rates, or a .npy/.csv file name, got {_show(raw)}"
        )

    def name(i: int, j: int) -> str:
        return f"{where}[{i}][{j}]{note}"

    diagonal = np.flatnonzero(np.diagonal(a))
    if len(diagonal):
        i = int(diagonal[0])
        raise InstanceError(source, name(i, i), f"flow from a node to itself must be 0, got {_show(a[i, i])}")
    return _check_flow_values(a, source, name)


def _read_matrix_file(path: Path, n: int, source: str) -> np.ndarray:
    """A side file's ``n x n`` matrix; ``.npy`` without pickles, ``.csv`` of plain numbers, no header.

    The ``.npy`` header is read first (memory-mapped), so a file whose shape or
    dtype is wrong is refused before any data is loaded.
    """
    where = "flow_matrix"
    suffix = path.suffix.lower()
    if suffix not in _MATRIX_FILES:
        raise InstanceError(source, where, f"side file must end in .npy or .csv, got {_show(str(path))}")
    _check_regular_file(path, source, where, "flow matrix file")
    try:
        if suffix == ".npy":
            with open(path, "rb") as fh:
                if fh.read(6) != b"\x93NUMPY":
                    raise ValueError("not a .npy file (no numpy header)")
            mapped = np.load(path, mmap_mode="r", allow_pickle=False)
            if not isinstance(mapped, np.ndarray):
                raise ValueError("not a single array")
            try:
                return _array_from_ndarray(mapped, n, source, f"{where} (in {path.name})")
            finally:
                del mapped
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data": reported below
            a = np.loadtxt(path, delimiter=",", dtype=np.float64, ndmin=2, max_rows=n + 1, encoding="utf-8")
    except InstanceError:
        raise
    except (OSError, ValueError, UnicodeDecodeError, EOFError) as exc:
        problem = getattr(exc, "strerror", None) or (str(exc).splitlines() or [type(exc).__name__])[0]
        problem = problem.split("; use `usecols`")[0]
        raise InstanceError(source, where, f"cannot read {path.name}: {problem}") from None
    if a.size == 0:
        raise InstanceError(source, where, f"expected a {n} x {n} matrix in {path.name}, got an empty file")
    if a.shape != (n, n):
        raise InstanceError(
            source,
            where,
            f"expected a {n} x {n} matrix in {path.name}, got {a.shape[0]}"
            f"{'+' if a.shape[0] > n else ''} rows of {a.shape[1]}",
        )
    return a


# ---------------------------------------------------------------------- files
def _check_regular_file(path: Path, source: str, where: str, what: str) -> None:
    try:
        if not path.exists():
            raise InstanceError(source, where, f"cannot read {what} {_show(str(path))}: no such file")
        if path.is_dir():
            raise InstanceError(source, where, f"cannot read {what}: {_show(str(path))} is a directory")
        if not path.is_file():
            raise InstanceError(source, where, f"cannot read {what}: {_show(str(path))} is not a regular file")
    except OSError as exc:
        raise InstanceError(source, where, f"cannot read {what}: {exc.strerror or exc}") from None


def _read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of a regular file (a leading BOM is dropped), or an InstanceError."""
    source = str(path)
    _check_regular_file(Path(path), source, "<file>", what)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InstanceError(source, "<file>", f"cannot read {what}: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InstanceError(
            source, "<file>", f"not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start}"
        ) from None


def load_json(path: str | Path, what: str = "JSON file") -> Any:
    """Decode a JSON file, turning every way it can fail into one :class:`InstanceError`.

    Covers missing, unreadable, non-regular, empty, non-UTF-8, invalid and
    too deeply nested files, and integers too long to convert.
    """
    source = str(path)
    text = _read_text(path, what)
    if not text.strip():
        raise InstanceError(source, "<file>", f"empty file (expected a JSON {what})")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InstanceError(
            source, "<file>", f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except RecursionError:
        raise InstanceError(
            source, "<file>", "not valid JSON here: nested too deeply (deeper than Python's recursion limit)"
        ) from None
    except ValueError as exc:  # e.g. an integer literal past Python's digit limit
        raise InstanceError(source, "<file>", f"not valid JSON: {str(exc).split(';')[0]}") from None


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
    tokens = _read_text(path, "OCST file").split()
    if not tokens:
        raise InstanceError(source, "n", "empty file")
    try:
        n = int(tokens[0])
    except ValueError:
        raise InstanceError(source, "n", f"expected the node count, got {_show(tokens[0])}") from None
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
    req = values[n * n :].reshape(n, n).copy()
    np.fill_diagonal(req, 0.0)  # no cost, whatever the file says
    flows = _check_flow_values(req, source, _matrix_namer("requirements"))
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
    doc = load_json(path, "tree")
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
            raise InstanceError(source, "parent", f"expected an object node -> parent, got {_show(parent)}")
        seen: set[int] = set()
        for key, value in parent.items():
            v = lookup(key, f"parent.{key}")
            if v in seen:
                raise InstanceError(source, f"parent.{key}", f"duplicate node {_show(key)}")
            seen.add(v)
            if value is None:
                if root is not None:
                    raise InstanceError(source, f"parent.{key}", "a second node with parent null (two roots)")
                root = v
            else:
                u = lookup(value, f"parent.{key}")
                if u == v:
                    raise InstanceError(source, f"parent.{key}", f"self-loop: {_show(key)} is its own parent")
                edges.append((u, v))
        missing = [instance.nodes[i] for i in range(instance.n) if i not in seen]
        if missing:
            raise InstanceError(source, "parent", f"missing node {_show(missing[0])}")
    else:
        raw = doc["edges"]
        if not isinstance(raw, list):
            raise InstanceError(source, "edges", f"expected a list of [u, v] pairs, got {_show(raw)}")
        for i, edge in enumerate(raw):
            if not isinstance(edge, list | tuple) or len(edge) != 2:
                raise InstanceError(source, f"edges[{i}]", f"expected a pair [u, v], got {_show(edge)}")
            u, v = lookup(edge[0], f"edges[{i}]"), lookup(edge[1], f"edges[{i}]")
            if u == v:
                raise InstanceError(source, f"edges[{i}]", f"self-loop {_show(list(edge))}")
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
            raise InstanceError(source, "root", f"root {_show(doc['root'])} differs from the parent map's root")
        root = named
    nodes = instance.nodes
    return [(nodes[u], nodes[v]) for u, v in edges], (None if root is None else nodes[root])
