"""Local search with and without the packed trees (``heuristics/team_knapsack.py``) at n = 20-60.

For each instance (``make_instance(kind, n, seed, hmax=10)`` with a team budget) the
start of ``best_start``, then ``local_search(..., repack=False)`` (the moves before the
packed trees) and ``local_search(...)`` (with them), in-process: the traffic of each, and
how many trees got cheaper, stayed or got worse.  Results: ``benchmarks/results/bench_team_moves.md``.

Example::

    python benchmarks/bench_team_moves.py
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from milp_topo.generators.patterns import make_instance  # noqa: E402
from milp_topo.heuristics.local import best_start, local_search  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kinds", nargs="+", default=["uniform", "hotspot", "teams"])
    ap.add_argument("--nodes", type=int, nargs="+", default=[20, 40, 60])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--teams", type=int, nargs="+", default=[4, 8])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench_team_moves.md"))
    args = ap.parse_args(argv)
    rows, tally = [], {"cheaper": 0, "same": 0, "worse": 0}
    for kind in args.kinds:
        for n in args.nodes:
            for seed in range(args.seeds):
                for team in args.teams:
                    inst = make_instance(kind, n, seed=seed, hmax=10).with_limits(max_total_hops=team)
                    start = best_start(inst, inst.root_index())[0]
                    t0 = time.perf_counter()
                    old = local_search(inst, start, repack=False)
                    t1 = time.perf_counter()
                    new = local_search(inst, start)
                    t2 = time.perf_counter()
                    change = (new.cost - old.cost) / old.cost
                    key = "cheaper" if change < -1e-9 else "worse" if change > 1e-9 else "same"
                    tally[key] += 1
                    rows.append(
                        f"| {kind} | {n} | {seed} | {team} | {old.cost:.6g} | {new.cost:.6g} | "
                        f"{100 * change:+.2f}% | {t1 - t0:.2f} s | {t2 - t1:.2f} s |"
                    )
                    print(rows[-1], flush=True)
    head = [
        "# Local search with and without the packed trees",
        "",
        f"`python benchmarks/bench_team_moves.py {' '.join(argv if argv is not None else sys.argv[1:])}`: "
        f"{tally['cheaper']} trees cheaper, {tally['same']} the same, {tally['worse']} worse "
        "(in-process, one run each; the seconds are the shared machine's).",
        "",
        "| traffic | n | seed | team | without | with | change | without | with |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    Path(args.out).write_text("\n".join(head + rows) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
