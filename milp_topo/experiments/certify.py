"""Certification: the MILP and the native branch-and-bound check each other.

Not a method but the cross-check of two exact ones (``MethodSpec.exact`` in
:mod:`milp_topo.registry`): it uses only :mod:`milp_topo.core` and the
dispatcher, so it lives beside the experiments.

:func:`certify` runs both exact methods (``milp`` and ``bnb``) on the same
instance and root, re-evaluates both returned trees with the one evaluator, and
gives one verdict:

``certified``
    Both proved optimality and their objectives agree within ``rtol`` (1e-9
    relative), or both proved that no tree meets the limits (``PROBLEM.md``
    section 9; :attr:`Certificate.infeasible`).
``disagree``
    The two results contradict each other: both proved optimal with different
    objectives, or one method's proven lower bound lies above the other's
    feasible tree, or a re-evaluated tree is infeasible or costs other than
    reported, or one proves that no tree exists while the other has one.  At
    least one of the methods is wrong.
``unproven``
    No contradiction, but a time limit stopped at least one method: both bounds
    are reported.

Every comparison is relative (``rtol``), never absolute, so the verdict does not
depend on the unit of the flows.

References
----------
.. [1] ``PROBLEM.md`` section 4; ``models/bnb.md`` (the branch-and-bound);
   ``models/rooted_milp.md`` (the MILP).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from ..core.contract import progress
from ..core.contract.result import Termination
from ..core.contract.solution import Solution, Status
from ..core.instance.instance import Instance, NodeId
from ..core.tree.evaluate import evaluate
from ..dispatch import resolve_root, solve

__all__ = ["Verdict", "Certificate", "certify", "compare", "CERTIFY_RTOL"]

CERTIFY_RTOL = 1e-9
#: The MILP as certify runs it, the model alone, with none of the shared code's bounds
#: (no bound-first shortcut, no Gomory-Hu row, no pruning by bounds), so that the two
#: proofs share no bound, reduction or shortcut (the bnb has its own; tests/test_certify.py).
MILP_ALONE = {"shortcut": False, "gomory_hu_cut": False, "prune": False}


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
    """

    verdict: Verdict
    reason: str
    milp: Solution
    bnb: Solution
    rtol: float = CERTIFY_RTOL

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
            "results": {name: sol.to_dict() for name, sol in self.results.items()},
        }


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
    proven = [name for name, sol in results.items() if sol.status == Status.OPTIMAL]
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
    return Certificate(Verdict.UNPROVEN, f"not proven by {' and '.join(open_)}: {gaps}", milp, bnb, rtol)


def certify(
    instance: Instance,
    *,
    root: NodeId | str | None = None,
    time_limit: float | None = None,
    seed: int | None = None,
    rtol: float = CERTIFY_RTOL,
    milp_options: dict[str, Any] | None = None,
    bnb_options: dict[str, Any] | None = None,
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
        Seconds for *each* method.
    rtol : float
        Relative tolerance of the comparison (default 1e-9).

    Returns
    -------
    Certificate

    Examples
    --------
    >>> from milp_topo import read_instance
    >>> cert = certify(read_instance("instances/paper_example.json"))
    >>> str(cert.verdict), round(cert.objective, 6)
    ('certified', 1.85)
    """
    r = resolve_root(instance, root, seed)
    progress.reset(note="milp 1/2")
    milp = solve(
        instance,
        method="milp",
        root=r if r == "best" else instance.nodes[r],
        seed=seed,
        time_limit=time_limit,
        **{**MILP_ALONE, **(milp_options or {})},
    )
    progress.reset(note="bnb 2/2")
    bnb = solve(
        instance,
        method="bnb",
        root=r if r == "best" else instance.nodes[r],
        seed=seed,
        time_limit=time_limit,
        **(bnb_options or {}),
    )
    if r == "best" and milp.root != bnb.root:
        # Ties between roots: compare values, with each tree re-evaluated at its own root.
        return _compare_best(instance, milp, bnb, rtol)
    return compare(instance, milp, bnb, rtol=rtol)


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
