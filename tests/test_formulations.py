"""Every MILP formulation, with and without presolve, against enumeration of all trees."""

from __future__ import annotations

import functools
import itertools

import numpy as np
import pyomo.environ as pyo
import pytest

from milp_topo import solve
from milp_topo.core.contract.result import Deadline, Status, Termination
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.evaluate import evaluate, traffic
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.errors import OptionError
from milp_topo.exact.bruteforce import brute_force
from milp_topo.exact.milp import (
    DEFAULT_FORMULATION,
    FORMULATIONS,
    build_model,
    model_tree,
    solution_from_model,
    solve_model,
)
from milp_topo.generators.paper_instances import paper_instance
from tests.cases import make_case


def solve_milp(inst, r, *, time_limit=None, **options):
    """The ``milp`` method for root index ``r`` through the one entry point."""
    return solve(inst, method="milp", root=inst.nodes[r], time_limit=time_limit, **options)


def make(gen: str, n: int, h: int | None, seed: int) -> Instance:
    return make_case(gen, n, h, seed)


CASES = [
    (gen, n, h, seed)
    for n in (4, 5, 6, 7, 8)
    for h in (1, 2, 3, 10)
    for gen in ("paper", "sparse")
    for seed in ((0, 1) if n <= 6 else (2,))
]


def test_default_is_the_anchor_formulation_and_ancestor_stays_selectable():
    assert DEFAULT_FORMULATION == "anchor"
    assert {"ancestor", "anchor"} <= set(FORMULATIONS)


@pytest.mark.parametrize("formulation", ["ancestor", "anchor"])
@pytest.mark.parametrize(("gen", "n", "h", "seed"), CASES)
def test_optimum_equals_enumeration(formulation, gen, n, h, seed):
    inst = make(gen, n, h, seed)
    r = inst.root_index()
    _, best, _ = brute_force(inst, r)
    for presolve in (True, False):
        sol = solve_milp(inst, r, formulation=formulation, presolve=presolve, shortcut=False)
        assert sol.status == Status.OPTIMAL
        assert sol.objective == pytest.approx(best, rel=1e-9, abs=1e-12)
        assert evaluate(inst, sol.evaluation.parent).feasible


@pytest.mark.parametrize("seed", range(3))
def test_anchor_with_every_start_and_through_pyomos_own_highs_interface(seed):
    inst = make("paper", 8, 3, seed)
    r = inst.root_index()
    _, best, _ = brute_force(inst, r)
    for start in ("initial", "heuristic"):
        sol = solve_milp(inst, r, formulation="anchor", start=start, shortcut=False)
        assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(best, rel=1e-9)
    # the same model handed to HiGHS by Pyomo's own HiGHS interface instead of the bridge, from
    # the same start (once the package's option interface="pyomo")
    from pyomo.contrib.solver.solvers.highs import Highs

    m = build_model(inst, r)
    if not len(m.reductions.movable):  # a model without variables, which the method never builds
        return
    res = Highs().solve(
        m,
        rel_gap=0.0,
        abs_gap=0.0,
        warmstart_discrete_vars=True,
        solver_options={"mip_rel_gap": 0.0, "mip_abs_gap": 0.0, "random_seed": 0},
    )
    assert res.incumbent_objective == pytest.approx(best, rel=1e-9)
    assert solution_from_model(m).objective == pytest.approx(best, rel=1e-9)


@pytest.mark.parametrize(("n", "h", "seed"), [(6, 2, 0), (6, 10, 1), (7, 10, 3)])
def test_model_traffic_at_every_feasible_tree_equals_the_evaluator(n, h, seed):
    """The model's variables, loaded from any feasible tree, satisfy every row and price it exactly."""
    inst = make("sparse", n, h, seed)
    r = inst.root_index()
    rng = np.random.default_rng(seed)
    checked = 0
    for _ in range(400):
        parent = root_tree(n, prufer_to_edges(rng.integers(0, n, size=n - 2).tolist(), n), r)
        ev = evaluate(inst, parent)
        if not ev.feasible:
            continue
        checked += 1
        m = build_model(inst, r, formulation="anchor", start=parent)
        assert pyo.value(m.traffic) == pytest.approx(ev.cost, rel=1e-12, abs=1e-12)
        for con in m.component_data_objects(pyo.Constraint, active=True):
            body = pyo.value(con.body)
            assert con.lower is None or body >= pyo.value(con.lower) - 1e-9, con.name
            assert con.upper is None or body <= pyo.value(con.upper) + 1e-9, con.name
    assert checked >= 5


