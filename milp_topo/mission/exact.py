"""The exact mission optimum for small teams: a dynamic program over (tree, energy left).

Every rooted spanning tree of the ``n`` robots is enumerated once (``n^(n-2)``
of them), with its hop distances, degrees and each phase's traffic.  A state
after phase ``t`` is a tree ``G_t`` and the energy left (``h_{t+1}(v)`` for every
node, and the team energy left when the mission has one); its value is the
least weighted traffic of phases ``1..t`` that reaches it.  Two sequences that
reach the same state have the same future, so only the cheaper is kept
(Bellman's principle); a state whose every energy is at most another's at the
same tree, at no lower cost, is dropped (dominance).  The last phase takes, from
every state, the cheapest tree its energy allows.  So the result is the optimum
over all tree sequences, proven by enumeration.

Movements (eq. 5) from one tree to all trees are computed at once in numpy and
cached per source tree; every reported sequence is re-checked by the one
evaluator and the simulator (:func:`milp_topo.mission.result.replay`).

Size limits: ``n <= MAX_EXACT_NODES`` (7: 16,807 trees; 6: 1,296, the tested
range), at most ``MAX_STATES`` states and ``MAX_TRANSITIONS`` (state, tree) pairs per
phase; past them, a clear
:class:`~milp_topo.errors.OptionError` (too many robots) or the best sequence
found by the enumeration's myopic pass with termination ``node_limit``.

References
----------
.. [1] ``PROBLEM.md`` section 10; R. Bellman, *Dynamic Programming*, 1957.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from ..core.contract.result import NEVER, Deadline
from ..core.tolerances import SAME_TRAFFIC_RTOL
from ..errors import OptionError
from .model import Mission

__all__ = [
    "MAX_EXACT_NODES",
    "MAX_STATES",
    "MAX_TRANSITIONS",
    "ExactResult",
    "TreeTable",
    "solve_exact",
    "brute_force_sequences",
]

MAX_EXACT_NODES = 7
MAX_STATES = 200_000
#: At most this many (state, tree) pairs examined in one phase (about 2 us each in the inner loop).
MAX_TRANSITIONS = 5_000_000
_UNLIMITED = 1 << 40  # energy of a node without a budget: never runs out
_RTOL = SAME_TRAFFIC_RTOL  # sequences whose traffic is this close tie: the fewer hops win


@dataclass
class ExactResult:
    """The enumeration's answer: the trees (parent arrays), whether the optimum is proven, and why not."""

    trees: list[np.ndarray]
    proven: bool
    timed_out: bool
    reason: str | None = None
    info: dict[str, Any] = field(default_factory=dict)


