"""Local search (method ``local``): exact move deltas, feasibility kept, never worse than its start."""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo import read_instance, solve
from milp_topo.core.evaluate import evaluate, traffic
from milp_topo.core.generate import paper_instance, random_instance
from milp_topo.core.solution import Status, Termination
from milp_topo.core.trees import prufer_to_edges, root_tree
from milp_topo.core.treestate import TreeState
from milp_topo.errors import OptionError
from milp_topo.exact.bruteforce import brute_force
from milp_topo.heuristics.local import best_start, local_search, repair


@pytest.mark.parametrize("seed", range(4))
def test_subtree_move_deltas_match_recomputed_traffic(seed):
    inst = random_instance(11, seed, density=0.6)
    rng = np.random.default_rng(seed)
    parent = root_tree(11, prufer_to_edges(rng.integers(0, 11, size=9).tolist(), 11), inst.root_index())
    state = TreeState(inst, parent)
    for v in range(11):
        if parent[v] < 0:
            continue
        delta = state.move_deltas(v)
        for u in range(11):
            if np.isfinite(delta[u]):
                moved = parent.copy()
                moved[v] = u
                assert traffic(inst, moved) - state.cost == pytest.approx(delta[u], abs=1e-12)


@pytest.mark.parametrize(("n", "h", "seed"), [(n, h, s) for n in (6, 8) for h in (1, 3, 10) for s in range(2)])
def test_local_is_feasible_not_worse_than_its_start_and_not_below_the_optimum(n, h, seed):
    inst = paper_instance(n, seed, h)
    r = inst.root_index()
    start, name, costs = best_start(inst, r)
    res = local_search(inst, start)
    ev = evaluate(inst, res.parent)
    assert ev.feasible and ev.cost == pytest.approx(res.cost, rel=1e-12)
    assert res.cost <= costs[name] + 1e-12
    _, best, _ = brute_force(inst, r)
    assert res.cost >= best - 1e-12


def test_method_local_is_registered_and_reports_a_heuristic_status(paper_example_path):
    sol = solve(read_instance(paper_example_path), method="local")
    assert sol.termination == Termination.COMPLETED and sol.evaluation.feasible
    assert sol.objective == pytest.approx(1.85)  # the greedy's 2.15 improved by one subtree move
    # A heuristic proves nothing itself; here the budget-aware bound meets its cost, and only that makes it optimal.
    assert (
        sol.status == Status.OPTIMAL
        and sol.info["optimal_by"] == "bound"
        and sol.info["bound_source"] == "budget_aware"
    )
    greedy = solve(read_instance(paper_example_path), method="greedy")
    assert greedy.status == Status.FEASIBLE and greedy.gap > 0 and "optimal_by" not in greedy.info
    assert sol.info["local"]["start"] in {"initial", "greedy", "gomory_hu_repaired"}


def test_local_rejects_unknown_options_and_infeasible_starts():
    inst = paper_instance(6, 0, 1)
    with pytest.raises(OptionError, match="method 'local' takes no option 'depth'"):
        solve(inst, method="local", depth=3)
    r = inst.root_index()
    for seq in np.ndindex(*(6,) * 4):
        parent = root_tree(6, prufer_to_edges(list(seq), 6), r)
        if not evaluate(inst, parent).feasible:
            break
    with pytest.raises(ValueError, match="feasible start"):
        local_search(inst, parent)


@pytest.mark.parametrize("seed", range(6))
def test_repair_returns_a_feasible_tree_or_gives_up(seed):
    inst = paper_instance(12, seed, 2)
    r = inst.root_index()
    rng = np.random.default_rng(seed)
    parent = root_tree(12, prufer_to_edges(rng.integers(0, 12, size=10).tolist(), 12), r)
    fixed = repair(inst, parent)
    assert fixed is None or evaluate(inst, fixed).feasible


def test_unlimited_budgets_local_search_from_gomory_hu_is_optimal():
    inst = paper_instance(15, 0, None)
    start, name, costs = best_start(inst, inst.root_index())
    assert name == "gomory_hu_repaired"  # feasible as it is, and optimal (PROBLEM.md fact 2)
    res = local_search(inst, start)
    assert res.cost == pytest.approx(solve(inst).unconstrained_optimum, rel=1e-12)


