"""The cost-neutral pass as the solution layer calls it: the evaluator's work reused, the same trees.

``neutral_pass`` takes the evaluator's evaluation of the tree (its traffic is the
reference) and returns the evaluator's check of the tree it changed, so the
solution layer evaluates a tree once; ``Gi`` is priced from the evaluator's memo
(``T(Gi)``, shared by a Pareto sweep's points), not evaluated at every call.
Each is checked against the pass as it was: the evaluator called on ``Gi`` and
on the result.
"""

from __future__ import annotations

import numpy as np
import pytest

import milp_topo.core.contract.solution as solution_module
import milp_topo.core.tree.neutral as neutral
from milp_topo.core.contract.result import RawResult, Termination
from milp_topo.core.contract.solution import finalize
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tolerances import SAME_TRAFFIC_RTOL
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.neutral import neutral_pass, undo_neutral_moves
from milp_topo.core.tree.parent_array import random_tree_edges, root_tree
from milp_topo.core.tree.state import TreeState
from milp_topo.generators.paper_instances import random_instance
from tests.cases import random_feasible_tree


def _passive_leaf(seed: int) -> tuple[Instance, np.ndarray]:
    """A leaf that sends and receives nothing, moved elsewhere: a move the pass puts back."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 12))
    edges = random_tree_edges(n, rng)
    pi = Instance.create(list(range(n)), edges, default_budget=None, root=0).initial_parent(0)
    x = int(rng.choice([v for v in range(1, n) if v not in set(pi.tolist())]))
    flows = rng.random((n, n))
    np.fill_diagonal(flows, 0.0)
    flows[x, :] = flows[:, x] = 0.0
    inst = Instance.create(list(range(n)), edges, flows=flows, default_budget=None, root=0)
    final = pi.copy()
    final[x] = int(rng.choice([u for u in range(n) if u not in (x, pi[x])]))
    return inst, final


def _cases():
    for seed in range(40):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(3, 14))
        inst = random_instance(n, seed, hmax=[1, 3, None][seed % 3], density=[0.15, 0.4, 1.0][seed % 3 - 1])
        if seed % 4 == 1:
            inst = inst.with_limits(default_max_degree=int(rng.integers(1, 4)))  # Gi may break it
        if seed % 5 == 2:
            inst = inst.with_limits(max_total_hops=int(rng.integers(0, 6)))
        root = inst.root_index()
        yield inst, random_feasible_tree(inst, root, rng, int(rng.integers(1, 10))), root
    for seed in range(10):
        inst, final = _passive_leaf(seed)
        yield inst, final, 0


def _initial_by_the_evaluator(inst, root, ref):
    """The check as the pass made it before: the evaluator run on ``Gi``."""
    gi = evaluate(inst, inst.initial_parent(root))
    return gi.feasible and abs(gi.cost - ref) <= SAME_TRAFFIC_RTOL * abs(ref)


def test_the_initial_tree_check_is_the_evaluators():
    asked = fits = 0
    for inst, _, root in _cases():
        pi = inst.initial_parent(root)
        gi_cost = evaluate(inst, pi).cost
        for ref in (gi_cost, gi_cost * (1 + 2 * SAME_TRAFFIC_RTOL), gi_cost * (1 + 0.5 * SAME_TRAFFIC_RTOL), 1.0):
            got = neutral._initial_tree_fits(inst, root, pi, ref, SAME_TRAFFIC_RTOL * abs(ref))
            assert got == _initial_by_the_evaluator(inst, root, ref)
            asked += 1
            fits += got
        assert inst.memo.initial_cost[root] == gi_cost  # the evaluator's float, bit for bit
    assert 0 < fits < asked


@pytest.mark.parametrize("with_evaluation", [False, True])
def test_the_pass_gives_the_trees_and_info_it_gave_with_the_evaluator_on_gi(with_evaluation, monkeypatch):
    cases = list(_cases())
    got = []
    for inst, tree, root in cases:
        ev = evaluate(inst, tree) if with_evaluation else None
        kept, info, checked = neutral_pass(inst, tree, root, evaluation=ev)
        got.append((kept, info))
        if info["undone"]:
            assert checked is not None and np.array_equal(checked.parent, kept)
            again = evaluate(inst, kept)
            assert checked.cost == again.cost and checked.total_hops == again.total_hops == info["hops_after"]
        else:
            assert checked is None and np.array_equal(kept, tree)
    # the pass as it was: Gi evaluated at every call
    monkeypatch.setattr(
        neutral, "_initial_tree_fits", lambda inst, root, pi, ref, tol: _initial_by_the_evaluator(inst, root, ref)
    )
    undone = 0
    for (inst, tree, root), (kept, info) in zip(cases, got, strict=True):
        want, want_info = undo_neutral_moves(inst, tree, root)
        assert np.array_equal(kept, want) and info == want_info
        undone += bool(info["undone"])
    assert undone >= 10 and undone < len(cases)


def test_an_evaluation_of_another_tree_is_refused():
    inst, final = _passive_leaf(0)
    with pytest.raises(ValueError, match="not of this tree"):
        neutral_pass(inst, final, 0, evaluation=evaluate(inst, inst.initial_parent(0)))


@pytest.mark.parametrize("seed", range(4))
def test_the_solution_layer_evaluates_each_tree_once(seed, monkeypatch):
    """A tree the pass leaves: one evaluation; a tree it changes: two (the tree, then the pass's result)."""
    calls = []
    real = evaluate

    def counted(inst, tree, **kw):
        calls.append(np.asarray(tree).copy())
        return real(inst, tree, **kw)

    monkeypatch.setattr(solution_module, "evaluate", counted)
    monkeypatch.setattr(neutral, "evaluate", counted)
    inst, final = _passive_leaf(seed)
    sol = finalize(inst, RawResult(parent=final, termination=Termination.COMPLETED), method="greedy", root=0)
    assert sol.info["neutral"]["undone"] and np.array_equal(sol.evaluation.parent, inst.initial_parent(0))
    assert len(calls) == 2
    calls.clear()
    sol = finalize(
        inst, RawResult(parent=sol.evaluation.parent, termination=Termination.COMPLETED), method="greedy", root=0
    )
    assert not sol.info["neutral"]["undone"] and len(calls) == 1


def _large_group_cases():
    """Trees of n = 20-60 with many moves: the local search, whose large groups are built."""
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        n = int(rng.integers(40, 80))
        inst = random_instance(n, seed, hmax=[3, None][seed % 2], density=0.4)
        root = inst.root_index()
        yield inst, random_feasible_tree(inst, root, rng, 6 * n), root


def test_the_filters_prefix_sum_traffic_is_within_its_margin_of_the_edge_form():
    for inst, tree, _ in _large_group_cases():
        cost = TreeState(inst, tree).cost
        assert neutral._may_be_near(tree, inst.sym_flows, cost, 0.0)  # within the margin of itself
        assert not neutral._may_be_near(tree, inst.sym_flows, cost * (1 + 1e-6), 1e-9 * cost)


def test_the_large_group_filter_changes_no_tree(monkeypatch):
    asked = []
    real = neutral._may_be_near

    def counted(*args):
        asked.append(real(*args))
        return asked[-1]

    monkeypatch.setattr(neutral, "_EXHAUSTIVE_WORK", 0)  # the local search at every size
    monkeypatch.setattr(neutral, "_may_be_near", counted)
    cases = list(_large_group_cases())
    got = [undo_neutral_moves(inst, tree, root) for inst, tree, root in cases]
    assert len(asked) >= 20 and asked.count(False) > len(asked) / 2  # it does reject
    monkeypatch.setattr(neutral, "_may_be_near", lambda *args: True)
    for (inst, tree, root), (kept, info) in zip(cases, got, strict=True):
        want, want_info = undo_neutral_moves(inst, tree, root)
        assert np.array_equal(kept, want) and info == want_info


@pytest.mark.parametrize("seed", range(20))
def test_the_kept_distances_are_those_of_the_tree_as_it_is(seed):
    """A copy shares its tree's distances until it moves; then neither sees the other's."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 30))
    parent = root_tree(n, random_tree_edges(n, rng), 0)
    base = neutral.PreorderTree(parent)
    asked = [int(x) for x in rng.integers(n, size=6)]
    before = {s: base.distances(s).copy() for s in asked}
    tree = base.copy()
    for _ in range(5):
        v = int(rng.integers(1, n))
        u = int(rng.integers(n))
        if tree.contains(v, u) or tree.parent[v] == u:
            continue
        for s in asked:  # asked before the move: kept for the tree before it
            tree.distances(s)
        tree.move(v, u)
        fresh = neutral.PreorderTree(tree.parent)
        for s in asked:
            assert np.array_equal(tree.distances(s), fresh.distances(s))
    for s in asked:
        assert np.array_equal(base.distances(s), before[s])
        assert np.array_equal(base.distances(s), neutral.PreorderTree(parent).distances(s))
    with pytest.raises(ValueError):
        base.distances(asked[0])[0] = 99  # read-only: a caller cannot spoil the kept rows
