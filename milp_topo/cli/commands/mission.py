"""Plan a mission of several phases whose traffic changes, with movement energy that carries over.

FILE is an instance file with a "phases" list (models/mission.md): each phase has
a name, a duration (the weight of its traffic) and its flows; the budgets h(v)
are the energy of the whole mission.  Phase t starts from phase t-1's final tree
with the budgets left, and every reconfiguration is replayed by the schedule
simulator.  The objective is the sum over phases of duration x aggregate traffic.

Policies:
  myopic     each phase solved with everything left (the baseline)
  reserve    each phase spends at most a fraction of the energy left
             (--fraction F, or the phase's share of the remaining durations)
  lookahead  each phase's tree chosen among its traffic/total-hops Pareto points,
             scored by its traffic plus the bound of the later phases from the
             energy it leaves (--score bound), or plus the rolling policy's plan
             of the later phases from there (--score rolling: a roll-out that
             keeps the best whole plan found, never worse than rolling)
  rolling    the next --window K phases solved together by the joint MILP, the
             first of them kept, then the window moves on; with --terminal bound
             (the default) every later phase is in the model too, reached from the
             window's last tree with the energy the window leaves, so energy kept
             for a later phase counts
  exact      the optimum over all tree sequences by the joint MILP (any n),
             proven when HiGHS proves it; under a time limit the best sequence
             found and HiGHS's bound
  dp         the optimum by the dynamic program over (tree, energy left),
             n <= 7: the ground truth the joint MILP is checked against

Every result reports the per-phase traffic, hops, remaining energy, the total, a
lower bound on the mission's optimum and the gap; the status is optimal only
when proven.  The bound is each phase's optimum from the initial tree with the
whole energy (valid by the triangle inequality on movement, models/mission.md);
--bound-window K solves runs of K phases together for a stronger one.

Example:  milp-topo mission mission.json --policy exact --plot policies.png
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..outputs import Output, instance_files, picture_errors
from ._common import check_output, emit, positive_int, seed_type, time_left, time_limit_type

NAME = "mission"
HELP = "plan a mission of phases with energy that carries over (myopic, reserve, lookahead, rolling, exact, dp)"
ORDER = 19


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="mission file (an instance JSON with 'phases')")
    p.add_argument(
        "--policy", default="myopic", metavar="P", help="myopic (default), reserve, lookahead, rolling, exact or dp"
    )
    p.add_argument(
        "--method",
        default=None,
        metavar="M",
        help="myopic, reserve, lookahead, rolling: the method of every phase's solve (default milp)",
    )
    p.add_argument("--time-limit", type=time_limit_type, metavar="S", help="seconds for the whole command")
    p.add_argument("--seed", type=seed_type, default=None, metavar="S", help="seed passed to every solve")
    p.add_argument(
        "--fraction", type=float, default=None, metavar="F", help="reserve: share of the energy left, (0, 1]"
    )
    p.add_argument(
        "--candidates",
        type=positive_int,
        default=None,
        metavar="K",
        help="lookahead: Pareto points tried per phase (default 5)",
    )
    p.add_argument(
        "--window",
        type=positive_int,
        default=None,
        metavar="K",
        help="rolling: phases solved together by the joint MILP (default 2); lookahead --score rolling: its base"
        " policy's (default: at most 2, leaving two phases after it)",
    )
    p.add_argument(
        "--terminal",
        default=None,
        metavar="T",
        help="rolling (and lookahead --score rolling): bound (default: the phases after the window valued by the"
        " energy they are left) or none (the window alone)",
    )
    p.add_argument(
        "--score",
        default=None,
        metavar="S",
        help="lookahead: bound (default: the later phases' bound) or rolling (a roll-out of the rolling policy)",
    )
    p.add_argument(
        "--bound-window",
        type=positive_int,
        default=None,
        metavar="K",
        help="myopic, reserve, lookahead, rolling: phases per run of the lower bound (default 1: each phase alone;"
        " more: runs solved by the joint MILP)",
    )
    p.add_argument("--json", action="store_true", help="print exactly one JSON object to stdout")
    p.add_argument("-o", "--output", metavar="OUT", help="also write the JSON result to OUT (never an input file)")
    p.add_argument("--plot", metavar="PNG", help="draw traffic per phase and cumulative energy")
    p.add_argument("--animate", metavar="GIF", help="write the moves of every phase in order as a GIF")


def run(args: argparse.Namespace) -> int:
    from ...core.instance.files import load_json
    from ...mission import run_mission
    from ...mission.model import mission_from_dict

    plot = Output("--plot", args.plot, "picture") if args.plot else None
    animate = Output("--animate", args.animate, "gif") if args.animate else None
    doc = load_json(args.file, "mission")
    args.input_files = instance_files(args.file, doc)  # the phases' side files are inputs too
    check_output(args, plot, animate)  # every output checked before the mission is planned
    mission = mission_from_dict(doc, source=str(args.file), base_dir=Path(args.file).parent)
    result = run_mission(
        mission,
        policy=args.policy,
        method=args.method,
        time_limit=time_left(args),
        seed=args.seed,
        fraction=args.fraction,
        candidates=args.candidates,
        window=args.window,
        terminal=args.terminal,
        score=args.score,
        bound_window=args.bound_window,
    )
    emit(args, result.to_dict(), format_mission(result))  # printed and flushed first: pictures take seconds
    if plot is not None:
        from ...mission.draw import plot_policies

        with picture_errors(plot):  # written atomically: a failure keeps the old file
            plot_policies([result], plot.path, title=mission.name)
    if animate is not None and result.phases:
        from ...mission.draw import animate_mission

        with picture_errors(animate):
            animate_mission(result, animate.path)
    return 0


def format_mission(result) -> str:
    """The human report: the summary and one line per phase."""
    m = result.mission
    total = result.total
    lines = [
        f"mission   {m.name} ({m.n} robots, {len(m.phases)} phases, root {m.base.root})",
        f"policy    {result.policy} (method {result.method})",
        f"status    {result.status} ({result.termination})" + (f": {result.reason}" if result.reason else ""),
        f"objective {total:.6g}" if math.isfinite(total) else "objective none (no full sequence)",
        f"bound     {result.lower_bound:.6g}"
        + (f"  (gap {100 * result.gap:.2f}%)" if math.isfinite(total) and not math.isnan(result.gap) else ""),
        f"time      {result.seconds:.3f} s",
    ]
    if result.info.get("first_window_exact"):
        lines.append("note      the first window held every phase (at most one as a tail): the exact method here")
    lines += [
        "",
        f"{'phase':<16} {'duration':>8} {'traffic':>12} {'weighted':>12} {'hops':>5} {'rounds':>6} {'energy left':>11}",
    ]
    for p in result.phases:
        left = p.remaining_energy()
        lines.append(
            f"{p.name[:16]:<16} {p.duration:>8.4g} {p.traffic:>12.6g} {p.weighted:>12.6g} {p.hops:>5} "
            f"{p.plan.num_rounds:>6} {'unlimited' if left is None else left:>11}"
        )
    return "\n".join(lines)
