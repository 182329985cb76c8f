"""The tree knapsack with one robot held moving (``core/bounds/team_tree.py``), and the pruning it sharpens.

``models/team_budget.md`` section 3b: ``R_v[b]`` bounds what the robots other than a
moving ``v`` save with ``b`` hops.  Checked against a direct recomputation (the tree
knapsack with ``v``'s subtree deleted, times the knapsack of its descendants), against
every feasible tree by enumeration at n = 6-7, and through the pruning's per-placement
bounds, which must hold for every tree that uses the placement.
"""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.core.bounds import team_budget as tb
from milp_topo.core.bounds.team_tree import add_forced_class, max_plus, others_tables
from milp_topo.core.contract.result import Deadline
from milp_topo.core.tree.parent_array import ancestor_matrix, bfs_order, children_lists
from milp_topo.core.tree.state import TreeState
from milp_topo.generators.patterns import make_instance
from tests.cases import feasible_trees

_KINDS = ("uniform", "hotspot", "teams")


def _zi(pi: np.ndarray) -> np.ndarray:
    return ancestor_matrix(pi, bfs_order(pi, children_lists(pi)))


def _direct(pi, D, robots, gains, top, v):
    """R_v the slow way: the tree knapsack of Gi with v's subtree cut off, times v's descendants' knapsack."""
    zi = _zi(pi)
    index = {u: i for i, u in enumerate(robots)}
    cut = pi.copy()
    cut[v] = -1  # v's subtree becomes a tree of its own, with no robot in tree_knapsack's list
    keep = [u for u in robots if not zi[v, u]]
    outside = np.array(
        [tb.tree_knapsack(cut, _zi(cut), D, keep, [gains[index[u]] for u in keep], b) for b in range(top + 1)]
    )
    K = np.full(top + 1, -np.inf)
    K[0] = 0.0
    for c in np.flatnonzero(zi[v]):
        if c != v:
            K = add_forced_class(K, gains[index[int(c)]], int(D[c, v]))
    return np.maximum.accumulate(max_plus(K, outside))


@pytest.mark.parametrize("seed", range(8))
def test_the_outside_pass_equals_the_direct_recomputation(seed):
    """Random trees of 14 nodes, random non-decreasing gain tables: every R_v as the slow way gives it."""
    rng = np.random.default_rng(seed)
    n, top = 14, 6
    pi = np.full(n, -1)
    for v in range(1, n):
        pi[v] = int(rng.integers(0, v))
    inst_D = _tree_distances(pi)
    robots = [v for v in range(1, n) if rng.random() < 0.85]
    gains = [np.r_[0.0, np.cumsum(rng.random(int(rng.integers(1, 5))))] for _ in robots]
    found = others_tables(pi, inst_D, robots, gains, top, Deadline.never())
    assert found is not None
    zi = _zi(pi)
    robot_set = set(robots)
    for v in robots:
        whole = all(int(c) in robot_set for c in np.flatnonzero(zi[v]))
        assert (v in found) == whole  # a robot with a descendant that cannot move has no table
        if whole:
            np.testing.assert_allclose(found[v], _direct(pi, inst_D, robots, gains, top, v), rtol=0, atol=1e-12)


def _tree_distances(pi: np.ndarray) -> np.ndarray:
    zi = _zi(pi)
    depth = zi.sum(axis=0) - 1
    common = (zi[:, :, None] & zi[:, None, :]).sum(axis=0) - 1  # depth of the nearest common ancestor
    return depth[:, None] + depth[None, :] - 2 * common


def _team(kind: str, n: int, seed: int, team: int):
    hmax = (3, 10, None)[seed % 3]
    return make_instance(kind, n, seed=seed, hmax=hmax).with_limits(max_total_hops=team)


@pytest.mark.parametrize(("n", "seed", "kind"), [(6, s, k) for s in range(3) for k in _KINDS] + [(7, 0, "hotspot")])
def test_what_the_others_save_is_at_most_r_v_on_every_tree(n, seed, kind):
    """Enumeration: in every feasible tree, for every moving robot v, the others' gains within R_v of their hops."""
    for team in (3, 5):
        inst = _team(kind, n, seed, team)
        root = inst.root_index()
        found = tb.team_gains(inst, root, keep_shares=True)
        if found.others is None:
            assert not tb.team_binds(inst) or not found.robots
            continue
        index = {v: i for i, v in enumerate(found.robots)}
        checked = 0
        for parent in (ev.parent for ev in feasible_trees(inst, inst.root_index())):
            state = TreeState(inst.normalized, parent)
            moving = [int(v) for v in np.flatnonzero(state.movement > 0)]
            assert all(u in index for u in moving)  # a moving robot is one of the bound's robots
            for v in moving:
                if v not in found.others:
                    continue
                others = [u for u in moving if u != v]
                hops = int(sum(state.movement[u] for u in others))
                gain = sum(
                    float(found.gains[index[u]][min(int(state.movement[u]), len(found.gains[index[u]]) - 1)])
                    for u in others
                )
                held = found.others[v]
                assert gain <= held[min(hops, len(held) - 1)] + 1e-12, (team, parent.tolist(), v)
                checked += bool(others)
        assert checked or team == 3  # some tree moves two robots or more


