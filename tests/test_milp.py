"""The exact MILP: brute-force agreement, PROBLEM.md facts 1-3, time limits, extensibility."""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo
import pytest

from milp_topo import evaluate, read_instance, solve
from milp_topo.core.generate import paper_instance, random_instance
from milp_topo.core.result import Status, Termination
from milp_topo.exact.bruteforce import brute_force
from milp_topo.exact.milp import build_model, model_tree, solve_model

SMALL = [
    (gen, n, h, seed)
    for n in range(3, 8)
    for h in (1, 3, 10)
    for gen, seeds in (("paper", (0, 1) if n < 7 else (0,)), ("sparse", (0,)))
    for seed in seeds
]


def make(gen: str, n: int, h: int | None, seed: int):
    if gen == "paper":
        return paper_instance(n, seed, h)
    return random_instance(n, seed, hmax=h, density=0.35, integer_rates=True, unlimited_share=0.15)


@pytest.mark.parametrize(("gen", "n", "h", "seed"), SMALL)
def test_milp_optimum_equals_enumeration_of_all_trees(gen, n, h, seed):
    inst = make(gen, n, h, seed)
    _, best, _ = brute_force(inst, inst.root_index())
    sol = solve(inst, shortcut=False)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(best, rel=1e-9, abs=1e-12)
    assert sol.gap == 0 and sol.lower_bound == pytest.approx(sol.objective)
    ev = evaluate(inst, sol.evaluation.parent)  # re-check without the solver
    assert ev.feasible and ev.cost == pytest.approx(best, rel=1e-9, abs=1e-12)


def test_small_set_is_large_enough():
    assert len(SMALL) >= 30 and {h for *_, h, _ in SMALL} == {1, 3, 10}


@pytest.mark.parametrize("seed", range(4))
def test_unreduced_model_gives_the_same_optimum(seed):
    inst = make("sparse", 6, 3, seed)
    a = solve(inst, shortcut=False)
    b = solve(inst, shortcut=False, presolve=False)
    assert a.objective == pytest.approx(b.objective, rel=1e-9, abs=1e-12)
    assert b.info["presolve"]["forced_nonmoving"] == 0


@pytest.mark.parametrize(
    ("gen", "n", "seed"), [(g, n, s) for n in (4, 6, 8, 10, 12) for g in ("paper", "sparse") for s in (0,)]
)
def test_fact2_unlimited_budgets_reach_the_gomory_hu_value(gen, n, seed):
    inst = make(gen, n, None, seed).with_budgets([None] * n)
    sol = solve(inst, shortcut=False)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(sol.unconstrained_optimum, rel=1e-9, abs=1e-12)


def test_fact2_shortcut_returns_the_gomory_hu_tree_as_optimal():
    inst = paper_instance(30, 0, None)
    sol = solve(inst)
    assert sol.status == Status.OPTIMAL and sol.info["shortcut"] == "gomory_hu_feasible"
    assert sol.objective == pytest.approx(sol.unconstrained_optimum, rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_fact1_zero_budgets_keep_the_initial_tree(seed):
    inst = make("paper", 8, 3, seed).with_budgets([0] * 8)
    sol = solve(inst, shortcut=False, presolve=False)  # unreduced, so HiGHS has to prove it
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(sol.initial_objective, rel=1e-12)
    assert sol.evaluation.total_hops == 0


@pytest.mark.parametrize("seed", range(3))
def test_fact3_raising_a_budget_never_raises_the_optimum(seed):
    inst = make("paper", 9, 1, seed)
    rng = np.random.default_rng(seed)
    before = solve(inst).objective
    for _ in range(3):
        v = int(rng.integers(inst.n))
        b = inst.budgets[v]
        inst = inst.with_budgets({inst.nodes[v]: (b or 0) + int(rng.integers(1, 4))})
        after = solve(inst).objective
        assert after <= before + 1e-12
        before = after


def test_time_limit_reports_incumbent_bound_and_gap():
    inst = paper_instance(60, 0, 10)
    sol = solve(inst, time_limit=1.0)
    assert sol.termination == Termination.TIME_LIMIT and sol.status == Status.FEASIBLE, (
        "a 60-node h10 instance should not be proven in 1 s"
    )
    assert sol.evaluation.feasible
    assert sol.unconstrained_optimum <= sol.lower_bound <= sol.objective <= sol.initial_objective
    assert sol.gap > 0
    assert sol.to_dict()["status"] == "feasible" and sol.to_dict()["termination"] == "time_limit"


def test_built_model_can_be_extended_and_solved_by_the_user(paper_example_path):
    inst = read_instance(paper_example_path)
    m = build_model(inst)
    assert {"parent", "nonmoving", "anchor", "level", "anc", "traffic", "obj"} <= {
        c.name for c in m.component_objects()
    }
    # Forbid the optimum's choice "D under C": the optimum must get worse.
    d, c = inst.resolve("D"), inst.resolve("C")
    m.no_dc = pyo.Constraint(expr=m.parent[c, d] == 0)
    res = solve_model(m)
    assert res.proven
    ev = evaluate(inst, model_tree(m))
    assert ev.feasible and ev.parent[d] != c
    assert ev.cost == pytest.approx(res.objective) and ev.cost > 1.85


def test_paper_example_optimum_is_the_papers_desired_tree(paper_example_path):
    inst = read_instance(paper_example_path)
    sol = solve(inst)
    assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(1.85)
    assert sol.evaluation.parent_ids() == {"A": None, "B": "A", "C": "A", "D": "C", "E": "D", "F": "C"}
    # unique: no other feasible tree reaches 1.85
    _, best, _ = brute_force(inst, 0)
    assert best == pytest.approx(1.85)


def test_best_root_is_the_minimum_over_roots():
    inst = paper_instance(6, 2, 3)
    per_root = [solve(inst, root=v).objective for v in inst.nodes]
    best = solve(inst, root="best")
    assert best.objective == pytest.approx(min(per_root))
    assert best.status == Status.OPTIMAL and len(best.info["roots"]) == inst.n


def test_random_root_is_seeded():
    inst = paper_instance(7, 0, 3)
    assert solve(inst, root="random", seed=5).root == solve(inst, root="random", seed=5).root


def test_json_has_the_documented_keys(paper_example_path):
    out = solve(read_instance(paper_example_path)).to_dict()
    for key in (
        "status",
        "method",
        "root",
        "objective",
        "initial_objective",
        "lower_bound",
        "gap",
        "parent",
        "labels",
        "moves",
        "solve_seconds",
        "unconstrained_optimum",
    ):
        assert key in out
    assert out["parent"]["A"] is None and out["labels"]["E"] == "0221"
    assert {m["node"] for m in out["moves"]} == {"D", "E"}
    assert set(out["moves"][0]) >= {"node", "anchor", "anchor_label", "desired_label", "hops"}
