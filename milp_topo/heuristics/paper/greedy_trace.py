"""The greedy's steps kept from one team budget to the next (the Pareto sweep).

A team budget sweep (:func:`milp_topo.experiments.pareto.pareto_frontier`) runs
Algorithm 5 on the same instance at budgets ``B_0 > B_1 > ...``; only the team
budget changes.  The greedy at a budget ``B <= B'`` makes the same first steps as
the greedy at ``B'`` for as long as each of them fits ``B``:

**Claim.** Let the run at ``B'`` make the attachments ``(u_0, v_0), (u_1, v_1), ...``,
with ``H_t`` the team's (``G'``-anchored) hops before step ``t`` and ``m_t`` the
movement of step ``t``.  If ``H_i + m_i <= B`` for every ``i <= t``, the run at ``B``
makes the same attachments ``0..t``, from the same states.

**Proof.** By induction on ``t``.  Before step ``t`` both runs are in the same state
(the working tree, the sums ``C`` and ``s``, the cost: the same operations in the
same order, so the same floating-point values).  The candidates' traffic ``delta``
and movements do not depend on the budget; a candidate is allowed at ``B`` iff it
is allowed at ``B'`` and ``H_t + m <= B`` (the team budget is the only term of the
mask that differs, and it is monotone in the budget), so the set allowed at ``B``
is a subset of the one at ``B'``.  ``(u_t, v_t)`` is in it (``H_t + m_t <= B``) and
is the least over the larger set, so the least value ``best`` over the smaller set
is the same number.  The step takes the first candidate, in the fixed order, whose
value is within ``RTOL`` of ``best``: the smaller set's such candidates are among the
larger set's, whose first one is ``(u_t, v_t)``, which is in the smaller set.  So the
run at ``B`` takes ``(u_t, v_t)`` too, and both reach the same next state.  QED.

So the run at ``B`` starts from the state before the first step that does not fit
``B``, kept by the run at ``B'`` (:class:`GreedyTrace`); only its work counts differ
(:attr:`~milp_topo.heuristics.paper.greedy.GreedyResult.feasible_pairs` counts the
pairs allowed at ``B``), and they are counted again from each kept step's movements.
A trace is used only for the same instance (flows, budgets, degree limits,
``Gi``, root) at a budget at most the one it was made at.

What is kept: per step the attachment, its movement, the hops before it, the cost
and the evaluation count after it, and how many pairs were allowed per movement
(a cumulative histogram); and the sums ``C`` (only the entries a later step reads:
rows of the nodes not yet placed, columns of the tree's members) and ``s`` before
every ``stride``-th step, at most :data:`TRACE_BYTES` in all (between two kept
states the steps are replayed, the same operations in the same order).  Tested
against the greedy without a trace in ``tests/test_greedy_trace.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...core.instance.instance import Instance
from .greedy_sums import CandidateSums
from .selection import MovingSets
from .working import WorkingTree

__all__ = ["GreedyTrace", "GreedyState", "TRACE_BYTES"]

#: The most bytes a trace keeps in saved states (about ``sum_t |unplaced| |tree|`` floats
#: for every state kept: 8 MB at n = 200; at n = 1000 every tenth or so is kept).
TRACE_BYTES = 64 << 20


@dataclass
class GreedyState:
    """The greedy's state before a step: the working tree, the sums, the cost and the counts."""

    sets: MovingSets
    tree: WorkingTree
    sums: CandidateSums  # C[u, v] = sum_{w in tree} S[u, w] d(v, w) for unplaced u and members v; s[u]
    cost: float
    unplaced: list[int]
    evaluations: int
    feasible_pairs: int
    attach_order: list[tuple[int, int]]


@dataclass(frozen=True)
class _Step:
    u: int
    v: int
    move: int
    hops_before: int
    cost_after: float
    evaluations_after: int
    allowed: np.ndarray  # allowed[m]: pairs allowed but for the team budget with movement <= m