@pytest.mark.parametrize(("n", "seed", "kind"), [(6, s, k) for s in range(3, 6) for k in _KINDS])
def test_the_sharpened_placement_bounds_hold_for_every_tree(n, seed, kind):
    """The pruning's per-placement bounds, now with R_v: each feasible tree costs at least the bound of each
    of its placements (n = 6, nine instances, team budgets 3 and 5)."""
    for team in (3, 5):
        inst = _team(kind, n, seed, team)
        root = inst.root_index()
        found = tb.team_gains(inst, root, keep_shares=True)
        index = {v: i for i, v in enumerate(found.robots)}
        for ev in feasible_trees(inst, inst.root_index()):
            parent = ev.parent
            state = TreeState(inst.normalized, parent)
            for v in np.flatnonzero(~state.nonmoving):
                a = int(state.anchor[v])
                depth = int(state.depth[v] - state.depth[a])
                table = found.placement_bounds(index[int(v)], depth + 1)
                assert table[a, depth] * inst.flow_scale <= ev.cost * (1 + 1e-12), (team, parent.tolist(), v)


def test_r_v_prunes_more_than_the_plain_knapsack_of_the_others():
    """Hotspot n = 60, team budget 8: with R_v some placements' bounds rise (the point of it), none falls."""
    inst = make_instance("hotspot", 60, seed=0, hmax=10).with_limits(max_total_hops=8)
    root = inst.root_index()
    found = tb.team_gains(inst, root, keep_shares=True)
    assert found.others
    plain = tb.TeamGains(**{**found.__dict__, "others": None, "tree_gain": None})
    raised = 0
    for i in range(len(found.robots)):
        a, b = found.placement_bounds(i, 6), plain.placement_bounds(i, 6)
        if a is None:
            continue
        both = np.isfinite(b)
        assert (a[both] >= b[both] - 1e-12).all()
        raised += int((a[both] > b[both] + 1e-9).sum())
    assert raised > 0


@pytest.mark.parametrize(
    ("kind", "n", "seed", "team"),
    [("hotspot", 14, 0, 4), ("hotspot", 16, 1, 5), ("teams", 16, 2, 4)]
    + [pytest.param(k, 30, s, t, marks=pytest.mark.slow) for k, s, t in (("hotspot", 0, 6), ("teams", 2, 5))],
)
def test_the_pruning_keeps_the_milp_alones_optimal_tree(kind, n, seed, team):
    """Beyond enumeration: the MILP alone (no presolve, no pruning, no shortcut) proves an optimum; pruning by
    the team's per-placement bounds (R_v among them) with the optimum as the incumbent keeps every placement
    of that tree, and the default MILP proves the same optimum."""
    from milp_topo import solve
    from milp_topo.exact.milp.presolve import reduce
    from milp_topo.exact.milp.prune import prune_keeping_bounds

    inst = make_instance(kind, n, seed=seed, hmax=10).with_limits(max_total_hops=team)
    root = inst.root_index()
    alone = solve(inst, method="milp", shortcut=False, prune=False, presolve=False, time_limit=120)
    assert alone.status.value == "optimal"
    work = inst.normalized
    kept = prune_keeping_bounds(reduce(work, root), work, alone.objective / inst.flow_scale, team_only=True)[0]
    state = TreeState(work, np.asarray(alone.evaluation.parent))
    for v in np.flatnonzero(~state.nonmoving):
        a = int(state.anchor[v])
        depth = int(state.depth[v] - state.depth[a])
        assert not kept.forced[v] and a in kept.anchors[v] and kept.level_cap[v, a] >= depth, (v, a, depth)
    default = solve(inst, method="milp", time_limit=120)
    assert default.status.value == "optimal"
    assert default.objective == pytest.approx(alone.objective, rel=1e-9)
