"""Which movable robots each table of the subset DP ranges over: its frontier (numpy only, no numba).

A table of the DP belongs to a *region*, a set of robots: the staying part of
``c`` (its ``Gi`` subtree) or a part of it.  A movable robot can be in only a few
places: at its own spot (staying) or hung below an anchor ``w`` it can reach
within its budget.  Of the movable robots,

- those with no place in the region are in none of the table's sets;
- those with *every* place in the region (``done``) are in all of them: in a
  feasible tree they are somewhere, and everywhere they can be is inside;
- only the rest, the robots with places both inside and outside (``bits``), are
  open, so the table has ``2^len(bits)`` rows instead of ``2^m``.

With budgets most robots reach only anchors near their own spot, so the frontier
stays far below ``m`` (uniform n = 50, d = 4, h_max 10: 14-19 open robots of
27-31 movable ones).  Proof: ``models/degree_limits.md`` section 8b.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...core.bounds.nonmoving import forced_nonmoving
from ...core.instance.instance import Instance

__all__ = ["Layout", "Places", "depth_caps", "plan"]


def depth_caps(inst: Instance, root: int, movable: np.ndarray, anchors: np.ndarray | None = None) -> np.ndarray:
    """``[bit, w]``: the deepest level below anchor ``w`` a movable robot may hang at (``-1``: never).

    ``anchors`` (``[robot, w]``, boolean; ``None``: all) restricts the anchors each robot may
    hang below, as a neighbourhood of the large-neighbourhood search does (``lns.py``).

    Robot ``x`` hung at level ``l`` below ``w`` moves ``D(x, w) + l - 2`` hops (eq. 5), so
    ``l <= h(x) + 2 - D(x, w)``; an anchor in ``x``'s own ``Gi`` subtree would stay while
    ``x`` moves (the staying set is closed under ``Gi`` parents), and a degree limit of 0
    keeps a robot out of every tree (``n >= 2``).
    """
    D = inst.gi_distances
    h = inst.budget_caps()
    cap = (h[movable, None] + 2 - D[movable, :]).astype(np.int64)
    cap = np.minimum(cap, len(movable))
    below = D[root, None, :] == D[root, movable, None] + D[movable, :]
    cap[below] = -1
    cap[inst.degree_caps()[movable] - 1 < 0] = -1
    if anchors is not None:
        cap[~anchors[movable, :]] = -1
    return cap


@dataclass(frozen=True)
class Layout:
    """The rows of one table: its open robots (``bits``, by their bit among the movable ones) and ``done``.

    Row ``X`` (a mask over ``bits``) stands for the set ``done + {bits[i] : i in X}``;
    ``done`` is a mask over the movable robots' bits (a Python integer: any ``m``).
    """

    bits: tuple[int, ...]
    done: int
    index: dict[int, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", {b: i for i, b in enumerate(self.bits)})

    @property
    def rows(self) -> int:
        return 1 << len(self.bits)

    @property
    def mask(self) -> int:
        """The open robots as a mask over the movable robots' bits."""
        return sum(1 << b for b in self.bits)

    def holds(self, U: int) -> bool:
        """Whether the set ``U`` (a mask over all movable bits) is one of this table's rows."""
        return not (self.done & ~U) and not (U & ~(self.done | self.mask))

    def local(self, U: int) -> int:
        """The row of ``U``'s open robots."""
        return sum(1 << i for i, b in enumerate(self.bits) if U >> b & 1)

    def whole(self, X: int) -> int:
        """The set of row ``X``, ``done`` included."""
        return self.done | sum(1 << b for i, b in enumerate(self.bits) if X >> i & 1)


