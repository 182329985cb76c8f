"""Every output path of every command against every file it reads, and the atomic writes.

Issue 28 item 1: ``-o`` (and ``--plot``/``--animate``) overwrote an instance's own
``flow_matrix`` side file; a tree file and a mission's phase files are inputs too.
Items 9 and 10, and the smaller ones: pictures are checked up front and written
atomically like ``-o``; a full disk is one line, the old file kept and no file
left behind; files follow the umask and keep an existing file's mode.
"""

from __future__ import annotations

import errno
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from milp_topo.cli.main import main
from milp_topo.core import atomic_files
from milp_topo.experiments.run import plan_tasks, run_experiment
from milp_topo.generators.patterns import make_instance
from milp_topo.mission.generate import make_mission


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """Instances with side files, a tree file, missions with phase files, a results file."""
    d = tmp_path_factory.mktemp("inputs")
    inst = make_instance("uniform", 6, seed=3, hmax=2)
    doc = inst.to_dict(flows_as="matrix")
    np.save(d / "rates.npy", np.asarray(doc.pop("flow_matrix"), dtype=np.float64))
    (d / "inst.json").write_text(json.dumps({**doc, "flow_matrix": "rates.npy"}))
    np.savetxt(d / "rates.csv", np.load(d / "rates.npy"), delimiter=",")
    (d / "instc.json").write_text(json.dumps({**doc, "flow_matrix": "rates.csv"}))
    edges = [[inst.nodes[u], inst.nodes[v]] for u, v in inst.edges]
    for name in ("tree.json", "tree.png", "tree.gif"):  # a tree file is JSON whatever its name
        (d / name).write_text(json.dumps({"edges": edges}))
    mission = make_mission("explore-converge-split", 5, seed=1, hmax=2)
    flows = []
    for t, phase in enumerate(mission["phases"]):
        m = np.zeros((5, 5))
        for f in phase.pop("flows"):
            m[f["source"], f["target"]] = f["rate"]
        flows.append(m)
        if t == 0:
            np.save(d / "p0.npy", m)
            phase["flow_matrix"] = "p0.npy"
        else:
            np.savetxt(d / f"p{t}.csv", m, delimiter=",")
            phase["flow_matrix"] = f"p{t}.csv"
    (d / "m.json").write_text(json.dumps(mission))
    np.save(d / "all.npy", np.stack(flows))
    for phase in mission["phases"]:
        phase["flow_matrix"] = "all.npy"
    (d / "m3.json").write_text(json.dumps(mission))
    run_experiment(plan_tasks(sizes=[3], hmax=[1], instances=1, methods=["initial"]), out=d / "r.csv", workers=1)
    return d


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


# (command line with FOLDER/..., the flag whose value is the input, the inputs tried)
CASES = [
    (["solve", "inst.json"], "-o", ["inst.json", "rates.npy"]),
    (["solve", "instc.json"], "-o", ["instc.json", "rates.csv"]),
    (["solve", "inst.json", "--root", "best"], "-o", ["rates.npy"]),
    (["evaluate", "inst.json", "tree.json"], "-o", ["inst.json", "rates.npy", "tree.json"]),
    (["certify", "inst.json"], "-o", ["inst.json", "rates.npy"]),
    (["plan", "inst.json", "tree.json"], "-o", ["inst.json", "rates.npy", "tree.json"]),
    (["plan", "inst.json", "tree.png"], "--draw", ["tree.png", "rates.npy", "inst.json"]),
    (["plan", "inst.json", "tree.png"], "--frames", ["tree.png"]),
    (["plan", "inst.json", "tree.gif"], "--animate", ["tree.gif", "rates.npy"]),
    (["pareto", "inst.json", "--method", "greedy"], "-o", ["inst.json", "rates.npy"]),
    (["pareto", "instc.json", "--method", "greedy"], "--plot", ["rates.csv", "instc.json"]),
    (["mission", "m.json", "--method", "greedy"], "-o", ["m.json", "p0.npy", "p1.csv", "p2.csv"]),
    (["mission", "m.json", "--method", "greedy"], "--plot", ["p0.npy", "p1.csv"]),
    (["mission", "m3.json", "--method", "greedy"], "-o", ["all.npy", "m3.json"]),
    (["mission", "m3.json", "--method", "greedy"], "--animate", ["all.npy"]),
    (["report", "r.csv", "--out", "rep"], "--paper-comparison", ["r.csv"]),
]


def _argv(folder: Path, words: list[str]) -> list[str]:
    return [str(folder / w) if (folder / w).exists() or w in ("rep",) else w for w in words]


@pytest.mark.parametrize(("words", "flag", "inputs"), CASES, ids=lambda x: x if isinstance(x, str) else None)
def test_no_output_may_name_an_input(folder, capsys, words, flag, inputs):
    for name in inputs:
        before = _snapshot(folder)
        code = main([*_argv(folder, words), flag, str(folder / name)])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and err.startswith("milp-topo: error: "), (name, err)
        assert _snapshot(folder) == before, name  # nothing written, nothing replaced
        picture = flag in ("--draw", "--frames", "--plot") and Path(name).suffix in (".png",)
        if flag in ("-o", "--paper-comparison") or picture or (flag == "--animate" and name.endswith(".gif")):
            assert "is an input file; refusing to overwrite it" in err, err
            assert err.startswith(f"milp-topo: error: {flag}: "), err  # the flag that names it, never "-o:" for --plot


def test_an_input_reached_through_a_link_is_an_input_too(folder, tmp_path, capsys):
    link = tmp_path / "link.npy"
    link.symlink_to(folder / "rates.npy")
    hard = tmp_path / "hard.npy"
    os.link(folder / "rates.npy", hard)
    for out in (link, hard):
        assert main(["solve", str(folder / "inst.json"), "-o", str(out)]) == 2
        assert "is an input file" in capsys.readouterr().err


