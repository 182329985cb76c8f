"""Messages that say it once, plainly (issue 30, item 9).

``solve nofile.json`` names the file once (no ``<file>:`` and no second quoted
copy); the format of an instance is told by its content, not its extension, and a
file of neither format says which formats were tried.
"""

from __future__ import annotations

import json
import shutil

import pytest

from milp_topo.cli.main import main
from milp_topo.core.instance.formats import detect_format
from milp_topo.errors import InstanceError

OCST = "/work/shared/benchmarks/ocst/Berry_6.txt"


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_missing_file_is_named_once(capsys, tmp_path):
    missing = tmp_path / "nofile.json"
    code, out, err = run(capsys, "solve", missing)
    assert code == 2 and out == ""
    assert err == f"milp-topo: error: {missing}: cannot read the instance: no such file\n"
    assert err.count("nofile.json") == 1 and "<file>" not in err


@pytest.mark.parametrize("command", [["evaluate"], ["plan"]])
def test_a_missing_tree_file_is_named_once(capsys, tmp_path, paper_example_path, command):
    missing = tmp_path / "tree.json"
    code, _, err = run(capsys, *command, paper_example_path, missing)
    assert code == 2 and err == f"milp-topo: error: {missing}: cannot read the tree: no such file\n"


def test_a_file_of_neither_format_says_what_was_tried(capsys, tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("# milp_topo\n\nA package.\n")
    code, _, err = run(capsys, "solve", readme)
    assert code == 2 and len(err.splitlines()) == 1
    assert "tried JSON" in err and "OCST" in err and "'# milp_topo'" in err and "--format" in err
    assert "expected the node count" not in err  # not the OCST reader's complaint
    # forced, the format's own reader speaks
    code, _, err = run(capsys, "solve", readme, "--format", "ocst")
    assert code == 2 and "n: expected the node count, got '#'" in err


def test_the_format_is_told_by_the_content(capsys, tmp_path, paper_example_path):
    as_text = tmp_path / "paper.txt"  # a JSON instance under another extension
    shutil.copy(paper_example_path, as_text)
    code, out, _ = run(capsys, "solve", as_text, "--json")
    assert code == 0 and json.loads(out)["objective"] == pytest.approx(1.85)
    if not shutil.os.path.exists(OCST):
        pytest.skip("the shared OCST benchmarks are not on this machine")
    as_dat = tmp_path / "berry"  # an OCST file without its extension
    shutil.copy(OCST, as_dat)
    code, out, _ = run(capsys, "solve", as_dat, "--root", "0", "--json")
    assert code == 0 and json.loads(out)["n"] == 6


def test_detect_format(tmp_path):
    broken = tmp_path / "broken.json"
    broken.write_text("[1, 2]")
    assert detect_format(broken) == "json"  # its reader says what is wrong
    ocst = tmp_path / "x.json"
    ocst.write_text("\ufeff 2\n0 1\n1 0\n0 1\n1 0\n")
    assert detect_format(ocst) == "ocst"
    empty = tmp_path / "empty.txt"
    empty.write_text("  \n")
    with pytest.raises(InstanceError, match=r"empty\.txt: empty file \(expected a JSON instance or an OCST file\)$"):
        detect_format(empty)
    with pytest.raises(InstanceError, match=r"cannot read the instance: it is a directory$"):
        detect_format(tmp_path)
