"""One status rule for every path: finalize with a tree, without one, and ``root="best"``; one ``to_dict``."""

from __future__ import annotations

import math

import pytest

from milp_topo import read_instance, solve
from milp_topo.core.contract.result import RawResult, Status, Termination
from milp_topo.core.contract.solution import decide_status, finalize, settle
from milp_topo.core.tolerances import PROOF_RTOL
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.dispatch import _best_of


@pytest.fixture
def inst(paper_example_path):
    return read_instance(paper_example_path)


@pytest.mark.parametrize(
    ("has_tree", "termination", "objective", "bound", "status"),
    [
        (True, Termination.PROVEN, 2.0, 1.0, Status.OPTIMAL),  # a finished search proves it
        (True, Termination.COMPLETED, 2.0, 2.0, Status.OPTIMAL),  # a bound meets the cost: any method
        (True, Termination.TIME_LIMIT, 2.0, 2.0 * (1 - PROOF_RTOL / 2), Status.OPTIMAL),  # within 1e-9 relative
        (True, Termination.TIME_LIMIT, 2.0, 2.0 * (1 - 10 * PROOF_RTOL), Status.FEASIBLE),
        (True, Termination.COMPLETED, 2e12, 2e12 * (1 - 10 * PROOF_RTOL), Status.FEASIBLE),  # relative at any scale
        (True, Termination.COMPLETED, 2e-12, 2e-12 * (1 - PROOF_RTOL / 2), Status.OPTIMAL),
        (False, Termination.PROVEN, math.inf, math.inf, Status.INFEASIBLE),
        (False, Termination.TIME_LIMIT, math.inf, 1.0, Status.INFEASIBLE),
    ],
)
def test_decide_status(has_tree, termination, objective, bound, status):
    assert decide_status(has_tree=has_tree, termination=termination, objective=objective, bound=bound) == status


def _result(ev, *, bound: float, termination=Termination.COMPLETED):
    """A tree's result settled with a given ``bound`` (taken as valid by the test)."""
    return settle(
        method="test",
        termination=termination,
        evaluation=ev,
        bound=bound,
        unconstrained_optimum=math.nan,
        seconds=0.0,
        info={},
    )


def test_finalize_uses_the_rule_with_and_without_a_tree(inst):
    root = inst.root_index()
    parent = inst.initial_parent(root)
    cost = evaluate(inst, parent).cost
    # the method's own bound meets the cost: optimal, whatever the termination
    sol = finalize(inst, RawResult(parent, Termination.COMPLETED, bound=cost), method="m", root=root)
    assert sol.status == Status.OPTIMAL and sol.info["optimal_by"] == "bound" and sol.lower_bound == cost
    # a proven search without a tree: infeasible, bound inf; an unfinished one keeps its valid bound
    none = finalize(inst, RawResult(None, Termination.PROVEN, reason="no tree"), method="m", root=root)
    assert none.status == Status.INFEASIBLE and none.lower_bound == math.inf
    open_ = finalize(inst, RawResult(None, Termination.TIME_LIMIT, reason="none yet"), method="m", root=root)
    assert open_.status == Status.INFEASIBLE and math.isfinite(open_.lower_bound)


def test_best_root_is_optimal_when_the_least_bound_meets_the_best_tree(inst):
    """``root="best"``: the least of the roots' bounds bounds the best-root optimum; meeting it proves the tree."""
    best = solve(inst).evaluation  # the optimum at the instance's root (1.85)
    others = [r for r in range(inst.n) if r != best.root_index]
    initial = {r: evaluate(inst, inst.initial_parent(r)) for r in others}  # 2.85 at every root
    assert all(ev.cost > best.cost for ev in initial.values())
    # only the best root is proven (by its bound); the others' bounds are below their own trees
    # but not below the best tree
    results = [_result(best, bound=best.cost)] + [_result(initial[r], bound=best.cost) for r in others]
    assert [s.status for s in results] == [Status.OPTIMAL] + [Status.FEASIBLE] * len(others)
    sol = _best_of({_root(s): s for s in results}, {}, {}, 0.0)
    assert sol.status == Status.OPTIMAL and sol.info["optimal_by"] == "bound"
    assert sol.objective == best.cost and sol.lower_bound == best.cost and sol.root == best.root
    # one root's bound below the best tree: not proven, and that bound is the reported one
    low = best.cost * 0.9
    results[1] = _result(initial[others[0]], bound=low)
    sol = _best_of({_root(s): s for s in results}, {}, {}, 0.0)
    assert sol.status == Status.FEASIBLE and sol.lower_bound == low and sol.termination == Termination.COMPLETED


def _root(sol):
    return sol.instance.index[sol.root]


def test_best_root_of_an_exact_method_is_proven(inst):
    sol = solve(inst, method="milp", root="best")
    assert sol.status == Status.OPTIMAL and sol.termination == Termination.PROVEN
    assert sol.lower_bound == sol.objective and sol.info["root_choice"] == "best"


def test_one_to_dict_with_and_without_a_tree(inst):
    root = inst.root_index()
    with_tree = finalize(inst, RawResult(inst.initial_parent(root), Termination.COMPLETED), method="m").to_dict()
    without = finalize(inst, RawResult(None, Termination.PROVEN, reason="why"), method="m", root=root).to_dict()
    assert set(without) - set(with_tree) == {"reason"}
    assert [k for k in with_tree if k in without] == [k for k in without if k in with_tree]  # same keys, same order
    assert without["reason"] == "why" and without["objective"] is None and without["moves"] == []
    assert without["lower_bound"] is None and without["status"] == "infeasible" and without["feasible"] is False
