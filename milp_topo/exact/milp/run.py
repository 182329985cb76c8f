"""The state of one ``milp`` solve: the normalised instance, the best tree so far, the bound, timings, info.

:class:`MilpRun` is what the policy's stages (:data:`~milp_topo.exact.milp.method.STAGES`)
read and write: the settings, the deadline, the incumbent, the best valid lower
bound, the reductions once computed, and ``info``.  It also turns the state into
the method's :class:`~milp_topo.core.contract.result.RawResult` at whatever stage the
solve ends (:meth:`result`, :meth:`stopped`, :meth:`no_tree`, :meth:`infeasible`,
:meth:`cut_off`).  Every number it holds is in normalised units; :meth:`result`
scales bound and objective back to the user's.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from ...core.bounds.cascade import reported_bound
from ...core.contract import progress
from ...core.contract.result import Deadline, RawResult, Termination, TimeUp
from ...core.contract.solution import bound_meets
from ...core.instance.instance import Instance
from ...core.tree.evaluate import evaluate, traffic
from ...errors import InstanceError, OptionError
from .estimate import Misfit, misfit
from .formulations import FORMULATIONS
from .presolve import Reductions, reduce
from .settings import MilpSettings

__all__ = ["MilpRun"]


class MilpRun:
    """The state of one call of the method ``milp`` (normalised units throughout)."""

    def __init__(self, instance: Instance, root: int, deadline: Deadline, settings: MilpSettings) -> None:
        self.t0 = self.t_stage = time.perf_counter()
        self.c0 = time.process_time()
        self.instance = instance
        self.inst = instance.normalized
        self.scale = instance.flow_scale
        self.root = root
        self.deadline = deadline
        self.settings = settings
        self.bound = -np.inf  # best valid lower bound so far
        self.heuristic_instance = instance  # the instance the Gomory-Hu tree is cached on
        self.gomory_hu_row = settings.gomory_hu_cut  # False once the Gomory-Hu tree did not fit its share
        self.gomory_hu_done = False  # the Gomory-Hu stage ran (it runs at most once)
        self.red: Reductions | None = None
        self.start: np.ndarray | None = None  # the MIP start, once chosen
        self.start_misfit: Misfit | None = None  # why the model will not fit, as estimated before the start
        self.model: Any = None  # the built model (direct or Pyomo)
        self.info: dict[str, Any] = {"stage_seconds": {}}
        if settings.notes:
            self.info["notes"] = list(settings.notes)
        initial = self.inst.initial_parent(root)
        # The best tree known so far: with degree limits the initial tree may break one.
        self.best: np.ndarray | None = initial if evaluate(self.inst, initial).feasible else None

    # --- time -------------------------------------------------------------------------

    def cpu_share(self) -> float:
        """The share of a core this process got so far (1 until there is enough to measure)."""
        wall = time.perf_counter() - self.t0
        if wall < 0.2:
            return 1.0
        return min(max((time.process_time() - self.c0) / wall, 0.05), 1.0)

    def stage(self, name: str) -> None:
        """Record the seconds since the last stage ended as stage ``name``'s."""
        now = time.perf_counter()
        self.info["stage_seconds"][name] = self.info["stage_seconds"].get(name, 0.0) + now - self.t_stage
        self.t_stage = now
        if name == "build":
            self.info["build_seconds"] = now - self.t0

    @property
    def cut(self) -> float | None:
        """The caller's cutoff in normalised units."""
        cutoff = self.settings.cutoff
        return None if cutoff is None else float(cutoff) / self.scale

    def misfit(self, share: float = 1.0) -> Misfit | None:
        """Why the model of the settings' formulation on ``red`` will not fit ``share`` of what is left, or ``None``."""
        assert self.red is not None
        s = self.settings
        left = self.deadline.share(share) if share < 1.0 else self.deadline
        return misfit(self.red, s.formulation, left, s.memory_limit, cpu_share=self.cpu_share())

    def check_start(self) -> None:
        """A start tree given as an array must be a feasible tree of this root: checked before any stage runs."""
        start = self.settings.start
        if start is None or isinstance(start, str):
            return
        try:
            ev = evaluate(self.inst, start)
        except InstanceError as exc:
            raise OptionError(
                "option 'start' of method 'milp'", f"not a tree of this instance: {exc.problem}"
            ) from None
        if not ev.feasible or ev.root_index != self.root:
            why = "; ".join(x.describe() for x in ev.violations) or f"it is not rooted at index {self.root}"
            raise OptionError("option 'start' of method 'milp'", f"the start tree is infeasible: {why}")

    # --- the stages' work ---------------------------------------------------------------

    def presolved(self) -> RawResult | None:
        """The budget reductions into ``red``, or the result they prove (no tree, only the initial one)."""
        inst, deadline = self.inst, self.deadline
        try:
            red = reduce(inst, self.root, enabled=self.settings.presolve, deadline=deadline)
        except TimeUp:
            return self.stopped("presolve")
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
        self.red = red
        return None

    def start_tree(self, share: float) -> None:
        """The MIP start the settings ask for, kept only if it meets every limit; it becomes the best tree.

        ``share``: of the time left, for each of the heuristic's two stages.
        """
        start = self.settings.start_choice
        if isinstance(start, str):
            tree = self.best if start == "initial" else self._heuristic_start(share)
        else:
            tree = start  # checked at the door (check_start)
        if tree is not None:
            self.best = tree
        self.start = tree

    def _heuristic_start(self, share: float) -> np.ndarray | None:
        from ...heuristics.local import NoFeasibleStart, best_start, local_search

        # The heuristics get the instance the Gomory-Hu tree is cached on (the
        # user's, see gomory_hu_of); only the tree they return is used.
        t = time.perf_counter()
        h_inst = self.heuristic_instance
        try:
            tree, name, costs = best_start(
                h_inst, self.root, gomory_hu=self.gomory_hu_done, deadline=self.deadline.share(min(share, 0.6))
            )
        except NoFeasibleStart:  # no candidate meets the limits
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

    def bound_first(self) -> RawResult | None:
        """The bound cascade on the incumbent: a proven result when it meets the tree (or the cutoff), else None."""
        cut = self.cut
        cost = traffic(self.inst, self.best) if self.best is not None else None
        progress.update("bound", best=None if cost is None else cost * self.scale)
        target = None if cost is None else cost * self.scale
        lb = reported_bound(self.instance, self.root, deadline=self.deadline, target=target)
        self.bound = max(self.bound, lb.value / self.scale)
        self.info["bound_first"] = {"bound": lb.value, "source": lb.source}
        progress.update(bound=self.bound * self.scale)
        if cost is not None and bound_meets(self.bound, cost) and (cut is None or cost < cut):
            self.info["optimal_by"] = lb.source
            return self.result(self.best, Termination.PROVEN, bound=self.bound, shortcut="bound")
        if cut is not None and bound_meets(self.bound, cut):
            return self.cut_off(cut)
        return None

    def upper(self) -> float:
        """The cost no tree worth finding exceeds: the incumbent's, or the caller's cutoff if lower."""
        upper = traffic(self.inst, self.best) if self.best is not None else np.inf
        cut = self.cut
        return min(upper, cut) if cut is not None else upper

    def pruned(self, upper: float) -> None:
        """``red`` without the placements no tree of cost at most ``upper`` uses (the model-size lever)."""
        from .prune import prune_keeping_bounds

        assert self.red is not None
        size = FORMULATIONS[self.settings.formulation].estimate_size
        before = size(self.red)[0]
        # Where the team budget's knapsack is the best bound its per-placement bounds do the
        # pruning: the other bounds (distance, split, placement split, node rows) then remove
        # nothing more, at 3-6 times the cost (models/team_budget.md section 3).
        lean = self.info.get("bound_first", {}).get("source") == "team_budget"
        smaller = prune_keeping_bounds(self.red, self.inst, upper, team_only=lean, deadline=self.deadline)[0]
        keys = ("pruned_anchor_pairs", "pruned_levels", "pruned_forced", "pruned_parent_arcs")
        self.info["prune"] = {
            "upper_bound": upper * self.scale,
            "estimated_rows_before": before,
            "estimated_rows_after": size(smaller)[0],
            **{k: smaller.stats[k] for k in keys if k in smaller.stats},
        }
        self.red = smaller

    # --- the results --------------------------------------------------------------------

    def result(
        self,
        parent: np.ndarray,
        termination: Termination,
        *,
        bound: float | None = None,
        objective: float | None = None,
        shortcut: str | None = None,
    ) -> RawResult:
        """A tree: bound and objective (normalised) scaled back to the user's units."""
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
        """No tree: with the bound so far and the reason."""
        bound = self.bound * self.scale if np.isfinite(self.bound) else None
        return RawResult(None, termination, bound=bound, info=self._info(), reason=reason)

    def infeasible(self, reason: str, *, shortcut: str | None = None) -> RawResult:
        """A proof that no tree meets the limits."""
        if shortcut is not None:
            self.info["shortcut"] = shortcut
        return RawResult(None, Termination.PROVEN, info=self._info(), reason=reason)

    def cut_off(self, proven_below: float) -> RawResult:
        """Nothing is cheaper than ``proven_below``: the incumbent is optimal, or nothing beats the cutoff."""
        cut = self.cut
        self.bound = max(self.bound, min(proven_below, self.upper()))
        cost = traffic(self.inst, self.best) if self.best is not None else np.inf
        if self.best is not None and (cut is None or cost < cut) and proven_below >= cost:
            return self.result(self.best, Termination.PROVEN, bound=cost, shortcut="cutoff")
        self.info["cut_off"] = True
        self.bound = max(self.bound, cut if cut is not None else self.bound)
        if self.best is None:
            return self.no_tree(Termination.COMPLETED, "no tree cheaper than the cutoff (proven)")
        return self.result(self.best, Termination.COMPLETED)

    def finished(self, raw: RawResult) -> RawResult:
        """``raw`` with the info as it stands now (the last stage's seconds included)."""
        return replace(raw, info=self._info())

    def _info(self) -> dict[str, Any]:
        self.info["method_seconds"] = time.perf_counter() - self.t0
        return dict(self.info)
