"""A model as plain data: variables and rows on keys, made into a Pyomo model or straight into HiGHS's form.

A builder (the anchor formulation, :mod:`milp_topo.exact.milp.anchor`; the limit rows,
:mod:`milp_topo.exact.milp.limits`)
writes its variables and rows once, on *keys* ``(component name, index)``, into an
:class:`Assembly`.  Two things can be made of it, and they are the same model:

- :meth:`Assembly.to_pyomo`: the Pyomo model a user gets from
  :func:`~milp_topo.exact.milp.model.build_model` (components named as in
  ``models/milp_formulations.md``; a user may add rows and use any Pyomo solver);
- :meth:`Assembly.standard_form`: the matrix HiGHS takes
  (:class:`~.standard_form.StandardForm`), built with numpy without Pyomo.  Method
  ``milp`` solves this one: at n = 200 (h_max 10) building the Pyomo objects and
  compiling them back to a matrix took 4-10 s of a 12-20 s solve, and importing Pyomo
  and, through its import hook, scipy.stats, 1-1.5 s more
  (``benchmarks/bench_exact.py``).

``tests/test_rows.py`` compiles the Pyomo model with Pyomo's own compiler and checks
that it has the same rows, columns, bounds and objective as the direct form.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .standard_form import StandardForm

__all__ = ["Key", "Lin", "Rows", "Component", "Assembly", "InfeasibleRow", "add", "combine", "add_rows"]

# A linear form: (constant, {key: coefficient}).  A model's key is (component name, index);
# the search's sub-models key their columns by number (matheuristics/submodel.py).
Key = tuple[str, Any]
Lin = tuple[float, dict[Any, float]]


def add(acc: dict[Any, float], terms: dict[Any, float], scale: float = 1.0) -> None:
    """``acc += scale * terms``, key by key."""
    for v, c in terms.items():
        acc[v] = acc.get(v, 0.0) + scale * c


def combine(*parts: tuple[float, Lin]) -> Lin:
    """``sum scale * form`` over ``(scale, form)`` pairs: one linear form.

    Examples
    --------
    >>> combine((1.0, (1.0, {"x": 2.0})), (-1.0, (0.5, {"x": 1.0, "y": 1.0})))
    (0.5, {'x': 1.0, 'y': -1.0})
    """
    const = 0.0
    terms: dict[Any, float] = {}
    for scale, (c, t) in parts:
        const += scale * c
        add(terms, t, scale)
    return const, terms


class Rows:
    """The rows ``lo <= const + sum coef * var <= hi`` of one constraint component, in order.

    ``index`` (optional) names each row: the Pyomo component is then indexed by
    it (one row per index); otherwise by ``0..len - 1``.  ``scalar`` makes a
    component of one row without an index.
    """

    def __init__(self, name: str, *, scalar: bool = False) -> None:
        self.name = name
        self.scalar = scalar
        self.lower: list[float | None] = []
        self.const: list[float] = []
        self.terms: list[dict[Key, float]] = []
        self.upper: list[float | None] = []
        self.index: list[Any] | None = None

    def __len__(self) -> int:
        return len(self.const)

    def add(self, lo: float | None, const: float, terms: dict[Key, float], hi: float | None) -> None:
        self.lower.append(lo)
        self.const.append(float(const))
        self.terms.append({k: float(c) for k, c in terms.items() if c != 0})
        self.upper.append(hi)

    def le(self, const: float, terms: dict[Key, float], rhs: float = 0.0) -> None:
        self.add(None, const - rhs, terms, 0.0)

    def ge(self, const: float, terms: dict[Key, float], rhs: float = 0.0) -> None:
        self.add(0.0, const - rhs, terms, None)

    def eq(self, const: float, terms: dict[Key, float], rhs: float = 0.0) -> None:
        self.add(0.0, const - rhs, terms, 0.0)


@dataclass
class Component:
    """A variable component: its indices in order, bounds (one each or one for all) and whether binary."""

    name: str
    index: list[Any]
    lower: list[float] | float = 0.0
    upper: list[float] | float = 1.0
    binary: bool = False

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        k = len(self.index)
        lo = np.full(k, float(self.lower)) if np.isscalar(self.lower) else np.asarray(self.lower, dtype=float)
        hi = np.full(k, float(self.upper)) if np.isscalar(self.upper) else np.asarray(self.upper, dtype=float)
        return lo, hi


@dataclass
class Assembly:
    """Variables, constraint components and the objective ``min const + sum coef * var``, on keys."""

    components: list[Component] = field(default_factory=list)
    rows: list[Rows] = field(default_factory=list)
    objective: Lin = (0.0, {})
    objective_name: str = "traffic"

    def var(self, name: str, index: list[Any], **kw: Any) -> None:
        self.components.append(Component(name, list(index), **kw))

    def columns(self) -> dict[Key, int]:
        """Every key's column, in the order of the components and their indices."""
        cols: dict[Key, int] = {}
        for comp in self.components:
            for i in comp.index:
                cols[(comp.name, i)] = len(cols)
        return cols

    def standard_form(self) -> tuple[StandardForm, dict[Key, int]]:
        """The model as HiGHS takes it (rows in component order), and every key's column.

        A row without variables is kept as an empty row with its bounds moved by
        its constant; one that cannot hold raises :class:`InfeasibleRow`.
        """
        cols = self.columns()
        ncols = len(cols)
        lows, highs, integer = [], [], []
        for comp in self.components:
            lo, hi = comp.bounds()
            lows.append(lo)
            highs.append(hi)
            integer.append(np.full(len(comp.index), comp.binary))
        col_lower = np.concatenate(lows) if lows else np.zeros(0)
        col_upper = np.concatenate(highs) if highs else np.zeros(0)
        is_int = np.concatenate(integer) if integer else np.zeros(0, dtype=bool)
        const, terms = self.objective
        cost = np.zeros(ncols)
        for k, c in terms.items():
            cost[cols[k]] += c
        starts = [0]
        index: list[int] = []
        value: list[float] = []
        row_lo: list[float] = []
        row_hi: list[float] = []
        inf = float("inf")
        for group in self.rows:
            rows = zip(group.lower, group.const, group.terms, group.upper, strict=True)
            for i, (lo, c0, row, hi) in enumerate(rows):
                lo_v = -inf if lo is None else lo - c0
                hi_v = inf if hi is None else hi - c0
                if not row and (lo_v > _EMPTY_ROW_TOL or hi_v < -_EMPTY_ROW_TOL):
                    where = group.index[i] if group.index is not None else i
                    raise InfeasibleRow(f"row {group.name}[{where}] has no variables and cannot hold")
                for k, c in row.items():
                    index.append(cols[k])
                    value.append(c)
                starts.append(len(index))
                row_lo.append(lo_v)
                row_hi.append(hi_v)
        form = StandardForm(
            is_int,
            cost,
            float(const),
            True,
            col_lower,
            col_upper,
            np.asarray(row_lo, dtype=float),
            np.asarray(row_hi, dtype=float),
            np.asarray(starts, dtype=np.int64),
            np.asarray(index, dtype=np.int64),
            np.asarray(value, dtype=float),
            rowwise=True,
        )
        return form, cols

    def to_pyomo(self, model: Any) -> Any:
        """Add the variables, constraints, ``model.<objective_name>`` (an Expression) and ``model.obj``."""
        import pyomo.environ as pyo

        for comp in self.components:
            lo, hi = comp.bounds()
            bounds = {i: (float(a), float(b)) for i, a, b in zip(comp.index, lo, hi, strict=True)}
            domain = pyo.Binary if comp.binary else pyo.Reals
            if comp.binary:
                setattr(model, comp.name, pyo.Var(comp.index, domain=domain))
            else:
                setattr(model, comp.name, pyo.Var(comp.index, domain=domain, bounds=lambda _, *i, b=bounds: b[_key(i)]))
        for group in self.rows:
            add_rows(model, group)
        const, terms = self.objective
        setattr(model, self.objective_name, pyo.Expression(expr=_expr(model, const, terms)))
        model.obj = pyo.Objective(expr=getattr(model, self.objective_name), sense=pyo.minimize)
        return model


