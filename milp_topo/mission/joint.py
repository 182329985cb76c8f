"""The exact mission method past the enumeration: one MILP over all the phases of a window.

Each phase ``j`` of a :class:`~milp_topo.mission.window.Window` gets a copy of the
anchor formulation (:func:`milp_topo.exact.milp.anchor.assemble_anchor`) of its rooted
problem *from the window's start tree with the window's whole energy*
(:meth:`Window.instance`), with its own candidate sets (:func:`~milp_topo.exact.milp.presolve.reduce`).
By the triangle inequality on movement (``models/mission.md``, proven there) every
tree of a feasible sequence is a feasible final tree of that problem, so the copies
lose no sequence; their budget rows are valid cuts.  The rows of
:mod:`milp_topo.mission.coupling` then measure each phase's movement from the tree
of the phase before, and the mission's limits are rows on those movements:

- each robot's energy, ``sum_j m_j(v) <= h(v)``;
- each phase's own team budget, ``sum_v m_j(v) <= H_j``, and the mission's,
  ``sum_j sum_v m_j(v) <= H``;
- each phase's degree limits (in its copy).

The objective is ``sum_j d_j T_j(G_j)`` in the mission's normalised unit.  Each
copy carries the row ``T_j >= LB_j`` with a valid bound on phase ``j`` alone, and
with an incumbent of weighted cost ``U`` each copy's placements are pruned
(:func:`milp_topo.exact.milp.prune.prune`) against
``U_j = (U - sum_{i != j} d_i LB_i) / d_j``: a sequence of cost at most ``U`` has
``d_j T_j(G_j) <= U - sum_{i != j} d_i T_i(G_i) <= U_j d_j``, so no such sequence
loses a placement.  HiGHS solves the model through the one bridge
(:func:`milp_topo.exact.milp.highs.solve_standard_form`) with a
:class:`~milp_topo.exact.milp.settings.MilpSettings`; the trees it returns are
re-checked by the one evaluator and the simulator (:func:`milp_topo.mission.result.replay`).

References
----------
.. [1] ``PROBLEM.md`` sections 3, 9 and 10; ``models/mission.md``;
   ``models/milp_formulations.md`` (the anchor formulation, the pruning).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.bounds.cascade import reported_bound
from ..core.contract.result import Deadline, TimeUp
from ..core.tree.evaluate import evaluate
from ..exact.milp.anchor import anchor_start_values, assemble_anchor
from ..exact.milp.highs import solve_standard_form
from ..exact.milp.presolve import Reductions, reduce
from ..exact.milp.prune import prune
from ..exact.milp.rows import Assembly, Component, InfeasibleRow, Key, Rows
from ..exact.milp.settings import MilpSettings
from .coupling import Copy, Fixed, couple
from .window import Window, after_move

__all__ = ["JointResult", "JointModel", "build_joint", "solve_window", "sequence_cost"]


@dataclass
class JointResult:
    """The joint MILP's answer for a window (costs weighted, in the mission's normalised unit).

    Attributes
    ----------
    trees : list of numpy.ndarray or None
        One parent array per phase of the window (``None``: no sequence found).
    proven : bool
        HiGHS proved the sequence optimal for the window (or, without trees, that none exists).
    bound : float
        A valid lower bound on the window's optimum (``inf`` when proven infeasible).
    objective : float or None
        The weighted traffic of :attr:`trees`.
    time_limited : bool
    info : dict
        Model size, HiGHS status and nodes, seconds, pruning.
    """

    trees: list[np.ndarray] | None
    proven: bool
    bound: float
    objective: float | None
    time_limited: bool = False
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def infeasible(self) -> bool:
        return self.trees is None and self.proven


@dataclass
class JointModel:
    """The window's model: the standard form, every key's column, each copy's candidate sets."""

    window: Window
    assembly: Assembly
    reductions: list[Reductions]
    bounds: list[float]

    def tree(self, values: np.ndarray, cols: dict[Key, int], j: int) -> np.ndarray:
        """Phase ``j``'s parent array from a column vector (each movable node's largest arc)."""
        red = self.reductions[j]
        parent = np.asarray(self.window.start, dtype=np.int64).copy()
        for v in red.movable:
            parent[v] = max(red.parents[v], key=lambda u: values[cols[(f"parent#{j}", (u, v))]])
        return parent


