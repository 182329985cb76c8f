"""The CLI's progress line: one updating line on stderr, and the ``--quiet``/``--verbose`` flags.

Long solves report their stage, best tree and bound through
:mod:`milp_topo.core.contract.progress`; on a terminal, :func:`showing_progress` draws
that state as one line on stderr (with tqdm, text only, refreshed about four
times a second by :func:`milp_topo.core.contract.progress.reporting`'s thread) and clears
it at the end, before the report is printed.  Nothing is drawn when stderr is
not a terminal, with ``--json`` or with ``--quiet``.  ``--verbose`` shows
HiGHS's own log instead, for the methods that declare ``tee`` (on stderr, so
that stdout keeps only the report).
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import math
import os
import sys
from collections.abc import Iterator
from typing import Any, TextIO

from ..core.contract import progress
from ..core.contract.progress import ProgressState
from ..registry import METHODS

__all__ = [
    "add_progress_options",
    "verbose_options",
    "showing_progress",
    "format_state",
    "ProgressLine",
    "progress_label",
]


def add_progress_options(p: argparse.ArgumentParser) -> None:
    """``--quiet`` and ``--verbose``, in one group."""
    g = p.add_argument_group("progress (on a terminal, one updating line on stderr)")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    g.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="show HiGHS's log on stderr instead of the progress line (methods with a log: "
        + ", ".join(m for m, spec in METHODS.items() if "tee" in spec.options)
        + ")",
    )


def verbose_options(args: argparse.Namespace, method: str, options: dict[str, Any]) -> dict[str, Any]:
    """``options`` with ``tee=True`` when ``--verbose`` is given and ``method`` declares ``tee``.

    An explicit ``tee`` in ``options`` is kept; a method without ``tee`` gets
    ``options`` unchanged.
    """
    spec = METHODS.get(method)
    if getattr(args, "verbose", False) and spec is not None and "tee" in spec.options:
        return {"tee": True, **options}
    return options


def progress_label(command: str, instance: Any, options: dict[str, Any]) -> str:
    """The progress line's label: the command and what slows it that the user asked for.

    A second stage (``--fewest-hops``) and the section-9 limits (a team budget,
    degree limits) can make a solve far slower than without them; the line says
    they are in force, so that a long wait is not a silent one.

    Examples
    --------
    >>> from types import SimpleNamespace as S
    >>> progress_label("solve", S(max_total_hops=100, has_degree_limits=False), {"fewest_hops": True})
    'solve (--fewest-hops, team budget 100 hops)'
    >>> progress_label("solve", S(max_total_hops=None, has_degree_limits=True), {})
    'solve (degree limits)'
    >>> progress_label("solve", S(max_total_hops=None, has_degree_limits=False), {})
    'solve'
    """
    applied = []
    if options.get("fewest_hops"):
        applied.append("--fewest-hops")
    if getattr(instance, "max_total_hops", None) is not None:
        applied.append(f"team budget {instance.max_total_hops} hops")
    if getattr(instance, "has_degree_limits", False):
        applied.append("degree limits")
    return f"{command} ({', '.join(applied)})" if applied else command


def _number(x: float) -> str:
    return f"{x:.6g}"


def _seconds(s: float) -> str:
    if s < 60:
        return f"{s:.1f} s"
    minutes, rest = divmod(int(s), 60)
    return f"{minutes} min {rest:02d} s"


def format_state(state: ProgressState, *, label: str = "") -> str:
    """The progress line's text: the elapsed time first (a narrow terminal cuts the end), the note, the stage.

    Examples
    --------
    >>> from milp_topo.core.contract.progress import ProgressState
    >>> format_state(ProgressState("highs", 12.0, 9.0, "root 3/30", 75.2), label="solve")
    'solve 1 min 15 s | root 3/30 | highs | best 12 | bound 9 | gap 25.00%'
    >>> format_state(ProgressState(elapsed=0.3))
    '0.3 s | starting'
    """
    parts = [_seconds(state.elapsed)]  # a clock that moves: the run is alive
    if state.note:  # the outer loop before the stage, which changes faster
        parts.append(state.note)
    parts.append(state.stage or "starting")
    if state.best is not None:
        parts.append(f"best {_number(state.best)}")
    if state.bound is not None:
        parts.append(f"bound {_number(state.bound)}")
    gap = state.gap
    if gap is not None:
        parts.append("gap inf" if math.isinf(gap) else f"gap {100 * gap:.2f}%")
    text = " | ".join(parts)
    return f"{label} {text}" if label else text


class ProgressLine:
    """A :mod:`milp_topo.core.contract.progress` display: one tqdm status line (text only) on ``stream``.

    Parameters
    ----------
    stream : typing.TextIO
        Where to draw (a terminal).
    label : str
        Shown before the state (the command's name).
    """

    def __init__(self, stream: TextIO, *, label: str = "") -> None:
        from tqdm import tqdm

        self.label = label
        self.stream = stream
        # Text only (bar_format "{desc}"); leave=False clears it on close.  ncols=0 and nrows given: the
        # text is trimmed here, since tqdm hides everything on a terminal of unknown size (0 x 0).
        self.bar = tqdm(
            total=None, bar_format="{desc}", file=stream, leave=False, ncols=0, nrows=24, mininterval=0, delay=0
        )

    def width(self) -> int:
        """The terminal's width (80 when unknown), read at every draw so that a resize is followed."""
        try:
            columns = os.get_terminal_size(self.stream.fileno()).columns
        except (AttributeError, ValueError, OSError):
            columns = 0
        return columns if columns > 0 else 80

    def show(self, state: ProgressState) -> None:
        """Redraw the line with ``state``, trimmed to the terminal (one column spare: no wrap)."""
        text = format_state(state, label=self.label)[: max(self.width() - 1, 1)]
        self.bar.set_description_str(text, refresh=True)

    def close(self) -> None:
        """Clear the line."""
        self.bar.close()


def _wanted(args: argparse.Namespace, stream: TextIO) -> bool:
    if getattr(args, "json", False) or getattr(args, "quiet", False):
        return False
    try:
        return stream.isatty()
    except (AttributeError, ValueError, OSError):
        return False


@contextlib.contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """Send file descriptor 1 (HiGHS writes its log there) to stderr for the block.

    So that ``--verbose`` never mixes HiGHS's log into the report or the JSON on stdout.
    """
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = os.dup(1)
        os.dup2(2, 1)
    except (OSError, ValueError, AttributeError):  # no real file descriptors (embedded): leave them be
        yield
        return
    try:
        yield
    finally:
        with contextlib.suppress(Exception):
            ctypes.CDLL(None).fflush(None)  # C's buffered stdout belongs to the log, not the report
        with contextlib.suppress(Exception):
            sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


@contextlib.contextmanager
def showing_progress(
    args: argparse.Namespace, *, label: str = "", log: bool = False, stream: TextIO | None = None
) -> Iterator[None]:
    """Around the long work of a command: the progress line, or HiGHS's log.

    The line is drawn only when ``stream`` (default ``sys.stderr``) is a terminal,
    neither ``--json`` nor ``--quiet`` is given and HiGHS's log is not shown
    (``log``: the two would garble each other); it is cleared on exit, so the
    command's report follows on a clean line.  With ``--verbose`` HiGHS's log is
    sent to stderr, so that stdout keeps only the report (or the JSON); a method
    that prints no log keeps the line.

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments (``json``, ``quiet``, ``verbose`` are read when present).
    label : str
        The command's name, shown at the start of the line.
    log : bool
        Whether HiGHS will print its log (the options carry ``tee=True``).
    stream : typing.TextIO, optional
        Where to draw (default ``sys.stderr``).
    """
    stream = sys.stderr if stream is None else stream
    if log:
        with _stdout_to_stderr() if getattr(args, "verbose", False) else contextlib.nullcontext():
            yield
        return
    if not _wanted(args, stream):
        yield
        return
    with progress.reporting(ProgressLine(stream, label=label)):
        yield
