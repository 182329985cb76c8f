"""Write a seeded random instance with a traffic pattern robot teams produce.

Nodes are 0..N-1 and the flows total 1.  The same arguments give the same file
on every machine (milp_topo.generators.patterns.make_instance; the patterns'
parameters are in models/experiments.md, "Traffic patterns"):

  uniform       the paper's: f(u,v) ~ U(0,1) for every ordered pair
  convergecast  every robot streams to the base station (the root) at its own
                rate ~ LogNormal(0, 0.5), plus a 5% downlink
  hotspot       max(1, N/10) heavy pairs, each 20-50 times a robot's whole
                background, over a light U(0,1)/(N-1) background
  teams         2..4 teams (at most N/2), 90% of the traffic inside them
  gravity       robots at random positions on the unit square, flows
                m_u m_v / (d^2 + 1/N): near robots talk more
  mixed         a random (seeded) mixture of the five above

Trees: uniform (uniform Pruefer sequence, the paper's), recursive (each robot
links to a random earlier one), geometric (Euclidean minimum spanning tree of
the positions).  The root is drawn at random (seeded), as in the paper.

The file is written atomically (a temporary file in the same directory, then a
rename) and an existing FILE is kept unless --force is given.

Example:  milp-topo generate --traffic teams --nodes 40 --hmax 10 --seed 3 -o teams40.json
"""

from __future__ import annotations

import argparse
import json

from ...core.instance.limits import MAX_LIMIT
from ...errors import OptionError
from ...generators.patterns import BUDGET_MODELS, TRAFFIC_KINDS, TREE_KINDS, default_tree, make_instance
from ..outputs import Output, check_outputs, write_output, write_stdout

NAME = "generate"
HELP = "write a seeded random instance file with a traffic pattern (uniform, teams, gravity, ...)"

# make_instance's argument -> the flag that sets it, so its errors name the flag.
_FLAGS = {"traffic": "--traffic", "n": "--nodes", "seed": "--seed", "hmax": "--hmax", "tree": "--tree"}
_FLAGS["budget_model"] = "--budget-model"
_PRETTY_BELOW = 200  # nodes: smaller files are indented for people and list their flows; larger ones
# are compact and carry the dense ``flow_matrix`` (n rows), far smaller and faster than n(n-1) objects.
MAX_NODES = 5000  # the instance reader's own limit (milp_topo.core.instance.instance.MAX_NODES)


