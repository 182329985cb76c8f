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
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_human_report(capsys, paper_example_path):
    code, out, err = run(capsys, "solve", paper_example_path)
    assert code == 0 and err == ""
    assert "status    optimal" in out
    assert "2.85 -> 1.85" in out and "gap 0.00%" in out
    assert "D     C       02            011         022            2     2" in out
    assert "E     C       02            0111        0221           4     4" in out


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
    assert by_edges["status"] == "feasible" and by_edges["objective"] == pytest.approx(1.85)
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
        (["solve", "missing.json"], "missing.json: <file>: cannot read instance"),
        (["solve", "{paper}", "--root", "Z"], "root: unknown node 'Z'"),
        (["solve", "{paper}", "--method", "nope"], "unknown method 'nope'"),
        (["solve", "{paper}", "--hmax", "3"], "only applies to OCST files"),
        (
            ["solve", "{paper}", "--formulation", "nope"],
            "formulation' of method 'milp': expected one of anchor, ancestor",
        ),
        (
            ["solve", "{paper}", "--method", "greedy", "--threads", "2"],
            "--threads: applies to --method milp, not 'greedy'",
        ),
        (["solve", "{paper}", "--method", "simplex"], "method: unknown method 'simplex'"),
        (["evaluate", "{paper}", "{schema}"], "expected a JSON object with 'edges' or 'parent'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, paper_example_path, args, message):
    from milp_topo.core.instance import SCHEMA_PATH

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
