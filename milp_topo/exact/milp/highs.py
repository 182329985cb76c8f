"""The HiGHS bridge: hand a built Pyomo model to HiGHS and read back what it proved.

Two hand-overs: ``direct`` (Pyomo's standard-form compiler, then ``highspy``) and
``pyomo`` (Pyomo's persistent HiGHS interface).  Both leave the incumbent in the
model's variables.  Gaps are relative and absolute zero.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyomo.environ as pyo

__all__ = ["MilpResult", "solve_model"]


@dataclass(frozen=True)
class MilpResult:
    """What HiGHS returned, before the evaluator checks the tree.

    ``proven`` means a proven optimum; ``infeasible`` a proof that the model has
    no solution (``proven`` is then False).
    """

    proven: bool
    time_limited: bool
    has_solution: bool
    objective: float | None
    bound: float | None
    termination: str
    build_seconds: float
    solve_seconds: float
    nodes: int | None
    infeasible: bool = False


def solve_model(
    model: pyo.ConcreteModel,
    *,
    time_limit: float | None = None,
    threads: int | None = None,
    tee: bool = False,
    warm_start: bool = True,
    options: dict[str, Any] | None = None,
    interface: str = "direct",
) -> MilpResult:
    """Solve a built model with HiGHS, exactly by default.

    Relative and absolute MIP gaps are 0, so a ``proven`` result is optimal.  With
    ``warm_start`` the model's current integer values (the initial tree unless
    :func:`set_start` changed them) are HiGHS's MIP start.  ``options`` are HiGHS
    options by name (e.g. ``{"presolve": "off"}``).

    ``interface="direct"`` (default) compiles the model with Pyomo's
    ``LinearStandardFormCompiler`` and hands the matrix to ``highspy``;
    ``interface="pyomo"`` goes through Pyomo's persistent HiGHS interface, which
    gives the same answer but spends several seconds per 10^4 rows translating
    the model.  Either way the model's variables hold the incumbent afterwards.
    """
    if interface == "pyomo":
        return _solve_pyomo_highs(
            model, time_limit=time_limit, threads=threads, tee=tee, warm_start=warm_start, options=options
        )
    if interface != "direct":
        raise ValueError(f"interface must be 'direct' or 'pyomo', got {interface!r}")
    return _solve_direct_highs(
        model, time_limit=time_limit, threads=threads, tee=tee, warm_start=warm_start, options=options
    )


def _solve_direct_highs(
    model: pyo.ConcreteModel,
    *,
    time_limit: float | None,
    threads: int | None,
    tee: bool,
    warm_start: bool,
    options: dict[str, Any] | None,
) -> MilpResult:
    import highspy
    from pyomo.common.errors import InfeasibleConstraintException
    from pyomo.repn.plugins.standard_form import LinearStandardFormCompiler, StandardFormFormat

    t0 = time.perf_counter()
    try:
        repn = LinearStandardFormCompiler().write(model, format=StandardFormFormat.MIXED_STANDARD_FORM, set_sense=None)
    except InfeasibleConstraintException:
        # a row without variables that cannot hold (e.g. a degree limit below the fixed degree)
        return _infeasible(time.perf_counter() - t0)
    (objective,) = repn.objectives
    sense = objective.sense
    cols = repn.columns
    ncol = len(cols)
    A = repn.A.tocsc()
    inf = highspy.kHighsInf
    row_lo = np.full(len(repn.rows), -inf)
    row_hi = np.full(len(repn.rows), inf)
    rhs = np.asarray(repn.rhs, dtype=float)
    for i, (_, kind) in enumerate(repn.rows):
        if kind <= 0:  # LOWER (-1) or EQUALITY (0)
            row_lo[i] = rhs[i]
        if kind >= 0:  # UPPER (1) or EQUALITY (0)
            row_hi[i] = rhs[i]
    lb = np.array([-inf if v.lb is None else v.lb for v in cols], dtype=float)
    ub = np.array([inf if v.ub is None else v.ub for v in cols], dtype=float)
    integer = np.array([v.is_integer() for v in cols], dtype=bool)
    c = np.asarray(repn.c.toarray()).ravel() if ncol else np.zeros(0)

    lp = highspy.HighsLp()
    lp.num_col_ = ncol
    lp.num_row_ = len(repn.rows)
    lp.col_cost_ = c
    lp.col_lower_ = lb
    lp.col_upper_ = ub
    lp.row_lower_ = row_lo
    lp.row_upper_ = row_hi
    lp.offset_ = float(repn.c_offset[0])
    lp.sense_ = highspy.ObjSense.kMinimize if sense == pyo.minimize else highspy.ObjSense.kMaximize
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = A.indptr
    lp.a_matrix_.index_ = A.indices
    lp.a_matrix_.value_ = A.data
    lp.integrality_ = [highspy.HighsVarType.kInteger if k else highspy.HighsVarType.kContinuous for k in integer]

    if tee:
        h = highspy.Highs()
    else:
        from pyomo.common.tee import capture_output

        with capture_output(capture_fd=True):  # the once-per-process banner
            h = highspy.Highs()
    h.setOptionValue("output_flag", bool(tee))
    h.setOptionValue("log_to_console", bool(tee))
    opts: dict[str, Any] = {"mip_rel_gap": 0.0, "mip_abs_gap": 0.0, "random_seed": 0}
    if time_limit is not None:
        opts["time_limit"] = float(time_limit)
    if threads is not None:
        opts["threads"] = int(threads)
    opts.update(options or {})
    for key, value in opts.items():
        h.setOptionValue(key, value)
    if threads is not None:
        # HiGHS keeps one global thread pool per process; a different `threads`
        # later in the same process makes run() fail unless the pool is reset.
        highspy.Highs.resetGlobalScheduler(True)
    h.passModel(lp)
    if warm_start:
        idx = [i for i in range(ncol) if integer[i] and cols[i].value is not None]
        if idx:
            h.setSolution(
                len(idx), np.array(idx, dtype=np.int32), np.array([cols[i].value for i in idx], dtype=np.double)
            )
    h.run()
    status = h.getModelStatus()
    info = h.getInfo()
    has = info.primal_solution_status == 2
    if has:
        values = h.getSolution().col_value
        for v, x in zip(cols, values, strict=True):
            v.set_value(round(x) if v.is_integer() else x, skip_validation=True)
    ms = highspy.HighsModelStatus
    proven = status == ms.kOptimal and has
    bound = info.mip_dual_bound if info.mip_node_count >= 0 else (info.objective_function_value if proven else None)
    return MilpResult(
        proven=proven,
        time_limited=status == ms.kTimeLimit,
        has_solution=has,
        objective=info.objective_function_value if has else None,
        bound=bound,
        termination=h.modelStatusToString(status),
        build_seconds=0.0,
        solve_seconds=time.perf_counter() - t0,
        nodes=info.mip_node_count,
        infeasible=status == ms.kInfeasible,
    )


def _infeasible(seconds: float) -> MilpResult:
    return MilpResult(
        proven=False,
        time_limited=False,
        has_solution=False,
        objective=None,
        bound=None,
        termination="Infeasible",
        build_seconds=0.0,
        solve_seconds=seconds,
        nodes=0,
        infeasible=True,
    )


def _solve_pyomo_highs(
    model: pyo.ConcreteModel,
    *,
    time_limit: float | None,
    threads: int | None,
    tee: bool,
    warm_start: bool,
    options: dict[str, Any] | None,
) -> MilpResult:
    from pyomo.common.errors import InfeasibleConstraintException
    from pyomo.contrib.solver.common.results import SolutionStatus, TerminationCondition
    from pyomo.contrib.solver.solvers.highs import Highs

    solver = Highs()
    t0 = time.perf_counter()
    opts = {"mip_rel_gap": 0.0, "mip_abs_gap": 0.0, "random_seed": 0}
    opts.update(options or {})
    try:
        res = solver.solve(
            model,
            tee=tee,
            time_limit=time_limit,
            threads=threads,
            rel_gap=0.0,
            abs_gap=0.0,
            load_solutions=False,
            raise_exception_on_nonoptimal_result=False,
            warmstart_discrete_vars=warm_start,
            solver_options=opts,
        )
    except InfeasibleConstraintException:
        return _infeasible(time.perf_counter() - t0)
    seconds = time.perf_counter() - t0
    has = res.solution_status in (SolutionStatus.feasible, SolutionStatus.optimal)
    if has:
        res.solution_loader.load_vars()
    tc = res.termination_condition
    return MilpResult(
        proven=tc == TerminationCondition.convergenceCriteriaSatisfied
        and res.solution_status == SolutionStatus.optimal,
        time_limited=tc == TerminationCondition.maxTimeLimit,
        has_solution=has,
        objective=res.incumbent_objective,
        bound=res.objective_bound,
        termination=tc.name,
        build_seconds=0.0,
        solve_seconds=seconds,
        nodes=getattr(res.extra_info, "mip_node_count", None),
        infeasible=tc == TerminationCondition.provenInfeasible,
    )
