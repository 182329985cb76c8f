"""Benchmark of the subset DP (``exact/subsets``): its seconds and memory against the number of movable robots.

For each ``m`` in ``--movable`` the first seed whose instance
(``make_instance(traffic, n, seed, hmax)`` with every robot limited to degree
``d``) has exactly ``m`` movable robots is solved by ``milp-topo solve FILE --json``
(the default command, no time limit) in a fresh process, ``--repeats`` times.  The
table gives the medians of the DP's own seconds (``info.subsets.seconds``) and of
the whole command's wall time, the largest peak memory (the child's ``ru_maxrss``),
whether the DP gave the proof (``shortcut = subsets``), the most open robots of a
table (``info.subsets.widest``) and the pairs the DP's plan counts before it runs
(``layout.plan``, the scope's estimate).  The first run of a
session also pays numba's compilation once (its cache then serves every process).

Examples
--------
The figures of ``models/degree_limits.md`` section 8::

    python benchmarks/bench_subsets.py --movable 13 14 15 16 17 18 19 20 --repeats 3

and of section 8b (tables over their open robots; n = 50, d = 4)::

    python benchmarks/bench_subsets.py --nodes 50 --degree 4 --movable 24 28 31 --repeats 3

A quick look::

    python benchmarks/bench_subsets.py --movable 13 16 --repeats 1 --out /tmp/bench_subsets.md
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_exact import _run  # noqa: E402 (the same fresh-process runner)

from milp_topo.core.bounds.nonmoving import forced_nonmoving  # noqa: E402
from milp_topo.exact.subsets.layout import plan  # noqa: E402
from milp_topo.generators.patterns import make_instance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"


def _instance(traffic: str, n: int, m: int, hmax: int, degree: int, seeds: int):
    """The first seed's instance with exactly ``m`` movable robots, or ``None``."""
    for seed in range(seeds):
        inst = make_instance(traffic, n, seed=seed, hmax=hmax)
        if int((~forced_nonmoving(inst, inst.root_index())).sum()) == m:
            return seed, inst.with_limits(default_max_degree=degree)
    return None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--traffic", default="uniform")
    p.add_argument("--nodes", type=int, default=30)
    p.add_argument("--hmax", type=int, default=10)
    p.add_argument("--degree", type=int, default=3)
    p.add_argument("--movable", nargs="+", type=int, default=[13, 14, 15, 16, 17, 18, 19, 20])
    p.add_argument("--seeds", type=int, default=60, help="seeds searched for each m")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--time-limit", type=float, help="the command's --time-limit (default: none)")
    p.add_argument("--out", type=Path, default=RESULTS / "bench_subsets.md")
    args = p.parse_args(argv)
    limit = [] if args.time_limit is None else ["--time-limit", str(args.time_limit)]
    if args.out.resolve().parent == RESULTS.resolve() and args.out.exists():
        args.out = args.out.with_name(f"{args.out.stem}_{_stamp()}{args.out.suffix}")  # never overwrite a result
    work = Path(tempfile.mkdtemp(prefix="bench_subsets_"))
    lines = [
        "# bench_subsets: the subset DP against the number of movable robots",
        "",
        f"`python benchmarks/bench_subsets.py {' '.join(argv if argv is not None else sys.argv[1:])}`: "
        f"{args.traffic} traffic, n = {args.nodes}, h_max {args.hmax}, every degree at most {args.degree}; "
        f"`milp-topo solve FILE --json` in a fresh process, {args.repeats} run(s) each, medians.",
        "",
        "| m | seed | widest table | planned pairs | DP s | whole command s | peak MB | proof | objective |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for m in args.movable:
        found = _instance(args.traffic, args.nodes, m, args.hmax, args.degree, args.seeds)
        if found is None:
            lines.append(f"| {m} | none of {args.seeds} seeds | | | | | | | |")
            continue
        seed, inst = found
        path = work / f"{args.traffic}-n{args.nodes}-m{m}-s{seed}.json"
        inst.to_json(path)
        runs = [_run(ROOT, ["solve", str(path), "--json", *limit]) for _ in range(args.repeats)]
        js = [r["json"] for r in runs if "json" in r]
        dp = [j["subsets"]["seconds"] for j in js if "seconds" in j.get("subsets", {})]
        proof = {j.get("shortcut", j.get("status")) for j in js}
        widest = {j["subsets"].get("widest", "-") for j in js if "subsets" in j}
        pairs = plan(inst, inst.root_index()).pairs
        lines.append(
            f"| {m} | {seed} | {', '.join(map(str, sorted(widest, key=str)))} | {pairs:.2g} | "
            f"{statistics.median(dp):.2f} | {statistics.median(r['wall'] for r in runs):.2f} | "
            f"{max(r['peak_mb'] for r in runs):.0f} | {', '.join(sorted(map(str, proof)))} | "
            f"{js[0]['objective']:.6g} |"
            if dp
            else f"| {m} | {seed} | | {pairs:.2g} | - | {statistics.median(r['wall'] for r in runs):.2f} || {proof} | |"
        )
        print(lines[-1], flush=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


def _stamp() -> str:
    import time

    return time.strftime("%Y%m%d-%H%M%S")


if __name__ == "__main__":
    raise SystemExit(main())
