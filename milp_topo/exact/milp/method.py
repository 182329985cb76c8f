"""Method ``milp``: the policy around the model (shortcuts, start, time and memory budget, HiGHS checks).

:func:`solve_milp` decides what to build and how to solve it: the Gomory-Hu
shortcut, the heuristic MIP start, whether a model fits the time and memory
left, and the re-solve when HiGHS's vector contradicts its objective.  Building
is :func:`~milp_topo.exact.milp.model.build_model`, solving
:func:`~milp_topo.exact.milp.highs.solve_model`.

Everything is computed on :attr:`Instance.normalized` (largest symmetric
requirement 1), so no tolerance of HiGHS or of ours meets the user's unit;
bounds and objectives are scaled back by :attr:`Instance.flow_scale`.
"""

from __future__ import annotations

import dataclasses
import os
import time
from typing import Any

import numpy as np

from ...core import progress
from ...core.bounds import gomory_hu_of
from ...core.evaluate import evaluate, traffic
from ...core.instance import Instance
from ...core.lower_bounds import reported_bound
from ...core.result import Deadline, RawResult, Termination, TimeUp, agrees
from ...core.solution import bound_meets
from ...core.trees import root_tree
from ...errors import OptionError, SolverBug
from .formulations import DEFAULT_FORMULATION, FORMULATIONS
from .presolve import Reductions, reduce

__all__ = ["solve_milp"]


