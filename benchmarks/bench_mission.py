"""Mission policies against each other, the exact optimum and the mission's bound (issues 20 and 27).

Missions from ``milp_topo.mission.generate`` (explore-converge-split: 3 phases;
shifting-hotspot: 4 phases at n <= 15, 3 above), budgets ``h ~ U{0..3}`` (``U{0..4}``
at n = 6, as in issue 20's table).  Every policy (myopic, reserve, lookahead,
rolling, exact; dp where it enumerates) on every mission, phases solved by
``milp``.  References:

- n = 6, 7: the dynamic program's optimum (``dp``, the ground truth);
- n = 12, 15: the joint MILP's optimum (``exact``), proven where it says so;
- n = 40, 200: the best lower bound any run reported (the phase bound, or the joint
  MILP's dual bound under its limit).

For each mission and policy: the total, the team's hops, the status, the excess over
the reference optimum (where one is proven), the gap to the best bound, the run's own
reported gap, and the wall time (a shared, loaded 2-core machine: times are
indicative).  The groups can run in separate processes (``--group``) and are merged
into one table (``--write``): each group's rows are kept in ``results/bench_mission_GROUP.json``.

    python benchmarks/bench_mission.py --group small    # n = 6, 7
    python benchmarks/bench_mission.py --group mid      # n = 12, 15
    python benchmarks/bench_mission.py --group large    # n = 40, 200
    python benchmarks/bench_mission.py --write          # benchmarks/results/bench_mission.md
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import time
from pathlib import Path

from milp_topo.core.tolerances import PROOF_RTOL
from milp_topo.mission import mission_from_dict, run_mission
from milp_topo.mission.generate import make_mission

RESULTS = Path(__file__).parent / "results"
OUT = RESULTS / "bench_mission.md"

#: group -> (n, hmax, seeds, time limit per policy run in s)
GROUPS: dict[str, list[tuple[int, int, tuple[int, ...], float | None]]] = {
    "small": [(6, 4, (0, 1, 2, 3), None), (7, 3, (0, 1), None)],
    "mid": [(12, 3, (0, 1), 300.0), (15, 3, (0, 1), 300.0)],
    "large": [(40, 3, (0,), 90.0), (200, 3, (0,), 150.0)],
    # issue 27's targets for the exact method: n = 12 in 60 s, n = 20 in 600 s, 3 phases, h ~ U{0..3}
    "targets": [(12, 3, (2, 3, 4), 60.0), (20, 3, (0, 1, 2), 600.0)],
}
POLICIES = (
    "myopic",
    "reserve",
    "lookahead",
    "lookahead-rolling",
    "rolling-none",
    "rolling",
    "rolling-3",
    "exact",
    "dp",
)
#: The heuristic policies (the rows compared with the optimum and the bound): ``rolling`` with windows of 2
#: and its terminal value (the default), ``rolling-3`` with windows of 3, ``rolling-none`` with windows of 2
#: and no terminal value (rolling before), ``lookahead-rolling`` scored by roll-outs of rolling.  A run whose
#: first window was the exact method on the whole mission (``first_window_exact``) is not counted as one.
HEURISTICS = ("myopic", "reserve", "lookahead", "lookahead-rolling", "rolling-none", "rolling", "rolling-3")
#: label -> (policy, options)
LABELS = {
    "lookahead": ("lookahead", {"candidates": 4}),
    "lookahead-rolling": ("lookahead", {"candidates": 4, "score": "rolling"}),
    "rolling-none": ("rolling", {"terminal": "none"}),
    "rolling-3": ("rolling", {"window": 3}),
}


def kinds(n: int, group: str) -> list[tuple[str, int]]:
    if group == "targets":
        return [("explore-converge-split", 3), ("shifting-hotspot", 3)]
    return [("explore-converge-split", 3), ("shifting-hotspot", 4 if n <= 15 else 3)]


def run_group(group: str) -> list[dict]:
    rows = []
    for n, hmax, seeds, limit in GROUPS[group]:
        for kind, phases in kinds(n, group):
            for seed in seeds:
                mission = mission_from_dict(make_mission(kind, n, seed=seed, hmax=hmax, phases=phases))
                for label in POLICIES:
                    if (label == "dp" and n > 7) or (group == "targets" and label != "exact"):
                        continue
                    policy, extra = LABELS.get(label, (label, {}))
                    t0 = time.perf_counter()
                    r = run_mission(mission, policy=policy, time_limit=limit, **extra)
                    seconds = time.perf_counter() - t0
                    rows.append(
                        {
                            "group": group,
                            "n": n,
                            "mission": kind,
                            "phases": phases,
                            "seed": seed,
                            "policy": label,
                            "method": r.method,
                            "total": r.total,
                            "bound": r.lower_bound,
                            "hops": r.total_hops,
                            "status": str(r.status),
                            "termination": str(r.termination),
                            "seconds": seconds,
                            "limit": limit,
                            "first_window_exact": bool(r.info.get("first_window_exact", False)),
                            "exact_rest_rollouts": int(r.info.get("exact_rest_rollouts", 0)),
                        }
                    )
                    print(
                        f"n={n} {kind} P={phases} seed={seed} {label}: {r.total:.6g} bound {r.lower_bound:.6g} "
                        f"({r.status}, {r.termination}) {seconds:.1f} s"
                        + (" [first window exact]" if r.info.get("first_window_exact") else ""),
                        flush=True,
                    )
    return rows


def write(rows: list[dict], path: Path) -> None:
    by_mission: dict[tuple, list[dict]] = {}
    for r in rows:
        by_mission.setdefault((r["n"], r["mission"], r["phases"], r["seed"]), []).append(r)
    for group in by_mission.values():
        proven = [r for r in group if r["policy"] in ("dp", "exact") and r["status"] == "optimal"]
        ref = min((r["total"] for r in proven), default=math.nan)
        best_bound = max(r["bound"] for r in group)
        for r in group:
            r["vs_opt"] = (r["total"] - ref) / ref if ref and not math.isnan(ref) else math.nan
            r["gap_best"] = (r["total"] - best_bound) / r["total"] if r["total"] else 0.0
            for key in ("vs_opt", "gap_best"):  # the same sequence's total computed twice: equal within rounding
                if abs(r[key]) <= PROOF_RTOL:
                    r[key] = 0.0
            r["gap_own"] = (r["total"] - r["bound"]) / r["total"] if r["total"] else 0.0
            r["bound_below_opt"] = (ref - r["bound"]) / ref if ref and not math.isnan(ref) else math.nan
    lines = [
        "# Mission policies: myopic, reserve, lookahead, rolling, exact (joint MILP) and dp",
        "",
        f"`python benchmarks/bench_mission.py --group small|mid|large` then `--write`, on "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"{time.strftime('%Y-%m-%d')}; a shared, loaded 2-core machine (the groups ran side by side), so the "
        "times are indicative only.",
        "",
        "Missions from `milp-topo generate --mission KIND` (seeded; `models/mission.md`): explore-converge-split "
        "(uniform, convergecast, teams; durations 1, 3, 2) and shifting-hotspot (4 phases of duration 1 at "
        "n <= 15, 3 at n = 40 and 200). Budgets h(v) ~ U{0..4} at n = 6, U{0..3} elsewhere, for the whole "
        "mission. Phases solved by `milp`; lookahead with 4 candidates, scored by the later phases' bound "
        "(`lookahead`, the default) or by roll-outs of rolling (`lookahead-rolling`, `--score rolling`, its base "
        "window max(1, min(2, P - 2))); rolling with windows of 2 and the terminal value (`rolling`, the "
        "defaults), of 3 (`rolling-3`), and of 2 without it (`rolling-none`, `--terminal none`: rolling before). "
        "`vs opt`: the excess over the mission's proven optimum (dp at n <= 7, the joint MILP where it "
        "proved it); `gap best`: the excess over the best bound any run of the mission reported; `own gap`: "
        "the run's own reported gap; `limit`: the run's time limit (s).",
        "",
        "`note`: `exact 1st window` when the run's first window was the exact method on the whole mission (not "
        "a heuristic run: excluded from the best heuristic); `N exact-rest` when N of lookahead-rolling's roll-outs "
        "had a first window that was exact on the phases left (the base policy reaching the end).",
        "",
        "| n | mission | P | seed | policy | total | hops | status | vs opt | gap best | own gap | s | limit | note |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        vs = "" if math.isnan(r["vs_opt"]) else f"{100 * r['vs_opt']:.2f}%"
        lim = "" if r["limit"] is None else f"{r['limit']:.0f}"
        note = "exact 1st window" if r.get("first_window_exact") else ""
        if r.get("exact_rest_rollouts"):
            note = f"{r['exact_rest_rollouts']} exact-rest"
        lines.append(
            f"| {r['n']} | {r['mission']} | {r['phases']} | {r['seed']} | {r['policy']} | {r['total']:.6g} | "
            f"{r['hops']} | {r['status']} ({r['termination']}) | {vs} | {100 * r['gap_best']:.2f}% | "
            f"{100 * r['gap_own']:.2f}% | {r['seconds']:.1f} | {lim} | {note} |"
        )
    lines += ["", "## Summary", ""]
    sections = (
        ((6, 7), "n = 6-7, vs dp (the joint MILP's where dp stops at its work limit)"),
        ((12, 15), "n = 12-15, vs the joint MILP"),
        ((40, 200), ""),
    )
    for ns, label in sections:
        sel = [r for r in rows if r["n"] in ns and r["group"] != "targets"]
        if not sel:
            continue
        if label:
            lines.append(f"Excess over the proven optimum, {label} (missions where one is proven):")
            lines.append("")
            for policy in POLICIES:
                runs = [r for r in sel if r["policy"] == policy and not math.isnan(r["vs_opt"])]
                vals = [r["vs_opt"] for r in runs]
                if vals:
                    exact = [r["vs_opt"] for r in runs if r.get("first_window_exact")]
                    heur = [r["vs_opt"] for r in runs if not r.get("first_window_exact")]
                    note = ""
                    if exact and heur:
                        note = (
                            f"; on the {len(heur)} runs whose first window was not exact: mean "
                            f"{100 * statistics.fmean(heur):.2f}%, worst {100 * max(heur):.2f}%"
                        )
                    elif exact:
                        note = "; the first window was the exact method on every run"
                    lines.append(
                        f"- {policy}: mean {100 * statistics.fmean(vals):.2f}%, worst {100 * max(vals):.2f}%, "
                        f"within 1e-9 of it on {sum(v <= 1e-9 for v in vals)} of {len(vals)}{note}"
                    )
            best = _best_policy(sel, "vs_opt")
            if best:
                lines.append(
                    f"- best heuristic policy per mission ({', '.join(HEURISTICS)}; runs whose first window "
                    f"was the exact method on the whole mission excluded): mean "
                    f"{100 * statistics.fmean(best):.2f}%, worst {100 * max(best):.2f}% over {len(best)} missions"
                )
            below = [
                r["bound_below_opt"] for r in sel if r["policy"] == "myopic" and not math.isnan(r["bound_below_opt"])
            ]
            if below:
                lines.append(
                    f"- the phase bound (myopic's reported bound) below the optimum: mean "
                    f"{100 * statistics.fmean(below):.2f}%, worst {100 * max(below):.2f}%; above it on "
                    f"{sum(b < -PROOF_RTOL for b in below)} (must be 0)"
                )
            lines.append("")
    big = [r for r in rows if r["n"] in (40, 200)]
    if big:
        lines.append(
            "Gap of the best heuristic policy to the best bound at n = 40 and 200 (and its own reported gap, to "
            "the phase bound it computes itself):"
        )
        lines.append("")
        for n in (40, 200):
            for (nn, kind, _phases, seed), group in sorted(by_mission.items()):
                if nn != n:
                    continue
                heur = [r for r in group if _heuristic(r)]
                if heur:
                    b = min(heur, key=lambda r: r["total"])
                    lines.append(
                        f"- n = {n} {kind} seed {seed}: {b['policy']} {100 * max(b['gap_best'], 0.0):.2f}% "
                        f"(own gap {100 * b['gap_own']:.2f}%)"
                    )
        lines.append("")
    lines.append(
        "The exact method (the joint MILP over all phases) and dp, per group and n: proven, and seconds (median, "
        "max); the `targets` group is issue 27's (3 phases, h ~ U{0..3}; n = 12 within 60 s, n = 20 within 600 s):"
    )
    lines.append("")
    for policy in ("exact", "dp"):
        for group, n in sorted({(r["group"], r["n"]) for r in rows}, key=lambda gn: (gn[0] == "targets", gn[1])):
            sel = [r for r in rows if r["n"] == n and r["group"] == group and r["policy"] == policy]
            if sel:
                secs = [r["seconds"] for r in sel]
                proven = sum(r["termination"] == "proven" for r in sel)
                gaps = max(r["gap_own"] for r in sel)
                lines.append(
                    f"- {policy}, {group}, n = {n}: proven {proven} of {len(sel)} (largest own gap "
                    f"{100 * gaps:.2f}%), {statistics.median(secs):.1f} s median, {max(secs):.1f} s max"
                )
    lines.append("")
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")


def _heuristic(r: dict) -> bool:
    """A heuristic run: a heuristic policy whose first window was not the exact method on the whole mission."""
    return r["policy"] in HEURISTICS and not r.get("first_window_exact", False)


def _best_policy(rows: list[dict], key: str) -> list[float]:
    out = []
    missions = {(r["n"], r["mission"], r["phases"], r["seed"]) for r in rows}
    for m in sorted(missions):
        vals = [
            r[key]
            for r in rows
            if (r["n"], r["mission"], r["phases"], r["seed"]) == m and _heuristic(r) and not math.isnan(r[key])
        ]
        if vals:
            out.append(min(vals))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--group", choices=sorted(GROUPS), action="append", help="run these groups (repeatable)")
    ap.add_argument("--write", action="store_true", help="merge the groups' rows into the table")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    for group in args.group or []:
        rows = run_group(group)
        (RESULTS / f"bench_mission_{group}.json").write_text(json.dumps(rows, indent=1))
    if args.write or not args.group:
        rows = []
        for group in GROUPS:
            part = RESULTS / f"bench_mission_{group}.json"
            if part.exists():
                rows += json.loads(part.read_text())
        write(rows, args.out)


if __name__ == "__main__":
    main()
