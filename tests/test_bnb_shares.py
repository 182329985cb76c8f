"""The split bound with its shares searched (``models/bnb.md`` section 3d), held to enumeration.

For random stay states of small instances (paper-style, sparse and hotspot traffic,
budgets 1..unlimited), the bound at every share tried, and the searched bound, are
below every feasible labelled tree whose non-moving set the state allows (the
evaluator decides feasibility and the non-moving set); the search is never weaker
than the fixed splits; and on hotspot ``n = 100, h 3`` (seed 0) it proves the
optimum at the root, where the fixed splits stopped 0.20% short (issue 29).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.contract.result import Deadline
from milp_topo.core.tree.parent_array import tree_distance_matrix
from milp_topo.exact.bnb.problem import Problem
from milp_topo.exact.bnb.shares import (
    N_SHARES,
    NEAR,
    SHARED,
    _Split,
    depth_distances,
    home_distances,
    share_bound,
    shared_stay_detail,
)
from milp_topo.exact.bnb.staybound import homes, pair_distances, split_stay_detail, stay_bound
from milp_topo.exact.bnb.staysets import forced_of
from milp_topo.generators.patterns import make_instance
from tests.cases import make_case
from tests.test_bnb_scale import all_trees, stay_states

NEVER = Deadline.never()

CASES = [(gen, n, h, seed) for n in (5, 6) for h in (1, 2, None) for gen in ("paper", "sparse") for seed in (0, 1)]
# Hotspot traffic: a few heavy pairs far apart in Gi, the case the shares are for.
# n = 7 is 16,807 labelled trees (4-10 s a case): one in the default run, the rest under `slow`.
HOTSPOT = [(n, h, seed) for n in (5, 6) for h in (1, 2, 3) for seed in range(2)] + [(7, 2, 0)]
HOTSPOT_SLOW = [(7, h, seed) for h in (1, 2, 3) for seed in range(2) if (h, seed) != (2, 0)]


# Shared pairs (section 3f): two heavy pairs of one robot, the rest hotspot background.
SHARED_CASES = HOTSPOT


def _instance(kind, *args):
    if kind == "hotspot":
        n, h, seed = args
        return make_instance("hotspot", n, seed=seed, hmax=h).normalized
    if kind == "shared":
        n, h, seed = args
        inst = make_instance("hotspot", n, seed=seed, hmax=h)
        x, a, b = np.random.default_rng(seed + 7 * n).choice(n, size=3, replace=False)
        flows = inst.flows.copy()
        flows[x, a] += 1.0
        flows[b, x] += 0.8
        return dataclasses.replace(inst, flows=flows).normalized
    return make_case(*args, density=0.4, unlimited_share=0.2).normalized


def _states(inst, seed):
    """The problem and random stay states of ``inst``, each with the feasible trees inside it (none: left out)."""
    r = inst.root_index()
    prob = Problem(inst, r)
    trees = [ev for ev in all_trees(inst, r) if ev.feasible]
    for stay, move in stay_states(prob, forced_of(prob), np.random.default_rng(seed), 6):
        inside = [ev for ev in trees if ev.nonmoving[stay].all() and not ev.nonmoving[move].any()]
        if inside:
            yield prob, stay, move, inside


def _check(inst, seed):
    rng = np.random.default_rng(seed + 10 * inst.n)
    grid = [
        np.array(t, dtype=float)
        for t in (
            (1, 1, 1, 1, 1),
            (0.5, 1, 0, 0, 0),
            (1, 0, 0.25, 1, np.nan),
            (0.95, 0.3, 1, 0.5, 0.7),
            (0.9, 0.5, 0.1, np.nan, np.nan),
            (0.2, 0.9, 0.5, np.nan, 1),
        )
    ]
    grid += [rng.random(N_SHARES) for _ in range(3)]
    checked = 0
    # a state with no tree is left out: any value is valid there (inf included)
    for prob, stay, move, inside in _states(inst, seed + 10 * inst.n):
        best = min(ev.cost for ev in inside) * (1 + 1e-12)
        for t in grid:
            assert share_bound(prob, stay, move, t, NEVER) <= best, (t.tolist(), stay.tolist(), move.tolist())
        value, shares = shared_stay_detail(prob, stay, move, NEVER, steps=3, grid=4)
        assert value <= best, (stay.tolist(), move.tolist())
        assert ((0 <= shares) & (shares <= 1))[:SHARED].all()
        assert 0 <= shares[SHARED] <= 1 or np.isnan(shares[SHARED])  # nan: tied to their bands
        assert 0 <= shares[NEAR] <= 1 or np.isnan(shares[NEAR])
        # never weaker than the fixed splits, and the shares returned give the value returned
        assert value >= split_stay_detail(prob, stay, move, NEVER)[0] * (1 - 1e-12)
        assert share_bound(prob, stay, move, shares, NEVER) == pytest.approx(value, rel=1e-12)
        checked += 1
    return checked


@pytest.mark.parametrize(("gen", "n", "h", "seed"), CASES)
def test_the_shared_split_is_below_every_tree_of_its_state(gen, n, h, seed):
    _check(_instance("case", gen, n, h, seed), seed)


@pytest.mark.parametrize(("n", "h", "seed"), HOTSPOT)
def test_the_shared_split_is_below_every_tree_on_hotspot_traffic(n, h, seed):
    assert _check(_instance("hotspot", n, h, seed), seed) >= 1


@pytest.mark.parametrize(("n", "h", "seed"), SHARED_CASES)
def test_the_shared_pairs_share_is_below_every_tree(n, h, seed):
    """Section 3f: the pairs of a robot with two heavy partners get a share of their own; still a bound."""
    assert _check(_instance("shared", n, h, seed), seed) >= 1


def test_some_small_case_has_shared_pairs():
    """The cases above exercise the shared share (else they would test nothing new)."""
    found = 0
    for n, h, seed in SHARED_CASES:
        inst = _instance("shared", n, h, seed)
        prob = Problem(inst, inst.root_index())
        found += int(_Split(prob, forced_of(prob), np.zeros(n, dtype=bool), NEVER).present[SHARED])
    assert found >= 3


@pytest.mark.slow
@pytest.mark.parametrize(("n", "h", "seed"), HOTSPOT_SLOW)
def test_the_shared_split_is_below_every_tree_on_hotspot_traffic_at_n_7(n, h, seed):
    assert _check(_instance("hotspot", n, h, seed), seed) >= 1


def _depth_check(n, h, seed):
    """Lemma 6 on random stay states of one hotspot instance; how many pairs the depths raised."""
    inst = make_instance("hotspot", n, seed=seed, hmax=h).normalized
    pairs = np.argwhere(np.triu(np.ones((n, n), dtype=bool), 1))
    raised = 0
    for prob, stay, move, inside in _states(inst, seed):
        C = homes(prob, stay, move)
        L = depth_distances(prob, C, pairs)
        least = np.min([tree_distance_matrix(ev.parent)[pairs[:, 0], pairs[:, 1]] for ev in inside], axis=0)
        assert (L <= least).all(), (stay.tolist(), move.tolist(), pairs[L > least].tolist())
        old = pair_distances(prob, C, pairs)
        assert (L >= old).all()
        raised += int((L > old).sum())
    return raised


@pytest.mark.parametrize(("n", "h", "seed"), [(5, 1, 0), (6, 2, 1), (6, 3, 0), (6, None, 1), (7, 1, 1)])
def test_the_depth_distances_are_below_every_tree_of_the_state(n, h, seed):
    """Lemma 6: each pair's least distance with the movers' depths counted, held to every tree of the state."""
    _depth_check(n, h, seed)


def test_the_depths_raise_some_least_distances():
    """The depths add something on small cases (else the test above would show nothing new)."""
    assert sum(_depth_check(6, h, seed) for h in (1, 2, 3) for seed in (0, 1)) > 0


def test_share_zero_is_the_cut_bound():
    inst = make_instance("hotspot", 7, seed=0, hmax=2).normalized
    prob = Problem(inst, inst.root_index())
    must = forced_of(prob)
    move = np.zeros(prob.n, dtype=bool)
    assert share_bound(prob, must, move, np.zeros(N_SHARES), NEVER) == pytest.approx(
        stay_bound(prob, must, move, NEVER), rel=1e-12
    )


def test_the_shares_prove_hotspot_n_100_at_the_root():
    """Issue 29: hotspot n = 100, h 3, seed 0.  The fixed splits (shares 1 and 0.5) reach 7.72624 at
    the root and the bnb did not finish in 873 s; the shares searched reach the MILP's optimum."""
    inst = make_instance("hotspot", 100, seed=0, hmax=3)
    sol = solve(inst, method="bnb", shortcut=False, time_limit=30)
    assert sol.termination == "proven"
    assert sol.info["bnb_nodes"]["stay_states"] == 1  # the root bound meets the descent's tree
    assert sol.objective == pytest.approx(7.741872857339425, rel=1e-9)
    work = inst.normalized
    prob = Problem(work, work.root_index())
    must = forced_of(prob)
    fixed = split_stay_detail(prob, must, np.zeros(prob.n, dtype=bool), NEVER)[0] * inst.flow_scale
    assert fixed < 7.7263  # what the shares add: the fixed splits alone stop 0.20% short


