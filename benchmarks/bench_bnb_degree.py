"""Benchmark of the bnb with degree limits (issue 24, item 4): ``--method bnb`` and ``certify``, before and now.

Every cell is one generated instance (``make_instance(traffic, n, seed, hmax)``, every
robot limited to degree ``d``), run as ``milp-topo solve FILE --method bnb --time-limit T
--json`` in a fresh process on a baseline copy of the package ("before": an unpacked
``git archive`` of ``--baseline``, or ``--baseline-tree``) and on the working tree ("now"),
alternately ``--repeats`` times so that the machine's load hits both alike.  Each column
shows the median whole-command wall time and ``proven`` (every run proved), or the median
gap to the bnb's own bound (``bnb_bound``), and the median of the explored placement states.
With ``--certify`` the cells are also run as ``milp-topo certify FILE --time-limit T``
(now only): the verdict, and each method's seconds.

Examples
--------
The cells of ``models/bnb.md`` section 9d::

    python benchmarks/bench_bnb_degree.py --baseline 7bf9287 --repeats 3 --certify
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_exact import _baseline_tree, _run  # noqa: E402 (the same fresh-process runner and baseline copy)

from milp_topo.generators.patterns import make_instance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
# (traffic, n, h_max, d, seed): the paper's budgets (h 10) where the bnb reached n = 14, and h 3.
CELLS = [
    ("uniform", 14, 10, 3, 0),
    ("uniform", 16, 10, 3, 0),
    ("hotspot", 20, 10, 3, 0),
    ("hotspot", 30, 3, 3, 0),
    ("uniform", 30, 3, 3, 0),
    ("teams", 40, 3, 3, 0),
    ("uniform", 60, 3, 3, 1),
]


def _summary(runs: list[dict]) -> str:
    js = [r["json"] for r in runs if "json" in r]
    if not js:
        return "error"
    wall = statistics.median(r["wall"] for r in runs)
    proven = sum(j.get("termination") == "proven" for j in js)
    explored = statistics.median((j.get("bnb_nodes") or {}).get("explored", 0) for j in js)
    if proven == len(runs):
        what = "proven"
    else:
        gaps = []
        for j in js:
            own, obj = j.get("bnb_bound"), j.get("objective")
            gaps.append(0.0 if j.get("termination") == "proven" else (obj - own) / obj if own and obj else 1.0)
        what = f"gap {100 * statistics.median(gaps):.2f}%" + (f" ({proven}/{len(runs)} proven)" if proven else "")
    return f"{what}, {wall:.1f} s, {explored:.0f} states"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline", default="7bf9287", help="the revision 'before' runs")
    p.add_argument("--baseline-tree", type=Path, help="an unpacked copy of the baseline instead of git archive")
    p.add_argument("--now-tree", type=Path, help="an unpacked copy of the code to run as 'now' (default: this tree)")
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--time-limit", type=float, default=60.0)
    p.add_argument("--certify", action="store_true", help="also run certify on each cell (now only, once)")
    p.add_argument("--out", type=Path, default=RESULTS / "bench_bnb_degree.md")
    args = p.parse_args(argv)
    now_tree = args.now_tree or ROOT
    work = Path(tempfile.mkdtemp(prefix="bench_bnb_degree_"))
    base = args.baseline_tree or _baseline_tree(args.baseline, work / "baseline")
    limit = ["--time-limit", f"{args.time_limit:g}"]
    lines = [
        "# bench_bnb_degree: the bnb with degree limits, before and now",
        "",
        f"`python benchmarks/bench_bnb_degree.py {' '.join(argv if argv is not None else sys.argv[1:])}`; before = "
        f"`{args.baseline}`; `milp-topo solve FILE --method bnb --time-limit {args.time_limit:g} --json`, one fresh "
        f"process per run, before and now alternately, {args.repeats} time(s); medians of the whole-command wall "
        "time, of the gap to the bnb's own bound and of the placement states explored."
        + (" certify: `milp-topo certify FILE --time-limit T --json`, now, once." if args.certify else ""),
        "",
        "| traffic | n | h_max | d | seed | before | now |" + (" certify now |" if args.certify else ""),
        "| --- | --- | --- | --- | --- | --- | --- |" + (" --- |" if args.certify else ""),
    ]
    raw = []
    for traffic, n, hmax, d, seed in CELLS:
        inst = make_instance(traffic, n, seed=seed, hmax=hmax).with_limits(default_max_degree=d)
        path = work / f"{traffic}-n{n}-h{hmax}-d{d}-s{seed}.json"
        inst.to_json(path)
        befores, nows = [], []
        for _ in range(args.repeats):
            befores.append(_run(base, ["solve", str(path), "--method", "bnb", "--json", *limit]))
            nows.append(_run(now_tree, ["solve", str(path), "--method", "bnb", "--json", *limit]))
        row = [traffic, n, hmax, d, seed, _summary(befores), _summary(nows)]
        cert = None
        if args.certify:
            cert = _run(now_tree, ["certify", str(path), "--json", *limit])
            js = cert.get("json") or {}
            runs = js.get("runs") or {}
            secs = ", ".join(f"{m} {r['seconds']:.1f} s" for m, r in sorted(runs.items()))
            row.append(f"{js.get('verdict', 'error')} ({secs}), {cert['wall']:.1f} s")
        lines.append("| " + " | ".join(str(x) for x in row) + " |")
        print(lines[-1], flush=True)
        raw.append({"cell": [traffic, n, hmax, d, seed], "before": befores, "now": nows, "certify": cert})
    args.out.write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps(raw, indent=1, default=str) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
