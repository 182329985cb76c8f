"""Pruning by the incumbent (``exact/milp/prune.py``): no tree within the bound is lost, the optimum is unchanged.

Three independent checks: every feasible tree of cost ``<= U`` respects the pruned
sets (enumeration of all labelled trees); the model built on the pruned sets has
the same optimum as the full model (the certified known optima) and as
enumeration (random instances, with and without limits); and the incumbent loads
into the pruned model as a start that meets every row and is priced exactly.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from pathlib import Path

import numpy as np
import pyomo.environ as pyo
import pytest

from milp_topo import read_instance
from milp_topo.core.contract.result import Deadline, TimeUp
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.exact.bruteforce import brute_force
from milp_topo.exact.milp import build_model, model_tree, solve_model
from milp_topo.exact.milp.model import set_start
from milp_topo.exact.milp.presolve import reduce
from milp_topo.exact.milp.prune import PRUNE_RTOL, placement_distances, prune
from milp_topo.generators.paper_instances import paper_instance, random_instance
from milp_topo.generators.patterns import make_instance
from tests.cases import make_case

ROOT = Path(__file__).resolve().parents[1]
KNOWN = sorted((ROOT / "instances" / "known_optima").glob("*.json"))
RTOL = 1e-9
FACTORS = (1.0, 1.05)  # U = the optimum (tight: the optimum must survive) and 5% above it


def _solve_on(inst, root, red, start=None):
    """Solve the normalised model built on ``red``; (cost in normalised units, tree, model)."""
    if not red.movable:  # every node stays: the initial tree is the only candidate (the method's shortcut too)
        tree = red.initial_parent
        ev = evaluate(inst.normalized, tree)
        assert ev.feasible
        return ev.cost, tree, None
    m = build_model(inst, root, normalize=True, reductions=red, start=start)
    res = solve_model(m)
    assert res.proven
    tree = model_tree(m)
    ev = evaluate(inst.normalized, tree)
    assert ev.feasible
    assert ev.cost == pytest.approx(res.objective, rel=1e-6, abs=1e-9)
    return ev.cost, tree, m


def _assert_loads_exactly(inst, root, red, tree):
    """``tree`` is a point of the model on ``red``: every row holds and the traffic is its cost."""
    m = build_model(inst, root, normalize=True, reductions=red)
    set_start(m, tree)
    cost = evaluate(inst.normalized, tree).cost
    assert pyo.value(m.traffic) == pytest.approx(cost, rel=1e-9, abs=1e-12)
    for con in m.component_data_objects(pyo.Constraint, active=True):
        body = pyo.value(con.body)
        assert con.lower is None or body >= pyo.value(con.lower) - 1e-9, con.name
        assert con.upper is None or body <= pyo.value(con.upper) + 1e-9, con.name


def _placements_kept(red, ev, root):
    """True when every placement of the evaluated tree ``ev`` is in the candidate sets ``red``."""
    n = len(ev.parent)
    z = np.zeros((n, n), dtype=bool)  # z[w, v]: w a proper Gf ancestor of v
    for v in range(n):
        u = int(ev.parent[v])
        while u >= 0:
            z[u, v] = True
            u = int(ev.parent[u])
    depth = z.sum(axis=0)
    for v in range(n):
        if v == root:
            continue
        if red.forced[v]:
            if not ev.nonmoving[v]:
                return False
            continue
        p = int(ev.parent[v])
        if p not in red.parents[v]:
            return False
        if not ev.nonmoving[v]:
            a = int(ev.anchor[v])
            if a not in red.anchors[v] or depth[v] - depth[a] > red.level_cap[v, a]:
                return False
            if not ev.nonmoving[p] and p not in red.moving_parents[v]:
                return False
        for w in np.flatnonzero(z[:, v]):
            if w != root and int(w) not in red.ancestors[v]:
                return False
            if not ev.nonmoving[w] and int(w) not in red.moving_ancestors[v]:
                return False
    return True


# --- every tree within the bound survives (enumeration) ---------------------------------------------
# n = 7 enumerates 16,807 labelled trees (about 20 s a case on the shared machine): two cases of it, slow
ENUM = (
    [("paper", n, h, s) for n in (5, 6) for h in (1, 3, 10) for s in range(2)]
    + [pytest.param("paper", 7, h, 0, marks=pytest.mark.slow) for h in (3, 10)]
    + [("sparse", 6, h, s) for h in (2, 10) for s in range(3)]
)


def _make(gen: str, n: int, h: int | None, seed: int) -> Instance:
    return make_case(gen, n, h, seed, density=0.4, unlimited_share=0.2)


@pytest.mark.parametrize(("gen", "n", "h", "seed"), ENUM)
def test_every_tree_within_the_bound_keeps_its_placements(gen, n, h, seed):
    inst = _make(gen, n, h, seed).normalized
    root = inst.root_index()
    red = reduce(inst, root)
    trees = []
    for seq in itertools.product(range(n), repeat=n - 2):
        ev = evaluate(inst, root_tree(n, prufer_to_edges(list(seq), n), root))
        if ev.feasible:
            trees.append(ev)
    costs = np.array([ev.cost for ev in trees])
    best = float(costs.min())
    for factor in FACTORS:
        U = best * factor
        pr = prune(red, inst, U)
        within = [ev for ev in trees if ev.cost <= U * (1 + PRUNE_RTOL)]
        assert within, "the optimum is within every bound tried"
        assert all(_placements_kept(pr, ev, root) for ev in within)
        assert pr.stats["anchor_pairs"] <= red.stats["anchor_pairs"]


def _heavy(n, seed, hmax):
    """Background traffic and a hub with three heavy partners: the placement split bound couples placements."""
    base = random_instance(n, seed, hmax=hmax, density=0.5)
    rng = np.random.default_rng([11, n, seed])
    flows = base.flows * 0.05
    hub = int(rng.integers(n))
    for other in rng.choice([v for v in range(n) if v != hub], size=min(3, n - 1), replace=False):
        flows[hub, other] += 1.0 + rng.random()
    return dataclasses.replace(base, flows=flows)


@pytest.mark.parametrize(
    ("n", "seed", "h"), [(5, 7, 1), (6, 6, 2), (6, 11, 2), pytest.param(7, 9, 1, marks=pytest.mark.slow)]
)
def test_trees_within_the_bound_keep_their_placements_under_the_placement_split_bounds(n, seed, h):
    """As above, where the per-placement bounds of the placement split bound are not all equal (they prune)."""
    inst = _heavy(n, seed, h).normalized
    root = inst.root_index()
    red = reduce(inst, root)
    trees = []
    for seq in itertools.product(range(n), repeat=n - 2):
        ev = evaluate(inst, root_tree(n, prufer_to_edges(list(seq), n), root))
        if ev.feasible:
            trees.append(ev)
    best = min(ev.cost for ev in trees)
    for factor in FACTORS:
        U = best * factor
        pr = prune(red, inst, U)
        old = prune(red, inst, U, placement_bounds=False)
        assert all(_placements_kept(pr, ev, root) for ev in trees if ev.cost <= U * (1 + PRUNE_RTOL))
        assert pr.stats["anchor_pairs"] <= old.stats["anchor_pairs"]


def test_pruning_removes_placements_when_the_bound_is_tight():
    """Not vacuous: on the paper's set-up at n = 30 the optimum's bound removes most anchors."""
    inst = make_instance("uniform", 30, seed=0, hmax=10).normalized
    root = inst.root_index()
    red = reduce(inst, root)
    best, tree, _ = _solve_on(inst, root, red)
    pr = prune(red, inst, best)
    assert pr.stats["pruned_anchor_pairs"] > red.stats["anchor_pairs"] // 2
    assert pr.stats["pruned_levels"] > 0 and pr.stats["pruned_parent_arcs"] > 0
    assert _placements_kept(pr, evaluate(inst, tree), root)
    # a looser bound never removes more
    loose = prune(red, inst, best * 1.05)
    assert loose.stats["anchor_pairs"] >= pr.stats["anchor_pairs"]
    assert all(set(pr.anchors.get(v, ())) <= set(loose.anchors.get(v, ())) for v in pr.anchors)


# --- same optimum as the full model -------------------------------------------------------------------
# Every known optimum runs with -m slow (two MILP solves each: minutes in all); the default run keeps one
# of each kind: an OCST benchmark, a non-default root, a team budget, degree limits, both, unlimited
# budgets, random rates, h_max 10 at n = 10.
DEFAULT_KNOWN = {
    "ocst_Berry_6_s2_h3",
    "paper_n06_s1_h3_r3",
    "paper_n07_s23_h10_T3",
    "paper_n07_s33_h3_D3",
    "paper_n08_s44_h3_T3_D3",
    "paper_n07_s107_hinf",
    "random_n07_s10_h10_d0.5_int",
    "paper_n10_s110_h10",
}


def _feasible_known():
    out = []
    for f in KNOWN:
        inst = read_instance(f)
        if inst.meta["known_optimum"]["objective"] is not None:
            out.append(pytest.param(f, id=f.stem, marks=[] if f.stem in DEFAULT_KNOWN else [pytest.mark.slow]))
    return out


@pytest.mark.parametrize("path", _feasible_known())
def test_pruned_model_reaches_every_known_optimum(path):
    """U = optimum x 1.05, then U = the optimum: both reach it, and the first one's optimal tree survives the second."""
    inst = read_instance(path)
    known = float(inst.meta["known_optimum"]["objective"])
    norm = inst.normalized
    root = inst.root_index()
    red = reduce(norm, root)
    loose = prune(red, norm, known / inst.flow_scale * 1.05)
    value, tree, _ = _solve_on(inst, root, loose)
    assert value * inst.flow_scale == pytest.approx(known, rel=RTOL)
    tight = prune(red, norm, known / inst.flow_scale)
    assert _placements_kept(tight, evaluate(norm, tree), root), "an optimal tree was pruned"
    value, _, _ = _solve_on(inst, root, tight, start=tree)
    assert value * inst.flow_scale == pytest.approx(known, rel=RTOL)


