"""A linear model in the standard form HiGHS takes, and its compilation from a Pyomo model.

:class:`StandardForm` is what the HiGHS bridge (:mod:`.highs`) solves: column
costs and bounds, integrality, row bounds and a sparse matrix (by columns or by
rows).  :func:`pyomo_standard_form` compiles a built Pyomo model into one (the
method ``milp``'s models); the large-neighbourhood search builds its sub-models
in this form directly (:meth:`milp_topo.matheuristics.submodel.SubModel.standard_form`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pyomo.environ as pyo

__all__ = ["StandardForm", "pyomo_standard_form", "SMALL_MODEL_ROWS"]


@dataclass(frozen=True)
class StandardForm:
    """``min (or max) cost @ x + offset`` s.t. ``row_lower <= A x <= row_upper``, ``col_lower <= x <= col_upper``.

    ``A`` is compressed by columns (``rowwise=False``: ``start`` has one entry per
    column plus one, ``index`` holds row indices) or by rows (``rowwise=True``).
    ``cols`` are the Pyomo variables of the columns when compiled from Pyomo
    (empty otherwise).
    """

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
    rowwise: bool = False
    cols: tuple[Any, ...] = ()

    @property
    def num_cols(self) -> int:
        return len(self.cost)

    @property
    def num_rows(self) -> int:
        return len(self.row_lower)

    def objective_of(self, values: np.ndarray) -> float:
        """The objective of a column vector (what a solver's reported objective must agree with)."""
        return float(np.asarray(self.cost, dtype=float) @ np.asarray(values, dtype=float)) + float(self.offset)


# Models with at most this many constraints are compiled row by row (:func:`_walk_rows`)
# when scipy is not loaded yet.  Pyomo's standard-form compiler needs scipy.sparse, and
# with Pyomo loaded importing scipy runs Pyomo's import hook, which imports scipy.stats
# as well: 0.8-1 s, most of a cold `milp-topo solve` of a paper-sized instance
# (benchmarks/bench_startup.py).  Measured: walking 3000 rows takes 0.09 s, 5900 rows
# 0.13 s, where the compiler takes 0.04-0.07 s once scipy is loaded; so up to 10^4 rows
# the walk costs less than the import it saves.
SMALL_MODEL_ROWS = 10_000


def pyomo_standard_form(model: pyo.ConcreteModel, *, walk: bool | None = None) -> StandardForm:
    """The model's standard form; ``walk`` (default: small model and scipy not yet loaded) picks ``_walk_rows``.

    Raises :class:`pyomo.common.errors.InfeasibleConstraintException` for a row
    without variables that cannot hold, both ways.
    """
    import sys

    if walk is None:
        walk = "scipy" not in sys.modules and _rows_at_most(model, SMALL_MODEL_ROWS)
    return _walk_rows(model) if walk else _compile(model)


def _rows_at_most(model: pyo.ConcreteModel, limit: int) -> bool:
    import pyomo.environ as pyo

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


def _compile(model: pyo.ConcreteModel) -> StandardForm:
    """Pyomo's ``LinearStandardFormCompiler`` (fast on large models; imports scipy)."""
    import pyomo.environ as pyo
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
    return StandardForm(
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
        cols=tuple(cols),
    )


def _walk_rows(model: pyo.ConcreteModel) -> StandardForm:
    """The standard form row by row with Pyomo's ``generate_standard_repn`` (no scipy; for small models)."""
    import pyomo.environ as pyo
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
    return StandardForm(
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
        cols=tuple(cols),
    )
