"""Time and memory of ``milp-topo pareto`` at n = 200, this tree against a baseline checkout (issue 30).

Each run is ``pareto INSTANCE --method M --plot p.png --json`` in a fresh process
(its peak resident memory is its own), the two source trees alternating (the
machine is shared and noisy: baseline, this tree, baseline, ...).  The baseline
may be given a time limit of its own (``--before-time-limit``): a sweep it stops
reports how many solves it made, so the speed is compared as seconds per solve
as well as for the whole command.  Medians of ``--repeat`` runs, and the ratios.
Writes ``benchmarks/results/bench_pareto.md``.

Examples
--------
::

    python benchmarks/bench_pareto.py --before /work/main --before-time-limit 120
    python benchmarks/bench_pareto.py --before ../main --method local --repeat 1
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

# A child that runs the command and reports its own peak resident memory (KiB on Linux) and
# CPU seconds (user + system: what the command cost, whatever the load on the shared machine).
CHILD = (
    "import json, resource, sys, time\n"
    "from milp_topo.cli.main import main\n"
    "code = main(sys.argv[1:])\n"
    "use = resource.getrusage(resource.RUSAGE_SELF)\n"
    "sys.stderr.write(json.dumps({'code': code, 'peak_kib': use.ru_maxrss,"
    " 'cpu': use.ru_utime + use.ru_stime}) + '\\n')\n"
)


def run_once(source: Path, where: Path, args: list[str], timeout: float) -> dict:
    """One whole command in a fresh interpreter with ``source`` first on the path."""
    env = {**os.environ, "PYTHONPATH": str(source)}
    load = os.getloadavg()[0]  # the machine is shared: each figure goes with its load
    t = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", CHILD, *args], cwd=where, env=env, capture_output=True, text=True, timeout=timeout
    )
    seconds = time.perf_counter() - t
    if done.returncode != 0:
        raise SystemExit(f"{source}: pareto failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    report = json.loads(done.stderr.strip().splitlines()[-1])
    doc = json.loads(done.stdout)
    return {
        "seconds": seconds,
        "load": (load + os.getloadavg()[0]) / 2,
        "peak_mib": report["peak_kib"] / 1024,
        "cpu": report["cpu"],
        "solves": doc["solves"],
        "complete": doc["complete"],
        "points": len(doc["points"]),
        "statuses": sorted({p["status"] for p in doc["points"]}),
        "frontier": [(p["total_hops"], p["objective"]) for p in doc["points"]],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, required=True, help="a checkout of the baseline (its package directory)")
    ap.add_argument("--nodes", type=int, default=200)
    ap.add_argument("--hmax", default="10")
    ap.add_argument("--method", default="greedy")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--before-time-limit", type=float, default=None, help="seconds for the baseline's sweep")
    ap.add_argument("--time-limit", type=float, default=None, help="seconds for this tree's sweep")
    ap.add_argument("--out", type=Path, default=RESULTS / "bench_pareto.md")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(tmp)
        inst = where / f"u{a.nodes}h{a.hmax}.json"
        gen = ["generate", "--traffic", "uniform", "--nodes", str(a.nodes), "--hmax", a.hmax, "--seed", "0"]
        subprocess.run(
            [sys.executable, "-m", "milp_topo", *gen, "-o", str(inst)],
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            check=True,
            capture_output=True,
        )
        runs: dict[str, list[dict]] = {"before": [], "after": []}
        for _ in range(a.repeat):
            for label, source, limit in (("before", a.before, a.before_time_limit), ("after", ROOT, a.time_limit)):
                args = ["pareto", str(inst), "--method", a.method, "--plot", "p.png", "--json"]
                args += ["--time-limit", str(limit)] if limit else []
                runs[label].append(run_once(source.resolve(), where, args, timeout=3600))
                r = runs[label][-1]
                print(
                    f"{label}: {r['seconds']:.1f} s ({r['cpu']:.1f} s CPU), {r['peak_mib']:.0f} MiB,"
                    f" {r['solves']} solves, load {r['load']:.1f}",
                    flush=True,
                )
    lines = write_report(a, runs)
    a.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def write_report(a: argparse.Namespace, runs: dict[str, list[dict]]) -> list[str]:
    def med(label: str, key: str) -> float:
        return statistics.median(r[key] for r in runs[label])

    per_solve = {k: statistics.median(r["seconds"] / max(r["solves"], 1) for r in runs[k]) for k in runs}
    # The baseline's points (all of them, or the first budgets' when its limit stopped it) found again here.
    b, aft = runs["before"][-1], runs["after"][-1]
    again = sum(1 for pt in b["frontier"] if pt in aft["frontier"])
    lines = [
        f"# bench_pareto: `pareto u{a.nodes}h{a.hmax}.json --method {a.method} --plot p.png`",
        "",
        f"Whole command in a fresh process, medians of {a.repeat} runs each, alternating with the baseline",
        f"(`{a.before}`); baseline time limit {a.before_time_limit or 'none'}, this tree's {a.time_limit or 'none'}.",
        "",
        "| tree | seconds | CPU s | peak MiB | solves | complete | points | s / solve | statuses | load (per run) |",
        "|---|---:|---:|---:|---:|---|---:|---:|---|---|",
    ]
    for label in ("before", "after"):
        last = runs[label][-1]
        lines.append(
            f"| {label} | {med(label, 'seconds'):.1f} | {med(label, 'cpu'):.1f} | {med(label, 'peak_mib'):.0f} | "
            f"{last['solves']} | "
            f"{last['complete']} | {last['points']} | {per_solve[label]:.3f} | {', '.join(last['statuses'])} | "
            + ", ".join(f"{r['load']:.1f}" for r in runs[label])
            + " |"
        )
    lines += [
        "",
        f"Ratio after / before: whole command {med('after', 'seconds') / med('before', 'seconds'):.3f}, "
        f"CPU {med('after', 'cpu') / med('before', 'cpu'):.3f}, "
        f"seconds per solve {per_solve['after'] / per_solve['before']:.3f}, "
        f"peak memory {med('after', 'peak_mib') / med('before', 'peak_mib'):.2f}.",
        f"The baseline's last run's {len(b['frontier'])} points (complete: {b['complete']}): "
        f"{again} of them are points of this tree's last frontier (same hops, same traffic to the last bit).",
        "Per run (before, after alternating): "
        + "; ".join(
            f"{label} {r['seconds']:.1f} s at load {r['load']:.1f}"
            for pair in zip(runs["before"], runs["after"], strict=False)
            for label, r in zip(("before", "after"), pair, strict=True)
        )
        + ".",
    ]
    return lines


if __name__ == "__main__":
    sys.exit(main())