def configure(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("--traffic", metavar="KIND", help=f"traffic pattern: {', '.join(TRAFFIC_KINDS)}")
    p.add_argument("--mission", metavar="KIND", help="a mission instead: explore-converge-split or shifting-hotspot")
    p.add_argument("--nodes", metavar="N", required=True, help=f"number of robots (1..{MAX_NODES})")
    p.add_argument(
        "--hmax",
        metavar="H|unlimited",
        default="unlimited",
        help="movement budget cap: budgets h(v) ~ U{0..H} (see --budget-model); default: unlimited",
    )
    p.add_argument(
        "--tree",
        metavar="KIND",
        default=None,
        help=f"initial tree: {', '.join(TREE_KINDS)} (default: geometric for gravity, uniform otherwise)",
    )
    p.add_argument("--seed", metavar="S", default="0", help="instance number, an integer >= 0 (default 0)")
    p.add_argument(
        "--budget-model",
        metavar="M",
        default="uniform",
        help=f"{' or '.join(BUDGET_MODELS)}: h(v) ~ U{{0..H}} (default, the paper's) or every h(v) = H",
    )
    p.add_argument("-o", "--output", metavar="FILE", required=True, help="instance file to write (JSON)")
    p.add_argument("--force", action="store_true", help="overwrite FILE if it exists")


def run(args: argparse.Namespace) -> int:
    n, seed, hmax = _check_numbers(args)
    out = Output("-o", args.output, overwrite=args.force)
    if args.mission is not None:
        return _run_mission(args, n, seed, hmax, out)
    if args.traffic is None:
        raise OptionError("--traffic", "required (or --mission KIND)")
    tree = args.tree if args.tree is not None else default_tree(args.traffic)
    check_outputs([out], [])  # the one output check: a directory, a missing folder, an existing file without --force
    try:
        inst = make_instance(args.traffic, n, seed=seed, hmax=hmax, tree=tree, budget_model=args.budget_model)
    except OptionError as exc:
        raise OptionError(_FLAGS.get(exc.option, exc.option), exc.problem) from None
    small = n < _PRETTY_BELOW
    doc = inst.to_dict(flows_as="list" if small else "matrix")
    write_output(out, json.dumps(doc, indent=1 if small else None, allow_nan=False) + "\n")
    budgets = "unlimited budgets" if hmax is None else f"hmax {hmax} ({args.budget_model} budgets)"
    write_stdout(
        f"wrote {out.path}: {args.traffic} traffic, {n} nodes, {tree} tree, root {inst.root}, {budgets}, seed {seed}\n"
    )
    return 0


def _run_mission(args: argparse.Namespace, n: int, seed: int, hmax: int | None, out: Output) -> int:
    """``generate --mission KIND``: a seeded mission (:func:`milp_topo.mission.generate.make_mission`)."""
    from ...mission.generate import make_mission

    if args.traffic is not None:
        raise OptionError("--traffic", "a mission's phases choose their own traffic; give --mission or --traffic")
    if args.tree is not None or args.budget_model != "uniform":
        raise OptionError("--tree" if args.tree is not None else "--budget-model", "does not apply to --mission")
    check_outputs([out], [])
    try:
        doc = make_mission(args.mission, n, seed=seed, hmax=hmax)
    except OptionError as exc:
        flag = {"n": "--nodes", "seed": "--seed", "hmax": "--hmax"}.get(exc.option, exc.option)
        raise OptionError(flag, exc.problem) from None
    write_output(out, json.dumps(doc, indent=1 if n < _PRETTY_BELOW else None, allow_nan=False) + "\n")
    phases = len(doc["phases"])
    write_stdout(
        f"wrote {out.path}: {args.mission} mission, {n} nodes, {phases} phases, root {doc['root']}, seed {seed}\n"
    )
    return 0


def _check_numbers(args: argparse.Namespace) -> tuple[int, int, int | None]:
    """``(n, seed, hmax)`` from the flags, each refused in one line above its upper bound (mission or not).

    The lower bounds are make_instance's and make_mission's, which name them.
    """
    n = _integer(args.nodes, "--nodes")
    if n > MAX_NODES:
        raise OptionError(
            "--nodes", f"at most {MAX_NODES}, got {_short(n)} (the largest team the instance reader accepts)"
        )
    seed = _integer(args.seed, "--seed")
    if seed > MAX_LIMIT:
        raise OptionError("--seed", f"at most 2**53 = {MAX_LIMIT}, got {_short(seed)} (an integer JSON keeps exactly)")
    hmax = None if args.hmax.lower() in ("unlimited", "inf", "none", "null") else _integer(args.hmax, "--hmax")
    if hmax is not None and hmax > MAX_LIMIT:
        raise OptionError(
            "--hmax",
            f"at most 2**53 = {MAX_LIMIT}, got {_short(hmax)} (the largest budget an instance holds; "
            "'unlimited' for no cap)",
        )
    return n, seed, hmax


def _short(value: object, *, limit: int = 30) -> str:
    """``value`` as text, its middle left out when it is longer than ``limit`` characters."""
    text = str(value)
    return text if len(text) <= limit else f"{text[:12]}...{text[-6:]} ({len(text)} characters)"


def _integer(text: str, flag: str) -> int:
    try:
        return int(text)
    except ValueError:  # not an integer, or more digits than Python converts
        if text.strip().lstrip("+-").isdigit():
            raise OptionError(flag, f"far too many digits: {_short(text)}") from None
        raise OptionError(flag, f"expected an integer, got {_short(text)!r}") from None
