"""Where an experiment's solves run: local worker processes, a Dask cluster, and the progress bar.

The executors know nothing of experiments: each takes a module-level function
and the items to map it over, and yields the results as they finish.  Local
workers die with the process that started them (Linux's ``PR_SET_PDEATHSIG``,
else a watchdog thread), so a killed run leaves no solve running on.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import multiprocessing
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from ..core.bounds.cut_workers import stop_pool
from ..errors import OptionError

__all__ = [
    "cores",
    "process_pool",
    "dask_executor",
    "run_processes",
    "run_dask",
    "progress_bar",
    "USE_PDEATHSIG",
    "DASK_CONNECT_SECONDS",
    "probe_scheduler",
]

T = TypeVar("T")
R = TypeVar("R")
#: Seconds to reach a Dask scheduler (less when the time limit leaves less).
DASK_CONNECT_SECONDS = 20.0
#: The seconds a scheduler has to send its handshake (a Dask server writes it as soon as it accepts).
HANDSHAKE_SECONDS = 3.0
#: A Dask handshake is a few hundred bytes; its first 8 bytes are its length (little-endian).
_MAX_HANDSHAKE_BYTES = 1 << 24


def cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover  (not Linux)
        return os.cpu_count() or 1


def run_processes(fn: Callable[[T], R], todo: Sequence[T], workers: int, stack: contextlib.ExitStack) -> Iterator[R]:
    """Submit ``fn(item)`` for every item to a process pool now; yield the results as they finish.

    ``fn`` must be a module-level function (it is pickled for ``spawn``); the
    pool is stopped when ``stack`` closes, its workers ended rather than waited for.
    """
    pool = process_pool(min(workers, len(todo)), stack)
    futures = [pool.submit(fn, t) for t in todo]
    return (fut.result() for fut in cf.as_completed(futures))


def process_pool(workers: int, stack: contextlib.ExitStack, *, spawn: bool = False) -> cf.ProcessPoolExecutor:
    """A pool of ``workers`` local processes that die with this one, stopped when ``stack`` closes.

    ``spawn=True`` asks for fresh processes even where fork would do (the caller
    knows of native threads, such as HiGHS's, that :mod:`threading` cannot see).
    """
    # fork is fast (Pyomo is imported once) and needs no ``__main__`` guard in a
    # user's script, but is unsafe once the parent runs other threads (a Dask
    # client, for one): then spawn.
    forkable = "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1
    method = "fork" if forkable and not spawn else "spawn"
    pool = cf.ProcessPoolExecutor(
        max_workers=max(1, workers),
        mp_context=multiprocessing.get_context(method),
        initializer=_die_with_parent,
        initargs=(os.getpid(),),
    )
    stack.callback(stop_pool, pool)
    return pool


# Linux's prctl(PR_SET_PDEATHSIG): the kernel signals a worker when its parent dies.
_PR_SET_PDEATHSIG = 1
USE_PDEATHSIG = True
PARENT_POLL_SECONDS = 0.5


def _die_with_parent(parent: int) -> None:
    """Worker initializer: end this worker when the process that started it dies; leave Ctrl-C to the parent.

    A killed parent (``SIGKILL``, out of memory) cannot stop its pool, and a
    worker in a long solve would run on for its whole time limit.  On Linux the
    kernel sends ``SIGTERM`` when the parent dies (``PR_SET_PDEATHSIG``); a
    daemon thread polling :func:`os.getppid` is the portable fallback (it needs
    the GIL, so it may wait for a solver's C code to yield).
    """
    # Ctrl-C reaches the whole process group: the parent stops the pool (its workers
    # are terminated), so a worker ignores it rather than print its own traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if USE_PDEATHSIG and sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if os.getppid() != parent:  # died before the request took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), name="milp-topo-parent-watch", daemon=True).start()


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_SECONDS)
    os._exit(1)


def run_dask(
    fn: Callable[[T], R],
    todo: Sequence[T],
    scheduler: str | Any,
    stack: contextlib.ExitStack,
    *,
    timeout: float | None = None,
) -> Iterator[R]:
    """Submit ``fn(item)`` for every item to a Dask cluster; yield the results as they finish."""
    from distributed import as_completed

    client = _client(scheduler, stack, timeout)
    futures = client.map(fn, list(todo), pure=False)
    stack.callback(client.cancel, futures)
    return (fut.result() for fut in as_completed(futures))


def dask_executor(
    scheduler: str | Any, stack: contextlib.ExitStack, *, timeout: float | None = None
) -> tuple[cf.Executor, int]:
    """A ``concurrent.futures`` executor on a Dask cluster, and its width (its workers' threads).

    ``timeout``: seconds to reach the scheduler (at most :data:`DASK_CONNECT_SECONDS`).
    """
    client = _client(scheduler, stack, timeout)
    executor = client.get_executor(pure=False)
    workers = client.scheduler_info().get("workers", {})
    return executor, max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()))


def _client(scheduler: str | Any, stack: contextlib.ExitStack, timeout: float | None = None) -> Any:
    try:
        from distributed import Client
    except ImportError:
        raise OptionError("--scheduler", "needs Dask distributed: pip install 'milp_topo[dask]'") from None
    if isinstance(scheduler, Client):
        return scheduler
    seconds = DASK_CONNECT_SECONDS if timeout is None else max(min(DASK_CONNECT_SECONDS, timeout), 0.5)
    probe_scheduler(str(scheduler), seconds)
    try:
        client = Client(scheduler, timeout=f"{seconds}s")
    except Exception as exc:  # noqa: BLE001 - whatever the address does, one line naming it
        raise OptionError("--scheduler", f"cannot reach {scheduler!r}: {_why(exc)}") from None
    stack.callback(client.close)
    return client


def _why(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def probe_scheduler(address: str, seconds: float) -> None:
    """Refuse in one line, within ``seconds``, a TCP address where no Dask scheduler answers.

    A Dask server writes its handshake as soon as it accepts a connection, its
    first 8 bytes the handshake's length: a closed port, silence (an HTTP
    server waits for a request) or bytes that are no such length (an SSH
    banner) are refused here, naming the address and what answered, instead of
    hanging or allocating the "length" the client would read.  Addresses of
    other schemes (``tls://``, ``inproc://``, ...) are left to Dask.
    """
    scheme, sep, rest = address.rpartition("://")
    if sep and scheme != "tcp":
        return
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit():
        raise OptionError("--scheduler", f"expected an address HOST:PORT or tcp://HOST:PORT, got {address!r}")
    host = host.strip("[]")
    try:
        sock = socket.create_connection((host, int(port)), timeout=seconds)
    except TimeoutError:
        raise OptionError("--scheduler", f"cannot reach {address!r}: no answer within {seconds:g} s") from None
    except (OSError, OverflowError, ValueError) as exc:
        raise OptionError("--scheduler", f"cannot reach {address!r}: {getattr(exc, 'strerror', None) or exc}") from None
    head = b""
    with sock:
        sock.settimeout(min(seconds, HANDSHAKE_SECONDS))
        try:
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
        except (TimeoutError, OSError):
            pass
    if not head:
        raise OptionError(
            "--scheduler",
            f"{address!r} accepted the connection but sent no Dask handshake within "
            f"{min(seconds, HANDSHAKE_SECONDS):g} s: not a Dask scheduler",
        )
    if len(head) < 8 or not 0 < int.from_bytes(head, "little") <= _MAX_HANDSHAKE_BYTES:
        raise OptionError("--scheduler", f"{address!r} answered {head!r}, not a Dask scheduler's handshake")


class _NoBar:
    def __enter__(self) -> _NoBar:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def update(self, k: int) -> None:
        pass


def progress_bar(total: int, progress: bool | None, *, skipped: int):
    """A tqdm bar on stderr (by default only on a terminal), or a stand-in that shows nothing."""
    show = sys.stderr.isatty() if progress is None else progress
    if not show or total == 0:
        return _NoBar()
    from tqdm import tqdm

    desc = f"solves ({skipped} done earlier)" if skipped else "solves"
    return tqdm(total=total, desc=desc, unit="solve", smoothing=0.05, dynamic_ncols=True, file=sys.stderr)
