"""Seconds of rolling with its terminal value against rolling without it (the baseline) and exact, same session.

Each policy runs ``--repeats`` times on each mission, interleaved (so that the
machine's load falls on all alike); the table gives the median wall seconds, the
seconds per phase and the ratio of the median to the baseline's (``rolling``,
``--terminal none``), and the totals (equal across repeats unless a time share
decided).  Missions as in ``bench_mission.py`` (``h ~ U{0..3}``, 3 phases).

    python benchmarks/bench_mission_time.py                 # n = 40 and 200, 3 repeats
    python benchmarks/bench_mission_time.py --nodes 40 --nodes 200 --kind explore-converge-split
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

from milp_topo.mission import mission_from_dict, run_mission
from milp_topo.mission.generate import make_mission

OUT = Path(__file__).parent / "results" / "bench_mission_time.md"
#: label -> run_mission options; the first is the baseline of the ratios
RUNS = {
    "rolling-none": {"policy": "rolling", "terminal": "none"},
    "rolling": {"policy": "rolling"},
    "rolling-1": {"policy": "rolling", "window": 1},
    "exact": {"policy": "exact"},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nodes", type=int, action="append", help="robots (repeatable; default 40 and 200)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument(
        "--kind",
        action="append",
        choices=("explore-converge-split", "shifting-hotspot"),
        help="mission kinds (repeatable; default both)",
    )
    ap.add_argument("--time-limit", type=float, default=150.0, help="per run (s)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    rows = []
    for n in args.nodes or [40, 200]:
        for kind in args.kind or ("explore-converge-split", "shifting-hotspot"):
            m = mission_from_dict(make_mission(kind, n, seed=0, hmax=3, phases=3))
            secs: dict[str, list[float]] = {k: [] for k in RUNS}
            totals: dict[str, set] = {k: set() for k in RUNS}
            for _ in range(args.repeats):
                for label, options in RUNS.items():
                    t0 = time.perf_counter()
                    r = run_mission(m, time_limit=args.time_limit, **options)
                    secs[label].append(time.perf_counter() - t0)
                    totals[label].add(
                        f"{r.total:.6g}{' (exact 1st window)' if r.info.get('first_window_exact') else ''}"
                    )
                    print(f"n={n} {kind} {label}: {r.total:.6g} {secs[label][-1]:.1f} s", flush=True)
            base = statistics.median(secs["rolling-none"])
            for label in RUNS:
                med = statistics.median(secs[label])
                rows.append((n, kind, label, med, med / len(m.phases), med / base, ", ".join(sorted(totals[label]))))
    lines = [
        "# Rolling with its terminal value: seconds against rolling without it (same session)",
        "",
        f"`python benchmarks/bench_mission_time.py --repeats {args.repeats}` on "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}; a shared 2-core machine (other jobs ran), runs interleaved, "
        f"time limit {args.time_limit:.0f} s per run; phases solved by `milp`.",
        "",
        "| n | mission | policy | median s | s per phase | ratio to rolling-none | total(s) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for n, kind, label, med, per, ratio, tot in rows:
        lines.append(f"| {n} | {kind} | {label} | {med:.1f} | {per:.1f} | {ratio:.2f} | {tot} |")
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
