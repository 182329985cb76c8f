"""Flow values: the rate rules on a whole matrix, and the fast path for a list of flows.

A flow matrix is checked once (:func:`check_flow_values`) and then marked, so that
:class:`~milp_topo.core.instance.instance.Instance` built again from the same read-only array
(``dataclasses.replace(inst, root=...)``) costs no ``O(n^2)`` re-check.

References
----------
.. [1] ``PROBLEM.md`` section 1 (the flows ``f(u, v)``).
"""

from __future__ import annotations

import sys
import weakref
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ...errors import InstanceError
from .checks import check_rate, show
from .limits import FLOW_KEYS, MAX_RATE_RATIO, SMALLEST_RATE

__all__ = [
    "Namer",
    "matrix_namer",
    "checked_flows",
    "array_from_any",
    "array_from_ndarray",
    "array_from_rows",
    "check_flow_values",
    "flow_list_field",
]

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


def matrix_namer(where: str) -> Namer:
    return lambda i, j: f"{where}[{i}][{j}]"


def checked_flows(flows: Any, n: int, source: str, where: str) -> np.ndarray:
    """The invariant of :attr:`Instance.flows`: a read-only float ``n x n`` array of valid rates, zero diagonal."""
    if _was_checked(flows) and flows.shape == (n, n):
        return flows
    a = array_from_any(flows, n, source, where)
    diagonal = np.flatnonzero(np.diagonal(a))
    if len(diagonal):
        i = int(diagonal[0])
        raise InstanceError(source, f"{where}[{i}][{i}]", f"flow from a node to itself must be 0, got {show(a[i, i])}")
    return check_flow_values(a, source, matrix_namer(where))


def array_from_any(matrix: Any, n: int, source: str, where: str) -> np.ndarray:
    """A fresh float64 ``n x n`` array from an ndarray or from rows of numbers (bools, complex, text refused)."""
    if isinstance(matrix, np.ndarray):
        return array_from_ndarray(matrix, n, source, where)
    if isinstance(matrix, str | bytes) or not isinstance(matrix, Sequence):
        raise InstanceError(source, where, f"expected a {n} x {n} matrix (rows in node order), got {show(matrix)}")
    return array_from_rows(matrix, n, source, where)


def array_from_ndarray(a: np.ndarray, n: int, source: str, where: str) -> np.ndarray:
    if a.shape != (n, n):
        raise InstanceError(source, where, f"expected a {n} x {n} matrix, got shape {a.shape}")
    bad = np.argwhere(a.imag != 0) if a.dtype.kind == "c" else ()
    if len(bad):
        i, j = bad[0]
        raise InstanceError(source, f"{where}[{i}][{j}]", f"rate must be a real number, got {show(a[i, j])}")
    if a.dtype.kind not in "fiu":
        raise InstanceError(source, where, f"rates must be real numbers, got an array of {a.dtype}")
    with np.errstate(over="ignore", invalid="ignore"):
        return np.array(a, dtype=np.float64, copy=True)


def array_from_rows(rows: Sequence[Any], n: int, source: str, where: str) -> np.ndarray:
    """Rows of Python numbers (a JSON ``flow_matrix`` or a list of lists) as a float64 array.

    The element types are checked row by row with ``map(type, row)`` (C speed):
    numpy would read ``True`` as ``1.0`` and a string of digits as a number.
    """
    if len(rows) != n:
        raise InstanceError(source, where, f"expected {n} rows (one per node), got {len(rows)}")
    numeric = (int, float)
    for i, row in enumerate(rows):
        if isinstance(row, str | bytes) or not isinstance(row, Sequence):
            raise InstanceError(source, f"{where}[{i}]", f"expected a row of {n} rates, got {show(row)}")
        if len(row) != n:
            raise InstanceError(source, f"{where}[{i}]", f"expected {n} rates, got {len(row)}")
        if not all(t in numeric for t in set(map(type, row))):
            for j, value in enumerate(row):
                check_rate(value, source, f"{where}[{i}][{j}]")
    try:
        return np.array(rows, dtype=np.float64)
    except OverflowError:  # an integer past 1.8e308
        for i, row in enumerate(rows):
            for j, value in enumerate(row):
                check_rate(value, source, f"{where}[{i}][{j}]")
        raise  # pragma: no cover - check_rate names the entry


def check_flow_values(a: np.ndarray, source: str, name: Namer) -> np.ndarray:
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
        check_rate(float(a[i, j]), source, name(i, j))  # raises with the rule that failed
        raise InstanceError(source, name(i, j), f"invalid rate {show(a[i, j])}")  # pragma: no cover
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
            f"so a tree's cost could overflow (largest rate {show(a[i, j])}); scale the rates down",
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
                f"rate {show(a[i, j])} is more than {MAX_RATE_RATIO:.3g} times smaller than the largest requirement "
                f"{top!r}: divided by it (normalisation) it falls below the smallest normal float; "
                "give 0 or narrow the range",
            )
    a.setflags(write=False)
    return _mark_checked(a)


