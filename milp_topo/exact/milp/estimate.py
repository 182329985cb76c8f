"""Will a model fit the time and memory left?  Estimated before it is built.

The method ``milp`` builds a model only when it is estimated to be built within
the time left and to fit the memory allowed: a model that would not fit is never
started, and the best tree so far is returned with the reason.  The estimates
are the formulation's row and nonzero counts (:attr:`.formulations.Formulation.estimate_size`,
computed from the reductions before anything is built) times rates measured by
``benchmarks/bench_milp.py --fit`` (numbers in ``models/milp_formulations.md``).

On a shared machine the build gets a share of a core: that share is measured
over the method's earlier stages (CPU time over wall time) and scales the rate.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from ...core.contract.result import Deadline
from .formulations import FORMULATIONS
from .presolve import Reductions

__all__ = [
    "BUILD_ROWS_PER_CPU_SECOND",
    "BUILD_SECONDS_PER_ROW",
    "BYTES_FIXED",
    "BYTES_PER_NONZERO",
    "MEMORY_SHARE",
    "Misfit",
    "estimated_bytes",
    "misfit",
    "available_memory",
]

#: Rows the Pyomo build makes per second of CPU (anchor, paper instances, h_max 10),
#: used to decide whether a model can be built in the time left at all (:func:`misfit`)
#: and as the method ``lns``'s first guess of its build speed.
BUILD_ROWS_PER_CPU_SECOND = 30_000.0
#: The same rate as seconds per row (the search ``lns`` starts from it and learns its own).
BUILD_SECONDS_PER_ROW = 1.0 / BUILD_ROWS_PER_CPU_SECOND
#: Peak memory of build + compile + HiGHS, fitted as a fixed part plus a part per
#: nonzero (the formulations estimate their nonzeros, :mod:`.formulations`).
BYTES_FIXED = 25e6
BYTES_PER_NONZERO = 650.0
#: Without a ``memory_limit``, a model may take this share of the memory available.
MEMORY_SHARE = 0.5
#: A model is built only if its estimated build time is at most this share of the time left.
BUILD_TIME_SHARE = 0.8


@dataclass(frozen=True)
class Misfit:
    """Why a model will not be built: ``kind`` is ``"time"`` or ``"memory"``; ``estimate`` the numbers, in words too."""

    kind: str
    estimate: dict[str, Any]

    @property
    def reason(self) -> str:
        """The model's size and what it would need against what is left, in one line."""
        return str(self.estimate["reason"])


def estimated_bytes(nonzeros: int) -> float:
    """Peak bytes of build + compile + HiGHS for a model with ``nonzeros`` matrix entries."""
    return BYTES_FIXED + BYTES_PER_NONZERO * nonzeros


def misfit(
    red: Reductions, formulation: str, deadline: Deadline, memory_limit: int | None, *, cpu_share: float = 1.0
) -> Misfit | None:
    """``None`` if the model of ``formulation`` on ``red`` fits the time and memory left, else why not."""
    rows, nonzeros = FORMULATIONS[formulation].estimate_size(red)
    estimate: dict[str, Any] = {"estimated_rows": rows, "estimated_nonzeros": nonzeros}
    left = deadline.remaining()
    if left is not None:
        seconds = rows / (BUILD_ROWS_PER_CPU_SECOND * cpu_share)
        if seconds > BUILD_TIME_SHARE * left:
            reason = f"the model ({rows} rows) would take about {seconds:.3g} s to build, {left:.3g} s are left"
            return Misfit("time", {**estimate, "estimated_build_seconds": seconds, "reason": reason})
    need = estimated_bytes(nonzeros)
    allowed = float(memory_limit) if memory_limit is not None else MEMORY_SHARE * available_memory()
    if need > allowed:
        reason = f"the model ({rows} rows) would need about {need / 1e9:.3g} GB, {allowed / 1e9:.3g} GB are allowed"
        return Misfit("memory", {**estimate, "estimated_bytes": need, "allowed_bytes": allowed, "reason": reason})
    return None


def available_memory() -> float:
    """Bytes of memory available now (Linux ``MemAvailable``; else the physical memory)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return float("inf")
