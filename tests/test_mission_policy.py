"""Issue 27 item 3: rolling with a terminal value, and lookahead scored by roll-outs of rolling.

Every plan is re-checked phase by phase from scratch (``check_sequence``: the one
evaluator on instances built anew, the simulator, the energy carried over), its
total recomputed, and compared with the dynamic program's proven optimum (``dp``),
below which no heuristic may be and above which no bound may lie.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from milp_topo.cli.main import main
from milp_topo.core.contract.result import Deadline
from milp_topo.core.tolerances import PROOF_RTOL
from milp_topo.errors import OptionError
from milp_topo.exact.milp.settings import MilpSettings
from milp_topo.mission import mission_from_dict, run_mission
from milp_topo.mission.generate import make_mission
from milp_topo.mission.joint import sequence_cost, solve_window
from milp_topo.mission.window import Window

from .test_mission import check_sequence, random_doc


def _dp(m):
    r = run_mission(m, policy="dp")
    assert str(r.termination) == "proven"
    return r


@pytest.mark.parametrize("seed", range(4))
def test_the_new_policies_are_feasible_and_never_below_the_optimum(seed):
    """n = 5-6, 3-4 phases, budgets U{0..2}, team caps and degree limits on half: plans re-checked, bounds valid."""
    rng = np.random.default_rng(2790 + seed)
    n, phases = int(rng.integers(5, 7)), int(rng.integers(3, 5))
    m = mission_from_dict(random_doc(rng, n, phases, hmax=2, limits=seed % 2 == 1))
    dp = _dp(m)
    runs = {
        "rolling-1": run_mission(m, policy="rolling", window=1),
        "rolling-2": run_mission(m, policy="rolling", window=2),
        "lookahead-rolling": run_mission(m, policy="lookahead", score="rolling", candidates=3),
    }
    for name, r in runs.items():
        if str(dp.status) == "infeasible":
            assert str(r.status) == "infeasible", name
            continue
        check_sequence(m, r)  # feasible phase by phase, energy never exceeded, the total recomputed
        assert r.total >= dp.total * (1 - PROOF_RTOL), (name, r.total, dp.total)
        assert r.lower_bound <= dp.total * (1 + PROOF_RTOL), (name, r.lower_bound, dp.total)
        assert r.info["terminal"] == "bound"


def test_the_terminal_value_keeps_energy_for_a_later_hotspot():
    """Shifting hotspots, n = 6, 4 phases: a window of 2 alone spends what phase 4 needs; with the tail it does not."""
    m = mission_from_dict(make_mission("shifting-hotspot", 6, seed=0, hmax=4, phases=4))
    opt = _dp(m).total
    without = run_mission(m, policy="rolling", window=2, terminal="none")
    with_tail = run_mission(m, policy="rolling", window=2)
    check_sequence(m, with_tail)
    assert not with_tail.info["first_window_exact"]  # two tail copies: a relaxation, not the exact method
    assert without.total > opt * 1.05
    assert math.isclose(with_tail.total, opt, rel_tol=1e-9)


def test_a_window_with_tail_copies_is_a_relaxation():
    """The first window's model (a chain of 1, every later phase from its tree) is at most the optimum."""
    rng = np.random.default_rng(2799)
    for _ in range(4):
        m = mission_from_dict(random_doc(rng, 5, 4, hmax=2))
        dp = _dp(m)
        if str(dp.status) == "infeasible":
            continue
        w = Window.of_state(m, 0, 4, None, None, 0)
        got = solve_window(w, deadline=Deadline.after(60), settings=MilpSettings(), chain=1)
        assert got.proven and got.trees is not None
        assert got.objective * m.flow_scale <= dp.total * (1 + PROOF_RTOL)
        assert math.isclose(sequence_cost(w, got.trees, 1), got.objective, rel_tol=1e-9)
        # its trees are no sequence in general, but the optimum's is a feasible point of the model
        assert sequence_cost(w, [p.evaluation.parent for p in dp.phases], 1) is not None