def _flow_item(item: Any, where: str, source: str, lookup: Callable[[Any, str], int]) -> tuple[int, int, float]:
    """One ``{source, target, rate}`` entry, fully checked (the slow path of :func:`flow_list_field`)."""
    if not isinstance(item, Mapping):
        raise InstanceError(source, where, f"expected {{source, target, rate}}, got {show(item)}")
    extra = sorted(map(str, set(item) - FLOW_KEYS))
    if extra:
        raise InstanceError(source, f"{where}.{extra[0]}", f"unknown key {show(extra[0])}")
    for key in ("source", "target", "rate"):
        if key not in item:
            raise InstanceError(source, f"{where}.{key}", "missing required field")
    s = lookup(item["source"], f"{where}.source")
    t = lookup(item["target"], f"{where}.target")
    return s, t, check_rate(item["rate"], source, f"{where}.rate")


def _checked_flow_columns(
    raw_flows: list, source: str, index: Mapping[Any, int], lookup: Callable[[Any, str], int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sources, targets and rates entry by entry, each odd entry fully checked (:func:`_flow_item`)."""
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
    return src, dst, rate


def _plain_flow_columns(raw_flows: list, index: Mapping[Any, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The columns at once when every entry is plain (see :func:`flow_list_field`), else ``None``.

    Column by column with list comprehensions and :func:`numpy.fromiter` (about four times
    faster than the entry loop on 4M entries); any entry that is not plain sends the whole
    list to the checked loop, which names it.
    """
    try:
        if set(map(type, raw_flows)) - {dict} or set(map(len, raw_flows)) - {3}:
            return None
        a = [item["source"] for item in raw_flows]
        b = [item["target"] for item in raw_flows]
        r = [item["rate"] for item in raw_flows]
        if (set(map(type, a)) | set(map(type, b))) - {str, int} or set(map(type, r)) - {float, int}:
            return None
        m = len(raw_flows)
        src = np.fromiter(map(index.__getitem__, a), dtype=np.int64, count=m)
        dst = np.fromiter(map(index.__getitem__, b), dtype=np.int64, count=m)
        rate = np.array(r, dtype=np.float64) if m else np.empty(0)
    except (KeyError, OverflowError, TypeError, ValueError):
        return None
    return src, dst, rate


def flow_list_field(
    raw_flows: Any, n: int, source: str, index: Mapping[Any, int], lookup: Callable[[Any, str], int]
) -> np.ndarray:
    """The document's ``flows``: a list of ``{source, target, rate}``.

    Plain entries (a dict of exactly the three keys, ``str``/``int`` ids, a
    ``float``/``int`` rate) take a fast path and are checked together with numpy
    afterwards; anything else gets the full per-entry check.  A million entries
    thus cost a few seconds, not a minute.
    """
    if not isinstance(raw_flows, list):
        raise InstanceError(source, "flows", f"expected a list of {{source, target, rate}}, got {show(raw_flows)}")
    plain = _plain_flow_columns(raw_flows, index)
    if plain is not None:
        src, dst, rate = plain
    else:
        src, dst, rate = _checked_flow_columns(raw_flows, source, index, lookup)

    def item_name(k: int) -> tuple[str, Any, Any]:
        item = raw_flows[k]
        return f"flows[{k}]", item["source"], item["target"]

    loops = np.flatnonzero(src == dst)
    if len(loops):
        where, a, _ = item_name(int(loops[0]))
        raise InstanceError(source, where, f"flow from node {show(a)} to itself")
    keys = src * n + dst
    order = np.argsort(keys, kind="stable")
    repeated = order[1:][keys[order[1:]] == keys[order[:-1]]]
    if len(repeated):
        k = int(repeated.min())
        first = int(np.flatnonzero(keys == keys[k])[0])
        where, a, b = item_name(k)
        raise InstanceError(source, where, f"duplicate flow {show(a)} -> {show(b)} (first at flows[{first}])")
    with np.errstate(invalid="ignore"):
        good = (rate == 0) | ((rate >= SMALLEST_RATE) & (rate <= sys.float_info.max))
    if not good.all():
        k = int(np.flatnonzero(~good)[0])
        check_rate(raw_flows[k]["rate"], source, f"flows[{k}].rate")  # raises
    flows = np.zeros((n, n), dtype=np.float64)
    flows[src, dst] = rate

    def name(s: int, t: int) -> str:
        hits = np.flatnonzero(keys == s * n + t)
        return "flows" if not len(hits) else f"flows[{int(hits[0])}].rate"

    return check_flow_values(flows, source, name)
