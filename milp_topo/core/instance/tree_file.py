"""Reading a final tree: a document with ``edges`` or with ``parent`` (as ``solve --json`` writes it).

References
----------
.. [1] ``PROBLEM.md`` section 2 (the final tree ``Gf``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

from ...errors import InstanceError
from ..tree.parent_array import spanning_tree_problem
from .checks import NodeId, name_nodes, show
from .files import load_json

__all__ = ["read_tree", "tree_from_document"]


class _Nodes(Protocol):
    """What a tree reader needs of an instance (its node ids); not imported, so no import circle."""

    nodes: tuple[NodeId, ...]

    @property
    def n(self) -> int: ...

    def resolve(self, node: Any, *, where: str = "node") -> int: ...


def read_tree(path: str | Path, instance: _Nodes) -> tuple[list[tuple[NodeId, NodeId]], NodeId | None]:
    """Read a final tree: a JSON object with ``edges`` or with ``parent``.

    ``parent`` maps node -> parent (root -> ``null``), as ``solve --json`` writes
    it; the whole ``solve --json`` output is accepted.  Returns the tree's edges
    and the root the file names (``root`` key or the
    ``parent`` entry that is ``null``), or ``None``; both in the user's node ids.

    Parameters
    ----------
    path : str or pathlib.Path
        The tree file.
    instance : Instance
        The instance whose node ids the file names (only its ``nodes``, ``n`` and
        ``resolve`` are used).

    Raises
    ------
    InstanceError
        If the file is not a spanning tree of the instance's nodes.
    """
    source = str(path)
    doc = load_json(path, "tree")
    return tree_from_document(doc, instance, source=source)


def tree_from_document(
    doc: Any, instance: _Nodes, *, source: str = "<tree>"
) -> tuple[list[tuple[NodeId, NodeId]], NodeId | None]:
    """Validate a decoded tree document; see :func:`read_tree`.

    Parameters
    ----------
    doc : object
        The decoded JSON document.
    instance : Instance
        As for :func:`read_tree`.
    source : str
        The name errors give the document.
    """
    if not isinstance(doc, Mapping) or ("edges" not in doc and "parent" not in doc):
        raise InstanceError(source, "<top level>", "expected a JSON object with 'edges' or 'parent'")
    if "edges" in doc and "parent" in doc:  # two trees, maybe different: never pick one silently
        raise InstanceError(source, "edges", "give either 'edges' or 'parent', not both")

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
            raise InstanceError(source, "parent", f"expected an object node -> parent, got {show(parent)}")
        seen: set[int] = set()
        for key, value in parent.items():
            v = lookup(key, f"parent.{key}")
            if v in seen:
                raise InstanceError(source, f"parent.{key}", f"duplicate node {show(key)}")
            seen.add(v)
            if value is None:
                if root is not None:
                    raise InstanceError(source, f"parent.{key}", "a second node with parent null (two roots)")
                root = v
            else:
                u = lookup(value, f"parent.{key}")
                if u == v:
                    raise InstanceError(source, f"parent.{key}", f"self-loop: {show(key)} is its own parent")
                edges.append((u, v))
        missing = [instance.nodes[i] for i in range(instance.n) if i not in seen]
        if missing:
            raise InstanceError(source, "parent", f"missing node {show(missing[0])}")
    else:
        raw = doc["edges"]
        if not isinstance(raw, list):
            raise InstanceError(source, "edges", f"expected a list of [u, v] pairs, got {show(raw)}")
        for i, edge in enumerate(raw):
            if not isinstance(edge, list | tuple) or len(edge) != 2:
                raise InstanceError(source, f"edges[{i}]", f"expected a pair [u, v], got {show(edge)}")
            u, v = lookup(edge[0], f"edges[{i}]"), lookup(edge[1], f"edges[{i}]")
            if u == v:
                raise InstanceError(source, f"edges[{i}]", f"self-loop {show(list(edge))}")
            edges.append((u, v))
    problem = spanning_tree_problem(instance.n, edges)
    if problem is not None:
        raise InstanceError(
            source,
            "parent" if "parent" in doc else "edges",
            f"not a spanning tree of the instance's nodes: {name_nodes(problem, edges, instance.nodes)}",
        )
    if "root" in doc and doc["root"] is not None:
        named = lookup(doc["root"], "root")
        if root is not None and named != root:
            raise InstanceError(source, "root", f"root {show(doc['root'])} differs from the parent map's root")
        root = named
    nodes = instance.nodes
    return [(nodes[u], nodes[v]) for u, v in edges], (None if root is None else nodes[root])
