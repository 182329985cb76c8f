"""The repair's updated state is the rebuilt one, and its tie-break drops no winner."""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.core.tree.state import TreeState
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.heuristics import repair as repair_module
from milp_topo.heuristics import repair_team
from milp_topo.heuristics.paper.greedy import greedy_tree
from milp_topo.heuristics.repair import _free_link, repair
from milp_topo.heuristics.repair_state import moved_state
from milp_topo.heuristics.repair_team import _contenders, _estimates, best_team_move
from tests.cases import random_tree


def _instance(seed: int):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 40))
    inst = paper_instance(n, seed, int(rng.choice([1, 2, 3, 5, 10])))
    limits = {"max_total_hops": int(rng.integers(0, n))}
    if seed % 3 == 2:
        limits["default_max_degree"] = int(rng.integers(2, 5))
    return rng, inst.with_limits(**limits).normalized


def _same_state(got: TreeState, want: TreeState) -> None:
    assert got.root == want.root
    assert np.array_equal(got.initial_parent, want.initial_parent)
    for name in ("parent", "depth", "nonmoving", "anchor", "movement", "z", "zf", "edge", "degree"):
        a, b = getattr(got, name), getattr(want, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert got.children == want.children
    assert got.order == want.order
    assert got.cost == want.cost
    assert got.budget_violators() == want.budget_violators()
    assert got.moving_order == want.moving_order


@pytest.mark.parametrize("seed", range(40))
def test_a_moved_state_is_the_rebuilt_one_move_after_move(seed):
    rng, inst = _instance(seed)
    root = inst.root_index()
    state = TreeState(inst, random_tree(rng, inst.n, root))
    for _ in range(12):
        v = int(rng.choice([w for w in range(inst.n) if w != root]))
        outside = [u for u in range(inst.n) if not state.z[v, u] and u != state.parent[v]]
        if not outside:
            continue
        u = int(rng.choice(outside))
        parent = state.parent.copy()
        parent[v] = u
        before = state.parent.copy(), state.z.copy(), [list(c) for c in state.children]
        new = moved_state(state, v, u)
        _same_state(new, TreeState(inst, parent, initial_parent=state.initial_parent))
        # the old state is left as it was
        assert np.array_equal(state.parent, before[0]) and np.array_equal(state.z, before[1])
        assert state.children == before[2]
        state = new


def test_a_move_into_the_subtree_or_to_the_same_parent_is_refused():
    inst = paper_instance(6, 0, 3).normalized
    parent = np.array([-1, 0, 1, 2, 0, 4])
    state = TreeState(inst, parent)
    with pytest.raises(ValueError, match="no subtree move"):
        moved_state(state, 1, 3)  # 3 is below 1
    with pytest.raises(ValueError, match="no subtree move"):
        moved_state(state, 2, 1)  # already its parent


def _tie_cases(seeds):
    """States over the team budget, each with all its improving moves as ``ties`` (every pair a candidate)."""
    for seed in seeds:
        rng, inst = _instance(seed)
        root = inst.root_index()
        for parent in (random_tree(rng, inst.n, root), greedy_tree(inst, root).parent):
            state = TreeState(inst, parent)
            ties: dict[int, list[int]] = {}
            for v in state.moving_order:
                us = [u for u in range(inst.n) if not state.z[v, u] and u != state.parent[v]]
                if us:
                    ties[v] = us
            if len(ties) > 1:
                yield state, ties


@pytest.mark.parametrize("seed", range(30))
def test_the_estimates_are_within_their_proven_error_of_move_deltas(seed):
    """``|est - move_deltas| <= e1 + e2 <= 51 n^2 eps F`` (the bound ``_contenders`` proves), on every move."""
    for state, ties in _tie_cases([seed]):
        n = len(state.parent)
        bound = 51 * n * n * np.finfo(float).eps * float(np.abs(state.instance.sym_flows).sum())
        for v, est in _estimates(state, ties).items():
            exact = state.move_deltas(v)[ties[v]]
            assert np.all(np.abs(est - exact) <= bound), (v, np.abs(est - exact).max(), bound)


@pytest.mark.parametrize("seed", range(30, 60))
def test_the_contenders_hold_the_tie_breaks_winner(seed):
    """The least ``(move_deltas(v)[u], v, u)`` over all tied moves is a contender's, and most are dropped."""
    dropped = kept = 0
    for state, ties in _tie_cases([seed]):
        deltas = {v: state.move_deltas(v) for v in ties}
        winner = min((float(deltas[v][u]), v, u) for v in ties for u in ties[v])
        contenders = _contenders(state, ties)
        assert winner[1] in contenders
        if len(ties) > repair_team._FEW:  # fewer are all kept: their move_deltas cost what the estimate costs
            dropped += len(ties) - len(contenders)
            kept += len(contenders)
    assert dropped >= kept  # the estimate does its work: the tie-break calls move_deltas for few


def test_the_tie_break_matters_and_is_taken_on_the_move_deltas_floats(monkeypatch):
    """With every tied ``v`` a contender the moves are the same; with the winner dropped they are not."""
    cases = [(state, _free_link(state)) for state, _ in _tie_cases(range(60)) if state.team_excess()]
    moves = [best_team_move(state, free) for state, free in cases]
    monkeypatch.setattr(repair_team, "_contenders", lambda state, ties: list(ties))
    assert moves == [best_team_move(state, free) for state, free in cases]
    monkeypatch.setattr(repair_team, "_contenders", lambda state, ties: list(ties)[1:] or list(ties))
    assert moves != [best_team_move(state, free) for state, free in cases]


@pytest.mark.parametrize("seed", range(60, 80))
def test_the_repair_with_updated_states_returns_the_rebuilt_repairs_tree(seed, monkeypatch):
    rng, inst = _instance(seed)
    root = inst.root_index()
    trees = [random_tree(rng, inst.n, root), greedy_tree(inst, root).parent]
    fast = [repair(inst, t) for t in trees]

    def rebuilt(work, state, fixed):
        return TreeState(work, fixed, initial_parent=state.initial_parent)

    monkeypatch.setattr(repair_module, "_next_state", rebuilt)
    slow = [repair(inst, t) for t in trees]
    for a, b in zip(fast, slow, strict=True):
        assert (a is None and b is None) or np.array_equal(a, b)
