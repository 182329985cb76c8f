"""HiGHS's node throughput on the degree-limited models: option sets, and an outer branching on anchors (issue 24).

``models/degree_limits.md`` section 6 found that on the degree-limited cells HiGHS
ends the minute at node 0 or 1: root cut rounds, then the sub-MIP heuristics (RINS,
RENS).  This script asks whether that changes when HiGHS is told to branch, on the
*same* model the default command hands to HiGHS: each cell's instance
(``make_instance(traffic, n, seed, hmax).with_limits(default_max_degree=d)``) goes
through ``milp_topo.solve(..., time_limit=LIMIT)`` up to the HiGHS call, whose
standard form, MIP start, cutoff and options are captured (the method's own run is
stopped there); then HiGHS runs on that model once per option set of ``--sets``
(alternating over ``--repeats``, so the machine's load hits them alike) with
``--highs-limit`` seconds, and the table gives its gap ``(primal - dual) / primal`` and
its nodes.  The sets add to the method's options (the root LP by IPX, ``presolve_mode``
2, exact gaps); ``default`` adds nothing.

``--children K``: the outer branching of the brief, measured before it is built: the
``K`` moving robots of largest requirement, each child one combination of their
anchors (or staying), those columns fixed to 1, HiGHS's root only (``mip_max_nodes``
1) from the same start; each child's root bound and seconds, against the model's own
root bound.  A child whose bound is above the incumbent is pruned; the least child
bound is the bound of the split.

Usage::

    nice -n 5 python benchmarks/bench_degree_options.py                       # the stored table
    python benchmarks/bench_degree_options.py --cells hotspot:30:3 --sets default nosub --children 2
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import milp_topo  # noqa: E402
from milp_topo.core.contract.result import Deadline  # noqa: E402
from milp_topo.exact.milp import direct  # noqa: E402
from milp_topo.exact.milp.highs import DEFAULT_SETTINGS, solve_standard_form  # noqa: E402
from milp_topo.generators.patterns import make_instance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"

_NOSUB = {
    "mip_heuristic_run_rins": False,
    "mip_heuristic_run_rens": False,
    "mip_heuristic_run_root_reduced_cost": False,
}
_BRANCH = {"mip_allow_cut_separation_at_nodes": False, "mip_pscost_minreliable": 0}

#: Option sets added to the method's own.  ``effort0``: ``mip_heuristic_effort`` 0, which in
#: HiGHS 1.16.1 does *not* switch the root's sub-MIPs off (measured: 36.9k of 43.4k LP
#: iterations still in heuristics); ``nosub`` switches them off by name.
SETS: dict[str, dict[str, Any]] = {
    "default": {},
    "effort0": {"mip_heuristic_effort": 0.0},
    "nosub": dict(_NOSUB),
    "nosub_rel0": {**_NOSUB, "mip_pscost_minreliable": 0},
    "branch": dict(_BRANCH),
    "nosub_branch": {**_NOSUB, **_BRANCH},
    "simplex_root": {"mip_lp_solver": "choose"},
}

#: An outer branching with more children than this is not run (each child pays a whole root).
MAX_CHILDREN = 12

DEFAULT_CELLS = ["hotspot:20:3", "hotspot:30:3", "uniform:30:3", "hotspot:50:4", "uniform:50:4"]


@dataclasses.dataclass
class Captured:
    """What the default command hands to HiGHS: the model, its MIP start, cutoff and options."""

    model: Any
    cutoff: float | None
    options: dict[str, Any]


class _Stop(Exception):
    pass


def capture(inst: milp_topo.Instance, limit: float) -> Captured | None:
    """Run the default command's policy on ``inst`` up to its HiGHS call and keep what it would solve."""
    seen: list[Captured] = []
    real = direct.solve_direct

    def grab(model, *, deadline, settings, cutoff=None):
        seen.append(Captured(model, cutoff, dict(settings.options)))
        raise _Stop

    direct.solve_direct = grab
    try:
        milp_topo.solve(inst, time_limit=limit)
    except _Stop:
        pass
    finally:
        direct.solve_direct = real
    return seen[0] if seen else None


def run_highs(cap: Captured, extra: dict[str, Any], seconds: float, form: Any = None) -> dict[str, Any]:
    """HiGHS on the captured model (or ``form``, the same with columns fixed) with ``extra`` added."""
    settings = dataclasses.replace(DEFAULT_SETTINGS, options={**cap.options, **extra}, seed=0)
    t = time.perf_counter()
    res = solve_standard_form(
        form if form is not None else cap.model.form,
        deadline=Deadline.after(seconds),
        settings=settings,
        start=cap.model.start,
        cutoff=cap.cutoff,
    )
    gap = None
    if res.objective is not None and res.bound is not None:
        gap = (res.objective - res.bound) / abs(res.objective)
    return {
        "primal": res.objective,
        "dual": res.bound,
        "gap": 0.0 if res.proven else gap,
        "proven": res.proven,
        "infeasible": res.infeasible or res.cut_off,
        "nodes": res.nodes,
        "seconds": time.perf_counter() - t,
    }


