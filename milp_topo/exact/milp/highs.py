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

    t0 = time.perf_counter()
    try:
        form = _standard_form(model)
    except InfeasibleConstraintException:
        # a row without variables that cannot hold (e.g. a degree limit below the fixed degree)
        return _infeasible(time.perf_counter() - t0)
    cols, ncol, integer = form.cols, len(form.cols), form.integer

    lp = highspy.HighsLp()
    lp.num_col_ = ncol
    lp.num_row_ = len(form.row_lower)
    lp.col_cost_ = form.cost
    lp.col_lower_ = form.col_lower
    lp.col_upper_ = form.col_upper
    lp.row_lower_ = form.row_lower
    lp.row_upper_ = form.row_upper
    lp.offset_ = form.offset
    lp.sense_ = highspy.ObjSense.kMinimize if form.minimize else highspy.ObjSense.kMaximize
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = form.start
    lp.a_matrix_.index_ = form.index
    lp.a_matrix_.value_ = form.value
    lp.integrality_ = [highspy.HighsVarType.kInteger if k else highspy.HighsVarType.kContinuous for k in integer]

    h = exact_highs(time_limit=time_limit, threads=threads, tee=tee, options=options)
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


# Models with at most this many constraints are compiled row by row (:func:`_walk_rows`)
# when scipy is not loaded yet.  Pyomo's standard-form compiler needs scipy.sparse, and
# with Pyomo loaded importing scipy runs Pyomo's import hook, which imports scipy.stats
# as well: 0.8-1 s, most of a cold `milp-topo solve` of a paper-sized instance
# (benchmarks/bench_startup.py).  Measured: walking 3000 rows takes 0.09 s, 5900 rows
# 0.13 s, where the compiler takes 0.04-0.07 s once scipy is loaded; so up to 10^4 rows
# the walk costs less than the import it saves.
SMALL_MODEL_ROWS = 10_000


@dataclass(frozen=True)
class _StandardForm:
    """A linear model as HiGHS takes it: columns (Pyomo variables), costs, bounds and a CSC matrix."""

    cols: list[Any]
    integer: np.ndarray
    cost: np.ndarray
    offset: float
    minimize: bool
    col_lower: np.ndarray
    col_upper: np.ndarray
    row_lower: np.ndarray
    row_upper: np.ndarray
    start: np.ndarray
    index: np.ndarray
    value: np.ndarray


def _standard_form(model: pyo.ConcreteModel, *, walk: bool | None = None) -> _StandardForm:
    """The model's standard form; ``walk`` (default: small model and scipy not yet loaded) picks :func:`_walk_rows`.

    Raises :class:`pyomo.common.errors.InfeasibleConstraintException` for a row
    without variables that cannot hold, both ways.
    """
    import sys

    if walk is None:
        walk = "scipy" not in sys.modules and _rows_at_most(model, SMALL_MODEL_ROWS)
    return _walk_rows(model) if walk else _compile(model)


def _rows_at_most(model: pyo.ConcreteModel, limit: int) -> bool:
    for count, _ in enumerate(model.component_data_objects(pyo.Constraint, active=True), start=1):
        if count > limit:
            return False
    return True


