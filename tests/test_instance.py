"""Instance files: the schema, every bad input with its message, OCST files, ids kept."""

from __future__ import annotations

import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from milp_topo.core.instance.instance import SCHEMA_PATH, Instance, InstanceError, read_instance, read_ocst, read_tree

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
    with pytest.raises(InstanceError, match=rf"^{path}: not valid JSON: .* line 1"):
        read_instance(path)


def test_missing_file(tmp_path):
    with pytest.raises(InstanceError, match="cannot read the instance: no such file$"):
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


# ------------------------------------------------- team and degree limits (issue 12)
LIMITED = {
    **GOOD,
    "max_total_hops": 3,
    "default_max_degree": 2,
    "max_degree": {"B": 3, "D": None},
}


def test_limits_match_the_schema_and_round_trip(tmp_path):
    schema = json.loads(SCHEMA_PATH.read_text())
    jsonschema.validate(LIMITED, schema)
    inst = read_instance(write(tmp_path, LIMITED))
    assert inst.max_total_hops == 3 and inst.max_degree == (2, 3, 2, None)
    doc = inst.to_dict()
    jsonschema.validate(json.loads(json.dumps(doc)), schema)
    again = Instance.from_dict(doc)
    assert again.max_total_hops == 3 and again.max_degree == inst.max_degree
    plain = Instance.from_dict(Instance.from_dict(GOOD).to_dict())
    assert plain.max_total_hops is None and plain.max_degree == (None,) * 4 and not plain.has_limits


@pytest.mark.parametrize(
    ("changes", "field", "message"),
    [
        ({"max_total_hops": -1}, "max_total_hops", "team movement budget must be non-negative, got -1"),
        (
            {"max_total_hops": 2.5},
            "max_total_hops",
            "team movement budget must be a non-negative integer or null, got 2.5",
        ),
        ({"max_total_hops": "3"}, "max_total_hops", "must be a non-negative integer or null, got '3'"),
        ({"max_total_hops": True}, "max_total_hops", "must be a non-negative integer or null, got True"),
        ({"max_total_hops": [3]}, "max_total_hops", r"must be a non-negative integer or null, got \[3\]"),
        ({"max_total_hops": 2**53 + 1}, "max_total_hops", r"must be at most 2\*\*53 \(null for no limit\)"),
        ({"default_max_degree": -2}, "default_max_degree", "degree limit must be non-negative, got -2"),
        (
            {"default_max_degree": 1.5},
            "default_max_degree",
            "degree limit must be a non-negative integer or null, got 1.5",
        ),
        ({"default_max_degree": False}, "default_max_degree", "non-negative integer or null, got False"),
        ({"max_degree": {"B": -1}}, "max_degree.B", "degree limit must be non-negative, got -1"),
        ({"max_degree": {"B": 2.5}}, "max_degree.B", "degree limit must be a non-negative integer or null, got 2.5"),
        ({"max_degree": {"B": "2"}}, "max_degree.B", "non-negative integer or null, got '2'"),
        ({"max_degree": {"Z": 2}}, "max_degree.Z", "unknown node 'Z'"),
        ({"max_degree": [1, 2, 3, 4]}, "max_degree", r"expected an object node -> degree limit, got \[1, 2, 3, 4\]"),
        ({"max_degree": 3}, "max_degree", "expected an object node -> degree limit, got 3"),
    ],
)
def test_bad_limits_name_file_field_and_value(tmp_path, changes, field, message):
    path = write(tmp_path, {**GOOD, **changes})
    with pytest.raises(InstanceError, match=rf"^{path}: {field}: .*{message}"):
        read_instance(path)
    assert not list(jsonschema.Draft202012Validator(json.loads(SCHEMA_PATH.read_text())).iter_errors(GOOD))
    if field != "max_degree.Z":  # unknown nodes are beyond the schema
        errors = jsonschema.Draft202012Validator(json.loads(SCHEMA_PATH.read_text())).iter_errors({**GOOD, **changes})
        assert list(errors), f"the schema accepts {changes}"


