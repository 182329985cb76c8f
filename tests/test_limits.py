"""PROBLEM.md section 9 end to end: team budget and degree limits across every exact method, the frontier."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from milp_topo import evaluate, solve
from milp_topo.cli.main import main
from milp_topo.core.contract.result import Status, Termination
from milp_topo.errors import InstanceError
from milp_topo.experiments.pareto import pareto_frontier
from milp_topo.generators.paper_instances import paper_instance

RTOL = 1e-9


def _limited(seed: int):
    """A small paper instance with a random team budget and random degree limits (some binding, some not)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 8))
    inst = paper_instance(n, seed, int(rng.choice([1, 3, 10])))
    team = None if rng.random() < 0.25 else int(rng.integers(0, 2 * n))
    degrees = [None if rng.random() < 0.4 else int(rng.integers(1, 4)) for _ in range(n)]
    return inst.with_limits(max_total_hops=team, max_degree=degrees)


@pytest.mark.parametrize("seed", range(40))
def test_brute_force_milp_and_bnb_agree_under_random_limits(seed):
    inst = _limited(seed)
    brute, milp, bnb = (solve(inst, method=m) for m in ("brute", "milp", "bnb"))
    assert {brute.status, milp.status, bnb.status} <= {Status.OPTIMAL, Status.INFEASIBLE}
    assert brute.status == milp.status == bnb.status
    if brute.status == Status.INFEASIBLE:
        assert milp.termination == bnb.termination == Termination.PROVEN and milp.reason and bnb.reason
        return
    assert milp.objective == pytest.approx(brute.objective, rel=RTOL)
    assert bnb.objective == pytest.approx(brute.objective, rel=RTOL)
    for sol in (brute, milp, bnb):
        ev = evaluate(inst, sol.evaluation.parent)
        assert ev.feasible and ev.total_hops == sol.total_hops
        if inst.max_total_hops is not None:
            assert sol.total_hops <= inst.max_total_hops


def test_the_sweep_is_not_vacuous():
    statuses = [solve(_limited(s), method="bnb").status for s in range(40)]
    assert statuses.count(Status.INFEASIBLE) >= 2 and statuses.count(Status.OPTIMAL) >= 20


def test_no_tree_within_the_limits_is_infeasible_for_every_method_and_exit_0(capsys, tmp_path):
    # A star whose centre may keep only 2 links, and nobody may move: no tree fits.
    from milp_topo import Instance

    inst = Instance.create([0, 1, 2, 3], [(0, 1), (0, 2), (0, 3)], flows={(1, 2): 1.0}, root=0, default_max_degree=2)
    for method in ("milp", "bnb", "brute", "greedy", "local", "paper-bnb"):
        sol = solve(inst, method=method)
        assert sol.status == Status.INFEASIBLE and not sol.has_tree and sol.reason, method
        if method in ("milp", "bnb", "brute"):
            assert sol.termination == Termination.PROVEN
    path = tmp_path / "star.json"
    inst.to_json(path)
    assert main(["solve", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "infeasible" and doc["termination"] == "proven" and doc["objective"] is None
    assert doc["reason"]


def test_limits_that_cannot_bind_give_todays_results():
    inst = paper_instance(8, 3, 3)
    free = solve(inst)
    loose = solve(inst.with_limits(default_max_degree=inst.n - 1, max_total_hops=None))
    assert loose.objective == free.objective and np.array_equal(loose.evaluation.parent, free.evaluation.parent)


def test_the_frontier_is_proven_non_increasing_and_matches_brute_force():
    inst = paper_instance(7, 11, 3)
    frontier = pareto_frontier(inst)
    assert frontier.proven and frontier.complete
    hops = [p.total_hops for p in frontier.points]
    objs = [p.objective for p in frontier.points]
    assert hops == sorted(hops) and hops[0] == 0
    assert all(a > b for a, b in zip(objs, objs[1:], strict=False))  # strictly: only Pareto-optimal steps
    assert objs[-1] == pytest.approx(solve(inst).objective, rel=RTOL)
    # T*(H) is the step function through these points, for every H (brute force as the judge).
    for h in range(hops[-1] + 1):
        expected = min(p.objective for p in frontier.points if p.total_hops <= h)
        assert solve(inst.with_limits(max_total_hops=h), method="brute").objective == pytest.approx(expected, rel=RTOL)


def test_pareto_command_table_json_csv_and_plot(capsys, tmp_path, paper_example_path):
    out_csv, png = tmp_path / "f.csv", tmp_path / "f.png"
    code = main(["pareto", str(paper_example_path), "--json", "-o", str(out_csv), "--plot", str(png)])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["proven"] and doc["complete"]
    pts = doc["points"]
    assert [(p["total_hops"], round(p["objective"], 6)) for p in pts] == [
        (0, 2.85),
        (3, 2.5),
        (4, 2.35),
        (5, 2.0),
        (6, 1.85),
    ]
    assert all(p["status"] == "optimal" and set(p["parent"]) == set("ABCDEF") for p in pts)
    rows = list(csv.DictReader(out_csv.open()))
    assert [int(r["total_hops"]) for r in rows] == [0, 3, 4, 5, 6]
    assert png.stat().st_size > 1000
    code = main(["pareto", str(paper_example_path), "--method", "greedy"])
    text = capsys.readouterr().out
    assert code == 0 and "total hops" in text and "greedy" in text


def test_pareto_refuses_to_overwrite_its_input(capsys, tmp_path, paper_example_path):
    copy = tmp_path / "x.json"
    copy.write_text(paper_example_path.read_text())
    assert main(["pareto", str(copy), "-o", str(copy)]) == 2
    assert "is an input file" in capsys.readouterr().err


def test_a_bare_integer_degree_limit_names_the_argument_to_use():
    inst = paper_instance(5, 0, 3)
    with pytest.raises(InstanceError, match="default_max_degree"):
        inst.with_limits(max_degree=2)


def test_the_frontier_stops_cleanly_when_the_limit_runs_out_between_two_reads(monkeypatch):
    """``expired()`` false and then ``remaining()`` 0.0 (the deadline passes between the two
    reads) once reached ``solve(time_limit=0.0)``, an OptionError out of a mission's lookahead."""
    from milp_topo.core.contract.result import Deadline

    monkeypatch.setattr(Deadline, "expired", lambda self: False)
    frontier = pareto_frontier(paper_instance(8, 0, 3), time_limit=1e-9)
    assert not frontier.complete and frontier.points == ()
