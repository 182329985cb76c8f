"""Method ``milp``: the policy around the model (shortcuts, start, time budget, HiGHS checks).

:func:`solve_milp` decides what to build and how to solve it: the Gomory-Hu
shortcut, the heuristic MIP start, whether a model fits the time left, and the
re-solve when HiGHS's vector contradicts its objective.  Building is
:func:`~milp_topo.exact.milp.model.build_model`, solving
:func:`~milp_topo.exact.milp.model.solve_model`.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pyomo.environ as pyo

from ...core.bounds import gomory_hu
from ...core.evaluate import evaluate, traffic
from ...core.instance import Instance
from ...core.result import Deadline, RawResult, Termination
from ...core.trees import root_tree
from ...errors import OptionError
from .highs import solve_model
from .model import DEFAULT_FORMULATION, build_model, model_tree
from .presolve import Reductions, reduce

__all__ = ["solve_milp"]


def solve_milp(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline,
    seed: int | None = None,
    threads: int | None = None,
    formulation: str | None = None,
    presolve: bool = True,
    gomory_hu_cut: bool = True,
    shortcut: bool = True,
    start: np.ndarray | str | None = None,
    tee: bool = False,
    options: dict[str, Any] | None = None,
    interface: str = "direct",
):
    """Method ``milp``: solve the rooted problem exactly with the MILP.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    deadline : Deadline
        For build plus solve; on expiry the incumbent is returned with
        termination ``time_limit`` and its gap.
    shortcut : bool
        If the Gomory-Hu tree is feasible it is optimal (its cost is a lower
        bound): return it without building the model.
    interface : {"direct", "pyomo"}
        How :func:`solve_model` hands the model to HiGHS.
    start : numpy.ndarray or {"initial", "heuristic"}, optional
        A feasible tree to start HiGHS from, or how to get one: ``"initial"``
        (the initial tree) or ``"heuristic"`` (the best of the initial tree, the
        repaired Gomory-Hu tree and the paper's greedy, improved by subtree
        moves: :func:`milp_topo.local.best_start`, :func:`milp_topo.local.local_search`).
        Default: ``"heuristic"`` when the deadline is limited (the incumbent
        is then never worse than the heuristics'), else ``"initial"``;
        always ``"initial"`` for ``ancestor`` (its behaviour as first measured).

    Raises
    ------
    RuntimeError
        If HiGHS reports the model infeasible (the initial tree is always
        feasible, so this is a modelling error) or returns a tree the evaluator
        rejects.
    """
    t0 = time.perf_counter()
    limited = deadline.limited
    gh = gomory_hu(instance)
    if shortcut:
        ev = evaluate(instance, root_tree(instance.n, gh.edges, root))
        if ev.feasible:
            return RawResult(ev.parent, Termination.PROVEN, bound=ev.cost, info={"shortcut": "gomory_hu_feasible"})
    formulation = DEFAULT_FORMULATION if formulation is None else formulation
    start_info: dict[str, Any] = {}
    if start is None:
        # Measured: without a time limit the heuristic start does not speed up the
        # proof (most instances close at the root) and costs its own time; with a
        # limit it guarantees the incumbent is at least the greedy + local tree.
        start = "heuristic" if formulation != "ancestor" and limited else "initial"
    if isinstance(start, str):
        if start == "heuristic":
            from ...heuristics.local import best_start, local_search

            t_h = time.perf_counter()
            tree, name, costs = best_start(instance, root)
            found = local_search(instance, tree, time_limit=deadline.share(0.1).remaining(), swaps=False, start=name)
            start = found.parent
            start_info = {
                "start": name,
                "start_costs": costs,
                "start_cost": found.cost,
                "start_seconds": time.perf_counter() - t_h,
            }
        elif start == "initial":
            start = None
        else:
            raise OptionError(
                "option 'start' of method 'milp'", f"expected initial, heuristic or a tree, got {start!r}"
            )
    if limited and formulation == "anchor" and start is not None:
        red = reduce(instance, root, enabled=presolve)
        rows = _estimated_anchor_rows(red)
        if rows / _BUILD_ROWS_PER_SECOND > 0.8 * deadline.remaining():
            # The model could not even be built in the time left: report the start honestly.
            info = {
                "formulation": formulation,
                "model_not_built": {"estimated_rows": rows},
                "presolve": dict(red.stats),
                **start_info,
            }
            return RawResult(np.asarray(start, dtype=np.int64), Termination.TIME_LIMIT, info=info)
    model = build_model(
        instance, root, formulation=formulation, presolve=presolve, gomory_hu_cut=gomory_hu_cut, start=start
    )
    build_seconds = time.perf_counter() - t0
    if not model.reductions.movable:
        # Every node is forced to stay: the initial tree is the only feasible tree.
        info = {"shortcut": "presolve_fixed_all", "presolve": dict(model.reductions.stats)}
        return RawResult(model.reductions.initial_parent, Termination.PROVEN, info=info)

    def left() -> float | None:
        return None if not limited else max(deadline.remaining(), 0.01)

    res = solve_model(model, time_limit=left(), threads=threads, tee=tee, options=options, interface=interface)
    mismatch = False
    if res.has_solution and res.proven and not _agrees(res.objective, traffic(instance, model_tree(model))):
        # HiGHS 1.16 can report the optimum's objective with the MIP start's vector
        # (seen when presolve maps the start onto a better point).  The evaluator
        # caught it; solve again without the start so the vector is the optimum.
        mismatch = True
        res = solve_model(
            model, time_limit=left(), threads=threads, tee=tee, warm_start=False, options=options, interface=interface
        )
    if not res.has_solution and not res.time_limited:
        raise RuntimeError(f"HiGHS found no solution ({res.termination}); the initial tree is always feasible")
    parent = (
        model_tree(model) if res.has_solution else (start if start is not None else model.reductions.initial_parent)
    )
    solver_objective = res.objective if res.has_solution else None
    if solver_objective is not None and not res.proven and not _agrees(solver_objective, traffic(instance, parent)):
        # An unproven incumbent whose vector disagrees: report the vector's true cost, never the claim.
        mismatch, solver_objective = True, None
    info = {
        "formulation": model.formulation,
        "build_seconds": build_seconds,
        "highs_seconds": res.solve_seconds,
        "highs_termination": res.termination,
        "mip_nodes": res.nodes,
        "model_size": {
            "variables": model.nvariables(),
            "binaries": sum(1 for v in model.component_data_objects(pyo.Var) if v.is_binary()),
            "constraints": model.nconstraints(),
        },
        "presolve": dict(model.reductions.stats),
        **start_info,
    }
    if mismatch:
        info["highs_vector_mismatch"] = True
    termination = (
        Termination.PROVEN if res.proven else Termination.TIME_LIMIT if res.time_limited else Termination.INTERRUPTED
    )
    return RawResult(
        np.asarray(parent, dtype=np.int64), termination, bound=res.bound, objective=solver_objective, info=info
    )


# Rows of the anchor model Pyomo builds per second on the benchmark machine (n=100,
# h_max=10: ~2e5 rows in ~8 s), used only to decide whether a model can be built
# within a time limit at all.
_BUILD_ROWS_PER_SECOND = 25_000.0


def _estimated_anchor_rows(red: Reductions) -> int:
    """A quick upper estimate of the anchor model's row count (moving-ancestor and separation rows)."""
    mp = red.moving_parents
    q = red.moving_ancestors
    anc_rows = sum(2 * len(q[v]) * (len(mp[v]) + 1) for v in red.movable)
    k = len(red.movable)
    reach = sum(len(q[v]) for v in red.movable) / max(k, 1)
    sep_rows = k * (k - 1) * (reach + len(red.forced) ** 0.5)
    return int(anc_rows + sep_rows)


def _agrees(a: float | None, b: float) -> bool:
    return a is not None and abs(a - b) <= 1e-6 * max(1.0, abs(b))