class TreeTable:
    """Every tree rooted at the mission's root, with distances, degrees, phase costs and movements."""

    def __init__(self, mission: Mission):
        n, r = mission.n, mission.root_index
        self.n, self.root = n, r
        others = [v for v in range(n) if v != r]
        if n == 1:
            parents = np.full((1, 1), -1, dtype=np.int64)
        else:
            grid = np.array(list(itertools.product(range(n), repeat=n - 1)), dtype=np.int64)
            parents = np.full((len(grid), n), -1, dtype=np.int64)
            parents[:, others] = grid
            parents = parents[_acyclic(parents, r)]
        self.parents = parents
        K = len(parents)
        rows = np.arange(K)[:, None]
        climb = np.where(parents < 0, r, parents)
        self.climb = climb
        depth = np.zeros((K, n), dtype=np.int64)
        anc = np.zeros((K, n, n), dtype=bool)  # anc[k, v, w]: w is v or an ancestor of v
        cur = np.tile(np.arange(n), (K, 1))
        for _ in range(n):
            anc[rows, np.arange(n)[None, :], cur] = True
            depth += cur != r
            cur = climb[rows, cur]
        self.depth = depth
        common = anc[:, :, None, :] & anc[:, None, :, :]
        lca_depth = np.where(common, depth[:, None, None, :], -1).max(axis=3)
        self.dist = (depth[:, :, None] + depth[:, None, :] - 2 * lca_depth).astype(np.int64)
        deg = np.zeros((K, n), dtype=np.int64)
        for v in others:
            deg[:, v] += 1
            np.add.at(deg, (np.arange(K), parents[:, v]), 1)
        self.degree = deg
        scale = mission.flow_scale
        self.costs = np.array(
            [0.5 * np.einsum("kuv,uv->k", self.dist, (p.flows + p.flows.T) / scale) for p in mission.phases]
        )
        key = {tuple(p): k for k, p in enumerate(parents.tolist())}
        self.index = key
        self._moves: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.parents)

    def find(self, parent: np.ndarray) -> int:
        return self.index[tuple(int(x) for x in parent)]

    def movement(self, a: int) -> np.ndarray:
        """``m(v)`` (eq. 5) from tree ``a`` to every tree: a ``K x n`` array (cached per ``a``)."""
        got = self._moves.get(a)
        if got is not None:
            return got
        P, climb, n, r = self.parents, self.climb, self.n, self.root
        K = len(P)
        rows = np.arange(K)[:, None]
        same = P == P[a][None, :]
        nonmoving = np.zeros((K, n), dtype=bool)
        nonmoving[:, r] = True
        for _ in range(n):  # N: the root, then nodes whose parent is unchanged and non-moving
            nonmoving = same & nonmoving[rows, climb]
            nonmoving[:, r] = True
        anchor = np.where(nonmoving, np.arange(n)[None, :], climb)
        for _ in range(n):  # nearest Gf ancestor in N
            anchor = np.where(nonmoving[rows, anchor], anchor, climb[rows, anchor])
        cols = np.arange(n)[None, :]
        m = self.dist[a][cols, anchor] + self.dist[rows, cols, anchor] - 2
        m = np.where(nonmoving, 0, m).astype(np.int64)
        if len(self._moves) < 4096:
            self._moves[a] = m
        return m

    @cached_property
    def degree_ok(self) -> dict[tuple, np.ndarray]:
        return {}

    def allowed(self, limits: tuple[int | None, ...]) -> np.ndarray:
        """Trees that meet the degree limits ``limits``."""
        got = self.degree_ok.get(limits)
        if got is None:
            caps = np.array([self.n if d is None else d for d in limits], dtype=np.int64)
            got = (self.degree <= caps[None, :]).all(axis=1)
            self.degree_ok[limits] = got
        return got


def _acyclic(parents: np.ndarray, r: int) -> np.ndarray:
    """Rows whose parent pointers all lead to ``r`` (rooted spanning trees)."""
    K, n = parents.shape
    rows = np.arange(K)[:, None]
    cur = np.tile(np.arange(n), (K, 1))
    climb = np.where(parents < 0, r, parents)
    for _ in range(n):
        cur = climb[rows, cur]
    return (cur == r).all(axis=1)


def _energy(mission: Mission) -> tuple[np.ndarray, int]:
    h = np.array([_UNLIMITED if b is None else b for b in mission.base.budgets], dtype=np.int64)
    team = mission.base.max_total_hops
    return h, _UNLIMITED if team is None else int(team)


def check_size(mission: Mission) -> None:
    if mission.n > MAX_EXACT_NODES:
        raise OptionError(
            "policy",
            f"exact enumerates all n^(n-2) trees and works for n <= {MAX_EXACT_NODES} robots, got n = {mission.n}"
            " (use myopic, reserve or lookahead)",
        )


