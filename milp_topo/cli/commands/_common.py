"""Options and output shared by the sub-commands."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

from ...core.instance.files import load_json
from ...core.instance.instance import Instance, read_ocst, read_tree
from ...dispatch import check_time_limit
from ...errors import InstanceError, OptionError
from ...present.words import BOUND_TEXT, TERMINATION_TEXT, status_text
from ...registry import METHODS, Option, method_spec
from ..outputs import Output, check_outputs, instance_files, write_output, write_stdout
from ..solution_text import format_solution

__all__ = [
    "check_output",
    "command_inputs",
    "json_output",
    "write_atomically",
    "time_left",
    "seed_type",
    "add_method_options",
    "method_options",
    "add_instance_options",
    "load_instance",
    "add_root_options",
    "add_output_options",
    "emit",
    "format_solution",
    "status_text",
    "BOUND_TEXT",
    "TERMINATION_TEXT",
    "command_seconds",
    "time_limit_type",
]


def time_limit_type(text: str) -> float:
    """argparse type: seconds, by the one rule of :func:`milp_topo.dispatch.check_time_limit` (positive, finite)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    try:
        return check_time_limit(value)
    except OptionError as exc:
        raise argparse.ArgumentTypeError(exc.problem) from None


def integer_type(minimum: int, *, none_word: str | None = None):
    """An argparse type: an integer >= ``minimum``; with ``none_word``, that word (and its synonyms) gives ``None``."""
    kind = "non-negative" if minimum == 0 else "positive" if minimum == 1 else f">= {minimum}"
    expected = f"expected a {kind} integer" + (f" or {none_word!r}" if none_word else "")

    def parse(text: str) -> int | None:
        if none_word and text.strip().lower() in ("unlimited", "inf", "none", "null"):
            return None
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{expected}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{expected}, got {text!r}")
        return value

    return parse


_budget_type = integer_type(0, none_word="unlimited")
seed_type = integer_type(0)
positive_int = integer_type(1)


def add_instance_options(p: argparse.ArgumentParser) -> None:
    """``FILE`` plus the options that complete an OCST benchmark file."""
    p.add_argument("file", metavar="FILE", help="instance file (JSON, or an OCST benchmark .txt file)")
    g = p.add_argument_group("OCST benchmark files (n, lengths, requirements)")
    g.add_argument(
        "--format",
        choices=("auto", "json", "ocst"),
        default="auto",
        help="input format (default auto: by the content, a JSON object or an OCST file's node count)",
    )
    g.add_argument("--tree", metavar="TREE", help="initial tree (JSON with 'edges'); default: random with --seed")
    g.add_argument(
        "--hmax", type=_budget_type, metavar="H", help="draw budgets U{0..H} with --seed (default: unlimited)"
    )
    g.add_argument("--budget", type=_budget_type, metavar="B", help="the same budget B for every node")


def load_instance(args: argparse.Namespace) -> Instance:
    """Read ``args.file`` in the format asked for (see :func:`add_instance_options`).

    Records every file read (the instance, its side files) as ``args.input_files``
    for :func:`check_output`.
    """
    path = Path(args.file)
    fmt = args.format
    if fmt == "auto":  # by the content: a JSON object or an OCST node count (the extension breaks a tie)
        from ...core.instance.formats import detect_format

        fmt = detect_format(path)
    seed = 0 if getattr(args, "seed", None) is None else args.seed
    if fmt == "json":
        for opt in ("tree", "hmax", "budget"):
            if getattr(args, opt, None) is not None:
                raise OptionError(f"--{opt}", "only applies to OCST files; a JSON instance carries its own")
        doc = load_json(path, "instance")
        args.input_files = instance_files(path, doc)  # the side files are inputs too (no output may name one)
        return Instance.from_dict(doc, source=str(path), base_dir=path.parent)
    if args.hmax is not None and args.budget is not None:
        raise OptionError("--budget", "give --hmax or --budget, not both")
    tree = None
    if args.tree:
        probe = read_ocst(path, seed=seed)  # to validate the tree's node ids
        edges, _ = read_tree(args.tree, probe)
        tree = [(int(u), int(v)) for u, v in edges]
    return read_ocst(path, tree=tree, budgets=args.budget, hmax=args.hmax, seed=seed)