def solve_milp(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline,
    seed: int | None = None,
    threads: int | None = None,
    formulation: str = DEFAULT_FORMULATION,
    presolve: bool = True,
    gomory_hu_cut: bool = True,
    shortcut: bool = True,
    start: np.ndarray | str | None = None,
    tee: bool = False,
    options: dict[str, Any] | None = None,
    memory_limit: int | None = None,
    cutoff: float | None = None,
    prune: bool = True,
    fewest_hops: bool = False,
) -> RawResult:
    """Method ``milp``: solve the rooted problem exactly with the MILP.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    deadline : Deadline
        For the whole method: Gomory-Hu, presolve, heuristic start, build and
        HiGHS.  It is checked between stages; a model whose estimated build
        time exceeds what is left is not built.  On expiry the best tree so far
        is returned with termination ``time_limit`` and its bound.
    shortcut : bool
        Bound first: if the Gomory-Hu tree meets every limit it is optimal (its
        cost is a lower bound); else the heuristic start (local search with hub
        moves) is computed, and the bound cascade
        (:func:`~milp_topo.core.lower_bounds.reported_bound`: distance,
        budget-aware, split, Gomory-Hu and, while a gap is left, the
        placement-split bound); when the bound meets the tree (relative 1e-9) it
        is returned as proven and no model is built.  ``False``: the MILP alone
        (no shortcut, no bound, no pruning: what ``certify`` runs).
    cutoff : float, optional
        In the instance's units: look only for trees cheaper than this (``root
        = "best"`` passes the best tree of the roots solved so far).  When a
        bound or HiGHS proves that none exists, the result is the best tree
        found (or none) with termination ``completed``, a lower bound of at
        least ``cutoff`` and ``info["cut_off"] = True``.
    prune : bool
        Before building, drop the placements no tree cheaper than the incumbent
        (or ``cutoff``) can use (:func:`~milp_topo.exact.milp.prune.prune`).
    fewest_hops : bool
        Then, among the trees of optimal traffic (relative 1e-9), the one with the
        fewest total hops, by a second MILP
        (:func:`~milp_topo.exact.milp.fewest_hops.fewest_hops_stage`); only after a
        proven optimum (else ``info["fewest_hops"]`` says why not).
    start : numpy.ndarray or {"initial", "heuristic"}, optional
        A feasible tree to start HiGHS from, or how to get one: ``"initial"``
        (the initial tree, when it meets every limit) or ``"heuristic"`` (the
        best of the initial tree, the repaired Gomory-Hu tree and the paper's
        greedy, improved by subtree and hub moves: :func:`milp_topo.local.best_start`,
        :func:`milp_topo.local.local_search`), kept only if it meets every
        limit.  It is the incumbent: the MIP start, the objective cutoff and the
        pruning's upper bound.  Default: ``"heuristic"`` (``"initial"`` for
        ``ancestor``, its behaviour as first measured, and with ``shortcut=False``).
    memory_limit : int, optional
        Bytes the model may take (Pyomo objects, the compiled matrix and
        HiGHS's copy, estimated from the row and nonzero counts before
        building).  Default: half the memory available when the method starts.
        A model estimated above it is not built; the start tree is returned
        with termination ``node_limit`` and the estimate in ``info``.

    Returns
    -------
    RawResult
        Bound and objective in the instance's units.  With limits
        (``PROBLEM.md`` section 9) no tree may exist: then ``parent`` is
        ``None``, the termination ``proven`` and ``reason`` names the limits.

    Raises
    ------
    SolverBug
        If HiGHS reports the model infeasible without limits (the initial tree
        is then always feasible, so this is a modelling error).
    """
    if fewest_hops:
        args = {k: v for k, v in locals().items() if k not in ("instance", "root", "fewest_hops")}
        return _fewest_hops(instance, root, solve_milp(instance, root, **args), deadline, threads, tee)
    run = _Run(instance, root, deadline)
    inst = run.inst
    if formulation not in FORMULATIONS:
        raise OptionError("formulation", f"unknown formulation {formulation!r} (available: {', '.join(FORMULATIONS)})")

    # Gomory-Hu (about n^3) gets at most a third of the time: past that the method goes on
    # without its shortcut and cut row rather than spend the whole limit on a bound.
    progress.update("gomory-hu")
    if shortcut or gomory_hu_cut:
        gh_edges, run.bound, run.heuristic_instance = gomory_hu_of(instance, deadline.share(1 / 3))
    else:  # the MILP alone (certify): no bound of the shared code
        gh_edges = None
    run.stage("gomory_hu")
    if gh_edges is None and (shortcut or gomory_hu_cut):
        run.info["gomory_hu"] = "not computed within a third of the time limit"
        gomory_hu_cut = False
    elif shortcut:
        ev = evaluate(inst, root_tree(inst.n, gh_edges, root))
        if ev.feasible:  # the evaluator checks every limit, degree and team included
            return run.result(ev.parent, Termination.PROVEN, bound=ev.cost, shortcut="gomory_hu_feasible")
    if deadline.expired():
        return run.stopped("gomory_hu")

    # Without a time limit the bound comes before the presolve, whose sets only the model
    # needs (measured: 0.07-0.13 s at n = 200-300, where the whole command takes 1-3 s
    # when the bound proves the tree).  With one, the presolve's size estimate decides
    # how much of the time the heuristic start may take, so it comes first.
    red: Reductions | None = None
    if not (shortcut and deadline.remaining() is None):
        red = run.presolved(presolve)
        if isinstance(red, RawResult):
            return red

    if start is None:
        # Measured (benchmarks/bench_exact.py): the heuristic start with the bound proves
        # most instances at n = 100-300 in seconds, where the model took minutes.
        start = "heuristic" if FORMULATIONS[formulation].heuristic_start and shortcut else "initial"
    # A model that will not fit anyway leaves the whole time to the heuristic start
    # (measured: n = 1000 with 20 s, a tenth of the time cut the greedy short and the
    # method returned a tree 13% worse than the greedy's).
    fit = None if red is None else _fits(red, formulation, deadline, memory_limit, cpu_share=run.cpu_share())
    progress.update("heuristic")
    start_tree = run.start_tree(start, share=0.1 if fit is None else 1.0)
    if deadline.expired() and fit is None:
        return run.stopped("start")

    cut = None if cutoff is None else float(cutoff) / run.scale  # normalised units
    if shortcut:
        proof = run.bound_first(cut)
        if proof is not None:
            return proof
    if deadline.expired():
        return run.stopped("bound")
    if red is None:
        red = run.presolved(presolve)
        if isinstance(red, RawResult):
            return red

    if fit is None:
        fit = _fits(red, formulation, deadline, memory_limit, cpu_share=run.cpu_share())
    if fit is not None:
        kind, estimate = fit
        run.info["model_not_built"] = {"formulation": formulation, **estimate}
        termination = Termination.TIME_LIMIT if kind == "time" else Termination.NODE_LIMIT
        return run.stopped("estimate", termination=termination, why=estimate["reason"])

    # The incumbent (or the caller's cutoff, if lower) bounds every tree worth finding.
    upper = run.upper(cut)
    if prune and shortcut and np.isfinite(upper):
        red = run.pruned(red, upper, formulation)
        if deadline.expired():
            return run.stopped("prune")
        if not red.movable:
            # Every node forced: the model holds the initial tree alone, and every tree of cost
            # <= upper keeps its placements.  Not within upper (a caller's cutoff below every
            # tree): a proof that no tree is cheaper than the cutoff, not a solver failure.
            if evaluate(inst, red.initial_parent).feasible and traffic(inst, red.initial_parent) <= upper * (
                1 + _CUTOFF_RTOL
            ):
                return run.result(red.initial_parent, Termination.PROVEN, shortcut="prune_fixed_all")
            return run.cut_off(cut, upper)

    progress.update("build")
    # The cutoff sits a hair above the incumbent, so the start itself stays admissible.
    highs_cutoff = None if not shortcut or not np.isfinite(upper) else upper * (1 + _CUTOFF_RTOL)
    if FORMULATIONS[formulation].assemble is not None:
        # The model's rows straight to HiGHS's matrix: no Pyomo objects, no Pyomo import.
        from .direct import build_direct, solve_direct

        direct = build_direct(
            inst,
            red,
            formulation=formulation,
            gomory_hu_cut=_gomory_hu_cut(instance) if gomory_hu_cut else None,
            start=start_tree if start_tree is not None else run.best,
        )
        run.stage("build")
        run.info["formulation"] = formulation
        run.info["model_size"] = direct.size()
        if deadline.expired():
            return run.stopped("build")
        progress.update("highs")
        res, tree = solve_direct(
            direct, deadline=deadline, threads=threads, tee=tee, options=options, cutoff=highs_cutoff
        )
    else:
        # Pyomo and HiGHS load only here: a tree the bound proves never pays their import (about 2 s).
        from .highs import solve_model
        from .model import build_model, model_tree

        model = build_model(
            instance,
            root,
            formulation=formulation,
            presolve=presolve,
            gomory_hu_cut=gomory_hu_cut,
            start=start_tree,
            normalize=True,
            reductions=red,
        )
        run.stage("build")
        run.info["formulation"] = formulation
        run.info["model_size"] = _model_size(model)
        if deadline.expired():
            return run.stopped("build")
        progress.update("highs")
        # The bridge re-solves without the start when HiGHS's vector contradicts its objective.
        res = solve_model(model, deadline=deadline, threads=threads, tee=tee, options=options, cutoff=highs_cutoff)
        tree = model_tree(model) if res.has_solution else None
    mismatch = res.vector_mismatch
    run.stage("highs")
    if res.cut_off:
        # HiGHS proved nothing cheaper than the cutoff: the incumbent is optimal, or
        # (a caller's cutoff below it) this problem has no tree worth reporting.
        return run.cut_off(cut, highs_cutoff)
    run.info.update({"highs_seconds": res.solve_seconds, "highs_termination": res.termination, "mip_nodes": res.nodes})
    if res.infeasible:
        if not instance.has_limits and highs_cutoff is None:
            raise SolverBug("HiGHS reports the model infeasible, but without limits the initial tree is feasible")
        return run.infeasible(_no_tree_reason(instance))
    if res.has_solution:
        parent = tree
        objective = res.objective
        if not res.proven and not agrees(objective, traffic(inst, parent)):
            # An unproven incumbent whose vector disagrees: report the vector's true cost, never the claim.
            mismatch, objective = True, None
    else:
        parent, objective = run.best, None
        if not res.time_limited and not instance.has_limits:
            raise SolverBug(f"HiGHS found no solution ({res.termination}); the initial tree is always feasible")
    if mismatch:
        run.info["highs_vector_mismatch"] = True
    termination = (
        Termination.PROVEN if res.proven else Termination.TIME_LIMIT if res.time_limited else Termination.INTERRUPTED
    )
    if res.bound is not None and not res.proven:
        run.bound = max(run.bound, res.bound)
    if parent is None:
        return run.no_tree(termination, f"HiGHS stopped ({res.termination}) without a tree meeting the limits")
    bound = res.bound if res.proven else None
    return run.result(parent, termination, bound=bound, objective=objective)


