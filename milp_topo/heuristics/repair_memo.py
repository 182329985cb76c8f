"""The repair's steps kept from one team budget to the next (the Pareto sweep).

A team budget sweep (:func:`milp_topo.experiments.pareto.pareto_frontier`)
repairs a greedy tree at every budget ``B_0 > B_1 > ...``, and the repairs meet:
at n = 200, 2864 of the 5060 trees the sweep's repairs passed through had been
passed through at the budget before.  From a tree the repair has seen, it takes
the same steps again (below), so it follows the kept steps instead of choosing
them again (:func:`milp_topo.heuristics.repair_team.best_team_move`: about
1.5 ms a step at n = 200).

**Claim.** Let the repair, run on an instance at a team budget ``B``, take from
a tree ``T`` with total hops ``H`` a budget step (``T`` has a node over its own
budget) or a team step (no node over its budget or degree limit, and ``H > B``)
to the tree ``T'`` (or give up, ``None``).  Then the repair of the same instance
at any team budget ``B'`` takes from ``T`` a step of the same kind, to ``T'``,
when the step is a budget step, or a team step with ``H > B'``.

**Proof.** Which step the repair takes from ``T`` depends on the nodes over their
budget and over their degree limit (neither depends on the team budget) and
then on whether ``H`` exceeds the team budget: so a budget step stays a budget
step, and a team step stays a team step when ``H > B'``.  Neither step reads
the team budget: the budget step (``_fix_budget`` in :mod:`milp_topo.heuristics.repair`)
reads the tree, the traffic, the budgets and the degree limits; the team step
(:func:`~milp_topo.heuristics.repair_team.best_team_move`) the move that lowers
``H`` the most, its traffic and the degree limits.  Both are deterministic, so
both give ``T'``.  QED.  (The degree step reads the team budget: it is not kept.)

So :class:`RepairMemo` keeps, per tree, the kind of step, ``H`` and ``T'``, and
serves one instance but for its team budget (its flows, budgets, degree limits
and ``Gi`` at the root are checked).  A repair that follows kept steps counts
them as steps and checks its deadline after each, as it does for its own.  At
most :data:`MEMO_BYTES` are kept (then no more steps are added).  Tested
against the repair without a memo in ``tests/test_repair_memo.py``.
"""

from __future__ import annotations

import numpy as np

from ..core.instance.instance import Instance

__all__ = ["RepairMemo", "MEMO_BYTES", "BUDGET", "TEAM"]

#: The most bytes of trees a memo keeps (two parent arrays a step: 16 MB at n = 200 for a
#: whole sweep; at n = 2000 about 2000 steps fit).
MEMO_BYTES = 64 << 20

BUDGET, TEAM = "budget", "team"  # the kinds of step kept


class RepairMemo:
    """The repair's budget and team steps on one instance (its team budget aside), by tree.

    Examples
    --------
    >>> from milp_topo.generators.paper_instances import paper_instance
    >>> inst = paper_instance(6, 0, 2)
    >>> memo = RepairMemo()
    >>> memo.serves(inst, 0)
    False
    """

    def __init__(self, max_bytes: int = MEMO_BYTES) -> None:
        self.max_bytes = int(max_bytes)
        self._key: tuple | None = None
        self._steps: dict[bytes, tuple[str, int, np.ndarray | None]] = {}
        self._bytes = 0

    @staticmethod
    def _fingerprint(instance: Instance, root: int) -> tuple:
        work = instance.normalized
        return (
            int(root),
            instance.n,
            work.sym_flows,
            instance.budget_caps(),
            instance.degree_caps(),
            instance.initial_parent(root),
        )

    def serves(self, instance: Instance, root: int) -> bool:
        """True if the kept steps are of this instance (but for its team budget) and root."""
        if self._key is None:
            return False
        mine, theirs = self._key, self._fingerprint(instance, root)
        return mine[:2] == theirs[:2] and all(np.array_equal(a, b) for a, b in zip(mine[2:], theirs[2:], strict=True))

    def claim(self, instance: Instance, root: int) -> None:
        """Serve this instance and root from now on (the steps kept for another are dropped)."""
        if not self.serves(instance, root):
            self._key = self._fingerprint(instance, root)
            self._steps = {}
            self._bytes = 0

    def step(self, parent: np.ndarray, budget: int | None) -> tuple[bool, np.ndarray | None]:
        """``(known, next tree)``: the kept step from ``parent`` when it holds at team budget ``budget``.

        ``known`` is False when no step from ``parent`` is kept, or the kept one is a
        team step and ``parent``'s hops are within ``budget`` (the module's claim).
        """
        kept = self._steps.get(parent.tobytes())
        if kept is None:
            return False, None
        kind, hops, after = kept
        if kind == TEAM and (budget is None or hops <= budget):
            return False, None
        return True, after

    def keep(self, parent: np.ndarray, kind: str, hops: int, after: np.ndarray | None) -> None:
        """Keep the step of kind ``kind`` from ``parent`` (``hops`` in all) to ``after`` (``None``: gave up)."""
        size = 2 * parent.nbytes
        if self._bytes + size > self.max_bytes:
            return
        key = parent.tobytes()
        if key not in self._steps:
            self._steps[key] = (kind, int(hops), None if after is None else np.array(after, dtype=np.int64))
            self._bytes += size

    def __len__(self) -> int:
        return len(self._steps)
