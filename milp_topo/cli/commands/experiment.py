"""Run the paper's experiments (section VI): random instances, every method, one tidy row per solve.

fig1: sizes 3..15, h_max 1, 3, 10, 50 instances, each instance's own random root.
fig2: n = 5, every root solved; the first K seeded random root draws are marked
(best of k = 1..K random roots, and the best root).  sweep: your own grid.

Instances follow PROBLEM.md section 8 (instance i has seed SEED + i; the same tree,
flows and root for every h_max); --traffic adds other flow patterns (convergecast,
hotspot, teams, gravity, mixed) with the same seeds.  Rows are appended to OUT
(.csv or .parquet) as they finish; a rerun with the same OUT skips the rows
already there.  One run writes OUT at a time: a second is refused (exit 2), or
with --wait runs after the first and skips its rows.  Draw the figures with
`milp-topo report OUT --out DIR`.
"""

from __future__ import annotations

import argparse
import sys

from ...errors import OptionError
from ..outputs import Output, check_outputs, write_stdout
from ._common import positive_int, time_limit_type

NAME = "experiment"
HELP = "run the paper's Fig. 1 / Fig. 2 experiments (or a sweep) over every method"

# The presets of milp_topo.experiments.run.PRESETS (tested to agree), named here so
# that building the parser does not import pandas.
KINDS = ("fig1", "fig2", "sweep")
TRAFFIC_HELP = "uniform (the paper's), convergecast, hotspot, teams, gravity, mixed"


def _int_list(text: str) -> list[int]:
    """``3..15``, ``3-15``, ``3..15:2`` (step) and comma lists of those."""
    out: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            step = 1
            if ":" in part:
                part, step_text = part.split(":")
                step = int(step_text)
            sep = ".." if ".." in part else ("-" if "-" in part.lstrip("-") else None)
            if sep:
                lo, hi = (int(x) for x in part.split(sep))
                if step < 1 or hi < lo:
                    raise ValueError
                out += list(range(lo, hi + 1, step))
            else:
                out.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected integers like 3..15, 3,5,7 or 16..30:2, got {text!r}") from None
    return out


def _hmax_list(text: str) -> list[int | None]:
    out: list[int | None] = []
    for part in text.split(","):
        part = part.strip().lower()
        if part in ("inf", "unlimited", "none"):
            out.append(None)
            continue
        try:
            value = int(part)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected integers or 'unlimited', got {text!r}") from None
        if value < 0:
            raise argparse.ArgumentTypeError(f"h_max must be non-negative, got {text!r}")
        out.append(value)
    return out


# The pseudo-methods' one-line descriptions (the registry's methods carry their own summary).
_REFERENCE_SUMMARY = {
    "initial": "reference row: the initial tree, evaluated",
    "gomory-hu": "reference row: the unconstrained optimum (eq. 3), a lower bound",
}


def _method_list(names: list[str]) -> list[str]:
    """One line per method: its name, whether it runs by default, and the registry's summary."""
    from ...experiments.run import DEFAULT_METHODS
    from ...present.tables import text_table
    from ...registry import METHODS

    rows = [
        [m, "default" if m in DEFAULT_METHODS else "", METHODS[m].summary if m in METHODS else _REFERENCE_SUMMARY[m]]
        for m in names
    ]
    return text_table(["method", "runs", "summary"], rows)


