"""The command line as a user meets it: solve, evaluate, errors, JSON, OCST files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from milp_topo.cli.main import main

from .conftest import OCST


def run(capsys, *args):
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_human_report(capsys, paper_example_path):
    code, out, err = run(capsys, "solve", paper_example_path)
    assert code == 0 and err == ""
    assert "status    optimal" in out
    assert "2.85 -> 1.85" in out and "gap 0.00%" in out
    assert "D     C       0.2           0.1.1       0.2.2          2     2" in out
    assert "E     C       0.2           0.1.1.1     0.2.2.1        4     4" in out


def test_solve_json_is_one_object_and_output_file(capsys, tmp_path, paper_example_path):
    out_file = tmp_path / "sol.json"
    code, out, _ = run(capsys, "solve", paper_example_path, "--json", "-o", out_file)
    assert code == 0
    doc = json.loads(out)
    assert doc["status"] == "optimal" and doc["objective"] == pytest.approx(1.85)
    assert json.loads(out_file.read_text()) == doc


def test_evaluate_reads_edges_or_solve_output(capsys, tmp_path, paper_example_path, paper_final_path):
    code, out, _ = run(capsys, "evaluate", paper_example_path, paper_final_path, "--json")
    assert code == 0
    by_edges = json.loads(out)
    assert by_edges["status"] == "optimal" and by_edges["objective"] == pytest.approx(1.85)
    sol = tmp_path / "sol.json"
    run(capsys, "solve", paper_example_path, "-o", sol)
    code, out, _ = run(capsys, "evaluate", paper_example_path, sol, "--json")
    by_parent = json.loads(out)
    for key in ("objective", "parent", "labels", "moves", "status"):
        assert by_parent[key] == by_edges[key]


def test_evaluate_reports_each_violation(capsys, tmp_path, paper_example_path):
    tree = tmp_path / "t.json"
    tree.write_text(json.dumps({"edges": [["A", "B"], ["A", "C"], ["C", "F"], ["F", "E"], ["E", "D"]]}))
    code, out, _ = run(capsys, "evaluate", paper_example_path, tree, "--json")
    doc = json.loads(out)
    assert code == 0 and doc["status"] == "infeasible" and not doc["feasible"]
    assert doc["violations"] == [{"node": "D", "hops": 4, "budget": 2}]
    code, out, _ = run(capsys, "evaluate", paper_example_path, tree)
    assert "limit violations:" in out and "D: moves 4 hops, budget 2" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["solve", "missing.json"], "missing.json: cannot read the instance: no such file"),
        (["solve", "{paper}", "--root", "Z"], "root: unknown node 'Z'"),
        (["solve", "{paper}", "--method", "nope"], "unknown method 'nope'"),
        (["solve", "{paper}", "--hmax", "3"], "only applies to OCST files"),
        (
            ["solve", "{paper}", "--formulation", "nope"],
            "formulation' of method 'milp': expected one of anchor, ancestor",
        ),
        (
            ["solve", "{paper}", "--method", "greedy", "--threads", "2"],
            "--threads: applies to --method milp or lns, not 'greedy'",
        ),
        (["solve", "{paper}", "--method", "simplex"], "method: unknown method 'simplex'"),
        (["evaluate", "{paper}", "{schema}"], "expected a JSON object with 'edges' or 'parent'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, paper_example_path, args, message):
    from milp_topo.core.instance.instance import SCHEMA_PATH

    args = [a.replace("{paper}", str(paper_example_path)).replace("{schema}", str(SCHEMA_PATH)) for a in args]
    code, out, err = run(capsys, *args)
    assert code == 2 and out == ""
    assert err.startswith("milp-topo: error: ") and message in err and err.count("\n") == 1
    assert "Traceback" not in err


def test_bad_instance_file_exit_2(capsys, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(
        json.dumps({"nodes": ["a", "b"], "edges": [["a", "b"]], "flows": [{"source": "a", "target": "b", "rate": -1}]})
    )
    code, _, err = run(capsys, "solve", bad)
    assert code == 2 and "flows[0].rate: rate must be non-negative, got -1" in err


def test_missing_root_asks_for_one(capsys, tmp_path):
    f = tmp_path / "noroot.json"
    f.write_text(
        json.dumps(
            {
                "nodes": [1, 2, 3],
                "edges": [[1, 2], [2, 3]],
                "flows": [{"source": 1, "target": 3, "rate": 1}],
                "default_budget": None,
            }
        )
    )
    code, _, err = run(capsys, "solve", f)
    assert code == 2 and "names no root" in err
    code, out, _ = run(capsys, "solve", f, "--root", "2", "--json")
    assert code == 0 and json.loads(out)["root"] == 2  # the id keeps its type
    code, out, _ = run(capsys, "solve", f, "--root", "best", "--json")
    assert code == 0 and json.loads(out)["objective"] == pytest.approx(1.0)


def test_ocst_file_with_generated_tree_and_budgets(capsys):
    code, out, _ = run(
        capsys, "solve", OCST / "Berry_6.txt", "--root", "random", "--seed", "3", "--hmax", "2", "--json"
    )
    doc = json.loads(out)
    assert code == 0 and doc["status"] == "optimal" and doc["n"] == 6
    code2, out2, _ = run(
        capsys, "solve", OCST / "Berry_6.txt", "--root", "random", "--seed", "3", "--hmax", "2", "--json"
    )
    assert json.loads(out2)["objective"] == doc["objective"]


def test_ocst_unit_length_file_reaches_its_documented_optimum(capsys):
    # README of shared/benchmarks/ocst: unconstrained optimum 17095 (unit lengths).
    code, out, _ = run(capsys, "solve", OCST / "Raidl_20ORSTP.txt", "--root", "0", "--budget", "unlimited", "--json")
    doc = json.loads(out)
    assert code == 0 and doc["status"] == "optimal"
    assert doc["objective"] == pytest.approx(17095) and doc["unconstrained_optimum"] == pytest.approx(17095)


def test_python_dash_m_and_console_script(paper_example_path):
    env = dict(os.environ)
    out = subprocess.run(
        [sys.executable, "-m", "milp_topo", "solve", str(paper_example_path), "--json"],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    ).stdout
    assert json.loads(out)["objective"] == pytest.approx(1.85)
    script = Path(sys.executable).with_name("milp-topo")
    if script.exists():
        res = subprocess.run([str(script), "--help"], capture_output=True, text=True, check=True)
        assert "solve" in res.stdout and "evaluate" in res.stdout


def test_no_command_prints_help(capsys):
    code, out, _ = run(capsys)
    assert code == 2 and "usage: milp-topo" in out


def test_output_never_overwrites_an_input(capsys, tmp_path, paper_example_path):
    inst = tmp_path / "x.json"
    inst.write_text(Path(paper_example_path).read_text())
    before = inst.read_text()
    code, out, err = run(capsys, "solve", inst, "-o", inst)
    assert code == 2 and out == "" and "-o: " in err and "is an input file" in err
    assert inst.read_text() == before  # untouched, and it still solves
    code, _, _ = run(capsys, "solve", inst)
    assert code == 0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["-o", "/no/such/dir/out.json"], "-o: directory '/no/such/dir' does not exist"),
        (["-o", "{tmp}"], "is a directory"),
        (["--seed", "-1", "--root", "random"], "argument --seed: expected a non-negative integer, got '-1'"),
        (["--threads", "0"], "argument --threads: expected a positive integer, got '0'"),
        (["--threads", "-3"], "argument --threads: expected a positive integer, got '-3'"),
        (["--time-limit", "0"], "argument --time-limit: expected a positive, finite number of seconds, got 0.0"),
        (["--time-limit", "inf"], "argument --time-limit: expected a positive, finite number of seconds, got inf"),
        (["--time-limit", "nan"], "argument --time-limit: expected a positive, finite number of seconds, got nan"),
        (["--max-total-hops", "-1"], "argument --max-total-hops: expected a non-negative integer"),
        (["--max-degree", "Q=2"], "--max-degree: unknown node 'Q'"),
        (["--max-degree", "2,C=x"], "--max-degree: 'C=x': expected a non-negative integer"),
    ],
)
def test_misuse_is_one_line_and_exit_2(capsys, tmp_path, paper_example_path, extra, message):
    extra = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    code, out, err = run(capsys, "solve", paper_example_path, *extra)
    assert code == 2 and out == ""
    assert message in err and "Traceback" not in err
    assert err.count("\n") == 1 and err.startswith("milp-topo"), err


def test_unwritable_output_is_refused_before_solving(capsys, tmp_path, paper_example_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):
            pytest.skip("running as a user who may write anywhere")
        code, out, err = run(capsys, "solve", paper_example_path, "-o", locked / "out.json")
        assert code == 2 and "permission denied" in err
    finally:
        locked.chmod(0o700)


def test_json_reports_solve_and_total_seconds(capsys, paper_example_path):
    code, out, _ = run(capsys, "solve", paper_example_path, "--json")
    doc = json.loads(out)
    assert code == 0 and 0 <= doc["solve_seconds"] <= doc["total_seconds"]
    assert doc["termination"] == "proven" and doc["status"] == "optimal"


def test_output_is_written_atomically(capsys, tmp_path, paper_example_path, monkeypatch):
    out_file = tmp_path / "sol.json"
    out_file.write_text("previous result\n")

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    code, _, err = run(capsys, "solve", paper_example_path, "-o", out_file)
    assert code == 2 and "No space left on device" in err
    assert out_file.read_text() == "previous result\n"  # the old file is intact
    assert [p.name for p in tmp_path.iterdir()] == ["sol.json"]  # no temporary file left behind


def test_help_and_version_import_no_solver_stack():
    code = (
        "import sys, runpy; sys.argv = ['milp-topo', '--help']\n"
        "try:\n    runpy.run_module('milp_topo', run_name='__main__')\nexcept SystemExit:\n    pass\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numpy', 'pyomo', 'pandas', 'scipy', 'networkx')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"
