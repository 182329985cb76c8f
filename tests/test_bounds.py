"""Lower bounds: the fast Gomory-Hu tree against the exact routine, scale invariance, and the bounds that know
the budgets against brute force."""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import time

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from milp_topo import solve
from milp_topo.core.bounds.cascade import (
    best_star_cost,
    budget_aware_bound,
    distance_bound,
    max_spanning_tree_bound,
    reported_bound,
    split_bound,
)
from milp_topo.core.bounds.gomory_hu import certified_min_cut, gomory_hu, gusfield_cut_tree, gusfield_cut_tree_exact
from milp_topo.core.bounds.min_cut import SMALL_NETWORK, FlowNetwork
from milp_topo.core.contract.result import Deadline, TimeUp
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.evaluate import evaluate, traffic
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.exact.bruteforce import brute_force
from milp_topo.generators.paper_instances import paper_instance, random_instance
from milp_topo.generators.patterns import make_instance


def _cost(inst, parent):
    n = inst.n
    return traffic(inst, root_tree(n, [(v, int(parent[v])) for v in range(1, n)], 0))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("kind", ["paper", "integer", "sparse"])
def test_fast_tree_costs_what_the_exact_tree_costs(kind, seed):
    n = 25
    if kind == "paper":
        inst = paper_instance(n, seed, None)
    else:
        inst = random_instance(n, seed, density=0.3 if kind == "sparse" else 1.0, integer_rates=kind == "integer")
    fast, _, flows = gusfield_cut_tree(inst.sym_flows, certified=True)
    exact, _ = gusfield_cut_tree_exact(inst.sym_flows)
    cost = _cost(inst, fast)
    assert cost == pytest.approx(_cost(inst, exact), rel=1e-13, abs=1e-13)
    assert flows.sum() <= cost + 1e-13 and cost - flows.sum() <= 1e-12 * max(1.0, cost)
    gh = gomory_hu(inst)
    assert gh.cost == pytest.approx(cost, rel=1e-13) and gh.flow_bound <= gh.cost


@pytest.mark.parametrize("seed", range(5))
def test_certified_min_cut_is_a_minimum_cut(seed):
    inst = random_instance(14, seed, density=0.5)
    S = inst.sym_flows
    g = nx.Graph()
    for a in range(14):
        for b in range(a + 1, 14):
            if S[a, b] > 0:
                g.add_edge(a, b, capacity=float(S[a, b]))
    g.add_nodes_from(range(14))
    rng = np.random.default_rng(seed)
    for _ in range(5):
        s, t = (int(x) for x in rng.choice(14, size=2, replace=False))
        side, flow = certified_min_cut(S, s, t)
        value = S[np.ix_(side, ~side)].sum()
        assert side[s] and not side[t]
        reference, _ = nx.minimum_cut(g, s, t)
        assert value == pytest.approx(reference, rel=1e-9, abs=1e-12)
        assert flow <= value + 1e-15 and value - flow <= 1e-13 * max(value, 1e-300) + 1e-300


def test_no_flow_at_all_gives_a_zero_tree():
    inst = random_instance(5, 0, density=0.0)
    gh = gomory_hu(inst)
    assert gh.cost == 0.0 and len(gh.edges) == 4


# --- scale invariance (issue 10) -------------------------------------------------------------


def _scaled(inst, factor):
    return dataclasses.replace(inst, flows=inst.flows * factor)


@pytest.mark.parametrize("exponent", [-12, -6, -1, 0, 3, 7, 12])
def test_gomory_hu_is_scale_invariant(exponent):
    base = random_instance(12, exponent + 20, density=0.6)
    ref = gomory_hu(base)
    factor = 10.0**exponent
    gh = gomory_hu(_scaled(base, factor))
    assert sorted(map(sorted, gh.edges)) == sorted(map(sorted, ref.edges))
    assert gh.cost == pytest.approx(ref.cost * factor, rel=1e-12)
    assert gh.flow_bound <= gh.cost and gh.cost - gh.flow_bound <= 1e-12 * gh.cost