def test_with_limits_messages():
    inst = Instance.from_dict(GOOD, source="g.json")
    with pytest.raises(InstanceError, match=r"^g\.json: max_degree\.Q: unknown node 'Q'"):
        inst.with_limits(max_degree={"Q": 1})
    with pytest.raises(InstanceError, match=r"^g\.json: max_degree: expected 4 degree limits, got \[1, 2\]"):
        inst.with_limits(max_degree=[1, 2])
    with pytest.raises(InstanceError, match=r"^g\.json: max_total_hops: team movement budget must be non-negative"):
        inst.with_limits(max_total_hops=-3)
    assert inst.with_limits(max_degree=[1, None, 2, 3]).max_degree == (1, None, 2, 3)


# --------------------------------------------------------- dense flows (issue 11)
DENSE = [[0, 1, 2, 0], [3, 0, 0, 4], [0, 0, 0, 0.5], [1e-3, 0, 0, 0]]


def _dense_doc(matrix):
    doc = {k: v for k, v in GOOD.items() if k != "flows"}
    return {**doc, "flow_matrix": matrix}


@pytest.mark.parametrize("form", ["inline", "npy", "csv"])
def test_flow_matrix_forms_agree(tmp_path, form):
    if form == "inline":
        ref = DENSE
    elif form == "npy":
        np.save(tmp_path / "rates.npy", np.array(DENSE))
        ref = "rates.npy"
    else:
        (tmp_path / "rates.csv").write_text("\n".join(",".join(map(repr, map(float, r))) for r in DENSE) + "\n")
        ref = "rates.csv"
    doc = _dense_doc(ref)
    jsonschema.validate(doc, json.loads(SCHEMA_PATH.read_text()))
    other = tmp_path / "elsewhere"
    other.mkdir()
    path = write(tmp_path, doc)
    inst = read_instance(path)  # the side file is found relative to the instance, whatever the cwd
    assert inst.flows.tolist() == [[float(x) for x in r] for r in DENSE]
    listed = Instance.from_dict(inst.to_dict())
    assert np.array_equal(listed.flows, inst.flows)
    assert np.array_equal(Instance.from_dict(inst.to_dict(flows_as="matrix")).flows, inst.flows)


def test_to_json_writes_an_npy_side_file(tmp_path):
    inst = read_instance(write(tmp_path, _dense_doc(DENSE)))
    out = tmp_path / "out" / "dense.json"
    out.parent.mkdir()
    inst.to_json(out, flows_as="npy")
    assert json.loads(out.read_text())["flow_matrix"] == "dense.flows.npy"
    back = read_instance(out)
    assert np.array_equal(back.flows, inst.flows) and back.budgets == inst.budgets


def _raw(tmp_path, name, data: bytes):
    (tmp_path / name).write_bytes(data)
    return name


def _npy(tmp_path, array, name="rates.npy"):
    np.save(tmp_path / name, array, allow_pickle=True)
    return name


