"""Writing a results file: resuming where a run stopped, and appending whole rows.

- **Whole rows.**  A CSV row is one ``write`` on a file opened for appending, so a
  killed process never leaves part of a row, and the file is ``fsync``-ed at least
  every second and on close; a Parquet file is written to a temporary name,
  ``fsync``-ed and renamed.
- **Resuming.**  :func:`load_for_resume` reads the rows already there (a torn last
  line cut off, an older header rewritten) so that a rerun skips them.

The columns, reading and locking are :mod:`milp_topo.experiments.results`'.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import OptionError
from .results import COLUMNS, ResultsWarning, normalise, parse_line, read_results, results_format, valid_line

__all__ = ["FSYNC_INTERVAL", "Sink", "load_for_resume"]

FSYNC_INTERVAL = 1.0  #: seconds between fsyncs of a CSV results file


def load_for_resume(path: Path) -> pd.DataFrame:
    """The rows already in ``path`` (held under :func:`lock_results`), its torn last line cut off.

    A last CSV line without its end of line is a row whose write was cut short:
    if it does not parse it is removed (with a warning) so that the next row
    starts on a line of its own; if it does, its end of line is added.
    """
    if not path.exists() or path.stat().st_size == 0:
        return normalise(pd.DataFrame(columns=COLUMNS))
    if results_format(path) != "csv":
        return read_results(path)
    _mend_last_line(path)
    frame = read_results(path)
    header = parse_line(path.read_bytes().split(b"\n", 1)[0]) or []
    if header != COLUMNS:
        _rewrite_csv(path, frame)
        added = [c for c in COLUMNS if c not in header]
        warnings.warn(
            f"{path}: rewritten with the current columns (added {', '.join(added) or 'none'}; "
            "the rows are unchanged) so that new rows can be appended",
            ResultsWarning,
            stacklevel=2,
        )
    return frame


def _rewrite_csv(path: Path, frame: pd.DataFrame) -> None:
    """Replace ``path`` by ``frame`` under today's header (temporary file, ``fsync``, rename)."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as fh:
        fh.write(_csv_line(COLUMNS))
        for row in frame[COLUMNS].itertuples(index=False, name=None):
            fh.write(_csv_line([_csv_value(x) for x in row]))
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _mend_last_line(path: Path) -> None:
    data = path.read_bytes()
    if data.endswith(b"\n"):
        return
    start = data.rfind(b"\n") + 1
    header = parse_line(data[: data.find(b"\n")]) if start else None
    if start and header is None:
        return  # not a results file: read_results says so
    with path.open("rb+") as fh:
        if start == 0 or valid_line(data[start:], header):
            fh.seek(0, os.SEEK_END)
            fh.write(b"\r\n")  # a whole row (or the header) that lacks only its end of line
            return
        fh.truncate(start)
    line = data.count(b"\n") + 1
    warnings.warn(f"{path}: line {line} was torn (a write cut off); removed it", ResultsWarning, stacklevel=3)


# --------------------------------------------------------------------- writing
class Sink:
    """Appends rows to a results file as they arrive.

    CSV: each row is one ``os.write`` on a descriptor opened with ``O_APPEND``
    (a killed process leaves whole rows only), ``fsync`` at most every
    :data:`FSYNC_INTERVAL` seconds and on close.  Parquet cannot be appended
    to, so the file is rewritten (temporary name, ``fsync``, rename) at most
    every few seconds and on close; an interrupt loses at most those seconds.
    """

    def __init__(self, path: Path | None, existing: pd.DataFrame):
        self.path = path
        self.kind = None if path is None else results_format(path)
        self.rows: list[dict[str, Any]] = []
        self.existing = existing
        self._last_flush = time.monotonic()
        self._last_sync = time.monotonic()
        self._fd: int | None = None
        if self.kind == "csv":
            assert path is not None
            try:
                self._fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OptionError("--out", f"cannot write {path}: {exc.strerror or exc}") from None
            if os.fstat(self._fd).st_size == 0:
                self._append(_csv_line(COLUMNS))

    def _append(self, data: bytes) -> None:
        assert self._fd is not None
        view = memoryview(data)
        start = os.lseek(self._fd, 0, os.SEEK_END)
        try:
            while view:  # a regular file takes it in one write, short of a full disk
                view = view[os.write(self._fd, view) :]
        except OSError:
            with contextlib.suppress(OSError):  # a full disk: no half row left behind
                os.ftruncate(self._fd, start)
            raise

    def add(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        now = time.monotonic()
        if self.kind == "csv":
            self._append(_csv_line([_csv_value(row[c]) for c in COLUMNS]))
            if now - self._last_sync > FSYNC_INTERVAL:
                os.fsync(self._fd)
                self._last_sync = now
        elif self.kind == "parquet" and now - self._last_flush > 5.0:
            self._write_parquet()

    def _write_parquet(self) -> None:
        assert self.path is not None
        tmp = self.path.with_name(self.path.name + ".tmp")
        self.frame().to_parquet(tmp, index=False)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, self.path)
        self._last_flush = time.monotonic()

    def frame(self) -> pd.DataFrame:
        new = normalise(pd.DataFrame(self.rows, columns=COLUMNS)) if self.rows else None
        if new is None:
            return self.existing
        return new if self.existing.empty else pd.concat([self.existing, new], ignore_index=True)

    def close(self) -> None:
        if self._fd is not None:
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = None
        elif self.kind == "parquet" and self.rows:
            self._write_parquet()


def _csv_line(values: list[Any]) -> bytes:
    buf = io.StringIO()
    csv.writer(buf).writerow(values)
    return buf.getvalue().encode("utf-8")


def _csv_value(x: Any) -> Any:
    if isinstance(x, np.generic):  # numpy scalars: their repr is not a number
        x = x.item()
    if x is None or x is pd.NA:
        return ""
    if isinstance(x, float):
        return repr(x)  # round-trips exactly; 'inf' for unlimited budgets
    return x
