"""The placement split bound (``core/bounds/placement_split.py``) against the split bound and the best known tree.

Issue 18, item 2, last bullet: on hotspot and mixed traffic (``generators.patterns.make_instance``,
seed 0, h_max 10) at n = 100 and 200, the value and seconds of

- the split bound (``lower_bounds.split_bound``) and the project's reported bound
  (``lower_bounds.reported_bound``: the largest of the distance, budget-aware, split and
  Gomory-Hu bounds);
- the placement split bound without the multiplier search (``search=False``: the heavy
  pairs share placements, the split bound's own splits), and with it (the default);
- the default with a 1-second deadline (anytime);
- ``local``'s tree (``milp_topo.solve(inst, method="local")``), the best known tree, and the
  proven optimum where ``milp`` proved one (``benchmarks/results/bench_traffic.md``).

Gaps are ``(tree - bound) / tree``.  Seconds are wall and CPU (``time.process_time``: the
machine is shared; the load average is printed with the table).

Usage (from the repository root, niced on a shared machine)::

    nice -n 10 python benchmarks/bench_strong_bounds.py
    nice -n 10 python benchmarks/bench_strong_bounds.py --sizes 100 --patterns hotspot

The Markdown table goes to stdout and ``benchmarks/results/bench_strong_bounds.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import milp_topo  # noqa: E402
from milp_topo.core.bounds.cascade import reported_bound, split_bound  # noqa: E402
from milp_topo.core.bounds.placement_split import placement_split_detail  # noqa: E402
from milp_topo.core.contract.result import Deadline  # noqa: E402
from milp_topo.generators.patterns import make_instance  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
#: proven optima by ``milp`` without a time limit (bench_traffic.md, fourth session), seed 0, h_max 10
PROVEN = {("hotspot", 200): 9.91343, ("mixed", 200): 10.63547}


def _timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def _gap(tree: float, bound: float) -> str:
    return f"{100.0 * (tree - bound) / tree:.3f}%"


def run(patterns: list[str], sizes: list[int], seed: int, hmax: int) -> list[str]:
    rows = []
    for n in sizes:
        for pattern in patterns:
            inst = make_instance(pattern, n, seed=seed, hmax=hmax)
            root = inst.root_index()
            fresh = make_instance(pattern, n, seed=seed, hmax=hmax)  # solve() caches the reported bound on its instance
            sol, local_s, _ = _timed(lambda fresh=fresh: milp_topo.solve(fresh, method="local", root=fresh.root))
            tree = sol.objective
            proven = PROVEN.get((pattern, n)) if seed == 0 and hmax == 10 else None
            best_tree = min(tree, proven) if proven is not None else tree
            (split, _), split_s, split_cpu = _timed(lambda inst=inst, root=root: split_bound(inst, root))
            rep, rep_s, rep_cpu = _timed(lambda inst=inst, root=root: reported_bound(inst, root))
            plain, plain_s, plain_cpu = _timed(
                lambda inst=inst, root=root: placement_split_detail(inst, root, search=False)
            )
            full, full_s, full_cpu = _timed(lambda inst=inst, root=root: placement_split_detail(inst, root))
            quick, quick_s, _ = _timed(
                lambda inst=inst, root=root: placement_split_detail(inst, root, deadline=Deadline.after(1.0))
            )
            assert max(plain.value, full.value, quick.value) <= best_tree * (1 + 1e-9), "a bound above a tree"
            rows.append(
                f"| {pattern} | {n} | {tree:.6f} ({local_s:.1f} s) | {'' if proven is None else proven} "
                f"| {split:.5f} {_gap(best_tree, split)} ({split_s:.2f} / {split_cpu:.2f} s) "
                f"| {rep.value:.5f} {_gap(best_tree, rep.value)} {rep.source} ({rep_s:.2f} / {rep_cpu:.2f} s) "
                f"| {plain.value:.5f} {_gap(best_tree, plain.value)} ({plain_s:.2f} / {plain_cpu:.2f} s) "
                f"| {full.value:.5f} {_gap(best_tree, full.value)} ({full_s:.2f} / {full_cpu:.2f} s, "
                f"{full.evaluations} splits) "
                f"| {quick.value:.5f} {_gap(best_tree, quick.value)} ({quick_s:.2f} s) |"
            )
            print(rows[-1], flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--patterns", nargs="+", default=["hotspot", "mixed"])
    parser.add_argument("--sizes", nargs="+", type=int, default=[100, 200])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hmax", type=int, default=10)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    head = [
        "# The placement split bound (`core/bounds/placement_split.py`) on hotspot and mixed traffic",
        "",
        f"Generated by `benchmarks/bench_strong_bounds.py` on {time.strftime('%Y-%m-%d')}; "
        f"{platform.machine()}, {os.cpu_count()} cores (shared; load average at the start "
        f"{os.getloadavg()[0]:.1f}), Python {platform.python_version()}. "
        f"`make_instance(pattern, n, seed={args.seed}, hmax={args.hmax})`, the generator's root.",
        "",
        "Gap = (best tree - bound) / best tree; seconds are wall / CPU. `local` is the tree of "
        "`--method local`; `proven` the optimum `milp` proved (bench_traffic.md).",
        "",
        "| pattern | n | local tree (s) | proven | split bound | reported bound | placements, no search "
        "| placement split bound | same, 1 s deadline |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    print("\n".join(head), flush=True)
    rows = run(args.patterns, args.sizes, args.seed, args.hmax)
    if not args.no_write:
        (RESULTS / "bench_strong_bounds.md").write_text("\n".join(head + rows) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