def _column_arrays(cols: list[Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    inf = float("inf")
    lb = np.array([-inf if v.lb is None else v.lb for v in cols], dtype=float)
    ub = np.array([inf if v.ub is None else v.ub for v in cols], dtype=float)
    integer = np.array([v.is_integer() for v in cols], dtype=bool)
    return lb, ub, integer


def _compile(model: pyo.ConcreteModel) -> _StandardForm:
    """Pyomo's ``LinearStandardFormCompiler`` (fast on large models; imports scipy)."""
    from pyomo.repn.plugins.standard_form import LinearStandardFormCompiler, StandardFormFormat

    repn = LinearStandardFormCompiler().write(model, format=StandardFormFormat.MIXED_STANDARD_FORM, set_sense=None)
    (objective,) = repn.objectives
    cols = list(repn.columns)
    A = repn.A.tocsc()
    inf = float("inf")
    row_lo = np.full(len(repn.rows), -inf)
    row_hi = np.full(len(repn.rows), inf)
    rhs = np.asarray(repn.rhs, dtype=float)
    for i, (_, kind) in enumerate(repn.rows):
        if kind <= 0:  # LOWER (-1) or EQUALITY (0)
            row_lo[i] = rhs[i]
        if kind >= 0:  # UPPER (1) or EQUALITY (0)
            row_hi[i] = rhs[i]
    lb, ub, integer = _column_arrays(cols)
    c = np.asarray(repn.c.toarray()).ravel() if cols else np.zeros(0)
    return _StandardForm(
        cols,
        integer,
        c,
        float(repn.c_offset[0]),
        objective.sense == pyo.minimize,
        lb,
        ub,
        row_lo,
        row_hi,
        A.indptr,
        A.indices,
        A.data,
    )


def _walk_rows(model: pyo.ConcreteModel) -> _StandardForm:
    """The standard form row by row with Pyomo's ``generate_standard_repn`` (no scipy; for small models)."""
    from pyomo.common.errors import InfeasibleConstraintException
    from pyomo.repn.standard_repn import generate_standard_repn

    index: dict[int, int] = {}
    cols: list[Any] = []

    def column(var: Any) -> int:
        k = index.get(id(var))
        if k is None:
            k = index[id(var)] = len(cols)
            cols.append(var)
        return k

    def linear(expr: Any, where: str) -> tuple[list[int], list[float], float]:
        repn = generate_standard_repn(expr, quadratic=False)
        if not repn.is_linear():
            raise ValueError(f"{where} is not linear")
        return [column(v) for v in repn.linear_vars], [float(c) for c in repn.linear_coefs], float(repn.constant)

    (objective,) = model.component_data_objects(pyo.Objective, active=True)
    obj_cols, obj_coefs, offset = linear(objective.expr, objective.name)
    rows_c: list[int] = []
    rows_r: list[int] = []
    vals: list[float] = []
    lo: list[float] = []
    hi: list[float] = []
    inf = float("inf")
    for con in model.component_data_objects(pyo.Constraint, active=True):
        cs, coefs, const = linear(con.body, con.name)
        lb, ub = con.lb, con.ub
        lb = None if lb is None or lb == -inf else float(lb)
        ub = None if ub is None or ub == inf else float(ub)
        if not cs:  # a constant row, checked exactly as Pyomo's compiler does
            if (lb is None or lb <= const) and (ub is None or ub >= const):
                continue
            raise InfeasibleConstraintException(f"model contains a trivially infeasible constraint, '{con.name}'")
        if lb is None and ub is None:
            continue
        r = len(lo)
        lo.append(-inf if lb is None else lb - const)
        hi.append(inf if ub is None else ub - const)
        rows_r.extend([r] * len(cs))
        rows_c.extend(cs)
        vals.extend(coefs)
    ncol = len(cols)
    cost = np.zeros(ncol)
    np.add.at(cost, np.asarray(obj_cols, dtype=np.int64), np.asarray(obj_coefs, dtype=float))
    col_of = np.asarray(rows_c, dtype=np.int64)
    order = np.lexsort((np.asarray(rows_r, dtype=np.int64), col_of))
    start = np.concatenate([[0], np.cumsum(np.bincount(col_of, minlength=ncol))]).astype(np.int32)
    lb_c, ub_c, integer = _column_arrays(cols)
    return _StandardForm(
        cols,
        integer,
        cost,
        offset,
        objective.sense == pyo.minimize,
        lb_c,
        ub_c,
        np.asarray(lo, dtype=float),
        np.asarray(hi, dtype=float),
        start,
        np.asarray(rows_r, dtype=np.int32)[order],
        np.asarray(vals, dtype=float)[order],
    )


def exact_highs(
    *, time_limit: float | None, threads: int | None, tee: bool = False, options: dict[str, Any] | None = None
) -> Any:
    """A ``highspy.Highs`` set up to prove optima: gaps 0, seed 0, the limit, threads and ``options``."""
    import highspy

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
    return h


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
