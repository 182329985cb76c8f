"""Certification: the MILP and the native branch-and-bound check each other.

Not a method but the cross-check of two exact ones (``MethodSpec.exact`` in
:mod:`milp_topo.registry`): it uses only :mod:`milp_topo.core` and the
dispatcher, so it lives beside the experiments.

:func:`certify` runs both exact methods (``milp`` and ``bnb``) on the same
instance and root, re-evaluates both returned trees with the one evaluator, and
gives one verdict:

``certified``
    Both proved optimality by their own search (termination ``proven``) and
    their objectives agree within ``rtol`` (1e-9 relative), or both proved that
    no tree meets the limits (``PROBLEM.md`` section 9;
    :attr:`Certificate.infeasible`).  A tree that the solution layer calls
    optimal only because the shared bound cascade meets its cost
    (``optimal_by: "bound"``) is not a proof of the method's own: the two
    proofs must share no bound.
``disagree``
    The two results contradict each other: both proved optimal with different
    objectives, or one method's proven lower bound lies above the other's
    feasible tree, or a re-evaluated tree is infeasible or costs other than
    reported, or one proves that no tree exists while the other has one.  At
    least one of the methods is wrong.
``unproven``
    No contradiction, but a time limit stopped at least one method: both bounds
    are reported.

The two methods run one after the other, or (``workers=2``) at once, each in its
own process with its own time limit; :attr:`Certificate.runs` says how long each
took and whether its own proof finished.

Every comparison is relative (``rtol``), never absolute, so the verdict does not
depend on the unit of the flows.

References
----------
.. [1] ``PROBLEM.md`` section 4; ``models/bnb.md`` (the branch-and-bound);
   ``models/rooted_milp.md`` (the MILP).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import sys
import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from ..core.contract import progress
from ..core.contract.result import Termination
from ..core.contract.solution import Solution, Status
from ..core.instance.instance import Instance, NodeId
from ..core.tree.evaluate import evaluate
from ..dispatch import resolve_root, solve
from .executors import process_pool

__all__ = ["Verdict", "Certificate", "MethodRun", "certify", "compare", "own_proof", "CERTIFY_RTOL", "METHODS"]

CERTIFY_RTOL = 1e-9
#: The MILP as certify runs it, the model alone, with none of the shared code's bounds
#: (no bound-first shortcut, no Gomory-Hu row, no pruning by bounds), so that the two
#: proofs share no bound, reduction or shortcut (the bnb has its own; tests/test_certify.py).
MILP_ALONE = {"shortcut": False, "gomory_hu_cut": False, "prune": False}
#: The two methods, in the order of the report.
METHODS = ("milp", "bnb")


def own_proof(sol: Solution) -> bool:
    """True when the method's own search finished (termination ``proven``): an optimum, or no tree.

    The solution layer also calls a tree optimal when the shared bound cascade
    (``core.lower_bounds``) meets its cost; that is the package's bound, not the
    method's proof, and certify needs two proofs that share no bound.
    """
    return sol.termination == Termination.PROVEN and sol.status in (Status.OPTIMAL, Status.INFEASIBLE)


def own_bound(sol: Solution) -> float | None:
    """The method's own lower bound, in the instance's units, where it is known (``None`` otherwise).

    A proof gives the objective; the bnb reports its bound as ``bnb_bound``; a
    result whose reported bound is the method's (``bound_source: "method"``) gives
    that.  Otherwise the reported bound is the shared cascade's, not the method's.
    """
    if not sol.has_tree:
        return None
    if own_proof(sol):
        return sol.objective
    if "bnb_bound" in sol.info:
        value = sol.info["bnb_bound"]
        return None if value is None else float(value)
    if sol.info.get("bound_source") == "method":
        return sol.lower_bound
    return None


@dataclass(frozen=True)
class MethodRun:
    """One method's run inside certify: how long it took and what it proved by itself.

    Attributes
    ----------
    method : str
    seconds : float
        Wall seconds of its solve, in its own process when the two ran at once.
    time_limit : float or None
        The seconds it was given (its share of certify's limit).
    proven : bool
        Its own search finished (:func:`own_proof`).
    bound : float or None
        Its own lower bound (:func:`own_bound`), ``None`` where it has none of its own.
    """

    method: str
    seconds: float
    time_limit: float | None
    proven: bool
    bound: float | None

    def gap(self, objective: float) -> float | None:
        """Relative gap of ``objective`` to this run's own bound (``None`` without one)."""
        if self.bound is None or not math.isfinite(objective):
            return None
        if objective == 0:
            return 0.0
        return max(0.0, (objective - self.bound) / abs(objective))

    def to_dict(self, objective: float | None) -> dict[str, Any]:
        gap = None if objective is None else self.gap(objective)
        return {
            "seconds": self.seconds,
            "time_limit": self.time_limit,
            "own_proof": self.proven,
            "own_bound": self.bound,
            "own_gap": gap,
        }


class Verdict(StrEnum):
    """Outcome of a certification."""

    CERTIFIED = "certified"
    DISAGREE = "disagree"
    UNPROVEN = "unproven"


@dataclass(frozen=True, eq=False)
class Certificate:
    """The verdict with both methods' checked results.

    Attributes
    ----------
    verdict : Verdict
    reason : str
        One sentence saying why.
    milp, bnb : Solution
        The two results (each already re-checked by the evaluator).
    rtol : float
        Relative tolerance of the objective comparison.
    runs : dict of MethodRun
        Per method: its wall seconds, its time limit, whether its own proof
        finished and its own bound (empty when the results came from elsewhere,
        as in :func:`compare`).
    workers : int
        1: the methods ran one after the other; 2: at once, each in its own process.
    """

    verdict: Verdict
    reason: str
    milp: Solution
    bnb: Solution
    rtol: float = CERTIFY_RTOL
    runs: dict[str, MethodRun] = field(default_factory=dict)
    workers: int = 1

    @property
    def results(self) -> dict[str, Solution]:
        """The two results by method name."""
        return {"milp": self.milp, "bnb": self.bnb}

    @property
    def infeasible(self) -> bool:
        """True when both methods proved that no tree meets the limits (verdict ``certified``)."""
        return self.verdict == Verdict.CERTIFIED and not self.milp.has_tree

    @property
    def objective(self) -> float | None:
        """The certified optimum (``None`` unless a tree was certified optimal)."""
        return self.milp.objective if self.verdict == Verdict.CERTIFIED and self.milp.has_tree else None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able: verdict, reason, tolerance, and both results' ``to_dict``."""
        return {
            "verdict": str(self.verdict),
            "reason": self.reason,
            "rtol": self.rtol,
            "objective": self.objective,
            "infeasible": self.infeasible,
            "workers": self.workers,
            "proofs": self.proofs_text(),
            "runs": {
                name: run.to_dict(self.results[name].objective if self.results[name].has_tree else None)
                for name, run in self.runs.items()
            },
            "results": {name: sol.to_dict() for name, sol in self.results.items()},
        }

    def proofs_text(self) -> list[str]:
        """One sentence per method: which proof finished, in how long, and the gap of one that did not.

        Methods whose proof finished come first, the faster first.
        """
        out = []
        order = sorted(self.runs.values(), key=lambda r: (not r.proven, r.seconds))
        for run in order:
            sol = self.results[run.method]
            if run.proven:
                what = "optimality" if sol.has_tree else "that no tree meets the limits"
                out.append(f"{run.method} proved {what} by its own search in {run.seconds:.2f} s")
                continue
            limit = "" if run.time_limit is None else f" of its {run.time_limit:.1f} s"
            gap = run.gap(sol.objective) if sol.has_tree else None
            if gap is None:
                tail = "no bound of its own" if sol.has_tree else "no tree"
            else:
                tail = f"its own gap {100 * gap:.4f}% (bound {run.bound:.12g}, tree {sol.objective:.12g})"
            out.append(
                f"{run.method} did not finish its proof ({sol.termination}) after {run.seconds:.2f} s{limit}: {tail}"
            )
        return out


def _close(a: float, b: float, rtol: float) -> bool:
    """Equal within ``rtol`` relative (two zeros are equal)."""
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def compare(instance: Instance, milp: Solution, bnb: Solution, *, rtol: float = CERTIFY_RTOL) -> Certificate:
    """The verdict on two results for the same instance and root.

    Each tree is evaluated again (:func:`~milp_topo.core.tree.evaluate.evaluate`) so that
    the verdict rests on the evaluator alone, not on what a method reported.

    Raises
    ------
    ValueError
        If the two results are for different roots (nothing to compare).
    """
    if milp.root != bnb.root:
        raise ValueError(f"results for different roots: milp {milp.root!r}, bnb {bnb.root!r}")
    results = {"milp": milp, "bnb": bnb}
    if not milp.has_tree or not bnb.has_tree:
        return _compare_no_tree(instance, milp, bnb, rtol)
    cost: dict[str, float] = {}
    for name, sol in results.items():
        ev = evaluate(instance, sol.evaluation.parent)
        if not ev.feasible:
            return Certificate(Verdict.DISAGREE, f"the {name} tree breaks a limit on re-evaluation", milp, bnb, rtol)
        if not _close(ev.cost, sol.objective, rtol):
            return Certificate(
                Verdict.DISAGREE,
                f"the {name} tree costs {ev.cost!r} on re-evaluation, reported {sol.objective!r}",
                milp,
                bnb,
                rtol,
            )
        cost[name] = ev.cost
    # A proven bound above the other method's feasible tree is a contradiction,
    # whether or not both finished.
    for a, b in (("milp", "bnb"), ("bnb", "milp")):
        bound = results[a].lower_bound
        if bound > cost[b] and not _close(bound, cost[b], rtol):
            what = "optimum" if results[a].status == Status.OPTIMAL else "lower bound"
            return Certificate(
                Verdict.DISAGREE,
                f"{a} proves {what} {bound:.12g} but {b} has a feasible tree of cost {cost[b]:.12g}",
                milp,
                bnb,
                rtol,
            )
    proven = [name for name, sol in results.items() if own_proof(sol)]
    if len(proven) == 2:
        # Both proven and neither bound above the other's tree: the objectives agree.
        return Certificate(
            Verdict.CERTIFIED,
            f"both proved optimal: {cost['milp']:.12g} (milp) = {cost['bnb']:.12g} (bnb)",
            milp,
            bnb,
            rtol,
        )
    open_ = [name for name in results if name not in proven]
    gaps = ", ".join(
        f"{name} {sol.status} ({sol.termination}) [{sol.lower_bound:.6g}, {sol.objective:.6g}]"
        for name, sol in results.items()
    )
    return Certificate(Verdict.UNPROVEN, f"not proven by {' and '.join(open_)}'s own search: {gaps}", milp, bnb, rtol)


def certify(
    instance: Instance,
    *,
    root: NodeId | str | None = None,
    time_limit: float | None = None,
    seed: int | None = None,
    rtol: float = CERTIFY_RTOL,
    milp_options: dict[str, Any] | None = None,
    bnb_options: dict[str, Any] | None = None,
    workers: int = 1,
) -> Certificate:
    """Solve with the MILP and the branch-and-bound and compare.

    Parameters
    ----------
    instance : Instance
    root : node id, "random", "best", optional
        Default: the instance's root.  ``random`` is drawn once (with ``seed``)
        and both methods get the same root; ``best`` makes each method minimise
        over every root, and their best values are compared.
    time_limit : float, optional
        Seconds for *each* method (its own share: with ``workers=2`` the two
        shares run at the same time).
    rtol : float
        Relative tolerance of the comparison (default 1e-9).
    workers : int
        1 (default): the MILP, then the branch-and-bound, in this process.  2 or
        more: both at once, each in its own worker process (they share no state:
        two independent proofs on two cores).

    Returns
    -------
    Certificate
        With :attr:`Certificate.runs`: each method's seconds, its own proof and bound.

    Examples
    --------
    >>> from milp_topo import read_instance
    >>> cert = certify(read_instance("instances/paper_example.json"))
    >>> str(cert.verdict), round(cert.objective, 6)
    ('certified', 1.85)
    """
    r = resolve_root(instance, root, seed)
    given = r if r == "best" else instance.nodes[r]
    options = {"milp": {**MILP_ALONE, **(milp_options or {})}, "bnb": dict(bnb_options or {})}
    tasks = {name: (instance, name, given, seed, time_limit, options[name]) for name in METHODS}
    if workers >= 2:
        progress.reset(note="milp and bnb at once")
        done = _run_at_once(tasks)
    else:
        done = {}
        for i, name in enumerate(METHODS):
            progress.reset(note=f"{name} {i + 1}/{len(METHODS)}")
            done[name] = _run_method(tasks[name])
    milp, bnb = done["milp"][0], done["bnb"][0]
    runs = {
        name: MethodRun(name, seconds, time_limit, own_proof(sol), own_bound(sol))
        for name, (sol, seconds) in done.items()
    }
    if r == "best" and milp.root != bnb.root:
        # Ties between roots: compare values, with each tree re-evaluated at its own root.
        cert = _compare_best(instance, milp, bnb, rtol)
    else:
        cert = compare(instance, milp, bnb, rtol=rtol)
    return Certificate(cert.verdict, cert.reason, milp, bnb, rtol, runs=runs, workers=2 if workers >= 2 else 1)


def _run_method(task: tuple) -> tuple[Solution, float]:
    """One method's solve for certify, and its wall seconds (module level: it runs in a worker process)."""
    instance, method, root, seed, time_limit, options = task
    start = time.perf_counter()
    sol = solve(instance, method=method, root=root, seed=seed, time_limit=time_limit, **options)
    return sol, time.perf_counter() - start


def _run_at_once(tasks: dict[str, tuple]) -> dict[str, tuple[Solution, float]]:
    """Both methods at once, each in a worker process of its own; their results by method name.

    The workers are forked (fast) unless this process has already run HiGHS:
    its C++ worker threads are invisible to :mod:`threading`, and a fork copies
    their locks without the threads, so the child's solve would hang; then spawn.
    """
    with contextlib.ExitStack() as stack:
        pool = process_pool(len(tasks), stack, spawn="highspy" in sys.modules)
        futures = {pool.submit(_run_method, task): name for name, task in tasks.items()}
        done = {}
        for fut in cf.as_completed(futures):
            name = futures[fut]
            done[name] = fut.result()
            left = [other for other in tasks if other not in done]
            progress.update(note=f"{name} done, waiting for {left[0]}" if left else "both done, comparing")
    return done


def _proven_infeasible(sol: Solution) -> bool:
    return not sol.has_tree and sol.status == Status.INFEASIBLE and sol.termination == Termination.PROVEN


def _compare_no_tree(instance: Instance, milp: Solution, bnb: Solution, rtol: float) -> Certificate:
    """:func:`compare` when at least one method has no tree (limits no tree may meet)."""
    results = {"milp": milp, "bnb": bnb}
    for name, sol in results.items():
        if sol.has_tree:
            ev = evaluate(instance, sol.evaluation.parent)
            if not ev.feasible or not _close(ev.cost, sol.objective, rtol):
                return Certificate(
                    Verdict.DISAGREE, f"the {name} tree does not re-evaluate as reported", milp, bnb, rtol
                )
    proven = [name for name, sol in results.items() if _proven_infeasible(sol)]
    with_tree = [name for name, sol in results.items() if sol.has_tree]
    if proven and with_tree:
        return Certificate(
            Verdict.DISAGREE,
            f"{proven[0]} proves that no tree meets the limits but {with_tree[0]} has a feasible tree",
            milp,
            bnb,
            rtol,
        )
    if len(proven) == 2:
        return Certificate(
            Verdict.CERTIFIED, f"both proved that no tree meets the limits: {milp.reason}", milp, bnb, rtol
        )
    states = ", ".join(f"{name} {sol.status} ({sol.termination})" for name, sol in results.items())
    return Certificate(Verdict.UNPROVEN, f"not proven by both: {states}", milp, bnb, rtol)


def _compare_best(instance: Instance, milp: Solution, bnb: Solution, rtol: float) -> Certificate:
    """:func:`compare` for ``root="best"`` results whose best roots differ (ties)."""
    if not milp.has_tree or not bnb.has_tree:
        return _compare_no_tree(instance, milp, bnb, rtol)
    for name, sol in (("milp", milp), ("bnb", bnb)):
        ev = evaluate(instance, sol.evaluation.parent)
        if not ev.feasible or not _close(ev.cost, sol.objective, rtol):
            return Certificate(Verdict.DISAGREE, f"the {name} tree does not re-evaluate as reported", milp, bnb, rtol)
    both = milp.status == Status.OPTIMAL and bnb.status == Status.OPTIMAL
    if both and _close(milp.objective, bnb.objective, rtol):
        return Certificate(Verdict.CERTIFIED, "both proved the best-root optimum (tied roots)", milp, bnb, rtol)
    if milp.lower_bound > bnb.objective and not _close(milp.lower_bound, bnb.objective, rtol):
        return Certificate(Verdict.DISAGREE, "milp's bound is above bnb's tree", milp, bnb, rtol)
    if bnb.lower_bound > milp.objective and not _close(bnb.lower_bound, milp.objective, rtol):
        return Certificate(Verdict.DISAGREE, "bnb's bound is above milp's tree", milp, bnb, rtol)
    return Certificate(Verdict.UNPROVEN, "not both proven over every root", milp, bnb, rtol)