def check_tree_root(tree_file: str, tree_root: Any, instance: Instance, root: Any, *, explicit: bool) -> None:
    """Refuse a tree file whose root differs from the instance's (a tree of another root, never dropped silently).

    An explicit ``--root`` wins: the tree is then read as the undirected tree it is.
    """
    if explicit or tree_root is None or root is None:
        return
    if instance.resolve(tree_root) != instance.resolve(root):
        raise InstanceError(
            tree_file,
            "root",
            f"the tree's root {tree_root!r} differs from the instance's root {root!r}; "
            "pass --root to evaluate it at a root of your choice",
        )


def add_root_options(p: argparse.ArgumentParser) -> None:
    """``--root`` and ``--seed``."""
    p.add_argument(
        "--root",
        metavar="ID|random|best",
        help="root node id, 'random' (seeded) or 'best' (try every root); default: the file's root",
    )
    p.add_argument("--seed", type=seed_type, default=None, metavar="S", help="seed (an integer >= 0) for random roots")
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        metavar="N",
        help="with --root best: solve N roots at once; else: the Gomory-Hu tree's cuts on N processes (n >= 300)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="with --root best: solve the roots on this Dask distributed scheduler (needs the 'dask' extra)",
    )


def root_executor(args: argparse.Namespace, stack: contextlib.ExitStack, roots: int) -> tuple[Any, int | None]:
    """The executor ``--workers`` / ``--scheduler`` ask for and how many roots it runs at once.

    Without ``--root best``, ``(None, N)``: no executor, and ``--workers`` (capped at the
    cores) goes to :func:`~milp_topo.solve` for the Gomory-Hu tree's cuts.
    ``(None, None)``: the roots one by one, here.  ``--workers N`` is capped at the
    ``roots`` there are and at the cores this process may use, with a note on
    stderr saying so (more processes than cores only share the cores).
    """
    workers, scheduler = getattr(args, "workers", None), getattr(args, "scheduler", None)
    if workers is None and scheduler is None:
        return None, None
    if args.root != "best" and scheduler is not None:
        raise OptionError("--scheduler", "only with --root best")
    if args.root != "best":
        from ...experiments.executors import cores

        usable = min(workers, cores())
        if usable < workers:
            note = f"--workers {workers}: using {usable} (the cores this process may use)"
            print(f"milp-topo: note: {note}", file=sys.stderr)
        return None, usable
    if workers is not None and scheduler is not None:
        raise OptionError("--workers", "give --workers or --scheduler, not both")
    from ...experiments.executors import cores, dask_executor, process_pool

    if scheduler is not None:
        return dask_executor(scheduler, stack, timeout=time_left(args))
    usable = min(workers, roots, cores())
    if usable < workers:
        why = f"{roots} roots" if roots <= cores() else f"{cores()} cores this process may use"
        print(f"milp-topo: note: --workers {workers}: using {usable} (the {why})", file=sys.stderr)
    return (process_pool(usable, stack), usable) if usable > 1 else (None, None)


def add_output_options(p: argparse.ArgumentParser) -> None:
    """``--json`` and ``-o``."""
    p.add_argument("--json", action="store_true", help="print exactly one JSON object to stdout")
    p.add_argument("-o", "--output", metavar="OUT", help="also write the JSON result to OUT (never an input file)")


def command_inputs(args: argparse.Namespace, *more: str | os.PathLike[str] | None) -> list[Any]:
    """Every file the command reads: the instance with its side files (:func:`load_instance` records
    them), the tree files (``--tree``, ``TREE``), and ``more``."""
    files: list[Any] = list(getattr(args, "input_files", None) or [getattr(args, "file", None)])
    files += [getattr(args, "tree", None), getattr(args, "tree_file", None), *more]
    return [f for f in files if f]


def json_output(args: argparse.Namespace) -> Output | None:
    """The ``-o`` output, if given."""
    out = getattr(args, "output", None)
    return Output("-o", out) if out else None


def check_output(args: argparse.Namespace, *outputs: Output | None) -> None:
    """The one output check (:func:`milp_topo.cli.outputs.check_outputs`): ``-o`` and ``outputs``
    against every file the command reads, and against each other."""
    check_outputs([json_output(args), *outputs], command_inputs(args))


