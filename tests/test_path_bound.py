"""The path bound (``degree_counting.py::path_arrangement_bound``): the best path, never above a feasible tree."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from milp_topo.core.bounds.cascade import reported_bound
from milp_topo.core.bounds.degree_counting import PATH_DP_MAX_N, degree_counting_bound, path_arrangement_bound
from milp_topo.core.contract.result import Deadline
from milp_topo.exact.bruteforce import brute_force
from milp_topo.generators.paper_instances import paper_instance, random_instance
from milp_topo.generators.patterns import make_instance


def _best_order(S: np.ndarray) -> float:
    """``min sum_{a<b} S[a, b] |pos(a) - pos(b)|`` over every order, by enumeration."""
    n = len(S)
    best = np.inf
    for order in itertools.permutations(range(n)):
        pos = np.empty(n, dtype=int)
        pos[list(order)] = np.arange(n)
        best = min(best, 0.5 * float((S * np.abs(pos[:, None] - pos[None, :])).sum()))
    return best


def test_it_is_the_least_traffic_over_every_order():
    """Equal to the enumeration of all orders on 40 random symmetric matrices, n = 2..7."""
    rng = np.random.default_rng(3)
    for _ in range(40):
        n = int(rng.integers(2, 8))
        A = rng.integers(0, 5, size=(n, n)).astype(float) * (rng.random((n, n)) < 0.6)
        S = np.triu(A, 1) + np.triu(A, 1).T
        value, exact = path_arrangement_bound(S)
        assert exact
        assert value == pytest.approx(_best_order(S), abs=1e-9)


def _path_cases():
    rng = np.random.default_rng(5)
    for seed in range(24):
        n = int(rng.integers(4, 9 if seed < 4 else 8))
        h = [1, 2, 3, 10, None][seed % 5]
        if seed % 2:
            inst = paper_instance(n, seed, h)
        else:
            inst = random_instance(n, seed, hmax=h, density=0.5, integer_rates=True, unlimited_share=0.2)
        degree = [int(rng.integers(1, 3)) if rng.random() < 0.3 else 2 for _ in range(n)]
        team = None if rng.random() < 0.7 else int(rng.integers(0, 2 * n))
        yield f"{seed}-n{n}", inst.with_limits(max_degree=degree, max_total_hops=team)


@pytest.mark.parametrize("name,inst", list(_path_cases()), ids=[c[0] for c in _path_cases()])
def test_never_above_the_brute_force_optimum(name, inst):
    """Every limit at most 2 (some 1, some infeasible), budgets and team budgets, n = 4..8, two roots."""
    for root in sorted({inst.root_index(), inst.n - 1}):
        parent, best, _ = brute_force(inst, root)
        if parent is None:
            continue
        path, _ = path_arrangement_bound(inst.sym_flows)
        assert path <= best * (1 + 1e-9) + 1e-12
        assert degree_counting_bound(inst, root)[0] <= best * (1 + 1e-9) + 1e-12
        assert reported_bound(inst, root).value <= best * (1 + 1e-9) + 1e-12


def test_it_raises_the_counting_bound_on_uniform_paths():
    """Uniform n = 20, d = 2, h_max 10, seed 16: 6.09 against the counting bound's 5.21 (best tree known 6.93)."""
    inst = make_instance("uniform", 20, seed=16, hmax=10).with_limits(default_max_degree=2)
    value, exact = degree_counting_bound(inst, inst.root_index())
    assert exact and 6.0 < value < 6.93


def test_only_where_every_limit_is_at_most_two():
    """One robot allowed three links: the tree need not be a path, and the path bound is not used."""
    inst = paper_instance(7, 2, None)
    S = inst.sym_flows
    path, _ = path_arrangement_bound(S)
    two = inst.with_limits(default_max_degree=2)
    three = inst.with_limits(max_degree=[3] + [2] * (inst.n - 1))
    assert degree_counting_bound(two, two.root_index())[0] >= path * (1 - 1e-12)
    parent, best, _ = brute_force(three, three.root_index())
    assert degree_counting_bound(three, three.root_index())[0] <= best * (1 + 1e-9)
    assert best < path  # the star-like tree beats every path here, so using it would be wrong


def test_a_passed_deadline_gives_a_valid_partial_layer():
    inst = paper_instance(8, 4, None).with_limits(default_max_degree=2)
    full, exact = path_arrangement_bound(inst.sym_flows)
    part, done = path_arrangement_bound(inst.sym_flows, deadline=Deadline.after(0.0))
    assert exact and not done
    assert 0.0 < part <= full


def test_not_computed_above_its_size():
    assert path_arrangement_bound(np.ones((PATH_DP_MAX_N + 1, PATH_DP_MAX_N + 1))) == (0.0, False)


def test_the_bound_does_not_depend_on_the_unit():
    inst = make_instance("uniform", 12, seed=1, hmax=None).with_limits(default_max_degree=2)
    root = inst.root_index()
    base = degree_counting_bound(inst, root)[0]
    for factor in (1e-9, 1e9):
        scaled = dataclasses.replace(inst, flows=inst.flows * factor)
        assert degree_counting_bound(scaled, root)[0] == pytest.approx(base * factor, rel=1e-9)
