"""Benchmark of degree limits (issue 24): the default command before and now, at a 60 s limit, and local's gap.

Every cell is one generated instance (``make_instance(traffic, n, seed, hmax)``, every
robot limited to degree ``d``: ``"default_max_degree": d`` in the file), run as
``milp-topo solve FILE --time-limit 60 --json`` in a fresh process, once on a
baseline copy of the package ("before": an unpacked ``git archive`` of
``--baseline``, or ``--baseline-tree``) and once on the working tree ("now"),
alternately ``--repeats`` times, so that the machine's load hits both alike; then
``--method local`` (no time limit) once per repeat.  Each column shows the median
whole-command wall time, the median gap to the reported bound (``proven`` when
every run proved the tree optimal, else the number proven of the runs) and, for
local, its gap to its own bound.  Peak memory is the child's ``ru_maxrss``.

The targets of the issue are summed up below the table: n = 20, d = 3 proven with
a median under 10 s; n = 30, d = 3 under 30 s; n = 50, d = 4 under 60 s; n = 100,
d = 4 and n = 20, d = 2 a gap of at most 1% by the limit.

Examples
--------
The issue's grid (hours; ``--repeats 3`` on the target cells)::

    nice -n 5 python benchmarks/bench_degree.py --baseline e6012b3 --repeats 3

A quick look::

    python benchmarks/bench_degree.py --traffic hotspot --sizes 20 --degrees 3 --hmax 10 --no-baseline
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_exact import _baseline_tree, _run  # noqa: E402 (the same fresh-process runner and baseline copy)

from milp_topo.generators.patterns import make_instance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
TARGET_CELLS = {(20, 3), (30, 3), (50, 4), (100, 4), (20, 2)}  # (n, d) of the targets


def _summary(runs: list[dict]) -> dict:
    """Median wall, median gap, proven count and the statuses of a cell's runs of one column."""
    walls = [r["wall"] for r in runs]
    js = [r.get("json") for r in runs if "json" in r]
    gaps = [j["gap"] if j.get("gap") is not None else (0.0 if j.get("status") == "optimal" else None) for j in js]
    known = [g for g in gaps if g is not None]
    objectives = [j["objective"] for j in js if j.get("objective") is not None]
    return {
        "wall": statistics.median(walls),
        "gap": statistics.median(known) if known else None,
        "proven": sum(j.get("status") == "optimal" for j in js),
        "infeasible": sum(j.get("status") == "infeasible" for j in js),
        "runs": len(runs),
        "killed": sum(bool(r.get("killed")) for r in runs),
        "errors": sum("json" not in r and not r.get("killed") for r in runs),
        "peak_mb": max((r["peak_mb"] for r in runs), default=float("nan")),
        "objective": statistics.median(objectives) if objectives else float("nan"),
    }


