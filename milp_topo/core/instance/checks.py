"""Scalar rules of an instance: node ids, limits, rates, and the per-node value parser.

Each rule is written once, here, and raises one :class:`~milp_topo.errors.InstanceError`
naming the source, the field and the offending value (shown short: :func:`show`).

References
----------
.. [1] ``PROBLEM.md`` section 1 (the instance), section 9 (team and degree limits).
"""

from __future__ import annotations

import math
import re
import reprlib
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ...errors import InstanceError
from .limits import MAX_LIMIT, MAX_NODES, SMALLEST_RATE

__all__ = [
    "NodeId",
    "UNCHANGED",
    "show",
    "node_sort_key",
    "is_node_id",
    "is_integral",
    "node_index",
    "check_limit",
    "check_rate",
    "per_node",
    "name_nodes",
    "plain",
    "frozen",
]

#: A node id as the user names it, a string or an integer.
NodeId = str | int
#: Marks an argument left out (``None`` is a value: "no limit").
UNCHANGED: Any = object()

_repr = reprlib.Repr()
_repr.maxlevel = 3
_repr.maxstring = 60
_repr.maxlong = 40
_repr.maxother = 60


def show(value: Any) -> str:
    """A short, bounded ``repr`` for messages (never deep recursion, never a huge line).

    Examples
    --------
    >>> show("x" * 100)
    "'xxxxxxxxxxxxxxxxxxxxxxxxxx...xxxxxxxxxxxxxxxxxxxxxxxxxxxx'"
    """
    if isinstance(value, np.generic):
        value = value.item()
    return _repr.repr(value)


def node_sort_key(node: NodeId) -> tuple[int, int | str]:
    """Order of node ids used for prefix labels: integers numerically, then strings."""
    return (0, node) if isinstance(node, int) else (1, node)


def is_node_id(value: Any) -> bool:
    """A node id is a string or an integer (not a bool)."""
    return isinstance(value, str | int) and not isinstance(value, bool)


def is_integral(value: Any) -> bool:
    """An integer, Python's or numpy's, that is not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def node_index(nodes: Sequence[Any], source: str) -> dict[str, int]:
    """The rule for node ids: strings or integers, at most ``MAX_NODES``, no two with one string form.

    Returns the index by string form (JSON object keys name nodes so);
    ``MAX_NODES`` is :data:`milp_topo.core.instance.limits.MAX_NODES`.
    """
    n = len(nodes)
    if n > MAX_NODES:
        raise InstanceError(
            source,
            "nodes",
            f"{n} nodes: at most {MAX_NODES} are supported (each n x n matrix would take {8 * n * n / 2**30:.1f} GiB)",
        )
    keys: dict[str, int] = {}
    for i, node in enumerate(nodes):
        if not is_node_id(node):
            raise InstanceError(source, f"nodes[{i}]", f"node id must be a string or an integer, got {show(node)}")
        if str(node) in keys:
            raise InstanceError(source, f"nodes[{i}]", f"duplicate node {show(node)}")
        keys[str(node)] = i
    return keys


def check_limit(value: Any, source: str, where: str, what: str) -> int | None:
    """A limit (budget, team hops, degree): a non-negative integer (``3`` or ``3.0``) up to
    :data:`MAX_LIMIT`, or ``None`` (no limit)."""
    if value is None:
        return None
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer):
        raise InstanceError(source, where, f"{what} must be a non-negative integer or null, got {show(value)}")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise InstanceError(source, where, f"{what} must be a non-negative integer or null, got {show(value)}")
    if value < 0:
        raise InstanceError(source, where, f"{what} must be non-negative, got {show(value)}")
    if value > MAX_LIMIT:
        raise InstanceError(source, where, f"{what} must be at most 2**53 (null for no limit), got {show(value)}")
    return int(value)


def check_rate(value: Any, source: str, where: str) -> float:
    """One rate: a real, finite, non-negative number that is 0 or a normal double."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating):
        raise InstanceError(source, where, f"rate must be a number, got {show(value)}")
    try:
        rate = float(value)
    except OverflowError:  # an integer past 1.8e308
        raise InstanceError(source, where, f"rate must be finite, got {show(value)}") from None
    if not math.isfinite(rate):
        raise InstanceError(source, where, f"rate must be finite, got {show(value)}")
    if rate < 0:
        raise InstanceError(source, where, f"rate must be non-negative, got {show(value)}")
    if 0 < rate < SMALLEST_RATE:
        raise InstanceError(
            source,
            where,
            f"rate {show(rate)} is below the smallest normal float {SMALLEST_RATE!r} (give 0 or scale up)",
        )
    return rate


def per_node(
    values: Any,
    current: Sequence[Any],
    resolve: Callable[[Any, str], int],
    *,
    source: str,
    field: str,
    what: str,
    hint: str = "",
) -> tuple[Any, ...]:
    """Per-node limits (budgets, degree limits): a mapping node -> value overrides ``current``, a sequence replaces it.

    The one parser of per-node limits (instance documents,
    :meth:`~milp_topo.core.instance.instance.Instance.with_budgets`,
    :meth:`~milp_topo.core.instance.instance.Instance.with_limits`).  ``resolve(key, where)`` is a node's index (or
    raises).
    The values of a mapping are left to the instance's own check, which names them ``field.<node id>``, as the
    mapping does; those of a sequence are checked here (:func:`check_limit` as ``what``), to name them ``field[i]``.

    Examples
    --------
    >>> per_node({"b": 2}, [0, 0], lambda key, where: ["a", "b"].index(key), source="<s>", field="budgets",
    ...          what="budget")
    (0, 2)
    """
    if isinstance(values, Mapping):
        out = list(current)
        for key, value in values.items():
            out[resolve(key, f"{field}.{key}")] = value
        return tuple(out)
    n = len(current)
    if not isinstance(values, Sequence | np.ndarray):
        raise InstanceError(source, field, f"expected a mapping or a sequence of {n} {what}s, got {show(values)}{hint}")
    if isinstance(values, str | bytes) or len(values) != n:
        raise InstanceError(source, field, f"expected {n} {what}s, got {show(values)}")
    return tuple(check_limit(v, source, f"{field}[{i}]", what) for i, v in enumerate(values))


def name_nodes(problem: str, edges: list[tuple[int, int]], nodes: Sequence[NodeId]) -> str:
    """Replace index pairs in a tree diagnostic with the user's ids."""
    for u, v in edges:
        problem = problem.replace(f"({u}, {v})", f"[{show(nodes[u])}, {show(nodes[v])}]")
        problem = problem.replace(f"({min(u, v)}, {max(u, v)})", f"[{show(nodes[u])}, {show(nodes[v])}]")
    return re.sub(r"node index (\d+)", lambda m: f"node {show(nodes[int(m.group(1))])}", problem)


def plain(value: Any) -> Any:
    """numpy scalars as Python ones (``np.int64(3)`` -> ``3``), so they are valid node ids."""
    return value.item() if isinstance(value, np.integer | np.str_) else value


def frozen(a: np.ndarray) -> np.ndarray:
    """A read-only copy."""
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a