def test_the_shared_pairs_raise_the_root_bound_on_hotspot_n_100():
    """Sections 3f and 3h: hotspot n = 100, h 10, seed 1 (optimum 61.868353, normalised).  Robot 17 has two
    heavy partners, 77 (staying, 12 hops away in Gi) and 84 (budget 1); with the requirement bands alone the
    root bound is 59.53 (3.78% short), with the shared pairs' own share 61.13 (1.19%), with robot 17's pairs
    grouped at its one home 61.68 (0.31%), at its one home and depth the optimum."""
    inst = make_instance("hotspot", 100, seed=1, hmax=10).normalized
    prob = Problem(inst, inst.root_index())
    must = forced_of(prob)
    move = np.zeros(prob.n, dtype=bool)
    value, shares = shared_stay_detail(prob, must, move, NEVER)
    assert 61.868353 * (1 - 1e-8) < value <= 61.868353 * (1 + 1e-9)
    split = _Split(prob, must, move, NEVER)
    assert 17 in split.centres
    # robot 17's two pairs at their full requirements: 3.27 at their least distances, 12.59 at its one home
    members, M = split.groups[split.centres.index(17)]
    s = prob.S[split.iu[members], split.ju[members]]
    assert (M @ s).min() > (s * split.L[members]).sum() + 9


