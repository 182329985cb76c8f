"""The smaller items of issue 28: tree files that disagree, ``--threads`` past the cores, ``--list-methods``."""

from __future__ import annotations

import json

import pytest

from milp_topo.cli.main import main
from milp_topo.generators.patterns import make_instance


@pytest.fixture
def files(tmp_path):
    inst = make_instance("uniform", 6, seed=3, hmax=2)
    (tmp_path / "i.json").write_text(json.dumps(inst.to_dict()))
    other = next(v for v in inst.nodes if v != inst.root)
    parent = {str(v): None if v == other else str(other) for v in inst.nodes}  # a star rooted at another node
    edges = [[str(inst.nodes[u]), str(inst.nodes[v])] for u, v in inst.edges]
    (tmp_path / "rooted.json").write_text(json.dumps({"parent": parent}))
    (tmp_path / "both.json").write_text(json.dumps({"parent": parent, "edges": edges}))
    return tmp_path, inst, other


def test_evaluate_refuses_a_tree_of_another_root(files, capsys):
    d, inst, other = files
    assert main(["evaluate", str(d / "i.json"), str(d / "rooted.json")]) == 2
    err = capsys.readouterr().err
    assert f"the tree's root '{other}' differs from the instance's root" in err or "differs from the instance's" in err
    assert err.count("\n") == 1
    # an explicit --root is the user's choice: the tree is read as the undirected tree it is
    assert main(["evaluate", str(d / "i.json"), str(d / "rooted.json"), "--root", str(inst.root), "--json"]) == 0
    assert main(["plan", str(d / "i.json"), str(d / "rooted.json")]) == 2
    assert "differs from the instance's root" in capsys.readouterr().err


def test_a_tree_file_with_both_parent_and_edges_is_refused(files, capsys):
    d, _, _ = files
    assert main(["evaluate", str(d / "i.json"), str(d / "both.json")]) == 2
    assert "give either 'edges' or 'parent', not both" in capsys.readouterr().err


def test_threads_past_the_cores_are_capped_saying_so(files, capsys):
    d, _, _ = files
    assert main(["solve", str(d / "i.json"), "--threads", "99999999999", "--json"]) == 0
    err = capsys.readouterr().err
    assert "--threads 99999999999: using" in err and "cores" in err


def test_list_methods_needs_no_out(capsys):
    assert main(["experiment", "fig1", "--list-methods"]) == 0
    assert "milp" in capsys.readouterr().out
    assert main(["experiment", "fig1"]) == 2
    assert "--out: required" in capsys.readouterr().err
