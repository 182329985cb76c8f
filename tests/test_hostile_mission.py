"""Missions under a time limit, with many phases, huge durations, and the one rule for policy options.

Issue 28 items 2 and 3 and the smaller mission items: ``--policy lookahead`` leaked
``TimeUp`` (from the MILP's prune) and overran its limit, most with many phases;
a ``duration`` of 1e308 on two phases was ``optimal`` with objective none, a
400-digit one an ``OverflowError``; ``--candidates`` was taken silently by the
policies that ignore it and ``--policy exact --method greedy`` accepted;
``remaining_energy`` counted the root's budget.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.cli.main import main
from milp_topo.core.contract.result import TimeUp
from milp_topo.errors import InstanceError, OptionError
from milp_topo.generators.patterns import make_instance
from milp_topo.mission.generate import make_mission
from milp_topo.mission.model import mission_from_dict
from milp_topo.mission.policies import run_mission
from milp_topo.registry import MethodSpec


def test_a_method_that_lets_time_up_out_still_gives_a_checked_tree(monkeypatch):
    def leaks(*args, **kwargs):
        raise TimeUp

    monkeypatch.setattr(MethodSpec, "load", lambda self: leaks)
    inst = make_instance("uniform", 6, seed=1, hmax=2)
    sol = solve(inst, time_limit=1.0)
    assert sol.has_tree and str(sol.termination) == "time_limit"
    assert sol.objective == pytest.approx(sol.initial_objective)


def test_lookahead_on_the_issues_mission_ends_within_its_limit():
    mission = mission_from_dict(make_mission("explore-converge-split", 60, seed=3, hmax=5))
    t = time.perf_counter()
    result = run_mission(mission, policy="lookahead", time_limit=8)
    assert time.perf_counter() - t < 8 + 4  # TimeUp at 2.5 s before the fix; the slack is a loaded machine's
    assert len(result.phases) == 3 and np.isfinite(result.total)


def _many(phases: int) -> dict:
    pairs = [(0, 3), (1, 3), (2, 0), (3, 1)]
    return {
        "nodes": [0, 1, 2, 3],
        "edges": [[0, 1], [1, 2], [2, 3]],
        "root": 0,
        "default_budget": 3,
        "phases": [
            {"name": f"p{t}", "flows": [{"source": pairs[t % 4][0], "target": pairs[t % 4][1], "rate": 1.0}]}
            for t in range(phases)
        ],
    }


@pytest.mark.parametrize("policy", ["myopic", "reserve", "lookahead", "rolling", "exact"])
def test_many_phases_end_within_the_limit(policy):
    mission = mission_from_dict(_many(300))
    t = time.perf_counter()
    result = run_mission(mission, policy=policy, time_limit=3)
    # the limit, with room for the final replay on a loaded machine (shared cores); before the
    # fix lookahead took 120 s here
    assert time.perf_counter() - t < 2 * 3 + 3
    assert len(result.phases) == 300  # every phase has a checked tree (out of time: it keeps its tree)


def test_lookahead_keeps_the_tree_where_a_sweep_cut_short_has_no_point(monkeypatch):
    """Under load a phase's sweep may end with no point at all (its share spent before the first
    tree): the phase keeps its tree instead of the mission ending there (CI: 17 of 300 phases)."""
    from milp_topo.mission import lookahead

    real = lookahead.candidates
    calls = []

    def sometimes_empty(runner, inst, deadline, k):
        calls.append(1)
        return [] if len(calls) % 5 == 3 else real(runner, inst, deadline, k)

    monkeypatch.setattr(lookahead, "candidates", sometimes_empty)
    result = run_mission(mission_from_dict(_many(40)), policy="lookahead", time_limit=30)
    assert len(result.phases) == 40 and all(p.feasible for p in result.phases)
    assert np.isfinite(result.total)


BASE = {"nodes": [0, 1, 2], "edges": [[0, 1], [1, 2]], "root": 0, "default_budget": 2}
FLOW = [{"source": 0, "target": 2, "rate": 1.0}]


@pytest.mark.parametrize(
    ("durations", "words"),
    [
        ([1e308, 1e308], r"past 1e\+300"),
        ([int("9" * 400), 1.0], "must be positive and finite"),
        ([1e300, 1e300], "past"),
    ],
)
def test_a_duration_that_overflows_is_refused_in_one_line(durations, words):
    doc = {**BASE, "phases": [{"name": f"p{t}", "duration": d, "flows": FLOW} for t, d in enumerate(durations)]}
    with pytest.raises(InstanceError, match=words) as info:
        mission_from_dict(doc)
    assert "\n" not in str(info.value) and "phases[0].duration" in str(info.value)


def test_the_largest_durations_that_fit_still_plan():
    doc = {**BASE, "phases": [{"name": f"p{t}", "duration": 1e290, "flows": FLOW} for t in range(2)]}
    result = run_mission(mission_from_dict(doc))
    assert np.isfinite(result.total) and str(result.status) == "optimal"


def test_a_nan_in_a_3d_side_file_reads_as_nan(tmp_path):
    m = np.zeros((2, 3, 3))
    m[1, 2, 2] = np.nan
    np.save(tmp_path / "all.npy", m)
    doc = {**BASE, "phases": [{"name": "a", "flow_matrix": "all.npy"}, {"name": "b", "flow_matrix": "all.npy"}]}
    with pytest.raises(InstanceError) as info:
        mission_from_dict(doc, source=str(tmp_path / "m.json"), base_dir=tmp_path)
    assert str(info.value).endswith("got nan") and "np.float64" not in str(info.value)


def test_an_empty_side_file_name_is_named_as_given():
    from milp_topo.core.instance.instance import Instance

    with pytest.raises(InstanceError, match="expected a .npy or .csv file name, got ''"):
        Instance.from_dict({**BASE, "flow_matrix": ""})


def test_remaining_energy_leaves_the_roots_budget_out():
    doc = {**BASE, "budgets": {"0": 7, "1": 2, "2": 2}, "phases": [{"name": "a", "flows": FLOW}]}
    doc["budgets"] = {0: 7, 1: 2, 2: 2}
    result = run_mission(mission_from_dict(json.loads(json.dumps(doc))))
    phase = result.phases[0]
    assert phase.remaining_energy() == sum(b for v, b in enumerate(phase.budgets_after) if v != 0)
    assert phase.to_dict()["remaining_energy"] == phase.remaining_energy()


@pytest.mark.parametrize(
    ("policy", "options", "option"),
    [
        ("myopic", {"candidates": 3}, "candidates"),
        ("reserve", {"candidates": 3}, "candidates"),
        ("exact", {"candidates": 3}, "candidates"),
        ("myopic", {"fraction": 0.5}, "fraction"),
        ("lookahead", {"fraction": 0.5}, "fraction"),
        ("exact", {"method": "greedy"}, "method"),
        ("exact", {"formulation": "anchor"}, "formulation"),
    ],
)
def test_one_rule_for_policy_options(policy, options, option):
    mission = mission_from_dict({**BASE, "phases": [{"flows": FLOW}]})
    with pytest.raises(OptionError, match=f"^{option}: applies to the"):
        run_mission(mission, policy=policy, **options)


def test_the_policy_option_rule_in_the_cli(tmp_path, capsys):
    path = tmp_path / "m.json"
    path.write_text(json.dumps({**BASE, "phases": [{"flows": FLOW}]}))
    assert main(["mission", str(path), "--policy", "exact", "--method", "greedy"]) == 2
    assert "method: applies to the myopic, reserve, lookahead and rolling policies" in capsys.readouterr().err
    assert main(["mission", str(path), "--policy", "myopic", "--candidates", "3"]) == 2
    assert "candidates: applies to the lookahead policy" in capsys.readouterr().err
    assert main(["mission", str(path), "--policy", "lookahead", "--candidates", "3"]) == 0