class Places:
    """Where each movable robot can be: its own spot, and below each anchor it can reach (and may: ``anchors``)."""

    def __init__(self, inst: Instance, root: int, anchors: np.ndarray | None = None) -> None:
        self.forced = forced_nonmoving(inst, root)
        self.movable = np.flatnonzero(~self.forced)
        self.bit = np.full(inst.n, -1, dtype=np.int64)
        self.bit[self.movable] = np.arange(len(self.movable))
        self.depth_cap = depth_caps(inst, root, self.movable, anchors)
        at = self.depth_cap >= 1
        at[np.arange(len(self.movable)), self.movable] = True  # its own spot
        self.at = at  # [bit, robot]
        self.count = at.sum(axis=1)

    def column(self, v: int) -> np.ndarray:
        """How many of each movable robot's places robot ``v`` holds (its spot and its anchor): 0 or 1."""
        return self.at[:, v].astype(np.int64)

    def layout(self, inside: np.ndarray) -> Layout:
        """The layout of a table over a region, given how many of each robot's places it holds."""
        done = inside == self.count
        bits = np.flatnonzero((inside > 0) & ~done)
        return Layout(tuple(int(b) for b in bits), sum(1 << int(b) for b in np.flatnonzero(done)))

    def closes(self, inside: np.ndarray) -> bool:
        """Whether a region holds every place of some movable robot (it then holds that robot in every set)."""
        return bool((inside == self.count).any())

    def anchor_bits(self, w: int) -> np.ndarray:
        """The movable robots that can hang below ``w`` (bits, ascending)."""
        return np.flatnonzero(self.depth_cap[:, w] >= 1)


def join_pairs(a: int, b: int, overlap: int) -> float:
    """Pairs of rows a join of tables of ``a`` and ``b`` open robots (``overlap`` shared) enumerates at most."""
    return 2.0 ** (a + b - 2 * overlap) * 3.0**overlap


@dataclass
class Forecast:
    """What the DP will hold and do, counted before it runs."""

    widest: int  # the most open robots of a table, or robots below an anchor
    entries: int  # rows of the staying tables it keeps (times the hop columns)
    pairs: float  # pairs of rows its loops enumerate, an upper estimate
    steps: int = 0  # the most rows one robot's fold holds at once (every step, every count of links left)


def plan(
    inst: Instance, root: int, columns: int = 1, widest: int | None = None, anchors: np.ndarray | None = None
) -> Forecast:
    """The DP's tables and work for ``inst`` rooted at ``root`` (anchors restricted to ``anchors``), not running it.

    ``O(n m)``; with ``widest`` it stops at the first table wider than that (the DP will not run).
    """
    places = Places(inst, root, anchors)
    n = inst.n
    pi = inst.initial_parent(root)
    children: list[list[int]] = [[] for _ in range(n)]
    for v in range(n):
        if pi[v] >= 0:
            children[int(pi[v])].append(v)
    links = int(max(inst.degree_caps().max(), 1))
    out = Forecast(0, 0, 0.0)
    inside: dict[int, np.ndarray] = {}
    layouts: dict[int, Layout] = {}
    for c in _postorder(root, children):
        below = places.depth_cap[:, c]
        for depth in range(1, int(below.max(initial=0)) + 1):
            u = int((below >= depth).sum())
            out.widest = max(out.widest, u)
            out.pairs += (links + 1) * 3.0**u
        here = places.column(c)
        lay = places.layout(here)
        held = lay.rows
        for k in children[c]:
            here = here + inside.pop(k)
            joined = places.layout(here)
            other = layouts.pop(k)
            overlap = len(set(lay.bits) & set(other.bits))
            out.pairs += 2 * (links + 1) * join_pairs(len(lay.bits), len(other.bits), overlap)
            out.widest = max(out.widest, len(joined.bits))
            lay = joined
            held += lay.rows
        out.steps = max(out.steps, held * (links + 1))
        inside[c], layouts[c] = here, lay
        out.entries += lay.rows
        if widest is not None and out.widest > widest:
            break
    out.entries *= columns
    out.steps *= columns
    out.pairs *= columns * (columns + 1) / 2.0
    return out


def _postorder(root: int, children: list[list[int]]) -> list[int]:
    out: list[int] = []
    stack = [(root, False)]
    while stack:
        v, done = stack.pop()
        if done:
            out.append(v)
            continue
        stack.append((v, True))
        stack.extend((k, False) for k in children[v])
    return out
