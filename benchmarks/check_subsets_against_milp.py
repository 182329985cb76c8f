"""The subset DP against the MILP alone where enumeration cannot reach (``models/degree_limits.md`` section 8b).

Random instances (``make_instance(traffic, n, seed, hmax)``, n = 40-60, h_max 3-5,
each robot's degree limit drawn from 3-5, traffic uniform, hotspot and teams in
turn) that the DP's plan says are quick are solved by the DP
(``solve_by_subsets``) and by the MILP alone (``solve(..., shortcut=False)``, which
never runs the DP) with ``--time-limit``.  A row agrees when the DP's tree (checked
by the evaluator) is at most the model's tree and at least its bound, or both prove
that no tree exists.  Stops after ``--count`` instances with a tree.

Example::

    python benchmarks/check_subsets_against_milp.py --count 10 --time-limit 120
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from milp_topo import solve  # noqa: E402
from milp_topo.core.contract.result import Deadline  # noqa: E402
from milp_topo.core.tree.evaluate import evaluate  # noqa: E402
from milp_topo.exact.subsets.dp import solve_by_subsets  # noqa: E402
from milp_topo.exact.subsets.layout import plan  # noqa: E402
from milp_topo.generators.patterns import make_instance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--count", type=int, default=10, help="instances with a tree to check")
    p.add_argument("--time-limit", type=float, default=120.0, help="the MILP alone's time limit")
    p.add_argument("--out", type=Path, default=RESULTS / "check_subsets_against_milp.md")
    args = p.parse_args(argv)
    if args.out.exists():
        args.out = args.out.with_name(f"{args.out.stem}_{time.strftime('%Y%m%d-%H%M%S')}{args.out.suffix}")
    lines = [
        "# The subset DP against the MILP alone",
        "",
        f"`python benchmarks/check_subsets_against_milp.py {' '.join(argv if argv is not None else sys.argv[1:])}`",
        "",
        "| traffic | n | h_max | seed | movable | widest | DP | DP s | MILP alone | its bound | its s | agrees |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    found = disagree = 0
    for seed in range(10 * args.count):
        if found >= args.count:
            break
        rng = np.random.default_rng(500 + seed)
        traffic = ["uniform", "hotspot", "teams"][seed % 3]
        n, hmax = int(rng.integers(40, 61)), int(rng.integers(3, 6))
        inst = make_instance(traffic, n, seed=seed, hmax=hmax)
        inst = inst.with_limits(max_degree=[int(rng.integers(3, 6)) for _ in range(n)])
        root = inst.root_index()
        if plan(inst, root).pairs > 5e9:
            continue
        t0 = time.perf_counter()
        res = solve_by_subsets(inst.normalized, root, deadline=Deadline.never())
        dp_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        model = solve(inst, method="milp", shortcut=False, time_limit=args.time_limit)
        model_s = time.perf_counter() - t0
        if res.parent is None:
            value, agrees = "no tree", model.status == "infeasible"
        else:
            ev = evaluate(inst, res.parent)
            cost = ev.cost
            agrees = ev.feasible and model.lower_bound <= cost * (1 + 1e-9) and cost <= model.objective * (1 + 1e-9)
            value = f"{cost:.9g}"
            found += 1
        disagree += not agrees
        lines.append(
            f"| {traffic} | {n} | {hmax} | {seed} | {res.movable} | {res.info['widest']} | {value} | {dp_s:.2f} | "
            f"{model.status} {model.objective:.9g} | {model.lower_bound:.9g} | {model_s:.1f} | "
            f"{'yes' if agrees else 'NO'} |"
        )
        print(lines[-1], flush=True)
    lines += ["", f"{found} instances with a tree, {disagree} disagreements."]
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 1 if disagree else 0


if __name__ == "__main__":
    raise SystemExit(main())
