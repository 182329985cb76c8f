"""Help and README (issue 30 item 5): ``-h`` is one screen, ``--help`` every option, for every command.

- ``milp-topo COMMAND -h``: the usage, the description's first line and the main
  options, at most 24 lines none wider than 100 characters, and where the rest is;
- ``milp-topo COMMAND --help``: every option (argparse's full help), longer;
- ``experiment fig1 --list-methods`` needs no ``--out``;
- the README's notebook command is the one that adds no timestamps.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from milp_topo.cli.main import _available, build_parser, main
from milp_topo.cli.short_help import MAX_LINES

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = sorted(_available())


def _help(capsys, *argv: str) -> str:
    with pytest.raises(SystemExit) as done:
        main(list(argv))
    assert done.value.code == 0
    out, err = capsys.readouterr()
    assert err == ""
    return out


@pytest.mark.parametrize("command", COMMANDS)
def test_short_help_is_one_screen_and_full_help_has_every_option(capsys, command):
    short = _help(capsys, command, "-h")
    full = _help(capsys, command, "--help")
    lines = short.rstrip("\n").split("\n")
    assert len(lines) <= MAX_LINES and max(map(len, lines)) <= 100, short
    assert lines[0].startswith(f"usage: milp-topo {command} ") and short != full
    assert lines[-1] == f"-h: this screen; every option: milp-topo {command} --help" or "more options" in lines[-1]
    parser = build_parser(command)._subparsers._group_actions[0].choices[command]
    every = {flag for a in parser._actions for flag in a.option_strings if a.help != "==SUPPRESS=="}
    in_full = set(re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", full))
    assert every <= in_full  # the full help lists every option
    main_options = [a for a in parser._optionals._group_actions if a.option_strings and a.help != "==SUPPRESS=="]
    shown = [a for a in main_options if max(a.option_strings, key=len) in short]
    assert len(shown) >= min(len(main_options) - 2, MAX_LINES - 6)  # its main options, but -h and --help
    assert len(full.splitlines()) > len(lines)


def test_solve_short_help_names_the_method_and_the_time_limit(capsys):
    short = _help(capsys, "solve", "-h")
    assert "--method M" in short and "--time-limit S" in short and "FILE" in short.split("\n")[0]
    assert "--formulation" not in short and "--formulation" in _help(capsys, "solve", "--help")


def test_list_methods_needs_no_out(capsys):
    assert main(["experiment", "fig1", "--list-methods"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("method") and "milp" in out


def test_the_readme_says_h_for_short_and_its_notebook_command_adds_no_timestamps():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "milp-topo COMMAND -h   " in readme and "milp-topo COMMAND --help   " in readme
    # nbconvert --execute --inplace stores every cell's timestamps in the committed notebook
    commands = [line for line in readme.splitlines() if line.startswith("jupyter nbconvert")]
    assert not [line for line in commands if "--inplace" in line], commands
    assert "python benchmarks/run_notebooks.py notebooks/01_quickstart.ipynb" in readme
