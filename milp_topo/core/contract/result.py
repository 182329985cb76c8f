"""The method contract: what a method returns, why it stopped, and its deadline.

A method is a plain function ``(instance, root, *, deadline, seed, **declared
options) -> RawResult``; it imports nothing from the dispatcher.  The solution
layer (:func:`milp_topo.core.contract.solution.finalize`) turns a :class:`RawResult` into a
checked :class:`~milp_topo.core.contract.solution.Solution`.

The vocabulary is split as Pyomo's newer results API splits it:
:class:`Status` says *what was found*, :class:`Termination` *why the method stopped*.
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

__all__ = ["Status", "Termination", "RawResult", "Deadline", "TimeUp", "relative_gap", "NEVER"]


class Status(StrEnum):
    """What a result has.

    ``optimal``: a tree proven optimal.  ``feasible``: a feasible tree without a
    proof (a heuristic, or an exact method stopped early: see its termination and
    gap).  ``infeasible``: no tree meets the limits (proven when the termination is
    ``proven``), or, for a checked given tree, that tree breaks a limit.
    ``error``: the method failed without a usable tree.
    """

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    ERROR = "error"


class Termination(StrEnum):
    """Why a method stopped."""

    PROVEN = "proven"  # search finished: optimality (or infeasibility) is proven
    COMPLETED = "completed"  # a heuristic (or a check of a given tree) ran to its end
    TIME_LIMIT = "time_limit"
    NODE_LIMIT = "node_limit"  # a search stopped by its node or memory allowance
    INTERRUPTED = "interrupted"  # the solver stopped for another reason


@dataclass(frozen=True, eq=False)
class RawResult:
    """What a method hands back to the solution layer.

    Attributes
    ----------
    parent : numpy.ndarray or None
        The final tree as a parent array over node indices (``-1`` at the root);
        ``None`` when the method has no tree (see ``reason``).
    termination : Termination
    bound : float, optional
        The method's own proven lower bound on the optimum, if it has one.
    objective : float, optional
        The method's own idea of the tree's cost; the solution layer checks it
        against the evaluator.
    info : mapping
        Method-specific extras, reported in the JSON.
    reason : str, optional
        Why there is no tree (for example the limits no tree meets).
    """

    parent: Any
    termination: Termination
    bound: float | None = None
    objective: float | None = None
    info: Mapping[str, Any] = field(default_factory=dict)
    reason: str | None = None


class TimeUp(Exception):
    """Raised inside a stage whose :class:`Deadline` has passed."""


def relative_gap(objective: float, bound: float) -> float:
    """``(objective - bound) / |objective|`` (0 when both are 0).

    Examples
    --------
    >>> relative_gap(12.0, 9.0), relative_gap(0.0, 0.0), relative_gap(5.0, 6.0)
    (0.25, 0.0, 0.0)
    """
    if objective == 0:
        return 0.0 if bound >= 0 else math.inf
    return max(0.0, (objective - bound) / abs(objective))


@dataclass(frozen=True, slots=True)
class Deadline:
    """A point on ``time.perf_counter``'s clock by which work must stop (or none).

    The one clock of the package: every function below the dispatcher takes a
    ``Deadline`` (:data:`NEVER`, the immutable ``Deadline.never()``, where a default
    is needed).  Deadline arithmetic lives
    here: methods ask :meth:`remaining`, :meth:`expired` or take a :meth:`share`
    of what is left for a sub-stage.

    Examples
    --------
    >>> Deadline.never().remaining() is None
    True
    >>> 0 < Deadline.after(5.0).remaining() <= 5.0
    True
    """

    at: float | None

    @classmethod
    def never(cls) -> Deadline:
        """The deadline that never passes (as :data:`NEVER`)."""
        return cls(None)

    @classmethod
    def after(cls, seconds: float | None) -> Deadline:
        """A deadline ``seconds`` from now (``None``: never)."""
        return cls(None if seconds is None else time.perf_counter() + seconds)

    @property
    def limited(self) -> bool:
        """Whether there is a limit at all."""
        return self.at is not None

    def remaining(self) -> float | None:
        """Seconds left (never negative), or ``None`` without a limit."""
        return None if self.at is None else max(self.at - time.perf_counter(), 0.0)

    def expired(self) -> bool:
        """Whether the deadline has passed (never, without a limit)."""
        return self.at is not None and time.perf_counter() >= self.at

    def check(self) -> None:
        """Raise :class:`TimeUp` if the deadline has passed."""
        if self.expired():
            raise TimeUp

    def share(self, fraction: float, *, minimum: float = 0.0) -> Deadline:
        """A sub-deadline: ``fraction`` of the time left (at least ``minimum`` s), never past this one."""
        if self.at is None:
            return self
        now = time.perf_counter()
        left = max(self.at - now, 0.0)
        return Deadline(min(self.at, now + max(fraction * left, min(minimum, left))))

    def __repr__(self) -> str:
        left = self.remaining()
        return "Deadline.never()" if left is None else f"Deadline({left:.3f} s left)"


NEVER = Deadline.never()
"""The deadline that never passes, the default of every function that takes a :class:`Deadline`."""


def is_positive_seconds(value: Any) -> bool:
    """A time limit must be a real, finite, positive number of seconds."""
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
        and float(value) > 0
    )
