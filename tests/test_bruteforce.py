"""The brute force is the tests' ground truth: check it against the evaluator itself."""

from __future__ import annotations

import itertools

import pytest

from milp_topo import evaluate
from milp_topo.core.generate import random_instance
from milp_topo.core.instance import InstanceError
from milp_topo.core.trees import prufer_to_edges, root_tree, spanning_tree_problem
from milp_topo.exact.bruteforce import MAX_BRUTE_N, brute_force


@pytest.mark.parametrize("n", [2, 3, 4])
def test_prufer_decoding_gives_every_labelled_tree_once(n):
    seen = set()
    for seq in itertools.product(range(n), repeat=max(n - 2, 0)):
        edges = prufer_to_edges(seq, n)
        assert spanning_tree_problem(n, edges) is None
        seen.add(frozenset(frozenset(e) for e in edges))
    assert len(seen) == n ** (n - 2)


@pytest.mark.parametrize("seed", range(6))
def test_brute_force_agrees_with_the_evaluator_on_every_tree(seed):
    inst = random_instance(5, seed, hmax=3, density=0.5, integer_rates=True, unlimited_share=0.2)
    r = inst.root_index()
    feasible_costs = []
    for seq in itertools.product(range(5), repeat=3):
        ev = evaluate(inst, root_tree(5, prufer_to_edges(seq, 5), r))
        if ev.feasible:
            feasible_costs.append(ev.cost)
    parent, cost, count = brute_force(inst, r)
    assert count == len(feasible_costs)
    assert cost == pytest.approx(min(feasible_costs), rel=1e-12)
    assert evaluate(inst, parent).cost == pytest.approx(cost, rel=1e-12)


def test_brute_force_refuses_large_instances():
    inst = random_instance(MAX_BRUTE_N + 1, 0)
    with pytest.raises(InstanceError, match="brute force enumerates"):
        brute_force(inst, 0)