@settings(max_examples=25, deadline=None)
@given(exponent=st.floats(-12, 12), seed=st.integers(0, 50))
def test_property_bounds_scale_exactly(exponent, seed):
    base = random_instance(8, seed, hmax=2, density=0.7)
    factor = 10.0**exponent
    inst = _scaled(base, factor)
    root = base.root_index()
    assert gomory_hu(inst).cost == pytest.approx(gomory_hu(base).cost * factor, rel=1e-12)
    assert budget_aware_bound(inst, root) == pytest.approx(budget_aware_bound(base, root) * factor, rel=1e-12)
    assert max_spanning_tree_bound(inst) == pytest.approx(max_spanning_tree_bound(base) * factor, rel=1e-12)


@pytest.mark.parametrize(
    "flows",
    [
        # The extremes the instance accepts (subnormal rates and ranges past 1/smallest-normal are
        # refused there: tests/test_hostile_input.py).
        {(0, 2): 2.2250738585072014e-308, (1, 3): 2.2250738585072014e-308},  # the smallest normal
        {(0, 2): 1e300, (1, 3): 1e-7, (0, 3): 1.0},  # 307 orders of magnitude apart
        {(0, 2): 4.4e-308, (1, 3): 3e-308, (2, 3): 2.3e-308},  # around the smallest normal
        {(0, 1): 1e300, (1, 2): 1e300, (2, 3): 1e300, (0, 3): 1e300},
    ],
)
def test_extreme_rates_never_overflow(flows):
    inst = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], flows=flows, default_budget=1, root=0)
    gh = gomory_hu(inst)
    _, best, _ = brute_force(inst.with_budgets([None] * 4), 0)
    assert math.isfinite(gh.cost) and gh.cost == pytest.approx(best, rel=1e-12)
    _, opt, _ = brute_force(inst, 0)
    lb = reported_bound(inst, 0)
    assert lb.value <= opt * (1 + 1e-12) and math.isfinite(lb.value)


# --- issue 28: every step of the reported bound is scale-free ---------------------------------


def _in_unit(inst, factor):
    """Every rate multiplied by ``factor``, through the validating reader: a user's file in that unit."""
    doc = inst.to_dict()
    for flow in doc["flows"]:
        flow["rate"] *= factor
    return Instance.from_dict(doc)


@functools.cache
def _hotspot60():
    """Issue 28's ``hotspot60``: ``milp-topo generate --traffic hotspot --nodes 60 --hmax 5 --seed 1``."""
    return make_instance("hotspot", 60, seed=1, hmax=5)


@pytest.mark.parametrize("factor", [3.0, 1e6, 1e-3, 7.0])
def test_the_reported_bound_does_not_depend_on_the_unit(factor):
    """Every stage, the placement split bound's search included (it moved by 3.7e-5 at x3: a tie broken by noise)."""
    base = _hotspot60()
    root = base.root_index()
    ref = reported_bound(base, root)
    got = reported_bound(_in_unit(base, factor), root)
    assert ref.source == got.source == "placement_split"
    assert got.value / factor == pytest.approx(ref.value, rel=1e-9)


def test_local_reports_the_same_bound_tree_and_status_in_every_unit():
    """Issue 28: ``solve hotspot60.json --method local`` reported 9.261339 at x1, 9.261682 at x3, 9.261441 at x1e6."""
    base = _hotspot60()
    ref = solve(base, method="local")
    assert ref.info["bound_source"] == "placement_split"  # the stage that moved
    for factor in (3.0, 1e6):
        sol = solve(_in_unit(base, factor), method="local")
        assert (sol.status, sol.termination) == (ref.status, ref.termination)
        assert sol.info["bound_source"] == ref.info["bound_source"]
        assert np.array_equal(sol.evaluation.parent, ref.evaluation.parent)
        assert sol.objective / factor == pytest.approx(ref.objective, rel=1e-9)
        assert sol.lower_bound / factor == pytest.approx(ref.lower_bound, rel=1e-9)


