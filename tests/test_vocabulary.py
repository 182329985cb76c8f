"""One vocabulary (issue 19, item 3): the status table, the help texts, the JSON, the CSV and the text report.

``Status`` and ``Termination`` (``core/contract/result.py``) are the words; the README's and
``models/architecture.md``'s status tables and ``solve --help`` must name every one
and no stale one; ``evaluate`` computes ``solve``'s bound and says ``optimal`` when
that bound meets the tree, as the table says; a tree a bound proves prints as such,
never as ``optimal (time_limit)`` or ``optimal (completed)``.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import pytest

from milp_topo import read_instance, read_tree, solve
from milp_topo.cli.commands._common import BOUND_TEXT, TERMINATION_TEXT, status_text
from milp_topo.cli.main import build_parser, main
from milp_topo.core.bounds.cascade import BOUNDS
from milp_topo.core.contract.result import Status, Termination
from milp_topo.core.contract.solution import settle
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.registry import METHODS

ROOT = Path(__file__).resolve().parents[1]
# "status time_limit", "status `bound`", ...: statuses that are now terminations or reference rows.
SOLUTION_KEYS = (
    "instance",
    "status",
    "termination",
    "method",
    "root",
    "n",
    "objective",
    "initial_objective",
    "lower_bound",
    "gap",
    "unconstrained_optimum",
    "reduction",
    "feasible",
    "moved_nodes",
    "total_hops",
    "parent",
    "labels",
    "moves",
    "solve_seconds",
)
STALE = re.compile(r"(?<!old )status\W{0,3}(time_limit|bound)\b|`status` is [^.]*?(?:, | or )`(time_limit|bound)` \(")


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def status_table(path: Path, heading: str) -> list[tuple[str, str]]:
    """(status cell, termination cell) of each row of the Markdown table under ``heading``."""
    text = path.read_text(encoding="utf-8")
    section = text[text.index(heading) :]
    lines = []
    for line in section.split("\n")[1:]:
        if line.startswith("#") or (lines and not line.startswith("|")):
            break
        if line.startswith("|"):
            lines.append(line)
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]  # past the header and ---
    return [(cells[0], cells[-1]) for cells in rows]


def command_helps() -> dict[str, str]:
    """The full ``--help`` text of every command."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: p.format_help() for name, p in sub.choices.items()}


@pytest.mark.parametrize(
    ("path", "heading"),
    [
        (ROOT / "README.md", "### Status and termination"),
        (ROOT / "models" / "architecture.md", "## Status and termination"),
    ],
)
def test_status_tables_name_every_status_and_termination(path, heading):
    rows = status_table(path, heading)
    assert [cell for cell, _ in rows] == [f"`{s}`" for s in Status]
    terminations = " ".join(cell for _, cell in rows)
    for t in Termination:
        assert f"`{t}`" in terminations, (path.name, t)
    assert "optimal_by" in rows[0][1]  # optimal with any termination: by a bound


def _listed(text: str, before: str, after: str) -> list[str]:
    """The comma-separated words between ``before`` and ``after`` in ``text`` (whitespace folded)."""
    flat = " ".join(text.split())
    m = re.search(re.escape(before) + r"(.*?)" + re.escape(after), flat)
    assert m, (before, after)
    return [w.strip() for w in m.group(1).split(",")]


