"""``solve --root best`` under time limits, against the file's own root and a baseline checkout, in one session.

For each instance (``generate --traffic hotspot``: n = 60 with h_max 3 and n = 100
with h_max 10, seed 5, the issues' own) and each limit, the whole command's wall
time (``total_seconds`` and the process's wall clock), the tree's cost, the reported
bound and the status of

- ``now``: ``solve FILE --root best --time-limit T`` with this checkout;
- ``own``: ``solve FILE --time-limit T`` (the file's own root) with this checkout;
- ``base``: ``solve FILE --root best --time-limit T`` with ``--baseline`` (a checkout
  of the code before, e.g. ``git worktree add /tmp/base main``), when given;

each the median of ``--repeats`` alternating runs (the machine is noisy), with the
ratio now/base of the medians.  Writes ``benchmarks/results/bench_best_root.md``.

Usage::

    python benchmarks/bench_best_root.py --baseline /tmp/base [--repeats 3] [--write]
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
CASES = [(60, 3, [0.001, 0.3, 2.0, 10.0, None]), (100, 10, [2.0, 10.0, 30.0, None])]


def _run(checkout: Path, argv: list[str]) -> dict:
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    t = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "milp_topo", *argv, "--json"], capture_output=True, text=True, env=env, check=False
    )
    wall = time.perf_counter() - t
    try:
        js = json.loads(proc.stdout)
    except json.JSONDecodeError:
        last = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f"exit {proc.returncode}"
        return {"wall": wall, "error": last[:90]}
    return {"wall": wall, "js": js}


def _cell(runs: list[dict]) -> str:
    if any("error" in r for r in runs):
        return f"error: {next(r['error'] for r in runs if 'error' in r)}"
    wall = statistics.median(r["wall"] for r in runs)
    js = runs[len(runs) // 2]["js"]
    bound = js.get("lower_bound")
    roots = js.get("roots") or {}
    solved = f", {roots.get('solved', 0)}+{roots.get('cut_off', 0)} solved" if roots else ""
    return (
        f"{js['objective']:.6f} ({js['status']}; bound {'-inf' if bound is None else f'{bound:.6f}'}"
        f"{solved}) in {wall:.2f} s"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--baseline", type=Path, help="a checkout of the code to compare with")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--write", action="store_true", help="write benchmarks/results/bench_best_root.md")
    p.add_argument("--sizes", type=int, nargs="*", default=[60, 100])
    p.add_argument("--no-unlimited", action="store_true", help="only the runs with a time limit")
    p.add_argument("--out", default="bench_best_root.md", help="file name under benchmarks/results/")
    args = p.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench_best_root_"))
    lines = [
        "# `solve --root best` under time limits",
        "",
        f"`python benchmarks/bench_best_root.py{' --baseline BASE' if args.baseline else ''} "
        f"--repeats {args.repeats}`, 2 cores; medians of alternating runs; whole-command wall time "
        "(the process, Python's start-up included).",
        "",
        "| n | h_max | limit | now: --root best | own root alone | base: --root best | now/base |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for n, hmax, limits in CASES:
        if n not in args.sizes:
            continue
        path = work / f"hotspot{n}.json"
        subprocess.run(
            [sys.executable, "-m", "milp_topo", "generate", "--traffic", "hotspot", "--nodes", str(n)]
            + ["--hmax", str(hmax), "--seed", "5", "-o", str(path)],
            check=True,
            capture_output=True,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        for limit in limits:
            if limit is None and args.no_unlimited:
                continue
            extra = [] if limit is None else ["--time-limit", str(limit)]
            repeats = 1 if limit is None and n >= 100 else args.repeats
            now, own, base = [], [], []
            for _ in range(repeats):
                now.append(_run(ROOT, ["solve", str(path), "--root", "best", *extra]))
                own.append(_run(ROOT, ["solve", str(path), *extra]))
                if args.baseline:
                    base.append(_run(args.baseline, ["solve", str(path), "--root", "best", *extra]))
            ratio = ""
            if base and not any("error" in r for r in now + base):
                ratio = f"{statistics.median(r['wall'] for r in now) / statistics.median(r['wall'] for r in base):.2f}"
            row = f"| {n} | {hmax} | {'none' if limit is None else limit} | {_cell(now)} | {_cell(own)} | "
            row += f"{_cell(base) if base else ''} | {ratio} |"
            print(row, flush=True)
            lines.append(row)
    if args.write:
        out = ROOT / "benchmarks" / "results" / args.out
        out.write_text("\n".join(lines) + "\n")
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
