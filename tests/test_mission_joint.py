"""Issue 27: the joint mission MILP against the dynamic program, the mission bounds, rolling and lookahead.

The dynamic program (``dp``, ``mission/exact.py``) enumerates every tree and carries
the energy state; the joint MILP (``exact``, ``mission/joint.py``) is one HiGHS model
with movement rows between the phases.  They share no code beyond the instance and
the evaluator, so where both run they must agree on the optimum (two independent
proofs), and every bound must lie at or below it.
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


def _dp_optimum(m) -> float:
    """The dynamic program's proven optimum, in the user's unit."""
    r = run_mission(m, policy="dp")
    assert str(r.termination) == "proven" and str(r.status) == "optimal"
    return r.total


@pytest.mark.parametrize("seed", range(8))
def test_the_joint_milp_equals_the_dynamic_program(seed):
    """Random missions at n = 4-6, 2-4 phases, budgets U{0..3}, team caps and degree limits on half of them."""
    rng = np.random.default_rng(2700 + seed)
    n, phases = int(rng.integers(4, 7)), int(rng.integers(2, 5))
    m = mission_from_dict(random_doc(rng, n, phases, limits=seed % 2 == 1))
    exact = run_mission(m, policy="exact")
    dp = run_mission(m, policy="dp")
    assert str(dp.termination) == "proven"
    assert str(exact.status) == str(dp.status)
    if str(dp.status) == "infeasible":
        return
    assert str(exact.termination) == "proven" and str(exact.status) == "optimal"
    assert math.isclose(exact.total, dp.total, rel_tol=PROOF_RTOL), (exact.total, dp.total)
    check_sequence(m, exact)


def test_the_joint_milp_on_a_window_from_a_state_equals_the_enumeration():
    """A window that starts after phase 1 (the state a policy left): the joint MILP equals dp on the rest."""
    rng = np.random.default_rng(27)
    doc = random_doc(rng, 6, 3, hmax=3)
    m = mission_from_dict(doc)
    first = run_mission(m, policy="myopic").phases[0]
    w = Window.of_state(m, 1, 3, first.evaluation.parent, first.budgets_after, first.hops)
    got = solve_window(w, deadline=Deadline.after(60), settings=MilpSettings())
    assert got.proven and got.trees is not None
    # the same rest as a mission of its own: the tree and the budgets the first phase left
    nodes = doc["nodes"]
    rest = dict(doc, phases=doc["phases"][1:])
    rest["edges"] = [[nodes[int(p)], nodes[v]] for v, p in enumerate(first.evaluation.parent) if p >= 0]
    rest["budgets"] = {str(nodes[v]): b for v, b in enumerate(first.budgets_after)}
    r = mission_from_dict(rest)
    assert math.isclose(got.objective * m.flow_scale, _dp_optimum(r), rel_tol=1e-9)
    assert math.isclose(sequence_cost(w, got.trees), got.objective, rel_tol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_no_bound_is_above_the_optimum(seed):
    """The phase bound, the window bound and lookahead's rest bound, against dp's optimum."""
    rng = np.random.default_rng(2750 + seed)
    m = mission_from_dict(random_doc(rng, int(rng.integers(4, 7)), 3, hmax=2, limits=seed % 3 == 2))
    dp = run_mission(m, policy="dp")
    assert str(dp.termination) == "proven"
    if str(dp.status) == "infeasible":
        pytest.skip("no sequence")
    opt = dp.total
    one = run_mission(m, policy="myopic")
    two = run_mission(m, policy="myopic", bound_window=2)
    three = run_mission(m, policy="myopic", bound_window=3)
    for r in (one, two, three):
        assert r.lower_bound <= opt * (1 + PROOF_RTOL), (r.info["bound_window"], r.lower_bound, opt)
    assert one.lower_bound <= two.lower_bound * (1 + PROOF_RTOL)
    assert math.isclose(three.lower_bound, opt, rel_tol=1e-6)  # one run of every phase is the mission itself


def test_the_phase_bound_is_stronger_than_gomory_hu_after_phase_one():
    """With small budgets the later phases' bound from Gi is above the Gomory-Hu value (the old bound)."""
    m = mission_from_dict(make_mission("explore-converge-split", 6, seed=1, hmax=1))
    r = run_mission(m, policy="myopic")
    parts = r.info["bound_parts"]
    assert any("phase alone" in p["source"] for p in parts[1:])
    assert r.lower_bound <= _dp_optimum(m) * (1 + PROOF_RTOL)


@pytest.mark.parametrize("seed", range(4))
def test_rolling_with_every_phase_in_its_window_is_exact(seed):
    rng = np.random.default_rng(2770 + seed)
    m = mission_from_dict(random_doc(rng, 5, 3, hmax=2))
    opt = _dp_optimum(m)
    whole = run_mission(m, policy="rolling", window=3)
    assert math.isclose(whole.total, opt, rel_tol=1e-9)
    short = run_mission(m, policy="rolling", window=2)
    check_sequence(m, short)
    assert short.total >= opt * (1 - PROOF_RTOL)


def test_the_exact_method_past_the_enumeration():
    """n = 10, 3 phases: the joint MILP proves what dp cannot enumerate; the bound meets the total."""
    m = mission_from_dict(make_mission("shifting-hotspot", 10, seed=3, hmax=3, phases=3))
    r = run_mission(m, policy="exact", time_limit=120)
    assert str(r.status) == "optimal" and str(r.termination) == "proven"
    check_sequence(m, r)
    for policy in ("myopic", "lookahead", "rolling"):
        other = run_mission(m, policy=policy)
        assert other.total >= r.total * (1 - PROOF_RTOL), policy
    with pytest.raises(OptionError, match="n <= 7"):
        run_mission(m, policy="dp")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "myopic", "--window", "2"], "window: applies to the rolling and lookahead policies"),
        (["--policy", "rolling", "--window", "0"], "--window"),
        (["--policy", "exact", "--bound-window", "2"], "bound_window: applies to the"),
        (["--policy", "dp", "--method", "milp"], "method: applies to the"),
    ],
)
def test_the_new_options_are_checked_at_the_door(tmp_path, capsys, argv, message):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(make_mission("explore-converge-split", 5, seed=0, hmax=2)))
    try:
        status = main(["mission", str(path), *argv])
    except SystemExit as exc:  # argparse's own check of the value's type
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_rolling_and_exact_in_the_cli(tmp_path, capsys):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(make_mission("explore-converge-split", 6, seed=2, hmax=2)))
    got = {}
    for policy in ("rolling", "exact", "dp"):
        assert main(["mission", str(path), "--policy", policy, "--json"]) == 0
        got[policy] = json.loads(capsys.readouterr().out)
    assert got["exact"]["status"] == got["dp"]["status"] == "optimal"
    assert math.isclose(got["exact"]["objective"], got["dp"]["objective"], rel_tol=1e-9)
    assert got["rolling"]["objective"] >= got["dp"]["objective"] * (1 - 1e-9)
