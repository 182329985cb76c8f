"""Local search's O(n^2) kernels equal the computations they replace (issue 25 item 2).

References kept here: :meth:`TreeState.move_delta_matrix` (the O(n^3) products, with
``q = A Z`` as one more product), :meth:`TreeState.move_deltas` (one node's deltas by
products with ``Z``), :meth:`TreeState.move_feasible_mask` (every parent at once) and a
fresh :class:`TreeState` after each move.  The last test runs the
whole search both ways on many random instances and trees and wants the same tree.
"""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.core.tree.state import TreeState
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.generators.patterns import make_instance
from milp_topo.heuristics import local as local_module
from milp_topo.heuristics.local import local_search
from milp_topo.heuristics.local_deltas import node_move_deltas
from milp_topo.heuristics.local_matrices import PassMatrices, pass_matrices
from milp_topo.heuristics.local_steps import feasible_among, moved_state
from milp_topo.heuristics.paper.greedy import greedy_tree
from milp_topo.heuristics.repair import feasible_or_repaired


def _reference_matrices(state: TreeState, check=None) -> PassMatrices:
    """The O(n^3) products of ``move_delta_matrix`` and ``q = A Z``: what the kernel replaced."""
    delta, a, common = state.move_delta_matrix(check=check)
    return PassMatrices(delta, a, common, a @ state.zf)


def _reference_feasible(state: TreeState, v: int, cands: np.ndarray) -> np.ndarray:
    return state.move_feasible_mask(v)[cands]


def _reference_moved(state: TreeState, v: int, u: int) -> TreeState:
    parent = state.parent.copy()
    parent[v] = u
    return TreeState(state.instance, parent, initial_parent=state.initial_parent)


_HUB_MOVE = local_module._best_hub_move


def _reference_hub_move(state: TreeState, deadline, mats=None):
    """The hub moves with their own products, not read from the pass's matrices."""
    return _HUB_MOVE(state, deadline)


def _random_tree(rng: np.random.Generator, n: int, root: int) -> np.ndarray:
    order = [root, *rng.permutation([v for v in range(n) if v != root]).tolist()]
    parent = np.full(n, -1, dtype=np.int64)
    for i, v in enumerate(order[1:], start=1):
        parent[v] = order[i - 1] if rng.random() < 0.5 else order[int(rng.integers(i))]  # deep and bushy parts
    return parent


