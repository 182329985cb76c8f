"""Regression set: every certified optimum in ``instances/known_optima`` is re-solved.

The MILP re-solves every instance and must reach the certified value; the
branch-and-bound does too within a per-instance time limit (where it stops
early its bound and incumbent must still bracket the value).  The set's
generator specs must rebuild each instance exactly (``make_known_optima.py``).
"""

from __future__ import annotations

import importlib.util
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
    assert len(insts) >= 60
    assert {i.n for i in insts} == set(range(3, 15))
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
    if infeasible(inst):
        assert sol.status == Status.INFEASIBLE and sol.termination == Termination.PROVEN and sol.reason
        return
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(known(inst), rel=RTOL)
    if sol.info.get("shortcut") == "bound":  # proven by the bound alone (issue 18): it meets the tree
        assert sol.info["bound_first"]["bound"] >= sol.objective * (1 - 1e-9)


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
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
