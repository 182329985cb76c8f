"""Stay sets: the non-moving sets a feasible tree can have (``models/bnb.md`` section 1).

Every feasible final tree ``Gf`` has a non-moving set ``N``: a subtree of ``Gi``
that contains the root and is closed under ``Gi`` parents (``PROBLEM.md``
section 3).  Nodes that cannot move (budget 0, or a ``Gi`` descendant ``c`` with
``h(c) < d_Gi(c, v)``, fact 5) are in every ``N``.
"""

from __future__ import annotations

import numpy as np

from ...core.instance import Instance
from .problem import Problem

__all__ = ["forced_stay", "stay_sets", "forced_of", "enumerate_stay_sets"]


def forced_stay(instance: Instance, root: int) -> np.ndarray:
    """Nodes that are non-moving in every feasible tree for ``root``.

    ``v`` must stay if it is the root, if ``h(v) = 0`` (a moving node moves at
    least one hop), if some ``Gi`` descendant ``c`` has ``h(c) < d_Gi(c, v)``
    (``PROBLEM.md`` fact 5), or if a ``Gi`` descendant of ``v`` must stay
    (the non-moving set is closed under ``Gi`` parents).

    Returns
    -------
    numpy.ndarray of bool

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], budgets=[0, 3, 0])
    >>> forced_stay(inst, 0).tolist()
    [True, True, True]
    """
    return forced_of(Problem(instance, root))


def forced_of(prob: Problem) -> np.ndarray:
    """:func:`forced_stay` for a :class:`~.problem.Problem`."""
    n = prob.n
    must = np.zeros(n, dtype=bool)
    must[prob.root] = True
    for v in range(n):
        if v == prob.root:
            continue
        below = np.flatnonzero(prob.gi_desc[v])
        if prob.h[v] == 0 or (prob.h[below] < prob.dgi[below, v]).any():
            must[v] = True
    # Close under Gi parents (a node can stay only if its Gi parent stays).
    for v in reversed(prob.gi_order):
        if must[v] and prob.pi[v] >= 0:
            must[prob.pi[v]] = True
    return must


def stay_sets(instance: Instance, root: int) -> list[np.ndarray]:
    """All admissible non-moving sets for ``root``, as boolean masks.

    An admissible set contains :func:`forced_stay`, the root, and with every
    node its ``Gi`` parent.  Every feasible tree's non-moving set is one of them.

    Examples
    --------
    >>> inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], default_budget=None)
    >>> sorted(m.tolist() for m in stay_sets(inst, 0))
    [[True, False, False], [True, True, False], [True, True, True]]
    """
    prob = Problem(instance, root)
    return enumerate_stay_sets(prob, forced_of(prob))


def enumerate_stay_sets(prob: Problem, must: np.ndarray) -> list[np.ndarray]:
    """Every admissible stay set containing ``must``: a stay/move recursion over ``Gi`` breadth-first."""
    order = prob.gi_order[1:]
    out: list[np.ndarray] = []
    current = np.zeros(prob.n, dtype=bool)
    current[prob.root] = True

    def rec(i: int) -> None:
        if i == len(order):
            out.append(current.copy())
            return
        v = order[i]
        if not current[prob.pi[v]]:
            rec(i + 1)  # its Gi parent moves, so it moves
            return
        current[v] = True
        rec(i + 1)
        current[v] = False
        if not must[v]:
            rec(i + 1)

    rec(0)
    return out
