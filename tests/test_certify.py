"""Certification: verdicts, the contradiction checks, and the ``certify`` command."""

from __future__ import annotations

import functools
import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from milp_topo import read_instance, solve
from milp_topo.cli.main import main
from milp_topo.core.contract.result import RawResult, Termination
from milp_topo.core.contract.solution import finalize
from milp_topo.core.instance.instance import Instance
from milp_topo.experiments.certify import Certificate, Verdict, certify, compare
from milp_topo.generators.paper_instances import paper_instance, random_instance
from milp_topo.registry import METHODS, MethodSpec

from .conftest import ROOT


def fake_bnb(instance, root, *, deadline, seed=None, **options):
    """A broken exact method: claims the initial tree is optimal."""
    return RawResult(instance.initial_parent(root), Termination.PROVEN)


@pytest.fixture
def broken_bnb(monkeypatch):
    monkeypatch.setitem(METHODS._specs, "bnb", MethodSpec("bnb", f"{__name__}:fake_bnb", "broken", exact=True))


@pytest.mark.parametrize(
    "inst",
    [paper_instance(7, 0, 3), paper_instance(9, 1, 10), random_instance(8, 2, hmax=3, density=0.3, integer_rates=True)],
    ids=["paper7", "paper9", "sparse8-ties"],
)
def test_both_methods_certify_the_same_optimum(inst):
    cert = certify(inst)
    assert cert.verdict == Verdict.CERTIFIED
    assert cert.milp.objective == pytest.approx(cert.bnb.objective, rel=1e-9)
    assert cert.objective == cert.milp.objective
    doc = cert.to_dict()
    assert doc["verdict"] == "certified" and set(doc["results"]) == {"milp", "bnb"}
    assert doc["results"]["bnb"]["method"] == "bnb" and doc["results"]["milp"]["method"] == "milp"


def test_random_and_best_roots_are_shared_by_both_methods():
    inst = paper_instance(6, 4, 3)
    cert = certify(inst, root="random", seed=5)
    assert cert.milp.root == cert.bnb.root
    best = certify(inst, root="best")
    assert best.verdict == Verdict.CERTIFIED
    every = [solve(inst, method="bnb", root=v).objective for v in inst.nodes]
    assert best.objective == pytest.approx(min(every), rel=1e-9)


def test_a_wrong_optimality_claim_is_a_disagreement(broken_bnb):
    inst = paper_instance(8, 0, 10)  # its optimum is well below the initial traffic
    cert = certify(inst)
    assert cert.verdict == Verdict.DISAGREE
    assert "bnb proves optimum" in cert.reason or "milp proves" in cert.reason
    assert cert.bnb.objective > cert.milp.objective * (1 + 1e-6)


def test_a_bound_above_a_feasible_tree_is_a_disagreement_even_unproven():
    inst = paper_instance(8, 0, 10)
    good = solve(inst, method="bnb")
    initial = finalize(inst, RawResult(inst.initial_parent(inst.root_index()), Termination.TIME_LIMIT), method="milp")
    # A "milp" with a time limit but a lower bound above bnb's tree: contradiction.
    from dataclasses import replace

    lying = replace(initial, lower_bound=good.objective * 1.01)
    assert compare(inst, lying, good).verdict == Verdict.DISAGREE
    honest = compare(inst, initial, good)
    assert honest.verdict == Verdict.UNPROVEN
    assert "milp feasible (time_limit)" in honest.reason and "bnb optimal" in honest.reason


def test_results_for_different_roots_are_refused():
    inst = paper_instance(5, 0, 3)
    a = solve(inst, method="bnb", root=0)
    b = solve(inst, method="bnb", root=1)
    with pytest.raises(ValueError, match="different roots"):
        compare(inst, a, b)


def test_a_time_limit_gives_unproven_with_both_bounds():
    from milp_topo.generators.patterns import make_instance

    inst = make_instance("hotspot", 100, seed=0, hmax=10)  # the bnb stops at a 0.1% gap after minutes
    cert = certify(inst, time_limit=0.05)
    assert cert.verdict == Verdict.UNPROVEN
    assert cert.bnb.termination == "time_limit" and not cert.runs["bnb"].proven
    for sol in (cert.milp, cert.bnb):
        assert sol.lower_bound <= sol.objective


