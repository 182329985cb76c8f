"""The split bound: the distance bound on the heaviest far-apart pairs plus the budget-aware bound on the rest.

References
----------
.. [1] ``PROBLEM.md`` section 4 (facts 4, 5); ``models/bounds.md``.
"""

from __future__ import annotations

import numpy as np

from ..contract.result import NEVER, Deadline
from ..instance.instance import Instance
from .budget_aware import partial_budget_aware_bound
from .distance import least_distances

__all__ = ["SPLIT_QUANTILES", "split_bound", "quantile_threshold"]


#: The heaviest far pairs of :func:`split_bound`, by these quantiles of their flows.
SPLIT_QUANTILES = (0.999, 0.99, 0.95)


def quantile_threshold(values: np.ndarray, q: float) -> float:
    """The ``q``-quantile of ``values`` as one of them: the pairs at or above it are the heavy ones.

    numpy's ``"higher"`` method: the value at index ``ceil((N - 1) q)`` of the sorted
    ``values``.  ``values >= threshold`` is then the same set as with the default linear
    interpolation computed exactly (no value lies strictly between the two it
    interpolates), but it depends only on the order of the values: an interpolated
    threshold may fall on a value or off it by one ulp when the flows are scaled, and the
    set with it (issue 28).  Scaling keeps the order, so the set does not depend on the unit.

    Examples
    --------
    >>> v = np.array([1.0, 2.0, 3.0, 4.0])
    >>> quantile_threshold(v, 0.5), quantile_threshold(v * 3e-7, 0.5) == 3 * 3e-7
    (3.0, True)
    """
    return float(np.quantile(values, q, method="higher"))


def split_bound(instance: Instance, root: int, *, deadline: Deadline = NEVER) -> tuple[float, bool]:
    """The distance bound on the heaviest far-apart pairs plus the budget-aware bound on the rest: ``(value, exact)``.

    ``T`` is linear in the requirements: for ``S = S1 + S2`` (both non-negative),
    ``T_S(Gf) = T_S1(Gf) + T_S2(Gf)`` for every tree, so a bound on each part bounds the
    sum.  ``S1`` takes pairs with ``L(a, b) >= 2`` (:func:`distance_bound`'s lemma:
    ``d_Gf >= L`` in every feasible tree), where ``T_S1 >= sum S1 L`` exactly; ``S2``, the
    rest, gets :func:`partial_budget_aware_bound`.  Why: a cut bound charges a heavy pair
    about one edge (its ends are adjacent in the Gomory-Hu tree) even when the budgets
    keep them ``L`` apart.  Measured on hotspot traffic (``make_instance``, seed 0, h_max
    10): 9.811 against 9.629 at n = 200, where the optimum is 9.913; 27.220 against 27.149
    at n = 1000.  ``S1`` is the far pairs whose flow is above the ``q``-quantile of the far
    pairs' flows, for each ``q`` of :data:`SPLIT_QUANTILES`; the best is returned.
    ``exact`` is false when a deadline cut the budget-aware part short.

    Raises
    ------
    TimeUp
        When ``deadline`` has passed before it starts.
    """
    deadline.check()
    if instance.n <= 2:
        return 0.0, True
    S = instance.normalized.sym_flows
    L = least_distances(instance, root)
    far = (L >= 2) & (S > 0)
    if not far.any():
        return 0.0, True
    weights = S[far]
    best, exact = 0.0, True
    for q in SPLIT_QUANTILES:
        if deadline.expired():  # keep the splits done
            exact = False
            break
        heavy = far & (S >= quantile_threshold(weights, q))
        part1 = 0.5 * float((S[heavy] * L[heavy]).sum())  # both orders of every pair
        part2, done = partial_budget_aware_bound(instance, root, deadline=deadline, sym_flows=np.where(heavy, 0.0, S))
        best = max(best, part1 * instance.flow_scale + part2)
        exact = exact and done
        del heavy
    return best, exact
