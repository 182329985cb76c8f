"""Missions (issue 20): the reader, the replay, the policies, the bound, the CLI and the generators."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest

import milp_topo as mt
from milp_topo.cli.main import main
from milp_topo.core.tolerances import PROOF_RTOL
from milp_topo.dispatch import FINAL_GRACE
from milp_topo.errors import InstanceError, OptionError
from milp_topo.mission import POLICIES, mission_from_dict, read_mission, replay, run_mission
from milp_topo.mission.exact import solve_exact
from milp_topo.mission.generate import make_mission
from milp_topo.mission.policies import SOLVING_POLICIES
from milp_topo.mission.window import Window


def random_doc(
    rng: np.random.Generator, n: int, phases: int, *, hmax: int = 3, limits: bool = False, unlimited: float = 0.1
) -> dict:
    """A random mission document: random tree and root, budgets U{0..hmax} (some unlimited), sparse flows."""
    order = rng.permutation(n).tolist()
    edges = [[order[int(rng.integers(k))], order[k]] for k in range(1, n)]
    budgets = {str(v): (None if rng.random() < unlimited else int(rng.integers(0, hmax + 1))) for v in range(n)}
    out = []
    for t in range(phases):
        f = rng.random((n, n)) * (rng.random((n, n)) < 0.6)
        np.fill_diagonal(f, 0.0)
        phase = {"name": f"p{t}", "duration": float(rng.uniform(0.5, 3.0)), "flow_matrix": f.tolist()}
        if limits and rng.random() < 0.3:
            phase["max_total_hops"] = int(rng.integers(0, 4))
        if limits and rng.random() < 0.2:
            phase["default_max_degree"] = 3
        out.append(phase)
    doc = {"name": "random", "nodes": list(range(n)), "edges": edges, "root": int(rng.integers(n))}
    doc.update({"budgets": budgets, "phases": out})
    if limits and rng.random() < 0.3:
        doc["max_total_hops"] = int(rng.integers(1, 6))
    return doc


def check_sequence(mission, result) -> None:
    """Independent re-check: instances built from scratch, the one evaluator, the simulator, budgets carried."""
    base = mission.base
    root = base.root
    parent_edges = [(base.nodes[u], base.nodes[v]) for u, v in base.edges]
    budgets = list(base.budgets)
    spent = 0
    assert len(result.phases) == len(mission.phases)
    for t, (phase, got) in enumerate(zip(mission.phases, result.phases, strict=True)):
        team = [c for c in (phase.max_total_hops,) if c is not None]
        if base.max_total_hops is not None:
            team.append(base.max_total_hops - spent)
        inst = mt.Instance.create(
            list(base.nodes),
            parent_edges,
            flows=phase.flows,
            budgets=budgets,
            root=root,
            max_total_hops=min(team) if team else None,
            max_degree=list(phase.max_degree),
        )
        tree = got.evaluation.parent_ids()
        ev = mt.evaluate(inst, tree)
        assert ev.feasible, (t, ev.violations)
        assert math.isclose(ev.cost, got.traffic, rel_tol=1e-9, abs_tol=1e-300)
        plan = mt.build_plan(ev)
        states = mt.simulate(ev, plan.rounds)
        final = {frozenset(e) for e in states[-1]}
        assert final == {frozenset((inst.nodes[int(p)], inst.nodes[v])) for v, p in enumerate(ev.parent) if p >= 0}
        budgets = [None if b is None else b - int(ev.movement[v]) for v, b in enumerate(budgets)]
        assert all(b is None or b >= 0 for b in budgets)
        assert tuple(budgets) == got.budgets_after
        spent += ev.total_hops
        parent_edges = [(inst.nodes[int(p)], inst.nodes[v]) for v, p in enumerate(ev.parent) if p >= 0]
    assert math.isclose(result.total, sum(p.duration * p.traffic for p in result.phases), rel_tol=1e-12)
    assert result.lower_bound <= result.total * (1 + 1e-9)


# ----------------------------------------------------------------------------- the reader
BASE = {"nodes": ["a", "b", "c"], "edges": [["a", "b"], ["b", "c"]], "root": "a", "default_budget": 2}
FLOW = [{"source": "a", "target": "c", "rate": 1.0}]


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"phases": None}, r"phases: expected a non-empty list of phases"),
        ({"phases": []}, r"phases: expected a non-empty list"),
        ({"phases": [3]}, r"phases\[0\]: expected an object"),
        ({"phases": [{"flows": FLOW, "speed": 1}]}, r"phases\[0\]\.speed: unknown key"),
        ({"phases": [{"flows": FLOW, "duration": -1}]}, r"phases\[0\]\.duration: must be positive and finite, got -1"),
        ({"phases": [{"flows": FLOW, "duration": "2"}]}, r"phases\[0\]\.duration: expected a positive number"),
        ({"phases": [{"flows": FLOW, "duration": True}]}, r"phases\[0\]\.duration: expected a positive number"),
        ({"phases": [{}]}, r"phases\[0\]\.flows: missing required field"),
        ({"phases": [{"flows": FLOW, "flow_matrix": [[0] * 3] * 3}]}, r"phases\[0\]\.flow_matrix: give either"),
        ({"phases": [{"name": "x", "flows": FLOW}, {"name": "x", "flows": FLOW}]}, r"phases\[1\]\.name: duplicate"),
        ({"phases": [{"name": "", "flows": FLOW}]}, r"phases\[0\]\.name: expected a non-empty string"),
        (
            {"phases": [{"flows": [{"source": "a", "target": "c", "rate": -1}]}]},
            r"phases\[0\]\.flows\[0\]\.rate: rate must be non-negative",
        ),
        ({"phases": [{"flows": [{"source": "a", "target": "z", "rate": 1}]}]}, r"phases\[0\]\.flows\[0\]\.target"),
        ({"phases": [{"flows": FLOW, "max_total_hops": -1}]}, r"phases\[0\]\.max_total_hops: .*non-negative"),
        ({"phases": [{"flows": FLOW, "max_degree": {"q": 1}}]}, r"phases\[0\]\.max_degree\.q: unknown node"),
        ({"phases": [{"flows": FLOW, "max_degree": 3}]}, r"phases\[0\]\.max_degree: expected an object"),
        ({"flows": FLOW, "phases": [{"flows": FLOW}]}, r"flows: a mission gives its flows in each phase"),
        ({"root": None, "phases": [{"flows": FLOW}]}, r"root: a mission needs a root"),
    ],
)
def test_bad_mission_documents_name_the_field(change, match):
    doc = {**BASE, **change}
    with pytest.raises(InstanceError, match=match):
        mission_from_dict(doc, source="m.json")


def test_missing_phases_is_refused():
    with pytest.raises(InstanceError, match=r"m\.json: phases: missing required field"):
        mission_from_dict(BASE, source="m.json")


def test_flows_as_list_matrix_side_files_and_3d_npy_agree(tmp_path):
    rng = np.random.default_rng(0)
    a = rng.random((2, 3, 3))
    a[:, [0, 1, 2], [0, 1, 2]] = 0.0
    np.save(tmp_path / "all.npy", a)
    np.save(tmp_path / "p1.npy", a[1])
    np.savetxt(tmp_path / "p0.csv", a[0], delimiter=",")
    listed = [
        {"source": BASE["nodes"][i], "target": BASE["nodes"][j], "rate": float(a[0, i, j])}
        for i in range(3)
        for j in range(3)
        if i != j
    ]
    docs = [
        [{"flows": listed}, {"flow_matrix": a[1].tolist()}],
        [{"flow_matrix": "p0.csv"}, {"flow_matrix": "p1.npy"}],
        [{"flow_matrix": "all.npy"}, {"flow_matrix": "all.npy"}],
    ]
    missions = []
    for k, phases in enumerate(docs):
        path = tmp_path / f"m{k}.json"
        path.write_text(json.dumps({**BASE, "phases": phases}))
        missions.append(read_mission(path))
    for m in missions[1:]:
        for p, q in zip(m.phases, missions[0].phases, strict=True):
            np.testing.assert_allclose(p.flows, q.flows, rtol=1e-15)


def test_3d_npy_of_the_wrong_shape_is_refused(tmp_path):
    np.save(tmp_path / "all.npy", np.zeros((3, 3, 3)))
    (tmp_path / "m.json").write_text(json.dumps({**BASE, "phases": [{"flow_matrix": "all.npy"}] * 2}))
    with pytest.raises(InstanceError, match=r"phases\[0\]\.flow_matrix: expected a 2 x 3 x 3 array in all\.npy"):
        read_mission(tmp_path / "m.json")


def test_phase_degree_limits_override_the_missions():
    doc = {**BASE, "default_max_degree": 2, "phases": [{"flows": FLOW}, {"flows": FLOW, "max_degree": {"b": 1}}]}
    m = mission_from_dict(doc)
    assert m.phases[0].max_degree == (2, 2, 2)
    assert m.phases[1].max_degree == (2, 1, 2)


# ----------------------------------------------------------------------------- replay and policies
def test_replay_carries_the_budgets_over():
    doc = {**BASE, "default_budget": 1, "phases": [{"flows": FLOW}, {"flows": FLOW}]}
    m = mission_from_dict(doc)
    moved = [("a", "b"), ("a", "c")]  # c climbs to a: one hop
    first, second = replay(m, [moved, moved])
    assert first.hops == 1 and first.budgets_after == (1, 1, 0)
    assert second.hops == 0 and second.budgets_after == (1, 1, 0)
    back = replay(m, [moved, [("a", "b"), ("b", "c")]])
    assert not back[1].feasible  # c has no energy left to go back
    assert [v.kind for v in back[1].evaluation.violations] == ["budget"]


def _options(policy, **options):
    """The options of ``options`` that ``policy`` takes (one rule: ``POLICY_OPTIONS``)."""
    from milp_topo.mission.policies import POLICY_OPTIONS

    return {k: v for k, v in options.items() if policy in POLICY_OPTIONS[k]}


@pytest.mark.parametrize("seed", range(3))
def test_every_policy_is_feasible_phase_by_phase(seed):
    """Every policy's sequence passes the independent re-check, and none beats the exact optimum.

    On these three missions the exact enumeration proves an optimum, so a feasible
    sequence exists; the tree of staying put is feasible in every phase of them,
    so every policy gives a full sequence.  Each run is re-checked, none is skipped
    (a policy wrongly answering ``infeasible`` would otherwise check nothing), and
    each total is at least the exact optimum, each bound at most it.
    """
    rng = np.random.default_rng(100 + seed)
    m = mission_from_dict(random_doc(rng, int(rng.integers(5, 7)), 3, limits=True))
    runs = [(p, "milp") for p in POLICIES] + [("myopic", "greedy"), ("lookahead", "local")]
    results = {run: run_mission(m, policy=run[0], **_options(run[0], method=run[1], candidates=3)) for run in runs}
    exact = results["exact", "milp"]
    assert (str(exact.status), str(exact.termination)) == ("optimal", "proven")
    checked = 0
    for (policy, method), r in results.items():
        assert str(r.status) in ("optimal", "feasible"), (policy, method, str(r.status), r.reason)
        check_sequence(m, r)
        assert r.total >= exact.total * (1 - PROOF_RTOL), (policy, method, r.total, exact.total)
        assert r.lower_bound <= exact.total * (1 + PROOF_RTOL), (policy, method, r.lower_bound, exact.total)
        checked += 1
    assert checked == len(runs) == len(POLICIES) + 2
    dp = results["dp", "milp"]  # the enumeration and the joint MILP, two independent proofs, agree
    assert str(dp.status) == "optimal" and math.isclose(dp.total, exact.total, rel_tol=PROOF_RTOL)


def test_a_one_phase_mission_equals_solve():
    rng = np.random.default_rng(7)
    for _ in range(3):
        doc = random_doc(rng, 6, 1)
        m = mission_from_dict(doc)
        inst = m.base.with_limits()
        from dataclasses import replace

        inst = replace(inst, flows=m.phases[0].flows)
        sol = mt.solve(inst)
        for policy in POLICIES:
            r = run_mission(m, policy=policy)
            assert math.isclose(r.total, m.phases[0].duration * sol.objective, rel_tol=1e-9), policy
            assert str(r.status) == "optimal"


@pytest.mark.parametrize("seed", range(6))
def test_exact_is_never_worse_than_a_policy(seed):
    rng = np.random.default_rng(200 + seed)
    m = mission_from_dict(random_doc(rng, int(rng.integers(4, 7)), 3, hmax=2, limits=seed % 2 == 1))
    exact = run_mission(m, policy="exact")
    for policy in ("myopic", "reserve", "lookahead", "rolling", "dp"):
        r = run_mission(m, policy=policy, **_options(policy, candidates=3))
        if str(exact.status) == "infeasible":
            assert str(r.status) == "infeasible"
            continue
        assert exact.total <= r.total * (1 + 1e-9), policy
        if policy == "dp":  # two independent exact methods agree
            assert math.isclose(exact.total, r.total, rel_tol=1e-9) and str(r.status) == "optimal"
        assert r.lower_bound <= exact.total * (1 + 1e-9)  # the bound is valid


@pytest.mark.parametrize("factor", [1e-9, 1e9])
def test_no_policy_depends_on_the_unit_of_the_rates(factor):
    rng = np.random.default_rng(5)
    doc = random_doc(rng, 6, 3, hmax=2)
    scaled = json.loads(json.dumps(doc))
    for p in scaled["phases"]:
        p["flow_matrix"] = (np.array(p["flow_matrix"]) * factor).tolist()
    m, s = mission_from_dict(doc), mission_from_dict(scaled)
    for policy in POLICIES:
        for method in ("milp", "greedy") if policy in SOLVING_POLICIES else ("milp",):
            a = run_mission(m, policy=policy, **_options(policy, method=method, candidates=3))
            b = run_mission(s, policy=policy, **_options(policy, method=method, candidates=3))
            assert math.isclose(b.total, a.total * factor, rel_tol=1e-9), (policy, method)
            assert math.isclose(b.lower_bound, a.lower_bound * factor, rel_tol=1e-9)
            assert [t.tolist() for t in a.trees] == [t.tolist() for t in b.trees], (policy, method)
            assert (a.status, a.total_hops) == (b.status, b.total_hops)


def test_myopic_spending_can_hurt_and_exact_sees_it():
    # Phase 1's traffic wants c under a; phase 2 (ten times longer) wants it back under b; c has 1 hop.
    doc = {
        **BASE,
        "default_budget": 1,
        "budgets": {"b": 0},
        "phases": [
            {"name": "first", "duration": 1, "flows": [{"source": "a", "target": "c", "rate": 1.0}]},
            {"name": "second", "duration": 10, "flows": [{"source": "b", "target": "c", "rate": 1.0}]},
        ],
    }
    m = mission_from_dict(doc)
    myopic, exact = run_mission(m, policy="myopic"), run_mission(m, policy="exact")
    assert myopic.total == pytest.approx(1 + 10 * 2)  # moved in phase 1, stuck in phase 2
    assert exact.total == pytest.approx(2 + 10 * 1) and str(exact.status) == "optimal"
    assert run_mission(m, policy="lookahead").total == pytest.approx(exact.total)
    assert str(myopic.status) == "feasible" and myopic.gap > 0


def test_bad_options_are_refused_at_the_door():
    m = mission_from_dict({**BASE, "phases": [{"flows": FLOW}]})
    with pytest.raises(OptionError, match="unknown policy 'greedy'"):
        run_mission(m, policy="greedy")
    with pytest.raises(OptionError, match="fraction: expected a number in"):
        run_mission(m, policy="reserve", fraction=1.5)
    with pytest.raises(OptionError, match="applies to the reserve policy"):
        run_mission(m, policy="myopic", fraction=0.5)
    with pytest.raises(OptionError, match="method"):
        run_mission(m, method="nope")
    big = mission_from_dict(make_mission("explore-converge-split", 9, seed=0, hmax=1))
    with pytest.raises(OptionError, match=r"exact .* n <= 7 robots, got n = 9"):
        solve_exact(big)


# ----------------------------------------------------------------------------- generators and the CLI
@pytest.mark.parametrize("kind", ["explore-converge-split", "shifting-hotspot"])
def test_generated_missions_are_seeded_and_valid(kind):
    a, b = make_mission(kind, 8, seed=3, hmax=2), make_mission(kind, 8, seed=3, hmax=2)
    assert a == b and a != make_mission(kind, 8, seed=4, hmax=2)
    m = mission_from_dict(a)
    assert len(m.phases) == (3 if kind == "explore-converge-split" else 4)
    for p in m.phases:
        assert math.isclose(float(p.flows.sum()), 1.0, rel_tol=1e-12)
    if kind == "explore-converge-split":
        base = m.root_index
        conv = m.phases[1].flows
        assert not np.delete(np.delete(conv, base, 0), base, 1).any()  # everyone streams to the base
    else:
        hot = [np.unravel_index(np.argmax(p.flows), p.flows.shape) for p in m.phases]
        assert len(set(hot)) > 1  # the hotspot moves


def test_cli_generate_then_mission(tmp_path, capsys):
    path = tmp_path / "m.json"
    argv = ["generate", "--mission", "explore-converge-split", "--nodes", "6", "--hmax", "4", "--seed", "2"]
    assert main([*argv, "-o", str(path)]) == 0
    assert "explore-converge-split mission, 6 nodes, 3 phases" in capsys.readouterr().out
    out = tmp_path / "r.json"
    png, gif = tmp_path / "p.png", tmp_path / "a.gif"
    argv = ["mission", str(path), "--policy", "exact", "--json", "-o", str(out), "--plot", str(png)]
    assert main([*argv, "--animate", str(gif)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["status"] == "optimal" and printed["gap"] == 0.0
    assert json.loads(out.read_text())["objective"] == printed["objective"]
    assert [p["name"] for p in printed["phases"]] == ["explore", "converge", "split"]
    assert png.read_bytes()[:4] == b"\x89PNG" and gif.read_bytes()[:3] == b"GIF"
    from PIL import Image

    with Image.open(gif) as im:  # Gi plus every round, phase after phase
        assert im.n_frames == sum(p["rounds"] + 1 for p in printed["phases"])
    assert main(["mission", str(path), "--policy", "myopic", "--time-limit", "20"]) == 0
    text = capsys.readouterr().out
    assert "policy    myopic (method milp)" in text and "converge" in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "greedy"], "policy: unknown policy 'greedy'"),
        (["-o", "{file}"], "is an input file; refusing to overwrite it"),
        (["--fraction", "0.5"], "applies to the reserve policy"),
    ],
)
def test_cli_errors_are_one_line_with_exit_2(tmp_path, capsys, argv, message):
    path = tmp_path / "m.json"
    path.write_text(json.dumps({**BASE, "phases": [{"flows": FLOW}]}))
    argv = [a.replace("{file}", str(path)) for a in argv]
    assert main(["mission", str(path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert json.loads(path.read_text())["phases"]  # the input is untouched


def test_cli_bad_file_is_one_line(tmp_path, capsys):
    path = tmp_path / "m.json"
    path.write_text(json.dumps({**BASE, "phases": [{"flows": FLOW, "duration": 0}]}))
    assert main(["mission", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"milp-topo: error: {path}: phases[0].duration: must be positive and finite, got 0"


def test_generated_missions_match_the_schema():
    jsonschema = pytest.importorskip("jsonschema")
    from milp_topo.core.instance.instance import SCHEMA_PATH

    schema = json.loads(SCHEMA_PATH.read_text())
    for kind in ("explore-converge-split", "shifting-hotspot"):
        jsonschema.validate(make_mission(kind, 5, seed=0, hmax=2), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**BASE, "phases": [{"duration": 1}]}, schema)  # a phase without flows
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**BASE, "phases": [{"flows": FLOW, "duration": 0}]}, schema)


def test_the_time_limit_bounds_the_whole_run():
    """A 2 s limit, measured on the test's own clock: lookahead takes about 12 s without one here.

    The time is the test's clock around the call, not the result's self-reported
    ``seconds``.  The allowance past the limit is the final check's grace
    (``dispatch.FINAL_GRACE``, 2 s): the policies stop at 85% of the limit.  The
    lookahead run must say that the limit stopped it, so the limit is shown to bind
    (myopic takes about a second either way: whether a phase's share stops one of its
    solves depends on the machine's load).
    """
    limit = 2.0
    for policy in ("myopic", "lookahead"):
        # a fresh mission each time: the phase problems one policy solved are kept on the mission
        # (and lookahead after myopic finished inside the limit)
        m = mission_from_dict(make_mission("shifting-hotspot", 50, seed=1, hmax=3))
        t0 = time.perf_counter()
        r = run_mission(m, policy=policy, method="milp", time_limit=limit)
        wall = time.perf_counter() - t0
        if policy == "lookahead":
            assert str(r.termination) == "time_limit", (policy, str(r.termination))
        assert wall < limit + FINAL_GRACE, (policy, wall)
        assert r.seconds <= wall, (policy, r.seconds, wall)
        check_sequence(m, r)
    m = mission_from_dict(make_mission("shifting-hotspot", 50, seed=1, hmax=3))
    for policy in ("exact", "rolling"):  # the joint MILP's build and HiGHS within the limit too
        t0 = time.perf_counter()
        r = run_mission(m, policy=policy, time_limit=limit)
        wall = time.perf_counter() - t0
        assert wall < limit + FINAL_GRACE, (policy, wall)
        if str(r.status) == "optimal":  # proven inside the limit (an unloaded machine): the bound meets it
            assert r.lower_bound >= r.total * (1 - 1e-9), (policy, r.lower_bound, r.total)
        else:
            assert str(r.status) == "feasible" and str(r.termination) == "time_limit", (policy, str(r.status))
            assert r.lower_bound < r.total
        check_sequence(m, r)
    got = solve_exact(mission_from_dict(make_mission("shifting-hotspot", 7, seed=0, hmax=3)), deadline=_expired())
    assert not got.proven and got.timed_out and len(got.trees) == 4  # the enumeration's myopic pass, never optimal


def _expired():
    from milp_topo.core.contract.result import Deadline

    return Deadline(0.0)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--nodes", "5"], "--traffic: required (or --mission KIND)"),
        (["--mission", "zigzag", "--nodes", "5"], "--mission: unknown mission kind 'zigzag'"),
        (["--mission", "shifting-hotspot", "--traffic", "uniform", "--nodes", "5"], "--traffic: a mission's phases"),
        (["--mission", "shifting-hotspot", "--tree", "recursive", "--nodes", "5"], "--tree: does not apply"),
        (["--mission", "shifting-hotspot", "--nodes", "x"], "--nodes: expected an integer, got 'x'"),
    ],
)
def test_generate_mission_errors(tmp_path, capsys, argv, message):
    assert main(["generate", *argv, "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "m.json").exists()


def test_exact_past_its_work_limit_says_so():
    """Past its work limit the enumeration proves nothing: ``optimal`` here only by a bound that is checked.

    The mission's bound is ``sum_t d_t LB_t`` (``mission/bounds.py``); each part is
    checked against the phase's optimum found by enumeration from ``Gi`` with the
    whole energy, and their weighted sum must be the
    reported bound, which must meet the total for ``optimal``.
    """
    doc = make_mission("explore-converge-split", 7, seed=0, hmax=None)  # unlimited: 16,807 states after phase 1
    m = mission_from_dict(doc)
    r = run_mission(m, policy="dp")
    assert str(r.termination) == "node_limit" and r.info["stopped"] == "node_limit"
    assert str(r.status) in ("feasible", "optimal")
    parts = r.info["bound_parts"]
    assert [p["phase"] for p in parts] == [p.name for p in m.phases]
    for t, part in enumerate(parts):
        # each phase from Gi with the whole energy (phase 1 with its own team cap): the triangle inequality
        inst = Window.relaxed(m, t, t + 1).instance(0)
        best = mt.solve(inst, method="brute").objective * m.flow_scale
        assert part["bound"] <= best * (1 + PROOF_RTOL), (part, best)
    weighted = sum(phase.duration * part["bound"] for phase, part in zip(m.phases, parts, strict=True))
    assert r.lower_bound == pytest.approx(min(weighted, r.total), rel=1e-12)
    if str(r.status) == "optimal":  # never by the enumeration: by this bound, which meets the total
        assert r.info["optimal_by"] == "bound" and weighted >= r.total * (1 - PROOF_RTOL)
    else:
        assert "optimal_by" not in r.info and weighted < r.total * (1 - PROOF_RTOL)
    check_sequence(m, r)


def test_solve_on_a_mission_file_points_to_the_mission_command(tmp_path):
    import subprocess
    import sys

    path = tmp_path / "m.json"
    gen = [sys.executable, "-m", "milp_topo", "generate", "--mission", "explore-converge-split", "--nodes", "5"]
    subprocess.run([*gen, "--seed", "1", "-o", str(path)], check=True, capture_output=True)
    out = subprocess.run([sys.executable, "-m", "milp_topo", "solve", str(path)], capture_output=True, text=True)
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "phases" in out.stderr and "milp-topo mission" in out.stderr


def test_the_mission_text_is_printed_before_the_pictures_are_drawn(tmp_path, capsys, monkeypatch):
    """Issue 30 item 1: the result first (flushed), then ``--plot`` and ``--animate``, which take seconds at n = 200."""
    import milp_topo.mission.draw as mission_draw

    path = tmp_path / "m.json"
    argv = ["generate", "--mission", "explore-converge-split", "--nodes", "6", "--hmax", "4", "--seed", "2"]
    assert main([*argv, "-o", str(path)]) == 0
    capsys.readouterr()
    seen = []

    def spy(*args, **kwargs):
        seen.append(capsys.readouterr().out)

    monkeypatch.setattr(mission_draw, "plot_policies", spy)
    monkeypatch.setattr(mission_draw, "animate_mission", spy)
    pictures = ["--plot", str(tmp_path / "p.png"), "--animate", str(tmp_path / "a.gif")]
    assert main(["mission", str(path), "--policy", "myopic", "--method", "greedy", *pictures]) == 0
    assert len(seen) == 2 and "explore" in seen[0]  # the whole text was out before the first picture


def test_lookahead_says_the_limit_stopped_it_when_a_frontier_solve_was_stopped(monkeypatch):
    """A frontier that reached its end but whose solves the phase's share stopped made the
    mission say ``completed``; the limit decided its candidates, so it is ``time_limit``."""
    import dataclasses

    import milp_topo.experiments.pareto as pareto
    from milp_topo.core.contract.result import Termination

    real = pareto.pareto_frontier

    def stopped(*args, **kwargs):
        frontier = real(*args, **kwargs)
        points = tuple(
            dataclasses.replace(p, solution=dataclasses.replace(p.solution, termination=Termination.TIME_LIMIT))
            for p in frontier.points
        )
        return dataclasses.replace(frontier, points=points)

    monkeypatch.setattr(pareto, "pareto_frontier", stopped)  # lookahead imports it when it runs
    m = mission_from_dict(make_mission("shifting-hotspot", 6, seed=1, hmax=3, phases=3))
    r = run_mission(m, policy="lookahead", method="milp")
    assert str(r.termination) == "time_limit"
    check_sequence(m, r)