def _fewest_hops(
    instance: Instance, root: int, raw: RawResult, deadline: Deadline, threads: int | None, tee: bool
) -> RawResult:
    """The second stage on a proven optimum: the same traffic (relative 1e-9), the fewest total hops."""
    if raw.parent is None or raw.termination != Termination.PROVEN:
        info = {**raw.info, "fewest_hops": {"applied": False, "reason": "the traffic is not proven optimal"}}
        return dataclasses.replace(raw, info=info)
    from .fewest_hops import fewest_hops_stage

    progress.update("fewest hops")
    stage = fewest_hops_stage(
        instance, root, traffic(instance, raw.parent), deadline=deadline, start=raw.parent, threads=threads, tee=tee
    )
    record = {
        "applied": True,
        "proven": stage.proven,
        "hops_before": int(evaluate(instance, raw.parent).total_hops),
        "hops_after": int(stage.total_hops),
        "hops_bound": stage.hops_bound,
        "seconds": stage.seconds,
    }
    return dataclasses.replace(raw, parent=stage.parent, objective=None, info={**raw.info, "fewest_hops": record})


class _Run:
    """The state of one call: the normalised instance, the best tree so far, timings, info.

    Every number it holds is in normalised units; :meth:`result` scales bound and
    objective back to the user's.
    """

    def __init__(self, instance: Instance, root: int, deadline: Deadline) -> None:
        self.t0 = self.t_stage = time.perf_counter()
        self.c0 = time.process_time()
        self.instance = instance
        self.inst = instance.normalized
        self.scale = instance.flow_scale
        self.root = root
        self.deadline = deadline
        self.bound = -np.inf  # best valid lower bound so far
        self.heuristic_instance = instance
        self.info: dict[str, Any] = {"stage_seconds": {}}
        initial = self.inst.initial_parent(root)
        # The best tree known so far: with degree limits the initial tree may break one.
        self.best: np.ndarray | None = initial if evaluate(self.inst, initial).feasible else None

    def cpu_share(self) -> float:
        """The share of a core this process got so far (1 until there is enough to measure)."""
        wall = time.perf_counter() - self.t0
        if wall < 0.2:
            return 1.0
        return min(max((time.process_time() - self.c0) / wall, 0.05), 1.0)

    def stage(self, name: str) -> None:
        now = time.perf_counter()
        self.info["stage_seconds"][name] = now - self.t_stage
        self.t_stage = now
        if name == "build":
            self.info["build_seconds"] = now - self.t0

    def start_tree(self, start: np.ndarray | str, *, share: float = 0.1) -> np.ndarray | None:
        """The MIP start asked for, kept only if it meets every limit; it becomes the best tree.

        ``share``: of the time left, for each of the heuristic's two stages.
        """
        if isinstance(start, str):
            if start == "initial":
                return self.best
            if start != "heuristic":
                raise OptionError(
                    "option 'start' of method 'milp'", f"expected initial, heuristic or a tree, got {start!r}"
                )
            tree = self._heuristic_start(share)
            self.stage("start")
        else:
            tree = np.asarray(start, dtype=np.int64)
            ev = evaluate(self.inst, tree)
            if not ev.feasible:
                why = "; ".join(x.describe() for x in ev.violations)
                raise OptionError("option 'start' of method 'milp'", f"the start tree is infeasible: {why}")
        if tree is not None:
            self.best = tree
        return tree

    def bound_first(self, cut: float | None) -> RawResult | None:
        """The bound cascade on the incumbent: a proven result when it meets the tree (or the cutoff), else None."""
        cost = traffic(self.inst, self.best) if self.best is not None else None
        progress.update("bound", best=None if cost is None else cost * self.scale)
        target = None if cost is None else cost * self.scale
        lb = reported_bound(self.instance, self.root, deadline=self.deadline, target=target)
        self.bound = max(self.bound, lb.value / self.scale)
        self.info["bound_first"] = {"bound": lb.value, "source": lb.source}
        self.stage("bound")
        progress.update(bound=self.bound * self.scale)
        if cost is not None and bound_meets(self.bound, cost) and (cut is None or cost < cut):
            self.info["optimal_by"] = lb.source
            return self.result(self.best, Termination.PROVEN, bound=self.bound, shortcut="bound")
        if cut is not None and bound_meets(self.bound, cut):
            return self.cut_off(cut, cut)
        return None

    def presolved(self, enabled: bool) -> Reductions | RawResult:
        """The budget reductions, or the result they prove (no tree, or only the initial one), or a stop."""
        progress.update("presolve")
        inst, deadline = self.inst, self.deadline
        try:
            red = reduce(inst, self.root, enabled=enabled, deadline=deadline)
        except TimeUp:
            return self.stopped("presolve")
        self.stage("presolve")
        self.info["presolve"] = dict(red.stats)
        if red.infeasible is not None:
            return self.infeasible(red.infeasible, shortcut="presolve_degree")
        if not red.movable:
            # Every node must stay: the initial tree is the only candidate.
            ev = evaluate(inst, red.initial_parent)
            if not ev.feasible:
                why = "; ".join(x.describe() for x in ev.violations)
                return self.infeasible(
                    f"no tree meets the limits: every node must stay, and the initial tree breaks {why}"
                )
            return self.result(red.initial_parent, Termination.PROVEN, shortcut="presolve_fixed_all")
        if deadline.expired():
            return self.stopped("presolve")
        return red

    def upper(self, cut: float | None) -> float:
        """The cost no tree worth finding exceeds: the incumbent's, or the caller's cutoff if lower."""
        upper = traffic(self.inst, self.best) if self.best is not None else np.inf
        return min(upper, cut) if cut is not None else upper

    def pruned(self, red: Reductions, upper: float, formulation: str) -> Reductions:
        """``red`` without the placements no tree of cost at most ``upper`` uses (the model-size lever)."""
        from .prune import prune

        progress.update("prune")
        size = FORMULATIONS[formulation].estimate_size
        before = size(red)[0]
        smaller = prune(red, self.inst, upper, deadline=self.deadline)
        keys = ("pruned_anchor_pairs", "pruned_levels", "pruned_forced", "pruned_parent_arcs")
        self.info["prune"] = {
            "upper_bound": upper * self.scale,
            "estimated_rows_before": before,
            "estimated_rows_after": size(smaller)[0],
            **{k: smaller.stats[k] for k in keys if k in smaller.stats},
        }
        self.stage("prune")
        return smaller

    def cut_off(self, cut: float | None, proven_below: float) -> RawResult:
        """Nothing is cheaper than ``proven_below``: the incumbent is optimal, or nothing beats ``cut``."""
        self.bound = max(self.bound, min(proven_below, self.upper(None)))
        cost = traffic(self.inst, self.best) if self.best is not None else np.inf
        if self.best is not None and (cut is None or cost < cut) and proven_below >= cost:
            return self.result(self.best, Termination.PROVEN, bound=cost, shortcut="cutoff")
        self.info["cut_off"] = True
        self.bound = max(self.bound, cut if cut is not None else self.bound)
        if self.best is None:
            return self.no_tree(Termination.COMPLETED, "no tree cheaper than the cutoff (proven)")
        return self.result(self.best, Termination.COMPLETED)

    def _heuristic_start(self, share: float) -> np.ndarray | None:
        from ...heuristics.local import best_start, local_search

        # The heuristics get the instance the Gomory-Hu tree is cached on (the
        # user's, see gomory_hu_of); only the tree they return is used.
        t = time.perf_counter()
        h_inst = self.heuristic_instance
        try:
            tree, name, costs = best_start(h_inst, self.root, deadline=self.deadline.share(min(share, 0.6)))
        except ValueError:  # no candidate meets the limits
            self.info["start"] = "none"
            return None
        if not evaluate(self.inst, tree).feasible:
            self.info["start"] = "none"
            return None
        found = local_search(h_inst, tree, deadline=self.deadline.share(share), swaps=False, start=name).parent
        if not evaluate(self.inst, found).feasible:  # a local move that ignores a limit
            found = tree
        self.info.update(
            {
                "start": name,
                "start_costs": {k: c * self.instance.flow_scale / h_inst.flow_scale for k, c in costs.items()},
                "start_cost": traffic(self.instance, found),
                "start_seconds": time.perf_counter() - t,
            }
        )
        return np.asarray(found, dtype=np.int64)

    def result(
        self,
        parent: np.ndarray,
        termination: Termination,
        *,
        bound: float | None = None,
        objective: float | None = None,
        shortcut: str | None = None,
    ) -> RawResult:
        if shortcut is not None:
            self.info["shortcut"] = shortcut
        if bound is None and np.isfinite(self.bound):
            bound = self.bound
        return RawResult(
            np.asarray(parent, dtype=np.int64),
            termination,
            bound=None if bound is None else bound * self.scale,
            objective=None if objective is None else objective * self.scale,
            info=self._info(),
        )

    def stopped(self, stage: str, *, termination: Termination = Termination.TIME_LIMIT, why: str = "") -> RawResult:
        """The best tree so far after ``stage``, when the time (or memory) allowance ran out."""
        self.info["stopped_after"] = stage
        if self.best is None:
            reason = why or f"the time limit ran out after {stage}"
            return self.no_tree(termination, f"no tree found: {reason}, and the initial tree breaks a limit")
        return self.result(self.best, termination)

    def no_tree(self, termination: Termination, reason: str) -> RawResult:
        bound = self.bound * self.scale if np.isfinite(self.bound) else None
        return RawResult(None, termination, bound=bound, info=self._info(), reason=reason)

    def infeasible(self, reason: str, *, shortcut: str | None = None) -> RawResult:
        if shortcut is not None:
            self.info["shortcut"] = shortcut
        return RawResult(None, Termination.PROVEN, info=self._info(), reason=reason)

    def _info(self) -> dict[str, Any]:
        self.info["method_seconds"] = time.perf_counter() - self.t0
        return dict(self.info)


