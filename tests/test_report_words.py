"""Times that add up, one vocabulary, and options that say what they did (issue 30, items 2, 3 and 4).

- ``solve_seconds`` includes the final check (the evaluator, the cost-neutral pass,
  the reported bound), and no final bound is spent on a tree the method proved;
- ``optimal_by`` is one word from every method, ``str(sol)`` and the command line
  say the same things in the same words, and ``lower_bound`` is ``null`` in the
  JSON where the text says ``none``; ``evaluate`` says why a tree solve proved is
  left with a gap;
- the text output says whether ``--fewest-hops`` was applied, and which limits
  are in force; the progress line names them.
"""

from __future__ import annotations

import json
import math
import re
import time

import pytest

import milp_topo.core.contract.solution as solution_layer
from milp_topo import read_instance, read_tree, solve
from milp_topo.cli.main import main
from milp_topo.cli.solution_text import format_solution, movement_text
from milp_topo.core.contract.result import Status, Termination
from milp_topo.core.contract.solution import settle
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.present.words import solution_rows


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def rows_of(text: str) -> dict[str, str]:
    """The ``key  value`` rows of a report, up to its first blank line."""
    head = text.split("\n\n", 1)[0].splitlines()
    return {line.split()[0]: line.split(None, 1)[1].strip() for line in head if line.strip()}


# ---------------------------------------------------------------- item 2: times


def test_the_final_check_is_inside_solve_seconds(monkeypatch, paper_example_path):
    slow = 0.3
    real = solution_layer.reported_bound

    def slow_bound(*args, **kwargs):
        time.sleep(slow)
        return real(*args, **kwargs)

    monkeypatch.setattr(solution_layer, "reported_bound", slow_bound)
    sol = solve(read_instance(paper_example_path), method="greedy")  # unproven: the final bound runs
    assert sol.info["final_check_seconds"] >= slow
    assert sol.solve_seconds >= sol.info["final_check_seconds"]


def test_no_final_bound_on_a_tree_the_method_proved(monkeypatch, paper_example_path):
    calls = []
    monkeypatch.setattr(solution_layer, "reported_bound", lambda *a, **k: calls.append(a) or pytest.fail("called"))
    for method in ("bnb", "brute"):
        sol = solve(read_instance(paper_example_path), method=method, shortcut=False) if method == "bnb" else None
        sol = sol or solve(read_instance(paper_example_path), method=method)
        assert sol.status == Status.OPTIMAL and sol.termination == Termination.PROVEN
        assert sol.info["bound_source"] == "proof" and sol.lower_bound == sol.objective
    assert not calls


def test_the_time_line_adds_up(capsys, paper_example_path):
    code, out, _ = run(capsys, "solve", paper_example_path, "--method", "greedy")
    line = rows_of(out)["time"]
    total, solve_s, final = map(
        float,
        re.fullmatch(
            r"(\d+\.\d\d) s \(whole command; solve (\d+\.\d\d) s, of which the final check (\d+\.\d\d) s\)", line
        ).groups(),
    )
    assert code == 0 and final <= solve_s <= total


# ------------------------------------------------------------ item 3: vocabulary


def test_optimal_by_is_one_word_from_every_method(paper_example_path):
    inst = read_instance(paper_example_path)
    milp = solve(inst)  # proven by the cascade before any model: milp's shortcut
    local = solve(inst, method="local")  # a heuristic whose tree the bound meets
    bnb = solve(inst, method="bnb", shortcut=False)  # proven by its own search
    assert milp.info.get("shortcut") == "bound"
    for sol in (milp, local):
        assert sol.status == Status.OPTIMAL and sol.info["optimal_by"] == "bound"
        assert sol.info["bound_source"] == "budget_aware"
    assert bnb.status == Status.OPTIMAL and "optimal_by" not in bnb.info and bnb.info["bound_source"] == "proof"