def write_atomically(path: str | Path, text: str, *, flag: str = "-o") -> None:
    """Write ``text`` to ``path`` atomically; a failure (a full disk) is one line naming ``flag``."""
    write_output(Output(flag, str(path)), text)


def time_left(args: argparse.Namespace) -> float | None:
    """What is left of ``--time-limit`` after reading and checking the input (it bounds the whole command)."""
    limit = getattr(args, "time_limit", None)
    if limit is None:
        return None
    spent = time.perf_counter() - getattr(args, "started", time.perf_counter())
    return max(limit - spent, min(limit, 0.05))


def _finite(value: Any) -> Any:
    """JSON has no inf or NaN: they are written as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def emit(args: argparse.Namespace, payload: dict[str, Any], text: str) -> None:
    """Print ``text`` (or the JSON payload with ``--json``) and write ``-o`` atomically.

    A payload with ``solve_seconds`` gets ``total_seconds``: the wall time of the
    whole command so far (reading, checks and solving).
    """
    if "solve_seconds" in payload and hasattr(args, "started"):
        payload = {**payload, "total_seconds": time.perf_counter() - args.started}
    blob = json.dumps(_finite(payload), indent=1, allow_nan=False, default=str)
    out = json_output(args)
    if out is not None:
        write_output(out, blob + "\n")
    write_stdout((blob if args.json else text) + "\n")


def command_seconds(args: argparse.Namespace) -> float | None:
    """Wall time of the command so far (from :func:`milp_topo.cli.main.main`'s start), ``None`` outside it."""
    started = getattr(args, "started", None)
    return None if started is None else time.perf_counter() - started


# Option kinds with a command-line form; "mapping" and "any" options are for the Python API only.
_FLAG_KINDS = ("bool", "int", "bytes", "float", "choice")


def _flag(name: str, option: Option) -> str:
    """The flag of a declared option: ``--name``, or ``--no-name`` for a bool that defaults to true."""
    stem = name.replace("_", "-")
    return f"--no-{stem}" if option.kind == "bool" and option.default is True else f"--{stem}"


def method_flags() -> dict[str, tuple[str, dict[str, Option]]]:
    """Flag -> (option name, {method: its Option}) for every declared option with a command-line form.

    Made from the registry (:data:`milp_topo.METHODS`), so that a method's new
    option gets its flag with no edit here.  Methods sharing an option name share
    its flag, so they must agree on its kind (and, for a bool, its default).
    """
    flags: dict[str, tuple[str, dict[str, Option]]] = {}
    for method, spec in METHODS.items():
        for name, option in spec.options.items():
            if option.kind not in _FLAG_KINDS:
                continue
            flag = _flag(name, option)
            _, takers = flags.setdefault(flag, (name, {}))
            other = next(iter(takers.values()), None)
            if other is not None and other.kind != option.kind:
                raise TypeError(f"option {name!r}: method {method!r} declares a {option.kind}, another a {other.kind}")
            takers[method] = option
    return flags


def _float_type(text: str) -> float:
    """argparse type: a positive, finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a positive, finite number, got {text!r}")
    return value


def _flag_help(takers: dict[str, Option]) -> str:
    """``method: help (default ...)`` for each method that takes the option, ``;``-separated."""
    parts = []
    for method, option in takers.items():
        if option.kind == "bool":
            state = "turn off (on by default): " if option.default is True else "turn on: "
            parts.append(f"{method}: {state}{option.help}")
        else:
            default = "" if option.default is None else f" (default {option.default})"
            parts.append(f"{method}: {option.help}{default}")
    return "; ".join(parts).replace("%", "%%")


def add_method_options(p: argparse.ArgumentParser) -> None:
    """The per-method flags, one per declared option of :data:`milp_topo.METHODS` (see :func:`method_flags`)."""
    g = p.add_argument_group("method options (each applies to the methods it names)")
    for flag, (_, takers) in method_flags().items():
        option = next(iter(takers.values()))
        dest = flag.removeprefix("--").replace("-", "_")
        help_text = _flag_help(takers)
        if option.kind == "bool":
            g.add_argument(flag, dest=dest, action="store_true", default=None, help=help_text)
            continue
        types = {
            "int": int if option.minimum is None else integer_type(option.minimum),
            "bytes": _size_type,
            "float": _float_type,
            "choice": str,
        }
        metavar = {"bytes": "SIZE", "choice": "|".join(map(str, option.choices))}.get(option.kind, "N")
        g.add_argument(flag, dest=dest, type=types[option.kind], default=None, metavar=metavar, help=help_text)


def _size_type(text: str) -> int:
    """argparse type: a size in bytes, with an optional K, M or G suffix (powers of 1024)."""
    units = {"k": 2**10, "m": 2**20, "g": 2**30}
    t = text.strip().lower().removesuffix("b")
    scale = units.get(t[-1:], 1)
    try:
        value = float(t[:-1] if t[-1:] in units else t) * scale
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a size such as 2G, 500M or 1000000, got {text!r}") from None
    if not value >= 1 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive size, got {text!r}")
    return int(value)


def method_options(args: argparse.Namespace, method: str) -> dict[str, Any]:
    """The method options the flags set; a flag the method does not declare is an :class:`OptionError`."""
    method_spec(method)  # an unknown method is named before any flag
    options: dict[str, Any] = {}
    for flag, (name, takers) in method_flags().items():
        value = getattr(args, flag.removeprefix("--").replace("-", "_"), None)
        if value is None:
            continue
        if method not in takers:
            raise OptionError(flag, f"applies to --method {' or '.join(takers)}, not {method!r}")
        option = takers[method]
        options[name] = (not option.default) if option.kind == "bool" else value
    if isinstance(options.get("threads"), int):
        from ...experiments.executors import cores

        if options["threads"] > cores():  # more threads than cores only share them (and HiGHS ignores huge counts)
            print(
                f"milp-topo: note: --threads {_short_number(options['threads'])}: using {cores()} "
                "(the cores this process may use)",
                file=sys.stderr,
            )
            options["threads"] = cores()
    return options


def _short_number(value: int) -> str:
    text = str(value)
    return text if len(text) <= 20 else f"{text[:8]}...({len(text)} digits)"


_limit_type = integer_type(0, none_word="none")


def add_limit_options(p: argparse.ArgumentParser) -> None:
    """``--max-total-hops`` and ``--max-degree``: override the instance's section-9 limits."""
    g = p.add_argument_group("team and radio limits (override the file's; PROBLEM.md section 9)")
    g.add_argument(
        "--max-total-hops",
        type=_limit_type,
        default=argparse.SUPPRESS,
        metavar="H",
        help="team movement budget: the robots' hops add up to at most H ('none': no team budget)",
    )
    g.add_argument(
        "--max-degree",
        default=None,
        metavar="D|ID=D,...",
        help="degree limit D for every robot, and/or ID=D for single robots ('none' lifts a limit)",
    )


def apply_limits(instance: Instance, args: argparse.Namespace) -> Instance:
    """The instance with the limits the flags give (flags not given keep the file's)."""
    changes: dict[str, Any] = {}
    if hasattr(args, "max_total_hops"):
        changes["max_total_hops"] = args.max_total_hops
    text = getattr(args, "max_degree", None)
    if text is not None:
        per_node: dict[str, int | None] = {}
        for item in (x.strip() for x in text.split(",")):
            if not item:
                continue
            node, sep, value = item.rpartition("=")
            try:
                limit = _limit_type(value)
            except argparse.ArgumentTypeError as exc:
                raise OptionError("--max-degree", f"{item!r}: {exc}") from None
            if sep:
                per_node[node] = limit
            else:
                changes["default_max_degree"] = limit
        if per_node:
            changes["max_degree"] = per_node
    if not changes:
        return instance
    try:
        return instance.with_limits(**changes)
    except InstanceError as exc:
        raise OptionError("--max-degree" if "degree" in exc.field else "--max-total-hops", exc.problem) from None


def emit_text_and_json(args: argparse.Namespace, payload: dict[str, Any], text: str) -> None:
    """Print ``text``, or the payload as one JSON object with ``--json`` (``-o`` is the caller's)."""
    payload = {**payload, "total_seconds": time.perf_counter() - getattr(args, "started", time.perf_counter())}
    blob = json.dumps(_finite(payload), indent=1, allow_nan=False, default=str)
    write_stdout((blob if args.json else text) + "\n")
