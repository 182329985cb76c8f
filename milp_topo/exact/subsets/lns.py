"""A large-neighbourhood search whose neighbourhoods the subset DP solves exactly.

Where degree limits hold and the DP cannot take the whole instance (uniform, hotspot and
teams traffic at n = 100, d = 4: tables over 21-41 open robots), it can still take a
large part of it.  Each step keeps every robot of the incumbent below the anchor it
has there (its own spot for a staying one), except a *free set*: the robots nearest in
``Gi`` to one drawn at random, which may hang below any anchor their budgets reach.  A
robot with one place is open in no table, so the tables range over the free robots and
those whose spot and anchor lie on two sides of a region: the DP then solves the
neighbourhood exactly, in a tenth of a second at n = 100 (``models/degree_limits.md``
section 9).  The incumbent is a tree of every neighbourhood, so a step never makes it
worse; the search keeps a tree only when it is cheaper, as the one evaluator counts it.

Every second step the robots nearest the drawn one may also move to the anchors one
``Gi`` hop from their own, and the free set is half as large.  The sizes grow while the
DP's planned work is small and shrink when a table would be too wide; the search ends at
its deadline, or after :data:`PATIENCE` steps in a row without a cheaper tree (the worker
of :class:`Beside`, with a deadline, uses its whole time).

:class:`Beside` runs the search in a worker process while HiGHS works on the model in this
one: HiGHS's root LP takes most of a minute at n = 100, d = 4 on one core, and the search
needs the other (a process, since neither HiGHS nor the DP's compiled loops are documented
to let go of the interpreter lock).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from ...core.bounds.cut_workers import stop_pool
from ...core.contract.result import Deadline, TimeUp
from ...core.instance.instance import Instance
from ...core.tree.evaluate import evaluate, traffic
from ...errors import SolverBug
from .layout import plan

__all__ = ["Beside", "Improvement", "improve_by_subsets", "neighbourhood", "PATIENCE"]

#: Steps in a row without a cheaper tree after which the search ends.
PATIENCE = 25
#: The free set's size at the first step, its least and its largest.
FIRST_FREE, LEAST_FREE, MOST_FREE = 12, 4, 40
#: No neighbourhood whose widest table has more open robots than this is solved (``2^16`` rows a table).
WIDEST = 16
#: A neighbourhood whose planned pairs (``layout.plan``) are below this lets the next free set grow by one.
SMALL_PAIRS = 1e8
#: The worker's niceness: it takes the cores HiGHS leaves idle.
WORKER_NICENESS = 19
#: The planned pairs a step may take at most (about half a second at the DP's measured rate).
MOST_PAIRS = 3e8


@dataclass
class Improvement:
    """What the search did: the best tree, its traffic, and the steps that found cheaper trees."""

    parent: np.ndarray
    cost: float
    steps: int = 0
    solved: int = 0
    better: int = 0
    seconds: float = 0.0
    stopped: str = ""
    trace: list[tuple[int, float]] = field(default_factory=list)  # (step, cost) of each cheaper tree

    def info(self) -> dict:
        return {
            "steps": self.steps,
            "solved": self.solved,
            "better": self.better,
            "seconds": self.seconds,
            "stopped": self.stopped,
        }


def neighbourhood(
    instance: Instance, parent: np.ndarray, free: np.ndarray, near: np.ndarray | None = None
) -> np.ndarray:
    """``anchors[x, w]``: ``x`` may hang below ``w``.

    Every ``w`` for a free robot; for a robot that moves in ``parent``, its anchor
    there, and for one of ``near`` also the anchors one hop from it in ``Gi``.  A staying
    robot that is not free gets no anchor (its own spot is always a place of the DP),
    so ``parent`` itself is always one of the neighbourhood's trees.  (The DP may read a
    free robot that keeps its place as hung below an anchor of its own; the tree is the
    same, so the neighbourhood is the trees some such reading allows: the test
    ``tests/test_subsets_lns.py`` enumerates them.)
    """
    ev = evaluate(instance, parent)
    n = instance.n
    anchors = np.zeros((n, n), dtype=bool)
    moving = ~ev.nonmoving
    anchors[np.flatnonzero(moving), ev.anchor[moving]] = True
    if near is not None:
        spread = np.flatnonzero(moving & np.isin(np.arange(n), near))
        anchors[spread, :] = instance.gi_distances[ev.anchor[spread], :] <= 1
    anchors[free, :] = True
    return anchors


def improve_by_subsets(
    instance: Instance,
    root: int,
    parent: np.ndarray,
    *,
    deadline: Deadline,
    seed: int | None = None,
    hops: int | None = None,
    patience: int = PATIENCE,
) -> Improvement:
    """Improve the feasible tree ``parent`` by exactly solved neighbourhoods (module docstring).

    ``instance`` should be :attr:`Instance.normalized`; ``hops`` as for
    :func:`~.dp.solve_by_subsets` (the team budget's hops, when it may bind).  Returns
    the best tree found (``parent`` itself when none is cheaper) and what the search did.
    """
    from .dp import solve_by_subsets  # numba, loaded only where the search runs

    t0 = time.perf_counter()
    if not evaluate(instance, parent).feasible:
        raise ValueError("the large-neighbourhood search starts from a feasible tree")
    best = np.asarray(parent, dtype=np.int64).copy()
    out = Improvement(best, traffic(instance, best))
    rng = np.random.default_rng(seed)
    D = instance.gi_distances
    columns = 1 if hops is None else hops + 1
    sizes, stall = [FIRST_FREE, FIRST_FREE], 0  # the neighbourhood's size for each kind
    while stall < patience:
        if deadline.expired():
            out.stopped = "deadline"
            break
        out.steps += 1
        spread = out.steps % 2
        size = sizes[spread]
        centre = int(rng.integers(instance.n))
        nearest = np.argsort(D[centre] + 0.5 * rng.random(instance.n), kind="stable")
        free = nearest[: size // 2] if spread else nearest[:size]
        anchors = neighbourhood(instance, best, free, nearest[:size] if spread else None)
        forecast = plan(instance, root, columns, widest=WIDEST, anchors=anchors)
        if forecast.widest > WIDEST or forecast.pairs > MOST_PAIRS:
            sizes[spread] = max(LEAST_FREE, size - 2)
            stall += 1
            continue
        try:
            res = solve_by_subsets(instance, root, deadline=deadline, hops=hops, anchors=anchors)
        except TimeUp:
            out.stopped = "deadline"
            break
        except ValueError:  # more table entries than the DP holds (scope.applies): a smaller one next
            sizes[spread] = max(LEAST_FREE, size - 2)
            stall += 1
            continue
        out.solved += 1
        if forecast.pairs < SMALL_PAIRS:
            sizes[spread] = min(MOST_FREE, size + 1)
        if res.parent is None or not evaluate(instance, res.parent).feasible:
            raise SolverBug("the subset DP found no feasible tree in a neighbourhood that holds the incumbent")
        cost = traffic(instance, res.parent)
        if cost > out.cost * (1.0 + 1e-7):
            raise SolverBug(f"the subset DP's tree costs {cost!r} in a neighbourhood that holds a tree of {out.cost!r}")
        if cost < out.cost * (1.0 - 1e-9):
            best = res.parent.astype(np.int64)
            out.parent, out.cost = best, cost
            out.better += 1
            out.trace.append((out.steps, cost))
            stall = 0
        else:
            stall += 1
    else:
        out.stopped = f"{patience} steps without a cheaper tree"
    out.seconds = time.perf_counter() - t0
    return out


def _work(
    instance: Instance,
    root: int,
    parent: np.ndarray,
    until: float | None,
    seed: int | None,
    hops: int | None,
    niceness: int,
):
    """The worker's task: the search until the wall clock reads ``until`` (its core is idle otherwise), or,
    without it, until its patience runs out.  (The wall clock, since a spawned worker starts seconds late.)"""
    os.nice(niceness)  # HiGHS's own threads (its root's analytic centre) come first
    patience = PATIENCE if until is None else sys.maxsize
    deadline = Deadline.after(None if until is None else until - time.time())
    return improve_by_subsets(instance, root, parent, deadline=deadline, seed=seed, hops=hops, patience=patience)


def _start_worker(parent: int) -> None:
    """Worker initializer: leave Ctrl-C to the parent (it ends the worker), and end with it.

    (The package's ``experiments.executors.process_pool`` does the same above the solver
    layer, which this module may not import; a parent killed outright is noticed here
    within :data:`PARENT_POLL_SECONDS`.)
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), name="milp-topo-parent-watch", daemon=True).start()


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_SECONDS)
    os._exit(1)


