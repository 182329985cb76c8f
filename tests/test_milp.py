"""The exact MILP: brute-force agreement, PROBLEM.md facts 1-3, time limits, extensibility."""

from __future__ import annotations

import functools
import math
import subprocess
import sys

import numpy as np
import pyomo.environ as pyo
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from milp_topo import evaluate, read_instance, solve
from milp_topo.core.contract.result import Deadline, Status, Termination
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.evaluate import traffic
from milp_topo.exact.bruteforce import brute_force
from milp_topo.exact.milp import build_model, model_tree, solution_from_model, solve_milp, solve_model
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.generators.patterns import make_instance
from tests.cases import make_case

from .conftest import ROOT

SMALL = [
    (gen, n, h, seed)
    for n in range(3, 8)
    for h in (1, 3, 10)
    for gen, seeds in (("paper", (0, 1) if n < 7 else (0,)), ("sparse", (0,)))
    for seed in seeds
]


def make(gen: str, n: int, h: int | None, seed: int) -> Instance:
    return make_case(gen, n, h, seed)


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
    # hotspot traffic, n = 100: on the paper's uniform flows and on teams traffic at n = 60 the
    # heuristic start (hub moves) now meets the budget-aware bound, proven optimal within the second
    inst = make_instance("hotspot", 100, seed=1, hmax=10)
    sol = solve(inst, time_limit=1.0)
    assert sol.termination == Termination.TIME_LIMIT and sol.status == Status.FEASIBLE, (
        "a 100-node h10 hotspot instance should not be proven in 1 s"
    )
    assert sol.evaluation.feasible
    assert sol.lower_bound <= sol.objective <= sol.initial_objective
    assert math.isnan(sol.unconstrained_optimum) or sol.unconstrained_optimum <= sol.lower_bound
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


def test_a_cutoff_is_read_as_a_proof_that_nothing_is_cheaper(paper_example_path):
    inst = read_instance(paper_example_path)  # optimum 1.85, initial tree 2.85
    below = solve_model(build_model(inst), cutoff=1.85 * (1 - 1e-9))
    assert below.cut_off and below.proven and not below.infeasible
    above = build_model(inst)
    res = solve_model(above, cutoff=2.0)
    assert not res.cut_off and res.proven and res.objective == pytest.approx(1.85, rel=1e-9)
    assert traffic(inst, model_tree(above)) == pytest.approx(1.85, rel=1e-9)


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
    roots = best.info["roots"]  # every root accounted for: solved, skipped by its bound, cut off or contained
    settled = roots["solved"] + roots["skipped_by_bound"] + roots["cut_off"] + roots["dominated"]
    assert best.status == Status.OPTIMAL and settled == inst.n
    assert len(roots["per_root"]) == roots["solved"] + roots["cut_off"]


def test_random_root_is_seeded():
    from milp_topo.dispatch import resolve_root

    inst = paper_instance(7, 0, 3)
    roots = {s: resolve_root(inst, "random", s) for s in range(10)}
    # uniform over the nodes, drawn from numpy's generator seeded with the seed (dispatch.resolve_root)
    assert roots == {s: int(np.random.default_rng(s).integers(inst.n)) for s in range(10)}
    assert len(set(roots.values())) > 1  # the seed matters
    other = next(s for s in roots if roots[s] != roots[5])
    for s in (5, 5, other):  # the same seed twice gives the same root; another seed, another one
        assert solve(inst, root="random", seed=s).root == inst.nodes[roots[s]]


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
    assert out["parent"]["A"] is None and out["labels"]["E"] == "0.2.2.1"
    assert {m["node"] for m in out["moves"]} == {"D", "E"}
    assert set(out["moves"][0]) >= {"node", "anchor", "anchor_label", "desired_label", "hops"}


# --- scale invariance (issue 10): the answer must not depend on the flows' unit ------------------

TINY = np.finfo(float).tiny  # the smallest positive normal float


def scaled(inst, factor: float):
    """The instance with every rate multiplied by ``factor``, rebuilt through the validating reader."""
    doc = inst.to_dict()
    for f in doc["flows"]:
        f["rate"] *= factor
    return Instance.from_dict(doc)


