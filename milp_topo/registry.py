"""The registry of solution methods: a static table, loaded lazily.

Each entry names the function that implements a method (``module:function``) and
the options it declares.  Nothing is imported until a method is used, so
``import milp_topo`` lists every method without loading Pyomo or HiGHS, and a
method module never imports the dispatcher (:mod:`milp_topo.dispatch`).

A method is a function::

    fn(instance, root, *, deadline, seed, **declared_options) -> RawResult

with ``root`` a node index, ``deadline`` a :class:`~milp_topo.core.contract.result.Deadline`
and ``seed`` an ``int`` or ``None``.  :func:`milp_topo.solve` checks every option
against the entry below before the method runs (:func:`check_options`), so a
method never sees an option it did not declare.  Adding a method means writing
that function and adding one entry here (``models/architecture.md`` has a worked
example).
"""

from __future__ import annotations

import importlib
import math
import numbers
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import OptionError

__all__ = ["Option", "MethodSpec", "METHODS", "check_options", "method_spec", "exact_methods", "experiment_methods"]


@dataclass(frozen=True)
class Option:
    """One declared option of a method: its kind, default and help.

    ``kind`` is ``"bool"``, ``"int"`` (with ``minimum``), ``"bytes"`` (a
    positive integer number of bytes), ``"float"`` (positive, finite),
    ``"choice"`` (one of ``choices``), ``"mapping"`` or ``"any"`` (checked by
    the method itself, documented in ``help``).  ``default`` is the method
    function's own default (a test checks that they agree) and ``help`` its
    one-line description: both are shown by the CLI, whose flags are made from
    these entries (``milp_topo.cli.commands._common``): every option but a
    ``mapping`` or ``any`` one gets a flag ``--name`` (a bool that defaults to
    true: ``--no-name``).
    """

    kind: str
    default: Any = None
    help: str = ""
    choices: tuple[Any, ...] = ()
    minimum: int | None = None

    def check(self, method: str, name: str, value: Any) -> Any:
        """The value, normalised, or :class:`OptionError` naming the option."""
        where = f"option {name!r} of method {method!r}"
        if self.kind == "bool":
            if isinstance(value, bool) or getattr(getattr(value, "dtype", None), "kind", "") == "b":
                return bool(value)
            raise OptionError(where, f"expected true or false, got {value!r}")
        if self.kind in ("int", "bytes"):
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise OptionError(where, f"expected an integer, got {value!r}")
            minimum = 1 if self.kind == "bytes" else self.minimum
            if minimum is not None and value < minimum:
                raise OptionError(where, f"must be at least {minimum}, got {value!r}")
            return int(value)
        if self.kind == "float":
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not ok or not math.isfinite(float(value)) or float(value) <= 0:
                raise OptionError(where, f"expected a positive finite number, got {value!r}")
            return float(value)
        if self.kind == "choice":
            if isinstance(value, str) and value in self.choices:
                return value
            raise OptionError(where, f"expected one of {', '.join(map(str, self.choices))}, got {value!r}")
        if self.kind == "mapping":
            if isinstance(value, Mapping):
                return dict(value)
            raise OptionError(where, f"expected a mapping, got {value!r}")
        return value


@dataclass(frozen=True)
class MethodSpec:
    """A registry entry: where the method lives and what it accepts.

    Attributes
    ----------
    name : str
        The method's name (``solve(method=...)``, ``--method``).
    target : str
        ``"package.module:function"``, imported on first use (:meth:`load`).
    summary : str
        One line, shown by ``milp-topo solve --help`` and ``experiment --list-methods``.
    exact : bool
        True when a finished run proves optimality over every feasible tree:
        reports take such a method's proven rows as the optimum (and
        :func:`milp_topo.experiments.certify.certify` compares two of them).
    experiment : bool
        True for the methods ``milp-topo experiment`` runs when no ``--methods``
        is given (the paper's Fig. 1 columns).
    options : mapping of str to Option
        The declared options (no other reaches the method).
    """

    name: str
    target: str  # "package.module:function"
    summary: str
    exact: bool
    options: Mapping[str, Option] = field(default_factory=dict)
    experiment: bool = False

    def load(self) -> Callable[..., Any]:
        """Import and return the method's function."""
        module, _, func = self.target.partition(":")
        return getattr(importlib.import_module(module), func)


_THREADS = Option("int", None, "HiGHS threads", minimum=1)

