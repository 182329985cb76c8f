"""Method ``lns``: a large-neighbourhood search that re-solves neighbourhoods exactly with the MILP.

From the best of the paper's greedy and the local search it repeats: free a
neighbourhood of the current tree (:mod:`.neighbourhoods`: a subtree, the nodes
around one anchor, the endpoints of heavy flows, in turn), keep every other node
on its current parent, and solve that restricted problem exactly
(:func:`~milp_topo.exact.milp.model.build_model` with ``fixed_parents``, then
:func:`~milp_topo.exact.milp.model.solve_built` with the current tree as MIP
start).  The current tree is feasible for every restriction it defines, so a
sub-solve never ends worse than it started; a better tree is accepted only after
the one evaluator has checked it (budgets and the section-9 limits).

The size of the neighbourhood adapts (:class:`.neighbourhoods.SizeControl`);
when it covers every non-root node the sub-problem is the whole problem, and a
solved one proves the tree optimal.  The model is written out in
``models/lns.md``.

References
----------
.. [1] Shaw, "Using constraint programming and local search methods to solve
   vehicle routing problems", CP 1998 (large-neighbourhood search).
.. [2] ``PROBLEM.md`` sections 3, 4 and 9.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.bounds.cascade import reported_bound
from ..core.contract import progress
from ..core.contract.result import NEVER, Deadline, RawResult, Termination
from ..core.instance.instance import Instance
from ..core.tolerances import IMPROVEMENT_RTOL, proves
from ..core.tree.evaluate import Evaluation, evaluate
from ..core.tree.parent_array import tree_distance_matrix
from ..exact.milp.estimate import BUILD_SECONDS_PER_ROW
from ..exact.milp.formulations import FORMULATIONS
from ..exact.milp.highs import HighsResult
from ..exact.milp.model import build_model, solve_built
from ..exact.milp.presolve import reduce
from ..exact.milp.settings import MilpSettings
from ..heuristics.local import NoFeasibleStart, best_start, local_search
from ..heuristics.paper.greedy import greedy_tree
from .neighbourhoods import DEGREE_KIND, KINDS, SizeControl, neighbourhood
from .submodel import SUB_SETTINGS, build_submodel, solve_submodel

__all__ = ["solve_lns"]

DEFAULT_STALL_ROUNDS = 30  # without a time limit: stop after this many rounds without improvement
START_SHARE = 0.6  # of the limit, at most, for the greedy and local start (local converges in it to n = 200)
FIRST_SIZE = 6  # free nodes in the first neighbourhood
AFFECTED_PER_FREE = 3  # ... and at most this many affected nodes (free ones and their descendants) per free node
MIN_AFFECTED = 16
DEADLINE_MARGIN = 0.25  # seconds: no round starts with less left, no sub-solve ends closer to the deadline
FULL_SHARE = 0.5  # of the time left, for a whole-problem round
FULL_MAX_N = 150  # above this the search never starts with the whole problem
MAX_CANDIDATES = 5  # unaffected candidate parents per free node in a sub-model (the cheapest for its flows)
ROUND_SHARE = 0.2  # of the time left, for one neighbourhood's sub-solve (at least a second)
BOUND_SHARE = 0.25  # of the time limit, at most, for the lower bound
# Seconds per estimated row (the anchor formulation's estimate, exact.milp.formulations) for Pyomo
# to build the whole problem's model, at first method milp's measured rate
# (exact.milp.estimate.BUILD_SECONDS_PER_ROW), then learned from every build; compiling the model
# for HiGHS takes about COMPILE_FACTOR times the build again (measured at n = 40 and 80: 0.35-0.8),
# before HiGHS's own clock starts.
COMPILE_FACTOR = 0.8


@dataclass
class _Stats:
    """Counts and seconds per stage, reported in ``info["lns"]``."""

    rounds: int = 0
    improvements: int = 0
    skipped: int = 0
    timed_out: int = 0
    highs_mismatches: int = 0
    rejected_infeasible: int = 0
    affected: int = 0  # summed over the sub-model rounds
    sub_cols: int = 0
    sub_rows: int = 0


def solve_lns(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline,
    seed: int | None = None,
    threads: int | None = 1,
    stall_rounds: int | None = None,
    max_free: int | None = None,
) -> RawResult:
    """Method ``lns``: large-neighbourhood search with exact MILP re-solves.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    deadline : Deadline
        The search runs until it (anytime: the best tree so far is returned
        with termination ``time_limit``).  Without a limit it stops after
        ``stall_rounds`` rounds without improvement (termination ``completed``).
    seed : int, optional
        Seeds the neighbourhood draws (``None``: 0).  The same seed gives the
        same neighbourhoods and, with ``threads=1`` and sub-solves that finish
        inside their time share, the same tree.
    threads : int, optional
        HiGHS threads per sub-solve (default 1, for determinism).
    stall_rounds : int, optional
        Stop after this many rounds in a row without improvement (default: 30
        without a time limit, never with one).
    max_free : int, optional
        Largest neighbourhood (default: every non-root node, i.e. the whole
        problem, which a solved round then proves optimal).

    Returns
    -------
    RawResult
        The best tree, ``bound`` the strongest lower bound that fits a quarter of
        the time (:func:`~milp_topo.core.bounds.cascade.reported_bound`; a whole
        problem's MILP dual bound when larger), termination ``proven``
        (the whole problem was re-solved to optimality), ``completed`` or
        ``time_limit``; ``info["lns"]`` holds the rounds, improvements, kinds
        tried, sizes and seconds per stage.  No tree (``parent=None``) only if
        neither start meets the limits and nothing feasible was found.

    Examples
    --------
    >>> from milp_topo import read_instance, solve
    >>> sol = solve(read_instance("instances/paper_example.json"), method="lns", time_limit=20)
    >>> round(sol.objective, 6)
    1.85
    """
    t0 = time.perf_counter()
    norm = instance.normalized
    scale = instance.flow_scale
    n = norm.n
    rng = np.random.default_rng(0 if seed is None else seed)
    seconds: dict[str, float] = {"start": 0.0, "bound": 0.0, "neighbourhood": 0.0, "reduce": 0.0}
    seconds |= {"distances": 0.0, "build": 0.0, "solve": 0.0}
    stats = _Stats()

    # --- the bound: the strongest that fits a quarter of the time (cached for the solution layer) ---
    t = time.perf_counter()
    progress.update("lns: bound")
    lb = reported_bound(instance, root, deadline=deadline.share(BOUND_SHARE))
    rec = _Record(t0=t0, scale=scale, bound=lb.value / scale, bound_source=lb.source, seconds=seconds)
    seconds["bound"] = time.perf_counter() - t
    progress.update("lns: start", bound=rec.bound * scale)

    # --- the start: the best feasible of greedy (and the other starts) and local search --
    t = time.perf_counter()
    start_info = rec.start_info
    # best_start's repaired Gomory-Hu tree needs the cut tree: only when it fitted the bound's time
    current = _start(
        norm, root, deadline, seed, use_gomory_hu=lb.unconstrained is not None, info=start_info, scale=scale
    )
    seconds["start"] = time.perf_counter() - t
    if current is None:
        return RawResult(
            None,
            Termination.COMPLETED,
            bound=rec.bound * scale,
            info={"lns": {"start": start_info, "seconds": seconds, "bound_source": rec.bound_source}},
            reason="neither the greedy nor the local search nor the initial tree meets the limits, "
            "and the search needs a feasible tree to start from",
        )
    rec.start_cost = current.cost
    rec.history.append((time.perf_counter() - t0, current.cost * scale))
    if n <= 2:  # one tree at most: nothing to search
        rec.bound, rec.bound_source = current.cost, "only tree"
        return rec.result(current, Termination.PROVEN, {"stopped": "at most one tree"})

    # --- the search ---------------------------------------------------------------------
    high = n - 1 if max_free is None else max(1, min(max_free, n - 1))
    per_row = BUILD_SECONDS_PER_ROW
    settings = MilpSettings.checked(threads=threads, options=SUB_SETTINGS.options)
    size = SizeControl(_first_size(norm, root, high, deadline, per_row), min(2, high), high)
    stall_limit = stall_rounds if stall_rounds is not None else (None if deadline.limited else DEFAULT_STALL_ROUNDS)
    turns = (*KINDS, DEGREE_KIND) if norm.has_degree_limits else KINDS  # (the limits' own kind, neighbourhoods.py)
    caps = norm.degree_caps() if norm.has_degree_limits else None
    kinds = {k: {"tried": 0, "improved": 0, "skipped": 0} for k in (*turns, "full")}
    stall = 0
    distances: np.ndarray | None = None  # the current tree's all-pairs distances, for the sub-models
    termination, stopped = Termination.COMPLETED, ""
    while True:
        progress.update(f"lns: round {stats.rounds + 1}", best=current.cost * scale, bound=rec.bound * scale)
        if proves(rec.bound, current.cost):
            termination = Termination.PROVEN
            stopped = (
                "the whole problem was re-solved to optimality"
                if rec.bound_source == "milp"
                else (f"the tree meets the {rec.bound_source} bound")
            )
            break
        if deadline.expired() or (deadline.limited and deadline.remaining() < DEADLINE_MARGIN):
            termination, stopped = Termination.TIME_LIMIT, "time limit"
            break
        if stall_limit is not None and stall >= stall_limit:
            stopped = f"{stall} rounds in a row without improvement"
            break
        t = time.perf_counter()
        full = size.size >= n - 1
        kind = "full" if full else turns[(stats.rounds + stats.skipped) % len(turns)]
        limit = _affected_limit(size.size)
        free = neighbourhood(
            "subtree" if full else kind, current, norm.sym_flows, size.size, rng, max_affected=limit, caps=caps
        )
        seconds["neighbourhood"] += time.perf_counter() - t
        if full:
            res, per_row = _full_round(norm, root, current, deadline, settings, per_row, seconds)
            if res is None:  # the whole problem will not fit: neighbourhoods from the first size on
                stats.skipped += 1
                kinds[kind]["skipped"] += 1
                size.size = max(size.low, min(size.size - 1, FIRST_SIZE))
                continue
        else:
            if distances is None:
                t = time.perf_counter()
                distances = tree_distance_matrix(current.parent)
                seconds["distances"] += time.perf_counter() - t
            t = time.perf_counter()
            sub = build_submodel(norm, current, free, distances=distances, max_candidates=MAX_CANDIDATES)
            seconds["build"] += time.perf_counter() - t
            stats.sub_cols += sub.num_cols
            stats.sub_rows += sub.num_rows
            stats.affected += len(sub.affected)
            share = _time_share(deadline, ROUND_SHARE)
            if share is not None:  # HiGHS's root node can overrun its limit a little
                share = max(0.05, min(share, deadline.remaining() - DEADLINE_MARGIN))
            t = time.perf_counter()
            cutoff = current.cost - IMPROVEMENT_RTOL * max(current.cost, rec.bound, 1.0)
            res = solve_submodel(sub, deadline=Deadline.after(share), settings=settings, cutoff=cutoff)
            seconds["solve"] += time.perf_counter() - t
        found = res.tree
        if res.mismatch:  # the bridge re-solved without the start
            stats.highs_mismatches += 1
        stats.rounds += 1
        kinds[kind]["tried"] += 1

        improved = False
        if found is not None:
            ev = evaluate(norm, found)
            if not ev.feasible:
                stats.rejected_infeasible += 1  # a limit the model does not yet carry: keep the current tree
            elif ev.cost < current.cost - IMPROVEMENT_RTOL * max(current.cost, rec.bound, 1.0):
                current, improved = ev, True
                distances = None
                stats.improvements += 1
                kinds[kind]["improved"] += 1
                rec.history.append((time.perf_counter() - t0, ev.cost * scale))
        if full and res.bound is not None and np.isfinite(res.bound):
            rec.bound, rec.bound_source = max(rec.bound, float(res.bound)), "milp"  # the whole problem's dual bound
        if full and res.proven and not proves(rec.bound, current.cost):
            # the whole problem's optimum is not a tree the evaluator accepts (a limit the model lacks)
            stopped = "the whole problem's MILP optimum breaks a limit the model does not carry"
            break
        if not res.proven:
            stats.timed_out += 1
            size.smaller()
            if full:  # the whole problem did not fit: neighbourhoods from the first size on
                size.size = min(size.size, max(size.low, FIRST_SIZE))
        elif not improved:
            size.larger()
        stall = 0 if improved else stall + 1
    info = {
        "rounds": stats.rounds,
        "improvements": stats.improvements,
        "skipped_too_big": stats.skipped,
        "sub_solves_timed_out": stats.timed_out,
        "rejected_infeasible": stats.rejected_infeasible,
        "highs_vector_mismatches": stats.highs_mismatches,
        "mean_affected": stats.affected / max(stats.rounds, 1),
        "sub_model_columns": stats.sub_cols,
        "sub_model_rows": stats.sub_rows,
        "kinds": {k: v for k, v in kinds.items() if v["tried"] or v["skipped"]},
        "final_size": size.size,
        "stall_rounds": stall_limit,
        "stopped": stopped,
    }
    return rec.result(current, termination, info)


def _start(
    norm: Instance,
    root: int,
    deadline: Deadline,
    seed: int | None,
    *,
    use_gomory_hu: bool,
    info: dict[str, Any],
    scale: float = 1.0,
) -> Evaluation | None:
    """The cheapest feasible tree among greedy, the other starts and local search from the best.

    ``scale`` turns ``norm``'s costs into the user's units, for the progress line.
    """
    cands: dict[str, np.ndarray] = {}
    if use_gomory_hu:
        try:
            # initial and repaired GH tree within half the time left (its Gomory-Hu tree of the normalised
            # flows is a second one when the bound had the user's: 20 s at n = 200 on a loaded machine);
            # the greedy below, with the whole deadline, so that a slow Gomory-Hu tree cannot cut it short
            tree, name, costs = best_start(norm, root, greedy=False, deadline=deadline.share(0.5))
            cands[name] = tree
        except NoFeasibleStart:  # none of them meets the limits
            pass
    if "greedy" not in cands:
        cands["greedy"] = greedy_tree(norm, root, deadline=deadline).parent
    cands.setdefault("initial", norm.initial_parent(root))
    evs = {name: evaluate(norm, np.asarray(p, dtype=np.int64)) for name, p in cands.items()}
    info["costs"] = {name: ev.cost for name, ev in evs.items()}
    feasible = {name: ev for name, ev in evs.items() if ev.feasible}
    if not feasible:
        info["infeasible"] = sorted(evs)
        return None
    name = min(feasible, key=lambda k: (feasible[k].cost, k))
    best = feasible[name]
    progress.update(best=best.cost * scale)
    # local search reads the clock at every node of a move pass, so it keeps to its share
    share = deadline.share(START_SHARE)
    found = local_search(
        norm, best.parent, deadline=share, seed=0 if seed is None else seed, start=name, progress_scale=scale
    )
    ev = evaluate(norm, found.parent)
    info |= {"from": name, "local_cost": ev.cost, "local_moves": found.moves, "local_swaps": found.swaps}
    info["local_hub_moves"] = found.hub_moves
    info["local_stopped_by_time"] = found.stopped_by_time
    if ev.feasible and ev.cost <= best.cost:
        info["tree"] = "local"
        return ev
    info["tree"] = name  # local search broke a limit it does not know: keep its start
    return best


def _full_round(
    norm: Instance,
    root: int,
    current: Evaluation,
    deadline: Deadline,
    settings: MilpSettings,
    per_row: float,
    seconds: dict[str, float],
) -> tuple[HighsResult | None, float]:
    """The whole problem, as method ``milp``'s anchor model (Pyomo) from the current tree.

    Returns HiGHS's result (with its tree), or ``None`` when the model is estimated
    not to fit this round's share, and the learned build seconds per row.
    """
    t = time.perf_counter()
    red = reduce(norm, root, fixed_parents={}, deadline=NEVER)
    seconds["reduce"] += time.perf_counter() - t
    if not red.movable:  # nothing may move: the current tree is the only one
        return HighsResult.without_solve(
            "nothing may move", tree=current.parent, proven=True, bound=current.cost
        ), per_row
    rows, _ = FORMULATIONS["anchor"].estimate_size(red)
    share = _time_share(deadline, FULL_SHARE)
    if share is not None and (1 + COMPILE_FACTOR) * per_row * rows > 0.6 * share:
        return None, per_row
    t = time.perf_counter()
    model = build_model(norm, root, fixed_parents={}, start=current.parent, gomory_hu_cut=False)
    built = time.perf_counter() - t
    seconds["build"] += built
    if rows >= 1000:  # learn this machine's (and this moment's) build speed
        per_row = 0.5 * per_row + 0.5 * built / rows
    t = time.perf_counter()
    limit = None if share is None else max(share - (1 + COMPILE_FACTOR) * built, 0.05)
    if limit is not None:  # the compile comes out of HiGHS's clock: keep clear of the deadline
        limit = max(0.05, min(limit, deadline.remaining() - COMPILE_FACTOR * built - DEADLINE_MARGIN))
    # HiGHS gets `limit` seconds once the model is compiled (estimated to take COMPILE_FACTOR * built)
    highs = Deadline.never() if limit is None else Deadline.after(limit + COMPILE_FACTOR * built)
    res = solve_built(model, deadline=highs, settings=settings)
    seconds["solve"] += time.perf_counter() - t
    return res, per_row


def _affected_limit(free: int) -> int:
    """The most affected nodes (free ones and their descendants) a neighbourhood of ``free`` free nodes may have."""
    return max(AFFECTED_PER_FREE * free, MIN_AFFECTED)


def _first_size(norm: Instance, root: int, high: int, deadline: Deadline, per_row: float) -> int:
    """The first neighbourhood: the whole problem if its model is estimated to fit, else :data:`FIRST_SIZE` free nodes.

    Measured at n = 40, h_max = 10: the whole problem builds in 1-9 s and HiGHS (presolve
    off) often solves it at the root in about a second, so a search with the time for it
    starts there (with :data:`FULL_SHARE` of the time; the neighbourhoods get the rest).
    Above :data:`FULL_MAX_N` nodes the estimate itself (the presolve, ``O(n^3)``) costs
    seconds and the model never fits: the search starts with neighbourhoods.
    """
    left = deadline.remaining()
    small = min(FIRST_SIZE, high)
    if high <= FIRST_SIZE:
        return high
    if left is None or high < norm.n - 1 or norm.n > FULL_MAX_N:
        return small
    rows, _ = FORMULATIONS["anchor"].estimate_size(reduce(norm, root, fixed_parents={}, deadline=NEVER))
    return high if (1 + COMPILE_FACTOR) * per_row * rows <= FULL_SHARE * left else small


def _time_share(deadline: Deadline, fraction: float) -> float | None:
    """Seconds for one round: ``fraction`` of what is left, at least one second (never past the deadline).

    The whole problem gets :data:`FULL_SHARE` of it (its incumbent is as good as any
    neighbourhood's), a neighbourhood :data:`ROUND_SHARE`, so that a round that runs
    out of time leaves room for smaller ones.
    """
    left = deadline.remaining()
    if left is None:
        return None
    return min(left, max(1.0, fraction * left))


@dataclass
class _Record:
    """What the search reports besides its tree: where it started, its bound, its history and timing."""

    t0: float
    scale: float
    bound: float
    bound_source: str
    start_info: dict[str, Any] = field(default_factory=dict)
    start_cost: float = float("nan")
    seconds: dict[str, float] = field(default_factory=dict)
    history: list[tuple[float, float]] = field(default_factory=list)

    def result(self, current: Evaluation, termination: Termination, info: dict[str, Any]) -> RawResult:
        """The best tree in the instance's own units, with the search's record under ``info["lns"]``."""
        record = {
            **info,
            "start": self.start_info,
            "start_cost": self.start_cost * self.scale,
            "bound_source": self.bound_source,
            "history": [[round(s, 3), c] for s, c in self.history],
            "seconds": {**self.seconds, "total": time.perf_counter() - self.t0},
        }
        return RawResult(
            current.parent.copy(),
            termination,
            bound=self.bound * self.scale,
            objective=current.cost * self.scale,
            info={"lns": record},
        )
