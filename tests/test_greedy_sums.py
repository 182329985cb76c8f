"""The greedy's compact candidate sums (``greedy_sums``) give the reference greedy's result, to the bit.

``tests/test_greedy_trace.py`` keeps the greedy as it was written before the
compact layout (``_reference_greedy``: the ``n x n`` sums by node id, gathered and
masked per step).  Here: traffic patterns at a few hundred nodes (rows swapped out
of the block many times), the rank-1 update split into many row chunks, budgets
that bind (the ``inf`` entries), degree limits and a team budget, and a deadline.
"""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.core.tree.evaluate import evaluate
from milp_topo.generators.patterns import make_instance
from milp_topo.heuristics.paper import greedy_sums
from milp_topo.heuristics.paper.greedy import greedy_tree
from tests.test_greedy_trace import _reference_greedy, _same


@pytest.mark.parametrize(
    ("pattern", "n", "hmax"),
    [("uniform", 150, 10), ("hotspot", 120, 3), ("teams", 100, 1), ("convergecast", 90, 10), ("uniform", 60, 0)],
)
def test_compact_sums_match_the_reference_at_a_hundred_nodes(pattern, n, hmax):
    inst = make_instance(pattern, n, seed=3, hmax=hmax).normalized
    root = inst.root_index()
    _same(greedy_tree(inst, root), _reference_greedy(inst, root))


@pytest.mark.parametrize("seed", range(12))
def test_the_update_in_many_row_chunks_is_the_same(seed, monkeypatch):
    """Chunks of a few entries: every chunk boundary must leave the same sums."""
    monkeypatch.setattr(greedy_sums, "_CHUNK_ENTRIES", int(np.random.default_rng(seed).integers(1, 40)))
    inst = make_instance(["uniform", "hotspot", "teams"][seed % 3], 40 + seed, seed=seed, hmax=[2, 5, 10][seed % 3])
    if seed % 4 == 1:
        inst = inst.with_limits(default_max_degree=3)
    if seed % 4 == 2:
        inst = inst.with_limits(max_total_hops=2 * seed)
    inst = inst.normalized
    root = inst.root_index()
    _same(greedy_tree(inst, root), _reference_greedy(inst, root))


def test_budgets_that_bind_count_only_the_pairs_within_them():
    """Every pair evaluated, those within the budgets counted: the counts of the reference."""
    inst = make_instance("uniform", 80, seed=1, hmax=2).normalized
    got = greedy_tree(inst, inst.root_index())
    assert got.feasible_pairs < got.cost_evaluations  # the budgets bind here
    _same(got, _reference_greedy(inst, inst.root_index()))


def test_a_deadline_stops_the_compact_greedy_with_a_tree():
    inst = make_instance("uniform", 120, seed=0, hmax=10).normalized

    class Steps:
        """A deadline that passes after a fixed number of checks."""

        def __init__(self, checks):
            self.left = checks

        def expired(self):
            self.left -= 1
            return self.left < 0

    res = greedy_tree(inst, inst.root_index(), deadline=Steps(5))
    assert res.timed_out and 0 < len(res.attach_order) < 5
    ev = evaluate(inst, res.parent)
    assert ev.feasible and ev.cost == pytest.approx(res.cost, rel=1e-12)
