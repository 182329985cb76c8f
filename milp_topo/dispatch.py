"""One entry point for every method: checks at the door, root choice, dispatch, final check.

:func:`solve` checks its arguments and the method's options once, for every
method (:func:`milp_topo.registry.check_options`), picks the root (given,
``random`` or ``best``), runs the method from the registry with a
:class:`~milp_topo.core.contract.result.Deadline`, and passes its raw result through the
solution layer (:func:`milp_topo.core.contract.solution.finalize`), which re-evaluates the
tree with the one evaluator and sets the status.

References
----------
.. [1] ``PROBLEM.md`` section 6 (root choice).
"""

from __future__ import annotations

import concurrent.futures as cf
import time
from collections import deque
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .core.bounds.cascade import cheap_bound, reported_bound
from .core.bounds.gomory_hu import cut_workers
from .core.bounds.root_dominance import root_classes
from .core.contract import progress
from .core.contract.result import Deadline, RawResult, Status, Termination, TimeUp, is_positive_seconds
from .core.contract.solution import Solution, bound_meets, finalize, settle
from .core.instance.instance import Instance, NodeId
from .core.tree.evaluate import evaluate
from .core.tree.parent_array import root_tree
from .errors import OptionError
from .registry import METHODS, check_options, method_spec

__all__ = ["solve", "resolve_root", "check_time_limit", "check_seed", "METHODS", "RootSearch", "RootJob"]


def check_time_limit(time_limit: Any, *, option: str = "time_limit") -> float | None:
    """The one time-limit rule: ``None`` (no limit) or a positive, finite number of seconds (not a bool).

    Everything that takes a time limit checks it here (``solve``, the CLI's
    ``--time-limit``, the experiments); anything else is an :class:`OptionError`
    naming ``option``.

    Examples
    --------
    >>> check_time_limit(2), check_time_limit(None)
    (2.0, None)
    >>> check_time_limit(float("inf"))
    Traceback (most recent call last):
    ...
    milp_topo.errors.OptionError: time_limit: expected a positive, finite number of seconds, got inf
    """
    if time_limit is None:
        return None
    if not is_positive_seconds(time_limit):
        raise OptionError(option, f"expected a positive, finite number of seconds, got {time_limit!r}")
    return float(time_limit)


def check_seed(seed: Any) -> int | None:
    """``None`` or a non-negative integer, else :class:`OptionError`."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise OptionError("seed", f"expected a non-negative integer, got {seed!r}")
    return int(seed)


def resolve_root(instance: Instance, root: NodeId | str | None, seed: int | None = None) -> int | str:
    """Index of the root to use, or ``"best"``.

    ``root`` is a node id, ``"random"`` (uniform, seeded), ``"best"``, or ``None``
    for the instance's own root.  A node literally named ``random`` or ``best``
    wins over the keyword.
    """
    if root is None:
        return instance.root_index()
    if isinstance(root, str) and root not in instance.index and str(root) not in map(str, instance.nodes):
        if root == "random":
            return int(np.random.default_rng(check_seed(seed)).integers(instance.n))
        if root == "best":
            return "best"
    return instance.resolve(root, where="root")


def solve(
    instance: Instance,
    *,
    method: str = "milp",
    root: NodeId | str | None = None,
    seed: int | None = None,
    time_limit: float | None = None,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    **options: Any,
) -> Solution:
    """Solve the rooted constrained problem (eq. 6) with the chosen method.

    Parameters
    ----------
    instance : Instance
    method : str
        A key of :data:`milp_topo.METHODS`.
    root : node id, "random", "best", optional
        Default: the instance's root.  ``best``: the least optimum over all roots,
        without solving every root (:class:`RootSearch`): every root's cheap bound
        first, then the roots from the lowest bound up (under a time limit the
        instance's own root first), each skipped when its bound (cheap, then the
        cascade) is not below the best tree so far, else solved with that tree's
        cost as a cutoff (methods that declare ``cutoff``).  Proven optimal only
        when the least bound over the roots meets the best tree;
        ``info["roots"]`` counts the roots solved, skipped by bound, cut off and
        not reached.
    seed : int, optional
        Seed for ``root="random"`` and for randomised methods.
    time_limit : float, optional
        Seconds in total (for ``best``: the instance's own root first, with
        the time its own solve would have, then at least half of what is left
        for each next root).
    executor : concurrent.futures.Executor, optional
        For ``root="best"``: run the roots on it (a process pool, or a Dask
        cluster's ``Client.get_executor()``); the cutoff passed to a root is the
        best tree known when it starts.
    workers : int, optional
        For ``root="best"`` with ``executor``: how many roots run at once
        (default 2; at most the number of roots).  For one root: the Gomory-Hu
        tree's minimum cuts run on this many processes, where the method computes
        it (from :data:`~milp_topo.core.bounds.cut_workers.CUT_WORKERS_MIN_N` nodes
        on; the same tree value, see :func:`~milp_topo.core.bounds.gomory_hu.gusfield_cut_tree`).
    **options
        The method's declared options (``milp_topo.METHODS[method].options``).

    Returns
    -------
    Solution

    Raises
    ------
    TypeError
        If ``instance`` is not an :class:`Instance`.
    OptionError
        On an unknown method, an option the method does not declare, a bad
        option value, time limit or seed.
    InstanceError
        On an unknown root.

    Examples
    --------
    >>> inst = Instance.create(["A", "B", "C"], [("A", "B"), ("B", "C")],
    ...                        flows={("A", "C"): 1.0}, default_budget=None, root="A")
    >>> sol = solve(inst)
    >>> sol.status, sol.objective
    (<Status.OPTIMAL: 'optimal'>, 1.0)
    >>> solve(inst, method="greedy", formulation="anchor")
    Traceback (most recent call last):
    ...
    milp_topo.errors.OptionError: option 'formulation': method 'greedy' takes no option 'formulation' (it takes: none)
    """
    t0 = time.perf_counter()
    if not isinstance(instance, Instance):
        raise TypeError(f"solve() needs an Instance (see milp_topo.read_instance), got {type(instance).__name__}")
    spec = method_spec(method)
    opts = check_options(spec, options)
    limit = check_time_limit(time_limit)
    seed = check_seed(seed)
    # The methods stop at 97% of the limit; the final check (evaluation and the
    # reported bound, which falls back to cheaper bounds) may run FINAL_GRACE past it.
    deadline = Deadline.after(None if limit is None else 0.97 * limit)
    fn = spec.load()
    r = resolve_root(instance, root, seed)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1):
        raise OptionError("workers", f"expected a positive integer, got {workers!r}")
    if r != "best":
        with cut_workers(1 if workers is None else int(workers)):
            return _run(fn, spec.name, instance, r, deadline, seed, opts, t0)

    width = (2 if workers is None else int(workers)) if executor is not None else 1
    return RootSearch(spec.name, instance, deadline, seed, opts, t0, executor=executor, width=width).run()


FINAL_GRACE = 2.0  # seconds the final check may take past the method's deadline


def _timed_out(instance: Instance, root: int) -> RawResult:
    """The initial tree (when it meets the limits), stopped by the time limit: a method's deadline reached it."""
    parent = instance.initial_parent(root)
    info = {"stopped_after": "a stage that ran out of time (TimeUp)"}
    if evaluate(instance, parent).feasible:
        return RawResult(parent, Termination.TIME_LIMIT, info=info)
    reason = "the time limit ran out before any tree was found, and the initial tree breaks a limit"
    return RawResult(None, Termination.TIME_LIMIT, info=info, reason=reason)


def _index(sol: Solution) -> int:
    return sol.instance.index[sol.root]


def _run(fn, method: str, instance: Instance, root: int, deadline: Deadline, seed, opts, t0: float) -> Solution:
    try:
        raw = fn(instance, root, deadline=deadline, seed=seed, **opts)
    except TimeUp:
        # A method should turn its deadline into a result itself; one that lets TimeUp
        # out still ends in a checked answer: the initial tree, stopped by the time limit.
        raw = _timed_out(instance, root)
    check = Deadline(None if deadline.at is None else max(deadline.at, time.perf_counter()) + FINAL_GRACE)
    return finalize(instance, raw, method=method, seconds=time.perf_counter() - t0, root=root, deadline=check)


@dataclass(frozen=True)
class RootJob:
    """One root of ``root="best"``, as sent to this process or a worker (pickled: plain fields only).

    Attributes
    ----------
    method : str
    instance : Instance
    root : int
        The root's index.
    seconds : float or None
        The root's share of the time (``None``: no limit).
    seed : int or None
    options : dict
        The method's options, with the search's ``cutoff`` and ``start`` added.
    """

    method: str
    instance: Instance
    root: int
    seconds: float | None
    seed: int | None
    options: dict[str, Any]


def _solve_root(job: RootJob) -> Solution:
    """One root of ``root="best"``, in this process or a worker (module level: it is pickled)."""
    fn, deadline = METHODS[job.method].load(), Deadline.after(job.seconds)
    return _run(fn, job.method, job.instance, job.root, deadline, job.seed, job.options, time.perf_counter())


#: ``root="best"`` under a time limit: the share of the time left that the next root may take, at least
#: (the first roots get enough to improve; what a root leaves unused goes to the later ones).
FIRST_SHARE = 0.5
#: ... and at most (the last root's final check must fit in the limit).
LAST_SHARE = 0.9
#: A root is not started with less time than this (seconds); it is then counted as not reached.
MIN_ROOT_SECONDS = 0.02
#: Seconds kept from the own root's solve, under a limit, for the root classes after it
#: (0.05 s at n = 100, 0.6 s at n = 300 under load: one forced set per root); at most
#: this share of the time left.
CLASSES_RESERVE = 0.2
CLASSES_RESERVE_SHARE = 0.2
#: At most this many roots left unreached get their cheap bound at the end (else the bound is -inf).
FEW_UNREACHED = 4


@dataclass
class RootSearch:
    """``root="best"``: the roots from the lowest bound up, each skipped by bound or cut off by the best tree so far.

    For an exact method, first one root per class (:func:`~milp_topo.core.bounds.root_dominance.root_classes`):
    a root that is non-moving in every tree feasible for another root has all
    that root's feasible trees, so the other root is left out (``dominated``); its
    optimum is not below the kept root's, whose bound covers it.
    The order: every root's cheap bound first (while the time lasts), then the roots
    from the lowest up; under a time limit the instance's own root comes first, so
    that the answer is at least as good as its own solve.  A root is skipped when a
    valid bound on its optimum (its cheap bound, then the cascade's, aimed at the
    best tree's cost) is not below the best tree found; else it is solved with the
    best tree's cost as a cutoff (methods that declare ``cutoff``: they prove the
    root cannot beat it, ``info["cut_off"]``, or return a cheaper tree), started
    from the best tree when it is feasible for that root (methods that declare
    ``start``).  Under a limit the instance's own root gets the time its own solve
    would have (so the answer is at least as good), then each root a share of
    the time left (:data:`FIRST_SHARE` .. :data:`LAST_SHARE`, or its even share
    when that is more), so the first roots have time to improve and what they
    leave goes on.

    The result's bound is the least valid bound over every root (a solved root's
    reported bound, a skipped root's skipping bound, an unreached root's best bound
    computed); its status is the solution layer's rule (optimal when that bound
    meets the best tree).

    Attributes
    ----------
    width : int
        Roots at once on ``executor`` (1 without one).
    """

    method: str
    instance: Instance
    deadline: Deadline
    seed: int | None
    options: dict[str, Any]
    t0: float
    executor: cf.Executor | None = None
    width: int = 1
    bounds: dict[int, float] = field(default_factory=dict)  # the best valid bound known per root
    queue: deque[int] = field(default_factory=deque)
    done: dict[int, Solution] = field(default_factory=dict)
    skipped: dict[int, float] = field(default_factory=dict)  # root -> the valid bound that skipped it
    dominated: dict[int, int] = field(default_factory=dict)  # root -> the root whose problem contains its own
    best: Solution | None = None

    def __post_init__(self) -> None:
        spec = METHODS[self.method]
        self.uses_cutoff = "cutoff" in spec.options and "cutoff" not in self.options
        self.uses_start = "start" in spec.options and "start" not in self.options
        # One root per class of the forced-root preorder (core/bounds/root_dominance.py): exact
        # methods only (a heuristic need not find a dominated root's tree at the root above it),
        # and not when the caller asked for no shortcut (certify's MILP alone).
        self.uses_classes = spec.exact and self.options.get("shortcut", True) is not False
        self.width = max(1, min(int(self.width), self.instance.n)) if self.executor is not None else 1
        self._rest: list[int] = []  # roots not yet ordered (the instance's own root goes first)
        self._own_first = False  # the next job is the instance's own root, under a limit
        self._classes_pending = False  # the root classes wait for the own root's solve

    def run(self) -> Solution:
        """Search every root; the best tree with the least bound over the roots."""
        self._order()
        if self.executor is None:
            while (job := self._next_job()) is not None:
                self._record(job.root, _solve_root(job))
        else:
            self._parallel()
        return self._result()

    def _order(self) -> None:
        """The instance's own root first under a limit; the others wait for :meth:`_order_rest`.

        Under a limit the classes too are computed only after the own root's solve: one
        forced set per root, ``O(n^3)`` in all (seconds at n = 2000), is time the own
        root's solve needs more.
        """
        own = self.instance.root_index() if self.instance.root is not None else None
        self._rest = list(range(self.instance.n))
        if self.deadline.limited and own is not None:
            self._own_first = True
            self.queue = deque([own])
            self._rest.remove(own)
            self._classes_pending = self.uses_classes
        else:
            self._classes(own, first=None)
            self._order_rest()

    def _classes(self, own: int | None, *, first: int | None, deadline: Deadline | None = None) -> None:
        """Drop the roots another root's problem contains (``first``: solved already, never dropped)."""
        self._classes_pending = False
        if not self.uses_classes:
            return
        prefer = [] if own is None else [own]
        classes = root_classes(self.instance, prefer=prefer, deadline=deadline or self.deadline)
        self.dominated = {r: s for r, s in classes.dominated.items() if r != first}
        self._rest = [r for r in self._rest if r not in self.dominated]
        self.queue = deque(r for r in self.queue if r not in self.dominated)

    def _classes_deadline(self) -> Deadline:
        """After the own root: the time left, and at least the final check's grace (the classes settle the bound)."""
        return Deadline(max(self.deadline.at, time.perf_counter()) + FINAL_GRACE)

    def _order_rest(self) -> None:
        """The roots not yet queued, by their cheap bound (computed while the time lasts; the rest by index)."""
        if self._classes_pending:
            own = self.instance.root_index()
            self._classes(own, first=own, deadline=self._classes_deadline())
        rest, self._rest = self._rest, []
        for r in rest:
            if self.deadline.expired():
                break
            self.bounds[r] = cheap_bound(self.instance, r).value
        self.queue.extend(sorted(rest, key=lambda r: (self.bounds.get(r, np.inf), r)))

    def _skip(self, r: int) -> bool:
        """Whether a valid bound on root ``r``'s optimum already meets the best tree (recorded in ``skipped``)."""
        if self.best is None or not self.best.has_tree:
            return False
        target = self.best.objective
        if r in self.bounds and bound_meets(self.bounds[r], target):
            self.skipped[r] = self.bounds[r]
            return True
        share = self.deadline.share(1.0 / (len(self.queue) + 1), minimum=0.01)
        lb = reported_bound(self.instance, r, deadline=share, target=target).value
        self.bounds[r] = max(self.bounds.get(r, -np.inf), lb)
        if bound_meets(lb, target):
            self.skipped[r] = lb
            return True
        return False

    def _seconds(self, running: int) -> float | None:
        """The next root's share of the time left (``None``: no limit; 0: none left to start one)."""
        left = self.deadline.remaining()
        if left is None:
            return None
        if self._own_first:  # the instance's own root, first: the time a solve of it alone would have
            self._own_first = False
            if self._classes_pending:  # less what the classes after it take
                left -= min(CLASSES_RESERVE, CLASSES_RESERVE_SHARE * left)
            return left if left >= MIN_ROOT_SECONDS else 0.0
        per_worker = -(-(len(self.queue) + 1 + running) // self.width)
        share = left * min(LAST_SHARE, max(FIRST_SHARE, 1.0 / per_worker))
        return share if share >= MIN_ROOT_SECONDS else 0.0

    def _next_job(self, running: int = 0) -> RootJob | None:
        """The next root worth solving, with its share, cutoff and start; ``None`` when none is left or no time."""
        while self.queue or self._rest:
            if self.deadline.expired():
                return None
            if not self.queue:
                self._order_rest()
                continue
            r = self.queue[0]
            if self._skip(r):
                self.queue.popleft()
                continue
            seconds = self._seconds(running)
            if seconds == 0.0:
                return None
            self.queue.popleft()
            return RootJob(self.method, self.instance, r, seconds, self.seed, {**self.options, **self._hints(r)})
        return None

    def _hints(self, r: int) -> dict[str, Any]:
        """The best tree's cost as ``cutoff``, and the best tree rooted at ``r`` as ``start`` when it is feasible."""
        best = self.best
        if best is None or not best.has_tree:
            return {}
        hints: dict[str, Any] = {}
        if self.uses_cutoff and best.objective > 0:
            hints["cutoff"] = best.objective
        if self.uses_start:
            edges = [(int(p), v) for v, p in enumerate(best.evaluation.parent.tolist()) if p >= 0]
            parent = root_tree(self.instance.n, edges, r)
            if evaluate(self.instance, parent).feasible:
                hints["start"] = parent
        return hints

    def _record(self, r: int, sol: Solution) -> None:
        self.done[r] = sol
        best = self.best
        if sol.has_tree and (
            best is None
            or not best.has_tree
            or sol.objective < best.objective
            or (sol.objective == best.objective and r < _index(best))
        ):
            self.best = sol
        elif best is None:
            self.best = sol  # no tree yet: the first result stands in
        progress.update(
            best=self.best.objective if self.best.has_tree else None,
            note=f"root {len(self.done) + len(self.skipped)}/{self.instance.n}",
        )

    def _parallel(self) -> None:
        """Up to ``width`` roots at once on the executor; each new root gets the best tree known when it starts."""
        running: dict[cf.Future, RootJob] = {}
        try:
            while True:
                while len(running) < self.width and (job := self._next_job(len(running))) is not None:
                    running[self.executor.submit(_solve_root, job)] = job
                if not running:
                    return
                left = self.deadline.remaining()
                # a root may run past its share by its final check; past that, it is left unreached
                timeout = None if left is None else left + FINAL_GRACE + 1.0
                finished, _ = cf.wait(list(running), timeout=timeout, return_when=cf.FIRST_COMPLETED)
                if not finished:
                    self.queue.extendleft(job.root for job in running.values())
                    return
                for fut in finished:
                    job = running.pop(fut)
                    self._record(job.root, _worker_result(fut))
        finally:
            for fut in running:
                fut.cancel()

    def _result(self) -> Solution:
        if self._classes_pending:  # the time ran out after the own root: the roots its problem contains
            own = self.instance.root_index()
            self._classes(own, first=own, deadline=self._classes_deadline())
        left = [*self.queue, *self._rest]
        if len(left) <= FEW_UNREACHED:  # a few roots the time did not reach: their cheap bound, O(n^2) each
            for r in left:
                self.bounds.setdefault(r, cheap_bound(self.instance, r).value)
        unreached = {r: self.bounds.get(r, -np.inf) for r in left}
        if self.best is not None and self.best.has_tree:
            for r, b in list(unreached.items()):
                if bound_meets(b, self.best.objective):  # a bound already computed settles it
                    self.skipped[r] = unreached.pop(r)
        if not self.done:
            r = next(iter(unreached), self.instance.root_index() if self.instance.root is not None else 0)
            self.done[r] = _not_started(self.method, self.instance, r, self.t0)
            unreached.pop(r, None)
        return _best_of(self.done, self.skipped, unreached, self.t0, dominated=len(self.dominated))


def _worker_result(fut: cf.Future) -> Solution:
    """A finished root's solution; a worker that died is one line, not a traceback."""
    try:
        return fut.result()
    except BrokenProcessPool as exc:
        raise OptionError("--workers", f"a worker process ended abruptly ({exc}); try fewer workers") from None


def _not_started(method: str, instance: Instance, r: int, t0: float) -> Solution:
    """Root ``r``'s initial tree, checked, when the time ran out before any root was solved."""
    parent = instance.initial_parent(r)
    why = "the time limit ran out before any root was solved"
    if evaluate(instance, parent).feasible:
        raw = RawResult(parent, Termination.TIME_LIMIT, info={"stopped_after": "root order"})
    else:
        raw = RawResult(None, Termination.TIME_LIMIT, reason=f"{why}, and the initial tree breaks a limit")
    return finalize(instance, raw, method=method, seconds=time.perf_counter() - t0, root=r, deadline=Deadline.after(0))


def _best_of(
    results: dict[int, Solution],
    skipped: dict[int, float],
    unreached: dict[int, float],
    t0: float,
    *,
    dominated: int = 0,
) -> Solution:
    """The best tree over the roots, with the least valid bound over all roots as its bound.

    The best-root optimum is at least the least of the roots' valid bounds (a
    solved root's reported bound, a skipped root's the bound that skipped it, an
    unreached root's best bound computed, ``-inf`` if none), so the status is the
    solution layer's own rule (:func:`~milp_topo.core.contract.solution.settle`): optimal
    when that bound meets the best tree's cost.
    """
    solved = list(results.values())
    with_tree = [s for s in solved if s.has_tree]
    best = min(with_tree, key=lambda s: (s.objective, _index(s))) if with_tree else solved[0]
    cut_off = sum(1 for s in solved if s.info.get("cut_off"))
    per_root = {
        str(s.root): {"objective": s.objective if s.has_tree else None, "status": str(s.status)} for s in solved
    }
    roots = {
        "solved": len(solved) - cut_off,
        "skipped_by_bound": len(skipped),
        "cut_off": cut_off,
        "not_reached": len(unreached),
        "dominated": dominated,
        "per_root": per_root,
    }
    info = {**best.info, "root_choice": "best", "roots": roots}
    info.pop("cut_off", None)
    bound = min([s.lower_bound for s in solved] + list(skipped.values()) + list(unreached.values()))
    all_proven = not unreached and all(
        s.termination == Termination.PROVEN or s.status == Status.OPTIMAL or s.info.get("cut_off") for s in solved
    )
    if not best.has_tree or all_proven:
        termination = Termination.PROVEN if all_proven else best.termination
    else:
        stops = [s.termination for s in solved if s.status != Status.OPTIMAL] or [Termination.TIME_LIMIT]
        termination = next((t for t in stops if t != Termination.COMPLETED), stops[0])
    return settle(
        method=best.method,
        termination=termination if best.has_tree or not all_proven else Termination.PROVEN,
        evaluation=best.evaluation,
        bound=bound,
        unconstrained_optimum=best.unconstrained_optimum,
        seconds=time.perf_counter() - t0,
        info=info,
        problem=best.instance,
        root_index=best.root_index,
        reason=best.reason,
    )
