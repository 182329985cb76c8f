"""The frontier sweep: the same points as one solve per budget, honest statuses, one bound cascade."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.cli.main import main
from milp_topo.core.bounds import cascade
from milp_topo.experiments.pareto import pareto_frontier
from milp_topo.generators.paper_instances import paper_instance

RTOL = 1e-9


def _per_point_sweep(inst, method, **options):
    """The epsilon-constraint sweep written out: one plain ``solve`` per budget, its own bound each time."""
    points, budget = [], inst.max_total_hops
    while True:
        sol = solve(inst.with_limits(max_total_hops=budget), method=method, **options)
        if not sol.has_tree:
            break
        points.append((int(sol.total_hops), sol.objective, sol))
        if sol.total_hops == 0:
            break
        budget = int(sol.total_hops) - 1
    out = []
    for hops, obj, sol in sorted(points, key=lambda p: (p[0], p[1])):
        if not out or obj < out[-1][1] * (1 - 1e-12):
            out.append((hops, obj, sol))
    return out


def _instance(seed: int, n: int):
    rng = np.random.default_rng(seed)
    inst = paper_instance(n, seed, int(rng.choice([2, 3, 10])))
    if seed % 3 == 1:  # degree limits too: the sweep's points must meet them as well
        inst = inst.with_limits(default_max_degree=3)
    return inst


CASES = [
    *((seed, n, method) for seed, n in ((0, 6), (1, 8), (2, 10), (3, 12)) for method in ("greedy", "local")),
    *((seed, n, "paper-bnb") for seed, n in ((0, 6), (1, 7), (4, 7))),  # exponential: small n only
]


@pytest.mark.parametrize(("seed", "n", "method"), CASES)
def test_the_sweep_gives_the_per_point_frontier(seed, n, method):
    inst = _instance(seed, n)
    options = {"seed": 0} if method == "local" else {}
    frontier = pareto_frontier(inst, method=method, **options)
    expected = _per_point_sweep(inst, method, **options)
    assert frontier.complete
    got = [(p.total_hops, p.objective) for p in frontier.points]
    assert [h for h, _ in got] == [h for h, _, _ in expected]
    assert [o for _, o in got] == pytest.approx([o for _, o, _ in expected], rel=RTOL)
    for p, (_, _, sol) in zip(frontier.points, expected, strict=True):
        assert np.array_equal(p.solution.evaluation.parent, sol.evaluation.parent)
        # every point is the evaluator's: feasible at its own budget, its hops and cost
        assert p.solution.evaluation.feasible and p.total_hops <= (p.budget if p.budget is not None else math.inf)


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("method", ["greedy", "local"])
def test_every_reported_bound_is_below_the_optimum_and_optimal_only_when_proven(seed, method):
    """Brute force as the judge (n <= 7): the reused bound never passes T* at the point's budget."""
    rng = np.random.default_rng(100 + seed)
    inst = paper_instance(int(rng.integers(5, 8)), seed, int(rng.choice([1, 3])))
    frontier = pareto_frontier(inst, method=method, seed=0)
    assert frontier.points
    for p in frontier.points:
        exact = solve(inst.with_limits(max_total_hops=p.budget), method="brute").objective
        assert p.lower_bound <= exact * (1 + RTOL)
        if p.status == "optimal":
            assert p.objective == pytest.approx(exact, rel=RTOL)
        else:
            assert p.status == "feasible" and p.gap > 0
    # proven: every budget solved was proven (dominated points too, which are not listed)
    assert not frontier.proven or all(p.status == "optimal" for p in frontier.points)


def test_a_heuristic_sweep_runs_the_bound_cascade_once(monkeypatch):
    """The timed stages (budget-aware, split, ...) run for the first point only; later points reuse its bound.

    Before, every point ran the whole cascade at its own budget (1.7 s a point at n = 200).
    """
    calls = []
    real = cascade._walk

    def counting(instance, root, deadline, stages, best, **kw):
        if any(s.cost == "timed" for s in stages):
            calls.append(instance.max_total_hops)
        return real(instance, root, deadline, stages, best, **kw)

    monkeypatch.setattr(cascade, "_walk", counting)
    inst = paper_instance(10, 4, 3)
    frontier = pareto_frontier(inst, method="greedy")
    assert frontier.solves >= 3
    first = frontier.solves - 1  # points are sorted by hops: the unlimited point has the most
    assert all(b == inst.max_total_hops for b in calls), calls  # only at the first point's budget
    later = [p for p in frontier.points if p.budget != inst.max_total_hops]
    assert later and first >= 1
    assert all(p.solution.info["bound_source"] in ("sweep", "distance", "max_spanning_tree") for p in later)