def test_each_tail_copy_may_spend_what_the_window_leaves():
    """A path 0-1-2, robot 2 with 1 hop: phase 2 wants it under the root, phase 3 back under 1.

    Each tail copy reaches its tree from the chain's last tree with that hop, so the
    relaxation has both (11); no sequence has (the way back is a second hop: 16).
    """
    doc = {
        "nodes": [0, 1, 2],
        "edges": [[0, 1], [1, 2]],
        "root": 0,
        "budgets": {"0": 0, "1": 0, "2": 1},
        "phases": [{"flows": [{"source": 0, "target": t, "rate": 5.0 if t == 2 else 1.0}]} for t in (1, 2)]
        + [{"flows": [{"source": 1, "target": 2, "rate": 5.0}]}],
    }
    m = mission_from_dict(doc)
    w = Window.of_state(m, 0, 3, None, None, 0)
    got = solve_window(w, deadline=Deadline.after(60), settings=MilpSettings(), chain=1)
    assert got.proven and [t.tolist() for t in got.trees] == [[-1, 0, 1], [-1, 0, 0], [-1, 0, 1]]
    assert math.isclose(got.objective * m.flow_scale, 11.0, rel_tol=1e-9)
    assert math.isclose(sequence_cost(w, got.trees, 1), got.objective, rel_tol=1e-12)
    assert sequence_cost(w, got.trees) is None  # as a sequence it breaks robot 2's energy
    assert math.isclose(_dp(m).total, 16.0, rel_tol=1e-9)


def test_a_later_phases_own_team_budget_binds_only_the_first_tail():
    """Phases 2 and 3 may move one hop each: 0-1-2 to the star (robot 2 up), then to 0-2-1 (robot 1 down).

    From the first tree the last tree is two hops away, so a tail copy of phase 3 held
    to its own budget of 1 would miss it: the model would lie above the optimum (16).
    """
    doc = {
        "nodes": [0, 1, 2],
        "edges": [[0, 1], [1, 2]],
        "root": 0,
        "budgets": {"0": 0, "1": 1, "2": 1},
        "phases": [
            {"flows": [{"source": 0, "target": 1, "rate": 1.0}], "max_total_hops": 0},
            {"flows": [{"source": 0, "target": 2, "rate": 5.0}], "max_total_hops": 1},
            {
                "flows": [{"source": 0, "target": 2, "rate": 5.0}, {"source": 1, "target": 2, "rate": 5.0}],
                "max_total_hops": 1,
            },
        ],
    }
    m = mission_from_dict(doc)
    opt = _dp(m).total
    assert math.isclose(opt, 16.0, rel_tol=1e-9)
    got = solve_window(Window.of_state(m, 0, 3, None, None, 0), deadline=Deadline.after(60), chain=1)
    assert got.proven and got.objective * m.flow_scale <= opt * (1 + PROOF_RTOL)
    r = run_mission(m, policy="rolling", window=1)
    assert r.lower_bound <= opt * (1 + PROOF_RTOL) and math.isclose(r.total, opt, rel_tol=1e-9)


def test_a_first_window_that_covers_the_mission_says_it_is_exact():
    """3 phases, a window of 2 and one tail copy: that model is the exact method, and the output says so."""
    m = mission_from_dict(make_mission("explore-converge-split", 6, seed=2, hmax=4))
    r = run_mission(m, policy="rolling", window=2)
    assert r.info["first_window_exact"] is True
    assert math.isclose(r.total, _dp(m).total, rel_tol=1e-9)
    assert run_mission(m, policy="rolling", window=1).info["first_window_exact"] is False
    la = run_mission(m, policy="lookahead", score="rolling", candidates=2)
    assert la.info["window"] == 1 and la.info["first_window_exact"] is False


@pytest.mark.parametrize(
    ("kind", "seed"), [("shifting-hotspot", 0), ("shifting-hotspot", 2), ("explore-converge-split", 1)]
)
def test_the_roll_out_is_never_worse_than_its_base_policy(kind, seed):
    """The fortified roll-out keeps the best whole plan found, so it is at most rolling's with the same window.

    With one candidate (the phase's cheapest tree) the base policy's own plan is what
    keeps it there.
    """
    m = mission_from_dict(make_mission(kind, 5, seed=seed, hmax=3, phases=4 if kind == "shifting-hotspot" else 3))
    base = run_mission(m, policy="rolling", window=1)
    for k in (1, 3):
        la = run_mission(m, policy="lookahead", score="rolling", window=1, candidates=k)
        check_sequence(m, la)
        assert la.total <= base.total * (1 + 1e-9), (k, la.total, base.total)
        assert la.info["rollouts"] >= len(m.phases) and la.info["score"] == "rolling"


def test_the_roll_out_finds_the_hotspot_plan_the_others_miss():
    """Shifting hotspots, n = 6, seed 2: every other heuristic is 15% above the optimum; the roll-out meets it."""
    m = mission_from_dict(make_mission("shifting-hotspot", 6, seed=2, hmax=4, phases=4))
    opt = _dp(m).total
    r = run_mission(m, policy="lookahead", score="rolling", candidates=4)
    assert not r.info["first_window_exact"]
    assert r.total <= opt * (1 + 0.01), (r.total, opt)
    assert run_mission(m, policy="rolling", window=1).total > opt * 1.05