def _reference(inst):
    sol = solve(inst, method="milp", shortcut=False)
    assert sol.status == Status.OPTIMAL
    return sol


SCALE_BASES = {
    "paper_example": lambda: read_instance(ROOT / "instances" / "paper_example.json"),
    "paper12_s0": lambda: paper_instance(12, 0, 10),
    "paper12_s1": lambda: paper_instance(12, 1, 3),
}


@functools.cache
def _base(name):
    inst = SCALE_BASES[name]()
    return inst, _reference(inst)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(sorted(SCALE_BASES)), exponent=st.floats(-12, 12), shortcut=st.booleans())
def test_milp_is_scale_invariant(name, exponent, shortcut):
    inst, ref = _base(name)
    factor = 10.0**exponent
    sol = solve(scaled(inst, factor), method="milp", shortcut=shortcut)
    assert sol.status == ref.status and sol.termination == ref.termination
    assert sol.objective / factor == pytest.approx(ref.objective, rel=1e-9)
    assert sol.lower_bound / factor == pytest.approx(ref.lower_bound, rel=1e-9)


@pytest.mark.parametrize("name", sorted(SCALE_BASES))
@pytest.mark.parametrize("factor", [1e-7, 1e-6, 1e-12, 1e12, 1e16, 1e300])
def test_milp_is_right_at_the_scales_of_issue_10(name, factor):
    inst, ref = _base(name)
    sol = solve(scaled(inst, factor), method="milp", shortcut=False)
    assert sol.status == Status.OPTIMAL
    assert sol.objective / factor == pytest.approx(ref.objective, rel=1e-9)


def _smallest_normal_factor(inst) -> float:
    """The factor that makes the smallest positive rate the smallest normal float."""
    return TINY / float(inst.flows[inst.flows > 0].min())


@pytest.mark.parametrize("name", sorted(SCALE_BASES))
def test_milp_method_is_right_at_the_extremes(name):
    """The method alone (its raw result, in the user's units) from the smallest normal rate to 1e300."""
    inst, ref = _base(name)
    for factor in (_smallest_normal_factor(inst), 1e300 / float(inst.flows.max())):
        big = scaled(inst, factor)
        raw = solve_milp(big, big.root_index(), deadline=Deadline.never(), shortcut=False)
        assert raw.termination == Termination.PROVEN
        assert raw.objective / factor == pytest.approx(ref.objective, rel=1e-9)
        assert traffic(big, raw.parent) / factor == pytest.approx(ref.objective, rel=1e-9)


@pytest.mark.parametrize("name", sorted(SCALE_BASES))
def test_solve_is_right_at_the_smallest_normal_rate(name):
    inst, ref = _base(name)
    factor = _smallest_normal_factor(inst)
    sol = solve(scaled(inst, factor), method="milp")
    assert sol.status == Status.OPTIMAL
    assert sol.objective / factor == pytest.approx(ref.objective, rel=1e-9)


def test_user_model_is_in_user_units_and_normalised_on_request(paper_example_path):
    inst = scaled(read_instance(paper_example_path), 1e-7)
    user = build_model(inst)
    assert user.flow_scale == 1.0 and pyo.value(user.traffic) == pytest.approx(2.85e-7, rel=1e-12)
    norm = build_model(inst, normalize=True)
    assert norm.flow_scale == inst.flow_scale
    assert norm.flow_scale * pyo.value(norm.traffic) == pytest.approx(2.85e-7, rel=1e-12)
    assert solve_model(norm).proven
    assert norm.flow_scale * pyo.value(norm.traffic) == pytest.approx(1.85e-7, rel=1e-9)
    assert solution_from_model(norm).objective == pytest.approx(1.85e-7, rel=1e-9)


# --- time and memory allowances (issues 10 and 11) -----------------------------------------------


def test_a_model_over_the_memory_limit_is_not_built():
    inst = make_instance("hotspot", 40, seed=1, hmax=10)  # no bound meets its heuristic start (0.02% short)
    sol = solve(inst, method="milp", memory_limit=1_000_000, shortcut=False, start="heuristic")
    assert sol.status == Status.FEASIBLE and sol.termination == Termination.NODE_LIMIT
    info = sol.info["model_not_built"]
    assert "GB" in info["reason"] and info["estimated_bytes"] > info["allowed_bytes"] == 1e6
    assert sol.objective <= sol.initial_objective and "highs_seconds" not in sol.info
    assert sol.info["start"] in sol.info["start_costs"]


