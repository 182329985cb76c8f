"""Results files of :mod:`milp_topo.experiments.run`: the columns, reading, locking.

A results file is a CSV or Parquet table, one row per solve (:data:`COLUMNS`),
one row per key (:data:`KEY_COLUMNS`).  What this module guarantees:

- **One writer.**  :func:`lock_results` takes an exclusive ``flock`` on a sidecar
  ``OUT.lock`` for the whole run; a second writer is refused at once
  (:class:`ResultsLocked`, a one-line :class:`~milp_topo.errors.OptionError`) or
  waits its turn (``wait=True``).
- **Whole rows** are written by :mod:`milp_topo.experiments.writing` (appends,
  ``fsync``, resuming).
- **Damage is reported, not fatal.**  A CSV line that does not parse into a valid
  row (torn, corrupted, merged) is named by its line number in a
  :class:`ResultsWarning` and skipped; a torn last line is cut off before a
  resumed run appends.  Rows with the same key (from two runs of an older version
  on one file, or from overlapping files) are dropped but the first, with a warning.
- **The format is checked before any solve**: a ``.parquet`` file without pyarrow
  is refused at once (:func:`check_output`).
"""

from __future__ import annotations

import contextlib
import csv
import os
import re
import sys
import warnings
from collections.abc import Iterable, Iterator
from enum import StrEnum
from pathlib import Path
from typing import TextIO

import numpy as np
import pandas as pd

from ..core.contract.result import Status, Termination
from ..errors import InstanceError, OptionError

__all__ = [
    "COLUMNS",
    "KEY_COLUMNS",
    "REFERENCE_METHODS",
    "ResultsLocked",
    "ResultsWarning",
    "RowKind",
    "check_output",
    "lock_results",
    "read_results",
    "warnings_to_stderr",
]

#: The columns of a results file, in order.
COLUMNS = [
    "n",
    "h_max",
    "instance_seed",
    "root",
    "method",
    "status",
    "objective",
    "initial_objective",
    "lower_bound",
    "gap",
    "moved_nodes",
    "total_hops",
    "seconds",
    # Extras: how the row was made, so one file can hold several experiments.
    "root_rule",
    "roots",
    "draw",
    "budget_model",
    "tree_feasible",
    "time_limit",
    "termination",
    "traffic",
    "kind",
]
#: Columns a results file written before they existed may lack, with the value they mean
#: (``kind`` is derived from the method, see :func:`normalise`).
LATER_COLUMNS = {"termination": "", "traffic": "uniform"}


class RowKind(StrEnum):
    """What a row is: a solve (with a :class:`~milp_topo.core.contract.result.Status` and
    :class:`~milp_topo.core.contract.result.Termination`), or a reference row of a
    pseudo-method (``initial``: the initial tree evaluated; ``gomory-hu``: the
    unconstrained optimum, a lower bound) whose ``status`` and ``termination`` are empty.
    """

    SOLVE = "solve"
    REFERENCE = "reference"


# The pseudo-methods: their rows are references, not solves.
REFERENCE_METHODS = ("initial", "gomory-hu")
#: One row per key, so a rerun skips the keys already in the file.
KEY_COLUMNS = [
    "n",
    "h_max",
    "budget_model",
    "traffic",
    "instance_seed",
    "root_rule",
    "roots",
    "root",
    "method",
]

_INT_COLUMNS = ("n", "instance_seed", "root", "moved_nodes", "total_hops")
_FLOAT_COLUMNS = ("h_max", "objective", "initial_objective", "lower_bound", "gap", "seconds", "time_limit")
_NAME_COLUMNS = ("method", "root_rule", "budget_model", "traffic")
# Columns that may be empty (a reference row has no status nor termination; old files lack kind).
_OPTIONAL_NAME_COLUMNS = ("status", "termination", "kind")
_NAME = re.compile(r"[A-Za-z0-9_.+-]+")
# How many bad line numbers a warning lists before "and k more".
_LIST_LINES = 10


class ResultsWarning(UserWarning):
    """A results file had damaged lines or duplicate keys; they were skipped."""


class ResultsLocked(OptionError):
    """Another process is writing the results file."""

    def __init__(self, path: Path, holder: str):
        super().__init__(
            "--out",
            f"{path} is being written by another `milp-topo experiment` ({holder}); "
            "wait for it, pass --wait to run after it, or use another file",
        )