#: How often the worker looks whether the process that started it still lives.
PARENT_POLL_SECONDS = 0.5


class Beside:
    """:func:`improve_by_subsets` in one worker process, started now; :meth:`finish` reads it.

    ``seconds``: the wall time the worker may take (``None``: no limit); the caller's
    limit should leave room to read the answer.  Fork where that is safe (no other
    thread, HiGHS not loaded: its native threads a fork would not carry), else spawn.
    """

    def __init__(
        self,
        instance: Instance,
        root: int,
        parent: np.ndarray,
        *,
        seconds: float | None,
        seed: int | None = None,
        hops: int | None = None,
    ) -> None:
        forkable = "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1
        method = "fork" if forkable and "highspy" not in sys.modules else "spawn"
        self._pool = cf.ProcessPoolExecutor(
            max_workers=1,
            mp_context=multiprocessing.get_context(method),
            initializer=_start_worker,
            initargs=(os.getpid(),),
        )
        until = None if seconds is None else time.time() + seconds
        tree = np.asarray(parent, dtype=np.int64)
        self._job = self._pool.submit(_work, instance, int(root), tree, until, seed, hops, WORKER_NICENESS)

    def finish(self, *, wait: float | None) -> Improvement | None:
        """The search's answer, waiting at most ``wait`` seconds (``0``: only if done); ``None`` without one.

        The worker is ended either way.  A worker that failed (out of memory, killed) gives
        ``None``: the search only ever offers a cheaper tree, and the caller has its own.
        A :class:`~milp_topo.errors.SolverBug` in the worker is raised here.
        """
        try:
            return self._job.result(timeout=wait)
        except SolverBug:
            raise
        except (cf.TimeoutError, cf.CancelledError, cf.process.BrokenProcessPool, MemoryError):
            return None
        finally:
            self.close()

    def close(self) -> None:
        """End the worker now (what it still computes is not wanted)."""
        stop_pool(self._pool)