def test_anchor_model_has_the_documented_components():
    inst = paper_instance(9, 0, 3)
    m = build_model(inst, formulation="anchor")
    names = {c.name for c in m.component_objects()}
    assert {"parent", "nonmoving", "anchor", "level", "anc", "dsep", "msep", "traffic", "obj", "gomory_hu"} <= names


def test_user_constraint_on_the_anchor_model():
    inst = paper_instance(8, 1, 10)
    r = inst.root_index()
    m = build_model(inst, r, formulation="anchor")
    res = solve_model(m)
    best_tree = model_tree(m)
    v = next(v for v in m.reductions.movable if len(m.reductions.parents[v]) > 1)
    m.forbid = pyo.Constraint(expr=m.parent[int(best_tree[v]), v] == 0)
    res2 = solve_model(m)
    tree = model_tree(m)
    assert res.proven and res2.proven and tree[v] != best_tree[v]
    assert traffic(inst, tree) == pytest.approx(res2.objective) and res2.objective >= res.objective - 1e-12


def test_unknown_formulation_and_start_are_rejected():
    inst = paper_instance(6, 0, 3)
    with pytest.raises(OptionError, match="unknown formulation 'nope'"):
        build_model(inst, formulation="nope")
    with pytest.raises(OptionError, match="expected one of anchor, ancestor"):
        solve_milp(inst, inst.root_index(), formulation="nope")
    with pytest.raises(OptionError, match="expected initial, heuristic or a tree, got 'nope'"):
        solve_milp(inst, inst.root_index(), start="nope", shortcut=False)


def test_highs_time_limit_keeps_the_start_as_incumbent():
    inst = paper_instance(50, 0, 10)
    r = inst.root_index()
    from milp_topo.heuristics.local import best_start

    start, _, costs = best_start(inst, r)
    m = build_model(inst, r, start=start)
    res = solve_model(m, deadline=Deadline.after(0.01))
    assert res.time_limited and not res.proven
    if res.has_solution:  # HiGHS may stop before it even reads the start
        assert traffic(inst, model_tree(m)) <= min(costs.values()) + 1e-9
        assert res.bound is None or res.bound <= res.objective + 1e-9


def test_time_limit_too_short_to_build_returns_the_heuristic_tree():
    inst = paper_instance(60, 0, 10)
    sol = solve_milp(inst, inst.root_index(), time_limit=0.5)
    if sol.info.get("shortcut") == "bound":  # bound first: the heuristic tree proven before any model
        assert (
            sol.status == Status.OPTIMAL and sol.termination == Termination.PROVEN and "build_seconds" not in sol.info
        )
        return
    assert sol.termination == Termination.TIME_LIMIT and sol.evaluation.feasible
    # stopped before HiGHS: by the build estimate, or already after an earlier stage on a loaded machine
    assert "model_not_built" in sol.info or sol.info["stopped_after"] in ("gomory_hu", "presolve", "start", "bound")
    assert "highs_seconds" not in sol.info
    # partial, with its gap; or optimal only because the heuristic tree meets a lower bound (the budget-aware
    # bound, when an earlier test has cached it on this instance; the local search's hub moves reach it)
    if sol.status == Status.OPTIMAL:
        assert sol.info["optimal_by"] == "bound" and sol.gap <= 1e-9
    else:
        assert sol.status == Status.FEASIBLE and sol.gap > 0


def test_threads_option_can_change_between_solves_in_one_process():
    inst = paper_instance(8, 0, 3)
    r = inst.root_index()
    for threads in (None, 1, None, 2, 1):
        assert solve_milp(inst, r, shortcut=False, threads=threads).status == Status.OPTIMAL


# --- limits of PROBLEM.md section 9: team budget and degree limits ------------------------------


@functools.cache
def _all_trees(n: int, root: int) -> tuple[np.ndarray, ...]:
    """Every labelled tree on ``n`` nodes (Pruefer sequences) as a parent array rooted at ``root``."""
    return tuple(root_tree(n, prufer_to_edges(list(seq), n), root) for seq in itertools.product(range(n), repeat=n - 2))


