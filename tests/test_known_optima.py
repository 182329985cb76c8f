"""Regression set: every certified optimum in ``instances/known_optima`` is re-solved.

The MILP re-solves every instance and must reach the certified value, by the
default command and by the model alone (certify's options: no bound shortcut,
no Gomory-Hu row, no pruning); the branch-and-bound does too within a
per-instance time limit (on the small files, where it stops early its bound and
incumbent must still bracket the value; on the files with n >= 20 it must prove
the optimum: a sample in the default run, the rest under ``-m slow``).  On the
files with n >= 20 no heuristic is below a certified optimum.  The set's generator specs must
rebuild each instance exactly (``make_known_optima.py``).
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

from milp_topo import evaluate, gomory_hu, read_instance, solve, traffic
from milp_topo.core.contract.result import Status, Termination

ROOT = Path(__file__).resolve().parents[1]
KNOWN = ROOT / "instances" / "known_optima"
FILES = sorted(KNOWN.glob("*.json"))
RTOL = 1e-9
BNB_CI_SECONDS = 3.0
#: The files with n >= 20 (issue 29): their names say n (``..._n100_...``); the OCST files are small.
LARGE_N = 20
LARGE = [f for f in FILES if (m := re.search(r"_n(\d+)_", f.name)) and int(m.group(1)) >= LARGE_N]
SMALL = [f for f in FILES if f not in LARGE]
#: The large files the bnb solves in the default run (each well under 1 s of CPU on an idle core):
#: h_max 3 at n = 20, h_max 10, n = 80, and a degree limit.  The rest run under -m slow.
BNB_DEFAULT_LARGE = {
    "traffic_uniform_n20_s201_h3",
    "traffic_hotspot_n20_s203_h10",
    "traffic_mixed_n80_s214_h3",
    "traffic_uniform_n20_s220_h3_D4",
}
#: The bnb's limit on a large file: certify proved each within 120 s per method on two loaded cores
#: (the longest, hotspot n = 25 h 10 T5 and uniform n = 30 h 3 T6, 110 s and 73 s; the rest under 15 s).
BNB_LARGE_SECONDS = 300.0
#: certify's MILP: the model alone, none of the shared bounds (milp_topo.experiments.certify.MILP_ALONE).
MILP_ALONE = {"shortcut": False, "gomory_hu_cut": False, "prune": False}
#: The heuristics checked on the large files (never below the optimum); the slower ones under -m slow.
HEURISTICS = ("greedy", "local")
SLOW_HEURISTICS = ("paper-bnb", "lns")


def _maker():
    spec = importlib.util.spec_from_file_location("make_known_optima", ROOT / "benchmarks" / "make_known_optima.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def known(inst) -> float:
    """The certified optimum, ``inf`` for an instance both exact methods proved infeasible."""
    value = inst.meta["known_optimum"]["objective"]
    return float("inf") if value is None else float(value)


def infeasible(inst) -> bool:
    return inst.meta["known_optimum"].get("status") == "infeasible"


def test_the_set_is_large_and_varied():
    insts = [read_instance(f) for f in FILES]
    assert len(insts) >= 137
    assert {i.n for i in insts} >= set(range(3, 15))
    gens = [i.meta["generator"] for i in insts]
    assert {g["hmax"] for g in gens} >= {1, 3, 10, None}
    assert any(g.get("density", 1.0) < 0.5 for g in gens), "sparse flows"
    assert sum(g.get("integer_rates", False) for g in gens) >= 3, "integer rates (ties)"
    assert any(g["kind"] == "ocst" for g in gens)
    same = {}
    for i, g in zip(insts, gens, strict=True):
        same.setdefault((g["kind"], g.get("n"), g.get("seed"), g.get("hmax")), set()).add(i.root)
    assert any(len(roots) >= 3 for roots in same.values()), "several roots of one instance"
    # PROBLEM.md section 9: at least 30 instances with a team budget, a degree limit or both.
    limited = [i for i in insts if i.has_limits]
    assert len(limited) >= 30
    assert sum(i.max_total_hops is not None for i in limited) >= 15
    assert sum(i.has_degree_limits for i in limited) >= 15
    assert any(i.max_total_hops is not None and i.has_degree_limits for i in limited)
    for i in insts:
        assert i.meta["known_optimum"]["certified_by"] == ["milp", "bnb"]
        if infeasible(i):
            assert i.has_limits  # without limits Gi itself is always feasible
            continue
        # Never below Gomory-Hu (fact 2); never above the initial traffic when Gi is feasible.
        assert gomory_hu(i).cost * (1 - RTOL) <= known(i)
        if evaluate(i, i.initial_parent(i.root_index())).feasible:
            assert known(i) <= traffic(i, i.initial_parent(i.root_index())) * (1 + RTOL)


def test_the_large_files_cover_the_sizes_patterns_budgets_and_limits():
    """Issue 29: 30 or more certified optima with n = 20-100 on the traffic patterns robot teams produce."""
    insts = [read_instance(f) for f in LARGE]
    assert len(insts) >= 30
    assert all(LARGE_N <= i.n <= 100 for i in insts) and max(i.n for i in insts) == 100
    assert all(i.meta["known_optimum"]["certified_by"] == ["milp", "bnb"] for i in insts)
    gens = [i.meta["generator"] for i in insts]
    assert {g["traffic"] for g in gens} >= {"uniform", "hotspot", "teams", "mixed"}
    assert {g["hmax"] for g in gens} == {1, 3, 10}
    for hmax in (1, 3):  # small budgets up to n = 100
        assert max(i.n for i, g in zip(insts, gens, strict=True) if g["hmax"] == hmax) == 100
    assert sum(i.max_total_hops is not None for i in insts) >= 4, "team budgets"
    assert sum(i.has_degree_limits for i in insts) >= 4, "degree limits"
    assert any(i.max_total_hops is not None and i.has_degree_limits for i in insts)
    for i in insts:  # each records how it was certified
        made = i.meta["known_optimum"]["certified_with"]
        assert {"milp_topo", "highspy", "revision", "time_limit", "seconds"} <= set(made)
        assert set(made["seconds"]) == {"milp", "bnb"}


def test_every_file_is_rebuilt_by_its_generator_spec():
    maker = _maker()
    names = {maker.file_name(spec) for spec in maker.specs()}
    assert names == {f.name for f in FILES}
    for f in FILES:
        inst = read_instance(f)
        again = maker.build(inst.meta["generator"])
        assert again.nodes == inst.nodes and again.edges == inst.edges
        assert again.budgets == inst.budgets and again.root == inst.root
        assert again.max_total_hops == inst.max_total_hops and again.max_degree == inst.max_degree
        assert np.array_equal(again.flows, inst.flows)


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_milp_reaches_the_known_optimum(path):
    inst = read_instance(path)
    sol = solve(inst, method="milp")
    _assert_milp_reaches(inst, sol)


@pytest.mark.parametrize("path", LARGE, ids=[f.stem for f in LARGE])
def test_milp_alone_reaches_the_known_optimum(path):
    """The model by itself, as certify runs it: most large files are proven by the bound shortcut by default."""
    inst = read_instance(path)
    sol = solve(inst, method="milp", **MILP_ALONE)
    assert sol.termination == Termination.PROVEN, "the model's own search proves it"
    _assert_milp_reaches(inst, sol)


def _assert_milp_reaches(inst, sol):
    if infeasible(inst):
        assert sol.status == Status.INFEASIBLE and sol.termination == Termination.PROVEN and sol.reason
        return
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(known(inst), rel=RTOL)
    if sol.info.get("shortcut") == "bound":  # proven by the bound alone (issue 18): it meets the tree
        assert sol.info["bound_first"]["bound"] >= sol.objective * (1 - 1e-9)


@pytest.mark.parametrize("path", SMALL, ids=[f.stem for f in SMALL])
def test_bnb_reaches_the_known_optimum(path):
    inst = read_instance(path)
    sol = solve(inst, method="bnb", time_limit=BNB_CI_SECONDS)
    value = known(inst)
    if infeasible(inst) and sol.termination == Termination.PROVEN:
        assert sol.status == Status.INFEASIBLE and not sol.has_tree
    elif sol.status == Status.OPTIMAL:
        assert sol.objective == pytest.approx(value, rel=RTOL)
    else:
        assert sol.termination == Termination.TIME_LIMIT and sol.status == Status.FEASIBLE
        assert sol.lower_bound <= value * (1 + RTOL) and sol.objective >= value * (1 - RTOL)


@pytest.mark.parametrize(
    "path",
    [pytest.param(f, id=f.stem, marks=[] if f.stem in BNB_DEFAULT_LARGE else [pytest.mark.slow]) for f in LARGE],
)
def test_bnb_proves_the_large_known_optima(path):
    """At n = 20-100 the bnb must prove the certified optimum (it did within certify's limit)."""
    inst = read_instance(path)
    sol = solve(inst, method="bnb", time_limit=BNB_LARGE_SECONDS)
    assert sol.status == Status.OPTIMAL, f"{sol.termination}: {sol.reason}"
    assert sol.objective == pytest.approx(known(inst), rel=RTOL)
    assert sol.lower_bound <= known(inst) * (1 + RTOL)


def _assert_heuristic_not_below(inst, sol):
    if infeasible(inst):  # no tree meets the limits: a heuristic cannot find one
        assert sol.status != Status.OPTIMAL and not (sol.has_tree and sol.evaluation.feasible)
        return
    if sol.status == Status.OPTIMAL:
        assert sol.objective == pytest.approx(known(inst), rel=RTOL)
    if sol.has_tree and sol.status in (Status.OPTIMAL, Status.FEASIBLE):
        assert sol.objective >= known(inst) * (1 - RTOL)


@pytest.mark.parametrize("method", HEURISTICS)
def test_a_heuristic_is_never_below_a_known_optimum(method):
    """The large files, greedy and local search: a tree below a certified optimum is a wrong tree or optimum."""
    for path in LARGE:
        inst = read_instance(path)
        _assert_heuristic_not_below(inst, solve(inst, method=method))


@pytest.mark.slow
@pytest.mark.parametrize("method", SLOW_HEURISTICS)
@pytest.mark.parametrize("path", LARGE, ids=[f.stem for f in LARGE])
def test_the_slower_heuristics_are_never_below_a_large_known_optimum(path, method):
    inst = read_instance(path)
    _assert_heuristic_not_below(inst, solve(inst, method=method, time_limit=2.0))