def results_format(path: Path) -> str:
    """``csv`` or ``parquet``, from the file name."""
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return "csv"
    if suffix in (".parquet", ".pq"):
        return "parquet"
    raise InstanceError(str(path), "--out", "results file must end in .csv or .parquet")


def _require_parquet(path: Path, option: str) -> None:
    """Parquet needs pyarrow (or fastparquet); say so before any work is done."""
    for engine in ("pyarrow", "fastparquet"):
        try:
            __import__(engine)
            return
        except ImportError:
            continue
    raise OptionError(option, f"{path}: Parquet needs pyarrow (pip install pyarrow); or use a .csv file")


def check_output(path: Path) -> str:
    """Check, before any solve, that ``path`` can take results; returns its format.

    Raises
    ------
    InstanceError
        If the name ends in neither ``.csv`` nor ``.parquet``.
    OptionError
        If Parquet cannot be written here (no pyarrow), ``path`` is a folder, or
        its folder cannot be created.
    """
    kind = results_format(path)
    if kind == "parquet":
        _require_parquet(path, "--out")
    if path.is_dir():
        raise OptionError("--out", f"{path} is a folder, not a results file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError("--out", f"cannot create the folder of {path}: {exc.strerror or exc}") from None
    return kind


# --------------------------------------------------------------------- locking
@contextlib.contextmanager
def lock_results(path: Path, *, wait: bool = False) -> Iterator[None]:
    """Hold an exclusive lock on results file ``path`` (a sidecar ``path.lock``).

    ``wait=False`` refuses at once with :class:`ResultsLocked` when another
    process holds it; ``wait=True`` blocks until it is free.  The lock file holds
    the owner's pid (for the message) and is removed on release.  The kernel
    drops the lock when its holder dies, however it dies.  Without ``fcntl`` (not
    POSIX) nothing is locked.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover  (Windows)
        yield
        return
    lock_path = path.with_name(path.name + ".lock")
    while True:
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise OptionError("--out", f"cannot create the lock file {lock_path}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
            os.close(fd)
            raise ResultsLocked(path, f"pid {holder}" if holder.isdigit() else "another process") from None
        # The previous holder removes the file on release: a lock taken on the
        # removed file guards nothing, so take it again on the file now there.
        try:
            current = os.stat(lock_path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            current = False
        if current:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock_path)
        os.close(fd)


# --------------------------------------------------------------------- reading
def read_results(path: str | Path | Iterable[str | Path]) -> pd.DataFrame:
    """Read one or several results files (CSV or Parquet) into one tidy frame.

    Damaged CSV lines are skipped with a :class:`ResultsWarning` naming their
    line numbers; rows repeating a key are dropped but the first, with a
    warning.

    Raises
    ------
    InstanceError
        If a file is missing, has another extension, or lacks a column of
        :data:`COLUMNS`.
    OptionError
        If a Parquet file cannot be read (no pyarrow).
    """
    paths = [path] if isinstance(path, str | Path) else list(path)
    frames = []
    for p in map(Path, paths):
        if not p.exists():
            raise InstanceError(str(p), "RESULTS", "no such file")
        frames.append(_read_one(p))
    frame = normalise(pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=COLUMNS))
    return _drop_duplicate_keys(frame, ", ".join(map(str, paths)))


def _read_one(path: Path) -> pd.DataFrame:
    if results_format(path) == "parquet":
        _require_parquet(path, "RESULTS")
        try:
            frame = pd.read_parquet(path)
        except Exception as exc:  # pyarrow's errors have no common base worth naming
            raise InstanceError(str(path), "RESULTS", f"not a readable Parquet file ({exc})") from None
        _check_columns(path, list(frame.columns))
        return frame.reindex(columns=COLUMNS)
    frame, bad = _read_csv(path)
    if bad:
        warnings.warn(_bad_lines_message(path, bad), ResultsWarning, stacklevel=3)
    return frame


def _check_columns(path: Path, columns: list[str]) -> None:
    missing = [c for c in COLUMNS if c not in columns and c not in LATER_COLUMNS and c != "kind"]
    if missing:
        raise InstanceError(
            str(path), "columns", f"not a results file of `milp-topo experiment` (missing {', '.join(missing)})"
        )


def _read_csv(path: Path) -> tuple[pd.DataFrame, list[tuple[int, str]]]:
    """The valid rows of a CSV results file, and the ``(line number, why)`` of the others.

    Each line is parsed on its own (no row of ours spans lines), so damage stays
    on its line: a stray quote cannot swallow the rest of the file.
    """
    data = path.read_bytes()
    lines = data.split(b"\n")
    unterminated = lines.pop() if lines else b""
    if not lines and not unterminated:
        return pd.DataFrame(columns=COLUMNS), []
    if not lines:  # a header without its end of line
        lines, unterminated = [unterminated], b""
    header = parse_line(lines[0])
    if header is None:
        raise InstanceError(str(path), "columns", "not a results file of `milp-topo experiment` (unreadable header)")
    _check_columns(path, header)
    records: list[list[str]] = []
    numbers: list[int] = []
    bad: list[tuple[int, str]] = []
    body = list(enumerate(lines[1:], start=2))
    torn = None
    if unterminated.strip():
        torn = len(lines) + 1
        body.append((torn, unterminated))
    for number, line in body:
        if not line.strip():
            continue
        fields = parse_line(line)
        if fields is None or len(fields) != len(header):
            bad.append((number, "torn" if number == torn else "unreadable"))
            continue
        records.append(fields)
        numbers.append(number)
    frame = pd.DataFrame(records, columns=header, dtype=object)
    invalid = _invalid_rows(frame)
    bad += [(numbers[i], "torn" if numbers[i] == torn else "bad value") for i in np.flatnonzero(invalid)]
    bad.sort()
    frame = frame[~invalid].reset_index(drop=True)
    return frame.reindex(columns=[c for c in COLUMNS if c in frame.columns]), bad


def valid_line(line: bytes, header: list[str]) -> bool:
    fields = parse_line(line)
    if fields is None or len(fields) != len(header):
        return False
    return not _invalid_rows(pd.DataFrame([fields], columns=header, dtype=object)).any()


def parse_line(line: bytes) -> list[str] | None:
    try:
        text = line.decode("utf-8").rstrip("\r")
        rows = list(csv.reader([text], strict=True))
    except (UnicodeDecodeError, csv.Error):
        return None
    return rows[0] if len(rows) == 1 else None


def _invalid_rows(frame: pd.DataFrame) -> np.ndarray:
    """Which rows (all strings) hold a value that no writer of ours produces."""
    ok = np.ones(len(frame), dtype=bool)
    for c in _INT_COLUMNS:
        ok &= _numeric_ok(frame[c], integral=True, empty=False)
    for c in ("roots", "draw"):
        ok &= _numeric_ok(frame[c], integral=True, empty=True)
    for c in _FLOAT_COLUMNS:
        ok &= _numeric_ok(frame[c], integral=False, empty=c != "h_max")
    names = [c for c in _NAME_COLUMNS if c in frame.columns]
    for c in names:
        ok &= frame[c].astype(str).map(lambda s: _NAME.fullmatch(s) is not None).to_numpy(dtype=bool)
    for c in (c for c in _OPTIONAL_NAME_COLUMNS if c in frame.columns):
        ok &= frame[c].astype(str).map(lambda s: s == "" or _NAME.fullmatch(s) is not None).to_numpy(bool)
    if "kind" in frame.columns:
        ok &= frame["kind"].astype(str).isin(["", *RowKind]).to_numpy(bool)
    ok &= frame["tree_feasible"].astype(str).str.lower().isin(["true", "false"]).to_numpy()
    return ~ok


def _numeric_ok(column: pd.Series, *, integral: bool, empty: bool) -> np.ndarray:
    text = column.astype(str).str.strip()
    blank = (text == "").to_numpy()
    x = pd.to_numeric(text.where(~blank, "0"), errors="coerce").to_numpy(dtype=float)
    if integral:
        good = np.isfinite(x) & (x == np.floor(np.where(np.isfinite(x), x, 0)))
    else:
        good = ~np.isnan(x) | (text.str.lower() == "nan").to_numpy()
    return (good & ~blank) | (blank & empty)


def _bad_lines_message(path: Path, bad: list[tuple[int, str]]) -> str:
    shown = ", ".join(f"{n} ({why})" for n, why in bad[:_LIST_LINES])
    more = f" and {len(bad) - _LIST_LINES} more" if len(bad) > _LIST_LINES else ""
    return f"{path}: skipped {len(bad)} damaged line(s): line {shown}{more}"


def normalise(frame: pd.DataFrame) -> pd.DataFrame:
    """One dtype per column, whatever file format or worker produced the rows.

    Columns added later (:data:`LATER_COLUMNS`) get the value they stand for in
    older files.  Rows written before ``status`` and ``termination`` were split
    (status ``time_limit``) are read as status ``feasible``, termination
    ``time_limit``.  ``kind`` follows from the method (:class:`RowKind`): a
    reference row's status and termination are empty, whatever an older file
    held there (status ``bound`` for ``gomory-hu``).
    """
    frame = frame.reindex(columns=COLUMNS).copy()
    for c, default in LATER_COLUMNS.items():
        frame[c] = frame[c].astype(object).where(frame[c].notna() & (frame[c].astype(str) != ""), default)
    old = frame["status"].astype(str) == "time_limit"
    frame.loc[old, "termination"] = Termination.TIME_LIMIT.value
    frame.loc[old, "status"] = Status.FEASIBLE.value
    # Reference rows (written before ``kind`` existed with status "bound", or the
    # initial tree's with a status) carry neither a status nor a termination.
    reference = frame["method"].astype(str).isin(REFERENCE_METHODS)
    frame["kind"] = np.where(reference, RowKind.REFERENCE.value, RowKind.SOLVE.value)
    frame.loc[reference, ["status", "termination"]] = ""
    frame["status"] = frame["status"].fillna("")
    frame["termination"] = frame["termination"].astype(str)
    for c in _INT_COLUMNS:
        frame[c] = pd.to_numeric(frame[c]).astype("int64")
    for c in _FLOAT_COLUMNS:
        frame[c] = pd.to_numeric(frame[c], errors="coerce").astype("float64")
    frame["draw"] = pd.to_numeric(frame["draw"], errors="coerce").astype("Int64")
    # -1: no root draws (each instance's own root); an integer key column, unlike NaN.
    frame["roots"] = pd.to_numeric(frame["roots"], errors="coerce").fillna(-1).astype("int64")
    for c in ("method", "status", "root_rule", "budget_model", "traffic", "kind"):
        frame[c] = frame[c].astype(str)
    frame["tree_feasible"] = (
        frame["tree_feasible"]
        .map(lambda x: x if isinstance(x, bool | np.bool_) else str(x).strip().lower() == "true")
        .astype(bool)
    )
    return frame


def _drop_duplicate_keys(frame: pd.DataFrame, source: str) -> pd.DataFrame:
    """Keep the first row of each key; warn with how many were dropped and whether they differed."""
    dup = frame.duplicated(KEY_COLUMNS, keep="first")
    if not dup.any():
        return frame
    keys = frame.loc[dup, KEY_COLUMNS].drop_duplicates()
    results = [c for c in COLUMNS if c not in KEY_COLUMNS and c != "seconds"]
    variants = frame[frame.duplicated(KEY_COLUMNS, keep=False)].drop_duplicates([*KEY_COLUMNS, *results])
    differing = int((variants.groupby(KEY_COLUMNS, dropna=False).size() > 1).sum())
    note = f"; {differing} of those keys have differing results" if differing else " (identical results)"
    warnings.warn(
        f"{source}: dropped {int(dup.sum())} row(s) repeating the key of {len(keys)} earlier row(s), "
        f"kept the first of each{note}; were two runs writing one file?",
        ResultsWarning,
        stacklevel=3,
    )
    return frame[~dup].reset_index(drop=True)


def keys_of(frame: pd.DataFrame) -> set[tuple]:
    """The set of row keys (:data:`KEY_COLUMNS`) in a results frame."""
    return set(frame[KEY_COLUMNS].itertuples(index=False, name=None))


# ----------------------------------------------------------------- for the CLI
@contextlib.contextmanager
def warnings_to_stderr(stream: TextIO | None = None) -> Iterator[None]:
    """Show every :class:`ResultsWarning` as one ``milp-topo: warning: ...`` line, as it happens."""
    with warnings.catch_warnings():
        warnings.simplefilter("always", ResultsWarning)
        previous = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, ResultsWarning):
                print(f"milp-topo: warning: {message}", file=stream or sys.stderr, flush=True)
            else:
                previous(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield
