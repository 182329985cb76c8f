"""The team budget (issue 24 item 6): the knapsack bound, its per-placement bounds, the team-aware moves.

``core/bounds/team_budget.py`` (proof in ``models/team_budget.md``) and
``heuristics/team_moves.py``: never above the optimum (brute force at n <= 7, the MILP
alone at n = 20-30), scale-free, skipped without a team budget, and the moves reach
what single subtree moves cannot.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.bounds import team_budget as tb
from milp_topo.core.bounds.cascade import reported_bound
from milp_topo.core.bounds.nonmoving import forced_nonmoving
from milp_topo.core.contract.result import Deadline
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.core.tree.state import TreeState
from milp_topo.exact.bruteforce import brute_force
from milp_topo.generators.patterns import make_instance
from milp_topo.heuristics.local import local_search
from milp_topo.heuristics.repair_team import best_team_move
from milp_topo.heuristics.team_moves import best_team_exchange
from tests.test_repair_team import _loop_fix_team

_KINDS = ("uniform", "hotspot", "teams")
_SMALL = [(n, seed, kind) for n in (5, 6) for seed in range(5) for kind in _KINDS] + [
    (7, seed, kind) for seed in range(2) for kind in _KINDS
]


def _team(kind: str, n: int, seed: int, team: int) -> Instance:
    hmax = (1, 3, 10, None)[seed % 4]
    return make_instance(kind, n, seed=seed, hmax=hmax).with_limits(max_total_hops=team)


@pytest.mark.parametrize(("n", "seed", "kind"), _SMALL)
def test_the_team_bound_never_exceeds_the_brute_force_optimum(n, seed, kind):
    """Team budgets 1, 2, 3, 5 on every instance: the bound (tree knapsack and plain) at most the optimum."""
    for team in (1, 2, 3, 5):
        inst = _team(kind, n, seed, team)
        root = inst.root_index()
        _, opt, _ = brute_force(inst, root)
        value, exact = tb.team_budget_bound(inst, root)
        assert exact
        assert value <= opt * (1 + 1e-12), (team, value, opt)
        if not tb.team_binds(inst):
            assert value == 0.0  # the stage has nothing to add
            continue
        found = tb.team_gains(inst, root)
        plain = (found.base - float(found.best[-1])) * inst.flow_scale
        assert plain <= value * (1 + 1e-12)  # the tree knapsack is the tighter of the two
        assert reported_bound(inst, root).value <= opt * (1 + 1e-9)


def test_the_team_bound_closes_the_gap_of_the_issue():
    """Uniform n = 200, h ~ U{0..10}, team budget 20: within 0.1% of the greedy's tree (26% before)."""
    from milp_topo.core.bounds.budget_aware import budget_aware_bound
    from milp_topo.heuristics.local import best_start

    inst = make_instance("uniform", 200, seed=0, hmax=10).with_limits(max_total_hops=20)
    root = inst.root_index()
    value, exact = tb.team_budget_bound(inst, root)
    tree, _, _ = best_start(inst, root, gomory_hu=False)
    cost = evaluate(inst, tree).cost
    assert exact and value <= cost
    assert value >= 0.999 * cost
    assert budget_aware_bound(inst, root) < 0.8 * cost  # the bound the issue saw


def test_the_bound_is_the_initial_traffic_with_a_team_budget_of_zero():
    inst = make_instance("uniform", 30, seed=1, hmax=10).with_limits(max_total_hops=0)
    root = inst.root_index()
    gi = evaluate(inst, inst.initial_parent(root)).cost
    assert tb.team_budget_bound(inst, root)[0] == pytest.approx(gi, rel=1e-12)


def test_the_shares_see_the_direction_to_a_robot_that_stays():
    """Path 0-1-2-3, budget 1 hop: node 3 under node 1 saves 2 (the docstring's example), not 3 blind hops."""
    inst = Instance.create(
        [0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], flows={(0, 3): 1.0, (1, 3): 1.0}, budgets=[0, 2, 2, 2], root=0
    ).with_limits(max_total_hops=1)
    assert tb.team_budget_bound(inst, 0) == (3.0, True)
    assert brute_force(inst, 0)[1] == 3.0


def test_the_tree_knapsack_charges_a_moving_robots_descendants():
    """A robot that gains much but carries a subtree cannot move on the one hop the team has."""
    pi = np.array([-1, 0, 1, 0])
    zi = np.array([[1, 1, 1, 1], [0, 1, 1, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=bool)
    D = np.array([[0, 1, 2, 1], [1, 0, 1, 2], [2, 1, 0, 3], [1, 2, 3, 0]])
    gains = [np.array([0.0, 5.0, 6.0]), np.array([0.0, 1.0]), np.array([0.0, 2.0])]
    assert tb.knapsack(gains, 1)[-1] == 5.0  # the plain knapsack ignores node 2
    assert tb.tree_knapsack(pi, zi, D, [1, 2, 3], gains, 1) == 2.0
    assert tb.tree_knapsack(pi, zi, D, [1, 2, 3], gains, 2) == 6.0  # node 1 and its child: 5 + 1


def test_the_bound_does_not_depend_on_the_unit():
    inst = make_instance("hotspot", 40, seed=2, hmax=10).with_limits(max_total_hops=8)
    root = inst.root_index()
    for factor in (1e-9, 1e6):  # shares of the total, bit/s or Mbit/s alike
        scaled = dataclasses.replace(inst, flows=inst.flows * factor)
        a, b = tb.team_budget_bound(inst, root)[0], tb.team_budget_bound(scaled, root)[0]
        assert b == pytest.approx(a * factor, rel=1e-12)


def test_a_deadline_leaves_a_valid_weaker_bound():
    inst = _team("uniform", 7, 1, 3)
    root = inst.root_index()
    full, exact = tb.team_budget_bound(inst, root)
    cut, cut_exact = tb.team_budget_bound(inst, root, deadline=Deadline.after(0.0))
    assert exact and not cut_exact
    assert cut <= full * (1 + 1e-12)
    assert cut <= brute_force(inst, root)[1] * (1 + 1e-12)


def test_the_stage_costs_nothing_without_a_team_budget(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("the team stage ran")

    monkeypatch.setattr(tb, "team_gains", boom)
    inst = make_instance("uniform", 20, seed=0, hmax=3)
    reported_bound(inst, inst.root_index())  # no team budget: never called
    loose = inst.with_limits(max_total_hops=10**6)  # above every budget's sum: it cannot bind
    reported_bound(loose, loose.root_index())
    with pytest.raises(AssertionError, match="team stage ran"):
        tight = inst.with_limits(max_total_hops=3)
        reported_bound(tight, tight.root_index())


def _placements(state: TreeState):
    """(robot, anchor, depth below it) of every moving robot of a tree."""
    for v in np.flatnonzero(~state.nonmoving):
        a = int(state.anchor[v])
        yield int(v), a, int(state.depth[v] - state.depth[a])


@pytest.mark.parametrize(
    ("n", "seed", "kind"),
    [(5, s, k) for s in range(3) for k in _KINDS]
    + [pytest.param(6, s, k, marks=pytest.mark.slow) for s, k in ((0, "hotspot"), (1, "uniform"))],
)
def test_every_placement_bound_holds_for_every_tree_that_uses_the_placement(n, seed, kind):
    """The pruning's bounds: each feasible tree costs at least the bound of each of its placements."""
    for team in (2, 4):
        inst = _team(kind, n, seed, team)
        root = inst.root_index()
        found = tb.team_gains(inst, root, keep_shares=True)
        index = {v: i for i, v in enumerate(found.robots)}
        F = forced_nonmoving(inst, root)
        for seq in itertools.product(range(n), repeat=n - 2):
            parent = root_tree(n, prufer_to_edges(list(seq), n), root)
            ev = evaluate(inst, parent)
            if not ev.feasible:
                continue
            state = TreeState(inst.normalized, parent)
            for v, a, depth in _placements(state):
                assert not F[v]
                table = found.placement_bounds(index[v], depth + 1)
                assert table[a, depth] * inst.flow_scale <= ev.cost * (1 + 1e-12), (seq, v, a, depth)


@pytest.mark.parametrize(
    ("kind", "n", "seed", "team"),
    [("uniform", 20, 3, 6), pytest.param("hotspot", 24, 1, 5, marks=pytest.mark.slow)],
)
def test_the_default_milp_agrees_with_the_milp_alone(kind, n, seed, team):
    """Beyond enumeration: the bound at most the MILP alone's optimum, and pruning by it keeps that optimum."""
    inst = make_instance(kind, n, seed=seed, hmax=10).with_limits(max_total_hops=team)
    root = inst.root_index()
    alone = solve(inst, method="milp", shortcut=False, prune=False, presolve=False, time_limit=120)
    assert alone.status.value == "optimal"
    assert tb.team_budget_bound(inst, root)[0] <= alone.objective * (1 + 1e-9)
    default = solve(inst, method="milp", time_limit=120)
    assert default.status.value == "optimal"
    assert default.objective == pytest.approx(alone.objective, rel=1e-9)


# --- the team-aware moves -------------------------------------------------------------------------


def _hop_bound() -> tuple[Instance, TreeState]:
    inst = Instance.create(
        [0, 1, 2, 3, 4],
        [(0, 1), (1, 2), (0, 3), (3, 4)],
        flows={(0, 2): 1.0, (0, 4): 5.0},
        budgets=[0, 0, 1, 0, 1],
        root=0,
        max_total_hops=1,
    )
    return inst, TreeState(inst, np.array([-1, 0, 0, 0, 3]))  # the one hop spent on the light flow


def test_an_exchange_spends_the_teams_hop_where_it_earns_more():
    inst, st = _hop_bound()
    best = best_team_exchange(st, st.move_delta_matrix()[0], Deadline.never())
    assert best is not None and best.feasible
    assert best.parent.tolist() == [-1, 0, 1, 0, 0]
    assert best.cost == brute_force(inst, 0)[1] == 7.0


def test_local_search_reaches_the_optimum_through_an_exchange():
    """Without the exchange no subtree move, hub move or swap leaves the start (cost 11)."""
    inst, st = _hop_bound()
    found = local_search(inst, st.parent)
    assert found.team_exchanges >= 1
    assert found.cost == 7.0


def test_no_exchange_without_a_team_budget():
    inst, st = _hop_bound()
    free = TreeState(inst.with_limits(max_total_hops=None), st.parent)
    assert best_team_exchange(free, free.move_delta_matrix()[0], Deadline.never()) is None


@pytest.mark.parametrize("seed", range(6))
def test_the_vectorised_team_step_makes_the_same_choice(seed):
    rng = np.random.default_rng([seed, 24, 6])
    inst = make_instance(("uniform", "hotspot", "teams")[seed % 3], 25, seed=seed, hmax=(3, 10, None)[seed % 3])
    inst = inst.with_limits(max_total_hops=2)
    root = inst.root_index()
    for _ in range(4):
        parent = root_tree(inst.n, prufer_to_edges(list(rng.integers(0, inst.n, inst.n - 2)), inst.n), root)
        state = TreeState(inst.normalized, parent)
        free = np.ones(inst.n, dtype=bool)
        free[rng.integers(0, inst.n, 3)] = False
        ref = _loop_fix_team(state, free)  # the old loop (tests/test_repair_team.py)
        move = best_team_move(state, free)  # the repair's step 3 (heuristics/repair_team.py)
        got = None if move is None else state.parent.copy()
        if got is not None:
            got[move[0]] = move[1]
        assert (ref is None and got is None) or (ref is not None and got is not None and (ref == got).all())


def test_local_is_within_one_percent_of_its_bound_at_n_60():
    """Hotspot n = 60, team budget 8: the exchanges bring local's tree near the team bound."""
    inst = make_instance("hotspot", 60, seed=0, hmax=10).with_limits(max_total_hops=8)
    sol = solve(inst, method="local")
    assert sol.gap is not None and sol.gap < 0.01, sol.gap
    assert math.isfinite(sol.lower_bound)


def test_a_huge_team_budget_drops_the_knapsack_but_stays_valid(monkeypatch):
    """Past MAX_KNAPSACK_WORK the saving is every robot's best share: no tables, a weaker valid bound."""
    inst = _team("hotspot", 6, 1, 3)
    root = inst.root_index()
    full = tb.team_budget_bound(inst, root)[0]
    monkeypatch.setattr(tb, "MAX_KNAPSACK_WORK", 0)
    found = tb.team_gains(inst, root, keep_shares=True)
    assert found.prefix is None and found.placement_bounds(0, 3) is None if found.robots else True
    weak = found.value * inst.flow_scale
    assert weak <= full * (1 + 1e-12)
    assert weak <= brute_force(inst, root)[1] * (1 + 1e-12)


def test_the_team_bound_holds_with_degree_limits_too():
    """Degree limits only raise the optimum: the bound ignores them and stays below it."""
    for seed, kind in itertools.product(range(3), _KINDS):
        inst = _team(kind, 6, seed, 2).with_limits(default_max_degree=2 + seed % 2)
        root = inst.root_index()
        _, opt, _ = brute_force(inst, root)
        assert tb.team_budget_bound(inst, root)[0] <= opt * (1 + 1e-12)


@pytest.mark.parametrize(("seed", "kind"), [(s, k) for s in range(2) for k in _KINDS])
def test_pruning_by_the_team_bound_alone_keeps_an_optimal_tree(seed, kind):
    """``team_only`` pruning with the optimum as the incumbent: the optimal tree's placements all survive."""
    from milp_topo.exact.milp.presolve import reduce
    from milp_topo.exact.milp.prune import prune_keeping_bounds

    inst = _team(kind, 7, seed, 3)
    root = inst.root_index()
    best, opt, _ = brute_force(inst, root)
    work = inst.normalized
    red = reduce(work, root)
    small = prune_keeping_bounds(red, work, opt / inst.flow_scale, team_only=True)[0]
    full = prune_keeping_bounds(reduce(work, root), work, opt / inst.flow_scale)[0]
    state = TreeState(work, best)
    for v, a, depth in _placements(state):
        assert not small.forced[v] and a in small.anchors[v] and small.level_cap[v, a] >= depth, (v, a, depth)
    assert small.stats["anchor_pairs"] >= full.stats["anchor_pairs"]  # a subset of the bounds prunes no more


def test_placement_bounds_past_the_tables_last_column():
    """A star with unlimited budgets: a leaf may move more hops than its farthest robot is away
    (a chain of moved leaves); those placements share at most G_v(cap), never ``inf`` (once pruned them)."""
    n = 5
    rng = np.random.default_rng(1)
    flows = {(a, b): float(rng.random()) for a in range(n) for b in range(n) if a != b}
    inst = Instance.create(list(range(n)), [(0, i) for i in range(1, n)], flows=flows, budgets=[None] * n, root=0)
    inst = inst.with_limits(max_total_hops=6)
    found = tb.team_gains(inst, 0, keep_shares=True)
    index = {v: i for i, v in enumerate(found.robots)}
    checked = 0
    for seq in itertools.product(range(n), repeat=n - 2):
        parent = root_tree(n, prufer_to_edges(list(seq), n), 0)
        ev = evaluate(inst, parent)
        if not ev.feasible:
            continue
        for v, a, depth in _placements(TreeState(inst.normalized, parent)):
            table = found.placement_bounds(index[v], depth + 1)
            assert table[a, depth] * inst.flow_scale <= ev.cost * (1 + 1e-12), (seq, v, a, depth)
            checked += depth >= 3
    assert checked  # some placement hangs 3 levels below its anchor: past the table
