"""Gusfield's minimum cuts on worker processes, computed ahead of their turn.

Gusfield's program (:func:`~milp_topo.core.bounds.gomory_hu.gusfield_cut_tree`) cuts
node ``s`` from its partner ``parent[s]`` for ``s = 1, ..., n - 1`` in turn, and a
cut changes the partners of only the later nodes on ``s``'s side whose partner was
``parent[s]``.  A cut depends on its pair alone, so the pairs of the next nodes can be
cut at once, on other processes, before their turn: when a node's turn comes and
its partner is still the one it was cut from, the result is used as it is;
otherwise (its partner changed) it is cut again.  The tree is then exactly the one
the program makes with those cuts, whatever the order in which the workers finish.
On dense requirements the partners seldom change (most cuts are trivial, and a
trivial cut moves no partner but its own end's), so ``w`` workers do nearly ``w``
cuts at a time.

Processes, not threads: whether the max-flow's C code lets go of the interpreter
lock is not documented for OR-Tools' Python binding, and processes do not depend on it.
Each worker builds its own :class:`~milp_topo.core.bounds.min_cut.FlowNetwork` once
(fork where it is safe, so the matrix is not copied; spawn where this process runs
other threads or has HiGHS loaded, whose native threads a fork would not carry).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import sys
import threading
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from .trivial_cut import CutSolver

__all__ = ["CutWorkers", "WorkerLost", "CUT_WORKERS_MIN_N", "stop_pool"]

#: :func:`~milp_topo.core.bounds.gomory_hu.gomory_hu` uses workers from this many nodes on
#: (below, a cut takes milliseconds and a worker's start costs more).
CUT_WORKERS_MIN_N = 300

_WORKER: dict[str, Any] = {}


class WorkerLost(RuntimeError):
    """A worker process ended before its cut came back (killed, out of memory).

    ``node``: the first node of Gusfield's program not cut yet; the caller goes on from it
    in its own process (the program's arrays hold every cut before it).
    """

    def __init__(self, node: int):
        super().__init__(f"a cut worker ended before node {node}'s cut came back")
        self.node = node


def _start(cap: np.ndarray, backend: str, trivial: bool) -> None:
    """Worker initializer: this worker's network (and integer capacities for the trivial cuts)."""
    _WORKER["cuts"] = CutSolver(cap, backend=backend, trivial=trivial)


def _cut(s: int, t: int, try_trivial: bool) -> tuple[int, int, bool, bytes, float, float, bool]:
    side, flow_value, value, proved = _WORKER["cuts"].cut(s, t, try_trivial)
    return s, t, try_trivial, np.packbits(side).tobytes(), flow_value, value, proved


class CutWorkers:
    """A pool of ``workers`` processes answering Gusfield's cuts (a context manager).

    A :class:`concurrent.futures.ProcessPoolExecutor`: a worker that dies breaks the pool
    and every cut still out (:class:`WorkerLost`), where a ``multiprocessing.pool.Pool``
    would wait for its lost task for ever, and stopping it would wait on a lock the dead
    worker held.

    Parameters
    ----------
    cap : numpy.ndarray
        The symmetric capacity matrix.
    backend : str
        The max-flow back end (:class:`~milp_topo.core.bounds.min_cut.FlowNetwork`).
    trivial : bool
        Whether the workers may try the trivial-cut shortcut.
    workers : int
        Processes (at least 2).
    """

    def __init__(self, cap: np.ndarray, *, backend: str, trivial: bool, workers: int):
        forkable = "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1
        method = "fork" if forkable and "highspy" not in sys.modules else "spawn"
        self.n = len(cap)
        self._pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context(method),
            initializer=_start,
            initargs=(np.asarray(cap, dtype=float), backend, trivial),
        )

    @property
    def processes(self) -> list:
        """The worker processes started so far."""
        return list((getattr(self._pool, "_processes", None) or {}).values())

    def submit(self, s: int, t: int, try_trivial: bool) -> cf.Future:
        """Start the cut of ``s`` from ``t``; :meth:`wait` reads it (a broken pool: when it is waited for)."""
        try:
            return self._pool.submit(_cut, int(s), int(t), bool(try_trivial))
        except BrokenProcessPool as exc:
            job: cf.Future = cf.Future()
            job.set_exception(exc)
            return job

    def wait(self, job: cf.Future, deadline, *, node: int) -> tuple[np.ndarray, float, float, bool]:
        """The cut of ``job`` once it is back, unpacked (:meth:`unpack`).

        Raises :class:`~milp_topo.core.contract.result.TimeUp` when ``deadline`` passes first,
        and :class:`WorkerLost` (with ``node``) when a worker process has ended.
        """
        from ..contract.result import TimeUp

        try:
            return self.unpack(job.result(timeout=max(0.0, deadline.remaining()) if deadline.limited else None))
        except cf.TimeoutError:
            raise TimeUp from None
        except BrokenProcessPool:
            raise WorkerLost(node) from None

    def unpack(self, packed: tuple) -> tuple[np.ndarray, float, float, bool]:
        """A finished cut as ``CutSolver.cut`` returns it: side, certified flow, cut value, by the shortcut."""
        _, _, _, bits, flow_value, value, proved = packed
        side = np.unpackbits(np.frombuffer(bits, dtype=np.uint8), count=self.n).astype(bool)
        return side, flow_value, value, proved

    def close(self) -> None:
        """End the workers now (nothing they still compute is wanted)."""
        stop_pool(self._pool)

    def __enter__(self) -> CutWorkers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def stop_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Shut ``pool`` down without waiting for what its workers still compute: end them.

    The package's one way of stopping a pool (the cut workers, the subset DP's
    neighbourhood worker, the experiments' pool): the pool forgets its processes on
    shutdown, and a worker may be in a long solve, so they are terminated, not waited for.
    """
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=5)
