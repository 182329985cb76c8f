"""Greedy, local, lns and milp on structured traffic: objective, gap and seconds, and growth with n.

Two parts, both written as Markdown to ``benchmarks/results/bench_traffic.md``:

- ``quality``: per traffic pattern at ``n = 40``, ``h_max = 10``, several seeds:
  each method's objective against the exact optimum (``milp`` without a time
  limit), and its seconds.  ``lns`` runs with ``--lns-limit`` seconds (10).
- ``scale``: per pattern and ``n`` (up to 1000): the seconds of each stage
  (Gomory-Hu, greedy, local, lns with ``--scale-limit`` = 60 s) and each
  method's gap to the best lower bound known; ``milp`` with the same limit up to
  ``--milp-max-n`` (its gap to its own proven bound).

The instances come from :func:`milp_topo.generators.patterns.make_instance`.  The exact optima
(``milp``, slow: up to minutes per instance) are cached in ``--optima``
(``results/bench_traffic_optima.json``) by pattern, n, seed and h_max; ``quality
--optima-only`` only fills that cache.

Run (from the repository root; it is slow, minutes per part)::

    PYTHONPATH=$PWD nice -n 10 python benchmarks/bench_traffic.py quality
    PYTHONPATH=$PWD nice -n 10 python benchmarks/bench_traffic.py scale --sizes 200,500,1000 \
        --patterns hotspot,teams,gravity,convergecast,uniform --milp-max-n 0
    PYTHONPATH=$PWD python benchmarks/bench_traffic.py report
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from milp_topo.core.contract.result import Deadline
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.generators.patterns import TRAFFIC_KINDS, make_instance
from milp_topo.present.tables import markdown_table
from milp_topo.registry import METHODS, check_options

RESULTS = Path(__file__).resolve().parent / "results"
PATTERNS = TRAFFIC_KINDS


def structured_instance(kind: str, n: int, *, seed: int, hmax: int | None) -> tuple[Instance, str]:
    """Instance ``seed`` of pattern ``kind`` (:func:`milp_topo.generators.patterns.make_instance`), and its source."""
    return make_instance(kind, n, seed=seed, hmax=hmax), "generators.patterns"


def _optimum(inst: Instance, key: str, args: argparse.Namespace) -> dict[str, Any]:
    """``milp``'s result for ``inst`` (no limit but ``--milp-limit``), cached in ``--optima`` by ``key``."""
    path = Path(args.optima)
    cache = json.loads(path.read_text()) if path.exists() else {}
    if key not in cache:
        row = _run(inst, "milp", args.milp_limit, threads=1)
        row.pop("info")
        cache = json.loads(path.read_text()) if path.exists() else {}  # another process may have written
        cache[key] = row
        path.write_text(json.dumps(cache, indent=1, default=float) + "\n")
    return cache[key]


def _run(inst: Instance, method: str, limit: float | None, **options: Any) -> dict[str, Any]:
    """Run one method through its registry entry and check its tree with the evaluator.

    Not through :func:`milp_topo.solve`: its solution layer computes the
    Gomory-Hu value of every result, minutes at n = 1000 on main.  The bound
    reported is the method's own (``RawResult.bound``).
    """
    spec = METHODS[method]
    opts = check_options(spec, options)
    root = inst.root_index()
    t = time.perf_counter()
    raw = spec.load()(inst, root, deadline=Deadline.after(limit), seed=0, **opts)
    seconds = time.perf_counter() - t
    ev = evaluate(inst, np.asarray(raw.parent, dtype=np.int64))
    if not ev.feasible:
        raise AssertionError(f"{method} returned an infeasible tree on {inst.name}")
    return {
        "objective": ev.cost,
        "bound": raw.bound,
        "status": raw.termination.value,
        "seconds": seconds,
        "info": dict(raw.info),
    }


def quality(args: argparse.Namespace) -> list[dict[str, Any]]:
    rows = []
    for kind in args.patterns.split(","):
        for seed in range(args.seeds):
            inst, source = structured_instance(kind, args.n, seed=seed, hmax=args.hmax)
            row: dict[str, Any] = {"pattern": kind, "seed": seed, "n": args.n, "source": source}
            row["milp"] = dict(_optimum(inst, f"{kind}-n{args.n}-s{seed}-h{args.hmax}", args))
            if args.optima_only:
                print(f"{kind:12s} seed {seed}: opt {row['milp']['objective']:.6g}", flush=True)
                continue
            row["greedy"] = _run(inst, "greedy", None)
            row["local"] = _run(inst, "local", None)
            row["lns"] = _run(inst, "lns", args.lns_limit)
            lns_info = row["lns"]["info"].get("lns", {})
            row["lns_rounds"] = lns_info.get("rounds")
            row["lns_improvements"] = lns_info.get("improvements")
            for m in ("greedy", "local", "lns"):
                row[m].pop("info")
            rows.append(row)
            opt = row["milp"]["objective"]
            print(
                f"{kind:12s} seed {seed}: opt {opt:.6g} ({row['milp']['status']}, {row['milp']['seconds']:.1f} s)"
                f"  greedy {_gap(row['greedy']['objective'], opt):+.2%}"
                f"  local {_gap(row['local']['objective'], opt):+.2%}"
                f"  lns {_gap(row['lns']['objective'], opt):+.2%} ({row['lns']['seconds']:.1f} s)",
                flush=True,
            )
    return rows