@functools.cache
def _table(gen: str, n: int, h: int | None, seed: int):
    """Per tree: cost, total hops, degrees and budget feasibility, by the one evaluator (limits aside)."""
    inst = make(gen, n, h, seed)
    trees = _all_trees(n, inst.root_index())
    evs = [evaluate(inst, p) for p in trees]
    cost = np.array([ev.cost for ev in evs])
    hops = np.array([ev.total_hops for ev in evs])
    ok = np.array([ev.feasible for ev in evs])
    degree = np.array([np.bincount(p[p >= 0], minlength=n) + (p >= 0) for p in trees])
    return inst, trees, cost, hops, degree, ok


def enumerate_limited(gen, n, h, seed, max_total_hops, max_degree):
    """The optimum under the limits by enumeration of all trees (``None``: no tree meets them)."""
    inst, trees, cost, hops, degree, ok = _table(gen, n, h, seed)
    limited = inst.with_limits(max_total_hops=max_total_hops, max_degree=max_degree)
    caps = limited.degree_caps()
    mask = ok & (degree <= caps).all(axis=1)
    if max_total_hops is not None:
        mask &= hops <= max_total_hops
    if not mask.any():
        return limited, None
    i = int(np.flatnonzero(mask)[np.argmin(cost[mask])])
    assert evaluate(limited, trees[i]).feasible  # the evaluator agrees with the table
    return limited, float(cost[i])


def random_limits(inst, rng):
    """A team budget and degree limits drawn so that some bind and some instances are infeasible."""
    n = inst.n
    team = None if rng.random() < 0.3 else int(rng.integers(0, 2 * n))
    degree = [None if rng.random() < 0.4 else int(rng.integers(1, 4)) for _ in range(n)]
    return team, {inst.nodes[v]: d for v, d in enumerate(degree)}


LIMIT_CASES = (
    [("paper", n, h, s) for n in (4, 5, 6) for h in (2, 10) for s in (0, 1)]
    + [("sparse", n, 3, s) for n in (5, 6) for s in (0, 1)]
    + [("paper", 7, 3, 0), ("sparse", 7, 10, 1)]
)


@pytest.mark.parametrize("formulation", ["ancestor", "anchor"])
@pytest.mark.parametrize(("gen", "n", "h", "seed"), LIMIT_CASES)
def test_limited_optimum_equals_enumeration(formulation, gen, n, h, seed):
    inst = make(gen, n, h, seed)
    rng = np.random.default_rng([seed, n, h])
    for _ in range(3):
        team, degree = random_limits(inst, rng)
        limited, best = enumerate_limited(gen, n, h, seed, team, degree)
        for presolve, shortcut in ((True, True), (True, False), (False, False)):
            sol = solve_milp(
                limited, limited.root_index(), formulation=formulation, presolve=presolve, shortcut=shortcut
            )
            what = f"team={team} degree={degree} presolve={presolve} shortcut={shortcut}"
            if best is None:
                assert sol.status == Status.INFEASIBLE and sol.termination == Termination.PROVEN, what
                assert sol.reason and sol.lower_bound == np.inf, what
                continue
            assert sol.status == Status.OPTIMAL, what
            assert sol.objective == pytest.approx(best, rel=1e-9, abs=1e-12), what
            ev = evaluate(limited, sol.evaluation.parent)
            assert ev.feasible and ev.total_hops == sol.total_hops, what
            if team is not None:
                assert sol.total_hops <= team


def test_the_limit_cases_include_binding_and_infeasible_ones():
    """The random limits above are not vacuous: some bind, some leave no tree."""
    binding = infeasible = 0
    for gen, n, h, seed in LIMIT_CASES:
        rng = np.random.default_rng([seed, n, h])
        _, free = enumerate_limited(gen, n, h, seed, None, None)
        for _ in range(3):
            team, degree = random_limits(make(gen, n, h, seed), rng)
            _, best = enumerate_limited(gen, n, h, seed, team, degree)
            infeasible += best is None
            binding += best is not None and best > free * (1 + 1e-9)
    assert binding >= 5 and infeasible >= 3


