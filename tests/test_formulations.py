"""Every MILP formulation, with and without presolve, against enumeration of all trees."""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo
import pytest

from milp_topo import solve
from milp_topo.core.evaluate import evaluate, traffic
from milp_topo.core.generate import paper_instance, random_instance
from milp_topo.core.result import Status, Termination
from milp_topo.core.trees import prufer_to_edges, root_tree
from milp_topo.errors import OptionError
from milp_topo.exact.bruteforce import brute_force
from milp_topo.exact.milp import DEFAULT_FORMULATION, FORMULATIONS, build_model, model_tree, solve_model


def solve_milp(inst, r, *, time_limit=None, **options):
    """The ``milp`` method for root index ``r`` through the one entry point."""
    return solve(inst, method="milp", root=inst.nodes[r], time_limit=time_limit, **options)


def make(gen: str, n: int, h: int | None, seed: int):
    if gen == "paper":
        return paper_instance(n, seed, h)
    return random_instance(n, seed, hmax=h, density=0.35, integer_rates=True, unlimited_share=0.15)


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
def test_anchor_with_every_start_and_both_interfaces(seed):
    inst = make("paper", 8, 3, seed)
    r = inst.root_index()
    _, best, _ = brute_force(inst, r)
    for start in ("initial", "heuristic"):
        for interface in ("direct", "pyomo"):
            sol = solve_milp(inst, r, formulation="anchor", start=start, interface=interface, shortcut=False)
            assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(best, rel=1e-9)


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
    res = solve_model(m, time_limit=0.01)
    assert res.time_limited and not res.proven
    if res.has_solution:  # HiGHS may stop before it even reads the start
        assert traffic(inst, model_tree(m)) <= min(costs.values()) + 1e-9
        assert res.bound is None or res.bound <= res.objective + 1e-9


def test_time_limit_too_short_to_build_returns_the_heuristic_tree():
    inst = paper_instance(60, 0, 10)
    sol = solve_milp(inst, inst.root_index(), time_limit=0.5)
    assert sol.termination == Termination.TIME_LIMIT and sol.status == Status.FEASIBLE and sol.evaluation.feasible
    assert "model_not_built" in sol.info and sol.gap > 0


def test_threads_option_can_change_between_solves_in_one_process():
    inst = paper_instance(8, 0, 3)
    r = inst.root_index()
    for threads in (None, 1, None, 2, 1):
        assert solve_milp(inst, r, shortcut=False, threads=threads).status == Status.OPTIMAL
