"""The repair's team step priced at once chooses the move the loop over every pair chose."""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.core.tree.state import TreeState
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.heuristics import repair as repair_module
from milp_topo.heuristics.paper.greedy import greedy_tree
from milp_topo.heuristics.repair import _free_link, repair
from milp_topo.heuristics.repair_team import best_team_move
from tests.cases import random_tree


def _loop_fix_team(state: TreeState, free: np.ndarray | None = None) -> np.ndarray | None:
    """The step as it was written before (one hang and one move_deltas per candidate): the reference.

    ``free`` (default: the repair's own) marks the robots with a free link.
    """
    free = _free_link(state) if free is None else free
    targets = np.flatnonzero(state.nonmoving)
    best = None  # (-saving, delta, v, u)
    for v in state.moving_order:
        before = int(state.movement[state.z[v]].sum())
        delta = state.move_deltas(v)
        for u in {int(state.initial_parent[v]), *targets.tolist()}:
            if not np.isfinite(delta[u]) or not free[u]:
                continue
            moved = state.hang(v, u)
            if moved is None or moved >= before:
                continue
            key = (moved - before, float(delta[u]), v, u)
            if best is None or key < best:
                best = key
    if best is None:
        return None
    par = state.parent.copy()
    par[best[2]] = best[3]
    return par


def _case(seed: int):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 40))
    inst = paper_instance(n, seed, int(rng.choice([1, 2, 3, 5, 10])))
    limits = {"max_total_hops": int(rng.integers(0, n))}
    if seed % 4 == 3:
        limits["default_max_degree"] = int(rng.integers(2, 5))
    inst = inst.with_limits(**limits)
    root = inst.root_index()
    trees = [random_tree(rng, inst.n, root), greedy_tree(inst.normalized, root).parent]
    return inst, trees


@pytest.mark.parametrize("seed", range(60))
def test_the_team_step_is_the_loops_on_random_trees(seed):
    inst, trees = _case(seed)
    work = inst.normalized
    for parent in trees:
        state = TreeState(work, parent)
        expected = _loop_fix_team(state)
        move = best_team_move(state, _free_link(state))
        if expected is None:
            assert move is None
        else:
            assert move is not None
            got = state.parent.copy()
            got[move[0]] = move[1]
            assert np.array_equal(got, expected)


@pytest.mark.parametrize("seed", range(60, 90))
def test_the_whole_repair_returns_the_same_tree(seed, monkeypatch):
    inst, trees = _case(seed)
    fast = [repair(inst, t) for t in trees]
    monkeypatch.setattr(repair_module, "_fix_team", _loop_fix_team)
    slow = [repair(inst, t) for t in trees]
    for a, b in zip(fast, slow, strict=True):
        assert (a is None and b is None) or np.array_equal(a, b)


def test_the_cases_are_not_vacuous():
    """Most cases need team moves, and some states have none that helps."""
    moved = none = 0
    for seed in range(60):
        inst, trees = _case(seed)
        for parent in trees:
            state = TreeState(inst.normalized, parent)
            if state.team_excess():
                if best_team_move(state, _free_link(state)) is None:
                    none += 1
                else:
                    moved += 1
    assert moved >= 60 and none >= 1