def _case(seed: int):
    """A random instance (the paper's or a traffic pattern), its limits, and a random tree of it."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 45))
    if seed % 2:
        inst = paper_instance(n, seed, int(rng.choice([1, 2, 3, 10])))
    else:
        kind = ["uniform", "hotspot", "teams", "convergecast"][seed // 2 % 4]
        inst = make_instance(kind, n, seed=seed, hmax=int(rng.choice([1, 3, 10])))
    limits = {}
    if seed % 3 == 0:
        limits["max_total_hops"] = int(rng.integers(0, 2 * n))
    if seed % 5 == 1:
        limits["default_max_degree"] = int(rng.integers(2, 5))
    inst = inst.with_limits(**limits).normalized if limits else inst.normalized
    root = inst.root_index()
    return rng, inst, root


@pytest.mark.parametrize("seed", range(40))
def test_pass_matrices_equal_the_products(seed):
    rng, inst, root = _case(seed)
    for parent in (inst.initial_parent(root), _random_tree(rng, inst.n, root)):
        state = TreeState(inst, parent)
        new, old = pass_matrices(state), _reference_matrices(state)
        scale = max(state.cost, 1e-300) + float(inst.sym_flows.sum())
        for got, want in [*zip(new, old, strict=True), (new.q, old.q)]:
            fin = np.isfinite(want)
            assert (np.isfinite(got) == fin).all()
            assert np.abs(got[fin] - want[fin]).max(initial=0.0) <= 1e-12 * scale
        assert (new[2] == old[2]).all()  # the common-ancestor depths are small integers: exact


def _reference_deltas(state: TreeState, v: int) -> np.ndarray:
    return state.move_deltas(v)


@pytest.mark.parametrize("seed", range(40))
def test_node_move_deltas_equal_the_products(seed):
    rng, inst, root = _case(seed)
    for parent in (inst.initial_parent(root), _random_tree(rng, inst.n, root)):
        state = TreeState(inst, parent)
        scale = max(state.cost, 1e-300) + float(inst.sym_flows.sum())
        for v in range(inst.n):
            if v == root:
                continue
            got, want = node_move_deltas(state, v), _reference_deltas(state, v)
            fin = np.isfinite(want)
            assert (np.isfinite(got) == fin).all(), (seed, v)
            assert np.abs(got[fin] - want[fin]).max(initial=0.0) <= 1e-12 * scale, (seed, v)


@pytest.mark.parametrize("distinct_anchors", [False, True])
@pytest.mark.parametrize("seed", range(40))
def test_feasible_among_equals_the_full_mask(seed, distinct_anchors, monkeypatch):
    from milp_topo.heuristics import local_steps

    if distinct_anchors:  # the branch large subtrees take, on every call
        monkeypatch.setattr(local_steps, "_GATHER_ENTRIES", 0)
    rng, inst, root = _case(seed)
    parent = inst.initial_parent(root)
    if inst.has_limits:
        parent = feasible_or_repaired(inst, greedy_tree(inst, root).parent)
        if parent is None:
            pytest.skip("no feasible start")
    trees = [parent]
    for _ in range(3):  # feasible trees a few moves away
        st = TreeState(inst, trees[-1])
        for v in rng.permutation([v for v in range(inst.n) if v != root]).tolist():
            ok = np.flatnonzero(st.move_feasible_mask(v))
            if len(ok):
                trees.append(_reference_moved(st, v, int(rng.choice(ok))).parent)
                break
    for tree in trees:
        state = TreeState(inst, tree)
        for v in range(inst.n):
            if v == root:
                continue
            for cands in (np.arange(inst.n), rng.permutation(inst.n)[: int(rng.integers(0, inst.n))]):
                assert (feasible_among(state, v, cands) == _reference_feasible(state, v, cands)).all(), (seed, v)


@pytest.mark.parametrize("seed", range(40))
def test_moved_state_equals_a_fresh_state(seed):
    rng, inst, root = _case(seed)
    state = TreeState(inst, _random_tree(rng, inst.n, root))
    for _ in range(10):
        v = int(rng.choice([v for v in range(inst.n) if v != root]))
        outside = np.flatnonzero(~state.z[v])
        if len(outside) == 0:
            continue
        u = int(rng.choice(outside))
        got, want = moved_state(state, v, u), _reference_moved(state, v, u)
        assert (got.parent == want.parent).all()
        assert np.allclose(got.edge, want.edge, rtol=0.0, atol=1e-12 * (want.cost + state.cost + 1e-300))
        assert got.cost == pytest.approx(want.cost, rel=1e-12, abs=1e-300)
        assert (got.movement == want.movement).all() and got.feasible == want.feasible
        state = got


@pytest.mark.parametrize("seed", range(60))
def test_local_search_finds_the_same_tree_as_before(seed, monkeypatch):
    """The whole search with the kernels, and with the computations they replaced: the same tree."""
    rng, inst, root = _case(seed)
    starts = [inst.initial_parent(root), feasible_or_repaired(inst, greedy_tree(inst, root).parent)]
    starts = [p for p in starts if p is not None and TreeState(inst, p).feasible]
    if not starts:
        pytest.skip("no feasible start")
    for parent in starts:
        now = local_search(inst, parent, seed=seed)
        with monkeypatch.context() as m:
            m.setattr(local_module, "pass_matrices", _reference_matrices)
            m.setattr(local_module, "feasible_among", _reference_feasible)
            m.setattr(local_module, "moved_state", _reference_moved)
            m.setattr(local_module, "_best_hub_move", _reference_hub_move)
            m.setattr(local_module, "node_move_deltas", _reference_deltas)
            before = local_search(inst, parent, seed=seed)
        assert (now.parent == before.parent).all(), seed
        assert now.cost == pytest.approx(before.cost, rel=1e-12)
        assert (now.moves, now.hub_moves, now.swaps) == (before.moves, before.hub_moves, before.swaps)


def test_pass_matrices_check_is_called_and_may_stop_it():
    inst = make_instance("uniform", 30, seed=0, hmax=3).normalized
    state = TreeState(inst, inst.initial_parent(inst.root_index()))
    calls = []
    pass_matrices(state, check=lambda: calls.append(1))
    assert len(calls) >= 3

    class Stop(Exception):
        pass

    def stop():
        raise Stop

    with pytest.raises(Stop):
        pass_matrices(state, check=stop)
