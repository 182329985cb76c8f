"""Benchmark of issue 25 at scale: the default command beside ``--method local``, before and now.

For each pattern and size, a generated instance (``h ~ U{0..10}`` by default; flows
in a ``.npy`` side file from ``--npy-from`` nodes up) is solved in fresh processes:
the default command and ``--method local`` on the working tree ("now"), and the
default on a baseline revision ("before", unpacked by ``git archive``), alternately
so that the machine's load hits them alike.  Each cell gives the whole-command wall
time (median of ``--repeats``), the child's peak resident memory, the status, the
method's stage seconds as its JSON reports them, and ``now / local``, the ratio
issue 25's first target is about (at most 1.2 where local's tree is proven).

Each run is one fresh process under ``/usr/bin/time -v`` (wall clock, peak resident
memory, user + system CPU seconds), cwd a temporary folder so ``PYTHONPATH`` picks
the code; ``--no-local`` leaves the ``--method local`` columns out.

Examples
--------
::

    python benchmarks/bench_scale.py --sizes 500 1000 --patterns uniform hotspot --baseline 4ef87df
    python benchmarks/bench_scale.py --sizes 2000 5000 --patterns hotspot --time-limit 120 --no-baseline
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_exact import RESULTS, ROOT, _baseline_tree, _cell, _median_run  # noqa: E402

from milp_topo.generators.patterns import make_instance  # noqa: E402


def _run(tree: Path, args: list[str]) -> dict:
    """One CLI call under ``/usr/bin/time -v`` on the code in ``tree``: wall, peak MB, CPU seconds, the JSON."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    with tempfile.TemporaryFile() as out, tempfile.NamedTemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.run(
            ["/usr/bin/time", "-v", "-o", err.name, sys.executable, "-m", "milp_topo", *args],
            stdout=out,
            stderr=subprocess.DEVNULL,
            env=env,
            cwd=tempfile.gettempdir(),
        )
        wall = time.perf_counter() - t0
        out.seek(0)
        text = out.read().decode()
        report = Path(err.name).read_text()
    field = {k.strip(): v.strip() for k, _, v in (line.partition(": ") for line in report.splitlines()) if v}
    row: dict = {"wall": wall, "killed": False, "code": proc.returncode}
    try:
        row["peak_mb"] = int(field["Maximum resident set size (kbytes)"]) / 1024
        row["cpu"] = float(field["User time (seconds)"]) + float(field["System time (seconds)"])
    except (KeyError, ValueError):
        pass
    try:
        row["json"] = json.loads(text)
    except json.JSONDecodeError:
        row["error"] = [re.sub(r"\s+", " ", report.strip().splitlines()[0] if report.strip() else "no output")]
    return row


def _stages(run: dict) -> str:
    """The stage seconds of a run's JSON (the milp policy's ``stage_seconds``, or local's start and search),
    largest first, then the final check's."""
    js = run.get("json") or {}
    stages = dict(js.get("stage_seconds") or {})
    if not stages and js.get("method_seconds") is not None:
        stages["method"] = js["method_seconds"]
    parts = [f"{k} {v:.1f}" for k, v in sorted(stages.items(), key=lambda kv: -kv[1]) if v >= 0.05]
    if js.get("final_check_seconds") is not None:
        parts.append(f"final check {js['final_check_seconds']:.1f}")
    return ", ".join(parts) or "-"


def _status(run: dict) -> str:
    js = run.get("json")
    if not js:
        return "-"
    gap = js.get("gap")
    return js.get("status", "?") + ("" if not gap else f" (gap {100 * gap:.2f}%)")


def _load() -> str:
    """The 1-minute load average (``/proc/loadavg``), as ``uptime`` prints it first."""
    try:
        return Path("/proc/loadavg").read_text().split()[0]
    except OSError:
        return "?"


