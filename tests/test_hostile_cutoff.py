"""A caller's ``--cutoff`` below every tree is a proof that none is that cheap, never an internal error.

Issue 28 item 4: on ``generate --traffic hotspot --nodes 30 --hmax 5 --seed 1``
(optimum 2.87594, bound 2.86695) a cutoff between the bound and the optimum
pruned every placement, left HiGHS an empty model and ended in ``SolverBug``.
"""

from __future__ import annotations

import json

import pytest

from milp_topo import solve
from milp_topo.cli.main import main
from milp_topo.generators.patterns import make_instance

OPTIMUM = 2.875933538195211


@pytest.fixture(scope="module")
def hotspot30():
    return make_instance("hotspot", 30, seed=1, hmax=5)


@pytest.mark.parametrize("formulation", ["anchor", "ancestor"])
@pytest.mark.parametrize("cutoff", [2.868, 2.87])
def test_cutoff_below_the_optimum_is_proven_cut_off(hotspot30, cutoff, formulation):
    sol = solve(hotspot30, cutoff=cutoff, formulation=formulation)
    assert sol.info.get("cut_off") is True
    assert sol.has_tree and sol.objective >= OPTIMUM * (1 - 1e-9)  # the best tree known, never below the optimum
    assert sol.lower_bound >= cutoff * (1 - 1e-12)  # what the cutoff proved
    assert str(sol.status) == "feasible" and str(sol.termination) == "completed"


def test_cutoff_below_the_optimum_in_the_cli(hotspot30, tmp_path, capsys):
    path = tmp_path / "h30.json"
    path.write_text(json.dumps(hotspot30.to_dict()))
    assert main(["solve", str(path), "--cutoff", "2.87", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cut_off"] is True and out["lower_bound"] >= 2.87 * (1 - 1e-12)
    assert main(["solve", str(path), "--cutoff", "2.87"]) == 0
    assert "no tree cheaper than the cutoff 2.87 (proven)" in capsys.readouterr().out


def test_cutoff_above_the_optimum_still_finds_it(hotspot30):
    sol = solve(hotspot30, cutoff=2.9)
    assert str(sol.status) == "optimal" and sol.objective == pytest.approx(OPTIMUM, rel=1e-9)
