"""Benchmark: what Ctrl-C's handling costs HiGHS (``milp_topo.exact.milp.highs._run_interruptibly``).

HiGHS is run three ways on the same models, in one process, the order alternating from
one repeat to the next: ``plain`` (``h.run()``, which held Ctrl-C until HiGHS returned),
``shipped`` (``_run_interruptibly``: ``h.run()`` with highspy's interrupt callbacks and a
SIGINT handler that asks HiGHS to stop) and ``thread`` (highspy's ``startSolve``: HiGHS on
a thread of its own, the main thread waiting in steps of 0.1 s; the form not chosen).  Each
solve is the MILP alone (no shortcut, presolve, pruning or Gomory-Hu row), so that HiGHS does
all the work; the table gives the median of HiGHS's seconds per model and way, and the ratio
to ``plain``.  The objectives must agree.

Example
-------
::

    python benchmarks/bench_highs_interrupt.py --repeats 4 --out benchmarks/results/bench_highs_interrupt.md
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


def _cases():
    from milp_topo.generators.patterns import make_instance

    cases = [
        (f"{t} n=8 h3 d3 s{s}", make_instance(t, 8, seed=s, hmax=3).with_limits(default_max_degree=3))
        for t in ("uniform", "hotspot")
        for s in range(3)
    ]
    cases.append(
        ("uniform n=20 h3 d3 s0", make_instance("uniform", 20, seed=0, hmax=3).with_limits(default_max_degree=3))
    )
    cases.append(
        ("hotspot n=30 h3 d3 s0", make_instance("hotspot", 30, seed=0, hmax=3).with_limits(default_max_degree=3))
    )
    return cases


def _ways():
    import milp_topo.exact.milp.highs as H

    def plain(h):
        h.run()

    def thread(h):
        h.startSolve()
        while not h.wait(0.1)[0]:
            pass

    return H, {"plain": plain, "shipped": H._run_interruptibly, "thread": thread}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--out", type=Path, default=RESULTS / "bench_highs_interrupt.md")
    args = ap.parse_args(argv)
    from milp_topo import solve

    H, ways = _ways()
    shipped = H._run_interruptibly
    names = list(ways)
    seconds: dict[tuple[str, str], list[float]] = {}
    objectives: dict[str, set[float]] = {}
    load = [os.getloadavg()[0]]
    t0 = time.perf_counter()
    try:
        for label, inst in _cases():
            for r in range(args.repeats):
                for name in names if r % 2 == 0 else names[::-1]:
                    H._run_interruptibly = ways[name]
                    sol = solve(
                        inst,
                        method="milp",
                        time_limit=args.time_limit,
                        shortcut=False,
                        gomory_hu_cut=False,
                        presolve=False,
                        prune=False,
                    )
                    seconds.setdefault((label, name), []).append(float(sol.info["highs_seconds"]))
                    objectives.setdefault(label, set()).add(round(float(sol.objective), 9))
                    print(label, name, round(seconds[label, name][-1], 4), flush=True)
    finally:
        H._run_interruptibly = shipped
    load.append(os.getloadavg()[0])
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    lines = [
        "# bench_highs_interrupt: what Ctrl-C's handling costs HiGHS",
        "",
        f"`python benchmarks/bench_highs_interrupt.py --repeats {args.repeats}` at `{rev}`; the MILP alone, "
        f"medians of {args.repeats} alternating runs per way in one process, HiGHS's seconds "
        f"(`highs_seconds`); 1-minute load {load[0]:.2f} at the start, {load[1]:.2f} at the end; "
        f"{time.perf_counter() - t0:.0f} s in all.",
        "",
        "| model | plain | shipped (ratio) | thread (ratio) | objectives agree |",
        "| --- | --- | --- | --- | --- |",
    ]
    ratios = {"shipped": [], "thread": []}
    for label, _ in _cases():
        med = {name: statistics.median(seconds[label, name]) for name in names}
        cells = []
        for name in ("shipped", "thread"):
            ratio = med[name] / med["plain"] if med["plain"] > 0 else float("nan")
            ratios[name].append(ratio)
            cells.append(f"{med[name]:.4f} s ({ratio:.3f})")
        lines.append(f"| {label} | {med['plain']:.4f} s | {cells[0]} | {cells[1]} | {len(objectives[label]) == 1} |")
    lines += [
        "",
        f"Median ratio to plain: shipped {statistics.median(ratios['shipped']):.3f}, "
        f"thread {statistics.median(ratios['thread']):.3f}.",
        "",
    ]
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0 if all(len(v) == 1 for v in objectives.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