@pytest.mark.parametrize(
    ("make", "field", "message"),
    [
        (lambda d: [[0, 1, 2, 0], [3, 0, 0, -4], [0] * 4, [0] * 4], r"flow_matrix\[1\]\[3\]", "non-negative, got -4"),
        (
            lambda d: [[0, 1, 2, 0], [3, 0, 0, 4], [0, 0, 0, "x"], [0] * 4],
            r"flow_matrix\[2\]\[3\]",
            "a number, got 'x'",
        ),
        (lambda d: [[0, True, 0, 0]] + [[0] * 4] * 3, r"flow_matrix\[0\]\[1\]", "rate must be a number, got True"),
        (lambda d: [[0, None, 0, 0]] + [[0] * 4] * 3, r"flow_matrix\[0\]\[1\]", "rate must be a number, got None"),
        (lambda d: [[0] * 4, [0, 2, 0, 0], [0] * 4, [0] * 4], r"flow_matrix\[1\]\[1\]", "to itself must be 0, got 2"),
        (lambda d: [[0] * 4] * 3, "flow_matrix", r"expected 4 rows \(one per node\), got 3"),
        (lambda d: [[0] * 4, [0] * 3, [0] * 4, [0] * 4], r"flow_matrix\[1\]", "expected 4 rates, got 3"),
        (lambda d: [[0] * 4, 7, [0] * 4, [0] * 4], r"flow_matrix\[1\]", "expected a row of 4 rates, got 7"),
        (lambda d: {"a": 1}, "flow_matrix", "expected 4 rows of 4 rates, or a .npy/.csv file name"),
        (lambda d: "rates.txt", "flow_matrix", "side file must end in .npy or .csv"),
        (lambda d: "nope.npy", "flow_matrix", "cannot read the flow matrix file .*nope.npy': no such file"),
        (lambda d: _npy(d, np.eye(4)), r"flow_matrix\[0\]\[0\] \(in rates.npy\)", "itself must be 0, got 1.0"),
        (lambda d: _npy(d, -np.ones((4, 4))), r"flow_matrix\[0\]\[0\] \(in rates.npy\)", "itself must be 0"),
        (lambda d: _npy(d, np.zeros((3, 3))), r"flow_matrix \(in rates.npy\)", r"4 x 4 matrix, got shape \(3, 3\)"),
        (
            lambda d: _npy(d, np.zeros((4, 4), bool)),
            r"flow_matrix \(in rates.npy\)",
            "real numbers, got an array of bool",
        ),
        (lambda d: _npy(d, np.zeros((4, 4), object)), "flow_matrix", "cannot read rates.npy: .*Python objects"),
        (
            lambda d: _npy(d, np.full((4, 4), 1e308) - np.diag([1e308] * 4)),
            r"flow_matrix\[0\]\[1\] \(in rates.npy\)",
            "rates too large",
        ),
        (lambda d: _raw(d, "rates.npy", b"\x00" * 80), "flow_matrix", "cannot read rates.npy: not a .npy file"),
        (lambda d: write(d, "0,1\n2,0\n", "rates.csv").name, "flow_matrix", "expected a 4 x 4 matrix in rates.csv"),
        (lambda d: write(d, "0,1,0,0\n" * 5, "rates.csv").name, "flow_matrix", r"in rates.csv, got 5\+ rows of 4"),
        (lambda d: write(d, "a,b,c,d\n" + "0,0,0,0\n" * 4, "rates.csv").name, "flow_matrix", "could not convert"),
        (lambda d: write(d, "", "rates.csv").name, "flow_matrix", "in rates.csv, got an empty file"),
        (
            lambda d: write(d, "0,nan,0,0\n" + "0,0,0,0\n" * 3, "rates.csv").name,
            r"flow_matrix\[0\]\[1\] \(in rates.csv\)",
            "finite, got nan",
        ),
        (lambda d: _raw(d, "rates.csv", b"0,\xe9,0,0\n"), "flow_matrix", "cannot read rates.csv: .*utf-8"),
    ],
)
def test_bad_flow_matrix_names_row_and_column(tmp_path, make, field, message):
    path = write(tmp_path, _dense_doc(make(tmp_path)))
    with pytest.raises(InstanceError, match=rf"^{path}: {field}: .*{message}"):
        read_instance(path)


@pytest.mark.parametrize("name", ["rates.csv", "rates.npy"])
@pytest.mark.parametrize("rows", [0, 4])
def test_a_huge_side_file_is_refused_before_it_is_read(tmp_path, name, rows):
    """2 GiB of NUL bytes (a sparse file), alone or after 4 valid rows: one line naming the file, no allocation."""
    with open(tmp_path / name, "wb") as f:
        f.write(b"0,1,0,0\n" * rows)
        f.truncate(2**31)
    path = write(tmp_path, _dense_doc(name))
    message = rf"^{path}: flow_matrix: cannot read {name}: 2147483648 bytes is more than a 4 x 4 matrix"
    with pytest.raises(InstanceError, match=message):
        read_instance(path)


def test_a_side_file_of_the_largest_size_allowed_is_read(tmp_path):
    """The size rule leaves room: a .csv of 4 rows with every rate padded to 60 characters is read."""
    from milp_topo.core.instance.limits import CSV_BYTES_PER_RATE

    rows = [",".join(f"{float(x):>{CSV_BYTES_PER_RATE - 1}}" for x in row) for row in DENSE]
    (tmp_path / "rates.csv").write_text("\n".join(rows) + "\n")
    inst = read_instance(write(tmp_path, _dense_doc("rates.csv")))
    assert np.array_equal(inst.flows, np.array(DENSE, dtype=float))


