"""Method ``milp``'s path to HiGHS: a formulation's rows straight to the standard form, no Pyomo objects.

:func:`~.model.build_model` gives users the Pyomo model; the method solves the
same model (:class:`~.rows.Assembly`, ``tests/test_rows.py``) built as HiGHS's
matrix directly (:meth:`~.rows.Assembly.standard_form`), which at n = 200 (h_max
10) saves the 4-10 s that building the Pyomo objects and compiling them back took,
and the import of Pyomo and scipy (``benchmarks/bench_exact.py``).  It is used for
the formulations that can assemble their rows (:attr:`.formulations.Formulation.assemble`);
the others go through Pyomo.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...core.contract.result import Deadline
from ...core.instance.instance import Instance
from .formulations import FORMULATIONS, checked_start
from .highs import HighsResult, solve_standard_form
from .presolve import Reductions
from .rows import Assembly, InfeasibleRow, Key
from .settings import MilpSettings
from .standard_form import StandardForm

__all__ = ["DirectModel", "build_direct", "direct_model", "solve_direct"]


@dataclass(frozen=True)
class DirectModel:
    """A standard form, every key's column, the candidate sets it was built on, and its MIP start."""

    form: StandardForm | None  # None: a row without variables cannot hold (no tree)
    cols: dict[Key, int]
    red: Reductions
    start: dict[int, float] | None

    def size(self) -> dict[str, int]:
        """Variables, binaries and constraints (the numbers Pyomo reports for the same model)."""
        if self.form is None:
            return {"variables": len(self.cols), "binaries": 0, "constraints": 0}
        return {
            "variables": self.form.num_cols,
            "binaries": int(np.count_nonzero(self.form.integer)),
            "constraints": self.form.num_rows,
        }

    def tree(self, values: np.ndarray) -> np.ndarray:
        """The parent array encoded by a column vector (each movable node's largest parent arc)."""
        red = self.red
        parent = red.initial_parent.copy()
        for v in red.movable:
            parent[v] = max(red.parents[v], key=lambda u: values[self.cols[("parent", (u, v))]])
        return parent


def build_direct(
    instance: Instance,
    red: Reductions,
    *,
    formulation: str,
    gomory_hu_cut: float | None,
    start: np.ndarray | None,
) -> DirectModel:
    """Assemble ``formulation`` on ``red`` as a standard form, with ``start`` (a feasible tree) as its MIP start.

    Raises
    ------
    ValueError
        If ``start`` breaks a limit or uses an arc the reductions removed (as
        :func:`~.model.set_start`).
    """
    asm = FORMULATIONS[formulation].assemble(instance, red, gomory_hu_cut=gomory_hu_cut)
    return direct_model(asm, instance, red, formulation=formulation, start=start)


def direct_model(
    asm: Assembly, instance: Instance, red: Reductions, *, formulation: str, start: np.ndarray | None
) -> DirectModel:
    """An assembly of ``formulation`` on ``red`` (rows or objective possibly changed) as a :class:`DirectModel`.

    What :func:`build_direct` does after assembling; the fewest-hops stage
    (:mod:`.fewest_hops_direct`) hands in its own objective and rows.
    """
    try:
        form, cols = asm.standard_form()
    except InfeasibleRow:
        return DirectModel(None, asm.columns(), red, None)
    values = None
    if start is not None:
        ev, arcs = checked_start(instance, red, start)
        keyed: dict[Key, float] = {("parent", arc): float(x) for arc, x in arcs.items()}
        keyed.update(FORMULATIONS[formulation].start_values(red, ev, {c.name: c.index for c in asm.components}))
        values = {cols[k]: float(x) for k, x in keyed.items() if form.integer[cols[k]]}
    return DirectModel(form, cols, red, values)


def solve_direct(
    model: DirectModel, *, deadline: Deadline, settings: MilpSettings, cutoff: float | None = None
) -> HighsResult:
    """HiGHS on ``model`` (its start as the MIP start), with the tree of its incumbent decoded."""
    if model.form is None:
        return HighsResult.without_solve("Infeasible", infeasible=True)
    out = solve_standard_form(model.form, deadline=deadline, settings=settings, start=model.start, cutoff=cutoff)
    return out if out.values is None else replace(out, tree=model.tree(out.values))
