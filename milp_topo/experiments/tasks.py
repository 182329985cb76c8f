"""An experiment's plan: its tasks (one per instance, root and method) and their instances.

The paper's two experiments are :data:`PRESETS`; :func:`plan_tasks` expands a grid
of sizes, budget caps, seeds, traffic patterns, roots and methods into
:class:`Task` s in a fixed order, and :func:`experiment_instance` builds the
instance of a cell (``PROBLEM.md`` section 8, or another traffic pattern).  The
methods run by default are the registry's (:attr:`~milp_topo.registry.MethodSpec.experiment`).

References
----------
.. [1] Navaravong et al., section VI, Figs. 1 and 2.
.. [2] ``PROBLEM.md`` section 8.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.instance.instance import Instance, InstanceError
from ..dispatch import check_time_limit
from ..errors import OptionError
from ..registry import METHODS, experiment_methods
from .results import REFERENCE_METHODS

__all__ = [
    "PSEUDO_METHODS",
    "DEFAULT_METHODS",
    "BUDGET_MODELS",
    "PRESETS",
    "Task",
    "available_methods",
    "check_methods",
    "experiment_instance",
    "traffic_kinds",
    "check_traffic",
    "root_draws",
    "plan_tasks",
]

# Rows that are not solves: the initial tree, evaluated, and the Gomory-Hu value
# (a lower bound, not a feasible tree).  Their rows have kind "reference" and no
# status (see :data:`~milp_topo.experiments.results.COLUMNS`).
PSEUDO_METHODS = REFERENCE_METHODS
#: Fig. 1's columns, the initial tree, the registry's experiment methods
#: (:attr:`~milp_topo.registry.MethodSpec.experiment`) and the Gomory-Hu floor.
DEFAULT_METHODS = ("initial", *experiment_methods(), "gomory-hu")
BUDGET_MODELS = ("uniform", "max")

#: The paper's two experiments (PROBLEM.md section 8); ``sweep`` takes everything
#: from the command line.
#: The CLI's default time limit (60 s per solve) keeps the paper's factorial B&B from
#: running for hours at n >= 10; a stopped solve is a ``time_limit`` row with its gap.
PRESETS: dict[str, dict[str, Any]] = {
    "fig1": {"sizes": list(range(3, 16)), "hmax": [1, 3, 10], "instances": 50, "roots": None, "time_limit": 60.0},
    "fig2": {"sizes": [5], "hmax": [1, 3, 10], "instances": 50, "roots": 5, "time_limit": 60.0},
    "sweep": {"sizes": None, "hmax": [1, 3, 10], "instances": 50, "roots": None, "time_limit": 60.0},
}


_ROOT_STREAM = 0x726F6F74  # "root": the root draws' own random stream


@dataclass(frozen=True, order=True)
class Task:
    """One solve: instance ``(n, h_max, instance_seed)`` rooted at ``root``, by ``method``.

    ``root_rule`` is ``instance`` (the generator's own uniform root, Fig. 1) or
    ``all`` (every root is solved, Fig. 2); ``roots`` is then the number ``K``
    of random root draws and ``draw`` the first position (1-based) at which this
    root appears among them, or ``None`` if it is not drawn.  ``traffic`` is the
    flow pattern (:func:`experiment_instance`).
    """

    n: int
    h_max: int | None
    instance_seed: int
    root_rule: str
    root: int
    method: str
    draw: int | None = None
    roots: int | None = None
    budget_model: str = "uniform"
    time_limit: float | None = None
    traffic: str = "uniform"

    def key(self) -> tuple:
        """The row's identity in a results file (see :data:`KEY_COLUMNS`)."""
        return (
            self.n,
            hmax_value(self.h_max),
            self.budget_model,
            self.traffic,
            self.instance_seed,
            self.root_rule,
            -1 if self.roots is None else self.roots,
            self.root,
            self.method,
        )


def hmax_value(h: int | None) -> float:
    """``h_max`` as stored: a number, ``inf`` for unlimited budgets."""
    return math.inf if h is None else float(h)


def available_methods() -> list[str]:
    """Every method name this installation can run: the pseudo-methods and :data:`~milp_topo.registry.METHODS`."""
    return list(PSEUDO_METHODS) + sorted(METHODS)


def check_methods(methods: Iterable[str] | None) -> list[str]:
    """The methods to run, validated; ``None`` gives the installed :data:`DEFAULT_METHODS`.

    Raises
    ------
    InstanceError
        On an unknown method name, or an empty list.
    """
    known = available_methods()
    if methods is None:
        return [m for m in DEFAULT_METHODS if m in known]
    chosen: list[str] = []
    for m in methods:
        if m not in known:
            raise OptionError("--methods", f"unknown method {m!r} (available: {', '.join(known)})")
        if m not in chosen:
            chosen.append(m)
    if not chosen:
        raise OptionError("--methods", "no method given")
    return chosen


def traffic_kinds() -> tuple[str, ...]:
    """The traffic patterns this installation can generate (``uniform`` is the paper's)."""
    from ..generators.patterns import TRAFFIC_KINDS

    return tuple(TRAFFIC_KINDS)


def check_traffic(kinds: Iterable[str]) -> list[str]:
    """The traffic patterns asked for, validated and without repeats.

    Raises
    ------
    OptionError
        On an unknown pattern, or an empty list.
    """
    known = traffic_kinds()
    chosen: list[str] = []
    for kind in kinds:
        if kind not in known:
            raise OptionError("--traffic", f"unknown traffic pattern {kind!r} (available: {', '.join(known)})")
        if kind not in chosen:
            chosen.append(kind)
    if not chosen:
        raise OptionError("--traffic", "no traffic pattern given")
    return chosen


def experiment_instance(
    n: int, seed: int, hmax: int | None, *, budget_model: str = "uniform", traffic: str = "uniform"
) -> Instance:
    """The instance of one experiment cell.

    ``traffic="uniform"`` is the paper's instance
    (:func:`~milp_topo.generators.paper_instances.paper_instance`); any other pattern comes
    from :func:`milp_topo.generators.patterns.make_instance` with the paper's uniform
    labelled tree.  ``budget_model="uniform"`` is the generator's budgets (the
    paper's ``h(v) ~ U{0..h_max}``); ``"max"`` gives every node the budget
    ``h_max`` (a what-if, used to explain the paper's values; the tree, flows
    and root are the same).
    """
    if budget_model not in BUDGET_MODELS:
        raise _bad_budget_model(budget_model)
    if traffic == "uniform":
        from ..generators.paper_instances import paper_instance

        inst = paper_instance(n, seed, hmax)
    else:
        check_traffic([traffic])
        from ..generators.patterns import make_instance

        inst = make_instance(traffic, n, seed=seed, hmax=hmax)
    if budget_model == "max":
        return inst.with_budgets([hmax] * n)
    return inst


def _bad_budget_model(name: str) -> InstanceError:
    choices = " or ".join(BUDGET_MODELS)
    return OptionError("--budget-model", f"unknown budget model {name!r} (use {choices})")


def root_draws(n: int, instance_seed: int, k: int) -> list[int]:
    """The first ``k`` random roots of an instance: i.i.d. uniform, with replacement.

    The stream depends on ``(n, instance_seed)`` only, so every ``h_max`` and every
    method sees the same roots.

    Examples
    --------
    >>> root_draws(5, 0, 5) == root_draws(5, 0, 7)[:5]
    True
    """
    rng = np.random.default_rng([n, instance_seed, _ROOT_STREAM])
    return [int(r) for r in rng.integers(0, n, size=k)]


def plan_tasks(
    *,
    sizes: Iterable[int],
    hmax: Iterable[int | None],
    instances: int,
    methods: Iterable[str] | None = None,
    roots: int | None = None,
    seed: int = 0,
    time_limit: float | None = None,
    budget_model: str = "uniform",
    traffic: Iterable[str] = ("uniform",),
) -> list[Task]:
    """The tasks of an experiment, in a fixed order.

    Parameters
    ----------
    sizes, hmax : iterables
        Network sizes ``n`` and budget caps (``None`` = unlimited budgets).
    instances : int
        Instances per size; instance ``i`` has seed ``seed + i``.
    methods : iterable of str, optional
        See :func:`check_methods`.
    roots : int, optional
        ``None``: each instance's own root (Fig. 1).  ``K``: every root of each
        instance is solved and the first ``K`` seeded random draws are marked
        (Fig. 2: best of ``k`` random roots for ``k = 1..K``, and the best root).
    seed : int
        First instance seed.
    time_limit : float, optional
        Seconds per solve.
    budget_model : {"uniform", "max"}
        See :func:`experiment_instance`.
    traffic : iterable of str
        Traffic patterns (:func:`traffic_kinds`); every pattern gets the same
        sizes, seeds, budget caps and methods.

    Raises
    ------
    InstanceError
        On a bad size, count, budget cap or method.
    """
    sizes = sorted(set(int(n) for n in sizes))
    caps = sorted(set(hmax), key=hmax_value)
    if not sizes or sizes[0] < 2:
        raise OptionError("--sizes", f"sizes must be integers >= 2, got {sizes!r}")
    if not caps or any(h is not None and (int(h) != h or h < 0) for h in caps):
        raise OptionError("--hmax", f"budget caps must be integers >= 0 or unlimited, got {caps!r}")
    if instances < 1:
        raise OptionError("--instances", f"need at least one instance, got {instances}")
    if roots is not None and roots < 1:
        raise OptionError("--roots", f"need at least one root draw, got {roots}")
    time_limit = check_time_limit(time_limit, option="--time-limit")
    if budget_model not in BUDGET_MODELS:
        raise _bad_budget_model(budget_model)
    chosen = check_methods(methods)
    patterns = check_traffic(traffic)
    tasks: list[Task] = []
    for kind in patterns:
        for n in sizes:
            for i in range(instances):
                s = seed + i
                for h in caps:
                    if roots is None:
                        # the generator's own root (for the paper's, the same for every h_max)
                        own = experiment_instance(n, s, h, traffic=kind).root_index()
                        cells = [("instance", own, None)]
                    else:
                        draws = root_draws(n, s, roots)
                        first = {r: draws.index(r) + 1 for r in set(draws)}
                        cells = [("all", r, first.get(r)) for r in range(n)]
                    for rule, r, draw in cells:
                        for m in chosen:
                            tasks.append(Task(n, h, s, rule, r, m, draw, roots, budget_model, time_limit, kind))
    return tasks