class GreedyTrace:
    """The steps of the last greedy run of a sweep, and states to resume from (see the module's proof).

    Filled and read by :func:`~milp_topo.heuristics.paper.greedy.greedy_tree`;
    one trace serves one instance (its team budget aside) and one root.
    """

    def __init__(self, max_bytes: int = TRACE_BYTES) -> None:
        self.max_bytes = int(max_bytes)
        self._key: tuple | None = None
        self._budget = math.inf  # the budget of the run the steps are from
        self._steps: list[_Step] = []
        self._saved: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}  # step -> (rows, C entries, s)
        self._stride = 1
        self._sets: MovingSets | None = None
        self._dist: np.ndarray | None = None
        self._start: tuple[list[int], float] | None = None  # members before step 0, cost before step 0

    # -- which runs may use it ------------------------------------------------------------

    @staticmethod
    def _fingerprint(instance: Instance, root: int) -> tuple:
        return (
            int(root),
            instance.n,
            instance.sym_flows,
            instance.budget_caps(),
            instance.degree_caps(),
            instance.initial_parent(root),
        )

    def fits(self, instance: Instance, root: int) -> bool:
        """True if the trace is of this instance and root, at a team budget at least ``instance``'s."""
        if self._key is None:
            return False
        budget = math.inf if instance.max_total_hops is None else instance.max_total_hops
        if budget > self._budget:
            return False
        mine, theirs = self._key, self._fingerprint(instance, root)
        return mine[:2] == theirs[:2] and all(np.array_equal(a, b) for a, b in zip(mine[2:], theirs[2:], strict=True))

    # -- recording ---------------------------------------------------------------------------

    def begin(self, instance: Instance, root: int, state: GreedyState) -> None:
        """Start a new trace from a fresh run's state before its first step."""
        self._key = self._fingerprint(instance, root)
        self._budget = math.inf if instance.max_total_hops is None else instance.max_total_hops
        self._steps = []
        self._saved = {}
        self._sets = state.sets
        self._start = (list(state.tree.members), state.cost)
        k, m0 = len(state.unplaced), len(state.tree.members)
        planned = 8 * sum((k - t) * (m0 + t) for t in range(k))  # the C entries of every state
        self._stride = max(1, -(-planned // max(self.max_bytes, 1)))

    def keep_from(self, instance: Instance, steps: int) -> None:
        """A run at ``instance``'s budget resumed after ``steps`` kept steps: drop the later ones."""
        self._budget = math.inf if instance.max_total_hops is None else instance.max_total_hops
        del self._steps[steps:]
        for t in [t for t in self._saved if t > steps]:
            del self._saved[t]

    def save(self, state: GreedyState) -> None:
        """Keep the state before the next step when it is a stride step (the sums' read entries)."""
        t = len(self._steps)
        if t % self._stride == 0 and t not in self._saved:
            sums = state.sums
            self._saved[t] = (sums.rows.copy(), sums.block().copy(), sums.s.copy())

    def record(self, u: int, v: int, move: int, hops_before: int, state: GreedyState, allowed: np.ndarray) -> None:
        """Keep one step, made from the state ``state`` is now after it."""
        self._steps.append(_Step(u, v, move, hops_before, state.cost, state.evaluations, allowed))

    def finish(self, tree: WorkingTree) -> None:
        """Keep the run's distance matrix (its members' entries are every later run's, see :meth:`resume`)."""
        self._dist = tree.dist

    def drop(self) -> None:
        """Forget everything (a run stopped before its first step)."""
        self.__init__(self.max_bytes)

    # -- resuming ----------------------------------------------------------------------------

    def shared_steps(self, budget: int | None) -> int:
        """How many of the kept steps a run at ``budget`` makes (the module's claim)."""
        cap = math.inf if budget is None else budget
        for t, step in enumerate(self._steps):
            if step.hops_before + step.move > cap:
                return t
        return len(self._steps)

    def allowed_pairs(self, steps: int, budget: int | None) -> int:
        """The pairs allowed at ``budget`` over the first ``steps`` kept steps (the run's ``feasible_pairs``)."""
        total = 0
        for step in self._steps[:steps]:
            room = len(step.allowed) - 1 if budget is None else budget - step.hops_before
            if room >= 0:
                total += int(step.allowed[min(room, len(step.allowed) - 1)])
        return total

    def resume(self, instance: Instance, steps: int, budget: int | None) -> GreedyState | None:
        """The state before step ``steps`` of the kept run (a saved state, then the steps after it replayed).

        ``None`` when no state at or before that step was kept (a run that made no step).

        The distance matrix is the last run's final one: entries between two
        nodes of the tree at step ``steps`` are their distances in it (trees only
        grow by leaves, and the runs agree up to here), and the other entries are
        never read before they are written (a node's row and column are set when
        it joins the tree).
        """
        earlier = [t for t in self._saved if t <= steps]
        if not earlier or self._sets is None or self._start is None or self._dist is None:
            return None
        sets = self._sets
        t0 = max(earlier)
        tree = WorkingTree(instance, sets)
        tree.dist = self._dist.copy()
        members0, cost0 = self._start
        unplaced = list(sets.active)
        for step in self._steps[:t0]:
            tree.attach(step.u, step.v, step.move, distances=False)
            unplaced.remove(step.u)
        rows, entries, s = self._saved[t0]
        # a run with a trace keeps the movements (its histogram of allowed pairs)
        sums = CandidateSums.from_block(instance, tree, rows, entries, s, moves=True)
        for step in self._steps[t0:steps]:  # replayed as greedy_tree makes them
            old = np.asarray(tree.members)
            j_v = int(np.flatnonzero(old == step.v)[0])  # v's column: members in joining order
            tree.attach(step.u, step.v, step.move, distances=False)
            unplaced.remove(step.u)
            a = int(tree.gprime_anchor[step.u])
            sums.attach(instance, step.u, j_v, tree.dist[step.u, old], a, int(tree.depth[step.u] - tree.depth[a] - 1))
        last = self._steps[steps - 1] if steps else None
        return GreedyState(
            sets=sets,
            tree=tree,
            sums=sums,
            cost=cost0 if last is None else last.cost_after,
            unplaced=unplaced,
            evaluations=0 if last is None else last.evaluations_after,
            feasible_pairs=self.allowed_pairs(steps, budget),
            attach_order=[(st.u, st.v) for st in self._steps[:steps]],
        )
