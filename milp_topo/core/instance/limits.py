"""The numeric limits of an instance and the keys of its document (``instance.schema.json``).

Every limit is relative to a double's range or to the memory of the machines this
is built for; each constant says why it has its value.

References
----------
.. [1] ``PROBLEM.md`` section 1 (the instance), section 9 (team and degree limits).
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = [
    "SCHEMA_PATH",
    "SMALLEST_RATE",
    "MAX_RATE_RATIO",
    "MAX_LIMIT",
    "MAX_NODES",
    "TOP_LEVEL_KEYS",
    "REQUIRED_KEYS",
    "FLOW_KEYS",
    "MATRIX_FILES",
    "CSV_BYTES_PER_RATE",
    "NPY_HEADER_BYTES",
]

SCHEMA_PATH = Path(__file__).parents[2] / "schema" / "instance.schema.json"

#: The smallest positive rate accepted, the smallest normal double (``2.2e-308``).
#: Subnormal rates have fewer significant bits than any other rate, so scaling
#: them (see :attr:`~milp_topo.core.instance.instance.Instance.normalized`) would change their value.
SMALLEST_RATE = sys.float_info.min
#: Largest ratio of the largest requirement ``max S`` to the smallest positive
#: rate: ``1 / SMALLEST_RATE`` (``4.5e307``), so that every rate divided by
#: ``max S`` is still a normal double.
MAX_RATE_RATIO = 1.0 / SMALLEST_RATE
#: Largest integer budget or limit, ``2**53``, the last integer every solver's
#: double holds exactly (use ``null`` for "no limit").
MAX_LIMIT = 2**53
#: Largest team accepted.  Every method holds a few ``n x n`` matrices (flows, the
#: symmetric requirement, Gi's distances, ancestor matrices), 200 MB each at
#: ``n = 5000``; past that the 24 GB machines this is built for would not hold them.
MAX_NODES = 5000

#: The keys an instance document may have.
TOP_LEVEL_KEYS = frozenset(
    {
        "$schema",
        "name",
        "description",
        "nodes",
        "edges",
        "root",
        "flows",
        "flow_matrix",
        "budgets",
        "default_budget",
        "generator",
        "known_optimum",
        "max_total_hops",
        "max_degree",
        "default_max_degree",
    }
)
REQUIRED_KEYS = ("nodes", "edges")
#: The keys of one entry of ``flows``.
FLOW_KEYS = frozenset({"source", "target", "rate"})
#: The suffixes a ``flow_matrix`` side file may have.
MATRIX_FILES = (".npy", ".csv")
#: Most bytes a ``.csv`` side file may spend on one rate (with its comma or newline):
#: ``repr`` of any double takes at most 24 characters, so 64 leaves room for spaces.
#: A larger file is refused before it is read (a file of NUL bytes has no newline,
#: and its one "line" would be read into memory whole).
CSV_BYTES_PER_RATE = 64
#: Most bytes of a ``.npy`` side file's header (numpy's own headers take 128 to a few
#: hundred); the data after it is ``n * n`` items of at most 16 bytes.
NPY_HEADER_BYTES = 1 << 16
