"""The cost-neutral pass (issue 19, item 1): no robot moves for nothing.

Checked against the evaluator only (never the pass's own tree state): the paper
example with degree limit 2, constructed instances with a known neutral move
(a passive leaf moved, two interchangeable nodes swapped), and properties on
random feasible trees: the traffic and feasibility never change, the hops never
rise, and after an exhaustive pass no set of undos gives fewer hops.
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import milp_topo.core.tree.neutral as neutral
from milp_topo import solve
from milp_topo.core.instance.instance import Instance, InstanceError, read_instance
from milp_topo.core.tolerances import SAME_TRAFFIC_RTOL
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.neutral import changed_nodes, undo_neutral_moves
from milp_topo.core.tree.parent_array import is_rooted_tree, prufer_to_edges, random_tree_edges, root_tree
from milp_topo.generators.paper_instances import random_instance
from tests.cases import random_feasible_tree


@pytest.fixture(params=["exhaustive", "local"])
def search(request, monkeypatch):
    """Run a test with the exhaustive search, then with the local one only."""
    if request.param == "local":
        monkeypatch.setattr(neutral, "_EXHAUSTIVE_WORK", 0)
    return request.param


def same_traffic(a: float, b: float) -> bool:
    return abs(a - b) <= SAME_TRAFFIC_RTOL * abs(b)


def test_paper_example_with_degree_limit_two_moves_nobody(paper_example_path, search):
    """With degree limit 2 the initial tree (2.85) is optimal: the pass takes every optimal tree back to it.

    ``solve``'s tree has been through the pass already (the solution layer runs
    it), so a pass run on it has nothing to do.  The pass is checked instead on
    the trees it has to clean: every feasible tree of traffic 2.85 that moves
    someone, by enumeration of all 6^4 labelled trees.
    """
    inst = read_instance(paper_example_path).with_limits(default_max_degree=2)
    sol = solve(inst, method="milp")
    assert sol.objective == pytest.approx(2.85, rel=1e-12) and sol.evaluation.total_hops == 0
    moving = []
    for seq in itertools.product(range(inst.n), repeat=inst.n - 2):
        parent = root_tree(inst.n, prufer_to_edges(list(seq), inst.n), 0)
        ev = evaluate(inst, parent)
        if ev.feasible and same_traffic(ev.cost, sol.objective) and ev.total_hops > 0:
            moving.append(ev)
    assert len(moving) >= 1
    for ev in moving:
        tree, info = undo_neutral_moves(inst, ev.parent, 0)
        after = evaluate(inst, tree)
        assert after.moving == [] and after.total_hops == 0, ev.parent
        assert after.feasible and same_traffic(after.cost, ev.cost)
        assert info["hops_after"] == 0 and info["hops_before"] == ev.total_hops > 0
    # The tree the MILP returned before the pass existed: D and E swapped below B (2 hops).
    swapped = np.array([-1, 0, 0, 4, 1, 2])
    assert any(np.array_equal(ev.parent, swapped) for ev in moving)
    tree, info = undo_neutral_moves(inst, swapped, 0)
    assert evaluate(inst, tree).total_hops == 0
    assert info["search"] == "initial" and sorted(info["undone"]) == ["D", "E"]


def test_paper_example_keeps_the_moves_that_gain(paper_example_path, search):
    inst = read_instance(paper_example_path)
    sol = solve(inst, method="milp")
    tree, info = undo_neutral_moves(inst, sol.evaluation.parent, sol.evaluation.root_index)
    assert np.array_equal(tree, sol.evaluation.parent)  # the paper's desired tree: every move gains
    assert info["undone"] == [] and info["hops_after"] == info["hops_before"] > 0


def _random_flows(n: int, rng: np.random.Generator) -> np.ndarray:
    flows = rng.random((n, n))
    np.fill_diagonal(flows, 0.0)
    return flows


def passive_leaf_case(seed: int) -> tuple[Instance, np.ndarray, int]:
    """A random instance whose leaf ``x`` sends and receives nothing, with ``x`` moved elsewhere."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 12))
    edges = random_tree_edges(n, rng)
    inst = Instance.create(list(range(n)), edges, default_budget=None, root=0)
    pi = inst.initial_parent(0)
    leaves = [v for v in range(1, n) if v not in set(pi.tolist())]
    x = int(rng.choice(leaves))
    flows = _random_flows(n, rng)
    flows[x, :] = flows[:, x] = 0.0
    inst = Instance.create(list(range(n)), edges, flows=flows, default_budget=None, root=0)
    others = [u for u in range(n) if u not in (x, pi[x])]
    final = pi.copy()
    final[x] = int(rng.choice(others))
    return inst, final, x