# ------------------------------------------- PROBLEM.md section 9: degree limits, team budget
def _limited(seed: int):
    rng = np.random.default_rng(seed)
    inst = paper_instance(12, seed, (2, None)[seed % 2])
    degrees = [int(rng.integers(3, 5)) if rng.random() < 0.7 else None for _ in range(12)]
    return inst.with_limits(max_degree=degrees, max_total_hops=int(rng.integers(2, 12)) if seed % 3 else None)


@pytest.mark.parametrize("seed", range(8))
def test_repair_meets_degree_limits_and_the_team_budget_or_gives_up(seed):
    inst = _limited(seed)
    r = inst.root_index()
    rng = np.random.default_rng(seed)
    parent = root_tree(12, prufer_to_edges(rng.integers(0, 12, size=10).tolist(), 12), r)
    fixed = repair(inst, parent)
    assert fixed is None or evaluate(inst, fixed).feasible


@pytest.mark.parametrize("seed", range(8))
def test_best_start_and_every_move_keep_the_limits(seed):
    inst = _limited(seed)
    r = inst.root_index()
    start, name, costs = best_start(inst, r)
    assert evaluate(inst, start).feasible
    res = local_search(inst, start)
    ev = evaluate(inst, res.parent)
    assert ev.feasible and res.cost <= costs[name] * (1 + 1e-12)
    # the same moves, one at a time, from the same start: each intermediate tree is feasible
    state = TreeState(inst.normalized, start)
    for v in range(inst.n):
        if v == state.root:
            continue
        for u in range(inst.n):
            if np.isfinite(state.move_deltas(v)[u]) and state.feasible_after_move(v, u):
                moved = state.parent.copy()
                moved[v] = u
                assert evaluate(inst, moved).feasible


def test_local_says_when_no_start_meets_the_limits():
    inst = paper_instance(6, 0, 0).with_limits(default_max_degree=1)  # only n = 2 trees have degree 1
    sol = solve(inst, method="local")
    assert str(sol.status) == "infeasible" and "local found no tree" in sol.reason


def test_a_gomory_hu_that_takes_all_the_time_leaves_the_greedy_its_start(monkeypatch):
    """Regression: Gomory-Hu ran first and spent the share, so the greedy timed out at once.

    (convergecast, n = 200, 20 s: local and milp returned trees 39% worse than greedy's.)
    """
    import time

    import milp_topo.core.bounds as bounds_module
    from milp_topo.core.result import Deadline, TimeUp
    from milp_topo.core.traffic import make_instance
    from milp_topo.heuristics.paper.greedy import greedy_tree

    def slow_gomory_hu(instance, *, deadline=None, backend=None):
        while not deadline.expired():
            time.sleep(0.01)
        raise TimeUp

    monkeypatch.setattr(bounds_module, "gomory_hu", slow_gomory_hu)
    inst = make_instance("convergecast", 60, seed=0, hmax=10)
    root = inst.root_index()
    greedy = evaluate(inst, greedy_tree(inst.normalized, root).parent).cost
    tree, name, costs = best_start(inst, root, deadline=Deadline.after(3.0))
    assert "greedy" in costs and costs["greedy"] == pytest.approx(greedy, rel=1e-12)
    assert evaluate(inst, tree).cost <= greedy * (1 + 1e-12)


def test_repair_stops_when_the_deadline_passes():
    """Each repair step costs O(n^2): a Gomory-Hu tree at n = 1000 took minutes under a 20 s limit."""
    from milp_topo.core.result import Deadline
    from milp_topo.core.trees import children_lists

    inst = paper_instance(30, 2, 3)
    root = inst.root_index()
    pi = inst.initial_parent(root)
    kids = children_lists(pi)
    leaves = [v for v in range(inst.n) if not kids[v] and inst.budgets[v] == 0 and pi[v] != root]
    broken = pi.copy()
    broken[leaves[0]] = root  # a leaf that may not move, moved next to the root
    assert not TreeState(inst.normalized, broken).feasible
    fixed = repair(inst, broken)
    assert fixed is not None and TreeState(inst.normalized, fixed).feasible
    assert repair(inst, broken, deadline=Deadline.after(0.0)) is None
