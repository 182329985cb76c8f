"""Prefix labels in one format at any fan-out (issue 30, item 6).

A node with ten or more children used to switch the labels of one column from
digit strings (``019``) to dots (``0.1.10``); every printed label is now dotted,
in the text report, the JSON, the plan and the pictures alike.
"""

from __future__ import annotations

import json
import re

import numpy as np

from milp_topo import Instance, evaluate, format_label, solve
from milp_topo.cli.main import main

DOTTED = re.compile(r"0(\.[1-9]\d*)*")


def _wide_instance() -> Instance:
    """A root with twelve children, two of which must move under the first (flows pull them there)."""
    nodes = list(range(13))
    edges = [(0, v) for v in range(1, 13)]
    flows = {(1, 11): 5.0, (1, 12): 5.0, (11, 12): 1.0, (3, 4): 0.1}
    return Instance.create(nodes, edges, flows=flows, default_budget=2, root=0, name="wide")


def _parse(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in text.split("."))


def test_format_label_is_dotted_and_reads_back():
    for label in [(0,), (0, 1), (0, 1, 1, 1), (0, 10), (0, 1, 10, 2), (0, 12, 3)]:
        text = format_label(label)
        assert DOTTED.fullmatch(text) and _parse(text) == label


def test_every_label_of_a_wide_tree_has_one_format():
    inst = _wide_instance()
    ev = evaluate(inst, np.array([-1] + [0] * 12))
    labels = [format_label(x) for x in ev.labels]
    assert "0.1" in labels and "0.10" in labels and "0.12" in labels
    assert all(DOTTED.fullmatch(x) for x in labels)
    assert len(set(labels)) == len(labels)


def test_solve_text_json_and_plan_print_dotted_labels(capsys, tmp_path):
    inst = _wide_instance()
    path = tmp_path / "wide.json"
    path.write_text(json.dumps(inst.to_dict()))
    assert main(["solve", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["moves"] and all(DOTTED.fullmatch(x) for x in doc["labels"].values())
    for move in doc["moves"]:
        for key in ("anchor_label", "initial_label", "desired_label"):
            assert DOTTED.fullmatch(move[key]), move
    assert main(["solve", str(path)]) == 0
    text = capsys.readouterr().out
    table = text[text.index("moving nodes") :].splitlines()[2:]
    cells = [c for row in table for c in row.split()[2:5]]
    assert cells and all(DOTTED.fullmatch(c) for c in cells), cells
    assert main(["plan", str(path)]) == 0
    plan = capsys.readouterr().out
    shown = re.findall(r"\[([\d.]+)\]", plan) + re.findall(r"now ([\d.]+)", plan)
    assert shown and all(DOTTED.fullmatch(x) for x in shown), shown


def test_the_picture_labels_are_dotted():
    from milp_topo.plan.draw import draw_trees

    sol = solve(_wide_instance())
    fig = draw_trees(sol)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts if "\n" in t.get_text()]
    assert texts and all(DOTTED.fullmatch(t.split("\n")[1]) for t in texts)