# n = 8 enumerates 262,144 trees (10-20 s: slow); n = 9 takes minutes, too long for the suite
RANDOM = [(n, h, s) for n in (6, 7) for h in (2, 10) for s in range(2)] + [
    pytest.param(8, 10, 0, marks=pytest.mark.slow),
    pytest.param(8, 3, 1, marks=pytest.mark.slow),
]


@pytest.mark.parametrize(("n", "h", "seed"), RANDOM)
def test_pruned_model_equals_brute_force_on_random_instances(n, h, seed):
    rng = np.random.default_rng([n, h, seed])
    inst = random_instance(n, seed, hmax=h, density=0.5, integer_rates=bool(seed), unlimited_share=0.1)
    if seed == 1:  # limits too: the bound arguments hold under a team budget and degree limits
        inst = inst.with_limits(max_total_hops=int(rng.integers(2, 6)), default_max_degree=3)
    root = inst.root_index()
    opt_tree, opt, _ = brute_force(inst, root)
    if opt_tree is None:
        pytest.skip("no tree meets the drawn limits")
    norm = inst.normalized
    red = reduce(norm, root)
    for factor in FACTORS:
        pr = prune(red, norm, opt / inst.flow_scale * factor)
        value, _, _ = _solve_on(inst, root, pr)
        assert value * inst.flow_scale == pytest.approx(opt, rel=RTOL)
        _assert_loads_exactly(inst, root, pr, opt_tree)  # the incumbent is still a MIP start


