"""The rooted constrained problem solved exactly by dynamic programming over sets of movable robots.

Where few robots can move (``m`` of them, every other one forced to stay by
:func:`~milp_topo.core.bounds.nonmoving.forced_nonmoving`), every feasible tree is
a choice of which movable robots stay, and a forest of the moving ones hung below
staying anchors.  The traffic is a sum over tree edges of the requirement across
each edge (``PROBLEM.md`` section 2), so it depends only on the set below each
edge, not on where that set hangs; the anchor and the depth decide only whether
the movements and degrees are within the limits.  The DP computes, bottom-up over
``Gi``, the least traffic of each staying robot's part for every set of movable
robots it can hold, and for every anchor and depth the least traffic of a subtree of
every set of the robots that can hang there: exact with degree limits and budgets.
Each table ranges only over its open robots, those with places both inside and
outside its part (:mod:`.layout`); a join of tables of ``a`` and ``b`` open robots,
``o`` shared, enumerates at most ``2^(a + b - 2o) 3^o`` pairs.  Proof and figures:
``models/degree_limits.md`` sections 8 and 8b.

A team movement budget is modelled only with its hops counted (a column per hop
count; :func:`applies` says so); it is exact for any degree limits, infeasible
instances included.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ...core.contract.result import Deadline, RawResult, Termination, TimeUp
from ...core.instance.instance import Instance
from ...core.tree.evaluate import evaluate
from ...errors import InstanceError
from . import kernels
from .frontier import Table, divide, join, least, reshape, value
from .layout import Layout, Places
from .scope import applies, counted_hops

__all__ = ["SubsetResult", "solve_by_subsets", "solve_subsets"]


@dataclass
class SubsetResult:
    """The DP's answer.

    Attributes
    ----------
    parent : numpy.ndarray or None
        An optimal tree (parent array, root ``-1``), or ``None`` when no tree meets
        the limits.
    value : float
        Its traffic as the DP sums it (``inf`` when no tree exists): the optimum.
    movable : int
        ``m``, the robots the DP chose between staying and moving.
    seconds : float
        Wall seconds of the DP and the tree's reconstruction.
    """

    parent: np.ndarray | None
    value: float
    movable: int
    seconds: float
    info: dict = field(default_factory=dict)


#: Pairs of sets the compiled loops enumerate per second, a low estimate (2e8 measured over the whole DP
#: at m = 19-20, n = 30, on the shared 2-core machine): a deadline becomes a budget of pairs for each
#: loop, so a loop stops within the time left rather than after it.
PAIRS_PER_SECOND = 1e8


class _Clock:
    """The deadline, and the pair budget it leaves each compiled loop (``TimeUp`` when one runs out)."""

    def __init__(self, deadline: Deadline) -> None:
        self.deadline = deadline
        self.pairs = 0

    def check(self) -> None:
        self.deadline.check()

    def run(self, kernel, *args) -> np.ndarray:
        """``kernel(*args, budget)``'s table; ``TimeUp`` when it stopped short of the budget."""
        left = self.deadline.remaining()
        budget = (1 << 62) if left is None else int(left * PAIRS_PER_SECOND)
        out, pairs = kernel(*args, budget)
        self.pairs += int(pairs)
        if pairs > budget:
            raise TimeUp
        return out


@dataclass
class _Setup:
    """What every stage of the DP reads: the robots, their bits and places, the limits, the requirement."""

    n: int
    root: int
    pi: np.ndarray
    children: list[list[int]]
    forced: np.ndarray
    movable: np.ndarray  # index of the robot of each bit
    places: Places  # where each movable robot can be, and each table's layout
    depth_cap: np.ndarray  # [bit, w]: the deepest level below anchor w within the budget (-1: never)
    child_cap: np.ndarray  # [bit]: children a moving robot may hold (its degree limit less its parent)
    link_cap: np.ndarray  # [w]: links w may hold below it when it stays
    S: np.ndarray
    total: np.ndarray  # [v]: v's whole requirement
    order: np.ndarray  # Gi's preorder from the root
    first: np.ndarray  # c's Gi subtree is order[first[c]:last[c]]
    last: np.ndarray
    dist: np.ndarray  # [bit, w]: D(x, w)
    columns: int  # hop counts 0 .. columns - 1 (1: hops not counted)
    inside: list[np.ndarray]  # [c]: how many of each movable robot's places c's Gi subtree holds

    def subtree(self, c: int) -> np.ndarray:
        """``c``'s ``Gi`` subtree as a mask over the robots."""
        out = np.zeros(self.n, dtype=bool)
        out[self.order[self.first[c] : self.last[c]]] = True
        return out