def children(cap: Captured, inst: milp_topo.Instance, k: int, seconds: float) -> list[str]:
    """The outer branching on the anchors of the ``k`` heaviest moving robots: each child's root."""
    red, cols = cap.model.red, cap.model.cols
    sym = inst.normalized.sym_flows
    heavy = sorted(red.movable, key=lambda v: -float(sym[v].sum()))[:k]
    choices = [[("anchor", (v, int(w))) for w in red.anchors[v]] + [("nonmoving", v)] for v in heavy]
    count = int(np.prod([len(c) for c in choices]))
    if count > MAX_CHILDREN:
        return [f"{count} children (more than {MAX_CHILDREN}): not run"]
    root = run_highs(cap, {"mip_max_nodes": 1}, seconds)
    lines = [
        f"heaviest moving robots {[inst.label(v) for v in heavy]} (anchors {[len(c) - 1 for c in choices]}); "
        f"the model's root: bound {root['dual']:.6g}, incumbent {root['primal']:.6g}, {root['seconds']:.1f} s",
        "",
        "| child (fixed to 1) | root bound | above the incumbent | seconds |",
        "| --- | --- | --- | --- |",
    ]
    incumbent = root["primal"]
    for combo in itertools.product(*choices):
        lower = np.array(cap.model.form.col_lower, dtype=float)
        for key in combo:
            lower[cols[key]] = 1.0
        form = dataclasses.replace(cap.model.form, col_lower=lower)
        r = run_highs(cap, {"mip_max_nodes": 1}, seconds, form=form)
        name = ", ".join(f"{key[0]}{key[1]}" for key in combo)
        if r["infeasible"]:
            lines.append(f"| {name} | infeasible / cut off | yes | {r['seconds']:.1f} |")
            continue
        above = "yes" if r["dual"] is not None and incumbent is not None and r["dual"] > incumbent else "no"
        lines.append(f"| {name} | {r['dual']:.6g} | {above} | {r['seconds']:.1f} |")
    return lines


def _load() -> str:
    return Path("/proc/loadavg").read_text().split()[0] if Path("/proc/loadavg").exists() else "?"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", nargs="+", default=DEFAULT_CELLS, help="traffic:n:d (h_max from --hmax)")
    ap.add_argument("--hmax", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sets", nargs="+", default=["default", "nosub", "branch", "nosub_branch"], choices=list(SETS))
    ap.add_argument("--limit", type=float, default=60.0, help="the command's --time-limit, up to HiGHS (default 60)")
    ap.add_argument("--highs-limit", type=float, default=55.0, help="HiGHS's seconds per run (default 55)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--children", type=int, default=0, help="the outer branching on the K heaviest movers' anchors")
    ap.add_argument("--child-limit", type=float, default=40.0, help="HiGHS's seconds per child root (default 40)")
    ap.add_argument("--out", type=Path, default=RESULTS / "bench_degree_options.md")
    args = ap.parse_args(argv)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    lines = [
        "# HiGHS on the degree-limited models: option sets (and an outer branching)",
        "",
        f"`python benchmarks/bench_degree_options.py {' '.join(argv if argv is not None else sys.argv[1:])}` "
        f"at `{commit.stdout.strip()}`; HiGHS {args.highs_limit:g} s on the model the default command "
        f"(`--time-limit {args.limit:g}`) hands it; gap (median over {args.repeats} run(s)) and nodes; "
        "the load average (1 min) when each cell began.",
        "",
        "| cell | load | " + " | ".join(args.sets) + " |",
        "|" + " --- |" * (2 + len(args.sets)),
    ]
    extra_lines: list[str] = []
    for cell in args.cells:
        traffic, n, d = cell.split(":")
        inst = make_instance(traffic, int(n), seed=args.seed, hmax=args.hmax).with_limits(default_max_degree=int(d))
        cap = capture(inst, args.limit)
        load = _load()
        if cap is None:
            lines.append(f"| {cell} | {load} | " + " | ".join("no model (proven first)" for _ in args.sets) + " |")
            continue
        runs: dict[str, list[dict]] = {s: [] for s in args.sets}
        for _ in range(args.repeats):
            for s in args.sets:
                runs[s].append(run_highs(cap, SETS[s], args.highs_limit))
        cells = []
        for s in args.sets:
            gaps = [r["gap"] for r in runs[s] if r["gap"] is not None]
            gap = f"{100 * statistics.median(gaps):.2f}%" if gaps else "-"
            nodes = statistics.median(r["nodes"] for r in runs[s])
            cells.append(f"{gap} ({nodes:g} nodes)")
        lines.append(f"| {cell} | {load} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
        _write(args.out, lines + extra_lines)
        if args.children:
            extra_lines += ["", f"## Outer branching, {cell}", ""] + children(
                cap, inst, args.children, args.child_limit
            )
            _write(args.out, lines + extra_lines)
    _write(args.out, lines + extra_lines)
    print("\n".join(lines + extra_lines))
    return 0


def _write(out: Path, lines: list[str]) -> None:
    """The table so far (after every cell: a run stopped early keeps what it measured)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
