"""The native branch-and-bound: brute-force agreement, PROBLEM.md facts 1-3, time limits, independence."""

from __future__ import annotations

import ast
import importlib
import inspect
import itertools
import pkgutil
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import milp_topo.exact.bnb as bnb_package
import milp_topo.exact.bnb.placement as bnb_placement
import milp_topo.exact.bruteforce as bruteforce_module
from milp_topo import Instance, evaluate, read_instance, solve
from milp_topo.core.bounds.gomory_hu import gomory_hu
from milp_topo.core.contract.result import Deadline, Status, Termination, TimeUp
from milp_topo.core.tree.cost import traffic
from milp_topo.core.tree.parent_array import is_rooted_tree, prufer_to_edges, root_tree
from milp_topo.errors import OptionError
from milp_topo.exact.bnb import branch_and_bound, forced_stay, stay_sets
from milp_topo.exact.bnb.flows import least_cut
from milp_topo.exact.bnb.placement import Placement
from milp_topo.exact.bnb.problem import Problem
from milp_topo.exact.bnb.state import Search
from milp_topo.exact.bnb.staysets import count_stay_sets, enumerate_stay_sets, forced_of, iter_stay_sets
from milp_topo.exact.bnb.store import RootStore, default_memory_limit, entry_bytes, working_bytes
from milp_topo.exact.bruteforce import brute_force
from milp_topo.generators.paper_instances import paper_instance, random_instance
from tests.cases import make_case

SMALL = [
    (gen, n, h, seed)
    for n in range(2, 9)
    for h in (0, 1, 3, 10, None)
    for gen, seeds in (("paper", (0, 1) if n < 8 else (0,)), ("sparse", (0,)))
    for seed in seeds
]


def make(gen: str, n: int, h: int | None, seed: int) -> Instance:
    return make_case(gen, n, h, seed)


def check_tree(inst: Instance, sol) -> None:
    """The returned tree, re-checked without the solver."""
    assert is_rooted_tree(sol.evaluation.parent)
    ev = evaluate(inst, sol.evaluation.parent)
    assert ev.feasible
    assert ev.cost == pytest.approx(sol.objective, rel=1e-12, abs=1e-15)
    assert sol.lower_bound <= sol.objective + 1e-12


@pytest.mark.parametrize(("gen", "n", "h", "seed"), SMALL)
def test_bnb_optimum_equals_enumeration_of_all_trees(gen, n, h, seed):
    inst = make(gen, n, h, seed)
    _, best, _ = brute_force(inst, inst.root_index())
    for shortcut in (True, False):
        sol = solve(inst, method="bnb", shortcut=shortcut)
        assert sol.status == Status.OPTIMAL
        assert sol.objective == pytest.approx(best, rel=1e-9, abs=1e-12)
        assert sol.gap == 0
        check_tree(inst, sol)


def test_small_set_covers_the_budget_caps():
    assert len(SMALL) >= 60 and {h for *_, h, _ in SMALL} == {0, 1, 3, 10, None}


