"""Mission policies against each other and against the exact optimum (issue 20).

Missions from ``milp_topo.mission.generate`` (explore-converge-split: 3 phases;
shifting-hotspot: 4 or 5 phases) at n = 6 (where the exact dynamic program gives
the mission's optimum), 40 and 200 (where only the mission's lower bound is
known).  For each mission and policy: the total (sum of duration x traffic), the
team's hops, the status, the gap to the exact optimum where it is known and to
the lower bound everywhere, and the wall time.

    python benchmarks/bench_mission.py            # writes benchmarks/results/bench_mission.md
    python benchmarks/bench_mission.py --quick    # n = 6 only
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from pathlib import Path

from milp_topo.mission import mission_from_dict, run_mission
from milp_topo.mission.generate import make_mission

OUT = Path(__file__).parent / "results" / "bench_mission.md"

# (n, method of every phase's solve, hmax, seeds, time limit per policy run in s)
SIZES = [(6, "milp", 4, (0, 1, 2, 3), None), (40, "greedy", 3, (0, 1), 120.0), (200, "greedy", 3, (0,), 240.0)]
KINDS = [("explore-converge-split", 3), ("shifting-hotspot", 4), ("shifting-hotspot", 5)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="n = 6 only")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    rows = []
    for n, method, hmax, seeds, limit in SIZES[:1] if args.quick else SIZES:
        for kind, phases in KINDS:
            if n == 200 and phases == 5:
                continue
            for seed in seeds:
                mission = mission_from_dict(make_mission(kind, n, seed=seed, hmax=hmax, phases=phases))
                policies = ["myopic", "reserve", "lookahead"] + (["exact"] if n <= 7 else [])
                results = {}
                for policy in policies:
                    t0 = time.perf_counter()
                    extra = {"candidates": 4} if policy == "lookahead" else {}
                    if policy != "exact":
                        extra["method"] = method
                    r = run_mission(mission, policy=policy, time_limit=limit, **extra)
                    results[policy] = (r, time.perf_counter() - t0)
                    print(f"n={n} {kind} P={phases} seed={seed} {policy}: {r.total:.6g} ({r.status})", flush=True)
                exact = results.get("exact", (None,))[0]
                best_lb = max(r.lower_bound for r, _ in results.values())
                for policy, (r, seconds) in results.items():
                    vs_exact = (r.total - exact.total) / exact.total if exact is not None else math.nan
                    rows.append(
                        {
                            "n": n,
                            "mission": kind,
                            "phases": phases,
                            "seed": seed,
                            "policy": policy,
                            "method": r.method,
                            "total": r.total,
                            "hops": r.total_hops,
                            "status": str(r.status),
                            "vs_exact": vs_exact,
                            "gap_to_bound": (r.total - best_lb) / r.total if r.total else 0.0,
                            "seconds": seconds,
                            "own_bound": r.lower_bound,
                            "exact_total": exact.total if exact is not None else math.nan,
                        }
                    )
    write(rows, args.out)


def write(rows, path: Path) -> None:
    lines = [
        "# Mission policies: myopic, reserve, lookahead and exact",
        "",
        f"`python benchmarks/bench_mission.py` on {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, {time.strftime('%Y-%m-%d')}; shared 2-core machine, so the times "
        "are indicative only.",
        "",
        "Missions from `milp-topo generate --mission KIND` (seeded; `models/mission.md`): explore-converge-split "
        "(uniform, convergecast, teams; durations 1, 3, 2) and shifting-hotspot (4 or 5 phases of duration 1). "
        "Budgets h(v) ~ U{0..hmax} for the whole mission. `vs exact` is the policy's excess over the mission's "
        "exact optimum (the dynamic program, n = 6); `gap to bound` is its excess over the best lower bound "
        "of the mission (the exact optimum where it is known, else d_1 x phase 1's bound with the whole "
        "energy + the later phases' Gomory-Hu values).",
        "",
        "| n | mission | phases | seed | policy | method | total | hops | status | vs exact | gap to bound | s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        vs = "" if math.isnan(r["vs_exact"]) else f"{100 * r['vs_exact']:.2f}%"
        lines.append(
            f"| {r['n']} | {r['mission']} | {r['phases']} | {r['seed']} | {r['policy']} | {r['method']} | "
            f"{r['total']:.6g} | {r['hops']} | {r['status']} | {vs} | {100 * r['gap_to_bound']:.2f}% | "
            f"{r['seconds']:.1f} |"
        )
    lines += ["", "Mean excess over the exact optimum at n = 6, per policy:", ""]
    for policy in ("myopic", "reserve", "lookahead", "exact"):
        vals = [r["vs_exact"] for r in rows if r["policy"] == policy and not math.isnan(r["vs_exact"])]
        if vals:
            worst = max(vals)
            lines.append(
                f"- {policy}: mean {100 * sum(vals) / len(vals):.2f}%, worst {100 * worst:.2f}%, "
                f"optimal on {sum(v <= 1e-9 for v in vals)} of {len(vals)}"
            )
    weak = [
        (r["exact_total"] - r["own_bound"]) / r["exact_total"]
        for r in rows
        if r["policy"] == "myopic" and not math.isnan(r["exact_total"])
    ]
    if weak:
        lines += [
            "",
            "How far the mission's lower bound (the one reported where no exact optimum is known) lies below the "
            f"exact optimum at n = 6: mean {100 * sum(weak) / len(weak):.1f}%, worst {100 * max(weak):.1f}%. "
            "Its later phases use the Gomory-Hu value, which ignores the energy left, so the gaps to the bound "
            "at n = 40 and 200 are mostly the bound's weakness, not the policies' (models/mission.md).",
        ]
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