_TABLE: tuple[MethodSpec, ...] = (
    MethodSpec(
        "milp",
        "milp_topo.exact.milp.method:solve_milp",
        "Pyomo MILP on normalised flows solved by HiGHS (gaps 0), proven optimal or infeasible",
        exact=True,
        options={
            "formulation": Option("choice", "anchor", "MILP formulation", choices=("anchor", "ancestor")),
            "presolve": Option("bool", True, "apply the budget reductions before building"),
            "gomory_hu_cut": Option("bool", True, "add traffic >= Gomory-Hu value as a row"),
            "shortcut": Option(
                "bool", True, "bound first: return the heuristic tree when a valid bound meets it, before any model"
            ),
            "start": Option("any", None, "'initial', 'heuristic' or a parent array to start HiGHS from"),
            "cutoff": Option("float", None, "look only for trees cheaper than this (in the instance's units)"),
            "prune": Option("bool", True, "drop the placements no tree cheaper than the incumbent can use"),
            "fewest_hops": Option(
                "bool", False, "among the trees of optimal traffic, the one with the fewest total hops (a second MILP)"
            ),
            "threads": _THREADS,
            "tee": Option("bool", False, "print HiGHS's log"),
            "options": Option("mapping", None, "extra HiGHS options"),
            "memory_limit": Option("bytes", None, "memory the model may take (default: half the available memory)"),
        },
        experiment=True,
    ),
    MethodSpec(
        "bnb",
        "milp_topo.exact.bnb.method:solve_bnb",
        "native branch-and-bound in numpy, independent of the MILP, proven optimal",
        exact=True,
        options={
            "heuristic": Option("bool", True, "start from the local-search incumbent"),
            "shortcut": Option("bool", True, "return a feasible Gomory-Hu tree at once"),
            "memory_limit": Option(
                "bytes", None, "memory the search may hold (default: a quarter of physical memory); past it: node_limit"
            ),
        },
    ),
    MethodSpec(
        "brute",
        "milp_topo.exact.bruteforce:solve_brute",
        "enumeration of all labelled trees (n <= 9), the tests' ground truth",
        exact=True,
    ),
    MethodSpec(
        "subsets",
        "milp_topo.exact.subsets.dp:solve_subsets",
        "dynamic programming over the sets of movable robots (few free to move between regions; no team budget)",
        exact=True,
    ),
    MethodSpec(
        "greedy",
        "milp_topo.heuristics.paper.method:solve_greedy",
        "the paper's Algorithms 2, 5 and 4",
        exact=False,
        experiment=True,
    ),
    MethodSpec(
        "paper-bnb",
        "milp_topo.heuristics.paper.method:solve_paper_bnb",
        "the paper's Algorithms 2, 3 and 4 (exact over its own smaller space only)",
        exact=False,
        options={
            "bound": Option(
                "choice",
                "paper",
                "Algorithm 3's bound: as written, or the corrected valid one",
                choices=("paper", "corrected"),
            ),
        },
        experiment=True,
    ),
    MethodSpec(
        "local",
        "milp_topo.heuristics.local:solve_local",
        "local search (subtree moves, hub moves, parent swaps) from the best heuristic start",
        exact=False,
        options={
            "swaps": Option("bool", True, "also try parent swaps"),
            "max_swap_pairs": Option(
                "int", 2000, "pairs sampled per swap pass above 3000 nodes (below, every pair by formula)", minimum=1
            ),
        },
    ),
    MethodSpec(
        "lns",
        "milp_topo.matheuristics.lns:solve_lns",
        "large-neighbourhood search: neighbourhoods of the greedy/local tree re-solved exactly by the MILP",
        exact=False,
        options={
            "threads": Option("int", 1, "HiGHS threads per sub-solve (1: deterministic)", minimum=1),
            "stall_rounds": Option(
                "int",
                None,
                "stop after this many rounds without improvement (default 30 without a time limit)",
                minimum=1,
            ),
            "max_free": Option("int", None, "largest neighbourhood (free nodes; default all)", minimum=1),
        },
    ),
)


class _Methods(Mapping[str, MethodSpec]):
    """Read-only name -> :class:`MethodSpec` view of the table (in table order)."""

    def __init__(self, table: tuple[MethodSpec, ...]):
        self._specs = {spec.name: spec for spec in table}

    def __getitem__(self, name: str) -> MethodSpec:
        return self._specs[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._specs)

    def __len__(self) -> int:
        return len(self._specs)

    def __repr__(self) -> str:
        return f"METHODS({', '.join(self._specs)})"


#: Every method by name, in the order the help lists them (read-only).
METHODS: Mapping[str, MethodSpec] = _Methods(_TABLE)


def method_spec(name: Any) -> MethodSpec:
    """The registry entry of ``name``, or :class:`OptionError` listing the methods."""
    if not isinstance(name, str) or name not in METHODS:
        raise OptionError("method", f"unknown method {name!r} (available: {', '.join(METHODS)})")
    return METHODS[name]


def check_options(spec: MethodSpec, options: Mapping[str, Any]) -> dict[str, Any]:
    """The options normalised for ``spec``; an undeclared option or a bad value is an :class:`OptionError`.

    Options left out (or ``None``) are not filled in: the method's own defaults apply.
    """
    out: dict[str, Any] = {}
    for name, value in options.items():
        if name not in spec.options:
            takes = ", ".join(spec.options) or "none"
            raise OptionError(f"option {name!r}", f"method {spec.name!r} takes no option {name!r} (it takes: {takes})")
        if value is not None:  # None means the method's default
            out[name] = spec.options[name].check(spec.name, name, value)
    return out


def exact_methods() -> tuple[str, ...]:
    """The methods whose finished runs prove optimality (:attr:`MethodSpec.exact`), in table order."""
    return tuple(name for name, spec in METHODS.items() if spec.exact)


def experiment_methods() -> tuple[str, ...]:
    """The methods an experiment runs by default (:attr:`MethodSpec.experiment`), in table order."""
    return tuple(name for name, spec in METHODS.items() if spec.experiment)