def solve_exact(mission: Mission, *, deadline: Deadline = NEVER) -> ExactResult:
    """The optimum over all tree sequences (dynamic program over tree and energy left).

    Ties (equal within ``1e-9`` relative) go to the sequence with fewer hops in all.

    Raises
    ------
    OptionError
        If ``n > MAX_EXACT_NODES``.
    """
    check_size(mission)
    table = TreeTable(mission)
    h, team = _energy(mission)
    finite = h < _UNLIMITED
    P = len(mission.phases)
    start = table.find(mission.base.initial_parent(mission.root_index))
    # state: (tree, energy tuple incl. team) -> (cost, hops, back-pointer)
    layer: dict[tuple, tuple[float, int, Any]] = {(start, tuple(h.tolist()) + (team,)): (0.0, 0, None)}
    history: list[dict[tuple, tuple[float, int, Any]]] = []
    peak = 1
    for t, phase in enumerate(mission.phases):
        ok = table.allowed(phase.max_degree)
        cap = _UNLIMITED if phase.max_total_hops is None else phase.max_total_hops
        cost = table.costs[t] * phase.duration
        nxt: dict[tuple, tuple[float, int, Any]] = {}
        if t < P - 1 and len(layer) * len(table) > MAX_TRANSITIONS:
            return _fallback(mission, table, "node_limit", len(layer))
        for state, (c0, hops0, _) in layer.items():
            if deadline.expired():
                return _fallback(mission, table, "time_limit", peak)
            a, energy = state
            e = np.array(energy[:-1], dtype=np.int64)
            m = table.movement(a)
            total = m.sum(axis=1)
            feasible = ok & (m <= e[None, :]).all(axis=1) & (total <= min(cap, energy[-1]))
            ks = np.flatnonzero(feasible)
            if t == P - 1:  # the last phase: only the cheapest move matters
                if not len(ks):
                    continue
                best = ks[np.lexsort((total[ks], cost[ks]))]
                k = int(best[0])
                ties = best[cost[best] <= cost[k] * (1 + _RTOL)]
                k = int(ties[np.argmin(total[ties])])
                key = (k, ())
                _relax(nxt, key, c0 + cost[k], hops0 + int(total[k]), state)
                continue
            for k in ks.tolist():
                left = np.where(finite, e - m[k], e)
                key = (
                    k,
                    tuple(left.tolist()) + (energy[-1] - int(total[k]) if energy[-1] < _UNLIMITED else energy[-1],),
                )
                _relax(nxt, key, c0 + cost[k], hops0 + int(total[k]), state)
            if len(nxt) > MAX_STATES:
                return _fallback(mission, table, "node_limit", len(nxt))
        if t < P - 1:
            nxt = _undominated(nxt)
        peak = max(peak, len(nxt))
        history.append(layer)
        layer = nxt
        if not layer:
            name = phase.name
            return ExactResult(
                [],
                proven=True,
                timed_out=False,
                reason=f"no tree sequence meets the limits up to phase {name!r}",
                info={"trees": len(table), "peak_states": peak},
            )
    best_key = min(layer, key=lambda s: (layer[s][0], layer[s][1]))
    best_cost = layer[best_key][0]
    ties = [s for s in layer if layer[s][0] <= best_cost * (1 + _RTOL)]
    best_key = min(ties, key=lambda s: (layer[s][1], layer[s][0]))
    trees = []
    key, depth = best_key, P
    while key is not None:
        depth -= 1
        trees.append(table.parents[key[0]].copy())
        back = (layer if depth == P - 1 else history[depth + 1])[key][2]
        key = back
    trees = trees[:-1][::-1]  # drop the start state (Gi)
    return ExactResult(trees, proven=True, timed_out=False, info={"trees": len(table), "peak_states": peak})


def _relax(layer: dict, key: tuple, cost: float, hops: int, back: Any) -> None:
    old = layer.get(key)
    if old is None or cost < old[0] * (1 - _RTOL) or (cost <= old[0] * (1 + _RTOL) and hops < old[1]):
        layer[key] = (cost, hops, back)


def _undominated(layer: dict) -> dict:
    """Drop states another state at the same tree beats: at least its energy everywhere, no higher cost."""
    by_tree: dict[int, list[tuple]] = {}
    for key in layer:
        by_tree.setdefault(key[0], []).append(key)
    out = {}
    for keys in by_tree.values():
        if len(keys) == 1 or len(keys) > 400:
            out.update({k: layer[k] for k in keys})
            continue
        energy = np.array([k[1] for k in keys], dtype=np.int64)
        cost = np.array([layer[k][0] for k in keys])
        for i, k in enumerate(keys):
            ge = (energy >= energy[i][None, :]).all(axis=1) & (cost <= cost[i])
            ge[i] = False
            strict = ((energy > energy[i][None, :]).any(axis=1)) | (cost < cost[i])
            if not (ge & strict).any() and not _earlier_twin(ge, strict, i):
                out[k] = layer[k]
    return out