def sequence_cost(window: Window, trees: Sequence[np.ndarray], chain: int | None = None) -> float | None:
    """The weighted traffic of ``trees`` for ``window`` (normalised unit), ``None`` if some move breaks a limit.

    ``chain``: the first ``chain`` trees are a sequence (default: all); each later
    (tail) tree is reached from tree ``chain - 1`` with the energy the chain leaves,
    its phase's own team budget only for the first tail (see :func:`build_joint`).
    """
    chain = len(trees) if chain is None else chain
    parent, budgets = window.start, window.budgets
    team = window.team_left
    total = 0.0
    state = (parent, budgets, team)
    for j, tree in enumerate(trees):
        t = window.first + j
        if j >= chain:
            parent, budgets, team = state  # a tail tree: from the chain's end
        caps = [c for c in (team, window.cap(j) if j <= chain else None) if c is not None]
        inst = window.mission.phase_instance(t, parent, budgets, max_total_hops=min(caps) if caps else None)
        ev = evaluate(inst, np.asarray(tree, dtype=np.int64), root=window.mission.nodes[window.root])
        if not ev.feasible:
            return None
        total += window.durations[j] * ev.cost
        if j < chain:
            budgets = after_move(budgets, ev.movement)
            team = None if team is None else team - ev.total_hops
            parent = ev.parent
            state = (parent, budgets, team)
    return float(total)


def build_joint(
    window: Window,
    *,
    deadline: Deadline,
    phase_bounds: Sequence[float] | None = None,
    upper: float | None = None,
    use_prune: bool = True,
    chain: int | None = None,
) -> JointModel | JointResult:
    """The joint model of ``window``, or a :class:`JointResult` when the presolve alone proves no sequence exists.

    ``phase_bounds``: a valid lower bound on each phase's traffic over the trees
    reachable from the start with the whole energy (default: the bound cascade,
    :func:`~milp_topo.core.bounds.cascade.reported_bound`); ``upper``: the weighted cost
    of a known sequence, for the pruning.  ``chain``: the first ``chain`` phases form
    the sequence (default: all); each later phase is a *tail* copy, its movement
    measured from phase ``chain - 1``'s tree (the terminal value of ``rolling``,
    :mod:`milp_topo.mission.rolling`).
    """
    k, n, root = window.size, window.mission.n, window.root
    chain = k if chain is None else chain
    if not 1 <= chain <= k:
        raise ValueError(f"chain must be in 1..{k}, got {chain}")
    insts = [window.instance(j) for j in range(k)]
    reds = [reduce(inst, root, deadline=deadline) for inst in insts]
    for j, red in enumerate(reds):
        if red.infeasible:
            name = window.mission.phases[window.first + j].name
            return JointResult(None, True, math.inf, None, info={"reason": f"phase {name!r}: {red.infeasible}"})
    if phase_bounds is None:
        phase_bounds = [reported_bound(inst, root, deadline=deadline).value for inst in insts]
    lbs = [float(b) for b in phase_bounds]
    d = window.durations
    pruned = 0
    if use_prune and upper is not None and math.isfinite(upper):
        weighted = float(np.dot(d, lbs))
        for j in range(k):
            cut = (upper - (weighted - d[j] * lbs[j])) / d[j]
            small = prune(reds[j], insts[j], cut, deadline=deadline)
            pruned += sum(v for key, v in small.stats.items() if key.startswith("pruned_") and key.endswith("pairs"))
            reds[j] = small
    asm = Assembly(objective_name="weighted_traffic")
    start = Fixed(window.start, root)
    dist0 = insts[0].gi_distances
    prev: Fixed = start
    objective: dict[Key, float] = {}
    const = 0.0
    moves: list[dict[int, Any]] = []
    for j in range(k):
        part = assemble_anchor(insts[j], reds[j], gomory_hu_cut=lbs[j] if lbs[j] > 0 else None)
        _add_copy(asm, part, j)
        const += d[j] * part.objective[0]
        for key, c in part.objective[1].items():
            renamed = (f"{key[0]}#{j}", key[1])
            objective[renamed] = objective.get(renamed, 0.0) + d[j] * c
        cur = Copy(j, reds[j], window.start, root, dist0)
        if j == 0:
            moves.append({v: cur.moves_from_start(v) for v in reds[0].movable})
        else:
            comps, rows, movement = couple(prev, cur, n)
            for name, index in comps:
                if index:
                    asm.components.append(Component(name, index))
            asm.rows += [r for r in rows if len(r)]
            moves.append(movement)
        if j < chain:  # a tail copy's move is from the chain's last tree: prev stays there
            prev = cur
    asm.rows += _limit_rows(window, moves, chain)
    asm.objective = (const, objective)
    model = JointModel(window, asm, reds, lbs)
    model.pruned = pruned  # type: ignore[attr-defined]
    return model