# --------------------------------------------------------------------- CLI
def test_cli_certified_exits_0(paper_example_path, capsys):
    assert main(["certify", str(paper_example_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("verdict: certified")
    assert "milp" in out and "bnb" in out and "1.85" in out


def test_cli_json_gives_the_verdict_and_both_results(paper_example_path, capsys):
    assert main(["certify", str(paper_example_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["verdict"] == "certified"
    assert doc["objective"] == pytest.approx(1.85)
    for name in ("milp", "bnb"):
        assert doc["results"][name]["status"] == "optimal"
        assert doc["results"][name]["objective"] == pytest.approx(1.85)
    assert "bnb_nodes" in doc["results"]["bnb"]


def test_cli_disagree_exits_2_and_shows_both_trees(paper_example_path, broken_bnb, capsys):
    assert main(["certify", str(paper_example_path), "--workers", "1"]) == 2
    out = capsys.readouterr().out
    assert out.startswith("verdict: disagree")
    assert "--- milp: objective 1.85" in out and "--- bnb: objective 2.85" in out
    assert out.count("tree (node<-parent):") == 2


def test_cli_disagree_json(paper_example_path, broken_bnb, capsys):
    assert main(["certify", str(paper_example_path), "--json", "--workers", "1"]) == 2
    doc = json.loads(capsys.readouterr().out)
    assert doc["verdict"] == "disagree" and doc["objective"] is None
    assert doc["results"]["bnb"]["objective"] == pytest.approx(2.85)


def test_cli_unproven_shows_both_bounds(tmp_path, capsys):
    path = tmp_path / "big.json"
    from milp_topo.generators.patterns import make_instance

    make_instance("hotspot", 100, seed=0, hmax=10).to_json(path)  # no proof in minutes
    assert main(["certify", str(path), "--time-limit", "0.05", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("verdict: unproven")
    assert "time_limit" in out
    # The table says which bound is the method's own (the certificate's) and which the reported one.
    header = next(line for line in out.splitlines() if line.startswith("method"))
    assert header.split()[:9] == ["method", "status", "own", "proof", "objective", "own", "bound", "own", "gap"]
    assert "reported bound" in header and "own bound: what the method's own search proved" in out


def test_cli_bad_root_is_one_error_line(paper_example_path, capsys):
    assert main(["certify", str(paper_example_path), "--root", "Z"]) == 2
    err = capsys.readouterr().err
    assert err.strip().startswith("milp-topo: error:") and "unknown node 'Z'" in err


def test_certificate_of_the_paper_example(paper_example_path):
    cert = certify(read_instance(paper_example_path))
    assert isinstance(cert, Certificate)
    assert cert.verdict == Verdict.CERTIFIED and cert.objective == pytest.approx(1.85)


# --------------------------------------------------------- scale invariance (issue 10)
def scaled(inst, factor: float):
    doc = inst.to_dict()
    for f in doc["flows"]:
        f["rate"] *= factor
    return Instance.from_dict(doc)


@functools.cache
def _reference(which: str):
    inst = paper_instance(7, 0, 3) if which == "paper7" else read_instance(ROOT / "instances" / "paper_example.json")
    cert = certify(inst)
    assert cert.verdict == Verdict.CERTIFIED
    return inst, cert.objective


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(which=st.sampled_from(["paper7", "paper_example"]), exponent=st.floats(-12, 12))
def test_certify_never_certifies_a_wrong_value_at_any_scale(which, exponent):
    """The MILP is right at every scale; certify says certified exactly when bnb is right too, else disagree."""
    inst, optimum = _reference(which)
    factor = 10.0**exponent
    cert = certify(scaled(inst, factor))
    assert cert.milp.objective / factor == pytest.approx(optimum, rel=1e-9)
    if math.isclose(cert.bnb.objective / factor, optimum, rel_tol=1e-9):
        assert cert.verdict == Verdict.CERTIFIED and cert.objective / factor == pytest.approx(optimum, rel=1e-9)
    else:  # a method that is not scale-invariant is caught, never certified
        assert cert.verdict == Verdict.DISAGREE


@pytest.mark.parametrize("factor", [1e-12, 1e-7, 1e-6, 1e12, 1e300])
def test_certify_at_the_scales_of_issue_10(factor):
    inst, optimum = _reference("paper_example")
    cert = certify(scaled(inst, factor))
    assert cert.verdict != Verdict.CERTIFIED or cert.objective / factor == pytest.approx(optimum, rel=1e-9)
    assert cert.milp.objective / factor == pytest.approx(optimum, rel=1e-9)


def test_compare_is_relative():
    """Two results that differ by 1e-6 relative disagree at any scale, equal ones agree."""
    for factor in (1e-12, 1.0, 1e12):
        inst = scaled(paper_instance(6, 1, 3), factor)
        r = inst.root_index()
        tree = inst.initial_parent(r)
        a = finalize(inst, RawResult(tree, Termination.PROVEN), method="milp")
        assert compare(inst, a, a).verdict == Verdict.CERTIFIED
        from dataclasses import replace

        low = replace(a, lower_bound=a.objective * (1 + 1e-6))
        assert compare(inst, low, a).verdict == Verdict.DISAGREE


# ----------------------------------------------------- limits: no tree (issue 12)
def _no_tree(inst, termination=Termination.PROVEN):
    raw = RawResult(None, termination, reason="no tree meets the degree limits")
    return finalize(inst, raw, method="milp", root=inst.root_index())


def test_both_proving_infeasibility_is_certified():
    inst = paper_instance(5, 0, 3)
    cert = compare(inst, _no_tree(inst), _no_tree(inst))
    assert cert.verdict == Verdict.CERTIFIED and cert.infeasible and cert.objective is None
    assert cert.to_dict()["infeasible"] is True and "no tree meets" in cert.reason


def test_infeasibility_against_a_tree_is_a_disagreement():
    inst = paper_instance(5, 0, 3)
    tree = finalize(inst, RawResult(inst.initial_parent(inst.root_index()), Termination.COMPLETED), method="bnb")
    cert = compare(inst, _no_tree(inst), tree)
    assert cert.verdict == Verdict.DISAGREE and "milp proves that no tree" in cert.reason
    assert compare(inst, _no_tree(inst, Termination.TIME_LIMIT), tree).verdict == Verdict.UNPROVEN
    assert compare(inst, _no_tree(inst), _no_tree(inst, Termination.TIME_LIMIT)).verdict == Verdict.UNPROVEN


# --- the two proofs share no bound, reduction or shortcut (issue 18) -----------------------

_SHARED_PROOF_CODE = (
    "milp_topo.core.bounds.gomory_hu",
    "milp_topo.core.bounds.cascade",
    "milp_topo.core.bounds.budget_aware",
    "milp_topo.core.bounds.split",
    "milp_topo.core.bounds.placement_split",
    "milp_topo.core.bounds.distance",
    "milp_topo.core.bounds.min_cut",
    "milp_topo.core.bounds.nonmoving",
    "milp_topo.exact.milp",
    "milp_topo.heuristics",
    "milp_topo.matheuristics",
)


def _closure(start: str) -> set[str]:
    """Every milp_topo module ``start`` imports, directly or not, lazy imports included (by the AST)."""
    import ast
    import importlib.util

    seen: set[str] = set()
    todo = [start]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        try:
            spec = importlib.util.find_spec(name)
        except (ModuleNotFoundError, ValueError):  # a name imported from a module, not a module
            continue
        if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
            continue
        seen.add(name)
        package = name if spec.submodule_search_locations else name.rpartition(".")[0]
        tree = ast.parse(open(spec.origin).read())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(
                        package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else [])
                    )
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            else:
                continue
            todo += [t for t in targets if t.startswith("milp_topo")]
        if spec.submodule_search_locations:  # a package: its modules too
            import pkgutil

            todo += [f"{name}.{m.name}" for m in pkgutil.iter_modules(spec.submodule_search_locations)]
    return seen


def test_the_bnb_reaches_none_of_the_milps_bounds_reductions_or_shortcuts():
    """Walks every import of the bnb, lazy ones included: a bug in one bound cannot make both agree."""
    reached = _closure("milp_topo.exact.bnb")
    shared = sorted(m for m in reached if m.startswith(_SHARED_PROOF_CODE))
    assert not shared, f"the bnb reaches the MILP path's proof code: {shared}"
    assert "milp_topo.exact.bnb.cuttree" in reached  # its own Gomory-Hu tree


def test_certify_runs_the_milp_alone(paper_example_path):
    from milp_topo import read_instance
    from milp_topo.experiments.certify import MILP_ALONE, certify

    assert MILP_ALONE == {"shortcut": False, "gomory_hu_cut": False, "prune": False}
    cert = certify(read_instance(paper_example_path))
    assert str(cert.verdict) == "certified"
    info = cert.milp.info
    assert "bound_first" not in info and "prune" not in info and info.get("shortcut") is None
    assert info.get("model_size") is not None  # HiGHS proved it, on a model
