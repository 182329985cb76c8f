"""The method's policy with degree limits: HiGHS's root LP and the heuristic start's time.

With degree limits the method hands HiGHS ``mip_lp_solver = "ipm"`` (its root LP by the
interior point method, ``exact/milp/degree_rows.py::ROOT_LP_OPTIONS``); without them nothing
changes; the caller's own ``options`` win; and the answer is the brute force's.  The
heuristic start may take 0.3 of the time left with degree limits, a tenth without.
"""

from __future__ import annotations

import pytest

from milp_topo.core.contract.result import NEVER, Deadline
from milp_topo.core.tree.evaluate import traffic
from milp_topo.exact.bruteforce import brute_force
from milp_topo.exact.milp import direct
from milp_topo.exact.milp.degree_rows import ROOT_LP_OPTIONS, has_placement_rows, root_lp_options
from milp_topo.exact.milp.method import DEGREE_START_SHARE, START_SHARE, solve_milp
from milp_topo.exact.milp.presolve import reduce
from milp_topo.exact.milp.run import MilpRun
from milp_topo.exact.subsets import scope as subsets_scope
from milp_topo.generators.paper_instances import paper_instance

LIMITED = [
    paper_instance(7, 2, 3).with_limits(default_max_degree=3),
    paper_instance(6, 1, 10).with_limits(default_max_degree=2),
    paper_instance(7, 5, 10).with_limits(default_max_degree=3, max_total_hops=5),
]


@pytest.fixture
def seen_options(monkeypatch):
    """The ``options`` of every settings the direct path hands to the HiGHS bridge."""
    seen: list[dict] = []
    real = direct.solve_standard_form

    def spy(form, *, deadline, settings, start=None, cutoff=None):
        seen.append(dict(settings.options))
        return real(form, deadline=deadline, settings=settings, start=start, cutoff=cutoff)

    monkeypatch.setattr(direct, "solve_standard_form", spy)
    return seen


@pytest.mark.parametrize("k", range(len(LIMITED)))
def test_with_degree_limits_the_root_lp_is_the_interior_point_methods(seen_options, k):
    inst = LIMITED[k]
    r = inst.root_index()
    raw = solve_milp(inst, r, deadline=NEVER, shortcut=False)  # the MILP alone: HiGHS always runs
    assert seen_options and all(o.get("mip_lp_solver") == "ipm" for o in seen_options)
    assert raw.info["highs_options"] == dict(ROOT_LP_OPTIONS)
    best, cost, _ = brute_force(inst, r)
    if best is None:
        assert raw.parent is None
    else:
        assert traffic(inst, raw.parent) == pytest.approx(cost, rel=1e-9)


def test_without_degree_limits_highs_gets_its_defaults(seen_options):
    inst = paper_instance(7, 2, 3)
    r = inst.root_index()
    assert root_lp_options(inst, reduce(inst, r)) == {}
    raw = solve_milp(inst, r, deadline=NEVER, shortcut=False)
    assert seen_options and all("mip_lp_solver" not in o for o in seen_options)
    assert "highs_options" not in raw.info


def test_the_callers_option_wins(seen_options):
    inst = LIMITED[0]
    raw = solve_milp(inst, inst.root_index(), deadline=NEVER, shortcut=False, options={"mip_lp_solver": "simplex"})
    assert seen_options and all(o["mip_lp_solver"] == "simplex" for o in seen_options)
    assert raw.info["highs_options"] == {"mip_lp_solver": "simplex"}


def test_only_where_the_rows_are():
    """No robot may move: no placement rows, so no option either."""
    inst = paper_instance(6, 1, 0).with_limits(default_max_degree=3)
    red = reduce(inst, inst.root_index())
    assert not has_placement_rows(inst, red) and root_lp_options(inst, red) == {}


@pytest.mark.parametrize("limited", [True, False])
def test_the_heuristic_start_gets_more_time_with_degree_limits(monkeypatch, limited):
    """0.3 of the time left with degree limits (the kicks need it at n = 100), a tenth without."""
    shares: list[float] = []
    real = MilpRun.start_tree

    def spy(self, share):
        shares.append(share)
        return real(self, share)

    monkeypatch.setattr(MilpRun, "start_tree", spy)
    monkeypatch.setattr(subsets_scope, "MAX_OPEN", -1)  # the subset DP would prove it before any start
    inst = paper_instance(8, 3, 10)
    if limited:
        inst = inst.with_limits(default_max_degree=2)
    solve_milp(inst, inst.root_index(), deadline=Deadline.after(30.0), gomory_hu_cut=False)
    assert shares == [DEGREE_START_SHARE if limited else START_SHARE]
    assert DEGREE_START_SHARE > START_SHARE