def _setup(inst: Instance, root: int, hops: int | None, anchors: np.ndarray | None) -> _Setup:
    n = inst.n
    pi = inst.initial_parent(root)
    places = Places(inst, root, anchors)
    children: list[list[int]] = [[] for _ in range(n)]
    for v in range(n):
        if pi[v] >= 0:
            children[int(pi[v])].append(v)
    caps = inst.degree_caps()
    movable = places.movable
    order, first, last = _preorder(n, root, children)
    inside: list[np.ndarray] = [np.zeros(0)] * n
    for c in order[::-1]:
        inside[c] = places.column(int(c)) + sum((inside[k] for k in children[c]), np.zeros(len(movable), np.int64))
    return _Setup(
        n,
        root,
        pi,
        children,
        places.forced,
        movable,
        places,
        places.depth_cap,
        caps[movable] - 1,
        caps - (np.arange(n) != root),
        inst.sym_flows,
        inst.sym_flows.sum(axis=1),
        order,
        first,
        last,
        inst.gi_distances[movable, :].astype(np.int64),
        1 if hops is None else hops + 1,
        inside,
    )


@dataclass
class _Local:
    """The robots that can hang below one anchor, with bits of their own: what the anchor's loops read."""

    bits: np.ndarray  # each local robot's bit among all movable ones
    movable: np.ndarray  # each local robot's index
    depth_cap: np.ndarray
    child_cap: np.ndarray
    link_cap: np.ndarray
    cut: np.ndarray  # [X]: requirement across the set X of local robots
    full: int
    columns: int
    dist: np.ndarray

    @property
    def layout(self) -> Layout:
        return Layout(tuple(int(b) for b in self.bits), 0)


def _local(setup: _Setup, w: int) -> _Local:
    bits = setup.places.anchor_bits(w)
    robots = setup.movable[bits]
    cut = kernels.cut_weights(np.ascontiguousarray(setup.S[np.ix_(robots, robots)]), setup.total[robots])
    return _Local(
        bits,
        robots,
        setup.depth_cap[bits],
        setup.child_cap[bits],
        setup.link_cap,
        cut,
        (1 << len(bits)) - 1,
        setup.columns,
        setup.dist[bits],
    )


def _empty(shape: tuple[int, ...]) -> np.ndarray:
    """The table of the empty set alone: 0 traffic with any number of hops."""
    t = np.full(shape, np.inf)
    t[0, :] = 0.0
    return t


def _hops_at(setup: _Local, w: int, depth: int) -> np.ndarray:
    """Each moving robot's movement as a subtree's root at ``depth`` below ``w`` (eq. 5; 0 when not counted)."""
    if setup.columns == 1:
        return np.zeros(len(setup.movable), dtype=np.int64)
    return np.maximum(setup.dist[:, w] + depth - 2, 0)


@dataclass
class _Level:
    """The subtrees and forests of one depth below an anchor.

    ``trees[X]``: the least traffic of a subtree with set ``X`` whose root is at this
    depth; ``chain[j]``: of a forest of at most ``j`` such subtrees (``j`` below the
    number of robots allowed here, ``size``); ``unlimited``: of any forest.
    """

    trees: np.ndarray
    universe: int
    size: int
    chain: list[np.ndarray]
    unlimited: np.ndarray | None

    def forests(self, j: int) -> np.ndarray:
        """Forests of at most ``j`` subtrees (``j >= size`` is no limit: a forest has at most ``size``)."""
        if j >= self.size:
            assert self.unlimited is not None
            return self.unlimited
        return self.chain[j]


def _level(T: np.ndarray, universe: int, limits: set[int], clock: _Clock) -> _Level:
    """The forests of ``T``'s subtrees for each number of subtrees in ``limits`` (and every smaller one)."""
    size = bin(universe).count("1")
    empty = _empty(T.shape)
    chain = [empty]
    small = [j for j in limits if j < size]
    for j in range(1, max(small, default=0) + 1):
        if j == 1:  # one subtree: T itself (no loop needed), and the empty forest
            one = T.copy()
            one[0, :] = 0.0
            chain.append(one)
            continue
        chain.append(clock.run(kernels.blocks, T, chain[-1], universe, False))
    unlimited = clock.run(kernels.blocks, T, empty, universe, True) if max(limits) >= size else None
    return _Level(T, universe, size, chain, unlimited)


@dataclass
class _Anchor:
    """An anchor's tables, depth by depth (kept for the reconstruction)."""

    w: int
    row_of: np.ndarray
    levels: dict[int, _Level]