def test_flow_matrix_directory_is_refused(tmp_path):
    (tmp_path / "rates.npy").mkdir()
    path = write(tmp_path, _dense_doc("rates.npy"))
    with pytest.raises(
        InstanceError, match=rf"^{path}: flow_matrix: cannot read the flow matrix file .*: it is a directory"
    ):
        read_instance(path)


def test_flows_and_flow_matrix_together_is_an_error(tmp_path):
    path = write(tmp_path, {**GOOD, "flow_matrix": DENSE})
    with pytest.raises(InstanceError, match=rf"^{path}: flow_matrix: give either flows or flow_matrix, not both"):
        read_instance(path)
    with pytest.raises(jsonschema.ValidationError):  # the schema says so too
        jsonschema.validate({**GOOD, "flow_matrix": DENSE}, json.loads(SCHEMA_PATH.read_text()))


def test_a_duplicate_flow_is_found_even_after_a_zero_rate(tmp_path):
    doc = variant(flows=[{"source": "C", "target": "D", "rate": 0}, {"source": "C", "target": "D", "rate": 2}])
    path = write(tmp_path, doc)
    with pytest.raises(InstanceError, match=rf"^{path}: flows\[1\]: duplicate flow 'C' -> 'D' \(first at flows\[0\]\)"):
        read_instance(path)


def test_flow_list_fast_path_agrees_with_the_matrix(tmp_path):
    rng = np.random.default_rng(3)
    rates = np.where(rng.random((30, 30)) < 0.3, rng.random((30, 30)), 0.0)
    np.fill_diagonal(rates, 0.0)
    rates[0, 1], rates[2, 0] = 7, 0.0  # an integer rate; (2, 0) is added below
    inst = Instance.create(list(range(30)), [(i, i + 1) for i in range(29)], flows=rates)
    doc = inst.to_dict()
    doc["flows"][0]["rate"] = int(doc["flows"][0]["rate"])
    doc["flows"].append({"rate": 0.25, "target": 0, "source": 2})  # keys in another order
    back = Instance.from_dict(doc)
    expect = rates.copy()
    expect[2, 0] = 0.25
    assert np.array_equal(back.flows, expect)


# ---------------------------------------------------------------- the memo
def test_the_memo_is_per_instance_never_pickled_and_shares_only_the_tree_with_normalized():
    import dataclasses
    import pickle

    from milp_topo.core.bounds.cascade import reported_bound
    from milp_topo.core.bounds.gomory_hu import gomory_hu
    from milp_topo.core.tree.evaluate import evaluate

    inst = Instance.create([0, 1, 2, 3], [(0, 1), (1, 2), (2, 3)], flows={(0, 3): 4.0, (1, 2): 2.0}, root=0)
    for root in range(inst.n):
        reported_bound(inst, root)
        evaluate(inst, inst.initial_parent(root), root=root)
    memo = inst.memo
    gh = gomory_hu(inst)  # (the cascade skips it where it cannot raise the bound)
    assert memo.gomory_hu is gh and gh.cost == gomory_hu(inst.normalized).cost * 4.0
    # every per-root slot holds one entry per root, no more, however often it is asked
    for slot in ("initial_cost", "forced_nonmoving", "cheap_bound", "bound"):
        assert sorted(getattr(memo, slot)) == list(range(inst.n)), slot
    reported_bound(inst, 0)
    assert len(memo.bound) == inst.n
    assert inst.normalized.memo is not memo and inst.normalized.memo.tree is memo.tree  # same tree, other flows
    assert pickle.loads(pickle.dumps(inst)).memo.bound == {}  # rebuilt, never shipped
    assert dataclasses.replace(inst, root=1).memo.bound == {}  # another instance, another memo
    with pytest.raises(TypeError):
        Instance(inst.nodes, inst.edges, inst.flows, inst.budgets, memo=memo)  # not an argument