def with_a_gaining_move(inst: Instance, final: np.ndarray, neutral_nodes: list[int], seed: int) -> np.ndarray | None:
    """``final`` with one more feasible move that changes the traffic, after which the moves of
    ``neutral_nodes`` still gain nothing and cost hops (``None`` if no such move was found)."""
    rng = np.random.default_rng(seed)
    n = inst.n
    pi = inst.initial_parent(0)
    cost = evaluate(inst, final).cost
    for _ in range(300):
        y, u = (int(x) for x in rng.integers(n, size=2))
        tree = final.copy()
        tree[y] = u
        if y == 0 or y in neutral_nodes or not is_rooted_tree(tree):
            continue
        ev = evaluate(inst, tree)
        if not ev.feasible or same_traffic(ev.cost, cost) or ev.total_hops <= evaluate(inst, final).total_hops:
            continue
        back = tree.copy()
        back[neutral_nodes] = pi[neutral_nodes]
        if not is_rooted_tree(back):
            continue
        ev_back = evaluate(inst, back)
        if ev_back.feasible and same_traffic(ev_back.cost, ev.cost) and ev_back.total_hops < ev.total_hops:
            return tree
    return None


@pytest.mark.parametrize("seed", range(12))
def test_a_passive_leaf_moved_elsewhere_goes_back(seed, search):
    inst, final, x = passive_leaf_case(seed)
    before = evaluate(inst, final)
    assert before.total_hops > 0 and same_traffic(before.cost, before.initial_cost)
    tree, info = undo_neutral_moves(inst, final, 0)
    assert np.array_equal(tree, inst.initial_parent(0))
    assert info["undone"] == [x] and info["hops_after"] == 0 and info["search"] == "initial"
    # With a move that gains something as well, only x goes back, by the search under test.
    pi = inst.initial_parent(0)
    more = with_a_gaining_move(inst, final, [x], seed)
    if more is None:  # a small tree may have no such move
        return
    tree, info = undo_neutral_moves(inst, more, 0)
    expected = more.copy()
    expected[x] = pi[x]
    assert np.array_equal(tree, expected)
    assert info["undone"] == [x] and info["search"] == search


