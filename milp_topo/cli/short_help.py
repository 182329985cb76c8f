"""``-h``: one screen of help (the usage and the main options); ``--help``: every option.

argparse gives ``-h`` and ``--help`` one action; every command of ``milp-topo``
has many options (``solve --help`` is over 100 lines: the method options, the
limits, the progress line), so ``-h`` prints the short form instead: the usage
with the positional arguments, the description's first line, the positional
arguments and the command's main options (its parser's first option group, the
one argparse calls ``options``), each on one line, and where to read the rest.
It never runs past :data:`MAX_LINES` lines.  Hand-written because argparse has
no short form of its help (nor do ``click`` and ``typer`` short of a rewrite of
every command).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from typing import Any

__all__ = ["MAX_LINES", "short_help", "add_help_options"]

#: The most lines ``-h`` prints: one screen of a 24-line terminal.
MAX_LINES = 24
_WIDTH = 100  # the widest line of the short form (narrower terminals: their width)


class _ShortHelp(argparse.Action):
    """``-h``: print :func:`short_help` and exit 0."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS, **kwargs: Any) -> None:
        super().__init__(option_strings, dest=dest, default=argparse.SUPPRESS, nargs=0, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):  # noqa: D102 - argparse's hook
        sys.stdout.write(short_help(parser))
        sys.stdout.flush()
        parser.exit(0)


def add_help_options(p: argparse.ArgumentParser) -> None:
    """Give ``p`` (made with ``add_help=False``) ``-h`` for the short help and ``--help`` for the full one."""
    p.add_argument("-h", action=_ShortHelp, help="show the main options (one screen) and exit")
    p.add_argument("--help", action="help", help="show every option and exit")


def _one_line(text: str, width: int) -> str:
    """A help text on one line of ``width`` characters: whole if it fits, else cut with ``...``.

    Not cut at its first colon: the words before one are as often a scope
    (``myopic, reserve, lookahead: the method of...``) as a summary.

    Examples
    --------
    >>> _one_line("root node id (default: the file's root)", 60)
    "root node id (default: the file's root)"
    >>> _one_line("x " * 40, 20)
    'x x x x x x x x x...'
    """
    text = " ".join(text.split())
    return text if len(text) <= width else text[: width - 3].rstrip() + "..."


def short_help(parser: argparse.ArgumentParser) -> str:
    """The short help of a command's parser: at most :data:`MAX_LINES` lines.

    Examples
    --------
    >>> p = argparse.ArgumentParser(prog="milp-topo x", description="Do x.\\n\\nMore.", add_help=False)
    >>> add_help_options(p)
    >>> _ = p.add_argument("FILE", help="the file")
    >>> _ = p.add_argument("--fast", action="store_true", help="go fast: skip the checks")
    >>> print(short_help(p), end="")
    usage: milp-topo x [options] FILE
    Do x.
    <BLANKLINE>
      FILE      the file
      --fast    go fast: skip the checks
    <BLANKLINE>
    -h: this screen; every option: milp-topo x --help
    """
    width = min(_WIDTH, max(60, shutil.get_terminal_size((_WIDTH, 24)).columns))
    formatter = parser._get_formatter()
    positionals = [a for a in parser._actions if not a.option_strings and a.help != argparse.SUPPRESS]
    group = parser._optionals  # the first option group: the command's main options
    options = [
        a
        for a in group._group_actions
        if a.help != argparse.SUPPRESS and not isinstance(a, _ShortHelp | argparse._HelpAction)
    ]
    usage = " ".join(["usage:", parser.prog, "[options]", *(formatter._format_args(a, a.dest) for a in positionals)])
    description = (parser.description or "").strip().split("\n", 1)[0]
    head = [usage] + ([description] if description else []) + [""]
    foot = ["", f"-h: this screen; every option: {parser.prog} --help"]

    def name(a: argparse.Action) -> str:
        if not a.option_strings:
            return formatter._format_args(a, a.dest)
        flag = max(a.option_strings, key=len)
        return flag if a.nargs == 0 else f"{flag} {formatter._format_args(a, a.dest.upper())}"

    entries = positionals + options
    room = MAX_LINES - len(head) - len(foot)
    if len(entries) > room:  # the first ones, and how many more the full help has
        more = len(entries) - (room - 1)
        entries = entries[: room - 1]
        foot = ["", f"-h: this screen, {more} more options; every option: {parser.prog} --help"]
    column = min(24, max(len(name(a)) for a in entries) + 4) if entries else 0
    lines = []
    for a in entries:
        label = name(a)
        text = _one_line(formatter._expand_help(a) if a.help else "", width - column - 2)
        if len(label) + 4 > column:
            text = _one_line(text, max(10, width - len(label) - 6))
        lines.append(f"  {label:<{column - 2}}  {text}".rstrip())
    return "\n".join(head + lines + foot) + "\n"