@pytest.mark.parametrize(
    "words",
    [
        ["plan", "inst.json", "tree.json", "-o", "OUT.png", "--draw", "OUT.png"],
        ["plan", "inst.json", "tree.json", "--draw", "OUT.png", "--frames", "OUT.png"],
        ["pareto", "inst.json", "--method", "greedy", "-o", "OUT.png", "--plot", "OUT.png"],
        ["mission", "m.json", "--method", "greedy", "-o", "OUT.png", "--plot", "OUT.png"],
        ["mission", "m.json", "--method", "greedy", "--plot", "OUT.gif", "--animate", "OUT.gif"],
    ],
)
def test_two_outputs_of_one_command_naming_one_path_are_refused(folder, tmp_path, capsys, words):
    argv = [str(tmp_path / w) if w.startswith("OUT") else w for w in _argv(folder, words)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "give two files" in err and err.count("\n") == 1
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("flag", "name", "words"),
    [
        ("--plot", "x.nosuchext", "has extension .nosuchext"),
        ("--plot", "noext", "has no extension"),
        ("--animate", "x.xyz", "written as a GIF"),
        ("--animate", "x.png", "written as a GIF"),
    ],
)
def test_mission_pictures_are_checked_before_the_mission(folder, tmp_path, capsys, flag, name, words):
    assert main(["mission", str(folder / "m.json"), "--method", "greedy", flag, str(tmp_path / name)]) == 2
    captured = capsys.readouterr()
    assert words in captured.err and captured.out == ""  # refused before any phase was planned
    assert not list(tmp_path.iterdir())


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_new_files_follow_the_umask_and_existing_ones_keep_their_mode(folder, tmp_path, capsys, mask):
    old = os.umask(mask)
    try:
        out, pic = tmp_path / "new.json", tmp_path / "new.png"
        assert (
            main(["plan", str(folder / "inst.json"), str(folder / "tree.json"), "-o", str(out), "--draw", str(pic)])
            == 0
        )
        assert _mode(out) == 0o666 & ~mask and _mode(pic) == 0o666 & ~mask
        for path in (out, pic):
            path.chmod(0o664)
        assert (
            main(["plan", str(folder / "inst.json"), str(folder / "tree.json"), "-o", str(out), "--draw", str(pic)])
            == 0
        )
        assert _mode(out) == 0o664 and _mode(pic) == 0o664
        gen = tmp_path / "g.json"
        assert main(["generate", "--traffic", "uniform", "--nodes", "4", "-o", str(gen)]) == 0
        assert _mode(gen) == 0o666 & ~mask
    finally:
        os.umask(old)
    capsys.readouterr()


def _full_disk(monkeypatch):
    """Every write through the atomic writer fails as a full disk does (at the flush to disk)."""

    def fsync(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(atomic_files.os, "fsync", fsync)


@pytest.mark.parametrize(
    ("words", "flag", "name"),
    [
        (["pareto", "inst.json", "--method", "greedy"], "-o", "p.csv"),
        (["pareto", "inst.json", "--method", "greedy"], "--plot", "p.png"),
        (["mission", "m.json", "--method", "greedy"], "--plot", "p.png"),
        (["mission", "m.json", "--method", "greedy"], "--animate", "p.gif"),
        (["mission", "m.json", "--method", "greedy"], "-o", "p.json"),
        (["solve", "inst.json"], "-o", "p.json"),
        (["plan", "inst.json", "tree.json"], "--draw", "p.png"),
        (["plan", "inst.json", "tree.json"], "--frames", "p.png"),
        (["plan", "inst.json", "tree.json"], "--animate", "p.gif"),
        (["generate", "--traffic", "uniform", "--nodes", "4", "--force"], "-o", "p.json"),
    ],
)
@pytest.mark.parametrize("existing", [True, False])
def test_a_full_disk_is_one_line_the_old_file_kept_no_file_left(
    folder, tmp_path, capsys, monkeypatch, words, flag, name, existing
):
    target = tmp_path / name
    if existing:
        target.write_bytes(b"the old file")
    _full_disk(monkeypatch)
    assert main([*_argv(folder, words), flag, str(target)]) == 2
    err = capsys.readouterr().err
    assert err == f"milp-topo: error: {flag}: cannot write {str(target)!r}: No space left on device\n"
    assert [p.name for p in tmp_path.iterdir()] == ([name] if existing else [])  # no temporary file left
    if existing:
        assert target.read_bytes() == b"the old file"


def test_experiment_on_a_full_disk_is_one_line(tmp_path, capsys, monkeypatch):
    from milp_topo.experiments import writing

    def write(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    out = tmp_path / "e.csv"
    monkeypatch.setattr(writing.os, "write", write)
    argv = ["experiment", "sweep", "--sizes", "3", "--instances", "1", "--methods", "initial", "--workers", "1"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("milp-topo: error: --out: cannot write") and "No space left" in err and err.count("\n") == 1
    assert not out.exists()  # no empty file left


@pytest.mark.parametrize(
    "words",
    [["solve", "inst.json"], ["mission", "m.json", "--method", "greedy"], ["evaluate", "inst.json", "tree.json"]],
)
def test_stdout_on_a_full_device_is_one_line(folder, words):
    with open("/dev/full", "w") as full:
        proc = subprocess.run(
            [sys.executable, "-m", "milp_topo", *_argv(folder, words)],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == "milp-topo: error: stdout: cannot write the output: No space left on device\n"
