"""The subset DP's tables over their open robots, and the operations between tables of different rows.

A table is a :class:`~.layout.Layout` and its values, ``[row, hop count]``.  Two
tables of disjoint regions are joined into the table of their union
(:func:`join`, compiled in :func:`.kernels.join`); a table is carried into a larger
region that adds no robot (:func:`reshape`); and the reconstruction asks which
split of a set between two tables attains a value (:func:`divide`).  Every robot
the larger region closes must be in each row that is kept (``models/degree_limits.md``
section 8b).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from . import kernels
from .layout import Layout

__all__ = ["Clock", "Table", "divide", "join", "least", "reshape", "value"]


class Clock(Protocol):
    """What a join needs of the DP's clock: a compiled loop run within the pair budget the deadline leaves."""

    def run(self, kernel, *args) -> np.ndarray: ...


#: Each table is its layout and its values, ``[row, hop count]``, or ``None`` where no row can be built.
Table = tuple[Layout, np.ndarray] | None


def reshape(t: Table, out: Layout) -> Table:
    """``t``'s rows as rows of ``out``, a layout of a larger region holding nothing more (a child that moves)."""
    if t is None:
        return None
    lay, values = t
    closed = out.done & ~lay.done
    if closed & ~lay.mask:
        return None  # a robot closed here was never in reach
    need = lay.local(closed)
    to = kernels.index_weights(np.array([1 << out.index[b] if b in out.index else 0 for b in lay.bits]))
    rows = np.arange(lay.rows)
    rows = rows[(rows & need) == need]
    h = np.full((out.rows, values.shape[1]), np.inf)
    h[to[rows] + out.local(lay.done)] = values[rows]  # a robot this table holds always may be open there
    return (out, h) if np.isfinite(h).any() else None


def join(f: Table, g: Table, out: Layout, clock: Clock) -> Table:
    """The least ``f[A] + g[B]`` for each set ``A + B`` of ``out`` (disjoint regions, so disjoint sets)."""
    if f is None or g is None:
        return None
    if np.isfinite(f[1][:, -1]).sum() > np.isfinite(g[1][:, -1]).sum():
        f, g = g, f  # the sparser side outside
    (F, fv), (G, gv) = f, g
    closed = out.done & ~F.done & ~G.done
    if closed & ~(F.mask | G.mask):
        return None

    def to(lay: Layout, other: dict[int, int]) -> np.ndarray:
        return kernels.index_weights(np.array([1 << other[b] if b in other else 0 for b in lay.bits]))

    h = clock.run(
        kernels.join,
        fv,
        gv,
        to(F, G.index),
        to(F, out.index),
        to(G, out.index),
        F.local(closed & ~G.mask),
        G.local(closed),
        out.rows,
    )
    return (out, h) if np.isfinite(h).any() else None


def least(a: Table, b: Table) -> Table:
    """The least of two tables of the same layout."""
    if a is None or b is None:
        return a if b is None else b
    return a[0], np.minimum(a[1], b[1])


def value(t: Table, U: int, k: int) -> float:
    """``t``'s value for the set ``U`` within ``k`` hops (``inf`` when ``U`` is not one of its rows)."""
    if t is None or not t[0].holds(U):
        return np.inf
    return float(t[1][t[0].local(U), k])


def divide(f: Table, g: Table, U: int, k: int) -> tuple[float, int, int]:
    """The least ``f[U1, a] + g[U - U1, k - a]`` over the ways to share ``U`` and ``k``: value, ``U1``, ``a``."""
    if f is None or g is None:
        return np.inf, 0, 0
    (F, fv), (G, gv) = f, g
    if (F.done | G.done) & ~U:
        return np.inf, 0, 0
    rest = U & ~F.done & ~G.done
    if rest & ~(F.mask | G.mask) or F.done & G.done:
        return np.inf, 0, 0
    only_f, only_g, both = rest & F.mask & ~G.mask, rest & G.mask & ~F.mask, rest & F.mask & G.mask
    shared = [b for b in F.bits if both >> b & 1]
    in_f = kernels.index_weights(np.array([1 << F.index[b] for b in shared], dtype=np.int64))
    in_g = kernels.index_weights(np.array([1 << G.index[b] for b in shared], dtype=np.int64))
    A = F.local(only_f) + in_f
    B = G.local(only_g) + G.local(both) - in_g
    vals = fv[A, : k + 1] + gv[B, k::-1]
    i = int(np.argmin(vals))
    row, a = divmod(i, k + 1)
    return float(vals.flat[i]), F.whole(int(A[row])), int(a)
