"""The degree counting bound (``core/bounds/degree_counting.py``): exact rows, never above the optimum, its stage."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from milp_topo import read_instance
from milp_topo.core.bounds.cascade import BOUNDS, reported_bound
from milp_topo.core.bounds.degree_counting import (
    degree_counting_bound,
    level_capacities,
    pair_capacities,
    row_counting_bound,
)
from milp_topo.core.contract.result import Deadline
from milp_topo.exact.bruteforce import brute_force
from milp_topo.generators.paper_instances import paper_instance, random_instance
from milp_topo.generators.patterns import make_instance


def _assignment(weights, release, capacity, fixed=None):
    """The same minimum by an assignment of items to level slots (scipy's Hungarian method)."""
    slots = [j + 1 for j, c in enumerate(capacity) for _ in range(int(c))]
    cost = np.full((len(weights), len(slots)), 1e18)
    for x in range(len(weights)):
        for s, level in enumerate(slots):
            if (fixed is not None and fixed[x] and level == release[x]) or (
                (fixed is None or not fixed[x]) and level >= release[x]
            ):
                cost[x, s] = weights[x] * level
    rows, cols = linear_sum_assignment(cost)
    total = cost[rows, cols].sum()
    return np.inf if total >= 1e17 or len(rows) < len(weights) else total


def test_the_greedy_row_is_the_exact_minimum():
    """Heaviest first into the first level with room: equal to the assignment optimum on 300 random rows."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        m = int(rng.integers(1, 9))
        w = rng.integers(0, 6, size=m).astype(float)
        rel = rng.integers(1, 4, size=m)
        cap = rng.integers(0, 4, size=5)
        fixed = rng.random(m) < 0.2 if rng.random() < 0.5 else None
        got = row_counting_bound(w, rel, cap, fixed)
        want = _assignment(w, rel, cap, fixed)
        assert got == pytest.approx(want) or (np.isinf(got) and np.isinf(want)), (w, rel, cap, fixed)


def test_level_capacities_count_a_tree_of_bounded_degree():
    assert level_capacities(2, 2, 10)[:5].tolist() == [2, 2, 2, 2, 2]  # a path
    assert level_capacities(4, 4, 1000)[:4].tolist() == [4, 12, 36, 108]


def _limited_cases():
    rng = np.random.default_rng(11)
    for seed in range(60):
        n = int(rng.integers(4, 8))
        h = [1, 2, 3, 10, None][seed % 5]
        if seed % 2:
            inst = paper_instance(n, seed, h)
        else:
            inst = random_instance(n, seed, hmax=h, density=0.5, integer_rates=True, unlimited_share=0.2)
        degree = [None if rng.random() < 0.2 else int(rng.integers(1, 4)) for _ in range(n)]
        team = None if rng.random() < 0.6 else int(rng.integers(0, 2 * n))
        yield f"{seed}", inst.with_limits(max_degree=degree, max_total_hops=team)


@pytest.mark.parametrize("name,inst", list(_limited_cases()), ids=[c[0] for c in _limited_cases()])
def test_never_above_the_brute_force_optimum(name, inst):
    """With degree limits (some binding, some infeasible), budgets and team budgets, at n = 4..7."""
    for root in sorted({inst.root_index(), inst.n - 1}):
        parent, best, _ = brute_force(inst, root)
        value, exact = degree_counting_bound(inst, root)
        assert exact
        if parent is not None:
            assert value <= best * (1 + 1e-9) + 1e-12
            assert reported_bound(dataclasses.replace(inst), root).value <= best * (1 + 1e-9) + 1e-12


@pytest.mark.parametrize("seed", [0, 1])
def test_never_above_the_optimum_at_n8(seed):
    inst = paper_instance(8, seed + 20, None).with_limits(default_max_degree=2 + seed)
    parent, best, _ = brute_force(inst, inst.root_index())
    assert parent is not None
    assert degree_counting_bound(inst, inst.root_index())[0] <= best * (1 + 1e-9)


def test_the_pairs_count_is_the_stronger_part_on_a_path_with_budgets():
    """Uniform n = 20, d = 2, h_max 10 (seed 16): 5.21 against 4.52 for the rows (measured; the best tree 6.93)."""
    inst = make_instance("uniform", 20, seed=16, hmax=10).with_limits(default_max_degree=2)
    assert degree_counting_bound(inst, inst.root_index())[0] > 5.1


def test_it_is_the_best_bound_when_every_tree_is_a_path():
    """d = 2, uniform traffic, free budgets: above every cut bound of the table (measured 2.90 against 1.79)."""
    inst = make_instance("uniform", 12, seed=0, hmax=None).with_limits(default_max_degree=2)
    root = inst.root_index()
    lb = reported_bound(inst, root)
    assert lb.source == "degree_counting"
    others = max(
        stage.compute(inst, root, Deadline.never())[0] for stage in BOUNDS if stage.source != "degree_counting"
    )
    assert lb.value > others * 1.2


def test_without_degree_limits_it_is_not_computed():
    inst = make_instance("uniform", 12, seed=0, hmax=None)
    assert degree_counting_bound(inst, inst.root_index()) == (0.0, True)


def test_a_deadline_that_has_passed_still_gives_a_valid_bound():
    inst = paper_instance(7, 3, 10).with_limits(default_max_degree=2)
    root = inst.root_index()
    parent, best, _ = brute_force(inst, root)
    value, exact = degree_counting_bound(inst, root, deadline=Deadline.after(0.0))
    assert not exact and 0.0 <= value <= best * (1 + 1e-9)
    assert value <= degree_counting_bound(inst, root)[0]


def test_the_bound_does_not_depend_on_the_unit():
    inst = make_instance("hotspot", 14, seed=2, hmax=3).with_limits(default_max_degree=2)
    root = inst.root_index()
    base = degree_counting_bound(inst, root)[0]
    for factor in (1e-9, 1e9):
        scaled = dataclasses.replace(inst, flows=inst.flows * factor)
        assert degree_counting_bound(scaled, root)[0] == pytest.approx(base * factor, rel=1e-9)


KNOWN = sorted(Path(__file__).resolve().parents[1].glob("instances/known_optima/*.json"))


def test_never_above_a_known_optimum_with_degree_limits():
    """The certified optima of instances/known_optima (degree limits at n = 5-40, some with team budgets)."""
    checked = 0
    for path in KNOWN:
        inst = read_instance(path)
        value = inst.meta["known_optimum"]["objective"]
        if not inst.has_degree_limits or value is None:
            continue
        root = inst.root_index()
        assert degree_counting_bound(inst, root)[0] <= value * (1 + 1e-9)
        assert reported_bound(inst, root).value <= value * (1 + 1e-9)
        checked += 1
    assert checked >= 42  # every degree-limited file there (a lost file, or a skipped one, fails)


def _tree_counts(n):
    """Per labelled tree on n nodes: its degrees and, per robot, how many robots are at each distance."""
    import itertools

    from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree, tree_degrees

    for seq in itertools.product(range(n), repeat=n - 2):
        parent = root_tree(n, prufer_to_edges(list(seq), n), 0)
        adj = [[] for _ in range(n)]
        for v in range(1, n):
            adj[v].append(int(parent[v]))
            adj[int(parent[v])].append(v)
        dist = np.zeros((n, n), dtype=np.int64)
        for s in range(n):
            seen, frontier, d = {s}, [s], 0
            while frontier:
                d += 1
                frontier = [y for x in frontier for y in adj[x] if y not in seen]
                seen.update(frontier)
                dist[s, frontier] = d
        yield tree_degrees(parent), dist


@pytest.mark.parametrize("n", [6, pytest.param(7, marks=pytest.mark.slow)])
def test_the_counting_lemmas_hold_on_every_tree(n):
    """Every labelled tree on n nodes: robots at distance j, and pairs at distance k, within the caps."""
    best_two = {3: 0}
    for degree, dist in _tree_counts(n):
        top = int(degree.max())
        pairs = np.bincount(dist[np.triu_indices(n, 1)], minlength=n)[1:]
        for c in (2, 3, 4):
            if top > c:
                continue
            caps = pair_capacities(np.full(n, c))
            assert (pairs <= caps).all(), (c, pairs, caps)
            if c == 2:  # a path: exactly n - k pairs k apart
                assert (pairs == caps).all()
            for v in range(n):
                at = np.bincount(dist[v], minlength=n)[1:]
                assert (at <= level_capacities(int(degree[v]), c, n)[: n - 1]).all()
        if top <= 3:
            best_two[3] = max(best_two[3], int(pairs[1]))
    assert best_two[3] == pair_capacities(np.full(n, 3))[1]  # the count two apart is attained
