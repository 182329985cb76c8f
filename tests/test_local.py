"""Local search (method ``local``): exact move deltas, feasibility kept, never worse than its start."""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo import read_instance, solve
from milp_topo.core.contract.result import Deadline
from milp_topo.core.contract.solution import Status, Termination
from milp_topo.core.tree.evaluate import evaluate, traffic
from milp_topo.core.tree.parent_array import children_lists, prufer_to_edges, root_tree
from milp_topo.core.tree.state import TreeState
from milp_topo.errors import OptionError
from milp_topo.exact.bruteforce import brute_force
from milp_topo.generators.paper_instances import paper_instance, random_instance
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


def _random_state(n, seed, limits):
    """A random tree on a random instance with budgets and, by ``limits``, a team budget or degree limits."""
    inst = random_instance(n, seed, hmax=3, density=0.7)
    if limits == "team":
        inst = inst.with_limits(max_total_hops=6)
    elif limits == "degree":
        inst = inst.with_limits(default_max_degree=3)
    rng = np.random.default_rng([seed, n])
    parent = root_tree(n, prufer_to_edges(rng.integers(0, n, size=n - 2).tolist(), n), seed % n)
    return inst, TreeState(inst, parent)


@pytest.mark.parametrize("limits", ["budgets", "team", "degree"])
@pytest.mark.parametrize("seed", range(5))
def test_every_nodes_move_deltas_at_once_match_one_by_one(seed, limits):
    inst, state = _random_state(13, seed, limits)
    delta, A, common = state.move_delta_matrix()
    assert np.isinf(delta[state.root]).all()
    for v in range(13):
        if v == state.root:
            continue
        one = state.move_deltas(v)
        fin = np.isfinite(one)
        assert (np.isfinite(delta[v]) == fin).all()
        np.testing.assert_allclose(delta[v][fin], one[fin], rtol=0, atol=1e-12)
        for w in range(13):
            assert A[v, w] == pytest.approx(inst.sym_flows[np.ix_(state.z[v], state.z[w])].sum(), abs=1e-12)


@pytest.mark.parametrize("limits", ["budgets", "team", "degree"])
@pytest.mark.parametrize("seed", range(6))
def test_the_vectorised_move_mask_answers_as_the_one_by_one_check(seed, limits):
    inst, state = _random_state(14, seed, limits)
    checked = 0
    for v in range(14):
        if v == state.root:
            continue
        mask = state.move_feasible_mask(v)
        for u in range(14):
            if state.z[v, u]:
                assert not mask[u]
                continue
            assert mask[u] == state.feasible_after_move(v, u), (v, u)
            checked += not mask[u]
    assert checked  # some moves break a limit, so both answers are exercised


@pytest.mark.parametrize("seed", range(6))
def test_swap_deltas_by_formula_match_full_evaluations(seed):
    from milp_topo.heuristics.swaps import swap_deltas

    inst, state = _random_state(12, seed, "budgets")
    w = swap_deltas(state, state.move_delta_matrix())
    pairs = 0
    for a in range(12):
        for b in range(a + 1, 12):
            trial = state.parent.copy()
            trial[a], trial[b] = state.parent[b], state.parent[a]
            ok = (
                a != state.root
                and b != state.root
                and state.parent[a] != state.parent[b]
                and not state.z[a, b]
                and not state.z[b, a]
            )
            if not ok:
                assert np.isinf(w[a, b])
                continue
            pairs += 1
            assert w[a, b] == pytest.approx(traffic(inst, trial) - state.cost, abs=1e-12)
    assert pairs > 10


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


def _broken_leaf_moves(inst, base):
    """Every tree one leaf move away from the feasible ``base`` that breaks a limit (``base`` repairs it)."""
    assert evaluate(inst, base).feasible
    kids = children_lists(base)
    out = []
    for v in range(inst.n):
        if base[v] < 0 or kids[v]:
            continue
        for u in range(inst.n):
            if u not in (v, base[v]):
                moved = base.copy()
                moved[v] = u
                if not evaluate(inst, moved).feasible:
                    out.append(moved)
    return out


@pytest.mark.parametrize("seed", range(6))
def test_repair_returns_a_feasible_tree_or_gives_up(seed):
    inst = paper_instance(12, seed, 2)
    r = inst.root_index()
    rng = np.random.default_rng(seed)
    parent = root_tree(12, prufer_to_edges(rng.integers(0, 12, size=10).tolist(), 12), r)
    fixed = repair(inst, parent)  # a random tree: repair may give up, but never returns a broken tree
    assert fixed is None or evaluate(inst, fixed).feasible
    # One leaf move away from Gi (feasible with budgets alone) a repair exists (the move back):
    # repair must find one, every time.
    broken = _broken_leaf_moves(inst, inst.initial_parent(r))
    assert broken
    for tree in broken:
        fixed = repair(inst, tree)
        assert fixed is not None and evaluate(inst, fixed).feasible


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
    fixed = repair(inst, parent)  # a random tree: repair may give up, but never returns a broken tree
    assert fixed is None or evaluate(inst, fixed).feasible
    # One leaf move away from a feasible tree (Gi when it meets the limits, else the best start)
    # a repair exists: repair must find one, every time.
    base = inst.initial_parent(r)
    if not evaluate(inst, base).feasible:
        base, _, _ = best_start(inst, r)
    broken = _broken_leaf_moves(inst, base)
    assert broken
    for tree in broken:
        fixed = repair(inst, tree)
        assert fixed is not None and evaluate(inst, fixed).feasible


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

    import milp_topo.core.bounds.gomory_hu as bounds_module
    from milp_topo.core.contract.result import Deadline, TimeUp
    from milp_topo.generators.patterns import make_instance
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
    from milp_topo.core.contract.result import Deadline
    from milp_topo.core.tree.parent_array import children_lists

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


