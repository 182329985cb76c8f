"""Gusfield's cut tree with the trivial-cut shortcut and with worker processes (issue 25, item 1).

On ``make_instance(kind, n, seed=0, hmax=None)`` (every budget unlimited: the
Gomory-Hu tree is the answer), ``gusfield_cut_tree`` of the normalised symmetric
flows in four variants, alternating within each repeat so that the machine's load
falls on all alike:

- ``plain``: every cut by the certified OR-Tools max-flow, one process (the code
  before the shortcut);
- ``shortcut``: trivial cuts proven by the short-path flow first
  (``core/bounds/trivial_cut.py``), one process (the default from 200 nodes on);
- ``plain x2`` and ``shortcut x2``: the same with ``workers=2`` (``--workers 2``).

Wall seconds (medians over ``--reps``), their ratio to ``plain``, the load average
at the start, and a check that every variant's tree value equals ``plain``'s to
1e-12 relative.  ``--first K`` times only the first K cuts of each tree (the sub-matrix
of the first K nodes), for a quick look.

Usage (from the repository root)::

    python benchmarks/bench_cut_tree.py --sizes 500 1000 --kinds uniform hotspot teams --reps 3

The Markdown table goes to stdout and ``benchmarks/results/bench_cut_tree.md``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from milp_topo.core.bounds.gomory_hu import gusfield_cut_tree  # noqa: E402
from milp_topo.generators.patterns import make_instance  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
VARIANTS = {
    "plain": {"trivial_cuts": False, "workers": 1},
    "shortcut": {"trivial_cuts": True, "workers": 1},
    "plain x2": {"trivial_cuts": False, "workers": 2},
    "shortcut x2": {"trivial_cuts": True, "workers": 2},
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 1000])
    ap.add_argument("--kinds", nargs="+", default=["uniform", "hotspot", "teams"])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--first", type=int, default=None, metavar="K", help="only the first K nodes")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = ap.parse_args(argv)
    rows = []
    for n in args.sizes:
        for kind in args.kinds:
            cap = make_instance(kind, n, seed=0, hmax=None).normalized.sym_flows
            if args.first:
                cap = cap[: args.first, : args.first]
            load = os.getloadavg()[0]
            times: dict[str, list[float]] = {v: [] for v in args.variants}
            values: dict[str, float] = {}
            for _ in range(args.reps):
                for name in args.variants:
                    t0 = time.perf_counter()
                    _, weight = gusfield_cut_tree(cap, **VARIANTS[name])
                    times[name].append(time.perf_counter() - t0)
                    values[name] = float(weight[1:].sum())
            base = statistics.median(times[args.variants[0]])
            ref = values[args.variants[0]]
            for name in args.variants:
                med = statistics.median(times[name])
                same = abs(values[name] - ref) <= 1e-12 * abs(ref)
                label = n if not args.first else f"{n} (first {args.first})"
                rows.append((label, kind, name, med, med / base, load, same))
                print(rows[-1], flush=True)
    lines = [
        "| n | traffic | variant | median wall s | ratio to the first | load at start | same value |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    lines += [f"| {n} | {k} | {v} | {t:.2f} | {r:.3f} | {la:.1f} | {s} |" for n, k, v, t, r, la, s in rows]
    table = "\n".join(lines)
    print(table)
    RESULTS.mkdir(exist_ok=True)
    cmd = "python benchmarks/bench_cut_tree.py " + " ".join(argv if argv is not None else sys.argv[1:])
    (RESULTS / "bench_cut_tree.md").write_text(
        f"# Gusfield's cut tree: trivial-cut shortcut and workers\n\n`{cmd}` ({time.strftime('%Y-%m-%d')}, "
        f"{os.cpu_count()} cores)\n\n{table}\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