def _add_copy(asm: Assembly, part: Assembly, j: int) -> None:
    """Phase ``j``'s copy: every component and row renamed ``name#j``."""
    for comp in part.components:
        asm.components.append(Component(f"{comp.name}#{j}", comp.index, comp.lower, comp.upper, comp.binary))
    for group in part.rows:
        rows = Rows(f"{group.name}#{j}", scalar=group.scalar)
        rows.lower, rows.const, rows.upper = list(group.lower), list(group.const), list(group.upper)
        rows.terms = [{(f"{key[0]}#{j}", key[1]): c for key, c in t.items()} for t in group.terms]
        rows.index = group.index
        asm.rows.append(rows)


def _limit_rows(window: Window, moves: list[dict[int, Any]], chain: int) -> list[Rows]:
    """Each robot's energy, each phase's own team budget (past the first), the team's energy.

    Without tail copies (``chain == window.size``) the energy rows sum the moves of
    the sequence.  With tail copies each tail phase's move is measured from the
    chain's last tree, so each tail gets its own rows: the chain's moves plus its own
    (a phase after the window may spend all that the window leaves, once per tail
    phase: a relaxation, ``models/mission.md``).  A tail phase's own team budget
    applies only to the first tail (its move from the chain's last tree is real).
    """
    k = window.size
    paths = [list(range(chain))] if chain == k else [[*range(chain), j] for j in range(chain, k)]
    out = []
    energy = Rows("energy")
    for path in paths:
        for v, b in enumerate(window.budgets):
            if b is None or v == window.root:
                continue
            const, terms = _sum(moves[j][v] for j in path if v in moves[j])
            if terms:
                energy.le(const, terms, float(b))
    out.append(energy)
    caps = Rows("phase_team")
    for j in range(1, min(chain + 1, k)):
        cap = window.cap(j)
        if cap is not None:
            const, terms = _sum(moves[j].values())
            if terms:
                caps.le(const, terms, float(cap))
    out.append(caps)
    if window.team_left is not None:
        team = Rows("team")
        for path in paths:
            const, terms = _sum(e for j in path for e in moves[j].values())
            if terms:
                team.le(const, terms, float(window.team_left))
        out.append(team)
    return [r for r in out if len(r)]


def _sum(exprs: Any) -> tuple[float, dict[Key, float]]:
    const = 0.0
    terms: dict[Key, float] = {}
    for c, t in exprs:
        const += c
        for key, x in t.items():
            terms[key] = terms.get(key, 0.0) + x
    return const, {key: x for key, x in terms.items() if x != 0.0}


def _start_values(model: JointModel, cols: dict[Key, int], integer: np.ndarray, trees: Sequence[np.ndarray]):
    """The MIP start of a known sequence: every integer column of every copy (HiGHS completes the rest)."""
    w = model.window
    index = {c.name: c.index for c in model.assembly.components}
    out: dict[int, float] = {}
    for j, tree in enumerate(trees):
        red = model.reductions[j]
        ev = evaluate(w.instance(j), np.asarray(tree, dtype=np.int64), root=w.mission.nodes[w.root])
        if not ev.feasible:
            return None
        keyed: dict[Key, float] = {}
        for v in red.movable:
            p = int(ev.parent[v])
            if p not in red.parents[v]:
                return None  # the sequence uses an arc the copy does not have
            for u in red.parents[v]:
                keyed[(f"parent#{j}", (u, v))] = 1.0 if u == p else 0.0
        own = {name.split("#")[0]: idx for name, idx in index.items() if name.endswith(f"#{j}")}
        for (name, i), x in anchor_start_values(red, ev, own).items():
            keyed[(f"{name}#{j}", i)] = x
        for key, x in keyed.items():
            col = cols.get(key)
            if col is not None and integer[col]:
                out[col] = float(x)
    return out