# ------------------------------------------------------------------ hub moves
@pytest.mark.parametrize("seed", range(4))
def test_hub_move_gain_is_the_fall_of_the_recomputed_traffic(seed):
    from milp_topo.heuristics.local import _hub_candidates

    inst = random_instance(14, seed, density=0.7, hmax=None)  # unlimited budgets: every target is open
    rng = np.random.default_rng(seed)
    r = inst.root_index()
    checked = beyond = 0
    for _ in range(6):
        # a tree with a few wide nodes: every non-root node hangs below one of three hubs
        hubs = [r] + [int(v) for v in rng.choice([v for v in range(14) if v != r], size=2, replace=False)]
        parent = np.full(14, -1)
        for v in range(14):
            if v != r:
                parent[v] = hubs[0] if v in hubs else hubs[int(rng.integers(3))]
        state = TreeState(inst, parent)
        for x in range(14):
            for gain, y, moved in _hub_candidates(state, x):
                trial = parent.copy()
                trial[list(moved)] = y
                assert state.cost - traffic(inst, trial) == pytest.approx(gain, abs=1e-12)
                assert len(moved) >= 2 and y != x and all(parent[c] == x for c in moved)
                assert not any(state.z[c, y] for c in moved)  # y is below none of the moved children
                checked += 1
                beyond += parent[y] != x
    assert checked > 0 and beyond > 0  # some targets are not children of x


def test_hub_move_finds_what_single_moves_cannot():
    """teams n = 40 seed 2 (``bench_traffic.py quality``): the optimum hangs 9 children of a hub below a tenth.

    Without hub moves the local search stops 2.2% above the proven optimum, 2.86611
    (``benchmarks/results/bench_traffic_optima.json``); with them it reaches it.
    """
    from milp_topo.generators.patterns import make_instance
    from milp_topo.heuristics.paper.greedy import greedy_tree

    inst = make_instance("teams", 40, seed=2, hmax=10)
    r = inst.root_index()
    start = greedy_tree(inst, r).parent
    plain = local_search(inst, start, hubs=False)
    hub = local_search(inst, start)
    assert plain.hub_moves == 0 and hub.hub_moves >= 1
    assert evaluate(inst, hub.parent).feasible
    assert hub.cost == pytest.approx(2.8661094181273095, rel=1e-9)
    assert plain.cost > hub.cost * 1.02


@pytest.mark.parametrize(
    ("kind", "n", "seed", "limits"),
    [("teams", 40, 2, {"default_max_degree": 26}), ("hotspot", 30, 0, {"max_total_hops": 25})],
    ids=["degree", "team-budget"],
)
def test_hub_moves_keep_the_limits(kind, n, seed, limits):
    """Found by search: instances on which a hub move improves a local optimum of the other moves under a limit.

    With degree limit 26 the new hub (degree 18) can take 8 of the 9 children the
    unlimited optimum moves: the move drops one and still gains.
    """
    from milp_topo.generators.patterns import make_instance
    from milp_topo.heuristics.local import _best_hub_move

    inst = make_instance(kind, n, seed=seed, hmax=10).with_limits(**limits)
    start, _, _ = best_start(inst, inst.root_index())
    # a local optimum of the other moves (the team exchanges too would pass it), then hub moves alone
    res = local_search(inst, start, hubs=False, team=False)
    state = TreeState(inst.normalized, res.parent)
    moves = 0
    while (after := _best_hub_move(state, Deadline.never())) is not None:
        ev = evaluate(inst, after.parent)
        assert ev.feasible and ev.cost < res.cost and ev.cost == pytest.approx(after.cost * inst.flow_scale)
        state = after
        moves += 1
    assert moves >= 1


@pytest.mark.parametrize("seed", range(6))
def test_hub_subset_is_the_best_by_enumeration(seed):
    """The minimum cut finds the allowed subset of largest supermodular gain (checked over all subsets)."""
    import itertools

    from milp_topo.heuristics.local import _best_subset

    rng = np.random.default_rng(seed)
    k = 9 if seed % 2 else 20  # the Python max-flow and scipy's
    w = rng.normal(-1.0, 1.0, size=k)
    q = rng.exponential(0.4, size=(k, k)) * (rng.random((k, k)) < 0.5)
    q = np.triu(q, 1) + np.triu(q, 1).T
    allowed = rng.random(k) < 0.8
    gain, keep = _best_subset(w, q, allowed)
    assert not (keep & ~allowed).any()
    assert gain == pytest.approx(float(w[keep].sum() + 0.5 * q[np.ix_(keep, keep)].sum()), abs=1e-12)
    idx = np.flatnonzero(allowed)[:14]  # enumerate up to 2^14 subsets of the first allowed ones
    best = 0.0
    for r in range(1, len(idx) + 1):
        for sub in itertools.combinations(idx.tolist(), r):
            s = list(sub)
            best = max(best, float(w[s].sum() + 0.5 * q[np.ix_(s, s)].sum()))
    assert gain >= best - 1e-9 * max(1.0, abs(best))