def test_an_exact_sweep_keeps_its_own_proofs():
    frontier = pareto_frontier(paper_instance(7, 11, 3), method="bnb")
    assert frontier.proven and all(p.status == "optimal" and p.gap == 0 for p in frontier.points)


def test_the_points_carry_their_bound_and_gap_in_json_and_csv(capsys, tmp_path, paper_example_path):
    out = tmp_path / "f.csv"
    assert main(["pareto", str(paper_example_path), "--method", "greedy", "--json", "-o", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert all(set(p) >= {"lower_bound", "gap", "status"} for p in doc["points"])
    zero = doc["points"][0]
    assert zero["total_hops"] == 0 and zero["status"] == "optimal" and zero["gap"] == 0  # T*(0) = T(Gi), cheaply
    assert any(p["status"] == "feasible" and p["gap"] > 0 for p in doc["points"])
    header = out.read_text().splitlines()[0]
    assert header == "method,total_hops,objective,status,lower_bound,gap,team_budget"
    assert main(["pareto", str(paper_example_path), "--method", "greedy"]) == 0
    text = capsys.readouterr().out
    assert "gap" in text and "%" in text


def test_a_time_limit_stops_the_heuristic_sweep_with_checked_points():
    from milp_topo.generators.patterns import make_instance

    inst = make_instance("uniform", 16, hmax=10, seed=0)  # 27 greedy solves to budget 0, 1-8 s in all
    limit = 0.3
    stopped = pareto_frontier(inst, method="greedy", time_limit=limit)
    assert not stopped.complete and not stopped.proven and stopped.solves >= 1
    assert min(p.total_hops for p in stopped.points) > 0  # it did not reach budget 0
    assert stopped.seconds <= limit + 2.0  # the final check's grace (dispatch.FINAL_GRACE)
    for p in stopped.points:
        assert p.solution.evaluation.feasible
        assert p.budget is None or p.total_hops <= p.budget


@pytest.mark.parametrize("seed", range(2))
def test_the_greedy_sweep_resumes_its_steps_and_gives_the_per_point_points(seed, monkeypatch):
    """Larger n, where the greedy runs into the team budget: the sweep's points resume the last budget's steps.

    Every point (tree, traffic to the bit, status, the greedy's work counts) is the
    one a plain ``solve`` at its budget gives (a fresh greedy, no trace).
    """
    from milp_topo.heuristics.paper.greedy_trace import GreedyTrace

    resumed = []
    real = GreedyTrace.resume

    def counting(self, instance, steps, budget):
        state = real(self, instance, steps, budget)
        resumed.append(steps)
        return state

    monkeypatch.setattr(GreedyTrace, "resume", counting)
    inst = paper_instance(24 + 6 * seed, seed, 10)
    frontier = pareto_frontier(inst, method="greedy")
    monkeypatch.setattr(GreedyTrace, "resume", real)
    expected = _per_point_sweep(inst, "greedy")
    assert frontier.complete and len(frontier.points) >= 3
    assert [(p.total_hops, p.objective) for p in frontier.points] == [(h, o) for h, o, _ in expected]
    for p, (_, _, sol) in zip(frontier.points, expected, strict=True):
        assert np.array_equal(p.solution.evaluation.parent, sol.evaluation.parent)
        assert p.solution.info["greedy"] == sol.info["greedy"]
    assert len(resumed) == frontier.solves - 1 and any(s > 0 for s in resumed)


def test_a_solve_stopped_without_a_tree_leaves_the_sweep_incomplete(monkeypatch):
    """A point the time limit stopped before any tree is no proof that no tree exists at that budget."""
    from milp_topo.core.contract.result import RawResult, Status, Termination
    from milp_topo.core.contract.solution import finalize
    from milp_topo.experiments import pareto

    inst = paper_instance(7, 0, 3)
    real = pareto.solve
    calls = []

    def stopped_at_the_second_point(point, **kwargs):
        sol = real(point, **kwargs)
        calls.append(sol)
        if len(calls) < 2:
            return sol
        # what a time-limited exact solve returns when it found no tree in time
        raw = RawResult(None, Termination.TIME_LIMIT, reason="the time limit ran out before any tree was found")
        stopped = finalize(point, raw, method="local", root=point.root_index())
        assert not stopped.has_tree and stopped.status == Status.INFEASIBLE
        return stopped

    monkeypatch.setattr(pareto, "solve", stopped_at_the_second_point)
    front = pareto_frontier(inst, method="local")
    assert len(calls) == 2 and not front.complete and not front.proven
    # a proven "no tree" still ends the sweep complete
    monkeypatch.setattr(pareto, "solve", real)
    assert pareto_frontier(inst, method="local").complete
