"""The README matches the program (issue 19, item 6).

Its sample output is what ``benchmarks/readme_sample.py`` prints (the numbers of
seconds masked), every option of every command's ``--help`` is in its "Using it"
section or a ``models/`` page linked from there, and its test command, extras and
notebooks instructions agree with ``pyproject.toml``.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import tomllib
from pathlib import Path

import pytest

from milp_topo.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _sample_script():
    spec = importlib.util.spec_from_file_location("readme_sample", ROOT / "benchmarks" / "readme_sample.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _section(text: str, heading: str) -> str:
    """The text from ``heading`` to the next heading of the same or a higher level."""
    level = len(heading.split(" ", 1)[0])
    start = text.index(heading + "\n")
    body = start + len(heading)
    end = re.search(rf"^#{{1,{level}}} [A-Z`]", text[body:], flags=re.M)
    return text[start : body + end.start()] if end else text[start:]


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _documented() -> str:
    """The "Using it" section and every ``models/`` page it links to."""
    using = _section(README, "## Using it")
    linked = sorted(set(re.findall(r"\]\((models/[\w.-]+\.md)\)", using)))
    assert linked, "the section links its models pages"
    return "\n".join([using, *((ROOT / page).read_text(encoding="utf-8") for page in linked)])


def test_the_sample_output_is_what_the_first_command_prints():
    script = _sample_script()
    printed = script.sample()
    assert script.mask(script.readme_block(README)) == script.mask(printed)
    # the time line says what it measures, and only its numbers are masked
    time_line = next(line for line in printed.split("\n") if line.startswith("time "))
    pattern = r"time\s+\d+\.\d\d s \(whole command; solve \d+\.\d\d s, of which the final check \d+\.\d\d s\)"
    assert re.fullmatch(pattern, time_line), time_line
    assert script.TIME_MASK in script.mask(time_line) and script.mask("traffic   2.85 s") == "traffic   2.85 s"


def test_the_mask_hides_only_seconds():
    """Every digit of the sample changes the masked text, but the three numbers of seconds on the time line.

    The seconds are found here from the time line's own format, not by the mask's
    pattern: a mask hiding every number (the traffic, the labels, the hops) fails.
    """
    script = _sample_script()
    block = script.readme_block(README)
    assert script.mask(block.replace("optimal", "feasible")) != script.mask(block)
    at = block.index("\ntime ") + 1
    line = block[at : block.index("\n", at)]
    m = re.fullmatch(
        r"time\s+(\d+\.\d\d) s \(whole command; solve (\d+\.\d\d) s, of which the final check (\d+\.\d\d) s\)", line
    )
    assert m, line
    seconds = {at + k for g in (1, 2, 3) for k in range(m.start(g), m.end(g)) if line[k].isdigit()}
    digits = [k for k, c in enumerate(block) if c.isdigit()]
    assert len(digits) > 30 and seconds <= set(digits)
    for k in digits:
        changed = block[:k] + ("7" if block[k] != "7" else "3") + block[k + 1 :]
        hidden = script.mask(changed) == script.mask(block)
        assert hidden == (k in seconds), (k, block[max(0, k - 20) : k + 5])


@pytest.mark.parametrize("command", sorted(_commands()))
def test_every_flag_is_listed_or_linked(command):
    documented = _documented()
    parser = _commands()[command]
    missing = [
        option
        for action in parser._actions
        if action.help != argparse.SUPPRESS
        for option in action.option_strings
        if not re.search(r"(?<![\w-])" + re.escape(option) + r"(?![\w-])", documented)
    ]
    assert not missing, f"milp-topo {command}: {missing} are neither in the README's 'Using it' nor a linked page"
    assert f"milp-topo {command}" in _section(README, "## Using it")


def test_the_test_command_runs_on_both_cores_with_xdist():
    first_block = re.search(r"^```sh\n(.*?)^```", README, flags=re.M | re.S).group(1).split("\n")
    command = first_block[1]  # what .ci/run runs, verbatim
    assert "python -m pytest" in command and "'.[test]'" in command
    assert re.search(r"pytest -n (2|auto)\b", command)
    assert any(dep.startswith("pytest-xdist") for dep in PYPROJECT["project"]["optional-dependencies"]["test"])
    # the suite's duration as measured (issue 30 item 5), with the machine's load it was measured under
    stated = r"\d+ tests in \d+ minutes \(\d+ s\) with `-n 2` on a 2-core machine .*?\(load average [\d.]+ to [\d.]+"
    assert re.search(stated, " ".join(README.split())), "the suite's duration is stated"


def test_the_notebooks_extra_is_named_with_how_to_run_it():
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert "pip install '.[notebooks]'" in README
    for tool, package in (("jupyter lab", "jupyterlab"), ("jupyter nbconvert", "nbconvert")):
        if tool in README:  # a documented tool comes with the extra
            assert any(dep.startswith(package) for dep in extras["notebooks"]), package
    assert "jupyter lab" in README or "jupyter nbconvert" in README


def test_ocst_files_and_their_root_are_documented():
    using = _section(README, "## Using it")
    assert "OCST" in using and re.search(r"names no root, so give `--root", " ".join(using.split()))
