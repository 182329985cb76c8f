"""Plan the reconfiguration: the root's M.Dest messages and the robots' hop schedule.

Give the final tree as TREE (JSON with "edges" or "parent", as `evaluate` reads
it, or `solve --json` output), or let `plan` solve for it with --method (default
milp).  Prints Algorithm 1's messages (anchor label and desired label of every
moving node) and the hops in rounds: in one hop a leaf changes its link from a
node to one of that node's neighbours; the hops of a round are each valid at the
round's start and can run at the same time.  The schedule is replayed by the
simulator (a connected tree after every hop, Gf at the end, each node exactly its
m(v) hops) before it is printed.  A TREE over budget still gets a plan, with a
warning.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ...core.instance.instance import InstanceError, read_tree
from ...core.tree.evaluate import evaluate
from ...dispatch import resolve_root, solve
from ...errors import OptionError, SolverBug
from ...plan import Plan, ScheduleError, build_plan, format_plan, simulate
from ...registry import METHODS
from ..outputs import Output, picture_errors
from ._common import (
    add_instance_options,
    add_method_options,
    add_output_options,
    check_output,
    check_tree_root,
    command_seconds,
    emit,
    format_solution,
    load_instance,
    method_flags,
    method_options,
    time_left,
    time_limit_type,
)

NAME = "plan"
HELP = "messages and hop schedule that turn the initial tree into a final tree"


def configure(p: argparse.ArgumentParser) -> None:
    add_instance_options(p)
    p.add_argument(
        "tree_file",
        metavar="TREE",
        nargs="?",
        help="final tree: JSON with 'edges' or 'parent' (default: solve with --method)",
    )
    p.add_argument(
        "--method",
        default=None,
        metavar="M",
        help="solve for the final tree with this method, one of "
        + ", ".join(METHODS)
        + " (default milp; not with TREE)",
    )
    p.add_argument(
        "--root",
        metavar="ID|random|best",
        help="root node id, 'random' (seeded) or 'best' (solve every root; not with TREE); "
        "default: the instance's root, else the tree file's",
    )
    p.add_argument("--seed", type=int, default=None, metavar="S", help="seed for random roots and generated parts")
    p.add_argument("--time-limit", type=time_limit_type, metavar="S", help="seconds for --method")
    add_method_options(p)
    add_output_options(p)
    g = p.add_argument_group("pictures (PNG, or any format matplotlib writes, by extension)")
    g.add_argument("--draw", metavar="OUT.png", help="initial and final trees side by side")
    g.add_argument("--frames", metavar="OUT.png", help="the schedule as a strip of frames, one per round")
    g.add_argument("--animate", metavar="OUT.gif", help="the schedule as an animated GIF")


def run(args: argparse.Namespace) -> int:
    instance = load_instance(args)
    check_output(args, *_picture_outputs(args))  # before solving, which may take long
    header: list[tuple[str, str]] = []
    extra: dict[str, object] = {}
    if args.tree_file is not None:
        solving = ["--method", "--time-limit", *method_flags()]
        for flag in solving:
            if getattr(args, flag.removeprefix("--").replace("-", "_"), None) is not None:
                raise OptionError(flag, "applies when solving; a TREE file is given")
        edges, tree_root = read_tree(args.tree_file, instance)
        if args.root == "best":
            raise OptionError("--root", "'best' needs solving; give --method instead of TREE")
        if args.root is not None:
            root = resolve_root(instance, args.root, args.seed)
        elif instance.root is not None:
            check_tree_root(args.tree_file, tree_root, instance, instance.root, explicit=False)
            root = instance.root_index()
        elif tree_root is not None:
            root = instance.resolve(tree_root)
        else:
            raise InstanceError(args.tree_file, "root", "neither the instance nor the tree names a root; pass --root")
        ev = evaluate(instance, edges, root=instance.nodes[root])
        header.append(("final tree", f"{args.tree_file}"))
        extra["source"] = {"tree": str(args.tree_file)}
    else:
        method = args.method or "milp"
        options = method_options(args, method)
        sol = solve(instance, method=method, root=args.root, seed=args.seed, time_limit=time_left(args), **options)
        if not sol.has_tree:  # no tree meets the limits: nothing to plan, and not an error
            emit(args, sol.to_dict(), format_solution(sol, total_seconds=command_seconds(args)))
            return 0
        ev = sol.evaluation
        header.append(("final tree", f"method {method}, status {sol.status}"))
        extra["source"] = {"method": method, "status": str(sol.status), "lower_bound": sol.lower_bound, "gap": sol.gap}
    plan = build_plan(ev, check=False)
    try:
        simulate(ev, plan.rounds)
    except ScheduleError as exc:  # our own schedule failing our own rules is a bug
        raise SolverBug(f"the hop schedule failed the simulator: {exc}") from exc

    payload = plan.to_dict()
    payload.update(extra)
    payload["simulated"] = True
    inst = instance
    header = [
        ("instance", f"{inst.name} ({inst.n} nodes, root {ev.root})"),
        *header,
        ("traffic", f"{ev.initial_cost:.6g} -> {ev.cost:.6g}"),
        (
            "schedule",
            f"{len(plan.messages)} moving nodes, {plan.total_hops} hops in {plan.num_rounds} rounds "
            "(checked by the simulator)",
        ),
    ]
    width = max(len(k) for k, _ in header)
    lines = [f"{k:<{width}}  {v}" for k, v in header]
    if not ev.feasible:
        bad = "; ".join(x.describe() for x in ev.violations)
        print(f"milp-topo: warning: the final tree breaks limits: {bad}", file=sys.stderr)
        lines.append(f"{'limits':<{width}}  EXCEEDED: {bad}")
    lines += ["", format_plan(plan)]

    emit(args, payload, "\n".join(lines))  # printed and flushed first: the pictures can take seconds
    _pictures(args, plan)
    return 0


_PICTURES = ("draw", "frames", "animate")


def _picture_outputs(args: argparse.Namespace) -> list[Output]:
    """``--draw``, ``--frames`` (any format matplotlib writes) and ``--animate`` (a GIF), as given."""
    return [
        Output(f"--{opt}", getattr(args, opt), "gif" if opt == "animate" else "picture")
        for opt in _PICTURES
        if getattr(args, opt)
    ]


def _pictures(args: argparse.Namespace, plan: Plan) -> None:
    wanted = _picture_outputs(args)
    if not wanted:
        return
    from ...plan import draw  # matplotlib is imported only when a picture is asked for

    writers = {"--draw": draw.draw_trees, "--frames": draw.draw_frames, "--animate": draw.animate_plan}
    for out in wanted:
        with picture_errors(out):  # each written atomically: a failure keeps the old file
            writers[out.flag](plan, Path(out.path))