def test_an_expired_deadline_raises_time_up_and_caches_nothing():
    inst = paper_instance(30, 1, None)
    with pytest.raises(TimeUp):
        gomory_hu(inst, deadline=Deadline(0.0))
    assert inst.memo.gomory_hu is None and inst.normalized.memo.gomory_hu is None
    lb = reported_bound(inst, 0, deadline=Deadline(0.0))
    assert lb.source == "max_spanning_tree" and lb.unconstrained is None
    assert lb.value == max_spanning_tree_bound(inst)
    assert gomory_hu(inst).cost >= lb.value  # computed afterwards, unhurried


@pytest.mark.parametrize("seed", range(3))
def test_igraph_and_scipy_back_ends_agree(seed):
    pytest.importorskip("igraph")
    S = paper_instance(30, seed, None).normalized.sym_flows
    a = gusfield_cut_tree(S, certified=True, backend="scipy")
    b = gusfield_cut_tree(S, certified=True, backend="igraph")
    assert a[1][1:].sum() == pytest.approx(b[1][1:].sum(), rel=1e-13)
    assert b[2].sum() <= b[1][1:].sum() * (1 + 1e-15)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize(
    ("n", "other"), [(2, "python"), (5, "python"), (12, "python"), (16, "python"), (5, "ortools"), (40, "ortools")]
)
def test_python_ortools_and_scipy_back_ends_agree(seed, n, other):
    """The pure-Python max-flow (tiny networks) and OR-Tools' give scipy's cuts: same values, certified flows.

    Every third case spreads the capacities over 18 orders of magnitude, so that the
    queries take several refinement rounds (each back end's flow per edge).
    """
    rng = np.random.default_rng([seed, n])
    S = rng.random((n, n)) * (rng.random((n, n)) < 0.5)  # sparse, with isolated nodes sometimes
    S = S + S.T
    if seed % 3 == 0:
        S = S * 10.0 ** rng.integers(-9, 9, size=(n, n))  # widely spread: several refinement rounds
        S = np.maximum(S, S.T)
    np.fill_diagonal(S, 0.0)
    a = gusfield_cut_tree(S, certified=True, backend="scipy")
    b = gusfield_cut_tree(S, certified=True, backend=other)
    assert a[1][1:].sum() == pytest.approx(b[1][1:].sum(), rel=1e-12, abs=1e-300)
    assert b[2].sum() <= b[1][1:].sum() * (1 + 1e-15)
    for s_, t_ in [(0, n - 1), (n // 2, 0)] if n > 1 else []:
        side_a, flow_a = FlowNetwork(S, backend="scipy").min_cut(s_, t_)
        side_b, flow_b = FlowNetwork(S, backend=other).min_cut(s_, t_)
        net = FlowNetwork(S, backend=other)
        assert side_b[s_] and not side_b[t_]
        assert net.cut_value(side_b) == pytest.approx(net.cut_value(side_a), rel=1e-12, abs=1e-300)
        assert flow_b <= net.cut_value(side_b) * (1 + 1e-15)


def test_auto_back_end_is_python_only_on_tiny_networks():
    assert FlowNetwork(np.ones((SMALL_NETWORK, SMALL_NETWORK))).backend == "python"
    assert FlowNetwork(np.ones((SMALL_NETWORK + 1, SMALL_NETWORK + 1))).backend == "ortools"
    with pytest.raises(ValueError, match="backend must be"):
        FlowNetwork(np.ones((3, 3)), backend="networkx")


# --- lower bounds that know the budgets (issue 11) ------------------------------------------


def _optimum_with_limits(inst, root):
    """Brute force over every labelled tree (Pruefer), feasibility by the evaluator (limits included)."""
    n = inst.n
    best = math.inf
    for seq in itertools.product(range(n), repeat=n - 2):
        parent = root_tree(n, prufer_to_edges(list(seq), n), root)
        ev = evaluate(inst, parent)
        if ev.feasible:
            best = min(best, ev.cost)
    return best


_SMALL = [(n, seed, hmax) for n in range(3, 8) for seed in range(6) for hmax in range(4)]


@pytest.mark.parametrize(("n", "seed", "hmax"), _SMALL)
def test_budget_aware_bound_never_exceeds_the_optimum(n, seed, hmax):
    inst = random_instance(n, seed, hmax=hmax, density=(0.4, 1.0)[seed % 2], unlimited_share=0.2 * (seed % 3 == 2))
    for root in {inst.root_index(), (seed * 5) % n}:
        _, opt, _ = brute_force(inst, root)
        aware = budget_aware_bound(inst, root)
        assert aware <= opt * (1 + 1e-12) + 1e-300
        split, exact = split_bound(inst, root)
        assert exact and split <= opt * (1 + 1e-12) + 1e-300
        lb = reported_bound(inst, root)  # Gomory-Hu not yet known to the instance
        cheap = max(max_spanning_tree_bound(inst), distance_bound(inst, root))
        gh = gomory_hu(inst).cost
        # the largest of the table's bounds; Gomory-Hu's only where it beats the others by its margin
        assert max(aware, split, cheap) <= lb.value <= max(aware, split, gh, cheap) <= opt * (1 + 1e-12) + 1e-300
        assert lb.value >= gh * (1 - 1e-12)
        # Gomory-Hu is skipped only where its ceiling (the best star) cannot beat the bound
        assert lb.unconstrained == gh or (lb.unconstrained is None and best_star_cost(inst) < lb.value)


@pytest.mark.parametrize("seed", range(4))
def test_budget_aware_bound_at_n8(seed):
    inst = paper_instance(8, seed, 1 + seed % 3)
    root = inst.root_index()
    _, opt, _ = brute_force(inst, root)
    assert budget_aware_bound(inst, root) <= opt * (1 + 1e-12)
    assert split_bound(inst, root)[0] <= opt * (1 + 1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_budget_aware_bound_with_team_and_degree_limits(seed):
    inst = random_instance(6, seed, hmax=3, density=0.8)
    root = inst.root_index()
    for limits in ({"max_total_hops": 0}, {"max_total_hops": 1}, {"max_total_hops": 3}, {"default_max_degree": 2}):
        limited = inst.with_limits(**limits)
        opt = _optimum_with_limits(limited, root)
        if math.isfinite(opt):
            assert budget_aware_bound(limited, root) <= opt * (1 + 1e-12)
            assert split_bound(limited, root)[0] <= opt * (1 + 1e-12)
    gi = traffic(inst, inst.initial_parent(root))
    assert budget_aware_bound(inst.with_limits(max_total_hops=0), root) == pytest.approx(gi, rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_budget_aware_bound_is_exact_at_the_extremes(seed):
    inst = random_instance(9, seed, density=0.7)
    root = inst.root_index()
    frozen = inst.with_budgets([0] * inst.n)
    assert budget_aware_bound(frozen, root) == pytest.approx(traffic(inst, inst.initial_parent(root)), rel=1e-12)
    free = inst.with_budgets([None] * inst.n)
    assert budget_aware_bound(free, root) == pytest.approx(gomory_hu(free).cost, rel=1e-12)


@pytest.mark.parametrize("seed", range(8))
def test_max_spanning_tree_bound_is_valid(seed):
    inst = random_instance(7, seed, hmax=None, density=(0.3, 1.0)[seed % 2])
    _, opt, _ = brute_force(inst, inst.root_index())  # unlimited budgets: opt = the unconstrained optimum
    assert max_spanning_tree_bound(inst) <= opt * (1 + 1e-12) + 1e-300
    assert max_spanning_tree_bound(inst) <= gomory_hu(inst).cost * (1 + 1e-12) + 1e-300


def test_budget_aware_bound_is_well_above_gomory_hu_where_budgets_bind():
    inst = paper_instance(60, 0, 1)
    root = inst.root_index()
    lb = reported_bound(inst, root)
    assert reported_bound(inst, root) is lb  # cached per root
    assert lb.source == "budget_aware" and lb.value > 3 * best_star_cost(inst)
    assert lb.unconstrained is None  # Gomory-Hu was not computed: its ceiling, the best star, is far below
    assert best_star_cost(inst) >= gomory_hu(inst).cost * (1 - 1e-12)  # the star bounds Gomory-Hu's value
    assert lb.value <= traffic(inst, inst.initial_parent(root)) * (1 + 1e-12)  # Gi is feasible


@pytest.mark.slow
def test_budget_aware_bound_at_n200_hmax1():
    inst = paper_instance(200, 0, 1)
    lb = reported_bound(inst, inst.root_index())
    assert lb.source == "budget_aware" and lb.value > 5 * lb.unconstrained


def test_a_hopeless_gomory_hu_is_refused_before_the_network_is_built(monkeypatch):
    """Dense n = 1000 needs minutes (benchmarks/bench_bounds.py): with 1 s left it stops at once."""
    import milp_topo.core.bounds.trivial_cut as cuts_module
    from milp_topo.core.bounds.gomory_hu import optimistic_seconds

    n = 1000
    S = np.ones((n, n))
    np.fill_diagonal(S, 0.0)
    assert optimistic_seconds(n, n * (n - 1) // 2) > 10

    def no_network(*args, **kwargs):
        raise AssertionError("the network was built")

    monkeypatch.setattr(cuts_module, "FlowNetwork", no_network)  # where Gusfield's program builds it
    with pytest.raises(TimeUp):
        gusfield_cut_tree(S, certified=True, deadline=Deadline.after(1.0))
    with pytest.raises(AssertionError, match="was built"):  # without a limit it is tried
        gusfield_cut_tree(S[:30, :30], certified=True, deadline=Deadline.after(60.0))


# --- the distance bound: budgets keep far-apart robots apart --------------------------------


def _distance_floor(inst, root):
    from milp_topo.core.bounds.cascade import forced_nonmoving

    shrink = np.where(forced_nonmoving(inst, root), 0, inst.budget_caps())
    if inst.max_total_hops is not None:
        shrink = np.minimum(shrink, inst.max_total_hops)
    return np.maximum(inst.gi_distances - shrink[:, None] - shrink[None, :], 1)


@pytest.mark.parametrize("n", [4, 5, 6])
@pytest.mark.parametrize("seed", range(6))
def test_every_feasible_tree_keeps_each_pair_at_least_the_distance_floor_apart(n, seed):
    """The lemma behind distance_bound, pair by pair, on every labelled tree."""
    rng = np.random.default_rng([n, seed, 5])
    inst = paper_instance(n, seed, int(rng.choice([1, 2, 3, 10])))
    if seed % 3 == 1:
        inst = inst.with_limits(max_total_hops=int(rng.integers(0, 5)))
    root = inst.root_index()
    floor = _distance_floor(inst, root)
    from milp_topo.core.tree.parent_array import tree_distances

    for seq in itertools.product(range(n), repeat=n - 2):
        edges = prufer_to_edges(list(seq), n)
        parent = root_tree(n, edges, root)
        ev = evaluate(inst, parent)
        if not ev.feasible:
            continue
        d = tree_distances(n, edges)
        off = np.ones((n, n), dtype=bool)
        np.fill_diagonal(off, False)
        assert (d[off] >= floor[off]).all(), (seq, d, floor)


@pytest.mark.parametrize(
    "n,seed,hmax",
    [(n, seed, h) for n in (5, 6) for seed in range(4) for h in (0, 1, 3, None)] + [(7, 1, 3), (7, 2, 10)],
)
def test_distance_bound_never_exceeds_the_optimum(n, seed, hmax):
    from milp_topo.core.bounds.cascade import distance_bound

    inst = paper_instance(n, seed, hmax)
    if seed % 2:
        inst = inst.with_limits(max_total_hops=seed)
    root = inst.root_index()
    opt = _optimum_with_limits(inst, root)
    bound = distance_bound(inst, root)
    assert bound <= opt * (1 + 1e-12)
    assert bound >= max_spanning_tree_bound(inst) * (1 - 1e-12)
    if hmax == 0:  # nothing moves: the bound is T(Gi), the optimum
        assert bound == pytest.approx(opt, rel=1e-12)


def test_distance_bound_is_far_above_the_spanning_tree_bound_where_trees_are_deep():
    """n = 400, h_max = 10 (uniform random trees are deep): within 10% of greedy, 5x the spanning-tree bound."""
    from milp_topo.core.bounds.cascade import distance_bound
    from milp_topo.generators.patterns import make_instance
    from milp_topo.heuristics.paper.greedy import greedy_tree

    inst = make_instance("uniform", 400, seed=0, hmax=10)
    root = inst.root_index()
    bound = distance_bound(inst, root)
    assert bound > 5 * max_spanning_tree_bound(inst)
    greedy = evaluate(inst, greedy_tree(inst.normalized, root).parent)
    assert greedy.feasible and bound <= greedy.cost <= 1.1 * bound
    lb = reported_bound(inst, root, deadline=Deadline.after(0.0))
    assert lb.source == "distance" and lb.value == pytest.approx(bound, rel=1e-12)


# --- the anytime budget-aware bound -----------------------------------------------------------


class _AfterChecks(Deadline):
    """A deadline that passes at its ``k``-th look (the clock plays no part)."""

    def __init__(self, k: int):
        super().__init__(time.perf_counter() + 1e6)
        object.__setattr__(self, "left", [k])  # a Deadline is frozen: the count is a mutable cell

    def expired(self) -> bool:
        self.left[0] -= 1
        return self.left[0] < 0


def _structured(kind, n, seed, hmax):
    from milp_topo.generators.patterns import make_instance

    return make_instance(kind, n, seed=seed, hmax=hmax)


@pytest.mark.parametrize(
    ("kind", "n", "seed", "hmax"), [("hotspot", 60, 0, 10), ("teams", 60, 1, 10), ("uniform", 40, 0, 3)]
)
def test_partial_budget_aware_bound_is_valid_wherever_the_deadline_stops_it(kind, n, seed, hmax):
    from milp_topo.core.bounds.cascade import partial_budget_aware_bound

    inst = _structured(kind, n, seed, hmax)
    root = inst.root_index()
    full, exact = partial_budget_aware_bound(inst, root)
    assert exact and full == pytest.approx(budget_aware_bound(inst, root), rel=1e-15)
    values = []
    with pytest.raises(TimeUp):  # passed before it starts
        partial_budget_aware_bound(inst, root, deadline=_AfterChecks(0))
    for k in range(1, 80, 3):
        value, done = partial_budget_aware_bound(inst, root, deadline=_AfterChecks(k))
        assert value <= full * (1 + 1e-12)
        if done:
            assert value == pytest.approx(full, rel=1e-12)
        values.append(value)
    assert values[-1] == pytest.approx(full, rel=1e-12)  # 80 looks are enough here
    if kind == "hotspot":  # heavy pairs: the two-hop flows fall short, so the cuts matter
        assert min(values[1:]) < full * (1 - 1e-4)


@pytest.mark.parametrize(
    ("kind", "n", "seed", "hmax"),
    [("hotspot", 60, 0, 10), ("teams", 60, 1, 10), ("uniform", 60, 2, 10), ("gravity", 40, 0, 3), ("mixed", 40, 1, 1)],
)
def test_saturated_cuts_are_skipped_without_changing_the_bound(kind, n, seed, hmax, monkeypatch):
    """A cut whose cheap flow meets an upper bound is not computed; with none skipped the value is the same."""
    import milp_topo.core.bounds.budget_aware as aware_module

    inst = _structured(kind, n, seed, hmax)
    root = inst.root_index()
    fast = aware_module.partial_budget_aware_bound(inst, root)
    monkeypatch.setattr(aware_module, "SATURATED_RTOL", -1.0)  # every cut by a certified max-flow
    full = aware_module.partial_budget_aware_bound(inst, root)
    assert fast[1] and full[1]
    assert fast[0] == pytest.approx(full[0], rel=1e-12)


def test_paper_instances_budget_aware_bound_unchanged_by_skipping(monkeypatch):
    import milp_topo.core.bounds.budget_aware as aware_module

    for inst in (paper_instance(60, 0, 1), paper_instance(60, 1, 3)):
        root = inst.root_index()
        fast = aware_module.partial_budget_aware_bound(inst, root)[0]
        with monkeypatch.context() as m:
            m.setattr(aware_module, "SATURATED_RTOL", -1.0)
            full = aware_module.partial_budget_aware_bound(inst, root)[0]
        assert fast == pytest.approx(full, rel=1e-12)


def test_a_partial_bound_is_kept_for_a_call_with_no_more_time():
    inst = _structured("hotspot", 60, 0, 10)
    root = inst.root_index()
    full = budget_aware_bound(inst, root)
    first = reported_bound(inst, root, deadline=_AfterChecks(4))
    assert first.source == "budget_aware" and first.value < full * (1 - 1e-4)
    assert reported_bound(inst, root, deadline=Deadline.after(30.0)) is first  # 30 s <= twice what it had
    done = reported_bound(inst, root)  # no limit: computed to the end, then cached
    assert done.value >= full * (1 - 1e-12) and done.source in ("budget_aware", "split", "placement_split")
    assert reported_bound(inst, root, deadline=Deadline.after(1.0)) is done


def test_the_split_bound_charges_far_heavy_pairs_their_distance():
    """Hotspot traffic: heavy pairs the budgets keep apart; the split bound is well above the cut bound alone.

    n = 40 (seed 0, h_max 10; optimum 5.7253 from benchmarks/results/bench_traffic.md) and n = 200.
    """
    for n, optimum in ((40, 5.7253), (200, 9.91343)):
        inst = _structured("hotspot", n, 0, 10)
        root = inst.root_index()
        aware = budget_aware_bound(inst, root)
        split, exact = split_bound(inst, root)
        assert exact and split <= optimum * (1 + 1e-5)
        if n == 200:
            assert split > aware * 1.015  # 9.811 against 9.629
            # the cascade's own best; with no tree to prove (no target) the gap-only
            # placement-split stage runs after it and is stronger still
            assert reported_bound(inst, root, target=split).source == "split"
            strong = reported_bound(dataclasses.replace(inst), root)
            assert strong.source == "placement_split" and split < strong.value <= optimum * (1 + 1e-5)


def test_the_cascade_walks_the_table(monkeypatch):
    """reported_bound is the table: without the budget-aware and split rows, the best of the others is reported."""
    import milp_topo.core.bounds.cascade as lb

    inst = _structured("hotspot", 40, 0, 10)
    root = inst.root_index()
    full = reported_bound(inst, root)
    order = [
        "max_spanning_tree",
        "distance",
        "budget_aware",
        "split",
        "degree_counting",
        "team_budget",
        "placement_split",
        "gomory_hu",
    ]
    assert [stage.source for stage in lb.BOUNDS] == order
    short = tuple(stage for stage in lb.BOUNDS if stage.source not in ("budget_aware", "split", "placement_split"))
    monkeypatch.setattr(lb, "BOUNDS", short)
    again = dataclasses.replace(inst)  # a fresh memo
    lb_short = reported_bound(again, root)
    gh = gomory_hu(inst).cost
    cheap = max(max_spanning_tree_bound(inst), distance_bound(inst, root))
    assert lb_short.value == max(cheap, gh)
    assert lb_short.unconstrained == gh or (lb_short.unconstrained is None and best_star_cost(inst) <= cheap)
    assert lb_short.source == ("gomory_hu" if gh > cheap else "distance")
    assert full.value >= lb_short.value and full.source in order
