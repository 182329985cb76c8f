"""The paper's experiments (section VI), exact and at larger sizes, as tidy tables.

An experiment is a list of :class:`Task` s, one per (instance, root, method); each
task builds its instance (:func:`experiment_instance`: the paper's,
``PROBLEM.md`` section 8, or another traffic pattern), solves it through
:func:`milp_topo.solve` (so every row is checked by the one evaluator) and
returns one row of :data:`COLUMNS`.  :func:`run_experiment` runs the tasks in
local processes or on a Dask cluster, appends each row to the results file as it
finishes (:mod:`milp_topo.experiments.results`: one writer at a time, whole rows
only), and skips the rows the file already holds, so an interrupted run loses
nothing.

Two pseudo-methods need no solver: ``initial`` (the initial tree, evaluated) and
``gomory-hu`` (the unconstrained optimum of eq. 3, a lower bound for every root and
budget; its row is not a feasible tree).  Their rows have ``kind`` ``reference``
and no status; every other row is a ``solve`` with a
:class:`~milp_topo.core.contract.result.Status` and
:class:`~milp_topo.core.contract.result.Termination`.  Every other method is whatever
:data:`milp_topo.METHODS` holds in this installation; the ones run by default
and the options they get come from the registry (:func:`method_options`).

The choices the paper leaves open (seeds, root draws, statuses) are written down
in ``models/experiments.md``.

References
----------
.. [1] Navaravong et al., section VI, Figs. 1 and 2.
.. [2] ``PROBLEM.md`` section 8.

Examples
--------
>>> tasks = plan_tasks(sizes=[4], hmax=[1], instances=2, methods=["initial", "milp"])
>>> frame = run_experiment(tasks, workers=1, progress=False)
>>> sorted(frame["method"].unique()), len(frame)
(['initial', 'milp'], 4)
>>> bool((frame["objective"] <= frame["initial_objective"] + 1e-12).all())
True
"""

from __future__ import annotations

import contextlib
import time
import traceback
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import OptionError
from ..registry import METHODS
from .executors import cores, progress_bar, run_dask, run_processes
from .results import (
    COLUMNS,
    KEY_COLUMNS,
    ResultsLocked,
    RowKind,
    check_output,
    keys_of,
    lock_results,
    normalise,
    read_results,
)
from .tasks import (
    DEFAULT_METHODS,
    PRESETS,
    PSEUDO_METHODS,
    Task,
    available_methods,
    check_methods,
    check_traffic,
    experiment_instance,
    hmax_value,
    plan_tasks,
    root_draws,
    traffic_kinds,
)
from .writing import Sink, load_for_resume

__all__ = [
    "COLUMNS",
    "KEY_COLUMNS",
    "PSEUDO_METHODS",
    "DEFAULT_METHODS",
    "PRESETS",
    "Task",
    "ExperimentError",
    "available_methods",
    "check_methods",
    "experiment_instance",
    "traffic_kinds",
    "check_traffic",
    "root_draws",
    "plan_tasks",
    "method_options",
    "run_task",
    "run_experiment",
    "read_results",
    "ResultsLocked",
]


def method_options(method: str) -> dict[str, Any]:
    """The options an experiment gives ``method``: one thread for every method that declares ``threads``.

    The experiment is parallel over processes, and a single HiGHS thread keeps
    the solver's path (and so its ties) reproducible.
    """
    return {"threads": 1} if "threads" in METHODS[method].options else {}


class ExperimentError(RuntimeError):
    """Some tasks failed; the rows of the others were written."""


def run_task(task: Task) -> dict[str, Any]:
    """Solve one task and return its row (a dict over :data:`COLUMNS`)."""
    from ..core.bounds.gomory_hu import gomory_hu
    from ..core.contract.result import RawResult, Termination
    from ..core.contract.solution import finalize
    from ..core.tree.evaluate import evaluate
    from ..core.tree.parent_array import root_tree
    from ..dispatch import solve

    inst = experiment_instance(
        task.n, task.instance_seed, task.h_max, budget_model=task.budget_model, traffic=task.traffic
    )
    t0 = time.perf_counter()
    if task.method == "initial":
        sol = finalize(inst, RawResult(inst.initial_parent(task.root), Termination.COMPLETED), method="initial")
        row = _solution_row(sol)
        row.update(status="", termination="")
    elif task.method == "gomory-hu":
        gh = gomory_hu(inst)
        ev = evaluate(inst, root_tree(inst.n, gh.edges, task.root))
        row = {
            "objective": gh.cost,
            "initial_objective": ev.initial_cost,
            "lower_bound": gh.cost,
            "gap": 0.0,
            "moved_nodes": len(ev.moving_order),
            "total_hops": ev.total_hops,
            "tree_feasible": ev.feasible,
        }
    else:
        sol = solve(
            inst,
            method=task.method,
            root=inst.nodes[task.root],
            seed=task.instance_seed,
            time_limit=task.time_limit,
            **method_options(task.method),
        )
        row = _solution_row(sol)
    seconds = time.perf_counter() - t0
    if task.method not in PSEUDO_METHODS:
        seconds = float(row.pop("solve_seconds"))
    row.pop("solve_seconds", None)
    row.update(
        n=task.n,
        h_max=hmax_value(task.h_max),
        instance_seed=task.instance_seed,
        root=task.root,
        method=task.method,
        seconds=seconds,
        root_rule=task.root_rule,
        roots=-1 if task.roots is None else task.roots,
        draw=task.draw,
        budget_model=task.budget_model,
        time_limit=task.time_limit,
        traffic=task.traffic,
        kind=RowKind.REFERENCE if task.method in PSEUDO_METHODS else RowKind.SOLVE,
    )
    return {c: row.get(c) for c in COLUMNS}