def test_paper_example_reaches_the_papers_desired_tree(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    sol = solve(inst, method="bnb")
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(1.85)
    # This instance's optimum is unique: the paper's desired tree.
    final = evaluate(inst, read_instance_tree(paper_final_path, inst))
    assert final.cost == pytest.approx(sol.objective)
    assert np.array_equal(final.parent, sol.evaluation.parent)


def read_instance_tree(path, inst):
    from milp_topo.core.instance.instance import read_tree

    edges, _ = read_tree(path, inst)
    return edges


def test_json_reports_node_counts(paper_example_path):
    sol = solve(read_instance(paper_example_path), method="bnb", shortcut=False)
    doc = sol.to_dict()
    counts = doc["bnb_nodes"]
    assert set(counts) >= {"explored", "pruned_bound", "pruned_infeasible", "leaves", "stay_sets"}
    assert counts["explored"] >= counts["pruned_bound"] + counts["pruned_infeasible"] + counts["leaves"]
    assert counts["stay_sets"] >= counts["stay_sets_searched"] + counts["stay_sets_pruned"]
    assert doc["method"] == "bnb" and doc["status"] == "optimal"


@pytest.mark.parametrize("seed", range(3))
def test_bnb_agrees_with_milp_on_larger_paper_instances(seed):
    for h in (1, 3, 10):
        inst = paper_instance(10, seed, h)
        a = solve(inst, method="bnb")
        b = solve(inst, method="milp")
        assert a.status == b.status == Status.OPTIMAL
        assert a.objective == pytest.approx(b.objective, rel=1e-9)
        check_tree(inst, a)


# ---------------------------------------------------------------- time limit
def _hard_for_the_bnb():
    from milp_topo.generators.patterns import make_instance

    # h 3 was the hard one (root gap 0.2%) until the searched shares proved it at the root (models/bnb.md
    # section 3d); h 10 is still hard: its root bound is 0.007% short, its tree 0.1% long after 120 s.
    return make_instance("hotspot", 100, seed=0, hmax=10)


def test_time_limited_bound_brackets_the_milp_optimum():
    inst = _hard_for_the_bnb()
    opt = solve(inst, method="milp")
    assert opt.status == Status.OPTIMAL
    # Depending on the machine the limit falls in the stay-set bounding or inside a search.
    for limit in (0.5, 3.0):
        part = branch_and_bound(inst, inst.root_index(), deadline=Deadline.after(limit))
        assert not part.proven
        assert gomory_hu(inst).cost * (1 - 1e-12) <= part.bound <= opt.objective * (1 + 1e-9)
        assert part.cost >= opt.objective * (1 - 1e-9)


def test_time_limit_returns_the_incumbent_with_a_valid_bound():
    inst = _hard_for_the_bnb()  # the full search takes minutes
    sol = solve(inst, method="bnb", time_limit=0.05)
    assert sol.termination == Termination.TIME_LIMIT
    # Its own search did not finish; the solution layer's cascade may still meet the tree.
    assert sol.status == Status.FEASIBLE or sol.info.get("optimal_by") == "bound"
    check_tree(inst, sol)
    assert sol.lower_bound <= sol.objective
    assert sol.info["bnb_bound"] <= sol.objective
    assert sol.objective <= sol.initial_objective + 1e-12


def test_time_limit_bound_is_below_the_optimum():
    inst = paper_instance(18, 2, 10)  # the full search takes about a second
    full = branch_and_bound(inst, inst.root_index())
    assert full.proven
    for limit in (0.05, 0.3, 0.8):
        part = branch_and_bound(inst, inst.root_index(), deadline=Deadline.after(limit))
        assert part.bound <= full.cost * (1 + 1e-12)
        assert part.cost >= full.cost * (1 - 1e-12)
        if part.proven:
            assert part.cost == pytest.approx(full.cost, rel=1e-12)


# --------------------------------------------------------------- stay sets
def test_forced_stay_follows_budgets_and_fact5():
    # Path 0-1-2-3 rooted at 0: node 3 can move at most 1 hop, so 2 (d=1) may move
    # but 1 (d=2 from 3) must stay; node 2's budget is irrelevant then.
    inst = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], budgets=[0, 5, 5, 1])
    assert forced_stay(inst, 0).tolist() == [True, True, False, False]
    zero = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], budgets=[0, 5, 5, 0])
    assert forced_stay(zero, 0).tolist() == [True, True, True, True]


def test_every_feasible_trees_nonmoving_set_is_a_stay_set():
    inst = random_instance(6, 3, hmax=3, density=0.5, unlimited_share=0.3)
    r = inst.root_index()
    sets = {tuple(m.tolist()) for m in stay_sets(inst, r)}
    seen = set()
    for seq in itertools.product(range(6), repeat=4):
        ev = evaluate(inst, [(inst.nodes[u], inst.nodes[v]) for u, v in prufer_to_edges(seq, 6)], root=inst.root)
        if ev.feasible:
            seen.add(tuple(ev.nonmoving.tolist()))
    assert seen <= sets


