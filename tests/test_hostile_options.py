"""No command ends in a traceback, whatever its options: a property test over the whole argparse tree.

Every sub-command's arguments are read from :func:`milp_topo.cli.main.build_parser`
(so a new option is covered with no edit here), and hypothesis draws command lines
from them: positionals and option values from a vocabulary of hostile words (empty,
negative, NaN, inf, huge, 400 digits, odd text, paths that do not exist, a
directory, the inputs themselves, names with odd extensions) and of each option's
own choices.  Every run must end in an exit status (0 done, 1 experiment failures,
2 bad input, 130 interrupted), never an exception, never exit 3 (an internal
check failing) and, with status 2, in one ``milp-topo`` error line.  Outputs are
relative names in a scratch folder; the inputs there are checked to be unchanged.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from milp_topo.cli.main import COMMANDS, build_parser, main
from milp_topo.experiments.run import plan_tasks, run_experiment
from milp_topo.generators.patterns import make_instance
from milp_topo.mission.generate import make_mission

HOSTILE = [
    "",
    " ",
    "-1",
    "0",
    "1",
    "2",
    "0.001",
    "1e-300",
    "nan",
    "-inf",
    "inf",
    "1e400",
    "9" * 400,
    "none",
    "unlimited",
    "x",
    "☃",
    "a:b",
    "1,2,,3",
    "3..1",
    "A=2,B=none",
]
PATHS = ["i.json", "m.json", "t.json", "r.csv", "missing.json", "dir", "out.json", "p.png", "p.gif", "p.xyz", "noext"]
INPUTS = ("i.json", "m.json", "t.json", "r.csv")


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


PARSERS = _subparsers()


def _value(action: argparse.Action) -> st.SearchStrategy[str]:
    words = list(HOSTILE) + PATHS
    if action.choices:
        words += [str(c) for c in action.choices]
    return st.sampled_from(words)


@st.composite
def command_lines(draw) -> list[str]:
    name = draw(st.sampled_from(sorted(PARSERS)))
    parser = PARSERS[name]
    argv = [name]
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction) or action.dest == "help":
            continue
        if not action.option_strings:  # a positional: usually a real input, sometimes hostile
            count = 2 if action.nargs == "+" and draw(st.booleans()) else 1
            if action.nargs == "?" and draw(st.booleans()):
                continue
            for _ in range(count):
                argv.append(draw(st.sampled_from(PATHS) if draw(st.booleans()) else st.sampled_from(INPUTS)))
            continue
        if not draw(st.integers(0, 3)) == 0:  # each option in about one line of four
            continue
        flag = draw(st.sampled_from(action.option_strings))
        if action.nargs == 0:
            argv.append(flag)
        else:
            argv += [flag, draw(_value(action))]
    if name == "experiment":  # keep it small: later flags win
        argv += ["--sizes", "3", "--instances", "1", "--methods", "initial", "--no-progress", "--workers", "1"]
    if name == "report" and "--out" not in argv:
        argv += ["--out", "rep"]
    return argv


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("hostile")
    inst = make_instance("uniform", 5, seed=2, hmax=2)
    (d / "i.json").write_text(json.dumps(inst.to_dict()))
    edges = [[inst.nodes[u], inst.nodes[v]] for u, v in inst.edges]
    (d / "t.json").write_text(json.dumps({"edges": edges}))
    (d / "m.json").write_text(json.dumps(make_mission("shifting-hotspot", 4, seed=1, hmax=1)))
    (d / "dir").mkdir()
    run_experiment(plan_tasks(sizes=[3], hmax=[1], instances=1, methods=["initial"]), out=d / "r.csv", workers=1)
    return d


def test_every_command_is_drawn_from():
    assert set(PARSERS) == set(COMMANDS)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=command_lines())
def test_no_command_line_ends_in_a_traceback(scratch, argv):
    before = {name: (scratch / name).read_bytes() for name in INPUTS}
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(scratch)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([*argv, *(["--time-limit", "5"] if _takes(argv[0], "--time-limit") else [])])
            except SystemExit as exc:  # argparse: --help, --version, a bad option
                code = exc.code
    finally:
        os.chdir(cwd)
    text = err.getvalue()
    assert code in (0, 1, 2), (argv, code, text[-2000:])
    assert "Traceback" not in text, (argv, text[-2000:])
    if code == 2:
        last = text.strip().splitlines()[-1] if text.strip() else ""
        assert last.startswith("milp-topo"), (argv, text)
    assert {name: (scratch / name).read_bytes() for name in INPUTS} == before, argv


def _takes(command: str, flag: str) -> bool:
    return any(flag in a.option_strings for a in PARSERS[command]._actions)
