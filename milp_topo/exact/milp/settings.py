"""The settings of one MILP solve, checked once and passed whole.

:class:`MilpSettings` holds every option of the method ``milp`` that reaches a
model or HiGHS: the formulation, HiGHS's threads, log, options and seed, the
memory allowance, the caller's cutoff, and the switches of the policy (presolve,
Gomory-Hu row, shortcut, pruning, start, fewest hops).  The method
(:func:`~milp_topo.exact.milp.method.solve_milp`) makes one at its door
(:meth:`MilpSettings.checked`), and the direct path, the Pyomo path, the
large-neighbourhood search's sub-models and the fewest-hops stage all take it
whole, as Pyomo appsi's solvers keep one config object: no stage receives a
dozen loose arguments or drops one on the way.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from ...errors import OptionError
from .formulations import DEFAULT_FORMULATION, FORMULATIONS

__all__ = ["MilpSettings", "START_CHOICES", "available_cores"]

#: The named MIP starts (``start`` may also be a parent array).
START_CHOICES = ("initial", "heuristic")


def available_cores() -> int:
    """The cores this process may run on (its affinity mask where the system has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class MilpSettings:
    """Every option of one MILP solve (the method ``milp``'s declared options, checked).

    Attributes
    ----------
    formulation : str
        A key of :data:`~milp_topo.exact.milp.formulations.FORMULATIONS`.
    threads : int or None
        HiGHS threads (``None``: HiGHS's default).  At most the cores available.
    tee : bool
        Print HiGHS's log.
    options : mapping
        Further HiGHS options by name, applied last (read-only).
    seed : int
        HiGHS's ``random_seed`` (fixed, so that a run is repeatable).
    memory_limit : int or None
        Bytes the model may take (``None``: half the memory available).
    cutoff : float or None
        Look only for trees cheaper than this, in the instance's units.
    presolve, gomory_hu_cut, shortcut, prune, fewest_hops : bool
        The policy's switches (:func:`~milp_topo.exact.milp.method.solve_milp`).
    start : {"initial", "heuristic"}, numpy.ndarray or None
        The MIP start, or how to get one (``None``: the formulation's default).
    notes : tuple of str
        What :meth:`checked` changed, in words (reported in the result's ``info``).
    """

    formulation: str = DEFAULT_FORMULATION
    threads: int | None = None
    tee: bool = False
    options: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    seed: int = 0
    memory_limit: int | None = None
    cutoff: float | None = None
    presolve: bool = True
    gomory_hu_cut: bool = True
    shortcut: bool = True
    prune: bool = True
    fewest_hops: bool = False
    start: Any = None
    notes: tuple[str, ...] = ()

    @classmethod
    def checked(cls, **values: Any) -> MilpSettings:
        """Settings from the method's options, every one checked here (``None`` means the default).

        Raises
        ------
        OptionError
            Naming the option and the value: an unknown formulation, a ``start``
            that is neither a name nor an integer array, a cutoff that is not a
            positive finite number.  More threads than cores are capped at the
            cores (HiGHS would start every one of them), and a note says so.
        """
        given = {k: v for k, v in values.items() if v is not None or k in ("start", "cutoff", "memory_limit")}
        settings = cls(**given)
        where = "option {!r} of method 'milp'"
        if settings.formulation not in FORMULATIONS:
            raise OptionError(
                where.format("formulation"),
                f"unknown formulation {settings.formulation!r} (available: {', '.join(FORMULATIONS)})",
            )
        start = settings.start
        if isinstance(start, str):
            if start not in START_CHOICES:
                raise OptionError(where.format("start"), f"expected initial, heuristic or a tree, got {start!r}")
        elif start is not None:
            array = np.asarray(start)
            if array.ndim != 1 or array.dtype.kind not in "iu":
                raise OptionError(where.format("start"), f"expected a parent array of node indices, got {start!r}")
            settings = replace(settings, start=array.astype(np.int64))
        cutoff = settings.cutoff
        if cutoff is not None and not (math.isfinite(float(cutoff)) and float(cutoff) > 0):
            raise OptionError(where.format("cutoff"), f"expected a positive finite number, got {cutoff!r}")
        cores = available_cores()
        if settings.threads is not None and settings.threads > cores:
            note = f"threads: {settings.threads} asked, capped at the {cores} cores available"
            settings = replace(settings, threads=cores, notes=(*settings.notes, note))
        return replace(settings, options=MappingProxyType(dict(settings.options)))

    @property
    def start_choice(self) -> Any:
        """The MIP start as given, or the formulation's default (the heuristic start, bound first)."""
        if self.start is not None:
            return self.start
        return "heuristic" if FORMULATIONS[self.formulation].heuristic_start and self.shortcut else "initial"

    def alone(self) -> MilpSettings:
        """The MILP alone (what ``certify`` runs): no shortcut, no bound, no pruning, no Gomory-Hu row."""
        return replace(self, shortcut=False, gomory_hu_cut=False, prune=False)