_CUTOFF_RTOL = 1e-9  # HiGHS's cutoff sits this far (relative) above the incumbent


def _no_tree_reason(instance: Instance) -> str:
    limits = []
    if instance.has_degree_limits:
        limits.append("the degree limits")
    if instance.max_total_hops is not None:
        limits.append(f"the team budget of {instance.max_total_hops} hops")
    return f"no tree meets the budgets and {' and '.join(limits)} (proven by the MILP)"


def _gomory_hu_cut(instance: Instance) -> float:
    """The right-hand side of ``traffic >= GH`` on the normalised instance (as :func:`~.model.build_model`)."""
    _, cut, _ = gomory_hu_of(instance)
    return cut


def _model_size(model: Any) -> dict[str, int]:
    import pyomo.environ as pyo

    return {
        "variables": model.nvariables(),
        "binaries": sum(1 for v in model.component_data_objects(pyo.Var) if v.is_binary()),
        "constraints": model.nconstraints(),
    }


# --- will the model fit? ------------------------------------------------------------
# Measured by ``benchmarks/bench_milp.py --fit`` (anchor, paper instances, h_max 10;
# numbers in models/milp_formulations.md).  Rows the Pyomo build makes per second of
# CPU, used only to decide whether a model can be built in the time left at all.  On
# a shared machine the build gets a share of a core: that share is measured over the
# method's earlier stages (CPU time over wall time) and scales the rate.
_BUILD_ROWS_PER_CPU_SECOND = 30_000.0
# Peak memory of build + compile + HiGHS, fitted as a fixed part plus a part per
# nonzero (the formulations estimate their nonzeros, :mod:`.formulations`).
_BYTES_FIXED = 25e6
_BYTES_PER_NONZERO = 650.0
_MEMORY_SHARE = 0.5