def scale(args: argparse.Namespace) -> list[dict[str, Any]]:
    rows = []
    for n in [int(x) for x in args.sizes.split(",")]:
        for kind in args.patterns.split(","):
            inst, source = structured_instance(kind, n, seed=0, hmax=args.hmax)
            row: dict[str, Any] = {"pattern": kind, "n": n, "source": source}
            row["greedy"] = _run(inst, "greedy", None)
            row["local"] = _run(inst, "local", args.scale_limit)
            row["lns"] = _run(inst, "lns", args.scale_limit)
            info = row["lns"]["info"].get("lns", {})
            row["lns_rounds"] = info.get("rounds")
            row["lns_improvements"] = info.get("improvements")
            row["lns_stages"] = info.get("seconds")
            row["lns_bound_source"] = info.get("bound_source")
            row["lns_stopped"] = info.get("stopped")
            if n <= args.milp_max_n:
                row["milp"] = _run(inst, "milp", args.scale_limit, threads=1)
            for m in ("greedy", "local", "lns", "milp"):
                if m in row:
                    row[m].pop("info")
            rows.append(row)
            best = min(row[m]["objective"] for m in ("greedy", "local", "lns", "milp") if m in row)
            print(
                f"n={n} {kind:12s} greedy {row['greedy']['objective']:.6g} ({row['greedy']['seconds']:.1f} s)"
                f"  local {_gap(row['local']['objective'], best):+.2%} ({row['local']['seconds']:.1f} s)"
                f"  lns {_gap(row['lns']['objective'], best):+.2%} ({row['lns']['seconds']:.1f} s,"
                f" {row['lns_rounds']} rounds)"
                + (f"  milp {row['milp']['status']} ({row['milp']['seconds']:.1f} s)" if "milp" in row else ""),
                flush=True,
            )
    return rows


def _gap(value: float | None, ref: float | None) -> float:
    if value is None or ref is None or ref <= 0:
        return float("nan")
    return (value - ref) / ref