def test_memory_estimate_grows_with_the_model():
    from milp_topo.exact.milp.estimate import estimated_bytes
    from milp_topo.exact.milp.formulations import FORMULATIONS
    from milp_topo.exact.milp.presolve import reduce

    small, big = paper_instance(20, 0, 10), paper_instance(40, 0, 10)
    rows = [FORMULATIONS["anchor"].estimate_size(reduce(i, i.root_index())) for i in (small, big)]
    assert rows[0][0] < rows[1][0] and estimated_bytes(rows[0][1]) < estimated_bytes(rows[1][1])


def test_the_build_estimate_is_the_rate_of_the_path_that_runs(monkeypatch):
    """Issue 29 item 2: the direct path's model is not refused at the Pyomo path's build rate."""
    import dataclasses

    from milp_topo.core.contract.result import Deadline
    from milp_topo.exact.milp import estimate
    from milp_topo.exact.milp.formulations import FORMULATIONS
    from milp_topo.exact.milp.presolve import reduce

    inst = make_instance("teams", 100, seed=0, hmax=3)
    red = reduce(inst.normalized, inst.root_index())
    rows, _ = FORMULATIONS["anchor"].estimate_size(red)
    assert estimate.rates_of("anchor") is estimate.DIRECT and estimate.rates_of("ancestor") is estimate.PYOMO
    # a limit the direct path's build fits and the Pyomo path's would not
    seconds = rows / (0.5 * (estimate.DIRECT.rows_per_cpu_second + estimate.PYOMO.rows_per_cpu_second))
    limit = seconds / estimate.BUILD_TIME_SHARE
    assert estimate.misfit(red, "anchor", Deadline.after(limit), None, cpu_share=1.0) is None
    as_pyomo = dataclasses.replace(FORMULATIONS["anchor"], assemble=None)
    monkeypatch.setitem(FORMULATIONS, "anchor", as_pyomo)
    why = estimate.misfit(red, "anchor", Deadline.after(limit), None, cpu_share=1.0)
    assert why is not None and why.kind == "time"


def test_every_stage_is_timed_and_the_time_limit_covers_them():
    inst = paper_instance(20, 0, 3)
    sol = solve(inst, method="milp", time_limit=60.0, shortcut=False, start="heuristic")
    stages = sol.info["stage_seconds"]
    assert {"gomory_hu", "presolve", "start", "build", "highs"} <= set(stages)
    assert sum(stages.values()) <= sol.info["method_seconds"] + 1e-9
    # bound first (the default): the bound's stage, and the model's only when it did not prove the start
    first = solve(inst, method="milp", time_limit=60.0)
    stages = first.info["stage_seconds"]
    assert {"gomory_hu", "presolve", "start", "bound"} <= set(stages)
    assert ("build" in stages) == (first.info.get("shortcut") != "bound")
    assert sum(stages.values()) <= first.info["method_seconds"] + 1e-9


# --- the row-by-row standard form (small models, no scipy at start-up) ---------------------


def _dense(form):
    """The matrix, bounds and costs keyed by variable name, independent of the column order."""
    names = [v.name for v in form.cols]
    A = np.zeros((len(form.row_lower), len(names)))
    for j in range(len(names)):
        for k in range(form.start[j], form.start[j + 1]):
            A[form.index[k], j] += form.value[k]
    order = np.argsort(names)
    rows = np.column_stack([A[:, order], form.row_lower, form.row_upper])
    rows = rows[np.lexsort(rows.T[::-1])]  # rows sorted too: the two walks may order them differently
    return (
        [names[j] for j in order],
        rows,
        form.cost[order],
        form.col_lower[order],
        form.col_upper[order],
        form.integer[order],
        form.offset,
        form.minimize,
    )