@pytest.mark.parametrize("n", [20, pytest.param(25, marks=pytest.mark.slow)])  # n = 25: 20 s (the full model)
def test_incumbent_of_the_local_search_loads_into_the_pruned_model(n):
    from milp_topo import solve

    inst = make_instance("hotspot", n, seed=1, hmax=10)
    root = inst.root_index()
    sol = solve(inst, method="local")
    norm = inst.normalized
    red = reduce(norm, root)
    pr = prune(red, norm, sol.objective / inst.flow_scale)
    _assert_loads_exactly(inst, root, pr, sol.evaluation.parent)
    value, _, _ = _solve_on(inst, root, pr, start=sol.evaluation.parent)
    full, _, _ = _solve_on(inst, root, red)
    assert value == pytest.approx(full, rel=RTOL)


# --- the interface --------------------------------------------------------------------------------------
def test_an_infinite_bound_prunes_nothing():
    inst = paper_instance(8, 0, 3).normalized
    red = reduce(inst, inst.root_index())
    pr = prune(red, inst, float("inf"))
    assert pr.anchors == red.anchors and pr.level_cap == red.level_cap and pr.parents == red.parents
    assert pr.stats["pruned_anchor_pairs"] == 0 and pr.stats["prune_rounds"] == 0


def test_fixed_parents_are_refused():
    inst = paper_instance(6, 0, 3)
    r = inst.root_index()
    red = reduce(inst, r, fixed_parents={})
    with pytest.raises(ValueError, match="fixed_parents"):
        prune(red, inst, 1.0)