def _pct(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{100 * x:.2f}%"


def report(results: dict[str, Any]) -> str:
    out = ["# Structured traffic: greedy, local, lns, milp", ""]
    meta = results.get("meta", {})
    out += [f"Generated by `benchmarks/bench_traffic.py` on {meta.get('date', '?')}; {meta.get('machine', '')}", ""]
    q = results.get("quality")
    if q:
        p = q["params"]
        out += [
            f"## Quality at n = {p['n']}, h_max = {p['hmax']} ({p['seeds']} seeds per pattern)",
            "",
            f"Gap = (objective - optimum) / optimum, the optimum from `milp` (limit {p['milp_limit']} s; "
            f"`proven` in every row unless marked). `lns` with a {p['lns_limit']} s limit. "
            f"Instances: {q['rows'][0]['source'] if q['rows'] else '?'}.",
            "",
        ]
        body = []
        for r in q["rows"]:
            opt = r["milp"]["objective"]
            mark = "" if r["milp"]["status"] == "proven" else f" ({r['milp']['status']})"
            body.append(
                [
                    r["pattern"],
                    r["seed"],
                    f"{opt:.6g}{mark}",
                    f"{r['milp']['seconds']:.1f}",
                    _pct(_gap(r["greedy"]["objective"], opt)),
                    _pct(_gap(r["local"]["objective"], opt)),
                    _pct(_gap(r["lns"]["objective"], opt)),
                    f"{r['lns']['seconds']:.1f}",
                    r["lns_rounds"],
                ]
            )
        header = ["pattern", "seed", "optimum", "milp s", "greedy gap", "local gap", "lns gap", "lns s", "lns rounds"]
        out += markdown_table(header, body) + [""]
        summ = []
        for kind in dict.fromkeys(r["pattern"] for r in q["rows"]):
            rs = [r for r in q["rows"] if r["pattern"] == kind]
            cells = [kind]
            for m in ("greedy", "local", "lns"):
                gaps = [_gap(r[m]["objective"], r["milp"]["objective"]) for r in rs]
                cells += [_pct(float(np.mean(gaps))), _pct(float(np.max(gaps)))]
            summ.append(cells)
        allg = [_gap(r["lns"]["objective"], r["milp"]["objective"]) for r in q["rows"]]
        out += ["Per pattern (mean / worst gap):", ""]
        header = ["pattern", "greedy mean", "greedy worst", "local mean", "local worst", "lns mean", "lns worst"]
        out += markdown_table(header, summ) + [""]
        out += [
            f"**lns over all {len(allg)} instances: mean gap {_pct(float(np.mean(allg)))}, worst "
            f"{_pct(float(np.max(allg)))}** (target: mean <= 0.5%, worst <= 1%).",
            "",
        ]
    s = results.get("scale")
    if s:
        p = s["params"]
        out += [
            f"## Growth with n (h_max = {p['hmax']}, seed 0, limit {p['scale_limit']} s for local, lns and milp)",
            "",
            "Gap to the best lower bound known for that instance (the largest of lns's bound, the strongest "
            "of the spanning-tree, distance, budget-aware and Gomory-Hu bounds that fit its time, and milp's "
            "proven bound; its source in the `bound` column). "
            "`milp` only up to n = " + str(p["milp_max_n"]) + ".",
            "",
        ]
        body = []
        for r in s["rows"]:
            bounds = [r["lns"]["bound"]] + ([r["milp"]["bound"]] if "milp" in r else [])
            lb = max(b for b in bounds if b is not None)
            st = r.get("lns_stages") or {}
            milp = (
                f"{_pct(_gap(r['milp']['objective'], lb))} ({r['milp']['status']}, {r['milp']['seconds']:.0f} s)"
                if "milp" in r
                else "not run"
            )
            body.append(
                [
                    r["n"],
                    r["pattern"],
                    f"{_pct(_gap(r['greedy']['objective'], lb))} ({r['greedy']['seconds']:.1f} s)",
                    f"{_pct(_gap(r['local']['objective'], lb))} ({r['local']['seconds']:.1f} s)",
                    f"{_pct(_gap(r['lns']['objective'], lb))} ({r['lns']['seconds']:.1f} s)",
                    _pct(_gap(r["lns"]["objective"], min(r["greedy"]["objective"], r["local"]["objective"]))),
                    milp,
                    f"{r['lns_rounds']} / {r['lns_improvements']}",
                    r.get("lns_bound_source"),
                    " ".join(f"{k} {v:.1f}" for k, v in st.items() if k != "total"),
                ]
            )
        header = [
            "n",
            "pattern",
            "greedy gap (s)",
            "local gap (s)",
            "lns gap (s)",
            "lns vs best of greedy/local",
            "milp gap (status, s)",
            "lns rounds / improvements",
            "bound",
            "lns stages (s)",
        ]
        out += markdown_table(header, body) + [""]
    notes = results.get("notes")
    if notes:
        out += ["## Notes", "", notes, ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=("quality", "scale", "report"))
    ap.add_argument("--patterns", default=",".join(PATTERNS))
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--hmax", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--lns-limit", type=float, default=10.0)
    ap.add_argument("--milp-limit", type=float, default=600.0)
    ap.add_argument("--sizes", default="100,200,500,1000")
    ap.add_argument("--scale-limit", type=float, default=60.0)
    ap.add_argument("--milp-max-n", type=int, default=200)
    ap.add_argument("--json", default=str(RESULTS / "bench_traffic.json"))
    ap.add_argument("--optima", default=str(RESULTS / "bench_traffic_optima.json"), help="cache of milp optima")
    ap.add_argument("--optima-only", action="store_true", help="quality: only compute (and cache) the optima")
    args = ap.parse_args(argv)
    path = Path(args.json)
    results = json.loads(path.read_text()) if path.exists() else {}
    if args.part == "quality" and args.optima_only:
        quality(args)
        return 0
    if args.part in ("quality", "scale"):
        rows = quality(args) if args.part == "quality" else scale(args)
        params = {k: v for k, v in vars(args).items() if k not in ("part", "json")}
        results[args.part] = {"params": params, "rows": rows}
        import os
        import platform

        results["meta"] = {
            "date": time.strftime("%Y-%m-%d"),
            "machine": f"{platform.machine()}, {os.cpu_count()} cores (shared), Python {platform.python_version()}",
        }
        RESULTS.mkdir(exist_ok=True)
        path.write_text(json.dumps(results, indent=1, default=float) + "\n")
    (RESULTS / "bench_traffic.md").write_text(report(results) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