def _show(s: dict) -> str:
    """One column: status (proven / infeasible / the gap), median wall."""
    if s["errors"] == s["runs"]:
        return "error"
    if s["infeasible"] == s["runs"] - s["errors"] - s["killed"] and s["infeasible"]:
        what = "infeasible" if s["infeasible"] == s["runs"] else f"infeasible {s['infeasible']}/{s['runs']}"
    elif s["proven"] == s["runs"]:
        what = "proven"
    elif s["gap"] is None:
        what = "no tree"
    else:
        what = f"gap {100 * s['gap']:.2f}%" + (f" ({s['proven']}/{s['runs']} proven)" if s["proven"] else "")
    return f"{what}, {s['wall']:.1f} s"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--traffic", nargs="+", default=["uniform", "hotspot", "teams"])
    p.add_argument("--sizes", nargs="+", type=int, default=[20, 30, 50, 100])
    p.add_argument("--degrees", nargs="+", type=int, default=[2, 3, 4], help="0: no degree limit (the control)")
    p.add_argument("--hmax", nargs="+", type=int, default=[3, 10])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-limit", type=float, default=60.0, help="the default command's --time-limit (0: none)")
    p.add_argument("--baseline", default="e6012b3", help="the revision 'before' runs (main when issue 24 began)")
    p.add_argument("--baseline-tree", type=Path, help="an unpacked copy of the baseline instead of git archive")
    p.add_argument("--no-baseline", action="store_true", help="skip the 'before' column")
    p.add_argument("--repeats", type=int, default=1, help="alternating runs per target cell (others: one)")
    p.add_argument("--all-repeats", action="store_true", help="--repeats on every cell, not only the targets'")
    p.add_argument("--now-tree", type=Path, help="an unpacked copy of the code to run as 'now' (default: this tree)")
    p.add_argument("--out", type=Path, default=RESULTS / "bench_degree.md")
    args = p.parse_args(argv)
    now_tree = args.now_tree or ROOT

    work = Path(tempfile.mkdtemp(prefix="bench_degree_"))
    base = None if args.no_baseline else (args.baseline_tree or _baseline_tree(args.baseline, work / "baseline"))
    limit = ["--time-limit", f"{args.time_limit:g}"] if args.time_limit > 0 else []
    kill = args.time_limit * 3 + 60 if args.time_limit > 0 else 600.0  # a 'before' run past this is killed
    raw: list[dict] = []
    lines = [
        "# bench_degree: degree limits, the default command before and now",
        "",
        f"`python benchmarks/bench_degree.py {' '.join(argv if argv is not None else sys.argv[1:])}`; "
        f"before = `{args.baseline}`"
        + ("" if base else " (not run)")
        + "; `milp-topo solve FILE "
        + (f"--time-limit {args.time_limit:g} " if limit else "")
        + "--json` (d = 0: no degree limit), one fresh process per run, before and now alternately; the target cells "
        f"(n, d) in {sorted(TARGET_CELLS)} {args.repeats} time(s), the others once; medians of wall time "
        "(whole command) and of the gap to the reported bound; local: `--method local` without a time limit.",
        "",
        "| traffic | n | d | h_max | before | now | local (its gap, wall) | now: objective / before | peak MB now |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for n in args.sizes:
        for d in args.degrees:
            for hmax in args.hmax:
                for traffic in args.traffic:
                    inst = make_instance(traffic, n, seed=args.seed, hmax=hmax)
                    if d > 0:
                        inst = inst.with_limits(default_max_degree=d)
                    path = work / f"{traffic}-n{n}-d{d}-h{hmax}-s{args.seed}.json"
                    inst.to_json(path)
                    reps = args.repeats if (args.all_repeats or (n, d) in TARGET_CELLS) else 1
                    befores, nows, locals_ = [], [], []
                    for _ in range(reps):  # alternately, so that the machine's load hits both alike
                        if base is not None:
                            befores.append(_run(base, ["solve", str(path), "--json", *limit], kill_after=kill))
                        nows.append(_run(now_tree, ["solve", str(path), "--json", *limit]))  # never killed: the subject
                        locals_.append(_run(now_tree, ["solve", str(path), "--json", "--method", "local"]))
                    now, local = _summary(nows), _summary(locals_)
                    before = _summary(befores) if befores else None
                    ratio = (
                        f"{now['objective'] / before['objective']:.4f}"
                        if before and before["objective"] == before["objective"] and before["objective"]
                        else "-"
                    )
                    row = [
                        traffic,
                        n,
                        d,
                        hmax,
                        _show(before) if before else "-",
                        _show(now),
                        _show(local),
                        ratio,
                        f"{now['peak_mb']:.0f}",
                    ]
                    lines.append("| " + " | ".join(str(x) for x in row) + " |")
                    print(lines[-1], flush=True)
                    raw.append(
                        {"traffic": traffic, "n": n, "d": d, "hmax": hmax, "now": now, "before": before, "local": local}
                    )
    lines += ["", "## The targets", ""] + _targets(raw)
    args.out.write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps(raw, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


def _targets(raw: list[dict]) -> list[str]:
    """The issue's targets, read off the table's 'now' column (medians over the cells of each (n, d))."""
    out = []
    for (n, d), what in (
        ((20, 3), "proven, median under 10 s"),
        ((30, 3), "proven under 30 s"),
        ((50, 4), "proven under 60 s"),
        ((100, 4), "gap at most 1% by the limit"),
        ((20, 2), "gap at most 1% by the limit"),
    ):
        cells = [r for r in raw if r["n"] == n and r["d"] == d]
        if not cells:
            continue
        proven = sum(r["now"]["proven"] == r["now"]["runs"] for r in cells)
        infeasible = sum(r["now"]["infeasible"] == r["now"]["runs"] for r in cells)
        walls = [r["now"]["wall"] for r in cells]
        gaps = [r["now"]["gap"] for r in cells if r["now"]["gap"] is not None]
        out.append(
            f"- n = {n}, d = {d} ({what}): {proven} of {len(cells)} cells proven, {infeasible} proven infeasible; "
            f"median wall {statistics.median(walls):.1f} s (worst {max(walls):.1f} s); "
            + (f"worst gap {100 * max(gaps):.2f}%, median gap {100 * statistics.median(gaps):.2f}%" if gaps else "")
        )
    return out


if __name__ == "__main__":
    sys.exit(main())
