"""The package's exceptions: bad input is an exception, a solver outcome is a status.

Every error a user can cause is a :class:`MilpTopoError` (a ``ValueError``) whose
one-line message names where the problem is and what is wrong; the CLI prints it
and exits with status 2.  :class:`SolverBug` is the one exception that is never
the user's fault: the evaluator contradicted a method.
"""

from __future__ import annotations

__all__ = ["MilpTopoError", "InstanceError", "OptionError", "SolverBug"]


class MilpTopoError(ValueError):
    """Base of the errors a user can cause (bad instance, bad option, bad path)."""


class InstanceError(MilpTopoError):
    """Bad instance data: names the source (file), the field and the offending value."""

    def __init__(self, source: str, field_name: str, problem: str):
        self.source = source
        self.field = field_name
        self.problem = problem
        super().__init__(f"{source}: {field_name}: {problem}")


class OptionError(MilpTopoError):
    """A bad option, method name, flag, time limit or output path; names the option."""

    def __init__(self, option: str, problem: str):
        self.option = option
        self.problem = problem
        super().__init__(f"{option}: {problem}")


class SolverBug(RuntimeError):
    """A method returned a tree the evaluator contradicts (never expected)."""