def _anchor(setup: _Local, w: int, clock: _Clock, keep: bool) -> tuple[dict[int, np.ndarray], _Anchor | None]:
    """The forests hung directly below a staying ``w`` (depth 1), for every number of links it may give them."""
    caps = setup.depth_cap[:, w]
    empty = _empty((setup.full + 1, setup.columns))
    rows = sorted({int(c) for c in setup.child_cap if c >= 0} | {0})
    row_of = np.array([rows.index(int(c)) if c >= 0 else 0 for c in setup.child_cap], dtype=np.int64)
    room = int(max(setup.link_cap[w], 0))
    kept = _Anchor(w, row_of, {}) if keep else None
    top = int(caps.max()) if len(caps) else 0
    below = np.stack([empty] * len(rows))
    level1: dict[int, np.ndarray] = {j: empty for j in range(room + 1)}
    for depth in range(top, 0, -1):
        clock.check()
        may = caps >= depth
        universe = int(sum(1 << int(b) for b in np.flatnonzero(may)))
        T = clock.run(kernels.subtrees, setup.cut, below, row_of, may, _hops_at(setup, w, depth), universe, len(caps))
        lv = _level(T, universe, set(rows) | (set(range(room + 1)) if depth == 1 else set()), clock)
        if kept is not None:
            kept.levels[depth] = lv
        below = np.stack([lv.forests(r) for r in rows])
        if depth == 1:
            level1 = {j: lv.forests(j) for j in range(room + 1)}
    return level1, kept


def _starts(setup: _Setup, c: int, clock: _Clock, keep: bool) -> tuple[list[Table], _Local, _Anchor | None]:
    """``c`` staying with its hung forest: ``start[r]``, ``r`` links left for its staying children.

    With ``keep`` the forest's levels are kept too (for the reconstruction).
    """
    local = _local(setup, c)
    links = int(setup.link_cap[c])
    forests, kept = _anchor(local, c, clock, keep)
    own = 0 if setup.forced[c] else 1 << int(setup.places.bit[c])
    out = setup.places.layout(setup.places.column(c))
    start: list[Table] = []
    for r in range(links + 1):
        lay = Layout(local.layout.bits, own)
        start.append(reshape((lay, forests[links - r]), out))
    return start, local, kept


def _steps(
    setup: _Setup, c: int, tables: list, clock: _Clock, keep: bool = False
) -> tuple[list[list[Table]], _Local, _Anchor | None]:
    """``c``'s tables after each ``Gi`` child: ``steps[i][r]``, ``r`` links left for the children after it."""
    start, local, kept = _starts(setup, c, clock, keep)
    links = int(setup.link_cap[c])
    here = setup.places.column(c)
    steps = [start]
    for k in setup.children[c]:
        clock.check()
        here = here + setup.inside[k]
        out = setup.places.layout(here)
        prev = steps[-1]
        may_move = not setup.forced[k] and not setup.places.closes(setup.inside[k])
        nxt: list[Table] = []
        for r in range(links + 1):
            moves = reshape(prev[r], out) if may_move else None
            stays = join(prev[r + 1], tables[k], out, clock) if r < links else None
            nxt.append(least(moves, stays))
        steps.append(nxt)
    return steps, local, kept


def _own_cut(setup: _Setup, c: int, lay: Layout) -> np.ndarray:
    """``cut(F_c + U)`` for each row's set ``U``: ``F_c`` the forced robots of ``c``'s ``Gi`` subtree.

    ``cut(Z + X) = cut(Z) + cut(X) - 2 S(Z, X)`` for disjoint ``Z`` (``F_c`` and the
    closed robots) and ``X`` (the open ones of the row).
    """
    S, sub = setup.S, setup.subtree(c)
    closed = [int(setup.movable[b]) for b in range(len(setup.movable)) if lay.done >> b & 1]
    Z = np.concatenate([np.flatnonzero(sub & setup.forced), np.array(closed, dtype=np.int64)])
    R = setup.movable[list(lay.bits)].astype(np.int64)
    base = float(S[Z].sum() - S[np.ix_(Z, Z)].sum())
    cut = kernels.cut_weights(np.ascontiguousarray(S[np.ix_(R, R)]), setup.total[R])
    return base + cut - 2.0 * kernels.linear_weights(S[np.ix_(Z, R)].sum(axis=0))


def _table(setup: _Setup, c: int, tables: list, clock: _Clock) -> Table:
    """``G_c``: the least traffic of ``c``'s part (``c`` staying) for each set of movable robots it holds."""
    if setup.link_cap[c] < 0:
        return None
    steps = _steps(setup, c, tables, clock)[0]
    out: Table = None
    for t in steps[-1]:
        out = least(out, t)
    if out is None or c == setup.root:
        return out
    return out[0], out[1] + _own_cut(setup, c, out[0])[:, None]