# ------------------------------------------------------------ independence
def _imports_of(module) -> set[tuple[str, tuple[str, ...]]]:
    """Every import of a module as (absolute module, names), relative imports resolved."""
    tree = ast.parse(inspect.getsource(module))
    package = module.__name__.rsplit(".", 1)[0] if not hasattr(module, "__path__") else module.__name__
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {(a.name, ()) for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            if node.level:
                base = base[: len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.add((name, tuple(a.name for a in node.names)))
    return out


BNB_ALLOWED = {
    "milp_topo.core.instance.instance",
    "milp_topo.core.tree.parent_array",
    "milp_topo.core.contract.result",
}


def test_bnb_imports_only_the_core_it_may_certify_with():
    """The bnb certifies the MILP: no MILP, no LP solver, no heuristics, not even the evaluator."""
    modules = [bnb_package] + [
        importlib.import_module(f"{bnb_package.__name__}.{m.name}") for m in pkgutil.iter_modules(bnb_package.__path__)
    ]
    assert len(modules) >= 8
    for module in modules:
        for name, names in _imports_of(module):
            if name.startswith("milp_topo."):
                inside = name.startswith("milp_topo.exact.bnb")
                assert inside or name in BNB_ALLOWED, f"{module.__name__} imports {name}"
            elif name.startswith("scipy"):
                # The positions bound's assignment (positions.py): scipy's own shortest augmenting
                # path in C++, not its LP solver (linprog is HiGHS, the MILP's solver).
                assert (name, tuple(names)) == ("scipy.optimize", ("linear_sum_assignment",)), (module.__name__, name)
            else:
                assert name.split(".")[0] in {
                    "__future__",
                    "dataclasses",
                    "typing",
                    "numpy",
                    "sys",
                    "time",
                    "os",
                    "resource",
                    "heapq",
                    "math",
                    "collections",
                    "networkx",
                    "igraph",  # its own Gomory-Hu tree and max-flows (cuttree.py, flows.py), not OR-Tools
                    "threadpoolctl",  # one BLAS thread for its numpy bounds (search.py)
                }, (module.__name__, name)


def test_brute_force_imports_only_the_core_and_the_cost_function():
    for name, names in _imports_of(bruteforce_module):
        if name in ("milp_topo.core.tree.evaluate", "milp_topo.core.tree.state"):
            raise AssertionError(f"the brute force must not use the evaluator's tree state: {name}")
        if name == "milp_topo.core.tree.cost":
            assert names == ("traffic",)
        elif name.startswith("milp_topo."):
            assert name in BNB_ALLOWED | {"milp_topo.errors"}, name
        else:
            assert name.split(".")[0] in {"__future__", "itertools", "numpy", "math"}, name


# -------------------------------------------------------- property tests
@st.composite
def instances(draw, max_n: int = 7):
    n = draw(st.integers(2, max_n))
    seq = draw(st.lists(st.integers(0, n - 1), min_size=n - 2, max_size=n - 2))
    edges = prufer_to_edges(seq, n)
    # Rates with zeros and ties: a small alphabet.
    rates = draw(st.lists(st.sampled_from([0.0, 0.0, 1.0, 1.0, 2.0, 0.5]), min_size=n * n, max_size=n * n))
    flows = np.array(rates, dtype=float).reshape(n, n)
    np.fill_diagonal(flows, 0.0)
    budgets = draw(st.lists(st.one_of(st.integers(0, 2 * n), st.none()), min_size=n, max_size=n))
    root = draw(st.integers(0, n - 1))
    return Instance.create(list(range(n)), edges, flows=flows, budgets=budgets, root=root)


PROPERTY = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@PROPERTY
@given(instances())
def test_property_bnb_milp_and_brute_force_agree(inst):
    _, best, _ = brute_force(inst, inst.root_index())
    a = solve(inst, method="bnb", shortcut=False)
    b = solve(inst, method="milp", shortcut=False)
    assert a.status == b.status == Status.OPTIMAL
    assert a.objective == pytest.approx(best, rel=1e-9, abs=1e-12)
    assert b.objective == pytest.approx(best, rel=1e-9, abs=1e-12)
    check_tree(inst, a)
    check_tree(inst, b)


@PROPERTY
@given(instances())
def test_property_fact1_zero_budgets_keep_the_initial_tree(inst):
    zero = inst.with_budgets([0] * inst.n)
    sol = solve(zero, method="bnb", shortcut=False)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(sol.initial_objective, rel=1e-12, abs=1e-15)
    check_tree(zero, sol)


@PROPERTY
@given(instances())
def test_property_fact2_unlimited_budgets_reach_the_gomory_hu_value(inst):
    free = inst.with_budgets([None] * inst.n)
    sol = solve(free, method="bnb", shortcut=False)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(gomory_hu(free).cost, rel=1e-9, abs=1e-12)
    # ... and the Gomory-Hu value bounds every budget from below.
    limited = solve(inst, method="bnb")
    assert limited.objective >= gomory_hu(inst).cost - 1e-9


@PROPERTY
@given(instances(), st.data())
def test_property_fact3_raising_a_budget_never_raises_the_optimum(inst, data):
    v = data.draw(st.integers(0, inst.n - 1))
    old = inst.budgets[v]
    new = None if old is None else old + data.draw(st.integers(1, inst.n))
    raised = inst.with_budgets({inst.nodes[v]: new})
    a = solve(inst, method="bnb", shortcut=False)
    b = solve(raised, method="bnb", shortcut=False)
    assert b.objective <= a.objective + 1e-9 * max(1.0, a.objective)
    check_tree(raised, b)


# ------------------------------------------------------- the edge-form bound
def test_least_cut_equals_the_least_cut_and_never_exceeds_it():
    rng = np.random.default_rng(3)
    for _ in range(60):
        n = int(rng.integers(3, 9))
        S = rng.random((n, n)) * (rng.random((n, n)) < 0.6)
        S = S + S.T
        np.fill_diagonal(S, 0.0)
        perm = rng.permutation(n)
        a = int(rng.integers(1, n))
        b = int(rng.integers(0, n - a + 1))
        src = np.isin(np.arange(n), perm[:a])
        snk = np.isin(np.arange(n), perm[a : a + b])
        free = np.flatnonzero(~src & ~snk)
        least = min(
            S[x][:, ~x].sum()
            for bits in itertools.product([False, True], repeat=len(free))
            for x in [src | np.isin(np.arange(n), free[np.array(bits, dtype=bool)])]
        )
        value = least_cut(S, src, snk, Deadline.never())
        assert value == pytest.approx(least, rel=1e-12, abs=1e-12)
        assert value <= least * (1 + 1e-15) + 1e-300  # a flow: never above the cut


def test_cut_bound_by_enumeration_and_by_flows_agree(monkeypatch):
    for seed in range(6):
        inst = paper_instance(9, seed, (1, 3, 10)[seed % 3])
        prob = Problem(inst, inst.root_index())
        for stay in enumerate_stay_sets(prob, forced_of(prob))[:30]:
            pl = Placement(prob, stay, Search(prob, Deadline.never()))
            if pl.n_placed == prob.n or pl.qi >= len(pl.queue):
                continue
            monkeypatch.setattr(bnb_placement, "CUT_MAX_UNPLACED", 14)
            by_subsets = pl.bound()
            monkeypatch.setattr(bnb_placement, "CUT_MAX_UNPLACED", 0)
            assert pl.bound() == pytest.approx(by_subsets, rel=1e-12)


# ------------------------------------------------- scale invariance (issue 10)
def rescaled(inst: Instance, factor: float) -> Instance:
    """The same instance with every rate multiplied by ``factor`` (limits kept)."""
    edges = [(inst.nodes[u], inst.nodes[v]) for u, v in inst.edges]
    out = Instance.create(
        list(inst.nodes), edges, flows=inst.flows * factor, budgets=list(inst.budgets), root=inst.root
    )
    return out.with_limits(max_total_hops=inst.max_total_hops, max_degree=list(inst.max_degree))


@st.composite
def limited_instances(draw, max_n: int = 7):
    """:func:`instances` with a team budget and degree limits, each drawn or left out."""
    inst = draw(instances(max_n))
    n = inst.n
    hops = draw(st.one_of(st.none(), st.integers(0, 2 * n)))
    degrees = draw(st.lists(st.one_of(st.none(), st.integers(1, 4)), min_size=n, max_size=n))
    return inst.with_limits(max_total_hops=hops, max_degree=degrees)


FACTORS = st.one_of(
    st.sampled_from([1e-300, 1e-200, 1e-100, 1e100, 1e200, 1e300]),
    st.floats(-12, 12).map(lambda e: 10.0**e),
)


@PROPERTY
@given(limited_instances(), FACTORS)
def test_property_bnb_and_brute_force_are_scale_invariant(inst, factor):
    """Rates in any unit, 1e-300 to 1e300: the same status and the same cost ratio."""
    scaled = rescaled(inst, factor)
    r = inst.root_index()
    a = branch_and_bound(inst, r, shortcut=False)
    b = branch_and_bound(scaled, r, shortcut=False)
    assert a.proven and b.proven
    assert (a.parent is None) == (b.parent is None)
    pa, ca, na = brute_force(inst, r)
    pb, cb, nb = brute_force(scaled, r)
    assert na == nb and (pa is None) == (pb is None) == (a.parent is None)
    if a.parent is None:
        return
    assert b.cost / factor == pytest.approx(a.cost, rel=1e-9, abs=0)
    assert cb / factor == pytest.approx(ca, rel=1e-9, abs=0)
    assert b.cost == pytest.approx(cb, rel=1e-9, abs=0)
    assert b.bound == b.cost
    ev = evaluate(scaled, b.parent)
    assert ev.feasible and ev.cost == pytest.approx(b.cost, rel=1e-9, abs=0)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(limited_instances(), st.floats(-12, 12).map(lambda e: 10.0**e))
def test_property_solve_bnb_status_is_scale_invariant(inst, factor):
    a = solve(inst, method="bnb")
    b = solve(rescaled(inst, factor), method="bnb")
    assert a.status == b.status and a.termination == b.termination == Termination.PROVEN
    if a.status == Status.OPTIMAL:
        assert b.objective / factor == pytest.approx(a.objective, rel=1e-9, abs=0)


def test_paper_example_at_small_scale_is_the_true_optimum(paper_example_path):
    # Issue 10: at scale 1e-7 the MILP called the initial tree (2.85e-7) optimal.
    inst = read_instance(paper_example_path)
    for factor in (1e-12, 1e-7, 1e7):
        sol = solve(rescaled(inst, factor), method="bnb", shortcut=False)
        assert sol.status == Status.OPTIMAL
        assert sol.objective == pytest.approx(1.85 * factor, rel=1e-12)


# ------------------------------------------- deadline in every stage (issue 10)
def expired() -> Deadline:
    return Deadline(time.perf_counter() - 1.0)


def test_an_expired_deadline_stops_the_stay_set_enumeration():
    inst = paper_instance(60, 0, 10)  # astronomically many stay sets
    prob = Problem(inst, inst.root_index())
    with pytest.raises(TimeUp):
        next(iter_stay_sets(prob, forced_of(prob), expired()))
    assert count_stay_sets(prob, forced_of(prob)) > 1e6


def test_an_expired_deadline_stops_a_max_flow():
    # Two-hop flow 2 < trivial cut 4: a maximum flow is needed, and the deadline stops it.
    S = np.array([[0, 3, 1, 0], [3, 0, 1, 1], [1, 1, 0, 3], [0, 1, 3, 0]], dtype=float)
    src = np.arange(4) == 0
    snk = np.arange(4) == 3
    with pytest.raises(TimeUp):
        least_cut(S, src, snk, expired())
    assert least_cut(S, src, snk, Deadline.never()) == pytest.approx(3.0)


def test_an_expired_deadline_returns_at_once_with_the_initial_tree_and_the_floor():
    inst = paper_instance(60, 0, 10)
    res = branch_and_bound(inst, inst.root_index(), deadline=expired())
    assert not res.proven and res.stopped == "time_limit"
    assert np.array_equal(res.parent, inst.initial_parent(inst.root_index()))
    # No time for even the Gomory-Hu floor (it gets a third of the limit): nothing is claimed.
    assert res.bound == 0.0 and res.bound <= res.cost
    # The MILP's cut tree, cached on the instance, is not the bnb's: it computes its own.
    gomory_hu(inst.normalized)
    again = branch_and_bound(inst, inst.root_index(), deadline=expired())
    assert again.bound == 0.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_bnbs_own_cut_tree_agrees_with_the_milps(seed):
    """Two independent Gomory-Hu trees (networkx's for the bnb, core.bounds' for the MILP): one value."""
    from milp_topo.core.contract.result import NEVER
    from milp_topo.exact.bnb.cuttree import gomory_hu_edges

    inst = paper_instance(30, seed, 10).normalized
    edges, value = gomory_hu_edges(inst.sym_flows, NEVER)
    assert value == pytest.approx(gomory_hu(inst).cost, rel=1e-9)
    parent = root_tree(inst.n, edges, 0)
    assert traffic(inst, parent) == pytest.approx(value, rel=1e-9)  # a cut tree costs its cut sum


def test_a_short_limit_on_a_large_instance_returns_a_checked_tree():
    from milp_topo.generators.patterns import make_instance

    inst = make_instance("hotspot", 100, seed=0, hmax=10)  # h 3 is proven at the root now; h 10 takes minutes
    sol = solve(inst, method="bnb", time_limit=0.5)
    assert sol.termination == Termination.TIME_LIMIT
    # the bnb's own search is cut short; the package's final bound may still prove the
    # tree it had (its local-search incumbent is this instance's optimum)
    assert sol.status == Status.FEASIBLE or sol.lower_bound >= sol.objective * (1 - 1e-9)
    check_tree(inst, sol)
    assert sol.objective <= sol.initial_objective
    assert "bnb_stopped" in sol.info


# ------------------------------------------------- bounded memory (issue 10)
def test_root_store_keeps_the_smallest_bounds_and_remembers_the_least_dropped():
    store = RootStore(4, capacity=3)
    rng = np.random.default_rng(0)
    bounds = rng.random(40)
    for k, lb in enumerate(bounds):
        store.push(float(lb), k, np.array([True, k % 2 == 0, k % 3 == 0, False]))
    kept = store.ordered()
    assert [lb for lb, _, _ in kept] == sorted(bounds)[:3]
    assert store.dropped == sorted(bounds)[3]
    assert store.dropped_count == 37 and store.peak == 3
    lb, k, packed = kept[0]
    assert store.unpack(packed).tolist() == [True, k % 2 == 0, k % 3 == 0, False]


def test_memory_limit_below_the_working_memory_stops_with_node_limit():
    inst = paper_instance(12, 0, 3)
    sol = solve(inst, method="bnb", shortcut=False, memory_limit=1)
    assert sol.termination == Termination.NODE_LIMIT
    assert sol.status in (Status.FEASIBLE, Status.OPTIMAL)  # optimal only if a bound meets it
    assert "memory_limit" in sol.info["bnb_stopped"]
    check_tree(inst, sol)


@pytest.mark.parametrize("seed", range(4))
def test_a_small_memory_limit_keeps_the_bound_valid(seed):
    inst = paper_instance(12, seed, 10)
    r = inst.root_index()
    full = branch_and_bound(inst, r, shortcut=False)
    assert full.proven
    for roots in (0, 1, 3):
        part = branch_and_bound(
            inst, r, shortcut=False, memory_limit=working_bytes(inst.n) + roots * entry_bytes(inst.n)
        )
        assert part.memory["roots_stored_peak"] <= roots
        assert part.counts["stay_sets_dropped"] >= full.counts["stay_sets"] - roots - 1  # one is Gi itself
        assert part.bound <= full.cost * (1 + 1e-12)
        assert part.cost >= full.cost * (1 - 1e-12)
        if part.proven:
            assert part.cost == pytest.approx(full.cost, rel=1e-12)
        else:
            assert part.stopped == "memory_limit" and "dropped" in part.reason


def test_dropping_a_root_that_matters_stops_with_node_limit():
    from milp_topo.generators.patterns import make_instance

    # Deterministic: the root bound does not prove it, its best stay set is dropped.  (It was
    # paper_instance(12, 2, 10) until the descent's lift of a hub's children found that optimum,
    # which the root bound then meets: models/bnb.md section 4.)
    inst = make_instance("teams", 16, seed=2, hmax=10)
    r = inst.root_index()
    opt = solve(inst, method="bnb", shortcut=False)
    sol = solve(inst, method="bnb", shortcut=False, memory_limit=working_bytes(inst.n) + entry_bytes(inst.n))
    assert sol.termination == Termination.NODE_LIMIT and sol.status == Status.FEASIBLE
    assert sol.lower_bound <= opt.objective * (1 + 1e-12) <= sol.objective * (1 + 1e-12)
    assert "dropped" in sol.info["bnb_stopped"]
    check_tree(inst, sol)
    assert branch_and_bound(inst, r, shortcut=False).proven


def test_memory_limit_option_is_checked_by_the_registry():
    inst = paper_instance(5, 0, 3)
    with pytest.raises(OptionError, match="memory_limit"):
        solve(inst, method="bnb", memory_limit=0)
    assert default_memory_limit() >= 1


# -------------------------------------------- team budget and degree limits (issue 12)
def limited_instance(seed: int) -> Instance:
    """A random instance of 2..7 nodes with random degree limits and a random team budget."""
    rng = np.random.default_rng([12, seed])
    n = int(rng.integers(2, 8))
    h = int(rng.choice([1, 3, 10]))
    inst = random_instance(n, 1000 + seed, hmax=h, density=0.6, integer_rates=True, unlimited_share=0.3)
    degrees = [None if rng.random() < 0.3 else int(rng.integers(1, 4)) for _ in range(n)]
    hops = None if rng.random() < 0.25 else int(rng.integers(0, 2 * n))
    return inst.with_limits(max_total_hops=hops, max_degree=degrees)


LIMITED_SEEDS = range(50)


@pytest.fixture(scope="module")
def limited_truth() -> dict[int, tuple[np.ndarray | None, float]]:
    out = {}
    for seed in LIMITED_SEEDS:
        inst = limited_instance(seed)
        parent, cost, _ = brute_force(inst, inst.root_index())
        out[seed] = (parent, cost)
    return out


@pytest.mark.parametrize("seed", LIMITED_SEEDS)
def test_bnb_equals_enumeration_under_degree_limits_and_team_budgets(seed, limited_truth):
    inst = limited_instance(seed)
    parent, best = limited_truth[seed]
    for shortcut in (True, False):
        sol = solve(inst, method="bnb", shortcut=shortcut)
        assert sol.termination == Termination.PROVEN
        if parent is None:
            assert sol.status == Status.INFEASIBLE and sol.reason
            assert sol.lower_bound == np.inf
        else:
            assert sol.status == Status.OPTIMAL
            assert sol.objective == pytest.approx(best, rel=1e-9, abs=0)
            check_tree(inst, sol)


def test_the_limited_sweep_has_infeasible_and_binding_cases(limited_truth):
    infeasible = binding = 0
    for seed in LIMITED_SEEDS:
        inst = limited_instance(seed)
        parent, cost = limited_truth[seed]
        if parent is None:
            infeasible += 1
            continue
        _, free, _ = brute_force(inst.with_limits(max_total_hops=None, max_degree=None), inst.root_index())
        binding += cost > free * (1 + 1e-9)
    assert infeasible >= 3 and binding >= 10, (infeasible, binding)


def star(n: int, **limits) -> Instance:
    flows = {(i, j): 1.0 for i in range(n) for j in range(n) if i != j}
    return Instance.create(list(range(n)), [(0, i) for i in range(1, n)], flows=flows, root=0, **limits)


@pytest.mark.parametrize("method", ["bnb", "brute"])
def test_a_star_with_degree_limit_two_and_no_movement_is_proven_infeasible(method):
    for inst in (
        star(5, budgets=[0] * 5, default_max_degree=2),
        star(5, default_budget=None, default_max_degree=2, max_total_hops=0),
        star(5, default_budget=None, max_degree={0: 0}),
    ):
        sol = solve(inst, method=method)
        assert sol.status == Status.INFEASIBLE and sol.termination == Termination.PROVEN
        assert not sol.has_tree
        assert "degree" in sol.reason
    # Movement allowed: a path meets the limit.
    free = star(5, default_budget=None, default_max_degree=2)
    sol = solve(free, method=method)
    assert sol.status == Status.OPTIMAL
    check_tree(free, sol)


def test_bnb_has_no_incumbent_until_the_search_finds_one():
    inst = star(6, default_budget=None, default_max_degree=2)  # Gi itself breaks the limit
    res = branch_and_bound(inst, 0, shortcut=False, heuristic=True)
    assert res.proven and res.incumbent_source == "search"
    assert evaluate(inst, res.parent).feasible
    cut = branch_and_bound(inst, 0, shortcut=False, deadline=expired())
    assert cut.parent is None and not cut.proven and "found no tree" in cut.reason


@PROPERTY
@given(limited_instances(), st.data())
def test_property_loosening_a_limit_never_raises_the_optimum(inst, data):
    v = data.draw(st.integers(0, inst.n - 1))
    old = inst.max_degree[v]
    hops = inst.max_total_hops
    looser = inst.with_limits(
        max_degree={inst.nodes[v]: None if old is None else old + data.draw(st.integers(0, 2))},
        max_total_hops=None if hops is None else hops + data.draw(st.integers(0, 3)),
    )
    a = branch_and_bound(inst, inst.root_index(), shortcut=False)
    b = branch_and_bound(looser, inst.root_index(), shortcut=False)
    assert a.proven and b.proven
    assert b.cost <= a.cost * (1 + 1e-12)  # inf when infeasible: infeasible may become feasible only
    if b.parent is not None:
        assert evaluate(looser, b.parent).feasible


@PROPERTY
@given(instances())
def test_property_limits_that_cannot_bind_give_todays_results_exactly(inst):
    loose = inst.with_limits(default_max_degree=max(inst.n - 1, 1), max_total_hops=None)
    r = inst.root_index()
    a = branch_and_bound(inst, r, shortcut=False)
    b = branch_and_bound(loose, r, shortcut=False)
    assert a.cost == b.cost and np.array_equal(a.parent, b.parent) and a.counts == b.counts


@pytest.mark.parametrize(("n", "seed", "team"), [(9, 30, 5), (8, 31, 3), (10, 32, 4), (9, 33, 6)])
def test_several_children_of_one_node_share_the_team_budget(n, seed, team):
    """Regression: a node's candidate children were filtered by the team budget once, when the node
    opened; placing one child spends budget, so the next one must be checked against what is left."""
    from milp_topo import evaluate, solve

    inst = paper_instance(n, seed, None).with_limits(max_total_hops=team)
    res = branch_and_bound(inst, inst.root_index())
    ev = evaluate(inst, res.parent)
    assert ev.feasible and ev.total_hops <= team
    assert res.cost == pytest.approx(solve(inst, method="milp").objective, rel=1e-9)
