"""Will a model fit the time and memory left?  Estimated before it is built.

The method ``milp`` builds a model only when it is estimated to be built within
the time left and to fit the memory allowed: a model that would not fit is never
started, and the best tree so far is returned with the reason.  The estimates
are the formulation's row and nonzero counts (:attr:`.formulations.Formulation.estimate_size`,
computed from the reductions before anything is built) times the rates of the path
the formulation takes (:class:`BuildRates`): its rows straight to HiGHS's matrix
(``direct``, :mod:`.direct`) or through Pyomo (``pyomo``), each measured by
``benchmarks/bench_estimate.py`` (``benchmarks/results/bench_estimate.md``).

On a shared machine the build gets a share of a core: that share is measured
over the method's earlier stages (CPU time over wall time) and scales the rate.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from ...core.contract.result import Deadline
from .formulations import DEFAULT_FORMULATION, FORMULATIONS
from .presolve import Reductions

__all__ = [
    "BuildRates",
    "DIRECT",
    "PYOMO",
    "BUILD_SECONDS_PER_ROW",
    "MEMORY_SHARE",
    "rates_of",
    "build_seconds",
    "GOMORY_HU_SECONDS_PER_CUBE",
    "GOMORY_HU_CHEAP_SECONDS",
    "gomory_hu_seconds",
    "Misfit",
    "estimated_bytes",
    "misfit",
    "available_memory",
]


@dataclass(frozen=True)
class BuildRates:
    """How fast one path builds a model, and how much memory build + compile + HiGHS take.

    Per *estimated* row and nonzero (the formulation's upper estimates, which are what
    is known before building), as measured by ``benchmarks/bench_estimate.py``.

    Attributes
    ----------
    rows_per_cpu_second : float
        Estimated rows built per second of CPU (the slowest measured cell's, so the
        estimate errs long).
    bytes_fixed, bytes_per_nonzero : float
        Peak memory as a fixed part plus a part per estimated nonzero (the largest
        measured, so the estimate errs high).
    """

    rows_per_cpu_second: float
    bytes_fixed: float
    bytes_per_nonzero: float


#: The rows straight to HiGHS's matrix (``anchor``): measured 120 000-129 000 estimated rows
#: per CPU second on uniform, hotspot and mixed traffic at n = 40-200 (239 000 on teams n = 200,
#: whose estimate is loose), peak 70 MB + 145-181 bytes per estimated nonzero
#: (``benchmarks/results/bench_estimate.md``; the Pyomo path's 30 000 rows per second had
#: refused models of 138 000 estimated rows that build in 0.6 s).
DIRECT = BuildRates(rows_per_cpu_second=120_000.0, bytes_fixed=70e6, bytes_per_nonzero=181.0)
#: Pyomo objects, compiled to the standard form (``ancestor``, the search ``lns``): 40 600 at
#: n = 40 and 87 000-91 000 at n = 100 estimated rows per CPU second, 135 MB + 142 bytes per
#: estimated nonzero.
PYOMO = BuildRates(rows_per_cpu_second=40_000.0, bytes_fixed=135e6, bytes_per_nonzero=142.0)
#: The Pyomo rate as seconds per estimated row (the search ``lns`` starts from it and learns its own).
BUILD_SECONDS_PER_ROW = 1.0 / PYOMO.rows_per_cpu_second
#: Without a ``memory_limit``, a model may take this share of the memory available.
MEMORY_SHARE = 0.5
#: A model is built only if its estimated build time is at most this share of the time left.
BUILD_TIME_SHARE = 0.8


#: Seconds of the Gomory-Hu tree per ``n**3`` (``n - 1`` dense maximum flows) on one
#: core: n = 1000 took 96-106 s on an idle 2-core machine (issue 25's measurement);
#: n = 100-500 took 1.7e-7-2.9e-7 s per n^3 on a machine loaded five times over.
GOMORY_HU_SECONDS_PER_CUBE = 1e-7
#: Below this estimate the Gomory-Hu tree is computed first whatever the budgets (its
#: value, row and repaired tree cost next to nothing; about n = 100).
GOMORY_HU_CHEAP_SECONDS = 0.1


def gomory_hu_seconds(n: int) -> float:
    """The estimated seconds of the Gomory-Hu tree of ``n`` nodes."""
    return GOMORY_HU_SECONDS_PER_CUBE * float(n) ** 3


@dataclass(frozen=True)
class Misfit:
    """Why a model will not be built: ``kind`` is ``"time"`` or ``"memory"``; ``estimate`` the numbers, in words too."""

    kind: str
    estimate: dict[str, Any]

    @property
    def reason(self) -> str:
        """One line: the model's size and what it would need against what is left."""
        return str(self.estimate["reason"])


def rates_of(formulation: str) -> BuildRates:
    """The rates of the path ``formulation`` takes: :data:`DIRECT` when it assembles its rows, else :data:`PYOMO`."""
    return DIRECT if FORMULATIONS[formulation].assemble is not None else PYOMO


def estimated_bytes(nonzeros: int, formulation: str = DEFAULT_FORMULATION) -> float:
    """Peak bytes of build + compile + HiGHS for a model with ``nonzeros`` estimated matrix entries."""
    rates = rates_of(formulation)
    return rates.bytes_fixed + rates.bytes_per_nonzero * nonzeros


def build_seconds(rows: int, formulation: str = DEFAULT_FORMULATION, *, cpu_share: float = 1.0) -> float:
    """Wall seconds to build a model of ``rows`` estimated rows with a ``cpu_share`` of a core."""
    return rows / (rates_of(formulation).rows_per_cpu_second * cpu_share)


def misfit(
    red: Reductions, formulation: str, deadline: Deadline, memory_limit: int | None, *, cpu_share: float = 1.0
) -> Misfit | None:
    """``None`` if the model of ``formulation`` on ``red`` fits the time and memory left, else why not."""
    rows, nonzeros = FORMULATIONS[formulation].estimate_size(red)
    estimate: dict[str, Any] = {"estimated_rows": rows, "estimated_nonzeros": nonzeros}
    left = deadline.remaining()
    if left is not None:
        seconds = build_seconds(rows, formulation, cpu_share=cpu_share)
        if seconds > BUILD_TIME_SHARE * left:
            reason = f"the model ({rows} rows) would take about {seconds:.3g} s to build, {left:.3g} s are left"
            return Misfit("time", {**estimate, "estimated_build_seconds": seconds, "reason": reason})
    need = estimated_bytes(nonzeros, formulation)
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
