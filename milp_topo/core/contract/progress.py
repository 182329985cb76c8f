"""Progress of long work: a process-wide, thread-safe reporter that does nothing by default.

Solvers call :func:`update` at their stage boundaries (``"presolve"``, ``"highs"``,
an LNS round, a Pareto point, ...) with the best tree's cost and the best bound
found so far, in the user's units.  Nothing is drawn unless a caller installs a
display with :func:`reporting` (the CLI does, on a terminal): without one,
:func:`update` returns at once, and with one it only writes a few attributes
under a lock.  :func:`update` never prints and never raises, so a solver can call
it anywhere.

The display is called from a background thread, about four times a second, with
a frozen :class:`ProgressState`; it draws, the solver never waits for it.

Examples
--------
>>> from milp_topo.core.contract import progress
>>> progress.update("presolve", best=12.0)  # no display: a no-op
>>> progress.snapshot() is None
True
>>> seen = []
>>> with progress.reporting(seen.append, interval=None):
...     progress.update("highs", best=12.0, bound=9.0, note="root 3/30")
...     state = progress.snapshot()
>>> state.stage, state.best, state.bound, state.gap, state.note
('highs', 12.0, 9.0, 0.25, 'root 3/30')
>>> seen[-1].stage  # the display got the final state on exit
'highs'
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Protocol

from .result import relative_gap

__all__ = ["ProgressState", "Display", "update", "reset", "snapshot", "reporting", "active"]


@dataclass(frozen=True)
class ProgressState:
    """What long work has reached: the stage, the best tree, the bound and the time.

    Attributes
    ----------
    stage : str or None
        The stage running (``"presolve"``, ``"highs"``, ``"lns round 4"``, ...).
    best : float or None
        The least cost of a feasible tree found so far, in the user's units
        (``None``: none yet).
    bound : float or None
        The best proven lower bound so far, in the user's units (``None``: none yet).
    note : str or None
        Where the work is in a larger loop (``"root 3/30"``, ``"point 2/5"``, the
        method being certified, ...).
    elapsed : float
        Seconds since :func:`reporting` started.
    """

    stage: str | None = None
    best: float | None = None
    bound: float | None = None
    note: str | None = None
    elapsed: float = 0.0

    @property
    def gap(self) -> float | None:
        """Relative gap ``(best - bound) / |best|``, unit-free (``None`` without both).

        Computed by :func:`milp_topo.core.contract.result.relative_gap`, as a
        :class:`~milp_topo.core.contract.solution.Solution`'s gap is (0 when both are 0,
        never negative).
        """
        if self.best is None or self.bound is None:
            return None
        return relative_gap(self.best, self.bound)


class Display(Protocol):
    """Anything with ``show(state)``; ``close()`` is called once at the end when present."""

    def show(self, state: ProgressState) -> None:
        """Draw ``state``."""


class _Reporter:
    """The process-wide state one :func:`reporting` context writes into."""

    def __init__(self, show: Callable[[ProgressState], None], close: Callable[[], None] | None) -> None:
        self.lock = threading.Lock()
        self.show = show
        self.close = close
        self.start = time.monotonic()
        self.stage: str | None = None
        self.best: float | None = None
        self.bound: float | None = None
        self.note: str | None = None
        self.broken = False

    def state(self) -> ProgressState:
        with self.lock:
            return ProgressState(self.stage, self.best, self.bound, self.note, time.monotonic() - self.start)

    def draw(self) -> None:
        if self.broken:
            return
        try:
            self.show(self.state())
        except Exception:  # a display that fails must never stop the solve: stop drawing instead
            self.broken = True


_active: _Reporter | None = None
_install_lock = threading.Lock()


def _number(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        return None
    return number if not math.isnan(number) else None


def update(
    stage: str | None = None,
    *,
    best: float | None = None,
    bound: float | None = None,
    note: str | None = None,
) -> None:
    """Record progress; a no-op unless a display is installed (:func:`reporting`).

    ``stage``, ``bound`` and ``note`` replace the value shown; ``best`` is kept as
    the least reported since :func:`reporting` or :func:`reset` (every ``best``
    is a feasible tree's cost, so the least is the incumbent, even when a loop
    over roots reports each root's own trees).  ``None`` keeps the previous value
    (``note=""`` clears the note).  Never prints, never raises.

    Parameters
    ----------
    stage : str, optional
        The stage now running.
    best : float, optional
        The cost of a feasible tree found, in the user's units.
    bound : float, optional
        The best proven lower bound so far, in the user's units.
    note : str, optional
        Where the work is in a larger loop (``"root 3/30"``).
    """
    reporter = _active
    if reporter is None:
        return
    try:
        with reporter.lock:
            if stage is not None:
                reporter.stage = str(stage)
            number = None if best is None else _number(best)
            if number is not None and (reporter.best is None or number < reporter.best):
                reporter.best = number
            if bound is not None:
                reporter.bound = _number(bound)
            if note is not None:
                reporter.note = str(note) or None
    except Exception:  # progress is advice: never let it break the caller
        return


def reset(*, note: str | None = None) -> None:
    """Forget the best tree and the bound, for a new problem in a loop (a new Pareto point).

    Parameters
    ----------
    note : str, optional
        The new note (``"point 2/5"``); ``None`` keeps the previous one.
    """
    reporter = _active
    if reporter is None:
        return
    with reporter.lock:
        reporter.best = None
        reporter.bound = None
        if note is not None:
            reporter.note = str(note) or None


def snapshot() -> ProgressState | None:
    """The current state, or ``None`` when no display is installed."""
    reporter = _active
    return None if reporter is None else reporter.state()


def active() -> bool:
    """Whether a display is installed (so that a caller may skip costly progress figures)."""
    return _active is not None


@contextlib.contextmanager
def reporting(display: Display | Callable[[ProgressState], None], *, interval: float | None = 0.25) -> Iterator[None]:
    """Install ``display`` for the duration of the block.

    A background thread calls the display every ``interval`` seconds with a
    :class:`ProgressState`; on exit it is called once more with the final state,
    then its ``close()`` (when it has one).  A display that raises is no longer
    called; the work goes on.  The previous display (if any) is put back on exit.

    Parameters
    ----------
    display : callable or Display
        What draws the state: a function of it, or any object with ``show(state)``.
    interval : float or None, optional
        Seconds between draws (default 0.25, about 4 Hz); ``None`` draws only at the
        end (for tests).

    Yields
    ------
    None
    """
    global _active
    show = display if callable(display) else display.show
    close = getattr(display, "close", None)
    reporter = _Reporter(show, close if callable(close) else None)
    stop = threading.Event()
    with _install_lock:
        previous, _active = _active, reporter

    def refresh() -> None:
        while not stop.wait(interval):
            reporter.draw()

    thread = None
    if interval is not None:
        thread = threading.Thread(target=refresh, name="milp-topo-progress", daemon=True)
        thread.start()
    try:
        yield
    finally:
        stop.set()
        if thread is not None:
            thread.join()
        reporter.draw()
        with _install_lock:
            _active = previous
        if reporter.close is not None:
            with contextlib.suppress(Exception):
                reporter.close()
