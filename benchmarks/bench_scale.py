"""Benchmark of issue 25 at scale: the default command beside ``--method local``, before and now.

For each pattern and size, a generated instance (``h ~ U{0..10}`` by default; flows
in a ``.npy`` side file from ``--npy-from`` nodes up) is solved in fresh processes:
the default command and ``--method local`` on the working tree ("now"), and the
default on a baseline revision ("before", unpacked by ``git archive``), alternately
so that the machine's load hits them alike.  Each cell gives the whole-command wall
time (median of ``--repeats``), the child's peak resident memory, the status, the
method's stage seconds as its JSON reports them, and ``now / local``, the ratio
issue 25's first target is about (at most 1.2 where local's tree is proven).

The runner (fresh process, ``ru_maxrss``, kill after a limit) is ``bench_exact``'s.

Examples
--------
::

    python benchmarks/bench_scale.py --sizes 500 1000 --patterns uniform hotspot --baseline 4ef87df
    python benchmarks/bench_scale.py --sizes 2000 5000 --patterns hotspot --time-limit 120 --no-baseline
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_exact import RESULTS, ROOT, _baseline_tree, _cell, _median_run, _run  # noqa: E402

from milp_topo.generators.patterns import make_instance  # noqa: E402


def _stages(run: dict) -> str:
    """The stage seconds of a run's JSON (the milp policy's ``stage_seconds``), largest first."""
    js = run.get("json") or {}
    stages = js.get("stage_seconds") or {}
    parts = [f"{k} {v:.1f}" for k, v in sorted(stages.items(), key=lambda kv: -kv[1]) if v >= 0.05]
    return ", ".join(parts) or "-"


def _status(run: dict) -> str:
    js = run.get("json")
    if not js:
        return "-"
    gap = js.get("gap")
    return js.get("status", "?") + ("" if not gap else f" (gap {100 * gap:.2f}%)")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--patterns", nargs="+", default=["uniform", "hotspot", "teams"])
    p.add_argument("--sizes", nargs="+", type=int, default=[500, 1000])
    p.add_argument("--hmax", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--npy-from", type=int, default=2000, help="write the flows as a .npy side file from this n up")
    p.add_argument("--time-limit", type=float, default=None, help="--time-limit of every run (default: none)")
    p.add_argument("--baseline", default="4ef87df", help="the revision 'before' runs")
    p.add_argument("--no-baseline", action="store_true", help="skip the 'before' column")
    p.add_argument("--baseline-limit", type=float, default=900.0, help="kill a 'before' run after this many seconds")
    p.add_argument("--baseline-local", action="store_true", help="also run --method local on the baseline")
    p.add_argument("--repeats", type=int, default=1, help="runs of each column per cell; the median is shown")
    p.add_argument("--out", type=Path, default=RESULTS / "bench_scale.md")
    args = p.parse_args(argv)

    work = Path(tempfile.mkdtemp(prefix="bench_scale_"))
    base = None if args.no_baseline else _baseline_tree(args.baseline, work / "baseline")
    limit = [] if args.time_limit is None else ["--time-limit", str(args.time_limit)]
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    lines = [
        "# bench_scale: the default command beside local at scale (issue 25)",
        "",
        f"`python benchmarks/bench_scale.py {' '.join(argv if argv is not None else sys.argv[1:])}`; "
        f"before = `{args.baseline}`" + ("" if base else " (not run)") + f"; h_max {args.hmax}, seed {args.seed};"
        f" one fresh process per run, the columns alternately, medians of {args.repeats}; "
        f"started {time.strftime('%Y-%m-%d %H:%M')} (`uptime`: {load}).",
        "",
        "| pattern | n | before | now | local before | local | now / local | now: status | now: stages (s) "
        "| peak MB now / local |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for n in args.sizes:
        for pattern in args.patterns:
            inst = make_instance(pattern, n, seed=args.seed, hmax=args.hmax)
            path = work / f"{pattern}-n{n}.json"
            inst.to_json(path, flows_as="npy" if n >= args.npy_from else "list")
            nows, locals_, befores, local_befores = [], [], [], []
            for _ in range(args.repeats):
                nows.append(_run(ROOT, ["solve", str(path), "--json", *limit]))
                locals_.append(_run(ROOT, ["solve", str(path), "--json", "--method", "local", *limit]))
                if base:
                    befores.append(_run(base, ["solve", str(path), "--json", *limit], kill_after=args.baseline_limit))
                if base and args.baseline_local:
                    local_args = ["solve", str(path), "--json", "--method", "local", *limit]
                    local_befores.append(_run(base, local_args, kill_after=args.baseline_limit))
            now, local = _median_run(nows), _median_run(locals_)
            before = _median_run(befores) if befores else None
            local_before = _median_run(local_befores) if local_befores else None
            ratio = f"{now['wall'] / local['wall']:.2f}" if "json" in now and "json" in local else "-"
            lines.append(
                f"| {pattern} | {n} | {_cell(before) if before else '-'} | {_cell(now)} "
                f"| {_cell(local_before) if local_before else '-'} | {_cell(local)} | {ratio} "
                f"| {_status(now)} | {_stages(now)} | {now['peak_mb']:.0f} / {local['peak_mb']:.0f} |"
            )
            print(lines[-1], flush=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
