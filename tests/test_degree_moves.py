"""Incumbents that respect the degree limits: freeing moves, kicks, the LNS's degree neighbourhood."""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.core.contract.result import Deadline
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.state import TreeState
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.generators.patterns import make_instance
from milp_topo.heuristics.degree_moves import best_freeing_move
from milp_topo.heuristics.local import best_start, local_search
from milp_topo.matheuristics.neighbourhoods import neighbourhood


def _full_start(seed):
    """A feasible tree with full robots: the initial tree of an instance whose limits its degrees just meet."""
    inst = paper_instance(12, seed, 3)
    root = inst.root_index()
    degree = TreeState(inst, inst.initial_parent(root)).degree
    return inst.with_limits(max_degree=[int(d) for d in degree]), root


@pytest.mark.parametrize("seed", range(8))
def test_a_freeing_move_keeps_every_limit_and_lowers_the_traffic(seed):
    inst, root = _full_start(seed)
    state = TreeState(inst.normalized, inst.initial_parent(root))
    assert state.feasible and (state.degree >= inst.degree_caps()).any()
    after = best_freeing_move(state, state.move_delta_matrix())
    if after is None:
        return
    ev = evaluate(inst, after.parent)
    assert ev.feasible and ev.cost < evaluate(inst, state.parent).cost


def test_freeing_moves_are_found_where_single_moves_are_blocked():
    """Over the eight instances, where every robot starts at its limit, some freeing move gains."""
    gained = 0
    for seed in range(8):
        inst, root = _full_start(seed)
        state = TreeState(inst.normalized, inst.initial_parent(root))
        gained += best_freeing_move(state, state.move_delta_matrix()) is not None
    assert gained >= 3


def test_kicks_find_what_single_moves_miss():
    """Teams traffic, n = 20, d = 3, h_max 3: kicks take local search 3% lower (measured 4.377 -> 4.172)."""
    inst = make_instance("teams", 20, seed=0, hmax=3).with_limits(default_max_degree=3)
    start, _, _ = best_start(inst, inst.root_index())
    plain = local_search(inst, start, swaps=False, kicks=False)
    kicked = local_search(inst, start, swaps=False)
    assert kicked.kicks >= 1 and kicked.cost <= plain.cost * 0.97
    assert evaluate(inst, kicked.parent).feasible
    again = local_search(inst, start, swaps=False)
    assert (again.parent == kicked.parent).all()  # seeded: the same tree again


def test_kicks_only_where_a_degree_limit_binds():
    inst = make_instance("uniform", 20, seed=1, hmax=3)
    start, _, _ = best_start(inst, inst.root_index())
    assert local_search(inst, start).kicks == 0
    loose = inst.with_limits(default_max_degree=19)  # no robot can be full
    res = local_search(loose, start)
    assert res.kicks == 0 and np.array_equal(res.parent, local_search(inst, start).parent)


def test_kicks_stop_at_the_deadline():
    inst = make_instance("teams", 40, seed=2, hmax=10).with_limits(default_max_degree=3)
    start, _, _ = best_start(inst, inst.root_index())
    res = local_search(inst, start, deadline=Deadline.after(1.5))
    assert res.seconds < 4.0 and evaluate(inst, res.parent).feasible


def test_the_degree_neighbourhood_frees_a_full_robot_and_its_children():
    inst, root = _full_start(3)
    ev = evaluate(inst, inst.initial_parent(root))
    caps = inst.degree_caps()
    free = neighbourhood("degree", ev, inst.sym_flows, 6, np.random.default_rng(0), caps=caps)
    state = TreeState(inst, ev.parent)
    full = [u for u in free if state.degree[u] >= caps[u]]
    assert len(free) == 6 and full
    assert any(set(state.children[u]) & set(free) for u in full)
    bounded = neighbourhood("degree", ev, inst.sym_flows, 6, np.random.default_rng(0), max_affected=8, caps=caps)
    assert 1 <= len(bounded) <= 6


def test_lns_tries_the_degree_neighbourhood_only_with_degree_limits():
    from milp_topo import solve

    inst = make_instance("teams", 30, seed=0, hmax=10)
    limited = inst.with_limits(default_max_degree=3)
    kinds = solve(limited, method="lns", time_limit=15, seed=1, max_free=6).info["lns"]["kinds"]
    assert "degree" in kinds and kinds["degree"]["tried"] + kinds["degree"]["skipped"] >= 1
    assert "degree" not in solve(inst, method="lns", time_limit=3, seed=1).info["lns"]["kinds"]
