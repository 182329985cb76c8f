"""Every tolerance of the package, named once, with what it compares and why its value.

All are relative: flows may be given in any unit (bit/s, Mbit/s, shares), and every
method works on :attr:`~milp_topo.core.instance.instance.Instance.normalized`
(largest requirement 1), so no comparison may use an absolute threshold.  A
traffic is zero only when every flow is, so "relative to a traffic" is well defined.

The one rule of optimality is :data:`PROOF_RTOL`; two traffics are the same when
they are within :data:`SAME_TRAFFIC_RTOL`.  Both are ``1e-9``: far above the
rounding of an ``O(n^2)`` float sum of non-negative terms (``n eps``, about
``1e-13`` at n = 1000) and below any difference between two trees a user would
tell apart: one part in a billion of the traffic.  Trees that differ by less (flows
below a billionth of the traffic relayed once more or less) count as equal.

Examples
--------
>>> from milp_topo.core import tolerances as tol
>>> tol.proves(2.0 - 1e-12, 2.0), tol.proves(1.9, 2.0)
(True, False)
>>> tol.same_traffic(1.0, 1.0 + 1e-10), tol.cheaper(1.0 - 1e-6, 1.0)
(True, True)
"""

from __future__ import annotations

import math

__all__ = [
    "PROOF_RTOL",
    "SAME_TRAFFIC_RTOL",
    "IMPROVEMENT_RTOL",
    "CUTOFF_RTOL",
    "PRUNE_RTOL",
    "AGREE_RTOL",
    "SEARCH_RTOL",
    "MAX_FLOW_RTOL",
    "CUT_SUM_SLACK",
    "CEILING_SLACK",
    "FILTER_RTOL",
    "BOUND_SOURCE_MARGIN",
    "MULTIPLIER_GAIN_RTOL",
    "proves",
    "same_traffic",
    "cheaper",
    "agrees",
]

#: A valid lower bound at least ``cost (1 - PROOF_RTOL)`` proves a tree of that cost
#: optimal.  Used by the status rule (:func:`~milp_topo.core.contract.solution.bound_meets`),
#: the bound cascade's early stop, the method ``lns``'s stop and the mission's status.
PROOF_RTOL = 1e-9

#: Two trees whose traffic differs by at most this, relative to the reference, have the
#: same traffic (``PROBLEM.md`` section 10): the cost-neutral pass, the fewest-hops
#: stage's traffic row, ties between mission sequences and between Pareto points, and
#: ``certify``'s agreement of two proven optima.
SAME_TRAFFIC_RTOL = 1e-9

#: A search replaces its current tree only by one cheaper by this fraction (of the
#: larger of the current cost and the bound): the method ``lns`` and its sub-solves'
#: cutoff.  Equal to :data:`SAME_TRAFFIC_RTOL`: a "better" tree of the same traffic
#: would only spend moves.
IMPROVEMENT_RTOL = 1e-9

#: HiGHS's objective cutoff sits this far above the incumbent, so that the MIP start
#: itself stays admissible (HiGHS compares to its own feasibility tolerances).
CUTOFF_RTOL = 1e-9

#: A placement is dropped from the model only when its lower bound exceeds the
#: incumbent by this much: a placement the optimum may use is never dropped by rounding.
PRUNE_RTOL = 1e-9

#: A method's reported objective and the evaluator's cost of its tree (or HiGHS's
#: objective and the cost of its vector) must agree to this.  Looser than
#: :data:`PROOF_RTOL`: HiGHS's objective carries its own feasibility tolerance
#: (``1e-7`` on the rows), which the vector's exact cost does not.
AGREE_RTOL = 1e-6

#: Heuristic moves count as improving only when they lower the traffic by more than
#: this: guards the local searches against cycling on float noise (an incremental
#: delta carries ``n eps`` of rounding), small enough to take every real improvement.
SEARCH_RTOL = 1e-12

#: A max-flow's cut value and its flow may differ by this much (the flow's float sum)
#: for the cut to be certified minimal (Gomory-Hu trees, budget-aware cuts).
MAX_FLOW_RTOL = 1e-12

#: A cut's value is a float sum and may come out this much low.  The flow still missing
#: after a round of the scaled max-flow (:class:`~milp_topo.core.bounds.min_cut.FlowNetwork`)
#: is inflated by it, so the next round never asks for less than the truth.
CUT_SUM_SLACK = 1e-9

#: A bound stage is skipped when a cheap upper bound on its value (its ceiling) is below
#: the bound so far by at least this: two float sums of one quantity (the best star's
#: traffic and a Gomory-Hu tree that is that star) may differ in their last digits.
CEILING_SLACK = 1e-12

#: The cost-neutral pass computes a single move's traffic change from distances (with
#: cancellation in the float sums) and checks it exactly when within this of 0.
FILTER_RTOL = 1e-6

#: A bound stage must exceed the best bound so far by this to be named the source (its
#: value counts either way), so the name does not depend on the unit.
BOUND_SOURCE_MARGIN = 1e-12

#: The placement split bound's search over its multipliers counts a value as higher than
#: another only when it is by more than this.  Its values are piecewise linear in the
#: multipliers, with flat stretches (two parts trading one pair's charge), so exact ties
#: are common, and the last digits of two tied values differ with the unit (each
#: evaluation is a float sum over certified max-flows, each within ``MAX_FLOW_RTOL``):
#: an exact comparison let the unit choose the search's path (hotspot n = 60, issue 28:
#: the bound moved by 3.7e-5 between the flows and the flows times 3).  A hundred times
#: that noise, and a tenth of :data:`PROOF_RTOL`: a gain smaller than this cannot matter.
MULTIPLIER_GAIN_RTOL = 1e-10


def proves(bound: float, cost: float) -> bool:
    """True when a valid lower ``bound`` proves a tree of this ``cost`` optimal (:data:`PROOF_RTOL`)."""
    return bound >= cost * (1.0 - PROOF_RTOL)


def same_traffic(a: float, b: float, *, rtol: float = SAME_TRAFFIC_RTOL) -> bool:
    """True when two traffics are equal within ``rtol`` of the larger."""
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def cheaper(a: float, b: float, *, rtol: float = SAME_TRAFFIC_RTOL) -> bool:
    """True when traffic ``a`` is below ``b`` by more than ``rtol`` of ``b``."""
    return a < b * (1.0 - rtol)


def agrees(a: float | None, b: float | None) -> bool:
    """True when two values of one objective agree to :data:`AGREE_RTOL` (two zeros agree; ``None`` never does).

    Examples
    --------
    >>> agrees(1.0, 1.0 + 1e-9), agrees(1.0, 1.001), agrees(0.0, 0.0), agrees(None, 1.0)
    (True, False, True, False)
    """
    return a is not None and b is not None and math.isclose(a, b, rel_tol=AGREE_RTOL, abs_tol=0.0)