def solve_by_subsets(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline,
    hops: int | None = None,
    traffic_at_most: float | None = None,
    anchors: np.ndarray | None = None,
) -> SubsetResult:
    """Solve the rooted constrained problem by the subset DP; the optimum and a tree that attains it.

    ``instance`` should be :attr:`Instance.normalized` (the caller scales back).
    With ``hops`` the DP also counts the team's movement (a column per hop count,
    ``0..hops``): the result is the least traffic within ``hops`` hops (a team
    budget), and ``info["frontier"]`` the least traffic within each number of hops
    up to it (the traffic/movement trade-off of ``PROBLEM.md`` section 9).  With
    ``traffic_at_most`` as well, the tree is the one of fewest hops (at most ``hops``)
    among those of traffic at most that; ``parent`` is ``None`` when there is none.
    With ``anchors`` (``[robot, w]``, boolean) a moving robot hangs only below an anchor
    it allows: the optimum over those trees, every one of them feasible for ``instance``
    (a neighbourhood of :mod:`~milp_topo.exact.subsets.lns`; not the instance's optimum).
    Raises :class:`~milp_topo.core.contract.result.TimeUp` when the deadline passes
    and ``ValueError`` when :func:`~.scope.applies` says no.
    """
    why = applies(instance, root, hops=hops, anchors=anchors)
    if why is not None:
        raise ValueError(why)
    t0 = time.perf_counter()
    setup = _setup(instance, root, hops, anchors)
    clock = _Clock(deadline)
    tables: list[Table] = [None] * setup.n
    for c in setup.order[::-1]:  # children before parents
        clock.check()
        tables[c] = _table(setup, c, tables, clock)
    top = tables[root]
    frontier = np.full(setup.columns, np.inf) if top is None else top[1][0, :].copy()  # one row: all closed
    k = setup.columns - 1
    if traffic_at_most is not None:
        within = np.flatnonzero(frontier <= traffic_at_most)
        k = int(within[0]) if len(within) else -1
    value = float(frontier[k]) if k >= 0 else np.inf
    parent = None if not np.isfinite(value) else _rebuild(setup, tables, clock, k)
    info: dict = {"pairs": clock.pairs, "widest": max((len(t[0].bits) for t in tables if t is not None), default=0)}
    if hops is not None:
        info.update(frontier=frontier, hops=k if k >= 0 else None)
    return SubsetResult(parent, value, len(setup.movable), time.perf_counter() - t0, info)