def _ratio(a: dict | None, b: dict | None) -> str:
    if not a or not b or "json" not in a or "json" not in b:
        return "-"
    return f"{a['wall'] / b['wall']:.2f}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--patterns", nargs="+", default=["uniform", "hotspot", "teams"])
    p.add_argument("--sizes", nargs="+", type=int, default=[500, 1000])
    p.add_argument("--hmax", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--npy-from", type=int, default=2000, help="write the flows as a .npy side file from this n up")
    p.add_argument("--time-limit", type=float, default=None, help="--time-limit of every run (default: none)")
    p.add_argument(
        "--limit-from", type=int, default=None, help="pass --time-limit only from this n up (default: every n)"
    )
    p.add_argument("--baseline", default="4ef87df", help="the revision 'before' runs")
    p.add_argument("--baseline-tree", type=Path, help="an unpacked copy of the baseline to run instead of git archive")
    p.add_argument("--no-baseline", action="store_true", help="skip the 'before' column")
    p.add_argument("--baseline-local", action="store_true", help="also run --method local on the baseline")
    p.add_argument("--repeats", type=int, default=1, help="runs of each column per cell; the median is shown")
    p.add_argument("--no-local", action="store_true", help="skip the --method local columns")
    p.add_argument("--out", type=Path, default=RESULTS / "bench_scale.md")
    args = p.parse_args(argv)

    work = Path(tempfile.mkdtemp(prefix="bench_scale_"))
    if args.no_baseline:
        base = None
    elif args.baseline_tree is not None:
        base = args.baseline_tree
    else:
        base = _baseline_tree(args.baseline, work / "baseline")
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    lines = [
        "# bench_scale: the default command beside local at scale (issue 25)",
        "",
        f"`python benchmarks/bench_scale.py {' '.join(argv if argv is not None else sys.argv[1:])}`; "
        f"before = `{args.baseline_tree or args.baseline}`" + ("" if base else " (not run)") + f"; h_max {args.hmax}, "
        f"seed {args.seed}; one fresh process per run, the columns alternately, medians of {args.repeats}; "
        f"started {time.strftime('%Y-%m-%d %H:%M')} (`uptime`: {load}).  Whole-command wall time; "
        "`load` is the 1-minute load average just before the run.",
        "",
        "| pattern | n | command | code | wall | CPU s | status | stages (s) | peak MB | load |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    ratios = [
        "",
        "| pattern | n | default now / before | local now / before | now: default / local |",
        "| --- | --- | --- | --- | --- |",
    ]
    for n in args.sizes:
        for pattern in args.patterns:
            inst = make_instance(pattern, n, seed=args.seed, hmax=args.hmax)
            path = work / f"{pattern}-n{n}.json"
            inst.to_json(path, flows_as="npy" if n >= args.npy_from else "list")
            use_limit = args.time_limit is not None and (args.limit_from is None or n >= args.limit_from)
            limit = ["--time-limit", str(args.time_limit)] if use_limit else []
            columns = [("default", "now", ROOT, [])]
            if base:
                columns.append(("default", "before", base, []))
            if not args.no_local:
                columns.append(("local", "now", ROOT, ["--method", "local"]))
            if base and args.baseline_local and not args.no_local:
                columns.append(("local", "before", base, ["--method", "local"]))
            runs: dict[tuple[str, str], list[tuple[dict, str]]] = {}
            for _ in range(args.repeats):
                for command, code, tree, extra in columns:
                    before_load = _load()
                    # a stuck run is the outer timeout's
                    run = _run(tree, ["solve", str(path), "--json", *extra, *limit])
                    runs.setdefault((command, code), []).append((run, before_load))
            best: dict[tuple[str, str], dict] = {}
            for (command, code), got in runs.items():
                run = _median_run([r for r, _ in got])
                at = next(lo for r, lo in got if r is run)
                best[(command, code)] = run
                peak = f"{run['peak_mb']:.0f}" if "peak_mb" in run else "-"
                cpu = f"{run['cpu']:.1f}" if "cpu" in run else "-"
                lines.append(
                    f"| {pattern} | {n} | {command}{' ' + ' '.join(limit) if limit else ''} | {code} | {_cell(run)} "
                    f"| {cpu} "
                    f"| {_status(run)} | {_stages(run)} | {peak} | {at} |"
                )
                print(lines[-1], flush=True)
            ratios.append(
                f"| {pattern} | {n} | {_ratio(best.get(('default', 'now')), best.get(('default', 'before')))} "
                f"| {_ratio(best.get(('local', 'now')), best.get(('local', 'before')))} "
                f"| {_ratio(best.get(('default', 'now')), best.get(('local', 'now')))} |"
            )
            print(ratios[-1], flush=True)
            args.out.write_text("\n".join(lines + ratios) + "\n")  # after every cell: a stopped run keeps its rows
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
