"""Roots whose problem another root's contains: ``root="best"`` solves one root per class.

**Lemma (a forced root).** Let ``s`` be non-moving in every tree feasible for root
``r`` (``s`` in :func:`~milp_topo.core.bounds.nonmoving.forced_nonmoving` of ``r``).
Then every tree feasible for ``r`` is feasible for ``s``, with the same movement of
every robot, so ``opt(s) <= opt(r)``.

*Proof.* Take a tree ``Gf`` feasible for ``r`` and its non-moving set ``N``
(``PROBLEM.md`` section 3). ``N`` is closed under ``Gf`` parents towards ``r``, so it
is a subtree of ``Gf`` containing ``r``, and each of its edges ``(v, parent(v))`` is
also a ``Gi`` edge: the same subtree in both trees. ``s`` is in ``N``, so for every
``v`` in ``N`` the path to ``s`` runs inside ``N``, in ``Gi`` as in ``Gf``: its
parent towards ``s`` is the same in both and lies in ``N``. So ``N`` meets the
definition for root ``s`` and lies in the largest such set ``N_s``; the same argument
from ``s`` (``r`` is in ``N`` and so in ``N_s``) gives ``N_s`` in ``N``: ``N_s = N``.
A moving robot's anchor is its nearest ``Gf`` ancestor in ``N``, which is the point
where every ``Gf`` path from it into the subtree ``N`` enters ``N``, towards ``r`` or
towards ``s`` alike; eq. 5 then gives it the same movement. The budgets, the team
budget and the degree limits (a node's tree degree) do not depend on the root. ∎

So the roots form a preorder (``r -> s`` when ``s`` is forced for ``r``); every root
reaches a sink class of its condensation, and a sink class's roots are the same
problem. For an exact method the least optimum over all roots is the least over one
root per sink class, and a valid bound of that root bounds every root that reaches
it. (A heuristic's tree at a dominated root is also feasible at the root above it,
but the heuristic need not find it there, so :class:`~milp_topo.dispatch.RootSearch`
uses this for exact methods only.)

References
----------
.. [1] ``PROBLEM.md`` sections 3, 4 (fact 5) and 6; ``models/exact_speed.md`` section 4.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..contract.result import Deadline
from ..instance.instance import Instance
from .nonmoving import forced_nonmoving

__all__ = ["RootClasses", "root_classes"]


@dataclass(frozen=True)
class RootClasses:
    """One root to solve per class, and every other root with the root whose problem contains its own.

    Attributes
    ----------
    kept : tuple of int
        The roots to solve (indices), in increasing index.
    dominated : dict of int to int
        Root -> a kept root whose feasible trees include all of its own (so its
        optimum is not below that root's).
    complete : bool
        False when the deadline stopped the forced sets before every root (the
        roots not reached are kept).
    """

    kept: tuple[int, ...]
    dominated: dict[int, int]
    complete: bool


def root_classes(instance: Instance, *, deadline: Deadline, prefer: Sequence[int] = ()) -> RootClasses:
    """The roots ``root="best"`` must solve: one per sink class of the forced-root preorder.

    Parameters
    ----------
    instance : Instance
    prefer : sequence of int
        Roots to keep for their class when they are in a sink class (e.g. a root
        already solved); otherwise a class keeps its least index.
    deadline : Deadline
        Each root's forced set is ``O(n^2)``; when the deadline passes, the roots not
        reached keep no edge (they are kept).

    Returns
    -------
    RootClasses

    Examples
    --------
    >>> from milp_topo import read_instance
    >>> from milp_topo.core.contract.result import Deadline
    >>> classes = root_classes(read_instance("instances/paper_example.json"), deadline=Deadline.never())
    >>> classes.kept, len(classes.dominated)
    ((0,), 5)
    """
    n = instance.n
    forced = np.zeros((n, n), dtype=bool)  # forced[r, s]: s stays in every tree feasible for root r
    complete = True
    for r in range(n):
        if deadline.expired():
            complete = False
            forced[np.arange(r, n), np.arange(r, n)] = True  # the roots not reached: no edge, kept
            break
        forced[r] = forced_nonmoving(instance, r)
        forced[r, r] = True
    groups, group = np.unique(forced, axis=0, return_inverse=True)
    if len(groups) <= CLOSURE_MAX_GROUPS:
        cls, target = _classes_by_closure(groups, group.ravel())
    else:
        cls, target = _classes_by_scipy(forced)
    rep: dict[int, int] = {}
    for r in [*prefer, *range(n)]:  # the preferred roots first, then the least index
        if cls[r] == target[r]:  # r is in a sink class
            rep.setdefault(int(target[r]), int(r))
    dominated = {r: rep[int(target[r])] for r in range(n) if rep[int(target[r])] != r}
    kept = tuple(r for r in range(n) if r not in dominated)
    return RootClasses(kept, dominated, complete)


#: Most distinct forced sets for the numpy closure; past it scipy's strong components
#: (whose import, 0.4-0.9 s measured, is small against the forced sets at that size).
CLOSURE_MAX_GROUPS = 1500


def _classes_by_closure(groups: np.ndarray, group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each root's class and the sink class it reaches, by the transitive closure in numpy.

    Roots with the same forced set are in one class (each is in the other's set: a root
    is in its own), so the graph is contracted to the ``k`` distinct sets first; the
    closure is ``log2(k)`` boolean products.  Why not scipy's strong components here:
    importing ``scipy.sparse.csgraph`` takes 0.4-0.9 s (it loads ``scipy.sparse.linalg``),
    more than everything else a ``--root best`` under a 2 s limit can spare, and nothing
    else in a solve imports scipy.  Both give the same classes (``tests/test_root_dominance.py``).
    """
    k, n = groups.shape
    member = np.zeros((n, k), dtype=np.float32)
    member[np.arange(n), group] = 1.0
    reach = (groups.astype(np.float32) @ member) > 0  # reach[g, h]: a root of g forces one of h
    while True:
        wider = (reach.astype(np.float32) @ reach.astype(np.float32)) > 0
        if np.array_equal(wider, reach):
            break
        reach = wider
    mutual = reach & reach.T
    _, label = np.unique(mutual, axis=0, return_inverse=True)
    label = label.ravel()
    sink = ~(reach & ~reach.T).any(axis=1)
    target = np.where(sink, label, label[np.argmax(reach & sink[None, :], axis=1)])
    return label[group], target[group]


def _classes_by_scipy(forced: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_classes_by_closure` by scipy's strong components, walking the condensation to a sink."""
    from scipy.sparse import csr_matrix  # lazily: a small solve does not load scipy
    from scipy.sparse.csgraph import connected_components

    n = len(forced)
    src, dst = np.nonzero(forced & ~np.eye(n, dtype=bool))
    graph = csr_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(n, n))
    _, label = connected_components(graph, directed=True, connection="strong")
    leaves = label[src] != label[dst]  # edges out of a class
    sink = np.ones(label.max() + 1, dtype=bool)
    sink[label[src[leaves]]] = False
    step = {int(label[a]): int(label[b]) for a, b in zip(src[leaves], dst[leaves], strict=True)}
    target = np.empty(n, dtype=np.int64)
    for r in range(n):
        c = int(label[r])
        while not sink[c]:  # down the condensation (acyclic) to a sink class
            c = step[c]
        target[r] = c
    return label, target