def test_deadline_is_a_deadline_and_stops_in_time():
    """An expired deadline raises at once; a short one stops the pruning soon after it passes.

    The time is the test's own clock: at n = 100 the whole pruning, timed after a
    first run has filled the instance's caches, takes about 0.09 s on an idle
    machine (0.2 s with the first run's set-up, which let a pruning that ignored its
    deadline pass); with a deadline at a quarter of that (at most 0.1 s) it must
    stop (``TimeUp`` from the final derivation) within half the whole time of the
    deadline.  A pruning whose rounds and bounds ignore the deadline fails it.
    """
    inst = paper_instance(8, 1, 10).normalized
    red = reduce(inst, inst.root_index(), deadline=Deadline.never())
    with pytest.raises(TimeUp):
        prune(red, inst, 10.0, deadline=Deadline.after(0.0))
    with pytest.raises(TimeUp):
        reduce(inst, inst.root_index(), deadline=Deadline.after(0.0))
    assert prune(red, inst, 10.0, deadline=Deadline.after(60.0)).anchors == prune(red, inst, 10.0).anchors

    from milp_topo import solve

    big = make_instance("hotspot", 100, seed=0, hmax=10)
    root = big.root_index()
    unit = big.normalized
    red = reduce(unit, root)
    upper = solve(big, method="greedy").objective / big.flow_scale
    prune(red, unit, upper)  # the instance's cached parts (distances, bounds' set-up) once, outside the clock
    t0 = time.perf_counter()
    whole = prune(red, unit, upper)
    whole_seconds = time.perf_counter() - t0
    assert whole.stats["pruned_anchor_pairs"] > 0
    limit = min(0.1, 0.25 * whole_seconds)  # well inside the whole pruning
    # The best of three tries: a loaded machine may stall a test worker once for half a second
    # (the clean-clone CI saw 0.57 s once, at a limit of 0.05 s); a pruning that does not look at
    # its deadline overruns every try.
    tries = []
    for _ in range(3):
        t0 = time.perf_counter()
        with pytest.raises(TimeUp):
            prune(red, unit, upper, deadline=Deadline.after(limit))
        tries.append(time.perf_counter() - t0)
        if tries[-1] < limit + 0.5 and tries[-1] < limit + 0.5 * whole_seconds:
            break
    took = min(tries)
    assert took < limit + 0.5 and took < limit + 0.5 * whole_seconds, (tries, limit, whole_seconds)