def _preorder(n: int, root: int, children: list[list[int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Gi``'s preorder from the root, and each robot's run ``order[first[v]:last[v]]`` (its subtree)."""
    order: list[int] = []
    first = np.zeros(n, dtype=np.int64)
    last = np.zeros(n, dtype=np.int64)
    stack = [(root, False)]
    while stack:
        v, done = stack.pop()
        if done:
            last[v] = len(order)
            continue
        first[v] = len(order)
        order.append(v)
        stack.append((v, True))
        stack.extend((k, False) for k in reversed(children[v]))
    return np.array(order, dtype=np.int64), first, last


def _rebuild(setup: _Setup, tables: list, clock: _Clock, k: int) -> np.ndarray:
    """A tree attaining the root's value: the staying parts top-down, each with its hung forest."""
    parent = np.full(setup.n, -1, dtype=np.int64)
    todo = [(setup.root, (1 << len(setup.movable)) - 1, k)]
    while todo:
        c, U, hops = todo.pop()
        if c != setup.root:
            parent[c] = setup.pi[c]
        clock.check()
        steps, local, kept = _steps(setup, c, tables, clock, keep=True)
        r = int(np.argmin([value(t, U, hops) for t in steps[-1]]))
        for i in range(len(setup.children[c]), 0, -1):
            kid, prev = setup.children[c][i - 1], steps[i - 1]
            closed = setup.forced[kid] or setup.places.closes(setup.inside[kid])
            moves = np.inf if closed else value(prev[r], U, hops)
            stays, U1, a = divide(prev[r + 1], tables[kid], U, hops) if r + 1 < len(prev) else (np.inf, 0, 0)
            if stays < moves:
                todo.append((kid, U & ~U1, hops - a))
                U, hops, r = U1, a, r + 1
        X = U & ~(0 if setup.forced[c] else 1 << int(setup.places.bit[c]))
        if X:  # c's own forest, from the levels its tables were just built with
            assert kept is not None
            _hang(local, kept, c, 1, int(setup.link_cap[c]) - r, local.layout.local(X), hops, parent)
    return parent


def _submasks(X: int) -> np.ndarray:
    """Every subset of ``X`` as an array of masks."""
    bits = [1 << b for b in range(X.bit_length()) if X >> b & 1]
    subs = np.zeros(1, dtype=np.int64)
    for b in bits:
        subs = np.concatenate([subs, subs | b])
    return subs


def _split(f: np.ndarray, g: np.ndarray, X: int, k: int, holding: int = 0) -> tuple[float, int, int]:
    """The least ``f[A, a] + g[X - A, k - a]`` over ``A`` subset of ``X`` holding ``holding`` and ``a <= k``.

    Returns the value, that ``A`` and that ``a``.
    """
    subs = _submasks(X)
    if holding:
        subs = subs[(subs & holding) == holding]
    vals = f[subs, : k + 1] + g[X ^ subs, k::-1]
    i = int(np.argmin(vals))
    row, a = divmod(i, k + 1)
    return float(vals.flat[i]), int(subs[row]), int(a)


def _hang(setup: _Local, kept: _Anchor, up: int, depth: int, links: int, X: int, hops: int, parent: np.ndarray) -> None:
    """Hang the set ``X`` as at most ``links`` subtrees below ``up`` at ``depth``, within ``hops`` (as chosen)."""
    lv = kept.levels[depth]
    while X:
        rest = lv.forests(links if links >= lv.size else links - 1)
        _, A, a = _split(lv.trees, rest, X, hops, holding=X & -X)
        _subtree(setup, kept, up, depth, A, a, parent)
        X ^= A
        hops -= a
        links = links if links >= lv.size else links - 1


def _subtree(setup: _Local, kept: _Anchor, up: int, depth: int, A: int, hops: int, parent: np.ndarray) -> None:
    """The subtree of set ``A`` at ``depth`` below ``up`` within ``hops``: its root as chosen, the rest below."""
    lv = kept.levels[depth]
    deeper = kept.levels.get(depth + 1)
    caps = setup.depth_cap[:, kept.w]
    best, root, left = np.inf, -1, 0
    hop_of = _hops_at(setup, kept.w, depth)
    for b in range(A.bit_length()):
        if not (A >> b & 1) or caps[b] < depth:
            continue
        own = int(hop_of[b])
        if own > hops:
            continue
        rest = A ^ (1 << b)
        k = int(setup.child_cap[b])
        if rest == 0:
            value = 0.0
        elif deeper is None or k <= 0:
            value = np.inf
        else:
            value = float(deeper.forests(k)[rest, hops - own])
        if value < best:
            best, root, left = value, b, hops - own
    assert root >= 0 and np.isclose(setup.cut[A] + best, lv.trees[A, hops], rtol=1e-12, atol=0.0)
    v = int(setup.movable[root])
    parent[v] = up
    rest = A ^ (1 << root)
    if rest:
        assert deeper is not None
        _hang(setup, kept, v, depth + 1, int(setup.child_cap[root]), rest, left, parent)


def solve_subsets(instance: Instance, root: int, *, deadline: Deadline, seed: int | None = None) -> RawResult:
    """Method ``subsets``: :func:`solve_by_subsets` on the normalised instance as a raw result (``seed`` unused).

    A team budget that may bind is counted in the DP's hops.  Refused with an
    :class:`~milp_topo.errors.InstanceError` naming the reason where
    :func:`~.scope.applies` says no (a table over more than :data:`~.scope.MAX_OPEN` open movable
    robots, or tables too large).  Out of time: the initial tree when it meets the
    limits, unproven, else no tree.
    """
    hops = counted_hops(instance)
    why = applies(instance, root, hops=hops)
    if why is not None:
        raise InstanceError(instance.source, "method subsets", why)
    work = instance.normalized
    try:
        res = solve_by_subsets(work, root, deadline=deadline, hops=hops)
    except TimeUp:
        initial = instance.initial_parent(root)
        meets = evaluate(instance, initial).feasible
        return RawResult(
            parent=initial if meets else None,
            termination=Termination.TIME_LIMIT,
            info={"subsets": {"stopped": "time_limit"}},
            reason=None if meets else "the time limit ran out before the subset DP finished",
        )
    info = {"subsets": {"movable": res.movable, "seconds": res.seconds}}
    if res.parent is None:
        return RawResult(
            parent=None,
            termination=Termination.PROVEN,
            info=info,
            reason="no tree meets the budgets and the degree limits (proven by the subset DP)",
        )
    return RawResult(
        parent=res.parent, termination=Termination.PROVEN, bound=res.value * instance.flow_scale, info=info
    )