def test_optimal_by_is_dropped_from_an_unproven_result(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    ev = evaluate(inst, read_tree(paper_final_path, inst)[0])
    sol = settle(
        method="milp",
        termination=Termination.TIME_LIMIT,
        evaluation=ev,
        bound=0.5 * ev.cost,
        unconstrained_optimum=math.nan,
        seconds=0.0,
        info={"optimal_by": "budget_aware", "bound_source": "distance"},
    )
    assert sol.status == Status.FEASIBLE and "optimal_by" not in sol.info


@pytest.mark.parametrize("method", ["milp", "local", "greedy", "bnb"])
def test_str_and_the_command_line_say_the_same_words(capsys, paper_example_path, method):
    sol = solve(read_instance(paper_example_path), method=method)
    code, out, _ = run(capsys, "solve", paper_example_path, "--method", method)
    printed = rows_of(out)
    for key, value in solution_rows(sol):
        if key == "bound":  # the unconstrained optimum is known in this process, maybe not in the command's
            value = value.split(";")[0]
            assert printed[key].split(";")[0] == value
        elif key in printed:
            assert printed[key] == value, key
    text = str(sol)
    assert "gap 0.00%" in text or "gap " in text and "e-" not in text
    assert "(reduction " in text and "% less" not in text


def test_a_gap_of_rounding_noise_prints_as_zero(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    ev = evaluate(inst, read_tree(paper_final_path, inst)[0])
    sol = settle(
        method="local",
        termination=Termination.COMPLETED,
        evaluation=ev,
        bound=ev.cost * (1 - 4e-16),
        unconstrained_optimum=1.25,
        seconds=0.0,
        info={"bound_source": "budget_aware"},
    )
    assert "gap 0.00%" in str(sol) and "e-" not in str(sol)


def test_no_bound_is_null_in_the_json_and_none_in_the_text(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    ev = evaluate(inst, read_tree(paper_final_path, inst)[0])
    sol = settle(
        method="local",
        termination=Termination.TIME_LIMIT,
        evaluation=ev,
        bound=-math.inf,
        unconstrained_optimum=math.nan,
        seconds=0.0,
        info={"bound_source": "none"},
    )
    doc = sol.to_dict()
    assert doc["lower_bound"] is None and doc["gap"] is None and doc["unconstrained_optimum"] is None
    json.dumps(doc, allow_nan=False)  # JSON as it is: no inf, no NaN
    assert rows_of(format_solution(sol))["bound"].startswith("none")
    assert "-inf" not in str(sol) and "bound    none" in str(sol)


def test_evaluate_says_why_a_proven_tree_keeps_a_gap(capsys, tmp_path, paper_example_path):
    out_file = tmp_path / "greedy.json"
    assert run(capsys, "solve", paper_example_path, "--method", "greedy", "-o", out_file)[0] == 0
    doc = json.loads(out_file.read_text())
    doc.update(status="optimal", termination="proven", method="milp")  # as the MILP's output says of its tree
    claimed = tmp_path / "claimed.json"
    claimed.write_text(json.dumps(doc))
    code, out, _ = run(capsys, "evaluate", paper_example_path, claimed)
    note = rows_of(out)["note"]
    assert code == 0 and rows_of(out)["status"] == "feasible (completed)"
    assert "proven by the search of milp" in note and "gap of" in note and "evaluate runs no search" in note
    code, out, _ = run(capsys, "evaluate", paper_example_path, claimed, "--json")
    assert "runs no search" in json.loads(out)["note"]


# -------------------------------------------------------- item 4: what was applied


def test_fewest_hops_says_it_was_applied(capsys, paper_example_path):
    code, out, _ = run(capsys, "solve", paper_example_path, "--fewest-hops")
    assert code == 0 and "--fewest-hops: proven" in rows_of(out)["movement"]
    code, out, _ = run(capsys, "solve", paper_example_path)
    assert "cost-neutral pass" in rows_of(out)["movement"] and "fewest" not in out


def test_fewest_hops_says_why_it_was_not_applied(paper_example_path):
    sol = solve(read_instance(paper_example_path), method="greedy")
    info = {**sol.info, "fewest_hops": {"applied": False, "reason": "the traffic is not proven optimal"}}
    text = movement_text(type(sol)(**{**sol.__dict__, "info": info}))
    assert "--fewest-hops not applied: the traffic is not proven optimal" in text


def test_the_limits_in_force_are_printed(capsys, paper_example_path):
    code, out, _ = run(capsys, "solve", paper_example_path, "--max-total-hops", "5", "--max-degree", "3")
    assert code == 0 and rows_of(out)["limits"].startswith("team budget 5 hops (")
    assert "degree at most 3 on every node" in rows_of(out)["limits"]
    code, out, _ = run(capsys, "solve", paper_example_path)
    assert "limits" not in rows_of(out)


def test_the_progress_line_names_what_was_asked(monkeypatch, capsys, paper_example_path):
    import milp_topo.cli.commands.solve as solve_command

    labels = []
    real = solve_command.showing_progress

    def spy(args, *, label="", log=False, stream=None):
        labels.append(label)
        return real(args, label=label, log=log, stream=stream)

    monkeypatch.setattr(solve_command, "showing_progress", spy)
    run(capsys, "solve", paper_example_path, "--fewest-hops", "--max-total-hops", "6")
    assert labels == ["solve (--fewest-hops, team budget 6 hops)"]
