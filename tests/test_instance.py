"""Instance files: the schema, every bad input with its message, OCST files, ids kept."""

from __future__ import annotations

import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from milp_topo.core.instance import SCHEMA_PATH, Instance, InstanceError, read_instance, read_ocst, read_tree

from .conftest import INSTANCES, OCST

GOOD = {
    "name": "t",
    "nodes": ["A", "B", "C", "D"],
    "edges": [["A", "B"], ["B", "C"], ["B", "D"]],
    "root": "A",
    "flows": [{"source": "C", "target": "D", "rate": 0.5}],
    "budgets": {"C": 2, "D": None},
    "default_budget": 0,
}


def write(tmp_path: Path, doc, name="inst.json") -> Path:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def variant(**changes):
    doc = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        if value is KeyError:
            doc.pop(key)
        else:
            doc[key] = value
    return doc


def test_good_instance_round_trips(tmp_path):
    inst = read_instance(write(tmp_path, GOOD))
    assert inst.nodes == ("A", "B", "C", "D")
    assert inst.budgets == (0, 0, 2, None)
    assert inst.root == "A"
    assert inst.flows[2, 3] == 0.5 and inst.flows.sum() == 0.5
    again = Instance.from_dict(inst.to_dict())
    assert again.nodes == inst.nodes and again.budgets == inst.budgets and again.edges == inst.edges
    assert np.array_equal(again.flows, inst.flows)


