"""Hostile input (issue 10 items 6 and 7): every case is one InstanceError naming file, field and value.

Extreme numbers, bad bytes, deep nesting, non-files and bad Python arguments must
never give a traceback or a silently wrong instance.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from milp_topo.core.instance.instance import (
    MAX_RATE_RATIO,
    SMALLEST_RATE,
    Instance,
    InstanceError,
    read_instance,
    read_ocst,
    read_tree,
)

NODES = ["A", "B", "C"]
EDGES = [("A", "B"), ("B", "C")]
DOC = {"nodes": NODES, "edges": [list(e) for e in EDGES], "root": "A"}


def flows(*rates):
    pairs = [("A", "B"), ("B", "C"), ("A", "C"), ("C", "A")]
    return [{"source": s, "target": t, "rate": r} for (s, t), r in zip(pairs, rates, strict=False)]


def write(tmp_path: Path, content, name="inst.json") -> Path:
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


@pytest.fixture
def inst() -> Instance:
    return Instance.create(NODES, EDGES, flows={("A", "B"): 1.0, ("A", "C"): 2.0}, root="A", source="x.json")


# ------------------------------------------------------------ extreme numbers
@pytest.mark.parametrize(
    ("doc_flows", "field", "message"),
    [
        (
            flows(1e308, 1e308),
            r"flows\[0\]\.rate",
            r"rates too large: n \* sum of requirements .*\(largest rate 1e\+308\)",
        ),
        (flows(1e308), r"flows\[0\]\.rate", "rates too large"),  # 2n * 1e308 overflows even alone
        (
            flows(5e-324),
            r"flows\[0\]\.rate",
            r"rate 5e-324 is below the smallest normal float 2\.2250738585072014e-308",
        ),
        (flows(1e-310), r"flows\[0\]\.rate", "rate 1e-310 is below the smallest normal float"),
        (flows(1e300, 1e-300), r"flows\[1\]\.rate", r"rate 1e-300 is more than 4\.49e\+307 times smaller"),
        (flows(10**400), r"flows\[0\]\.rate", "rate must be finite, got 1000000"),
    ],
)
def test_extreme_rates_are_refused(tmp_path, doc_flows, field, message):
    path = write(tmp_path, {**DOC, "flows": doc_flows})
    with pytest.raises(InstanceError, match=rf"^{path}: {field}: {message}"):
        read_instance(path)


def test_rates_at_the_edges_of_the_rule_are_accepted(tmp_path):
    big = sys.float_info.max / (2 * 3) / 2  # two equal rates: n * sum(S) = max / 2
    accepted = [
        flows(SMALLEST_RATE),
        flows(1e-300),
        flows(1e300, 1.0),
        flows(big, big),
        flows(1.0, 1.0 / MAX_RATE_RATIO),
    ]
    for doc_flows in accepted:
        inst = read_instance(write(tmp_path, {**DOC, "flows": doc_flows}))
        norm = inst.normalized
        assert norm.flows.max() <= 1.0 and np.isfinite(norm.sym_flows).all()
        positive = norm.flows[norm.flows > 0]
        assert (positive >= SMALLEST_RATE).all(), "normalisation must keep every rate a normal float"
        assert np.count_nonzero(norm.flows) == np.count_nonzero(inst.flows)


def test_subnormal_in_flow_matrix_names_row_and_column(tmp_path):
    doc = {**DOC, "flow_matrix": [[0, 1, 0], [0, 0, 5e-324], [0, 0, 0]]}
    path = write(tmp_path, doc)
    with pytest.raises(InstanceError, match=rf"^{path}: flow_matrix\[1\]\[2\]: rate 5e-324 is below"):
        read_instance(path)


def test_overflow_in_flow_matrix(tmp_path):
    doc = {**DOC, "flow_matrix": [[0, 1e308, 0], [1e308, 0, 0], [0, 0, 0]]}
    path = write(tmp_path, doc)
    with pytest.raises(InstanceError, match=rf"^{path}: flow_matrix\[0\]\[1\]: rates too large"):
        read_instance(path)


@pytest.mark.parametrize(
    ("requirements", "field", "message"),
    [
        ("0 1e308\n1e308 0", r"requirements\[0\]\[1\]", "rates too large"),
        ("0 5e-324\n0 0", r"requirements\[0\]\[1\]", "rate 5e-324 is below the smallest normal float"),
        (
            "0 1e300\n1e-300 0",
            r"requirements\[1\]\[0\]",
            "rate 1e-300 is more than 4.49e\\+307 times smaller than the largest requirement 1e\\+300",
        ),
        ("0 nan\n0 0", r"requirements\[0\]\[1\]", "rate must be finite, got nan"),
        ("0 -inf\n0 0", r"requirements\[0\]\[1\]", "rate must be finite, got -inf"),
        ("0 -1\n0 0", r"requirements\[0\]\[1\]", "rate must be non-negative, got -1.0"),
    ],
)
def test_ocst_extreme_requirements(tmp_path, requirements, field, message):
    path = write(tmp_path, f"2\n0 1\n1 0\n{requirements}\n", "x.txt")
    with pytest.raises(InstanceError, match=rf"^{path}: {field}: {message}"):
        read_ocst(path)


def test_ocst_diagonal_is_ignored(tmp_path):
    inst = read_ocst(write(tmp_path, "2\n0 1\n1 0\n7 2\n0 0\n", "x.txt"))
    assert inst.flows.tolist() == [[0.0, 2.0], [0.0, 0.0]]


# --------------------------------------------------------- bad files, 3 readers
def _read(kind: str, path: Path):
    if kind == "instance":
        return read_instance(path)
    if kind == "tree":
        return read_tree(path, Instance.create(NODES, EDGES))
    return read_ocst(path)


JSON_READERS = ["instance", "tree"]
ALL_READERS = ["instance", "tree", "ocst"]


@pytest.mark.parametrize("kind", JSON_READERS)
def test_deep_nesting(tmp_path, kind):
    path = write(tmp_path, "[" * 200_000 + "]" * 200_000)
    with pytest.raises(InstanceError, match=rf"^{path}: not valid JSON here: nested too deeply"):
        _read(kind, path)
    path = write(tmp_path, '{"nodes": ' + "[" * 200_000 + "]" * 200_000 + "}")
    with pytest.raises(InstanceError, match="nested too deeply"):
        _read(kind, path)


def test_nesting_that_json_accepts_gives_a_short_message(tmp_path):
    deep = "[" * 900 + "]" * 900
    path = write(tmp_path, '{"nodes": ["A", "B"], "edges": [["A", "B"]], "name": ' + deep + "}")
    with pytest.raises(InstanceError, match=r"name: expected a string, got \[\[\[\[\.\.\.\]\]\]\]$"):
        read_instance(path)
    path = write(tmp_path, '{"parent": {"A": null, "B": ' + deep + ', "C": "B"}}', "tree.json")
    with pytest.raises(InstanceError, match=r"parent\.B: unknown node \[\[\[\[\.\.\.\]\]\]\]$"):
        read_tree(path, Instance.create(NODES, EDGES))


@pytest.mark.parametrize("kind", ALL_READERS)
@pytest.mark.parametrize(
    ("content", "message"),
    [
        ('{"name": "caf\xe9"}'.encode("latin-1"), r"not UTF-8 text: byte 0xe9 at offset 13"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", r"not UTF-8 text: byte 0x89 at offset 0"),
        (b"\xff\xfe{\x00}\x00", r"not UTF-8 text: byte 0xff at offset 0"),  # UTF-16
    ],
)
def test_bad_bytes(tmp_path, kind, content, message):
    path = write(tmp_path, content)
    with pytest.raises(InstanceError, match=rf"^{path}: {message}$"):
        _read(kind, path)


@pytest.mark.parametrize("kind", JSON_READERS)
@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("", "empty file"),
        (" \n\t\n", "empty file"),
        (b"\x00\x00\x00", "not valid JSON: Expecting value at line 1 column 1"),
        ("1" * 5000, r"not valid JSON: Exceeds the limit \(4300 digits\)"),
        ('{"nodes": [1, 2,', "not valid JSON: Expecting value at line 1"),
    ],
)
def test_empty_and_broken_json(tmp_path, kind, content, message):
    path = write(tmp_path, content)
    with pytest.raises(InstanceError, match=rf"^{path}: {message}"):
        _read(kind, path)


def test_empty_ocst_file(tmp_path):
    path = write(tmp_path, "", "x.txt")
    with pytest.raises(InstanceError, match=rf"^{path}: n: empty file"):
        read_ocst(path)


@pytest.mark.parametrize("kind", ALL_READERS)
def test_not_a_file(tmp_path, kind):
    with pytest.raises(InstanceError, match=rf"^{tmp_path}: cannot read the \w+( file)?: it is a directory"):
        _read(kind, tmp_path)
    missing = tmp_path / "nope.json"
    with pytest.raises(InstanceError, match=rf"^{missing}: cannot read the \w+( file)?: no such file"):
        _read(kind, missing)
    if os.path.exists("/dev/null"):
        with pytest.raises(InstanceError, match=r"^/dev/null: cannot read the \w+( file)?: not a regular file"):
            _read(kind, Path("/dev/null"))


@pytest.mark.parametrize("kind", ALL_READERS)
def test_unreadable_file(tmp_path, kind, monkeypatch):
    path = write(tmp_path, json.dumps(DOC))

    def refuse(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", refuse)
    with pytest.raises(InstanceError, match=rf"^{path}: cannot read the \w+( file)?: Permission denied$"):
        _read(kind, path)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root reads every file")
def test_unreadable_file_for_real(tmp_path):
    path = write(tmp_path, json.dumps(DOC))
    path.chmod(0)
    with pytest.raises(InstanceError, match="Permission denied"):
        read_instance(path)


def test_utf8_bom_is_accepted(tmp_path):
    path = write(tmp_path, b"\xef\xbb\xbf" + json.dumps(DOC).encode())
    assert read_instance(path).nodes == tuple(NODES)


# ------------------------------------------------------------ the Python API
@pytest.mark.parametrize(
    ("flow_arg", "field", "message"),
    [
        (
            np.array([[0, 1 + 2j, 0], [0, 0, 0], [0, 0, 0]]),
            r"flows\[0\]\[1\]",
            r"rate must be a real number, got \(1\+2j\)",
        ),
        (np.zeros((3, 3), dtype=complex), "flows", "rates must be real numbers, got an array of complex128"),
        ({("A", "B"): 1 + 2j}, r"flows\[\('A', 'B'\)\]", r"rate must be a number, got \(1\+2j\)"),
        ({"AB": 1.0}, r"flows\['AB'\]", "expected a \\(source, target\\) pair as key, got 'AB'"),
        ({("A", "B", "C"): 1.0}, r"flows\[\('A', 'B', 'C'\)\]", "expected a \\(source, target\\) pair as key"),
        ({("A", "B"): True}, r"flows\[\('A', 'B'\)\]", "rate must be a number, got True"),
        ({("A", "B"): float("nan")}, r"flows\[\('A', 'B'\)\]", "rate must be finite, got nan"),
        ({("A", "B"): float("inf")}, r"flows\[\('A', 'B'\)\]", "rate must be finite, got inf"),
        ({("A", "B"): -1.0}, r"flows\[\('A', 'B'\)\]", "rate must be non-negative, got -1.0"),
        ({("A", "B"): "1"}, r"flows\[\('A', 'B'\)\]", "rate must be a number, got '1'"),
        ({("A", "B"): 1e308, ("B", "A"): 1e308}, r"flows\[0\]\.rate", "rates too large"),
        (np.ones((3, 3), dtype=bool), "flows", "rates must be real numbers, got an array of bool"),
        (np.array([["0", "1", "0"]] * 3), "flows", "rates must be real numbers, got an array of <U1"),
        (np.array([[0, -1.0, 0], [0, 0, 0], [0, 0, 0]]), r"flows\[0\]\[1\]", "rate must be non-negative, got -1.0"),
        (np.array([[0, np.inf, 0], [0, 0, 0], [0, 0, 0]]), r"flows\[0\]\[1\]", "rate must be finite, got inf"),
        (np.zeros((2, 2)), "flows", r"expected a 3 x 3 matrix, got shape \(2, 2\)"),
        ([[0, True, 0], [0, 0, 0], [0, 0, 0]], r"flows\[0\]\[1\]", "rate must be a number, got True"),
        ([[0, 1], [0, 0, 0], [0, 0, 0]], r"flows\[0\]", "expected 3 rates, got 2"),
        ([[0, 1, 0], [0, 0, 0]], "flows", r"expected 3 rows \(one per node\), got 2"),
        ([[0, None, 0], [0, 0, 0], [0, 0, 0]], r"flows\[0\]\[1\]", "rate must be a number, got None"),
        ("AB", "flows", "expected a mapping .* or an n x n matrix, got 'AB'"),
        (3.0, "flows", "expected a mapping"),
    ],
)
def test_create_refuses_bad_flows(flow_arg, field, message):
    with pytest.raises(InstanceError, match=rf"^<instance>: {field}: {message}"):
        Instance.create(NODES, EDGES, flows=flow_arg)


def test_create_takes_a_square_list_of_lists_as_a_matrix():
    rows = [[0, 1, 2.5], [0, 0, 3], [4, 0, 0]]
    inst = Instance.create(NODES, EDGES, flows=rows)
    assert inst.flows.tolist() == [[0.0, 1.0, 2.5], [0.0, 0.0, 3.0], [4.0, 0.0, 0.0]]
    assert np.array_equal(inst.flows, Instance.create(NODES, EDGES, flows=np.array(rows)).flows)
    assert not inst.flows.flags.writeable


def test_create_refuses_strings_for_sequences():
    with pytest.raises(InstanceError, match=r"^<instance>: nodes: expected a sequence of node ids, got 'ABC'"):
        Instance.create("ABC", EDGES)
    with pytest.raises(InstanceError, match=r"^<instance>: edges\[0\]: expected a pair \[u, v\], got 'AB'"):
        Instance.create(NODES, ["AB", "BC"])
    with pytest.raises(InstanceError, match=r"^<instance>: meta: expected a mapping, got 'x'"):
        Instance.create(NODES, EDGES, meta="x")


def test_create_accepts_numpy_ids():
    inst = Instance.create(np.arange(3), np.array([(0, 1), (1, 2)]), root=np.int64(1))
    assert inst.nodes == (0, 1, 2) and all(type(v) is int for v in inst.nodes) and inst.root == 1


@pytest.mark.parametrize(
    ("change", "field", "message"),
    [
        (lambda i: {"flows": -i.flows}, r"flows\[0\]\[1\]", "rate must be non-negative, got -1.0"),
        (lambda i: {"flows": i.flows * np.nan}, r"flows\[0\]\[0\]", "flow from a node to itself must be 0, got nan"),
        (
            lambda i: {"flows": i.flows + np.nan * np.ones((3, 3)) - np.diag([np.nan] * 3)},
            r"flows\[0\]\[0\]",
            "flow from a node to itself must be 0, got nan",
        ),
        (lambda i: {"flows": np.where(np.eye(3) > 0, 0, np.nan)}, r"flows\[0\]\[1\]", "rate must be finite, got nan"),
        (lambda i: {"flows": np.where(i.flows > 0, np.inf, 0.0)}, r"flows\[0\]\[1\]", "rate must be finite, got inf"),
        (lambda i: {"flows": i.flows * 1e307}, r"flows\[0\]\[2\]", "rates too large"),
        (lambda i: {"flows": np.eye(3)}, r"flows\[0\]\[0\]", "flow from a node to itself must be 0, got 1.0"),
        (lambda i: {"flows": np.zeros((2, 2))}, "flows", r"expected a 3 x 3 matrix, got shape \(2, 2\)"),
        (lambda i: {"flows": i.flows.astype(complex) * 1j}, r"flows\[0\]\[1\]", "rate must be a real number, got 1j"),
        (lambda i: {"root": "Z"}, "root", "unknown node 'Z'"),
        (lambda i: {"root": True}, "root", "unknown node True"),
        (lambda i: {"edges": ((0, 1), (0, 1))}, "edges", "not a spanning tree of the nodes: duplicate edge"),
        (lambda i: {"edges": ((0, 1), (1, 7))}, r"edges\[1\]", r"node index out of range 0\.\.2: \(1, 7\)"),
        (lambda i: {"edges": ((0, 1), ("B", "C"))}, r"edges\[1\]", "expected a pair of node indices"),
        (
            lambda i: {"edges": ((0, 1),)},
            "edges",
            "not a spanning tree of the nodes: a spanning tree on 3 nodes has 2 edges, got 1",
        ),
        (lambda i: {"nodes": ("A", "A", "C")}, r"nodes\[1\]", "duplicate node 'A'"),
        (lambda i: {"nodes": ("A", 2.5, "C")}, r"nodes\[1\]", "node id must be a string or an integer, got 2.5"),
        (lambda i: {"nodes": ("A", "B")}, r"edges\[1\]", r"node index out of range 0\.\.1: \(1, 2\)"),
        (lambda i: {"budgets": (1, 2)}, "budgets", r"expected 3 budgets in node order, got \(1, 2\)"),
        (lambda i: {"budgets": (1, 2, -1)}, "budgets.C", "budget must be non-negative, got -1"),
        (lambda i: {"budgets": (1, 2, 0.5)}, "budgets.C", "budget must be a non-negative integer or null, got 0.5"),
        (lambda i: {"budgets": (1, 2, 2**60)}, "budgets.C", r"budget must be at most 2\*\*53"),
        (lambda i: {"max_total_hops": -1}, "max_total_hops", "team movement budget must be non-negative, got -1"),
        (
            lambda i: {"max_total_hops": True},
            "max_total_hops",
            "team movement budget must be a non-negative integer or null, got True",
        ),
        (
            lambda i: {"max_total_hops": 1.5},
            "max_total_hops",
            "team movement budget must be a non-negative integer or null, got 1.5",
        ),
        (lambda i: {"max_degree": (1, 2)}, "max_degree", r"expected 3 degree limits in node order, got \(1, 2\)"),
        (lambda i: {"max_degree": (1, "x", None)}, "max_degree.B", "degree limit must be a non-negative integer"),
        (lambda i: {"max_degree": (1, -2, None)}, "max_degree.B", "degree limit must be non-negative, got -2"),
        (lambda i: {"name": None}, "name", "expected a string, got None"),
        (lambda i: {"meta": [1]}, "meta", r"expected a mapping, got \[1\]"),
    ],
)
def test_replace_revalidates(inst, change, field, message):
    with pytest.raises(InstanceError, match=rf"^x\.json: {field}: {message}"):
        dataclasses.replace(inst, **change(inst))


def test_replace_keeps_valid_changes_and_the_defaults(inst):
    assert dataclasses.replace(inst, max_degree=()).max_degree == (None, None, None)
    again = dataclasses.replace(inst, flows=[[0, 1, 0], [0, 0, 0], [0, 0, 0]], budgets=[1, None, 2])
    assert again.flows.dtype == np.float64 and not again.flows.flags.writeable
    assert again.budgets == (1, None, 2) and isinstance(again.budgets, tuple)
    assert dataclasses.replace(inst, root="C").root == "C"
    assert inst.normalized.flows.max() == 1.0 and inst.normalized.flow_scale == 1.0


def test_writable_input_array_is_copied():
    rates = np.zeros((3, 3))
    rates[0, 1] = 1.0
    inst = Instance.create(NODES, EDGES, flows=rates)
    rates[0, 1] = -5.0
    assert inst.flows[0, 1] == 1.0
    replaced = dataclasses.replace(inst, flows=rates * -1)
    assert replaced.flows[0, 1] == 5.0


def test_a_team_too_large_is_refused_before_any_matrix_is_built(tmp_path):
    from milp_topo.core.instance.instance import MAX_NODES

    n = MAX_NODES + 1
    path = tmp_path / "huge.json"
    path.write_text(json.dumps({"nodes": list(range(n)), "edges": [[i, i + 1] for i in range(n - 1)]}))
    with pytest.raises(InstanceError, match=rf"huge.json: nodes: {n} nodes: at most {MAX_NODES} are supported"):
        read_instance(path)


# ------------------------------------------------- command-line numbers and pictures (issue 19 item 8)
def _one_line_error(capsys, argv) -> str:
    from milp_topo.cli.main import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("mission", [None, "explore-converge-split"])
@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--hmax", "99999999999999999999", "--hmax: at most 2**53 = 9007199254740992, got 99999999999999999999"),
        ("--hmax", str(2**53 + 1), f"--hmax: at most 2**53 = 9007199254740992, got {2**53 + 1}"),
        ("--hmax", "9" * 5000, "--hmax: far too many digits: 999999999999...999999 (5000 characters)"),
        ("--seed", str(10**25), f"--seed: at most 2**53 = 9007199254740992, got {10**25} (an integer JSON keeps"),
        ("--nodes", "99999999999999999999", "--nodes: at most 5000, got 99999999999999999999"),
        ("--nodes", "x" * 80, "--nodes: expected an integer, got 'xxxxxxxxxxxx...xxxxxx (80 characters)'"),
    ],
)
def test_absurd_generate_numbers_are_one_line_errors(tmp_path, capsys, mission, flag, value, message):
    out = tmp_path / "g.json"
    kind = ["--traffic", "uniform"] if mission is None else ["--mission", mission]
    argv = ["generate", *kind, "--nodes", "5", "-o", str(out), flag, value]
    err = _one_line_error(capsys, argv)
    assert err.startswith(f"milp-topo: error: {message}"), err
    assert len(err) < 300 and not out.exists()


def test_the_largest_budget_cap_is_accepted(tmp_path, capsys):
    from milp_topo.cli.main import main

    out = tmp_path / "g.json"
    argv = ["generate", "--traffic", "uniform", "--nodes", "4", "--hmax", str(2**53), "--budget-model", "max"]
    assert main([*argv, "-o", str(out)]) == 0
    assert read_instance(out).budgets == (2**53,) * 4


@pytest.fixture
def pareto_files(tmp_path, paper_example_path):
    """A copy of the paper example whose flows are in a .npy side file, and an OCST file named like a picture."""
    inst = read_instance(paper_example_path)
    doc = tmp_path / "inst.json"
    inst.to_json(doc, flows_as="npy")
    ocst = tmp_path / "rates.png"
    ocst.write_text("3\n0 1 1\n1 0 1\n1 1 0\n0 1 2\n1 0 3\n2 3 0\n")
    return doc, tmp_path / "inst.flows.npy", ocst


def _contents(*paths):
    return [p.read_bytes() for p in paths]


@pytest.mark.parametrize(
    ("plot", "message"),
    [
        ("frontier.txt", "--plot: '{plot}' has extension .txt; the picture's format is its extension: "),
        ("frontier.foo", "--plot: '{plot}' has extension .foo"),
        ("frontier", "--plot: '{plot}' has no extension"),
        ("frontier.pgf", "--plot: '{plot}' has extension .pgf"),
        ("{side}", "--plot: '{plot}' has extension .npy"),
        ("{doc}", "--plot: '{plot}' has extension .json"),
        ("{dir}/nowhere/f.png", "--plot: directory '{dir}/nowhere' does not exist"),
        ("{dir}/sub.png", "--plot: '{plot}' is a directory"),
    ],
)
def test_pareto_plot_paths_are_checked_before_any_work(tmp_path, capsys, pareto_files, plot, message):
    doc, side, ocst = pareto_files
    (tmp_path / "sub.png").mkdir()
    plot = plot.format(side=side, doc=doc, dir=tmp_path)
    if "/" not in plot:
        plot = str(tmp_path / plot)
    before = _contents(doc, side, ocst)
    err = _one_line_error(capsys, ["pareto", str(doc), "--plot", plot])
    assert err.startswith("milp-topo: error: " + message.format(plot=plot, dir=tmp_path)), err
    assert _contents(doc, side, ocst) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([doc.name, side.name, ocst.name, "sub.png"])


def test_pareto_plot_never_overwrites_an_input_or_the_csv(tmp_path, capsys, pareto_files):
    doc, side, ocst = pareto_files
    before = _contents(doc, side, ocst)
    err = _one_line_error(capsys, ["pareto", str(ocst), "--format", "ocst", "--root", "0", "--plot", str(ocst)])
    assert err == f"milp-topo: error: --plot: {str(ocst)!r} is an input file; refusing to overwrite it\n"
    both = tmp_path / "both.png"
    err = _one_line_error(capsys, ["pareto", str(doc), "-o", str(both), "--plot", f"{tmp_path}/./both.png"])
    assert "is also the file of -o; give two files" in err and not both.exists()
    assert _contents(doc, side, ocst) == before
