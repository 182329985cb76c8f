"""The repair's kept steps (a Pareto sweep's) give the trees the repair gives without them."""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.core.tree.parent_array import is_rooted_tree
from milp_topo.core.tree.state import TreeState
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.heuristics import repair_memo
from milp_topo.heuristics.paper.greedy import greedy_tree
from milp_topo.heuristics.repair import repair
from milp_topo.heuristics.repair_memo import RepairMemo
from tests.cases import random_tree


def _near_initial(rng, inst, root):
    """``Gi`` with a few random subtree moves: few hops, so the team budget binds the degree step too."""
    parent = inst.initial_parent(root).copy()
    for _ in range(int(rng.integers(1, 6))):
        v, u = (int(x) for x in rng.integers(inst.n, size=2))
        tree = parent.copy()
        tree[v] = u
        if v != root and is_rooted_tree(tree):
            parent = tree
    return parent


def _case(seed: int):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(6, 30))
    inst = paper_instance(n, seed, int(rng.choice([1, 2, 3, 5])))
    if seed % 3 == 2:
        inst = inst.with_limits(default_max_degree=int(rng.integers(2, 4)))  # degree steps: never kept
    root = inst.root_index()
    top = int(rng.integers(n, 3 * n))
    # Budgets down as a sweep makes them, then some back up (a kept team step must not apply there).
    budgets = [n * n, *range(top, -1, -max(1, top // 6)), *rng.integers(0, top, size=3).tolist()]
    trees = [random_tree(rng, n, root), _near_initial(rng, inst, root)]
    return inst, root, budgets, trees


def _repairs(inst, root, budgets, trees, sweep):
    out = []
    for b in budgets:
        point = inst.with_limits(max_total_hops=int(b))
        point.memo.sweep = sweep
        work = point.normalized
        for tree in [*trees, greedy_tree(work, root).parent]:
            out.append(repair(point, tree))
    return out


def _same(a, b):
    return all(
        (x is None and y is None) or (x is not None and y is not None and np.array_equal(x, y))
        for x, y in zip(a, b, strict=True)
    )


@pytest.mark.parametrize("seed", range(16))
def test_a_sweep_with_kept_steps_repairs_as_the_repair_alone(seed):
    inst, root, budgets, trees = _case(seed)
    sweep: dict = {}
    fast = _repairs(inst, root, budgets, trees, sweep)
    slow = _repairs(inst, root, budgets, trees, None)
    assert _same(fast, slow)


def test_the_kept_steps_are_followed(monkeypatch):
    """Not vacuous: the later repairs of a sweep follow kept steps, and some reach None (gave up) or more steps."""
    followed = 0
    real = RepairMemo.step

    def counted(self, parent, budget):
        nonlocal followed
        known, after = real(self, parent, budget)
        followed += known
        return known, after

    monkeypatch.setattr(RepairMemo, "step", counted)
    for seed in range(16):
        inst, root, budgets, trees = _case(seed)
        _repairs(inst, root, budgets, trees, {})
    assert followed > 100


def test_a_kept_team_step_is_not_followed_within_the_team_budget(monkeypatch):
    """The hops check matters: without it the repairs at the budgets going back up differ."""
    monkeypatch.setattr(repair_memo, "TEAM", "team-unchecked")  # every kept step is then taken as a budget step
    differ = 0
    for seed in range(16):
        inst, root, budgets, trees = _case(seed)
        differ += not _same(_repairs(inst, root, budgets, trees, {}), _repairs(inst, root, budgets, trees, None))
    assert differ > 0


def test_a_memo_serves_one_instance_and_keeps_at_most_its_bytes():
    inst, root, budgets, trees = _case(0)
    other = paper_instance(inst.n, 99, 2)
    memo = RepairMemo()
    memo.claim(inst, root)
    assert memo.serves(inst.with_limits(max_total_hops=3), root)  # the team budget aside
    assert not memo.serves(other, root) and not memo.serves(inst, (root + 1) % inst.n)
    memo.keep(trees[0], repair_memo.BUDGET, 5, trees[1])
    assert len(memo) == 1 and memo.step(trees[0], 0)[0]
    memo.claim(other, root)  # another instance: the steps are dropped
    assert len(memo) == 0 and not memo.step(trees[0], 0)[0]
    small = RepairMemo(max_bytes=3 * trees[0].nbytes)
    for t in [*trees, *(random_tree(np.random.default_rng(s), inst.n, root) for s in range(5))]:
        small.keep(t, repair_memo.TEAM, 10, None)
    assert len(small) == 1


@pytest.mark.parametrize("seed", range(6))
def test_a_small_memo_repairs_the_same(seed, monkeypatch):
    monkeypatch.setattr(repair_memo.RepairMemo.__init__, "__defaults__", (40 * 8 * 30,))
    inst, root, budgets, trees = _case(seed)
    assert _same(_repairs(inst, root, budgets, trees, {}), _repairs(inst, root, budgets, trees, None))


def _degree_cases():
    """Small trees over a degree limit, near ``Gi``: their degree step may depend on the team budget."""
    for seed in range(400):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(6, 16))
        inst = paper_instance(n, seed, int(rng.choice([1, 2, 3, 5])))
        inst = inst.with_limits(default_max_degree=int(rng.integers(2, 4)))
        root = inst.root_index()
        tree = _near_initial(rng, inst, root)
        state = TreeState(inst.normalized, tree)
        if state.degree_violators() and not state.budget_violators():
            yield inst, root, tree, state.total_hops


def test_a_degree_step_is_not_kept_it_reads_the_team_budget():
    """(Kept as a team step, it made the repairs of seeds 101, 154, 234, 264 and 366 differ.)"""
    cases = list(_degree_cases())
    assert len(cases) >= 40
    for inst, root, tree, hops in cases:
        for budgets in ([hops + 2, hops], [hops + 1, max(hops - 1, 0)], [inst.n * inst.n, hops]):
            assert _same(_repairs(inst, root, budgets, [tree], {}), _repairs(inst, root, budgets, [tree], None))