@pytest.mark.parametrize("formulation", ["ancestor", "anchor"])
@pytest.mark.parametrize(("gen", "n", "h", "seed"), [("paper", 6, 3, 0), ("sparse", 7, 10, 1), ("paper", 10, 10, 2)])
def test_limits_that_cannot_bind_give_todays_results_exactly(formulation, gen, n, h, seed):
    inst = make(gen, n, h, seed)
    loose = inst.with_limits(default_max_degree=n - 1)
    r = inst.root_index()
    for shortcut in (True, False):
        a = solve_milp(inst, r, formulation=formulation, shortcut=shortcut)
        b = solve_milp(loose, r, formulation=formulation, shortcut=shortcut)
        assert a.status == b.status == Status.OPTIMAL
        assert a.objective == b.objective and (a.evaluation.parent == b.evaluation.parent).all()
    m = build_model(loose, r, formulation=formulation)
    assert not hasattr(m, "max_degree") and not hasattr(m, "team_budget")


@pytest.mark.parametrize("formulation", ["ancestor", "anchor"])
def test_loosening_a_limit_never_raises_the_optimum(formulation):
    inst = make("paper", 9, 3, 4)
    rng = np.random.default_rng(4)
    team, degree = 2, {v: 2 for v in inst.nodes}
    before = np.inf
    for _ in range(6):
        sol = solve_milp(
            inst.with_limits(max_total_hops=team, max_degree=degree), inst.root_index(), formulation=formulation
        )
        assert sol.status in (Status.OPTIMAL, Status.INFEASIBLE) and sol.termination == Termination.PROVEN
        assert sol.objective <= before * (1 + 1e-12)
        before = sol.objective
        if rng.random() < 0.5:
            team += int(rng.integers(1, 4))
        else:
            v = inst.nodes[int(rng.integers(inst.n))]
            degree[v] += 1
    assert before < np.inf


def _star(n: int, budgets):
    """Gi a star at node 0 with a path tail; flows between the leaves."""
    edges = [(0, v) for v in range(1, n)]
    flows = {(u, v): 1.0 for u in range(1, n) for v in range(1, n) if u < v}
    return Instance.create(list(range(n)), edges, flows=flows, budgets=budgets, root=0)


def test_infeasible_when_the_fixed_part_breaks_a_degree_limit():
    inst = _star(5, [0] * 5).with_limits(max_degree={0: 3})  # nobody may move; the hub has 4 links
    for presolve in (True, False):
        sol = solve_milp(inst, 0, presolve=presolve)
        assert sol.status == Status.INFEASIBLE and sol.termination == Termination.PROVEN
        assert "no tree meets" in sol.reason
    assert evaluate(inst, inst.initial_parent(0)).feasible is False


def test_infeasible_proven_by_highs_and_by_the_presolve():
    # Every node at most 1 link: no spanning tree on 4 nodes.
    inst = _star(4, [None] * 4).with_limits(default_max_degree=1)
    for formulation in ("ancestor", "anchor"):
        for presolve in (True, False):
            sol = solve_milp(inst, 0, formulation=formulation, presolve=presolve, shortcut=False)
            assert sol.status == Status.INFEASIBLE and sol.termination == Termination.PROVEN
            assert sol.reason
    # A leaf with a degree limit of 0 is refused by the presolve alone.
    sol = solve_milp(_star(4, [None] * 4).with_limits(max_degree={2: 0}), 0)
    assert sol.status == Status.INFEASIBLE and sol.info["shortcut"] == "presolve_degree" and "2" in sol.reason


def test_team_budget_zero_keeps_the_initial_tree_or_is_infeasible():
    inst = make("paper", 7, 10, 3)
    # without a time limit the bound comes first and proves the initial tree; the MILP
    # alone (and every run under a time limit) presolves first and finds every node fixed
    for options, shortcut in (({}, "bound"), ({"shortcut": False}, "presolve_fixed_all")):
        for limit in (None, 30.0) if not options else (None,):
            sol = solve_milp(inst.with_limits(max_total_hops=0), inst.root_index(), time_limit=limit, **options)
            assert sol.status == Status.OPTIMAL and sol.total_hops == 0
            assert sol.objective == pytest.approx(sol.initial_objective, rel=1e-12)
            assert sol.info["shortcut"] == (shortcut if limit is None else "presolve_fixed_all")
    pi = inst.initial_parent(inst.root_index())
    degree = np.bincount(pi[pi >= 0], minlength=inst.n) + (pi >= 0)
    hub = int(degree.argmax())
    tight = inst.with_limits(max_total_hops=0, max_degree={inst.nodes[hub]: int(degree[hub]) - 1})
    sol = solve_milp(tight, inst.root_index())
    assert sol.status == Status.INFEASIBLE and sol.termination == Termination.PROVEN