def twin_case(seed: int) -> tuple[Instance, np.ndarray, int, int]:
    """Gi with ``a`` below ``p`` and leaf ``b`` below ``a``; ``a`` and ``b`` have equal flows to all.

    The final tree swaps them (``b`` below ``p``, ``a`` below ``b``): the same
    traffic for 2 hops.  Putting back ``a`` alone changes the traffic, ``b``
    alone makes a cycle: only both together is neutral.
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 11))
    # a tree on 0..n-3, then a = n-2 below p, b = n-1 below a
    core = random_tree_edges(n - 2, rng)
    a, b = n - 2, n - 1
    p = int(rng.integers(n - 2))
    edges = [*core, (p, a), (a, b)]
    flows = _random_flows(n, rng)
    flows[b, :] = flows[a, :]
    flows[:, b] = flows[:, a]
    flows[a, b] = flows[b, a] = 0.3
    flows[a, a] = flows[b, b] = 0.0
    budgets = {v: 1 for v in range(n)}
    inst = Instance.create(list(range(n)), edges, flows=flows, budgets=budgets, root=0)
    if p == 0 and rng.random() < 0.5:
        inst = inst.with_limits(max_degree={p: len([e for e in edges if p in e])})
    pi = inst.initial_parent(0)
    final = pi.copy()
    final[b], final[a] = pi[a], b
    return inst, final, a, b


@pytest.mark.parametrize("seed", range(12))
def test_two_interchangeable_nodes_swapped_are_swapped_back(seed, search):
    inst, final, a, b = twin_case(seed)
    before = evaluate(inst, final)
    assert before.feasible and before.total_hops == 2 and same_traffic(before.cost, before.initial_cost)
    lone = final.copy()
    lone[a] = inst.initial_parent(0)[a]
    assert not same_traffic(evaluate(inst, lone).cost, before.cost) or not evaluate(inst, lone).feasible
    tree, info = undo_neutral_moves(inst, final, 0)
    assert np.array_equal(tree, inst.initial_parent(0))
    assert sorted(info["undone"]) == sorted([a, b])
    pi = inst.initial_parent(0)
    more = with_a_gaining_move(inst, final, [a, b], seed)
    if more is None:  # with budgets of 1 hop, some trees have no other feasible move
        return
    tree, info = undo_neutral_moves(inst, more, 0)
    expected = more.copy()
    expected[[a, b]] = pi[[a, b]]
    assert np.array_equal(tree, expected)
    assert sorted(info["undone"]) == sorted([a, b]) and info["search"] == search


def undo_options(inst: Instance, tree: np.ndarray) -> list[np.ndarray]:
    """Every tree reachable from ``tree`` by putting back a set of its changed nodes (independently of the pass)."""
    pi = inst.initial_parent(int(np.flatnonzero(tree < 0)[0]))
    changed = [v for v in range(inst.n) if tree[v] != pi[v]]
    out = []
    for k in range(1, len(changed) + 1):
        for group in itertools.combinations(changed, k):
            t = tree.copy()
            t[list(group)] = pi[list(group)]
            if is_rooted_tree(t):
                out.append(t)
    return out


@st.composite
def cases(draw):
    seed = draw(st.integers(0, 10_000))
    n = draw(st.integers(3, 8))
    inst = random_instance(
        n,
        seed,
        hmax=draw(st.sampled_from([1, 3, None])),
        density=draw(st.sampled_from([0.15, 0.4, 1.0])),
        integer_rates=draw(st.booleans()),
        unlimited_share=0.3,
    )
    if draw(st.booleans()):
        inst = inst.with_limits(default_max_degree=draw(st.integers(2, 4)))
    if draw(st.booleans()):
        inst = inst.with_limits(max_total_hops=draw(st.integers(0, 6)))
    root = inst.root_index()
    tree = random_feasible_tree(inst, root, np.random.default_rng(seed), draw(st.integers(1, 8)))
    return inst, tree, root


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases(), st.booleans())
def test_the_pass_never_raises_traffic_or_hops_nor_breaks_a_limit(case, local):
    inst, tree, root = case
    before = evaluate(inst, tree)
    if local:
        work, neutral._EXHAUSTIVE_WORK = neutral._EXHAUSTIVE_WORK, 0
    try:
        out, info = undo_neutral_moves(inst, tree, root)
    finally:
        if local:
            neutral._EXHAUSTIVE_WORK = work
    after = evaluate(inst, out)
    assert after.root_index == root
    assert after.feasible == before.feasible
    assert same_traffic(after.cost, before.cost)
    assert after.total_hops <= before.total_hops == info["hops_before"]
    assert info["hops_after"] == after.total_hops
    assert set(changed_nodes(out, after.initial_parent)) <= set(changed_nodes(tree, before.initial_parent))
    assert not np.shares_memory(out, tree)
    if info["search"] == "exhaustive" or not changed_nodes(out, after.initial_parent):
        # No set of further undos gives a feasible tree of the same traffic and fewer hops.
        for t in undo_options(inst, out):
            ev = evaluate(inst, t)
            assert not (ev.feasible and same_traffic(ev.cost, before.cost) and ev.total_hops < after.total_hops)
    else:
        # The local pass: no single node can go back for fewer hops at the same traffic.
        for v in changed_nodes(out, after.initial_parent):
            t = out.copy()
            t[v] = after.initial_parent[v]
            if is_rooted_tree(t):
                ev = evaluate(inst, t)
                assert not (ev.feasible and same_traffic(ev.cost, before.cost) and ev.total_hops < after.total_hops)


def test_exhaustive_finds_at_least_what_local_finds_and_both_act():
    """Across 60 random trees with sparse integer flows (many ties), both searches undo moves; never worse."""
    acted = {"exhaustive": 0, "local": 0}
    for seed in range(60):
        inst = random_instance(6, seed, hmax=3, density=0.15, integer_rates=True, unlimited_share=0.5)
        root = inst.root_index()
        tree = random_feasible_tree(inst, root, np.random.default_rng(seed), 6)
        hops0 = evaluate(inst, tree).total_hops
        ex, info_ex = undo_neutral_moves(inst, tree, root)
        assert info_ex["search"] in ("exhaustive", "initial", "none")
        work, neutral._EXHAUSTIVE_WORK = neutral._EXHAUSTIVE_WORK, 0
        try:
            lo, info_lo = undo_neutral_moves(inst, tree, root)
        finally:
            neutral._EXHAUSTIVE_WORK = work
        assert evaluate(inst, ex).total_hops <= evaluate(inst, lo).total_hops <= hops0
        acted["exhaustive"] += info_ex["hops_after"] < hops0
        acted["local"] += info_lo["hops_after"] < hops0
    assert acted["exhaustive"] >= 10 and acted["local"] >= 10, acted


def test_the_pass_is_unit_free():
    """The same undos whatever the unit of the flows (the tolerance is relative to the cost)."""
    for scale in (1e-12, 1.0, 1e12):
        inst, final, _, _ = twin_case(3)
        scaled = replace(inst, flows=inst.flows * scale)
        tree, _ = undo_neutral_moves(scaled, final, 0)
        assert np.array_equal(tree, scaled.initial_parent(0)), scale


def test_a_tree_that_moves_nobody_or_breaks_a_limit_is_returned_as_it_is(paper_example_path):
    inst = read_instance(paper_example_path)
    pi = inst.initial_parent(0)
    tree, info = undo_neutral_moves(inst, pi, 0)
    assert np.array_equal(tree, pi) and info["search"] == "none" and not np.shares_memory(tree, pi)
    over = np.array([-1, 0, 0, 2, 3, 0])  # F below A breaks F's budget 0
    assert not evaluate(inst, over).feasible
    tree, info = undo_neutral_moves(inst, over, 0)
    assert np.array_equal(tree, over) and info["search"] == "none"


def test_a_parent_array_of_another_root_is_an_error(paper_example_path):
    inst = read_instance(paper_example_path)
    with pytest.raises(InstanceError, match=r"not a tree rooted at node index 1"):
        undo_neutral_moves(inst, inst.initial_parent(0), 1)
    with pytest.raises(InstanceError, match=r"expected 6 entries, got 2"):
        undo_neutral_moves(inst, np.array([-1, 0]), 0)


@pytest.mark.parametrize("method", ["milp", "bnb", "brute", "local", "lns"])
def test_no_method_moves_a_robot_for_nothing_on_the_paper_example_with_degree_2(
    method, paper_example_path, monkeypatch
):
    """Issue 19: with --max-degree 2 the initial tree's 2.85 is optimal; whichever method runs, nobody moves.

    Each method finds the initial tree itself here, so its own run cannot show
    that the solution layer cleans a tree.  The method is then run again with its
    optimal tree swapped for another optimum that moves D and E for nothing (what
    HiGHS once returned): ``solve`` must still print a tree that moves nobody.
    """
    import dataclasses

    from milp_topo import read_instance, solve
    from milp_topo.registry import MethodSpec

    inst = read_instance(paper_example_path).with_limits(default_max_degree=2)
    sol = solve(inst, method=method, time_limit=20)
    assert sol.objective == pytest.approx(2.85, rel=1e-9)
    assert sol.evaluation.total_hops == 0 and sol.info["neutral"]["hops_after"] == 0

    swapped = np.array([-1, 0, 0, 4, 1, 2])  # D below E, E below B: 2 hops, traffic 2.85
    real_load = MethodSpec.load

    def load_moving(spec):
        fn = real_load(spec)

        def moving(instance, root, **kwargs):
            raw = fn(instance, root, **kwargs)
            assert same_traffic(evaluate(instance, raw.parent).cost, evaluate(instance, swapped).cost)
            return dataclasses.replace(raw, parent=swapped.copy())

        return moving

    monkeypatch.setattr(MethodSpec, "load", load_moving)
    sol = solve(inst, method=method, time_limit=20)
    assert sol.objective == pytest.approx(2.85, rel=1e-9) and sol.evaluation.total_hops == 0
    assert sol.info["neutral"]["hops_before"] == 2 and sorted(sol.info["neutral"]["undone"]) == ["D", "E"]


def test_the_pass_runs_on_a_heuristic_tree_too(paper_example_path):
    from milp_topo import read_instance, solve

    inst = read_instance(paper_example_path).with_limits(default_max_degree=2)
    sol = solve(inst, method="greedy")  # 3.45: the greedy does not find the initial tree's 2.85
    assert sol.evaluation.total_hops <= sol.info["neutral"]["hops_before"]


def test_fewest_hops_is_a_milp_option_and_says_so(paper_example_path):
    import json
    import subprocess
    import sys

    args = [sys.executable, "-m", "milp_topo", "solve", str(paper_example_path), "--max-degree", "2", "--json"]
    out = json.loads(subprocess.run([*args, "--fewest-hops"], capture_output=True, text=True, check=True).stdout)
    assert out["fewest_hops"]["applied"] and out["fewest_hops"]["proven"] and out["total_hops"] == 0
    plain = json.loads(subprocess.run(args, capture_output=True, text=True, check=True).stdout)
    # which of the tied optima HiGHS returns (one moving D and E for nothing, or the initial
    # tree) depends on its search; the neutral pass leaves nobody moved either way
    assert "fewest_hops" not in plain and set(plain["neutral"]["undone"]) <= {"D", "E"} and plain["total_hops"] == 0
