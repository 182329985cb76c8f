"""Budget presolve: every reduction is sound (no feasible tree is cut off) and is counted."""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.exact.milp.presolve import reduce
from milp_topo.generators.paper_instances import paper_instance, random_instance
from tests.cases import feasible_trees

CASES = [("paper", n, h, s) for n in (5, 6) for h in (1, 2, 3) for s in range(3)] + [
    ("sparse", 6, h, s) for h in (1, 3) for s in range(3)
]


@pytest.mark.parametrize(("gen", "n", "h", "seed"), CASES)
def test_no_feasible_tree_violates_the_reductions(gen, n, h, seed):
    if gen == "paper":
        inst = paper_instance(n, seed, h)
    else:
        inst = random_instance(n, seed, hmax=h, density=0.4, integer_rates=True, unlimited_share=0.2)
    root = inst.root_index()
    red = reduce(inst, root)
    count = 0
    for ev in feasible_trees(inst, root):
        count += 1
        z = np.zeros((n, n), dtype=bool)  # z[w, v]: w a proper Gf ancestor of v
        for v in range(n):
            u = int(ev.parent[v])
            while u >= 0:
                z[u, v] = True
                u = int(ev.parent[u])
        for v in range(n):
            if red.forced[v]:
                assert ev.nonmoving[v], "a forced node moved"
                continue
            if v == root:
                continue
            p = int(ev.parent[v])
            assert p in red.parents[v]
            if not ev.nonmoving[v]:
                a = int(ev.anchor[v])
                assert a in red.anchors[v]
                assert ev.movement[v] <= red.level_cap[v, a] + int(inst.gi_distances[v, a]) - 2
                if not ev.nonmoving[p]:
                    assert p in red.moving_parents[v]
                for w in np.flatnonzero(z[:, v]):
                    if w != root:
                        assert int(w) in red.ancestors[v]
                    if not ev.nonmoving[w]:
                        assert int(w) in red.moving_ancestors[v]
    assert count >= 1  # the initial tree


def test_unreduced_sets_keep_everything():
    inst = paper_instance(7, 0, 1)
    red = reduce(inst, inst.root_index(), enabled=False)
    assert red.stats["forced_nonmoving"] == 0 and red.stats["movable"] == 6
    assert all(len(red.parents[v]) == 6 for v in red.movable)
    assert red.stats["removed_by_forcing"] == 0
    assert red.stats["removed_anchors_by_reach"] == 0 and red.stats["removed_parents_by_depth_reach"] == 0


def test_stats_count_the_removed_variables():
    inst = paper_instance(20, 3, 3)
    r = inst.root_index()
    full, red = reduce(inst, r, enabled=False), reduce(inst, r)
    s = red.stats
    n = inst.n
    # parent, anchor and nonmoving variables of the unreduced model ...
    before = sum(len(full.parents[v]) for v in full.movable) + full.stats["anchor_pairs"] + len(full.movable)
    after = sum(len(red.parents[v]) for v in red.movable) + s["anchor_pairs"] + len(red.movable)
    # ... minus what the three reductions report removing
    removed = s["removed_by_forcing"] + s["removed_anchors_by_reach"] + s["removed_parents_by_depth_reach"]
    assert before - after == removed
    assert s["forced_nonmoving"] + s["movable"] == n - 1
    assert s["moving_parent_arcs"] == sum(len(p) for p in red.moving_parents)


def test_budget_zero_forces_and_unlimited_frees():
    inst = paper_instance(8, 1, 3).with_budgets([0] * 8)
    assert reduce(inst, inst.root_index()).stats["movable"] == 0
    free = paper_instance(8, 1, None)
    red = reduce(free, free.root_index())
    assert red.stats["movable"] == 7 and red.stats["forced_nonmoving"] == 0


# --- limits (PROBLEM.md section 9) ---------------------------------------------------------------
LIMITED = [(n, h, s, team) for n in (5, 6) for h in (2, 10) for s in range(2) for team in (0, 1, 3, 6)]


@pytest.mark.parametrize(("n", "h", "seed", "team"), LIMITED)
def test_reductions_under_a_team_budget_and_degree_limits_are_sound(n, h, seed, team):
    base = paper_instance(n, seed, h)
    rng = np.random.default_rng([n, h, seed, team])
    degree = [None if rng.random() < 0.5 else int(rng.integers(2, 4)) for _ in range(n)]
    inst = base.with_limits(max_total_hops=team, max_degree=degree)
    root = inst.root_index()
    red = reduce(inst, root)
    caps = inst.degree_caps()
    count = 0
    for ev in feasible_trees(inst, root):
        count += 1
        assert red.infeasible is None
        deg = np.bincount(ev.parent[ev.parent >= 0], minlength=n) + (ev.parent >= 0)
        assert (red.fixed_degree <= deg).all() and (deg <= caps).all()
        for v in range(n):
            if red.forced[v]:
                assert ev.nonmoving[v], "a forced node moved"
            elif v != root and not ev.nonmoving[v]:
                a = int(ev.anchor[v])
                assert a in red.anchors[v] and int(ev.parent[v]) in red.parents[v]
                assert ev.movement[v] <= red.level_cap[v, a] + int(inst.gi_distances[v, a]) - 2
    if red.infeasible is not None:
        assert count == 0


def test_team_budget_forces_nodes_whose_move_costs_too_much():
    inst = paper_instance(8, 2, 10)
    root = inst.root_index()
    free = reduce(inst, root)
    tight = reduce(inst.with_limits(max_total_hops=1), root)
    assert tight.stats["forced_by_team_budget"] > 0 and "forced_by_team_budget" not in free.stats
    assert tight.stats["movable"] < free.stats["movable"]
    # with H = 1 a moving node has no moving descendant: only Gi leaves stay movable
    pi = inst.initial_parent(root)
    assert all(v not in pi for v in tight.movable)
    assert reduce(inst.with_limits(max_total_hops=0), root).stats["movable"] == 0
    assert reduce(inst.with_limits(max_total_hops=0), root, enabled=False).stats["movable"] == inst.n - 1


def test_fixed_degree_counts_the_parent_and_forced_children():
    inst = paper_instance(7, 0, 3).with_budgets([0] * 7)
    root = inst.root_index()
    red = reduce(inst, root)
    pi = inst.initial_parent(root)
    assert (red.fixed_degree == np.bincount(pi[pi >= 0], minlength=7) + (pi >= 0)).all()
    hub = int(red.fixed_degree.argmax())
    bad = reduce(inst.with_limits(max_degree={inst.nodes[hub]: int(red.fixed_degree[hub]) - 1}), root)
    assert bad.infeasible is not None and repr(inst.nodes[hub]) in bad.infeasible
    assert reduce(inst.with_limits(default_max_degree=6), root).infeasible is None
