"""Under a time limit the presolve goes first only where it fits; else the start and the bound do (issue 25)."""

from __future__ import annotations

import pytest

from milp_topo import solve
from milp_topo.core.contract.result import Deadline
from milp_topo.exact.milp import method
from milp_topo.exact.milp.settings import MilpSettings
from milp_topo.generators.patterns import make_instance


def _names(order):
    return [stage.name for stage in order]


def test_a_cheap_presolve_comes_first_under_a_limit():
    settings = MilpSettings.checked()
    order = _names(method.stages(settings, Deadline.after(120.0), 1000))
    assert order.index("presolve") < order.index("start")


def test_a_presolve_that_would_take_the_limit_comes_after_the_start_and_the_bound():
    settings = MilpSettings.checked()
    assert method.presolve_seconds(5000) > method.PRESOLVE_FIRST_SHARE * 120.0
    order = _names(method.stages(settings, Deadline.after(120.0), 5000))
    assert order.index("start") < order.index("bound") < order.index("presolve")


def test_without_a_limit_the_order_is_unchanged():
    settings = MilpSettings.checked()
    order = _names(method.stages(settings, Deadline.never(), 5000))
    assert order.index("bound") < order.index("presolve")


def test_a_deferred_presolve_that_cannot_fit_stops_with_the_best_tree(monkeypatch):
    """The stage itself: estimate above the time left, so no presolve, the best tree, stopped by the limit."""
    from milp_topo.core.contract.result import Termination
    from milp_topo.exact.milp.run import MilpRun

    inst = make_instance("hotspot", 40, seed=2, hmax=2)
    root = inst.root_index()
    monkeypatch.setattr(method, "PRESOLVE_SECONDS_PER_N3", 1e6)
    run = MilpRun(inst, root, Deadline.after(30.0), MilpSettings.checked())
    run.info["presolve_deferred"] = "estimated"
    raw = method._presolve(run)
    assert raw is not None and raw.termination == Termination.TIME_LIMIT
    assert raw.info["stopped_after"] == "presolve" and raw.parent is not None
    assert run.red is None  # never begun
    monkeypatch.setattr(method, "PRESOLVE_SECONDS_PER_N3", 1e-30)  # it fits: it runs
    assert method._presolve(run) is None and run.red is not None


def test_a_deferred_presolve_still_answers_through_solve(monkeypatch):
    monkeypatch.setattr(method, "PRESOLVE_SECONDS_PER_N3", 1e6)
    inst = make_instance("hotspot", 40, seed=2, hmax=2)
    sol = solve(inst, time_limit=30.0)
    assert sol.info["presolve_deferred"].startswith("estimated")
    assert list(sol.info["stage_seconds"])[:2] != ["presolve", "start"]
    assert sol.lower_bound is not None and sol.objective >= sol.lower_bound * (1 - 1e-9)


@pytest.mark.parametrize("factor", [1e-30, 1e6])
def test_the_tree_is_the_same_either_way_when_the_bound_proves_it(monkeypatch, factor):
    monkeypatch.setattr(method, "PRESOLVE_SECONDS_PER_N3", factor)
    inst = make_instance("uniform", 30, seed=1, hmax=3)
    sol = solve(inst, time_limit=60.0)
    ref = solve(inst)
    assert sol.objective == pytest.approx(ref.objective, rel=1e-12)