def solve_window(
    window: Window,
    *,
    deadline: Deadline,
    settings: MilpSettings | None = None,
    start: Sequence[np.ndarray] | None = None,
    phase_bounds: Sequence[float] | None = None,
    use_prune: bool = True,
    chain: int | None = None,
) -> JointResult:
    """The optimum over all tree sequences of ``window`` by the joint MILP (proven when HiGHS proves it).

    Parameters
    ----------
    window : Window
    deadline : Deadline
        For the whole call (presolve, pruning, build, HiGHS).
    settings : MilpSettings, optional
        HiGHS's threads, options and seed (default: ``MilpSettings()``).
    start : sequence of numpy.ndarray, optional
        A feasible sequence of the window: the MIP start and the pruning's upper bound.
    phase_bounds : sequence of float, optional
        Valid bounds on each phase's traffic from the start with the whole energy.
    use_prune : bool
        Prune each copy against the start's cost (see the module's docstring).
    chain : int, optional
        The first ``chain`` phases are the sequence, the later ones tail copies from
        its last tree (:func:`build_joint`; default: all phases are the sequence).
        ``start`` is then still a sequence of every phase (feasible for the tails by
        the triangle inequality).

    Returns
    -------
    JointResult
    """
    t0 = time.perf_counter()
    settings = settings or MilpSettings()
    upper = None if start is None else sequence_cost(window, start)
    if upper is None:
        start = None
    try:
        model = build_joint(
            window, deadline=deadline, phase_bounds=phase_bounds, upper=upper, use_prune=use_prune, chain=chain
        )
    except TimeUp:
        return _unsolved(window, start, upper, "time_limit", t0, 0.0)
    if isinstance(model, JointResult):
        return model
    lower = float(np.dot(window.durations, model.bounds))
    try:
        form, cols = model.assembly.standard_form()
    except InfeasibleRow as exc:
        return JointResult(None, True, math.inf, None, info={"reason": str(exc)})
    if form.num_cols == 0:  # every robot is forced to stay: the start tree in every phase
        trees = [np.asarray(window.start, dtype=np.int64).copy() for _ in range(window.size)]
        cost = sequence_cost(window, trees)
        if cost is None:
            return JointResult(None, True, math.inf, None, info={"reason": "no tree meets the limits"})
        return JointResult(trees, True, cost, cost, info={"variables": 0})
    values = None if start is None else _start_values(model, cols, form.integer, start)
    built = time.perf_counter() - t0
    out = solve_standard_form(form, deadline=deadline, settings=settings, start=values)
    info = {
        "variables": form.num_cols,
        "binaries": int(np.count_nonzero(form.integer)),
        "constraints": form.num_rows,
        "highs_status": out.status,
        "nodes": out.nodes,
        "build_seconds": built,
        "seconds": time.perf_counter() - t0,
        "pruned_pairs": getattr(model, "pruned", 0),
    }
    bound = lower if out.bound is None or not math.isfinite(out.bound) else max(lower, float(out.bound))
    if out.values is None:
        if out.infeasible:
            return JointResult(None, True, math.inf, None, info=info)
        got = _unsolved(window, start, upper, out.status, t0, bound)
        got.info.update(info)
        return got
    trees = [model.tree(out.values, cols, j) for j in range(window.size)]
    cost = sequence_cost(window, trees, chain)
    if cost is None:
        from ..errors import SolverBug

        raise SolverBug("the joint mission MILP returned a sequence that breaks a limit")
    if start is not None and upper is not None and upper < cost:
        trees, cost = [np.asarray(t) for t in start], upper  # HiGHS's vector is worse than its start
    bound = cost if out.proven else min(bound, cost)
    return JointResult(trees, out.proven, bound, cost, time_limited=out.time_limited, info=info)


def _unsolved(window: Window, start, upper, why: str, t0: float, bound: float) -> JointResult:
    """No vector from HiGHS: the start sequence (if any), unproven, with the best bound known."""
    trees = None if start is None else [np.asarray(t) for t in start]
    if upper is not None:
        bound = min(bound, upper)
    info = {"stopped": why, "seconds": time.perf_counter() - t0}
    return JointResult(trees, False, bound, upper, time_limited=True, info=info)