def test_shipped_files_match_the_schema():
    schema = json.loads(SCHEMA_PATH.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    files = sorted(INSTANCES.rglob("*.json"))
    instance_files = [f for f in files if "nodes" in json.loads(f.read_text())]
    assert instance_files, "no instance files found"
    for f in instance_files:
        jsonschema.validate(json.loads(f.read_text()), schema)
        read_instance(f)


def test_integer_ids_stay_integers(tmp_path):
    doc = {
        "nodes": [10, 20, 30],
        "edges": [[10, 20], [20, 30]],
        "root": 20,
        "flows": [{"source": 10, "target": 30, "rate": 1}],
        "budgets": {"30": 3},
    }
    inst = read_instance(write(tmp_path, doc))
    assert inst.nodes == (10, 20, 30) and inst.root == 20
    assert inst.budgets == (0, 0, 3)
    assert inst.resolve("30") == 2 and inst.resolve(30) == 2


def test_default_budget_null_means_unlimited(tmp_path):
    inst = read_instance(write(tmp_path, variant(default_budget=None, budgets={"A": 1})))
    assert inst.budgets == (1, None, None, None)


@pytest.mark.parametrize(
    ("doc", "field", "message"),
    [
        (variant(nodes=KeyError), "nodes", "missing required field"),
        (variant(edges=KeyError), "edges", "missing required field"),
        (variant(nodes=[]), "nodes", "non-empty list"),
        (variant(nodes=["A", "B", "A", "D"]), r"nodes\[2\]", "duplicate node 'A'"),
        (variant(nodes=["A", "B", "C", 1.5]), r"nodes\[3\]", "string or an integer"),
        (variant(nodes=["A", "B", "C", True]), r"nodes\[3\]", "string or an integer"),
        (
            variant(nodes=["A", "B", "C", 1], edges=[["A", "B"], ["B", "C"], ["B", "1"]]),
            r"edges\[2\]",
            "unknown node '1'",
        ),
        (variant(edges=[["A", "B"], ["B", "C"], ["B", "X"]]), r"edges\[2\]", "unknown node 'X'"),
        (variant(edges=[["A", "B"], ["B", "C"], ["D", "D"]]), r"edges\[2\]", "self-loop"),
        (variant(edges=[["A", "B"], ["B", "C"]]), "edges", "has 3 edges, got 2"),
        (variant(edges=[["A", "B"], ["B", "C"], ["B", "D"], ["A", "C"]]), "edges", "has 3 edges, got 4"),
        (variant(edges=[["A", "B"], ["B", "C"], ["C", "A"]]), "edges", "closes a cycle; node 'D' is disconnected"),
        (variant(edges=[["A", "B"], ["B", "A"], ["C", "D"]]), "edges", "duplicate edge"),
        (variant(edges=[["A", "B"], ["B"], ["C", "D"]]), r"edges\[1\]", "expected a pair"),
        (variant(edges="A-B"), "edges", "expected a list"),
        (variant(flows=[{"source": "C", "target": "Z", "rate": 1}]), r"flows\[0\].target", "unknown node 'Z'"),
        (variant(flows=[{"source": "Q", "target": "D", "rate": 1}]), r"flows\[0\].source", "unknown node 'Q'"),
        (variant(flows=[{"source": "C", "target": "C", "rate": 1}]), r"flows\[0\]", "to itself"),
        (variant(flows=[{"source": "C", "target": "D", "rate": -0.1}]), r"flows\[0\].rate", "non-negative, got -0.1"),
        (variant(flows=[{"source": "C", "target": "D", "rate": math.nan}]), r"flows\[0\].rate", "finite, got nan"),
        (variant(flows=[{"source": "C", "target": "D", "rate": math.inf}]), r"flows\[0\].rate", "finite, got inf"),
        (variant(flows=[{"source": "C", "target": "D", "rate": "1"}]), r"flows\[0\].rate", "must be a number"),
        (variant(flows=[{"source": "C", "target": "D"}]), r"flows\[0\].rate", "missing required field"),
        (variant(flows=[{"source": "C", "target": "D", "rate": 1, "unit": "Mbps"}]), r"flows\[0\].unit", "unknown key"),
        (
            variant(flows=[{"source": "C", "target": "D", "rate": 1}, {"source": "C", "target": "D", "rate": 2}]),
            r"flows\[1\]",
            "duplicate flow",
        ),
        (variant(budgets={"C": 1.5}), "budgets.C", "non-negative integer or null, got 1.5"),
        (variant(budgets={"C": -1}), "budgets.C", "non-negative, got -1"),
        (variant(budgets={"C": "2"}), "budgets.C", "non-negative integer or null, got '2'"),
        (variant(budgets={"C": True}), "budgets.C", "non-negative integer or null, got True"),
        (variant(budgets={"Z": 1}), "budgets.Z", "unknown node 'Z'"),
        (variant(budgets=[1, 2]), "budgets", "expected an object"),
        (variant(default_budget=-2), "default_budget", "non-negative, got -2"),
        (variant(default_budget=0.5), "default_budget", "got 0.5"),
        (variant(root="Z"), "root", "unknown node 'Z'"),
        (variant(roots="A"), "roots", "unknown top-level key 'roots'"),
        ([1, 2, 3], "<top level>", "expected a JSON object"),
    ],
)
def test_bad_input_names_file_field_and_value(tmp_path, doc, field, message):
    path = write(tmp_path, doc)
    with pytest.raises(InstanceError, match=rf"^{str(path)}: {field}: .*{message}"):
        read_instance(path)


def test_not_json(tmp_path):
    path = write(tmp_path, '{"nodes": [1, 2,')
    with pytest.raises(InstanceError, match=rf"^{path}: <file>: not valid JSON: .* line 1"):
        read_instance(path)


def test_missing_file(tmp_path):
    with pytest.raises(InstanceError, match="cannot read instance"):
        read_instance(tmp_path / "nope.json")


def test_budget_two_point_zero_is_an_integer(tmp_path):
    assert read_instance(write(tmp_path, variant(budgets={"C": 2.0}))).budgets[2] == 2


def test_create_validates_like_files():
    with pytest.raises(InstanceError, match="unknown node 'x'"):
        Instance.create(["a", "b"], [("a", "x")])
    with pytest.raises(InstanceError, match=r"flows\[0\]\[1\]: rate must be finite"):
        Instance.create(["a", "b"], [("a", "b")], flows=np.array([[0, np.nan], [0, 0]]))
    with pytest.raises(InstanceError, match="expected a 2 x 2 matrix"):
        Instance.create(["a", "b"], [("a", "b")], flows=np.zeros((3, 3)))


def test_ocst_file_reads_requirements_as_flows():
    inst = read_ocst(OCST / "Berry_6.txt", seed=1, hmax=3)
    assert inst.n == 6 and inst.nodes == tuple(range(6))
    assert inst.flows[0, 1] == 5 and inst.flows[1, 0] == 0  # upper triangle as given
    assert inst.sym_flows[1, 0] == 5
    assert all(0 <= b <= 3 for b in inst.budgets)
    assert read_ocst(OCST / "Berry_6.txt", seed=1, hmax=3).edges == inst.edges  # seeded
    assert read_ocst(OCST / "Berry_6.txt", seed=2).budgets == (None,) * 6


def test_ocst_bad_files(tmp_path):
    with pytest.raises(InstanceError, match="expected n=2 then two 2x2 matrices"):
        read_ocst(write(tmp_path, "2\n0 1\n1 0\n", "x.txt"))
    with pytest.raises(InstanceError, match="non-numeric entry"):
        read_ocst(write(tmp_path, "1\nzero\n0\n", "y.txt"))
    with pytest.raises(InstanceError, match="expected the node count"):
        read_ocst(write(tmp_path, "two\n", "z.txt"))


def test_read_tree_forms(tmp_path, paper_example_path):
    inst = read_instance(paper_example_path)
    edges, root = read_tree(
        write(tmp_path, {"edges": [["A", "B"], ["A", "C"], ["C", "F"], ["C", "D"], ["D", "E"]]}), inst
    )
    assert root is None and ("C", "D") in edges
    parent = {"A": None, "B": "A", "C": "A", "D": "C", "E": "D", "F": "C"}
    edges2, root2 = read_tree(write(tmp_path, {"parent": parent}), inst)
    assert root2 == "A" and sorted(map(sorted, edges2)) == sorted(map(sorted, edges))


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({"parent": {"A": None, "B": "A", "C": "A", "D": "C", "E": "D"}}, "parent: missing node 'F'"),
        ({"parent": {"A": None, "B": None, "C": "A", "D": "C", "E": "D", "F": "C"}}, "two roots"),
        ({"parent": {"A": None, "B": "A", "C": "A", "D": "E", "E": "D", "F": "C"}}, "duplicate edge"),
        ({"edges": [["A", "B"], ["A", "Q"]]}, "unknown node 'Q'"),
        ({"tree": []}, "expected a JSON object with 'edges' or 'parent'"),
    ],
)
def test_read_tree_rejects(tmp_path, paper_example_path, doc, message):
    inst = read_instance(paper_example_path)
    with pytest.raises(InstanceError, match=message):
        read_tree(write(tmp_path, doc), inst)