def test_infeasible_initial_tree_is_neither_start_nor_fallback():
    """Gi breaks a degree limit that other trees meet: every start and time limit still gives a feasible tree."""
    inst = _star(6, [None] * 6).with_limits(max_degree={0: 2})
    best = min(evaluate(inst, p).cost for p in _all_trees(6, 0) if evaluate(inst, p).feasible)
    assert not evaluate(inst, inst.initial_parent(0)).feasible
    for start in ("initial", "heuristic"):
        for formulation in ("ancestor", "anchor"):
            sol = solve_milp(inst, 0, start=start, formulation=formulation, shortcut=False)
            assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(best, rel=1e-9)
    sol = solve_milp(inst, 0, time_limit=30.0)
    assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(best, rel=1e-9)
    m = build_model(inst, 0)  # the infeasible initial tree is not loaded as a start
    assert all(m.parent[a].value is None for a in m.parent)
    with pytest.raises(ValueError, match="start tree is infeasible"):
        build_model(inst, 0, start=inst.initial_parent(0))
    with pytest.raises(OptionError, match="start tree is infeasible"):
        solve_milp(inst, 0, start=inst.initial_parent(0), shortcut=False)


def test_gomory_hu_shortcut_checks_the_limits():
    inst = make("paper", 7, None, 5).with_budgets([None] * 7)
    free = solve_milp(inst, inst.root_index())
    assert free.info.get("shortcut") == "gomory_hu_feasible"
    deg = np.bincount(free.evaluation.parent[free.evaluation.parent >= 0], minlength=7) + (free.evaluation.parent >= 0)
    hub = inst.nodes[int(deg.argmax())]
    limited = inst.with_limits(max_degree={hub: int(deg.max()) - 1})
    sol = solve_milp(limited, limited.root_index())
    assert sol.info.get("shortcut") != "gomory_hu_feasible" and sol.status == Status.OPTIMAL
    exhaustive = min(
        evaluate(limited, p).cost for p in _all_trees(7, limited.root_index()) if evaluate(limited, p).feasible
    )
    assert sol.objective == pytest.approx(exhaustive, rel=1e-9)


@pytest.mark.parametrize("formulation", ["ancestor", "anchor"])
@pytest.mark.parametrize(("n", "h", "seed"), [(6, 2, 0), (6, 10, 1), (7, 10, 3)])
def test_every_tree_within_the_limits_satisfies_every_row(formulation, n, h, seed):
    """Loaded from any tree that meets the limits, the model's rows hold, the limit rows included."""
    inst = make("sparse", n, h, seed).with_limits(max_total_hops=n // 2, default_max_degree=3)
    r = inst.root_index()
    trees = _all_trees(n, r)
    checked = 0
    for i in np.random.default_rng(seed).permutation(len(trees)):
        parent = trees[i]
        ev = evaluate(inst, parent)
        if not ev.feasible or ev.total_hops == 0:
            continue
        checked += 1
        if checked > 12:
            break
        m = build_model(inst, r, formulation=formulation, start=parent)
        assert hasattr(m, "team_budget") and hasattr(m, "max_degree")
        assert pyo.value(m.traffic) == pytest.approx(ev.cost, rel=1e-12, abs=1e-12)
        if formulation == "anchor":  # level is the exact depth below the anchor: the row is the team's hops
            assert pyo.value(m.team_budget.body) == pytest.approx(ev.total_hops)
        for con in m.component_data_objects(pyo.Constraint, active=True):
            body = pyo.value(con.body)
            assert con.lower is None or body >= pyo.value(con.lower) - 1e-9, con.name
            assert con.upper is None or body <= pyo.value(con.upper) + 1e-9, con.name
    assert checked >= 5
