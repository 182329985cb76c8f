"""Benchmark the bnb's searched shares (``models/bnb.md`` section 3d): before and now, alternating.

Each cell is one instance from ``milp-topo generate --traffic T --nodes N --hmax H
--seed S``, written once by this tree's generator so both columns read the same
file.  Every run is one CLI call in a fresh process, whole-command wall time:
``solve FILE --method bnb --no-shortcut --time-limit L --json`` and, for the cells
given to ``--certify``, ``certify FILE --time-limit L --json``.  "Before" runs the
code in ``--before`` (a checkout, unchanged during the session), "now" this tree;
the two alternate within each repetition (before, now, before, now, ...) so the
machine's load falls on both alike.  A run that ends on its time limit is not
repeated (its time is the limit).  Medians and the ratio before / now are written
to ``benchmarks/results/bench_bnb_shares.md`` (``--out``), with the load average.

This session's cells (issue 29)::

    nice -n 5 python benchmarks/bench_bnb_shares.py --before /work/main --repeat 3 \\
        --cells hotspot:40:3 hotspot:60:3 hotspot:100:3 uniform:100:3 hotspot:100:10 \\
        --certify hotspot:100:3 uniform:100:3 --time-limit 120
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def _cli(tree: Path, args: list[str], kill_after: float) -> tuple[float, dict | None, float]:
    """One call of ``python -m milp_topo`` on the code in ``tree``: wall seconds, JSON, load at the start."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    # cwd is a temporary folder: ``python -m`` puts the cwd first on sys.path, ahead of PYTHONPATH.
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "milp_topo", *args],
            capture_output=True,
            text=True,
            env=env,
            cwd=tempfile.gettempdir(),
            timeout=kill_after,
        )
    except subprocess.TimeoutExpired:
        return time.perf_counter() - t0, None, load
    wall = time.perf_counter() - t0
    try:
        return wall, json.loads(proc.stdout), load
    except json.JSONDecodeError:
        return wall, None, load


def _solve_row(data: dict | None) -> dict:
    if data is None:
        return {"verdict": "killed"}
    bound = data.get("bnb_bound")
    obj = data.get("objective")
    gap = None if bound is None or obj in (None, 0) else (obj - bound) / obj
    nodes = data.get("bnb_nodes") or {}
    return {
        "verdict": f"{data.get('status')} / {data.get('termination')}",
        "objective": obj,
        "own_gap": gap,
        "stay_states": nodes.get("stay_states"),
        "explored": nodes.get("explored"),
        "limit": data.get("termination") == "time_limit",
    }


def _certify_row(data: dict | None) -> dict:
    if data is None:
        return {"verdict": "killed"}
    runs = data.get("runs") or {}
    bnb = runs.get("bnb") or {}
    return {
        "verdict": str(data.get("verdict")),
        "own_gap": bnb.get("own_gap"),  # the bnb's: the column is about it
        "seconds": {m: round(r.get("seconds", 0.0), 2) for m, r in runs.items()},
        "limit": data.get("verdict") != "certified",
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, required=True, help="the baseline checkout (its package folder's parent)")
    ap.add_argument("--cells", nargs="+", default=["hotspot:100:3"], help="TRAFFIC:N:HMAX, seed 0")
    ap.add_argument("--certify", nargs="*", default=[], help="cells also run through certify")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=RESULTS / "bench_bnb_shares.md")
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench_bnb_shares_"))
    trees = {"before": args.before.resolve(), "now": ROOT}
    jobs = []
    for kind, cells in (("solve", args.cells), ("certify", args.certify)):
        for cell in cells:
            traffic, n, h = cell.split(":")
            path = work / f"{traffic}{n}h{h}.json"
            if not path.exists():
                gen = ["generate", "--traffic", traffic, "--nodes", n, "--hmax", h, "--seed", str(args.seed)]
                _cli(ROOT, [*gen, "-o", str(path)], 120)
            limit = ["--time-limit", str(args.time_limit), "--json"]
            if kind == "solve":
                cmd = ["solve", str(path), "--method", "bnb", "--no-shortcut", *limit]
            else:
                cmd = ["certify", str(path), *limit]
            jobs.append((kind, cell, cmd))
    runs: dict[tuple[str, str, str], list] = {}
    for rep in range(args.repeat):
        for kind, cell, cmd in jobs:
            for which, tree in trees.items():
                done = runs.setdefault((kind, cell, which), [])
                if done and done[-1][1].get("limit"):
                    continue  # stopped on its limit: the time is the limit, no median needed
                wall, data, load = _cli(tree, cmd, args.time_limit * 2 + 60)
                row = _solve_row(data) if kind == "solve" else _certify_row(data)
                done.append((wall, row, load))
                print(rep, kind, cell, which, f"{wall:.2f}s", row, f"load {load:.1f}", flush=True)
    lines = [
        f"Commands (files from `milp-topo generate --traffic T --nodes N --hmax H --seed {args.seed}`):",
        f"`solve FILE --method bnb --no-shortcut --time-limit {args.time_limit:g} --json` and",
        f"`certify FILE --time-limit {args.time_limit:g} --json`; before = `{args.before}`, now = this tree;",
        "whole-command wall seconds, median of the runs (a run stopped on its limit is not repeated),",
        "alternating before and now.",
        "",
        "| command | cell | before: verdict | before s (runs) | now: verdict | now s (runs) | before / now "
        "| own gap before | own gap now | load |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for kind, cell, _ in jobs:
        b, nw = runs[(kind, cell, "before")], runs[(kind, cell, "now")]
        mb, mn = statistics.median(r[0] for r in b), statistics.median(r[0] for r in nw)

        def gap(rs):
            g = rs[-1][1].get("own_gap")
            return "-" if g is None else f"{100 * max(g, 0.0):.3f}%"  # rounding can make a closed gap -1e-16

        loads = [r[2] for r in b + nw]
        lines.append(
            f"| {kind} | {cell} | {b[-1][1]['verdict']} | {mb:.2f} ({len(b)}) | {nw[-1][1]['verdict']} | "
            f"{mn:.2f} ({len(nw)}) | {mb / mn:.1f}x | {gap(b)} | {gap(nw)} | {min(loads):.1f}-{max(loads):.1f} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