def add_rows(model: Any, group: Rows) -> None:
    """``group`` as the Pyomo constraint component ``model.<group.name>`` (its variables must exist)."""
    import pyomo.environ as pyo

    body = [_expr(model, c0, row) for c0, row in zip(group.const, group.terms, strict=True)]
    tuples = list(zip(group.lower, body, group.upper, strict=True))
    if group.scalar:
        setattr(model, group.name, pyo.Constraint(expr=tuples[0]))
        return
    index = group.index if group.index is not None else list(range(len(tuples)))
    at = dict(zip(index, tuples, strict=True))
    setattr(model, group.name, pyo.Constraint(index, rule=lambda _, *i: at[_key(i)]))


class InfeasibleRow(ValueError):
    """A row without variables whose bounds cannot hold (e.g. a degree limit below the fixed degree)."""


_EMPTY_ROW_TOL = 1e-9  # an empty row's bounds may miss 0 by this much (the constants are sums of floats)


def _key(i: tuple[Any, ...]) -> Any:
    return i[0] if len(i) == 1 else i


def _expr(model: Any, const: float, terms: dict[Key, float]) -> Any:
    """One Pyomo ``LinearExpression`` (several times faster than operator overloading for 10^4-10^5 rows)."""
    from pyomo.core.expr.numeric_expr import LinearExpression

    items = [(k, c) for k, c in terms.items() if c != 0]
    comps: dict[str, Any] = {}
    for k, _ in items:
        if k[0] not in comps:
            comps[k[0]] = getattr(model, k[0])
    return LinearExpression(
        constant=float(const),
        linear_coefs=[float(c) for _, c in items],
        linear_vars=[comps[k[0]][k[1]] for k, _ in items],
    )