def _estimated_bytes(nonzeros: int) -> float:
    """Peak bytes of build + compile + HiGHS for a model with ``nonzeros`` matrix entries."""
    return _BYTES_FIXED + _BYTES_PER_NONZERO * nonzeros


def _fits(
    red: Reductions, formulation: str, deadline: Deadline, memory_limit: int | None, *, cpu_share: float = 1.0
) -> tuple[str, dict[str, Any]] | None:
    """``None`` if the model fits the time and memory left, else ``("time" | "memory", estimate)``."""
    rows, nonzeros = FORMULATIONS[formulation].estimate_size(red)
    estimate: dict[str, Any] = {"estimated_rows": rows, "estimated_nonzeros": nonzeros}
    left = deadline.remaining()
    if left is not None:
        seconds = rows / (_BUILD_ROWS_PER_CPU_SECOND * cpu_share)
        if seconds > 0.8 * left:
            reason = f"the model ({rows} rows) would take about {seconds:.3g} s to build, {left:.3g} s are left"
            return "time", {**estimate, "estimated_build_seconds": seconds, "reason": reason}
    need = _estimated_bytes(nonzeros)
    allowed = float(memory_limit) if memory_limit is not None else _MEMORY_SHARE * _available_memory()
    if need > allowed:
        reason = f"the model ({rows} rows) would need about {need / 1e9:.3g} GB, {allowed / 1e9:.3g} GB are allowed"
        return "memory", {**estimate, "estimated_bytes": need, "allowed_bytes": allowed, "reason": reason}
    return None


def _available_memory() -> float:
    """Bytes of memory available now (Linux ``MemAvailable``; else the physical memory)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return float("inf")