def _solution_row(sol) -> dict[str, Any]:
    ev = sol.evaluation
    return {
        "status": sol.status,
        "termination": sol.termination,
        "objective": sol.objective,
        "initial_objective": sol.initial_objective,
        "lower_bound": sol.lower_bound,
        "gap": sol.gap,
        "moved_nodes": len(ev.moving_order),
        "total_hops": ev.total_hops,
        "tree_feasible": ev.feasible,
        "solve_seconds": sol.solve_seconds,
    }


# ------------------------------------------------------------------- execution
def run_experiment(
    tasks: Sequence[Task],
    *,
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | Any | None = None,
    progress: bool | None = None,
    wait: bool = False,
) -> pd.DataFrame:
    """Run the tasks not yet in ``out`` and return every row (old and new).

    Parameters
    ----------
    tasks : sequence of Task
        From :func:`plan_tasks`.
    out : path, optional
        Results file (``.csv`` or ``.parquet``): rows already there are skipped,
        new rows are appended as they finish.  The file is locked for the whole
        run (see :func:`~milp_topo.experiments.results.lock_results`).
    workers : int, optional
        Local worker processes (default: every core this process may use;
        ``1`` runs in this process).  They exit when this process dies.
    scheduler : str or distributed.Client, optional
        Address of a running Dask distributed scheduler (or a client): run the
        tasks there instead of in local processes.
    progress : bool, optional
        Show a progress bar (default: only when stderr is a terminal).
    wait : bool
        If another process is writing ``out``, wait for it to finish (then skip
        the rows it wrote) instead of refusing.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS`: the file's earlier rows, then the new rows in
        the order they finished.  Its ``attrs`` say what this run did:
        ``attrs["solved"]`` the tasks solved now, ``attrs["already"]`` those
        skipped because their rows were in ``out`` already.

    Raises
    ------
    ExperimentError
        After the other rows are written, if some task raised (those rows are
        not written, so a rerun tries them again).
    ResultsLocked
        If another process is writing ``out`` and ``wait`` is false.
    InstanceError, OptionError
        Before any solve: if ``out`` is not a results file or cannot be written
        (Parquet without pyarrow, say), or the Dask extra is missing.
    """
    path = None if out is None else Path(out)
    failures: list[tuple[Task, str]] = []
    workers = workers or cores()
    existed = path is not None and path.exists()
    try:
        return _run(tasks, path, workers, scheduler, progress, wait, failures)
    except OSError as exc:  # a full disk, a file system gone read-only: one line, no empty file left
        if path is not None and not existed:
            with contextlib.suppress(OSError):
                if path.stat().st_size == 0:
                    path.unlink()
        raise OptionError("--out", f"cannot write {str(path)!r}: {exc.strerror or exc}") from None


def _run(tasks, path, workers, scheduler, progress, wait, failures) -> pd.DataFrame:
    """:func:`run_experiment`'s body (its caller turns a failed write into one line)."""
    with contextlib.ExitStack() as stack:
        if path is None:
            existing = normalise(pd.DataFrame(columns=COLUMNS))
        else:
            check_output(path)
            stack.enter_context(lock_results(path, wait=wait))
            existing = load_for_resume(path)
        done = keys_of(existing)
        todo = [t for t in tasks if t.key() not in done]
        if not todo:
            results: Iterable[tuple[Task, dict | None, str | None]] = ()
        elif scheduler is not None:
            results = run_dask(_guarded, todo, scheduler, stack)
        elif workers <= 1 or len(todo) == 1:
            results = map(_guarded, todo)
        else:
            results = run_processes(_guarded, todo, workers, stack)
        # The sink (which writes the file's header) only once the workers or the cluster are there:
        # an address where no scheduler answers leaves no header-only file behind.
        sink = Sink(path, existing)
        stack.callback(sink.close)
        # The bar (and its monitor thread) starts after the worker processes exist.
        bar = stack.enter_context(progress_bar(len(todo), progress, skipped=len(tasks) - len(todo)))
        for task, row, error in results:
            if error is None:
                sink.add(row)
            else:
                failures.append((task, error))
            bar.update(1)
    if failures:
        task, error = failures[0]
        raise ExperimentError(
            f"{len(failures)} of {len(todo)} solves failed (not written; a rerun retries them); first: {task}:\n{error}"
        )
    frame = sink.frame()
    frame.attrs.update(solved=len(todo), already=len(tasks) - len(todo))
    return frame


def _guarded(task: Task) -> tuple[Task, dict[str, Any] | None, str | None]:
    try:
        return task, run_task(task), None
    except Exception:  # reported at the end, after every other row is written
        return task, None, traceback.format_exc()
