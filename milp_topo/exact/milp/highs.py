"""The HiGHS bridge: the one module that talks to ``highspy``.

:func:`solve_standard_form` solves a :class:`~.standard_form.StandardForm`
(compiled from a Pyomo model, or built directly as the large-neighbourhood
search builds its sub-models) exactly: gaps relative and absolute zero, a fixed
seed, the time left on a :class:`~milp_topo.core.contract.result.Deadline`, threads (with
the process-wide thread pool reset), HiGHS's banner captured, an optional MIP
start and an optional objective cutoff.  It also owns the one check every user
needs: when the vector HiGHS returns disagrees with the objective it reports
(HiGHS 1.16 can report the optimum's objective with the MIP start's vector, seen
when its presolve maps the start onto a better point), it solves again without
the start; if that gives no vector, the first vector is kept, unproven, with
its own objective.

:class:`HighsResult` is what every path gets back.  :func:`solve_model` is the
Pyomo hand-over: compile, solve from the variables' current values, load the
incumbent back into the variables.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pyomo.environ as pyo

from ...core.contract.result import NEVER, Deadline
from ...core.tolerances import agrees
from .settings import MilpSettings
from .standard_form import StandardForm, pyomo_standard_form

DEFAULT_SETTINGS = MilpSettings()

__all__ = ["HighsResult", "solve_model", "solve_standard_form"]

MIN_SECONDS = 0.01  #: the least time limit handed to HiGHS (a deadline already past still gets a try)
RESOLVE_MIN_SECONDS = 0.05  # an unproven vector that disagrees is re-solved only with at least this much left


@dataclass(frozen=True)
class HighsResult:
    """What HiGHS returned, on every path: Pyomo model, direct matrix, sub-model, fewest hops.

    Like scipy's ``OptimizeResult``, it carries every outcome of the solver, so no
    caller needs to know which path made it.

    Attributes
    ----------
    status : str
        HiGHS's model status, as HiGHS names it (``"Optimal"``, ``"Time limit
        reached"``, ...), or what stood for a solve that needed none
        (:meth:`without_solve`: ``"no free arc"``, ``"no better tree"``, ...).
    proven : bool
        A proven optimum with a vector (never after an unresolved disagreement).
    objective : float or None
        The incumbent's objective (HiGHS's, which agrees with ``values``; after a
        disagreement that no re-solve fixed, the objective of ``values`` itself).
    bound : float or None
        HiGHS's dual bound (the objective when an LP is solved to optimality).
    values : numpy.ndarray or None
        The incumbent's column values (``None`` without a primal solution).
    tree : numpy.ndarray or None
        The parent array the path decoded from ``values`` (or the tree that stood
        for a solve), ``None`` when it has none.
    time_limited : bool
        The time limit stopped HiGHS.
    infeasible : bool
        The model has no solution (a proof; without a cutoff).
    cut_off : bool
        With a cutoff: HiGHS proved that nothing is cheaper than it (it ended
        infeasible, or optimal at or above the cutoff).
    nodes : int
        Branch-and-bound nodes (``-1`` for an LP, 0 without a solve).
    seconds : float
        Wall time of the call (compile and re-solve included).
    mismatch : bool
        HiGHS's first vector disagreed with its objective (see :func:`solve_standard_form`).
    """

    status: str
    proven: bool
    objective: float | None
    bound: float | None
    values: np.ndarray | None = None
    tree: np.ndarray | None = None
    time_limited: bool = False
    infeasible: bool = False
    cut_off: bool = False
    nodes: int = 0
    seconds: float = 0.0
    mismatch: bool = False

    @property
    def has_solution(self) -> bool:
        """HiGHS returned a primal vector."""
        return self.values is not None

    @classmethod
    def without_solve(
        cls,
        status: str,
        *,
        tree: np.ndarray | None = None,
        proven: bool = False,
        bound: float | None = None,
        infeasible: bool = False,
        cut_off: bool = False,
        seconds: float = 0.0,
    ) -> HighsResult:
        """A result that needed no HiGHS run (a row that cannot hold, nothing free to move, ...)."""
        return cls(status, proven, None, bound, tree=tree, infeasible=infeasible, cut_off=cut_off, seconds=seconds)


def solve_standard_form(
    form: StandardForm,
    *,
    deadline: Deadline,
    settings: MilpSettings = DEFAULT_SETTINGS,
    start: Mapping[int, float] | None = None,
    cutoff: float | None = None,
) -> HighsResult:
    """Solve ``form`` with HiGHS, exactly (relative and absolute MIP gaps 0).

    Parameters
    ----------
    form : StandardForm
    deadline : Deadline
        HiGHS's time limit is what is left when it starts (at least
        :data:`MIN_SECONDS`).
    settings : MilpSettings
        HiGHS's threads (``None``: HiGHS's default; HiGHS keeps one thread pool per
        process, reset here so that a different count later still runs), its log
        (``tee``: otherwise even its once-per-process banner is captured), its
        ``random_seed`` and further HiGHS options by name (e.g. ``{"presolve":
        "off"}``), applied last, over the exact gaps, the limits and
        :data:`DEFAULT_OPTIONS`.
    start : mapping of int to float, optional
        Column values of a MIP start (a partial start is completed by HiGHS).
    cutoff : float, optional
        Look only for solutions whose objective is below this (HiGHS's
        ``objective_bound``, minimisation); see :attr:`HighsResult.cut_off`.
        HiGHS 1.16's MIP solver resets ``objective_bound`` to infinity (its log
        says so), so inside HiGHS the MIP start is what prunes; the cutoff
        decides :attr:`HighsResult.cut_off` from what HiGHS returns.  (A row
        ``objective <= cutoff`` was measured on the n = 200 models: 1.3-2x slower
        when the incumbent is optimal, as fast when nothing beats the cutoff.)

    Returns
    -------
    HighsResult

    Examples
    --------
    >>> import numpy as np
    >>> from milp_topo.core.contract.result import Deadline
    >>> one = np.ones(1)
    >>> form = StandardForm(  # min x s.t. x >= 1.5, x integer in [0, 3]
    ...     np.array([True]), one, 0.0, True, np.zeros(1), 3 * one, 1.5 * one, np.array([np.inf]),
    ...     np.array([0, 1]), np.array([0]), one)
    >>> out = solve_standard_form(form, deadline=Deadline.never())
    >>> out.proven, out.objective, out.values.tolist()
    (True, 2.0, [2.0])
    """
    t0 = time.perf_counter()
    lp = _highs_lp(form)
    start = dict(start) if start else None
    first = _run(lp, deadline, start, cutoff, settings)
    if first.values is None:
        return replace(first, seconds=time.perf_counter() - t0)
    own = form.objective_of(first.values)
    if agrees(first.objective, own):
        return replace(first, seconds=time.perf_counter() - t0)
    left = deadline.remaining()
    if start is not None and (first.proven or left is None or left > RESOLVE_MIN_SECONDS):
        again = _run(lp, deadline, None, cutoff, settings)
        if again.values is not None:
            return replace(again, mismatch=True, seconds=time.perf_counter() - t0)
    # keep the vector HiGHS gave (a feasible point), with its own objective, unproven
    return replace(first, objective=own, proven=False, mismatch=True, seconds=time.perf_counter() - t0)


def _highs_lp(form: StandardForm) -> Any:
    import highspy

    inf = highspy.kHighsInf
    lp = highspy.HighsLp()
    lp.num_col_ = form.num_cols
    lp.num_row_ = form.num_rows
    lp.col_cost_ = np.asarray(form.cost, dtype=float)
    lp.col_lower_ = np.clip(np.asarray(form.col_lower, dtype=float), -inf, inf)
    lp.col_upper_ = np.clip(np.asarray(form.col_upper, dtype=float), -inf, inf)
    lp.row_lower_ = np.clip(np.asarray(form.row_lower, dtype=float), -inf, inf)
    lp.row_upper_ = np.clip(np.asarray(form.row_upper, dtype=float), -inf, inf)
    lp.offset_ = float(form.offset)
    lp.sense_ = highspy.ObjSense.kMinimize if form.minimize else highspy.ObjSense.kMaximize
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise if form.rowwise else highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.asarray(form.start, dtype=np.int32)
    lp.a_matrix_.index_ = np.asarray(form.index, dtype=np.int32)
    lp.a_matrix_.value_ = np.asarray(form.value, dtype=float)
    kinds = highspy.HighsVarType
    lp.integrality_ = [kinds.kInteger if k else kinds.kContinuous for k in form.integer]
    return lp


#: HiGHS's light presolve (``presolve_mode`` 2) instead of its full one.  On the pruned
#: anchor models its full presolve spent nearly all of HiGHS's time probing binaries
#: (mixed n = 200: 44 s of 48 s), and the root node closed the gap either way; light
#: presolve: HiGHS's median 0.31x (default path) and 0.56x (the MILP alone), no answer
#: changed, and the same gaps where it branches until a time limit
#: (benchmarks/bench_highs_options.py, benchmarks/results/bench_highs_options.md).
DEFAULT_OPTIONS: Mapping[str, Any] = {"presolve_mode": 2}


def _run(
    lp: Any, deadline: Deadline, start: dict[int, float] | None, cutoff: float | None, settings: MilpSettings
) -> HighsResult:
    import highspy

    t0 = time.perf_counter()
    opts: dict[str, Any] = {
        "mip_rel_gap": 0.0,
        "mip_abs_gap": 0.0,
        "random_seed": int(settings.seed),
        **DEFAULT_OPTIONS,
    }
    left = deadline.remaining()
    if left is not None:
        opts["time_limit"] = max(float(left), MIN_SECONDS)
    if settings.threads is not None:
        opts["threads"] = int(settings.threads)
    if cutoff is not None:
        opts["objective_bound"] = float(cutoff)
    opts.update(settings.options)
    h = _new_highs(settings.tee)
    for key, value in opts.items():
        h.setOptionValue(key, value)
    if settings.threads is not None:
        # HiGHS keeps one global thread pool per process; a different `threads`
        # later in the same process makes run() fail unless the pool is reset.
        highspy.Highs.resetGlobalScheduler(True)
    h.passModel(lp)
    if start:
        idx = np.array(sorted(start), dtype=np.int32)
        h.setSolution(len(idx), idx, np.array([start[i] for i in idx.tolist()], dtype=np.double))
    _run_interruptibly(h)
    status = h.getModelStatus()
    info = h.getInfo()
    has = info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible
    ms = highspy.HighsModelStatus
    optimal = status == ms.kOptimal and has
    objective = info.objective_function_value if has else None
    bound = info.mip_dual_bound if info.mip_node_count >= 0 else (objective if optimal else None)
    cut_off = cutoff is not None and (
        # HiGHS 1.16 can also end "optimal" with a point above the cutoff, once its search has found
        # nothing below it (measured on n = 6 enumeration cases): nothing is cheaper either
        (not has and status == ms.kInfeasible) or (optimal and objective >= cutoff)
    )
    return HighsResult(
        status=h.modelStatusToString(status),
        proven=optimal,
        objective=objective,
        bound=bound,
        values=np.asarray(h.getSolution().col_value, dtype=float) if has else None,
        time_limited=status == ms.kTimeLimit,
        infeasible=status == ms.kInfeasible and cutoff is None,
        cut_off=cut_off,
        nodes=int(info.mip_node_count),
        seconds=time.perf_counter() - t0,
    )


def _run_interruptibly(h: Any) -> None:
    """``h.run()``, stopped within a moment by Ctrl-C.

    While ``run`` works, Python acts on a signal only when it next runs Python code on the
    main thread, which without a callback is when HiGHS returns: up to the whole time limit,
    or never without one.  So for the run, on the main thread and where Ctrl-C would raise
    ``KeyboardInterrupt``, the signal only asks HiGHS to stop (highspy's ``cancelSolve``),
    and highspy's user-interrupt callbacks (simplex, interior point, PDLP, MIP), Python code
    on the main thread, are where the request is seen and HiGHS is told to stop.  After the
    run the handler is put back, and a stop asked for is raised on as ``KeyboardInterrupt``:
    the command then ends as at any other Ctrl-C.  This costs HiGHS nothing measurable
    (median 0.99x); HiGHS on a thread of its own instead (highspy's ``startSolve``) took
    1.07x, 1.19x on a 3.4 s MILP (``benchmarks/bench_highs_interrupt.py``).
    """
    if threading.current_thread() is not threading.main_thread() or (
        signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        h.run()  # Ctrl-C is not ours to take here (another thread, or a handler of the caller's)
        return
    pressed: list[int] = []

    def stop(signum: int, frame: Any) -> None:
        pressed.append(signum)
        h.cancelSolve()

    h.HandleUserInterrupt = True
    previous = signal.signal(signal.SIGINT, stop)
    try:
        h.run()
    finally:
        signal.signal(signal.SIGINT, previous)
    if pressed:
        raise KeyboardInterrupt


def _new_highs(tee: bool) -> Any:
    """A ``highspy.Highs`` that prints only with ``tee`` (its banner, printed once per process, included)."""
    import highspy

    if tee:
        h = highspy.Highs()
    else:
        from pyomo.common.tee import capture_output

        with capture_output(capture_fd=True):
            h = highspy.Highs()
    h.setOptionValue("output_flag", bool(tee))
    h.setOptionValue("log_to_console", bool(tee))
    return h


def solve_model(
    model: pyo.ConcreteModel,
    *,
    deadline: Deadline = NEVER,
    settings: MilpSettings = DEFAULT_SETTINGS,
    warm_start: bool = True,
    cutoff: float | None = None,
) -> HighsResult:
    """Solve a built Pyomo model with HiGHS, exactly; the model's variables hold the incumbent afterwards.

    The model is compiled to its standard form
    (:func:`~.standard_form.pyomo_standard_form`) and solved by
    :func:`solve_standard_form` with ``settings`` (threads, log, HiGHS options).
    With ``warm_start`` the model's current integer values (the initial tree
    unless :func:`~.model.set_start` changed them) are HiGHS's MIP start.
    ``deadline`` bounds HiGHS (the compile comes before it); ``cutoff``: look
    only for solutions below it (:attr:`HighsResult.cut_off`).  The result has
    no ``tree``: :func:`~.model.solve_built` decodes it from the model.
    """
    from pyomo.common.errors import InfeasibleConstraintException

    t0 = time.perf_counter()
    try:
        form = pyomo_standard_form(model)
    except InfeasibleConstraintException:
        # a row without variables that cannot hold (e.g. a degree limit below the fixed degree)
        return HighsResult.without_solve("Infeasible", infeasible=True, seconds=time.perf_counter() - t0)
    cols = form.cols
    start = None
    if warm_start:
        start = {i: float(v.value) for i, v in enumerate(cols) if form.integer[i] and v.value is not None}
    out = solve_standard_form(form, deadline=deadline, settings=settings, start=start, cutoff=cutoff)
    if out.values is not None:
        for v, x in zip(cols, out.values, strict=True):
            v.set_value(round(x) if v.is_integer() else x, skip_validation=True)
    return replace(out, seconds=time.perf_counter() - t0)