def _option_help(command: str, flag: str) -> str:
    """The help text of one option of one command, as argparse holds it."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    action = next(a for a in sub.choices[command]._actions if flag in a.option_strings)
    return action.help


def test_solve_help_names_every_word_and_no_stale_one():
    """The description's two lists are exactly the enums; ``--method`` lists exactly the registry.

    The words are read from where the help says them (the sentence naming the
    statuses, the ``--method`` option's "one of ..." list), not searched anywhere
    in the text: "milp" or "best" appear in every help text whatever it lists.
    """
    helps = command_helps()
    statuses = _listed(helps["solve"], "The status says what was found (", ")")
    terminations = _listed(helps["solve"], "the termination why the method stopped (", ")")
    assert statuses == [str(s) for s in Status]
    assert terminations == [str(t) for t in Termination]
    for name, text in helps.items():
        assert not STALE.search(" ".join(text.split())), (name, STALE.search(" ".join(text.split())))
    public = {"milp", "bnb", "brute", "greedy", "paper-bnb", "local", "lns"}
    for command, after in (("solve", " (default milp):"), ("plan", " (default milp; not with TREE)")):
        listed = _listed(_option_help(command, "--method"), "one of ", after)
        assert listed == list(METHODS) and public <= set(listed), (command, listed)
        root = " ".join(_option_help(command, "--root").split())
        assert "'random' (seeded)" in root and "'best' (" in root, (command, root)
    summaries = " ".join(_option_help("solve", "--method").split())
    for method, spec in METHODS.items():
        assert f"{method}: {' '.join(spec.summary.split())}" in summaries, method


@pytest.mark.parametrize("page", ["README.md", "models/architecture.md", "models/experiments.md"])
def test_no_stale_status_word_in_the_documents(page):
    text = " ".join((ROOT / page).read_text(encoding="utf-8").split())
    assert not STALE.search(text), STALE.search(text)


def test_the_text_words_cover_every_termination_and_bound_source():
    assert set(TERMINATION_TEXT) == set(Termination)
    assert {stage.source for stage in BOUNDS} | {"method"} <= set(BOUND_TEXT)


def test_a_tree_proven_by_a_bound_after_its_time_limit_prints_as_such(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    ev = evaluate(inst, read_tree(paper_final_path, inst)[0])
    sol = settle(
        method="milp",
        termination=Termination.TIME_LIMIT,
        evaluation=ev,
        bound=ev.cost,
        unconstrained_optimum=1.25,
        seconds=1.0,
        info={"bound_source": "budget_aware"},
    )
    assert sol.status == Status.OPTIMAL and sol.info["optimal_by"] == "bound"
    assert status_text(sol) == "optimal (proven by the budget-aware bound; the method stopped on its time limit)"
    unproven = settle(
        method="milp",
        termination=Termination.TIME_LIMIT,
        evaluation=ev,
        bound=0.9 * ev.cost,
        unconstrained_optimum=1.25,
        seconds=1.0,
        info={"bound_source": "budget_aware"},
    )
    assert status_text(unproven) == "feasible (time_limit)"


def test_local_at_gap_zero_says_which_bound_proves_it(capsys, paper_example_path):
    code, out, _ = run(capsys, "solve", paper_example_path, "--method", "local")
    assert code == 0 and "gap 0.00%" in out
    assert "optimal (completed)" not in out
    assert "status    optimal (proven by the budget-aware bound; the method ran to its end)" in out


def test_evaluate_says_optimal_when_the_bound_meets_the_tree(capsys, paper_example_path, paper_final_path):
    code, out, _ = run(capsys, "evaluate", paper_example_path, paper_final_path)
    assert code == 0 and "status    optimal (proven by the budget-aware bound)" in out
    code, out, _ = run(capsys, "evaluate", paper_example_path, paper_final_path, "--json")
    doc = json.loads(out)
    assert (doc["status"], doc["termination"], doc["optimal_by"]) == ("optimal", "completed", "bound")
    assert doc["gap"] == 0 and doc["lower_bound"] == pytest.approx(1.85)
    _, solved, _ = run(capsys, "solve", paper_example_path, "--json")
    # the keys every solve has (the method's extras aside) are evaluate's keys too
    common = set(SOLUTION_KEYS) | {"bound_source", "total_seconds"}
    assert common <= set(json.loads(solved)) and common <= set(doc)


def test_evaluate_reports_the_bound_solve_reports(capsys, tmp_path, paper_example_path):
    """The greedy's tree (unproven, gap left): evaluate's bound, source, gap and status are solve's."""
    out_file = tmp_path / "greedy.json"
    code, _, _ = run(capsys, "solve", paper_example_path, "--method", "greedy", "-o", out_file)
    solved = json.loads(out_file.read_text())
    code, out, _ = run(capsys, "evaluate", paper_example_path, out_file, "--json")
    checked = json.loads(out)
    assert code == 0 and solved["status"] == checked["status"] == "feasible" and checked["gap"] > 0
    for key in ("objective", "lower_bound", "bound_source", "gap", "termination"):
        assert checked[key] == solved[key], key


def test_an_infeasible_tree_is_never_optimal(capsys, tmp_path, paper_example_path):
    tree = tmp_path / "t.json"
    tree.write_text(json.dumps({"edges": [["A", "B"], ["A", "C"], ["C", "F"], ["F", "E"], ["E", "D"]]}))
    code, out, _ = run(capsys, "evaluate", paper_example_path, tree, "--json")
    doc = json.loads(out)
    assert code == 0 and doc["status"] == "infeasible" and "optimal_by" not in doc


def test_experiment_rows_use_the_words():
    from milp_topo.experiments.run import run_task
    from milp_topo.experiments.tasks import Task

    words = {str(s) for s in Status}, {str(t) for t in Termination}
    for method in ("initial", "gomory-hu", "greedy", "milp"):
        row = run_task(Task(n=5, h_max=1, instance_seed=0, root_rule="instance", root=0, method=method))
        if method in ("initial", "gomory-hu"):  # reference rows: no status, no termination
            assert not row.get("status") and not row.get("termination"), row
        else:
            assert str(row["status"]) in words[0] and str(row["termination"]) in words[1], row


def test_best_root_on_a_met_bound_is_optimal(paper_example_path):
    """``root="best"`` on the paper example: every root is settled by a bound that meets a tree.

    Local search proves nothing itself: root A's tree (1.85) is optimal because
    its bound meets it, and the other five roots are skipped by their bounds.  The
    combined result must count A's bound-proven tree as settled, so it is
    ``optimal`` with gap 0 and termination ``proven`` (never ``time_limit``: no
    limit was given), the bound met (1.85).
    """
    sol = solve(read_instance(paper_example_path), method="local", root="best")
    assert sol.objective == pytest.approx(1.85, rel=1e-12)
    assert sol.lower_bound == pytest.approx(sol.objective, rel=1e-9) and sol.gap == 0
    assert sol.status == Status.OPTIMAL and sol.termination == Termination.PROVEN
    assert sol.info["optimal_by"] == "bound" and sol.info["roots"]["per_root"] == {
        "A": {"objective": pytest.approx(1.85), "status": "optimal"}
    }
    roots = sol.info["roots"]
    settled = roots["solved"] + roots["skipped_by_bound"] + roots["cut_off"] + roots["dominated"]
    assert settled == 6 and roots["not_reached"] == 0


def test_evaluate_takes_solves_time_limit(capsys, paper_example_path, paper_final_path):
    code, out, _ = run(capsys, "evaluate", paper_example_path, paper_final_path, "--time-limit", "30", "--json")
    assert code == 0 and json.loads(out)["status"] == "optimal"
    with pytest.raises(SystemExit) as stop:
        main(["evaluate", str(paper_example_path), str(paper_final_path), "--time-limit", "0"])
    assert stop.value.code == 2 and "--time-limit" in capsys.readouterr().err
