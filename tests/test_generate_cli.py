"""``milp-topo generate``: files that read back as make_instance's instance, and one-line errors."""

from __future__ import annotations

import os

import numpy as np
import pytest

from milp_topo import read_instance
from milp_topo.cli.main import main
from milp_topo.generators.patterns import TRAFFIC_KINDS, make_instance


def _same(a, b) -> bool:
    return (
        a.nodes == b.nodes
        and a.edges == b.edges
        and a.root == b.root
        and a.budgets == b.budgets
        and np.array_equal(a.flows, b.flows)
        and a.meta == b.meta
        and a.name == b.name
        and a.max_total_hops == b.max_total_hops
        and a.max_degree == b.max_degree
    )


@pytest.mark.parametrize("traffic", TRAFFIC_KINDS)
def test_file_reads_back_as_make_instance(tmp_path, capsys, traffic):
    out = tmp_path / f"{traffic}.json"
    assert main(["generate", "--traffic", traffic, "--nodes", "12", "--hmax", "3", "--seed", "4", "-o", str(out)]) == 0
    tree = "geometric" if traffic == "gravity" else "uniform"  # the command's default tree
    assert _same(read_instance(out), make_instance(traffic, 12, seed=4, hmax=3, tree=tree))
    line = capsys.readouterr().out
    assert line.startswith(f"wrote {out}: {traffic} traffic, 12 nodes, {tree} tree")
    assert not [p for p in os.listdir(tmp_path) if p != out.name]  # no temporary file left


def test_every_option(tmp_path):
    out = tmp_path / "x.json"
    argv = ["generate", "--traffic", "teams", "--nodes", "9", "--hmax", "unlimited", "--tree", "recursive"]
    assert main([*argv, "--seed", "11", "--budget-model", "max", "-o", str(out)]) == 0
    want = make_instance("teams", 9, seed=11, hmax=None, tree="recursive", budget_model="max")
    assert _same(read_instance(out), want)
    out2 = tmp_path / "y.json"
    argv = ["generate", "--traffic", "hotspot", "--nodes", "9", "--hmax", "2", "--budget-model", "max"]
    assert main([*argv, "-o", str(out2)]) == 0
    got = read_instance(out2)
    assert got.budgets == (2,) * 9
    assert _same(got, make_instance("hotspot", 9, seed=0, hmax=2, budget_model="max"))


def test_defaults_are_seed_0_unlimited_budgets(tmp_path):
    out = tmp_path / "d.json"
    assert main(["generate", "--traffic", "uniform", "--nodes", "6", "-o", str(out)]) == 0
    assert _same(read_instance(out), make_instance("uniform", 6, seed=0, hmax=None))


def test_refuses_to_overwrite_unless_forced(tmp_path, capsys):
    out = tmp_path / "inst.json"
    out.write_text("keep me")
    argv = ["generate", "--traffic", "uniform", "--nodes", "5", "-o", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == f"milp-topo: error: -o: {out} exists; pass --force to overwrite it\n"
    assert out.read_text() == "keep me"
    assert main([*argv, "--force"]) == 0
    assert _same(read_instance(out), make_instance("uniform", 5, seed=0, hmax=None))
    assert sorted(os.listdir(tmp_path)) == ["inst.json"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--traffic", "bursty", "--nodes", "5"], "--traffic: unknown traffic pattern 'bursty' (choose from uniform,"),
        (["--traffic", "teams", "--nodes", "five"], "--nodes: expected an integer, got 'five'"),
        (["--traffic", "teams", "--nodes", "0"], "--nodes: must be at least 1, got 0"),
        (["--traffic", "teams", "--nodes", "5001"], "--nodes: at most 5000, got 5001"),
        (["--traffic", "teams", "--nodes", "5", "--seed", "-1"], "--seed: must be at least 0, got -1"),
        (["--traffic", "teams", "--nodes", "5", "--seed", "x"], "--seed: expected an integer, got 'x'"),
        (["--traffic", "teams", "--nodes", "5", "--hmax", "-2"], "--hmax: must be at least 0, got -2"),
        (["--traffic", "teams", "--nodes", "5", "--hmax", "1.5"], "--hmax: expected an integer, got '1.5'"),
        (["--traffic", "teams", "--nodes", "5", "--tree", "star"], "--tree: unknown tree kind 'star'"),
        (["--traffic", "teams", "--nodes", "5", "--budget-model", "half"], "--budget-model: unknown budget model"),
    ],
)
def test_bad_options_are_one_line_errors(tmp_path, capsys, args, message):
    out = tmp_path / "x.json"
    assert main(["generate", *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"milp-topo: error: {message}")
    assert err.count("\n") == 1
    assert not out.exists()


def test_unwritable_outputs(tmp_path, capsys):
    argv = ["generate", "--traffic", "uniform", "--nodes", "4", "-o"]
    assert main([*argv, str(tmp_path)]) == 2
    assert capsys.readouterr().err == f"milp-topo: error: -o: {str(tmp_path)!r} is a directory\n"
    missing = tmp_path / "no" / "such" / "x.json"
    assert main([*argv, str(missing)]) == 2
    err = capsys.readouterr().err
    assert err == f"milp-topo: error: -o: directory {str(missing.parent)!r} does not exist\n"


def test_help_names_every_pattern_and_tree(capsys):
    with pytest.raises(SystemExit) as info:
        main(["generate", "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    for word in (*TRAFFIC_KINDS, "recursive", "geometric", "--force", "--budget-model", "unlimited"):
        assert word in text