def test_units_do_not_change_what_is_pruned():
    """The same placements pruned at every unit of the rates, and some are: a pruning that removes
    nothing would give the same (empty) removals at every unit."""
    base = make_instance("teams", 20, seed=2, hmax=10)
    root = base.root_index()
    best, _, _ = _solve_on(base, root, reduce(base.normalized, root))
    kept = None
    pruned = set()
    for scale in (1e-6, 1.0, 1e6):
        inst = dataclasses.replace(base, flows=base.flows * scale)
        red = reduce(inst, root)
        pr = prune(red, inst, best * inst.flow_scale)
        sets = {v: sorted(a) for v, a in pr.anchors.items()}
        kept = sets if kept is None else kept
        assert sets == kept
        pruned.add(tuple(sorted((k, v) for k, v in pr.stats.items() if k.startswith("pruned_"))))
    assert len(pruned) == 1
    assert dict(next(iter(pruned)))["pruned_anchor_pairs"] > 0


@pytest.mark.parametrize(
    ("n", "h", "seed"),
    [(6, 10, 0), pytest.param(6, 10, 3, marks=pytest.mark.slow), pytest.param(7, 10, 1, marks=pytest.mark.slow)],
)
def test_placement_distances_are_lower_bounds_in_every_feasible_tree(n, h, seed):
    """Pair by pair: in every feasible tree, d(v, x) >= the bound of v's own placement (or of v staying)."""
    inst = paper_instance(n, seed, h)
    root = inst.root_index()
    red = reduce(inst, root)
    pb_inputs = _placement_inputs(inst, red)
    checked = 0
    for seq in itertools.product(range(n), repeat=n - 2):
        parent = root_tree(n, prufer_to_edges(list(seq), n), root)
        ev = evaluate(inst, parent)
        if not ev.feasible:
            continue
        dist = _tree_distances(parent)
        for v in red.movable:
            if ev.nonmoving[v]:
                ell = placement_distances(v, [v], [0], *pb_inputs, stay=True)[0, 0]
            else:
                a = int(ev.anchor[v])
                lev = int(dist[v, a])
                A = red.anchors[v]
                ell = placement_distances(v, A, [red.level_cap[v, w] for w in A], *pb_inputs)[A.index(a), lev - 1]
            assert (ell <= dist[v] + 1e-12).all()
            checked += 1
    assert checked > 100


def _placement_inputs(inst, red):
    from milp_topo.core.tree.parent_array import ancestor_matrix
    from milp_topo.exact.milp.prune import _nearest_other_anchor

    n = inst.n
    forced = red.forced
    inA = np.zeros((n, n), dtype=bool)
    CAP = np.zeros((n, n), dtype=np.int64)
    for x, a in red.anchors.items():
        inA[a, x] = True
        CAP[a, x] = [red.level_cap[x, w] for w in a]
    D = np.asarray(inst.gi_distances, dtype=np.int64)
    E = _nearest_other_anchor(D, red.anchors, forced)
    h = inst.budget_caps()
    shrink = np.where(forced, 0, h)
    Lb = np.maximum(D - shrink[:, None] - shrink[None, :], 1)
    return forced, inA, CAP, E, D, ancestor_matrix(red.initial_parent), Lb


def _tree_distances(parent):
    from milp_topo.core.tree.parent_array import parent_to_edges, tree_distances

    return tree_distances(len(parent), parent_to_edges(parent))


@pytest.mark.parametrize(("n", "h", "seed"), [(6, 10, 0), (7, 3, 1), (7, 10, 2)])
def test_the_ancestor_formulation_reads_the_pruned_sets_too(n, h, seed):
    inst = random_instance(n, seed, hmax=h, density=0.5, integer_rates=False, unlimited_share=0.1)
    root = inst.root_index()
    opt_tree, opt, _ = brute_force(inst, root)
    norm = inst.normalized
    pr = prune(reduce(norm, root), norm, opt / inst.flow_scale)
    if not pr.movable:
        assert evaluate(inst, pr.initial_parent).cost == pytest.approx(opt, rel=RTOL)
        return
    m = build_model(inst, root, formulation="ancestor", normalize=True, reductions=pr, start=opt_tree)
    res = solve_model(m)
    assert res.proven and res.objective * inst.flow_scale == pytest.approx(opt, rel=RTOL)


def _per_call_row(inst, root, R, v):
    """The node row's budget-aware bound as it was computed before the shared set-up: one full call."""
    from milp_topo.core.bounds.budget_aware import partial_budget_aware_bound

    rest = R.copy()
    rest[v, :] = 0.0
    rest[:, v] = 0.0
    return partial_budget_aware_bound(inst, root, sym_flows=rest)