def test_the_groups_prove_hotspot_n_100_seed_1_at_the_root():
    """Issue 29: the bnb alone stopped 1.18% short after a minute; now its root bound meets its tree."""
    inst = make_instance("hotspot", 100, seed=1, hmax=10)
    sol = solve(inst, method="bnb", shortcut=False, time_limit=60)
    assert sol.termination == "proven"
    assert sol.info["bnb_nodes"]["stay_states"] == 1
    assert sol.objective == pytest.approx(61.868353 * inst.flow_scale, rel=1e-7)


def _home_of(ev):
    """Each node's home in the evaluated tree: itself if it stays, else its nearest non-moving ancestor."""
    home = np.arange(len(ev.parent))
    for v in range(len(home)):
        while not ev.nonmoving[home[v]]:
            home[v] = ev.parent[home[v]]
    return home


def _home_check(inst, seed):
    """Lemma 10 on random stay states: with ``x``'s home and depth fixed, no tree of the state puts a partner nearer."""
    checked = 0
    for prob, stay, move, inside in _states(inst, seed):
        C = homes(prob, stay, move)
        rows = [home_distances(prob, C, x, np.arange(prob.n)) for x in range(prob.n)]
        for ev in inside:
            D = tree_distance_matrix(ev.parent)
            home = _home_of(ev)
            for x in range(prob.n):
                alpha, k, M = rows[x]
                at = np.flatnonzero((alpha == home[x]) & (k == D[x, home[x]]))
                assert len(at) == 1, (x, home[x], D[x, home[x]], stay.tolist(), move.tolist())  # a row per home, depth
                row = M[at[0]]
                others = np.arange(prob.n) != x
                assert (row[others] <= D[x][others]).all(), (x, home[x], stay.tolist(), move.tolist())
            checked += 1
    return checked


@pytest.mark.parametrize(("n", "h", "seed"), [(5, 1, 0), (5, 2, 1), (6, 1, 1), (6, 2, 0), (6, 3, 1)])
def test_the_home_distances_are_below_every_tree_with_that_home(n, h, seed):
    """Lemma 10's distances, held to every feasible tree of random stay states (hotspot and shared)."""
    assert _home_check(_instance("hotspot", n, h, seed), seed) >= 1
    assert _home_check(_instance("shared", n, h, seed), seed) >= 1


def test_some_small_case_has_a_group():
    """The enumeration cases exercise the groups of section 3h, near pairs among them."""
    groups = near = 0
    for n, h, seed in SHARED_CASES:
        inst = _instance("shared", n, h, seed)
        prob = Problem(inst, inst.root_index())
        split = _Split(prob, forced_of(prob), np.zeros(n, dtype=bool), NEVER)
        groups += len(split.groups)
        near += int(split.present[NEAR])
    assert groups >= 3
    assert near >= 1


def test_a_state_where_a_node_has_no_home_has_no_tree():
    """B must move (in ``move``) but its budget 0 lets it hang nowhere: no tree, bound inf, no crash."""
    from milp_topo.core.instance.instance import Instance

    inst = Instance.create(
        list("ABCD"), [("A", "B"), ("B", "C"), ("C", "D")], flows={("A", "D"): 1.0, ("B", "D"): 0.5}, root="A"
    ).with_budgets({"B": 0})
    prob = Problem(inst, 0)
    stay = np.array([True, False, False, False])
    move = np.array([False, True, True, True])
    assert share_bound(prob, stay, move, np.ones(N_SHARES), NEVER) == np.inf
    assert shared_stay_detail(prob, stay, move, NEVER)[0] == np.inf
