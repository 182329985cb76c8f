"""The package's exceptions: bad input is an exception, a solver outcome is a status.

Every error a user can cause is a :class:`MilpTopoError` (a ``ValueError``) whose
one-line message names where the problem is and what is wrong; the CLI prints it
and exits with status 2.  :class:`SolverBug` is the one exception that is never
the user's fault: the evaluator contradicted a method.

Every one of them survives pickling (a worker process's error reaches the parent
as the same one-line error): its ``__reduce__`` rebuilds the
exception from its message and attributes without calling ``__init__``, whose
arguments differ from class to class.
"""

from __future__ import annotations

from typing import Any

__all__ = ["MilpTopoError", "InstanceError", "OptionError", "SolverBug", "WHOLE_FILE"]


def _rebuild(cls: type[BaseException], args: tuple, state: dict[str, Any]) -> BaseException:
    """Unpickle an exception of ``cls``: its ``args`` and attributes, without its ``__init__``."""
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(state)
    return exc


class _Picklable:
    """Mixin: pickle as (class, args, attributes), whatever ``__init__`` takes."""

    def __reduce__(self) -> tuple:
        return _rebuild, (type(self), self.args, dict(self.__dict__))  # type: ignore[attr-defined]


class MilpTopoError(_Picklable, ValueError):
    """Base of the errors a user can cause (bad instance, bad option, bad path)."""


class InstanceError(MilpTopoError):
    """Bad instance data: names the source (file), the field and the offending value.

    ``field_name`` :data:`WHOLE_FILE` (``"<file>"``: the file itself, not one of its
    fields) is left out of the message, which then names the file once.
    """

    def __init__(self, source: str, field_name: str, problem: str):
        self.source = source
        self.field = field_name
        self.problem = problem
        where = "" if field_name == WHOLE_FILE else f" {field_name}:"
        super().__init__(f"{source}:{where} {problem}")


#: The ``InstanceError.field`` of a problem with the file as a whole (missing, unreadable, not JSON).
WHOLE_FILE = "<file>"


class OptionError(MilpTopoError):
    """A bad option, method name, flag, time limit or output path; names the option."""

    def __init__(self, option: str, problem: str):
        self.option = option
        self.problem = problem
        super().__init__(f"{option}: {problem}")


class SolverBug(_Picklable, RuntimeError):
    """A method returned a tree the evaluator contradicts (never expected)."""