@pytest.mark.parametrize(
    "case",
    ["paper", "budget", "degree", "ancestor", "unreduced"],
)
def test_row_walk_gives_pyomos_standard_form(case, paper_example_path):
    from milp_topo.exact.milp.standard_form import pyomo_standard_form

    inst = read_instance(paper_example_path) if case == "paper" else paper_instance(7, 3, 3)
    kwargs = {}
    if case == "budget":
        inst = inst.with_limits(max_total_hops=3)
    elif case == "degree":
        inst = inst.with_limits(default_max_degree=2)
    elif case == "ancestor":
        kwargs["formulation"] = "ancestor"
    elif case == "unreduced":
        kwargs["presolve"] = False
    m = build_model(inst, inst.root_index(), **kwargs)
    walked, compiled = _dense(pyomo_standard_form(m, walk=True)), _dense(pyomo_standard_form(m, walk=False))
    assert walked[0] == compiled[0]
    for a, b in zip(walked[1:], compiled[1:], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-15, atol=0)


def test_row_walk_reports_a_constant_row_that_cannot_hold_as_infeasible():
    from pyomo.common.errors import InfeasibleConstraintException

    from milp_topo.exact.milp.standard_form import pyomo_standard_form

    m = build_model(paper_instance(6, 0, 3), 0)
    m.zero = pyo.Var()
    m.zero.fix(0)
    m.never = pyo.Constraint(expr=m.zero >= 1)  # no free variable left: a constant row
    for walk in (True, False):
        with pytest.raises(InfeasibleConstraintException):
            pyomo_standard_form(m, walk=walk)
        assert not solve_model(m).has_solution


def test_cold_solve_of_a_small_instance_never_imports_scipy(paper_example_path):
    """Importing scipy next to Pyomo loads scipy.stats too (0.8 s): a paper-sized solve must not need it."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from milp_topo.cli.main import main\n"
        f"rc = main(['solve', {str(paper_example_path)!r}, '--json'])\n"
        "print(rc, sorted(m for m in ('scipy', 'networkx', 'pandas', 'matplotlib') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "0 []"
    assert '"status": "optimal"' in out


_CTRL_C_DURING_HIGHS = """
import os, signal, sys, threading, time
# as at a terminal: a test runner may pass SIGINT on ignored, and a child inherits that
signal.signal(signal.SIGINT, signal.default_int_handler)
from milp_topo.cli.main import main

def press_ctrl_c_once_highs_runs():
    while not highs_started.is_set():
        time.sleep(0.05)
    time.sleep(1.0)
    print("pressed", time.perf_counter(), file=sys.stderr, flush=True)
    os.kill(os.getpid(), signal.SIGINT)

import milp_topo.exact.milp.highs as highs
highs_started = threading.Event()
_new = highs._new_highs
def _new_highs(tee):
    highs_started.set()
    return _new(tee)
highs._new_highs = _new_highs
threading.Thread(target=press_ctrl_c_once_highs_runs, daemon=True).start()
code = main(sys.argv[1:])
print("ended", time.perf_counter(), file=sys.stderr, flush=True)
sys.exit(code)
"""


def test_ctrl_c_stops_highs_at_once(tmp_path):
    """Ctrl-C during HiGHS's search ends the command within seconds, not when HiGHS's time limit comes.

    The MILP alone on uniform n = 20, d = 3, h_max 10 searches for minutes; Ctrl-C a second
    into HiGHS: ``milp-topo: interrupted``, exit 130, no traceback, long before the 60 s limit
    (HiGHS called on the main thread held the signal until it returned, 56 s later).
    """
    path = tmp_path / "u20.json"
    make_instance("uniform", 20, seed=0, hmax=10).with_limits(default_max_degree=3).to_json(path)
    args = ["solve", str(path), "--time-limit", "60", "--no-shortcut", "--no-prune", "--no-presolve"]
    proc = subprocess.run(
        [sys.executable, "-c", _CTRL_C_DURING_HIGHS, *args, "--no-gomory-hu-cut"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 130, proc.stderr
    assert "milp-topo: interrupted" in proc.stderr and "Traceback" not in proc.stderr
    times = {
        line.split()[0]: float(line.split()[1]) for line in proc.stderr.splitlines() if line[:5] in ("press", "ended")
    }
    assert times["ended"] - times["pressed"] < 15.0, proc.stderr
