"""Dense flow side files: a ``flow_matrix`` given inline or as a ``.npy``/``.csv`` file.

A side file is read without one Python object per rate: ``.npy`` memory-mapped
(no pickles; its header is checked first), ``.csv`` by numpy's reader.

References
----------
.. [1] ``instance.schema.json``, field ``flow_matrix``.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import InstanceError
from .checks import show
from .files import check_regular_file
from .flow_values import array_from_ndarray, array_from_rows, check_flow_values
from .limits import CSV_BYTES_PER_RATE, MATRIX_FILES, NPY_HEADER_BYTES

__all__ = ["flow_matrix_field", "read_matrix_file"]


def flow_matrix_field(raw: Any, n: int, source: str, base_dir: Path) -> np.ndarray:
    """The document's ``flow_matrix``: rows in node order, or the name of a ``.npy``/``.csv`` side file."""
    where = "flow_matrix"
    if isinstance(raw, str):
        if not raw.strip():
            raise InstanceError(source, where, f"expected a .npy or .csv file name, got {show(raw)}")
        a, note = read_matrix_file(base_dir / raw, n, source), f" (in {raw})"
    elif isinstance(raw, list):
        a, note = array_from_rows(raw, n, source, where), ""
    else:
        raise InstanceError(source, where, f"expected {n} rows of {n} rates, or a .npy/.csv file name, got {show(raw)}")

    def name(i: int, j: int) -> str:
        return f"{where}[{i}][{j}]{note}"

    diagonal = np.flatnonzero(np.diagonal(a))
    if len(diagonal):
        i = int(diagonal[0])
        raise InstanceError(source, name(i, i), f"flow from a node to itself must be 0, got {show(a[i, i])}")
    return check_flow_values(a, source, name)


def read_matrix_file(path: Path, n: int, source: str) -> np.ndarray:
    """A side file's ``n x n`` matrix; ``.npy`` without pickles, ``.csv`` of plain numbers, no header.

    The file's size is checked first (at most what an ``n x n`` matrix takes:
    :data:`~milp_topo.core.instance.limits.CSV_BYTES_PER_RATE` per rate in a ``.csv``, 16 bytes
    an item and a :data:`~milp_topo.core.instance.limits.NPY_HEADER_BYTES` header in a
    ``.npy``), then the ``.npy`` header (memory-mapped), so a file whose size, shape
    or dtype is wrong is refused before any data is loaded.
    """
    where = "flow_matrix"
    suffix = path.suffix.lower()
    if suffix not in MATRIX_FILES:
        raise InstanceError(source, where, f"side file must end in .npy or .csv, got {show(str(path))}")
    check_regular_file(path, source, where, "flow matrix file")
    _check_size(path, n, source, where)
    try:
        if suffix == ".npy":
            with open(path, "rb") as fh:
                if fh.read(6) != b"\x93NUMPY":
                    raise ValueError("not a .npy file (no numpy header)")
            mapped = np.load(path, mmap_mode="r", allow_pickle=False)
            if not isinstance(mapped, np.ndarray):
                raise ValueError("not a single array")
            try:
                return array_from_ndarray(mapped, n, source, f"{where} (in {path.name})")
            finally:
                del mapped
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data": reported below
            a = np.loadtxt(path, delimiter=",", dtype=np.float64, ndmin=2, max_rows=n + 1, encoding="utf-8")
    except InstanceError:
        raise
    except (OSError, ValueError, UnicodeDecodeError, EOFError) as exc:
        problem = getattr(exc, "strerror", None) or (str(exc).splitlines() or [type(exc).__name__])[0]
        problem = problem.split("; use `usecols`")[0]
        raise InstanceError(source, where, f"cannot read {path.name}: {problem}") from None
    if a.size == 0:
        raise InstanceError(source, where, f"expected a {n} x {n} matrix in {path.name}, got an empty file")
    if a.shape != (n, n):
        raise InstanceError(
            source,
            where,
            f"expected a {n} x {n} matrix in {path.name}, got {a.shape[0]}"
            f"{'+' if a.shape[0] > n else ''} rows of {a.shape[1]}",
        )
    return a


def _check_size(path: Path, n: int, source: str, where: str) -> None:
    """Refuse a side file larger than any ``n x n`` matrix of rates in its format, before reading it."""
    if path.suffix.lower() == ".npy":
        limit = NPY_HEADER_BYTES + 16 * n * n
    else:
        limit = CSV_BYTES_PER_RATE * n * n + 4096  # and a few blank lines or a BOM
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise InstanceError(source, where, f"cannot read {path.name}: {exc.strerror or exc}") from None
    if size > limit:
        raise InstanceError(
            source,
            where,
            f"cannot read {path.name}: {size} bytes is more than a {n} x {n} matrix of rates takes "
            f"(at most {limit} bytes in a {path.suffix.lower()} file)",
        )
