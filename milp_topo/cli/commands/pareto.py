"""The exact trade-off between aggregate traffic and the team's total movement.

Solves the instance under a team movement budget H (max_total_hops) from the
budget-only optimum's total hops down to 0 (the epsilon-constraint method) and
keeps the Pareto-optimal points: each is the least traffic reachable with at
most that many hops in all.  With --method milp (default) every point is a
proven optimum; --method greedy gives the paper's heuristic's points, each
with its gap to a proven lower bound (the strongest bound proven at a larger
budget earlier in the sweep: the optimum never rises with the budget).  The
per-node budgets and degree limits of the instance apply throughout.
"""

from __future__ import annotations

import argparse
import csv
import io
import math

from ..outputs import Output, picture_errors, picture_formats
from ..progress_display import add_progress_options, showing_progress, verbose_options
from ._common import (
    add_instance_options,
    add_limit_options,
    apply_limits,
    check_output,
    emit_text_and_json,
    load_instance,
    seed_type,
    time_left,
    time_limit_type,
    write_atomically,
)

NAME = "pareto"
HELP = "the exact trade-off of aggregate traffic against the team's total hops"


def configure(p: argparse.ArgumentParser) -> None:
    add_instance_options(p)
    p.add_argument("--method", default="milp", metavar="M", help="milp (default, every point proven), bnb or greedy")
    p.add_argument("--root", metavar="ID", help="root node id (default: the file's root)")
    p.add_argument("--seed", type=seed_type, default=None, metavar="S", help="seed for generated parts (OCST files)")
    p.add_argument("--time-limit", type=time_limit_type, metavar="S", help="seconds for the whole sweep")
    add_limit_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object: {points: [{total_hops, ...}]}")
    p.add_argument("-o", "--output", metavar="CSV", help="write the points as CSV (never an input file)")
    p.add_argument(
        "--plot",
        metavar="PNG",
        help="draw the frontier, with the greedy's points beside it (format by extension: .png, .svg, .pdf, ...)",
    )
    add_progress_options(p)


def run(args: argparse.Namespace) -> int:
    from ...experiments.pareto import pareto_frontier

    instance = apply_limits(load_instance(args), args)
    plot = Output("--plot", args.plot, "picture") if args.plot else None
    check_output(args, plot)  # -o and --plot against the inputs (side files included) and each other
    options = verbose_options(args, args.method, {})
    with showing_progress(args, label="pareto", log=bool(options.get("tee"))):
        frontier = pareto_frontier(instance, method=args.method, root=args.root, time_limit=time_left(args), **options)
    if args.output:
        buf = io.StringIO()
        writer = csv.DictWriter(
            buf, fieldnames=["method", "total_hops", "objective", "status", "lower_bound", "gap", "team_budget"]
        )
        writer.writeheader()
        writer.writerows(frontier.rows())
        write_atomically(args.output, buf.getvalue())
    emit_text_and_json(args, frontier.to_dict(), _table(frontier, instance.name))  # printed before the picture
    if plot is not None:
        from ...experiments.pareto_plot import plot_frontier

        greedy = None
        if args.method != "greedy":  # the greedy's points beside the frontier, for the picture only
            with showing_progress(args, label="pareto (greedy, for --plot)", log=False):
                greedy = pareto_frontier(instance, method="greedy", root=args.root, time_limit=time_left(args))
        with picture_errors(plot):  # written atomically: a failure keeps the old file
            plot_frontier(frontier, greedy, path=args.plot, title=instance.name)
    return 0


def plot_formats() -> list[str]:
    """The picture formats ``--plot`` writes: matplotlib's, except ``pgf`` (which needs a LaTeX installation)."""
    return picture_formats()


def _table(frontier, name: str) -> str:
    lines = [
        f"instance  {name}",
        f"method    {frontier.method}  ({frontier.solves} solves, {frontier.seconds:.2f} s; "
        + ("every point proven optimal" if frontier.proven else "NOT every point proven: see status")
        + ("" if frontier.complete else "; stopped by the time limit before budget 0")
        + ")",
        "",
        f"{'total hops':>10}  {'traffic':>12}  {'gap':>8}  status",
    ]
    lines += [f"{p.total_hops:>10}  {p.objective:>12.6g}  {_gap(p.gap):>8}  {p.status}" for p in frontier.points]
    return "\n".join(lines)


def _gap(gap: float) -> str:
    """The point's gap to its proven bound, as ``solve`` prints it (``-`` without a finite bound)."""
    return f"{100 * gap:.2f}%" if math.isfinite(gap) else "-"
