"""Check the bnb against the MILP alone on cells enumeration cannot reach (n = 20-40), and time both.

Each cell is ``make_instance(traffic, n, seed=s, hmax=h)`` (what ``milp-topo generate``
writes); the bnb runs without its shortcut (``shortcut=False``), the MILP alone as
``certify`` runs it (no bound-first shortcut, no Gomory-Hu row, no pruning), each
with ``--time-limit`` seconds.  Where both proved, their objectives must agree within
``1e-9`` relative; a disagreement is printed and makes the exit status 1.  A proven
bound of one above the other's tree is a disagreement too.

    nice -n 5 python benchmarks/bench_bnb_agree.py --sizes 20 30 40 --hmax 1 3 10 --seeds 0 1
"""

from __future__ import annotations

import argparse
import time

from milp_topo import solve
from milp_topo.experiments.certify import MILP_ALONE
from milp_topo.generators.patterns import make_instance

_RTOL = 1e-9


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 30, 40])
    ap.add_argument("--hmax", type=int, nargs="+", default=[1, 3, 10])
    ap.add_argument("--traffic", nargs="+", default=["hotspot", "uniform"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--time-limit", type=float, default=60.0)
    args = ap.parse_args(argv)
    bad = both = 0
    print("| traffic | n | h | seed | bnb | bnb s | MILP alone | MILP s | agree |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for traffic in args.traffic:
        for n in args.sizes:
            for h in args.hmax:
                for seed in args.seeds:
                    inst = make_instance(traffic, n, seed=seed, hmax=h)
                    out = {}
                    for method, opts in (("bnb", {"shortcut": False}), ("milp", MILP_ALONE)):
                        t0 = time.perf_counter()
                        sol = solve(inst, method=method, time_limit=args.time_limit, **opts)
                        out[method] = (sol, time.perf_counter() - t0)
                    (b, tb), (m, tm) = out["bnb"], out["milp"]
                    bp, mp = b.termination == "proven", m.termination == "proven"
                    ok = True
                    if bp and mp:
                        both += 1
                        ok = abs(b.objective - m.objective) <= _RTOL * max(abs(m.objective), 1e-300)
                    # a proven optimum above the other's tree
                    if bp and m.objective is not None and b.objective > m.objective * (1 + _RTOL):
                        ok = False
                    if mp and b.objective is not None and m.objective > b.objective * (1 + _RTOL):
                        ok = False
                    bad += not ok
                    print(
                        f"| {traffic} | {n} | {h} | {seed} | {b.termination} {b.objective:.9g} | {tb:.2f} | "
                        f"{m.termination} {m.objective:.9g} | {tm:.2f} | {'yes' if ok else 'NO'} |",
                        flush=True,
                    )
    print(f"\nboth proven: {both}; disagreements: {bad}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