@pytest.mark.parametrize("factor", [1e-9, 1e9])
def test_the_new_policies_do_not_depend_on_the_unit(factor):
    rng = np.random.default_rng(11)
    doc = random_doc(rng, 5, 3, hmax=2)
    scaled = json.loads(json.dumps(doc))
    for p in scaled["phases"]:
        p["flow_matrix"] = (np.array(p["flow_matrix"]) * factor).tolist()
    m, s = mission_from_dict(doc), mission_from_dict(scaled)
    for options in ({"policy": "rolling", "window": 1}, {"policy": "lookahead", "score": "rolling", "candidates": 2}):
        a, b = run_mission(m, **options), run_mission(s, **options)
        assert [p.evaluation.parent.tolist() for p in a.phases] == [p.evaluation.parent.tolist() for p in b.phases]
        assert math.isclose(b.total, a.total * factor, rel_tol=1e-9)
        assert math.isclose(b.lower_bound, a.lower_bound * factor, rel_tol=1e-9)


def test_bad_values_are_refused_by_the_api():
    m = mission_from_dict(make_mission("explore-converge-split", 4, seed=0, hmax=1))
    with pytest.raises(OptionError, match="terminal: expected one of bound, none"):
        run_mission(m, policy="rolling", terminal="tail")
    with pytest.raises(OptionError, match="score: expected one of bound, rolling"):
        run_mission(m, policy="lookahead", score="rollout")
    with pytest.raises(OptionError, match="score: applies to the lookahead policy"):
        run_mission(m, policy="rolling", score="rolling")
    with pytest.raises(OptionError, match="window: applies to lookahead only with score 'rolling'"):
        run_mission(m, policy="lookahead", window=2)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "rolling", "--terminal", "tail"], "terminal: expected one of bound, none, got 'tail'"),
        (["--policy", "lookahead", "--score", "x"], "score: expected one of bound, rolling, got 'x'"),
        (["--policy", "myopic", "--terminal", "bound"], "terminal: applies to the rolling and lookahead policies"),
        (["--policy", "exact", "--score", "rolling"], "score: applies to the lookahead policy"),
        (["--policy", "lookahead", "--terminal", "none"], "terminal: applies to lookahead only with score"),
    ],
)
def test_the_cli_options_are_checked_at_the_door(tmp_path, capsys, argv, message):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(make_mission("explore-converge-split", 5, seed=0, hmax=2)))
    status = main(["mission", str(path), *argv])
    assert status == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_the_cli_runs_the_new_options_and_documents_them(tmp_path, capsys):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(make_mission("shifting-hotspot", 5, seed=1, hmax=2, phases=3)))
    with pytest.raises(SystemExit) as exc:
        main(["mission", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "--terminal" in text and "--score" in text and "roll-out" in text
    got = {}
    for name, argv in {
        "none": ["--policy", "rolling", "--terminal", "none"],
        "bound": ["--policy", "rolling", "--terminal", "bound", "--window", "1"],
        "roll": ["--policy", "lookahead", "--score", "rolling", "--candidates", "2"],
        "dp": ["--policy", "dp"],
    }.items():
        assert main(["mission", str(path), *argv, "--json"]) == 0
        got[name] = json.loads(capsys.readouterr().out)
    for name in ("none", "bound", "roll"):
        assert got[name]["objective"] >= got["dp"]["objective"] * (1 - 1e-9), name
        assert got[name]["lower_bound"] <= got["dp"]["objective"] * (1 + 1e-9), name
    assert "first_window_exact" in json.dumps(got["bound"])
    # the human report says when the first window was the exact method (3 phases, a window of 2)
    assert main(["mission", str(path), "--policy", "rolling"]) == 0
    assert "the exact method here" in capsys.readouterr().out
    assert main(["mission", str(path), "--policy", "rolling", "--window", "1"]) == 0
    assert "the exact method here" not in capsys.readouterr().out


def test_the_roll_out_keeps_to_the_time_limit():
    """n = 40, 3 phases, 4 s: every roll-out inside its phase's share; a feasible plan, cut short and said so."""
    import time

    from milp_topo.dispatch import FINAL_GRACE

    m = mission_from_dict(make_mission("shifting-hotspot", 40, seed=1, hmax=3, phases=3))
    limit = 4.0
    t0 = time.perf_counter()
    r = run_mission(m, policy="lookahead", score="rolling", candidates=3, time_limit=limit)
    wall = time.perf_counter() - t0
    assert wall < limit + FINAL_GRACE, wall
    check_sequence(m, r)
    assert str(r.termination) == "time_limit" and str(r.status) in ("feasible", "optimal")