@pytest.mark.parametrize(
    ("kind", "n", "seed", "hmax"),
    [("hotspot", 30, 0, 10), ("mixed", 40, 1, 3), ("uniform", 24, 2, 2), ("teams", 36, 3, 10), ("gravity", 12, 4, 1)],
)
def test_shared_budget_aware_set_up_gives_the_per_call_bounds(kind, n, seed, hmax):
    """:class:`BudgetAwareBound`: ``value`` is the per-call function's bound bit for bit, and
    ``without(terms(R), v)`` (the incremental node row) is the per-call bound of ``R`` without
    ``v``'s row and column, for every node (movable and forced), to float rounding."""
    from milp_topo.core.bounds.budget_aware import BudgetAwareBound, partial_budget_aware_bound

    inst = make_instance(kind, n, seed=seed, hmax=hmax).normalized
    root = inst.root_index()
    S = np.asarray(inst.sym_flows, dtype=float)
    rng = np.random.default_rng(seed)
    mask = rng.random(S.shape) < 0.3
    part = np.where(mask | mask.T, 0.0, S)  # a requirement like the split's rest: some pairs dropped
    aware = BudgetAwareBound(inst, root)
    assert aware.forced.any() and (~aware.forced).any()
    for R in (S, part):
        assert aware.value(R) == partial_budget_aware_bound(inst, root, sym_flows=R)
        terms = aware.terms(R)
        for v in range(n):
            got, got_exact = aware.without(terms, v)
            want, want_exact = _per_call_row(inst, root, R, v)
            assert got_exact == want_exact
            assert got == pytest.approx(want, rel=1e-12, abs=1e-12), (v, bool(aware.forced[v]))


@pytest.mark.parametrize(("kind", "n", "seed"), [("hotspot", 40, 0), ("mixed", 40, 3), ("teams", 40, 2)])
def test_prune_with_the_shared_node_rows_equals_prune_with_per_call_rows(kind, n, seed, monkeypatch):
    """The whole pruning is unchanged by the shared/incremental node rows: same Reductions as with
    one full budget-aware call per node (the code before the shared set-up).

    On these instances the node rows prune placements that the bounds computed once keep
    (against ``row_bounds=0``), so a wrong node row changes the result; the per-call
    version is shown taken once per node row.  (mixed n = 40 seed 1 and teams n = 30
    seed 2, the cases before, prune exactly as much without the node rows: there the
    comparison could not fail.)
    """
    from milp_topo import solve
    from milp_topo.core.bounds.cascade import reported_bound
    from milp_topo.exact.milp import prune as prune_module

    inst = make_instance(kind, n, seed=seed, hmax=10)
    root = inst.root_index()
    sol = solve(inst, method="local")
    reported_bound(inst, root, target=sol.objective)
    unit = inst.normalized
    upper = sol.objective / inst.flow_scale
    red = reduce(unit, root)
    # a slightly lower U so that the node rows have something to prune
    fast = prune(red, unit, upper * 0.999)
    without_rows = prune(red, unit, upper * 0.999, row_bounds=0)
    assert fast.stats["pruned_anchor_pairs"] > without_rows.stats["pruned_anchor_pairs"]
    calls = []

    def per_call(self, rest, v):
        calls.append(v)
        R = (self.S - self.S1 if self.table is not None else self.S - self.row_heavy) / self.instance.flow_scale
        return _per_call_row(self.instance, self.red.root, R, v)[0]

    monkeypatch.setattr(prune_module._PlacementBounds, "_aware_without", per_call)
    slow = prune(red, unit, upper * 0.999)
    assert len(calls) == fast.stats["prune_row_bounds"] > 0
    assert fast.stats == slow.stats
    assert fast.anchors == slow.anchors and fast.level_cap == slow.level_cap
    assert np.array_equal(fast.forced, slow.forced) and fast.parents == slow.parents
