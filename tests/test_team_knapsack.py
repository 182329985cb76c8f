"""The knapsack of single moves from ``Gi`` (``heuristics/team_knapsack.py``) and local search's descent from it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.contract.result import Deadline
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.state import TreeState
from milp_topo.exact.bruteforce import brute_force
from milp_topo.generators.patterns import make_instance
from milp_topo.heuristics import team_knapsack as tk
from milp_topo.heuristics.local import best_start, local_search
from milp_topo.heuristics.local_deltas import node_move_deltas


def _team(kind: str, n: int, seed: int, team: int, hmax: int | None = 10) -> Instance:
    return make_instance(kind, n, seed=seed, hmax=hmax).with_limits(max_total_hops=team)


@pytest.mark.parametrize(("kind", "seed"), [(k, s) for k in ("uniform", "hotspot", "teams") for s in range(3)])
def test_the_hops_of_a_move_from_gi_are_the_evaluators(kind, seed):
    """Every move of gi_move_hops' formula, made on Gi: the evaluator's total movement, or a broken budget for inf."""
    inst = _team(kind, 12, seed, 30, hmax=(2, 4, None)[seed])
    root = inst.root_index()
    gi = TreeState(inst, inst.initial_parent(root))
    for v in range(inst.n):
        if v == root:
            continue
        hops = tk.gi_move_hops(gi, v)
        for u in range(inst.n):
            if gi.z[v, u] or u == gi.parent[v]:
                assert hops[u] == np.inf
                continue
            parent = gi.parent.copy()
            parent[v] = u
            ev = evaluate(inst.with_limits(max_total_hops=None), parent)
            if np.isfinite(hops[u]):
                assert ev.feasible and ev.total_hops == hops[u], (v, u)
            else:
                assert not ev.feasible, (v, u)


def test_the_multiple_choice_knapsack_is_optimal_against_enumeration():
    """Random classes of (hops, gain) items: pick_moves' choice is the best of every combination."""
    rng = np.random.default_rng(3)
    for _ in range(30):
        k, budget = int(rng.integers(1, 5)), int(rng.integers(1, 7))
        items = []
        for _ in range(k):
            hops = np.unique(rng.integers(1, budget + 1, size=int(rng.integers(1, 4))))
            items.append((hops, rng.random(len(hops))))
        chosen = tk.pick_moves(items, budget)
        assert sum(int(items[i][0][j]) for i, j in chosen) <= budget
        assert len({i for i, _ in chosen}) == len(chosen)
        value = sum(float(items[i][1][j]) for i, j in chosen)
        best = 0.0
        for pick in itertools.product(*[range(-1, len(h)) for h, _ in items]):
            hops = sum(int(items[i][0][j]) for i, j in enumerate(pick) if j >= 0)
            if hops <= budget:
                best = max(best, sum(float(items[i][1][j]) for i, j in enumerate(pick) if j >= 0))
        assert value == pytest.approx(best, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize(
    ("kind", "n", "seed", "team", "degree"),
    [(k, n, s, t, None) for k in ("uniform", "hotspot", "teams") for n, s, t in ((20, 0, 4), (40, 1, 8))]
    + [("hotspot", 30, 2, 6, 3), ("teams", 30, 0, 5, 4)],
)
def test_the_packed_tree_keeps_every_limit(kind, n, seed, team, degree):
    """The evaluator finds the packed tree feasible (team budget, budgets, degree limits) and cheaper than Gi."""
    inst = _team(kind, n, seed, team)
    if degree is not None:
        inst = inst.with_limits(default_max_degree=degree)
    root = inst.root_index()
    work = inst.normalized
    if not TreeState(work, inst.initial_parent(root)).feasible:
        assert tk.knapsack_tree(work, root, Deadline.never()) is None
        return
    packed = tk.knapsack_tree(work, root, Deadline.never())
    assert packed is not None
    ev = evaluate(inst, packed.parent)
    assert ev.feasible
    assert ev.total_hops <= team
    assert ev.cost < evaluate(inst, inst.initial_parent(root)).cost


def test_no_packed_tree_without_a_team_budget_or_time():
    inst = make_instance("hotspot", 20, seed=0, hmax=10)
    root = inst.root_index()
    assert tk.knapsack_tree(inst.normalized, root, Deadline.never()) is None
    assert tk.knapsack_tree(inst.with_limits(max_total_hops=5).normalized, root, Deadline.after(0.0)) is None
    loose = inst.with_limits(max_total_hops=int(inst.budget_caps().sum()))  # a team budget that cannot bind
    assert tk.knapsack_tree(loose.normalized, root, Deadline.never()) is None
    assert tk.knapsack_tree(inst.with_limits(max_total_hops=5).normalized, root, Deadline.never()) is not None


_MID = [(k, n, s, t) for k in ("uniform", "hotspot", "teams") for n in (20, 40, 60) for s in range(2) for t in (4, 8)]


@pytest.mark.parametrize(("kind", "n", "seed", "team"), _MID)
def test_local_search_with_the_packed_tree_is_never_worse(kind, n, seed, team):
    """n = 20-60, team budgets 4 and 8: the descent from the packed tree is kept only when cheaper."""
    inst = _team(kind, n, seed, team)
    root = inst.root_index()
    start = best_start(inst, root)[0]
    old = local_search(inst, start, repack=False)
    new = local_search(inst, start)
    assert new.cost <= old.cost * (1 + 1e-12)
    assert evaluate(inst, new.parent).feasible


def test_the_packed_tree_finds_what_single_moves_miss():
    """Hotspot n = 40, seed 1, team budget 4: local search alone stops 5% above the MILP's optimum; the
    descent from the packed tree reaches it (and so the default method's local is within 0.1% of its bound)."""
    inst = _team("hotspot", 40, 1, 4)
    root = inst.root_index()
    start = best_start(inst, root)[0]
    old = local_search(inst, start, repack=False)
    new = local_search(inst, start)
    opt = solve(inst, method="milp", time_limit=60)
    assert opt.status.value == "optimal"
    assert old.cost > opt.objective * 1.04
    assert new.cost == pytest.approx(opt.objective, rel=1e-9)
    assert new.team_exchanges >= 1


def test_the_packed_tree_is_the_optimum_of_a_small_case():
    """n = 7, team budget 3: the packed tree, descended, is the brute-force optimum on these instances."""
    hits = 0
    for seed, kind in itertools.product(range(4), ("uniform", "hotspot", "teams")):
        inst = _team(kind, 7, seed, 3, hmax=3)
        root = inst.root_index()
        _, opt, _ = brute_force(inst, root)
        packed = tk.knapsack_tree(inst.normalized, root, Deadline.never())
        if packed is None:
            continue
        found = local_search(inst, packed.parent, repack=False)
        assert found.cost >= opt * (1 - 1e-12)
        hits += found.cost <= opt * (1 + 1e-9)
    assert hits >= 6


def test_a_packed_move_is_made_only_while_it_still_gains():
    """Every move applied to the packed tree lowered the traffic on the tree so far (checked by replaying it)."""
    inst = _team("hotspot", 40, 1, 8)
    root = inst.root_index()
    work = inst.normalized
    packed = tk.knapsack_tree(work, root, Deadline.never())
    gi = TreeState(work, inst.initial_parent(root))
    moved = [v for v in range(inst.n) if packed.parent[v] != gi.parent[v]]
    assert moved
    state = gi
    for v in sorted(moved, key=lambda v: node_move_deltas(gi, v)[packed.parent[v]]):
        d = node_move_deltas(state, v)[packed.parent[v]]
        assert d < 0
        parent = state.parent.copy()
        parent[v] = packed.parent[v]
        state = TreeState(work, parent)
    assert state.cost == pytest.approx(packed.cost, rel=1e-12)


@pytest.mark.parametrize(("kind", "seed"), [(k, s) for k in ("uniform", "hotspot", "teams") for s in range(3)])
def test_an_extraction_costs_what_the_evaluator_says(kind, seed):
    """v moved alone, its children below its parent: the hops and the change of traffic are the evaluator's."""
    inst = _team(kind, 12, seed, 40, hmax=(3, 5, None)[seed])
    root = inst.root_index()
    gi = TreeState(inst, inst.initial_parent(root))
    free = inst.with_limits(max_total_hops=None)
    base = evaluate(free, gi.parent).cost
    seen = 0
    for v in range(inst.n):
        found = tk.extraction(gi, v)
        if found is None:
            assert v == root or not gi.children[v] or not evaluate(free, _extracted(gi, v, root)).feasible
            continue
        rest, hops, delta = found
        for u in range(inst.n):
            if not np.isfinite(hops[u]):
                continue
            parent = rest.parent.copy()
            parent[v] = u
            ev = evaluate(free, parent)
            assert ev.feasible and ev.total_hops == hops[u], (v, u)
            assert ev.cost - base == pytest.approx(delta[u], rel=1e-9, abs=1e-12)
            seen += 1
    assert seen


def _extracted(gi: TreeState, v: int, u: int) -> np.ndarray:
    parent = gi.parent.copy()
    for c in gi.children[v]:
        parent[c] = gi.parent[v]
    parent[v] = u
    return parent


def test_the_extractions_reach_an_optimum_the_subtree_moves_miss():
    """Hotspot n = 40-60: some instance where the packed trees with extractions descend lower than without."""
    for seed, team in itertools.product(range(4), (4, 8)):
        inst = _team("hotspot", 60, seed, team)
        root = inst.root_index()
        work = inst.normalized
        plain = tk.knapsack_tree(work, root, Deadline.never())
        both = tk.packed_trees(work, root, Deadline.never())
        assert plain is None or any(np.array_equal(plain.parent, t.parent) for t in both)
        costs = [local_search(inst, t.parent, repack=False).cost for t in both]
        if plain is not None and min(costs) < local_search(inst, plain.parent, repack=False).cost * (1 - 1e-9):
            return
    pytest.fail("no instance where an extraction helps")


def test_the_local_tree_does_not_depend_on_the_unit():
    """Rates in shares, bit/s or Mbit/s: the same packed tree and the same local optimum."""
    import dataclasses

    inst = _team("hotspot", 40, 1, 4)
    root = inst.root_index()
    start = best_start(inst, root)[0]
    ref = local_search(inst, start)
    for factor in (1e-9, 1e6):
        scaled = dataclasses.replace(inst, flows=inst.flows * factor)
        found = local_search(scaled, start)
        assert np.array_equal(found.parent, ref.parent)
        assert found.cost == pytest.approx(ref.cost * factor, rel=1e-9)
    cut = dataclasses.replace(inst, flows=inst.flows * 1e6).with_limits(max_total_hops=4)
    tree = tk.knapsack_tree(cut.normalized, root, Deadline.never())
    assert np.array_equal(tree.parent, tk.knapsack_tree(inst.normalized, root, Deadline.never()).parent)
