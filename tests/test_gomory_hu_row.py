"""The MILP policy skips the Gomory-Hu tree where the cascade's bound is already above it.

``models/exact_speed.md`` 4c: the Gomory-Hu value is at most the best star's
traffic, ``2 W - max_c S(c)``; a bound above that makes the row ``traffic >= GH`` and
the shortcut of a feasible Gomory-Hu tree useless, so the ``n - 1`` maximum flows are
not spent.  At small n the policy computes the tree first (it is cheap there); the
tests make it "not cheap", as at n >= 500, to reach the stage ``gomory_hu_row``.
"""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.bounds.gomory_hu import gomory_hu
from milp_topo.exact.milp import method as milp_method
from milp_topo.generators.patterns import make_instance


def _star_upper(inst) -> float:
    sym = inst.sym_flows
    return float(sym.sum() - sym.sum(axis=1).max())


@pytest.mark.parametrize("kind", ["uniform", "hotspot", "teams", "gravity", "mixed"])
@pytest.mark.parametrize("seed", range(4))
def test_the_gomory_hu_value_is_at_most_the_best_star(kind, seed):
    """The lemma, and that the formula is the best star's traffic (not half or twice it)."""
    inst = make_instance(kind, 9, seed=seed, hmax=None)
    gh = gomory_hu(inst).cost
    n = inst.n
    stars = []
    for c in range(n):
        dist = np.full((n, n), 2.0)
        dist[c, :] = dist[:, c] = 1.0
        np.fill_diagonal(dist, 0.0)
        stars.append(float((inst.flows * dist).sum()))
    assert min(stars) == pytest.approx(_star_upper(inst), rel=1e-12)
    assert gh <= _star_upper(inst) * (1 + 1e-12)


@pytest.fixture
def gomory_hu_not_cheap(monkeypatch):
    """The policy as at large n: the Gomory-Hu tree is not computed first."""
    monkeypatch.setattr(milp_method, "worth_computing_first", lambda instance, root: False)


CASES = [("hotspot", 10, 0, 3), ("hotspot", 12, 1, 3), ("hotspot", 14, 0, 2), ("teams", 12, 2, 3), ("teams", 14, 2, 3)]


@pytest.mark.parametrize(("kind", "n", "seed", "hmax"), CASES)
def test_the_row_is_skipped_when_the_bound_is_above_every_star(gomory_hu_not_cheap, kind, n, seed, hmax):
    inst = make_instance(kind, n, seed=seed, hmax=hmax)
    sol = solve(inst, method="milp")
    stages = sol.info["stage_seconds"]
    assert "highs" in stages, "the case must reach the model (a gap left by the cascade)"
    assert sol.info["bound_first"]["bound"] > _star_upper(inst)
    assert "gomory_hu_row" not in stages and "gomory_hu" not in stages
    alone = solve(inst, method="milp", shortcut=False)
    assert sol.status == alone.status == "optimal"
    assert sol.objective == pytest.approx(alone.objective, rel=1e-9)


def test_the_row_is_computed_when_the_bound_may_be_below_it(gomory_hu_not_cheap, monkeypatch):
    """The same case with the test answering "not above": the old stage runs, the same optimum."""
    inst = make_instance(*CASES[0][:1], CASES[0][1], seed=CASES[0][2], hmax=CASES[0][3])
    skipped = solve(inst, method="milp")
    monkeypatch.setattr(milp_method, "_bound_above_gomory_hu", lambda run: False)
    computed = solve(inst, method="milp")
    assert "gomory_hu_row" in computed.info["stage_seconds"]
    assert computed.objective == pytest.approx(skipped.objective, rel=1e-9)


def test_where_the_bound_is_below_the_best_star_the_row_is_still_computed(gomory_hu_not_cheap):
    """teams n = 10, seed 3, h_max 3: the cascade stops below the best star, so the flows may pay."""
    inst = make_instance("teams", 10, seed=3, hmax=3)
    sol = solve(inst, method="milp")
    assert sol.info["bound_first"]["bound"] <= _star_upper(inst)
    assert "gomory_hu_row" in sol.info["stage_seconds"]
    alone = solve(inst, method="milp", shortcut=False)
    assert sol.objective == pytest.approx(alone.objective, rel=1e-9)