def configure(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("kind", choices=KINDS, help="fig1, fig2 or sweep")
    p.add_argument(
        "--out", metavar="FILE", help="results file, .csv or .parquet (appended to); required but with --list-methods"
    )
    p.add_argument("--sizes", type=_int_list, metavar="N", help="sizes n, e.g. 3..15 or 16..30:2 (sweep: required)")
    p.add_argument("--hmax", type=_hmax_list, metavar="H", help="budget caps: 1,3,10 (default) or unlimited")
    p.add_argument("--instances", type=positive_int, metavar="K", help="instances per size (default 50)")
    p.add_argument(
        "--methods",
        metavar="M,M",
        help=(
            "comma-separated methods; default: those of initial, greedy, paper-bnb, milp, gomory-hu that are installed"
        ),
    )
    p.add_argument(
        "--roots",
        type=positive_int,
        metavar="K",
        help="solve every root and mark the first K random root draws (fig2: default 5)",
    )
    p.add_argument("--time-limit", type=time_limit_type, metavar="S", help="seconds per solve (default 60)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the first instance (default 0)")
    p.add_argument(
        "--budget-model",
        choices=("uniform", "max"),
        default="uniform",
        help="uniform: h(v) ~ U{0..h_max} as in the paper (default); max: every node gets h_max (what-if)",
    )
    p.add_argument(
        "--traffic",
        default="uniform",
        metavar="KIND,KIND",
        help=f"traffic patterns, comma-separated: {TRAFFIC_HELP}; default uniform",
    )
    p.add_argument("--workers", type=positive_int, metavar="N", help="local worker processes (default: all cores)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask distributed scheduler (needs the 'dask' extra) instead of local processes",
    )
    p.add_argument(
        "--wait",
        action="store_true",
        help="if another run is writing OUT, wait for it to finish (then skip its rows) instead of refusing",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it is shown only on a terminal anyway)")
    p.add_argument("--list-methods", action="store_true", help="print the installed methods and exit")


def run(args: argparse.Namespace) -> int:
    from ...core.contract.result import Termination
    from ...experiments.results import warnings_to_stderr
    from ...experiments.run import KEY_COLUMNS, PRESETS, ExperimentError, available_methods, plan_tasks, run_experiment

    if args.list_methods:
        write_stdout("\n".join(_method_list(available_methods())) + "\n")
        return 0
    if not args.out:
        raise OptionError("--out", "required: the results file to write (.csv or .parquet)")
    # The one output check (a directory, a missing folder, no permission); the file is appended to, not replaced.
    check_outputs([Output("--out", args.out)], [])
    preset = PRESETS[args.kind]
    sizes = args.sizes if args.sizes is not None else preset["sizes"]
    if sizes is None:
        raise OptionError("--sizes", "sweep needs --sizes (e.g. --sizes 3..30)")
    roots = args.roots if args.roots is not None else preset["roots"]
    if args.kind == "fig1" and args.roots is not None:
        raise OptionError("--roots", "fig1 uses each instance's own root; use fig2 or sweep for --roots")
    methods = None if args.methods is None else [m.strip() for m in args.methods.split(",") if m.strip()]
    traffic = [k.strip() for k in args.traffic.split(",") if k.strip()]
    tasks = plan_tasks(
        sizes=sizes,
        hmax=args.hmax if args.hmax is not None else preset["hmax"],
        instances=args.instances if args.instances is not None else preset["instances"],
        methods=methods,
        roots=roots,
        seed=args.seed,
        time_limit=args.time_limit if args.time_limit is not None else preset["time_limit"],
        budget_model=args.budget_model,
        traffic=traffic,
    )
    try:
        with warnings_to_stderr():
            frame = run_experiment(
                tasks,
                out=args.out,
                workers=args.workers,
                scheduler=args.scheduler,
                progress=False if args.no_progress else None,
                wait=args.wait,
            )
    except ExperimentError as exc:
        print(f"milp-topo: error: {exc}", file=sys.stderr)
        return 1
    keys = {t.key() for t in tasks}
    mine = frame[[k in keys for k in frame[KEY_COLUMNS].itertuples(index=False, name=None)]]
    unfinished = int((mine["termination"] == Termination.TIME_LIMIT).sum())
    note = f"; {unfinished} of its rows stopped by the time limit" if unfinished else ""
    # What this run did, apart from what an earlier run had done: a rerun solves nothing it finds in OUT.
    solved, already = frame.attrs.get("solved", 0), frame.attrs.get("already", 0)
    print(f"{solved} solved, {already} already in {args.out} ({len(mine)} rows for {len(tasks)} solves{note})")
    return 0
