"""The fewest-hops model straight to HiGHS's matrix: the formulation's rows, the traffic row, the hops objective.

The second stage (:mod:`.fewest_hops`) solves, on the candidate sets the pruning by
the proven traffic left (:func:`~.prune.prune` with the optimum as the upper bound),
the model of method ``milp`` with its objective replaced by the team's total
movement and one more row, ``traffic <= T* (1 + SAME_TRAFFIC_RTOL)``.  For a
formulation that assembles its rows (:attr:`.formulations.Formulation.assemble`)
that model is built here as a :class:`~.direct.DirectModel`, without Pyomo: at
n = 200 (uniform, h_max 10) the Pyomo path's import, build and compile took longer
than the whole first stage (``benchmarks/bench_fewest_hops.py``).

The movement is linear in the model's keys (eq. 5 with fact 4, as the team-budget
row of :mod:`milp_topo.exact.milp.limits` writes it): for a movable ``v``,
``m(v) = sum_w d_Gi(v, w) anchor[v, w] + level[v] - 2 (1 - nonmoving[v])``, and 0
for a node the presolve or the pruning forced to stay.

References
----------
.. [1] ``PROBLEM.md`` section 10 ("moves that gain nothing"), section 3 (eq. 5)
   and section 4, fact 4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.contract.result import Deadline
from ...core.instance.instance import Instance
from .direct import DirectModel, direct_model, solve_direct
from .formulations import FORMULATIONS
from .highs import HighsResult
from .presolve import Reductions
from .rows import Assembly, Lin, Rows
from .settings import MilpSettings

__all__ = ["hops_form", "HopsModel", "build_hops_model"]


def hops_form(red: Reductions, distances: np.ndarray) -> Lin:
    """The total movement ``sum_v m(v)`` as a linear form on the model's keys (eq. 5 with fact 4).

    Examples
    --------
    >>> from milp_topo.core.instance.instance import read_instance
    >>> from milp_topo.exact.milp.presolve import reduce
    >>> inst = read_instance("instances/paper_example.json")
    >>> red = reduce(inst, 0)
    >>> const, terms = hops_form(red, inst.gi_distances)
    >>> const == -2.0 * len(red.movable), terms[("level", red.movable[0])]
    (True, 1.0)
    """
    terms: dict[tuple[str, object], float] = {}
    for v in red.movable:
        for w in red.anchors[v]:
            terms[("anchor", (v, w))] = float(distances[v, w])
        terms[("level", v)] = 1.0
        terms[("nonmoving", v)] = 2.0
    return -2.0 * len(red.movable), terms


@dataclass
class HopsModel:
    """The fewest-hops assembly on one set of candidate sets, its standard form and its MIP start.

    Attributes
    ----------
    asm : Assembly
        The formulation's rows, the traffic row and the no-good rows added so far;
        objective: the total movement.
    model : DirectModel
        ``asm`` as HiGHS's matrix (``form`` is ``None`` when a row cannot hold).
    instance : Instance
        The normalised instance the model is built on.
    formulation : str
    start : numpy.ndarray or None
        The MIP start tree (kept for the re-forms after a cut).
    cuts : int
        Trees cut off so far (:meth:`exclude`).
    """

    asm: Assembly
    model: DirectModel
    instance: Instance
    formulation: str
    start: np.ndarray | None
    cuts: int = 0

    def size(self) -> dict[str, int]:
        """Rows and columns of the standard form."""
        return {"rows": self.model.size()["constraints"], "columns": self.model.size()["variables"]}

    def solve(self, *, deadline: Deadline, settings: MilpSettings) -> HighsResult:
        """HiGHS on the model from its start, the tree decoded (the bridge re-solves on a disagreeing vector)."""
        return solve_direct(self.model, deadline=deadline, settings=settings)

    def exclude(self, tree: np.ndarray) -> None:
        """Exclude ``tree``: not every movable node keeps its parent (a no-good row), and form the model again."""
        red = self.model.red
        rows = Rows(f"no_good_{self.cuts}", scalar=True)
        rows.le(0.0, {("parent", (int(tree[v]), v)): 1.0 for v in red.movable}, float(len(red.movable) - 1))
        self.asm.rows.append(rows)
        self.cuts += 1
        self.model = direct_model(self.asm, self.instance, red, formulation=self.formulation, start=self.start)


def build_hops_model(
    instance: Instance, red: Reductions, *, formulation: str, limit: float, start: np.ndarray | None
) -> HopsModel:
    """The fewest-hops model of ``formulation`` on ``red``: ``min sum m(v)`` s.t. the rows and ``traffic <= limit``.

    Parameters
    ----------
    instance : Instance
        The normalised instance (``red`` is on it).
    red : Reductions
        The candidate sets (after the pruning by ``limit``, or not).
    formulation : str
        One whose :attr:`~.formulations.Formulation.assemble` is set.
    limit : float
        ``T* (1 + SAME_TRAFFIC_RTOL)`` in ``instance``'s (normalised) units.
    start : numpy.ndarray, optional
        A feasible tree of traffic at most ``limit``: HiGHS's MIP start.

    Raises
    ------
    OptionError
        If ``start`` breaks a limit or uses an arc ``red`` excludes
        (:func:`~.formulations.checked_start`).
    """
    asm = FORMULATIONS[formulation].assemble(instance, red, gomory_hu_cut=None)
    const, terms = asm.objective
    row = Rows("traffic_at_optimum", scalar=True)
    row.le(const, terms, float(limit))
    asm.rows.append(row)
    asm.objective = hops_form(red, instance.gi_distances)
    asm.objective_name = "hops"
    model = direct_model(asm, instance, red, formulation=formulation, start=start)
    return HopsModel(asm, model, instance, formulation, start)