def _earlier_twin(ge: np.ndarray, strict: np.ndarray, i: int) -> bool:
    """An identical state listed earlier (equal energy and cost) is kept instead of this one."""
    twins = np.flatnonzero(ge & ~strict)
    return bool(len(twins) and twins[0] < i)


def _fallback(mission: Mission, table: TreeTable, why: str, states: int) -> ExactResult:
    """The enumeration's myopic pass: each phase's cheapest tree within the energy left (never optimal by itself)."""
    h, team = _energy(mission)
    finite = h < _UNLIMITED
    a = table.find(mission.base.initial_parent(mission.root_index))
    trees = []
    for t, phase in enumerate(mission.phases):
        m = table.movement(a)
        total = m.sum(axis=1)
        cap = _UNLIMITED if phase.max_total_hops is None else phase.max_total_hops
        ok = table.allowed(phase.max_degree) & (m <= h[None, :]).all(axis=1) & (total <= min(cap, team))
        ks = np.flatnonzero(ok)
        if not len(ks):
            return ExactResult(trees, proven=False, timed_out=True, reason=f"stopped ({why}); no tree in phase {t + 1}")
        cost = table.costs[t][ks]
        best = ks[cost <= cost.min() * (1 + _RTOL)]
        k = int(best[np.argmin(total[best])])
        trees.append(table.parents[k].copy())
        h = np.where(finite, h - m[k], h)
        team = team - int(total[k]) if team < _UNLIMITED else team
        a = k
    return ExactResult(trees, proven=False, timed_out=True, info={"stopped": why, "states": states})


def brute_force_sequences(mission: Mission) -> tuple[float, list[np.ndarray] | None]:
    """The tests' ground truth: depth-first over every feasible tree sequence, no state merging.

    Movements come from the one evaluator (:func:`milp_topo.core.tree.evaluate.evaluate`,
    on the phase's problem without budgets), cached per pair of trees; feasibility
    is checked here against the budgets left.  Returns the least weighted traffic
    (mission's normalised unit; ``inf`` if no sequence exists) and one optimal
    sequence.
    """
    from ..core.tree.evaluate import evaluate

    check_size(mission)
    table = TreeTable(mission)
    free = mission.base.with_budgets([None] * mission.n).with_limits(max_total_hops=None, max_degree=None)
    cache: dict[int, np.ndarray] = {}

    def moves_from(a: int) -> np.ndarray:
        """The evaluator's ``m(v)`` from tree ``a`` to every tree (``K x n``), once per source tree."""
        if a not in cache:
            edges = tuple((int(p), v) for v, p in enumerate(table.parents[a]) if p >= 0)
            source = replace(free, edges=edges)
            cache[a] = np.array([evaluate(source, table.parents[k].copy()).movement for k in range(len(table))])
        return cache[a]

    h, team = _energy(mission)
    finite = h < _UNLIMITED
    best: list[Any] = [np.inf, None]
    P = len(mission.phases)

    def dfs(t: int, a: int, energy: np.ndarray, left: int, cost: float, seq: list[int]) -> None:
        if t == P:
            if cost < best[0]:
                best[0], best[1] = cost, list(seq)
            return
        phase = mission.phases[t]
        cap = _UNLIMITED if phase.max_total_hops is None else phase.max_total_hops
        limits = np.array([mission.n if d is None else d for d in phase.max_degree])
        m = moves_from(a)
        total = m.sum(axis=1)
        for k in range(len(table)):  # every tree, in turn: no state is merged with another
            if (table.degree[k] > limits).any() or (m[k] > energy).any() or total[k] > min(cap, left):
                continue
            seq.append(k)
            dfs(
                t + 1,
                k,
                np.where(finite, energy - m[k], energy),
                left - int(total[k]) if left < _UNLIMITED else left,
                cost + phase.duration * float(table.costs[t, k]),
                seq,
            )
            seq.pop()

    dfs(0, table.find(mission.base.initial_parent(mission.root_index)), h, team, 0.0, [])
    if best[1] is None:
        return np.inf, None
    return float(best[0]), [table.parents[k].copy() for k in best[1]]
