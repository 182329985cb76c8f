"""Benchmark of ``solve --fewest-hops`` against the plain solve (issue 24, item 7).

Runs ``milp-topo solve FILE --json`` and ``milp-topo solve FILE --fewest-hops --json``
on uniform instances (``milp-topo generate --traffic uniform --nodes N --hmax 10``),
each in a fresh process, on the working tree ("now") and on a baseline revision
("before", unpacked by ``git archive`` into a temporary folder), alternating the four
commands in every repeat so that the machine's load hits them alike.  Reported: the
median whole-command wall time of each, the ratio ``--fewest-hops / plain`` in each
code (the target: at most 3 at n = 200) and the speed-up ``before / now`` of
``--fewest-hops``; the hops found, whether they are proven and how (``hops bound``:
no model built; ``Optimal``: HiGHS on the pruned model), and the stage's seconds.

A baseline ``--fewest-hops`` run over ``--baseline-limit`` seconds is killed and shown
as ``> L``; it runs ``--baseline-repeats`` times (it took minutes at n = 200).

Example (the issue's grid, about 15 minutes with the baseline)::

    python benchmarks/bench_fewest_hops.py --repeats 3 --baseline-repeats 1
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_exact import _baseline_tree, _run  # noqa: E402  (one fresh process per run, wall and peak RSS)

from milp_topo.generators.patterns import make_instance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"


def _median(runs: list[dict]) -> float:
    """Median wall time; a killed run counts as its limit (a lower bound on its time)."""
    return statistics.median(r["wall"] for r in runs)


def _cell(runs: list[dict]) -> str:
    if not runs:
        return "-"
    if any("json" not in r and not r.get("killed") for r in runs):
        return "error: " + " ".join(next(r for r in runs if "error" in r)["error"])
    text = f"{_median(runs):.2f} s"
    return "> " + text if any(r.get("killed") for r in runs) else text


def _hops(runs: list[dict]) -> str:
    js = next((r["json"] for r in runs if "json" in r), None)
    if js is None:
        return "-"
    record = js.get("fewest_hops") or {}
    how = record.get("termination", "-") if record.get("proven") else "not proven"
    return f"{js.get('total_hops')} ({how})"


def _stages(runs: list[dict]) -> str:
    js = next((r["json"] for r in runs if "json" in r), None)
    seconds = ((js or {}).get("fewest_hops") or {}).get("stage_seconds") or {}
    return ", ".join(f"{k} {v:.2f}" for k, v in seconds.items()) or "-"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", nargs="+", type=int, default=[50, 100, 200])
    p.add_argument("--hmax", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeats", type=int, default=3, help="alternating runs of each command; medians shown")
    p.add_argument("--baseline", default="1c86d2f", help="the revision 'before' runs (the lead's branch point)")
    p.add_argument("--no-baseline", action="store_true")
    p.add_argument("--baseline-limit", type=float, default=400.0, help="kill a 'before' run after this many seconds")
    p.add_argument("--baseline-repeats", type=int, default=1, help="runs of the baseline's --fewest-hops")
    p.add_argument("--out", type=Path, default=RESULTS / "bench_fewest_hops.md")
    args = p.parse_args(argv)

    work = Path(tempfile.mkdtemp(prefix="bench_fewest_hops_"))
    base = None if args.no_baseline else _baseline_tree(args.baseline, work / "baseline")
    lines = [
        "# bench_fewest_hops: `solve --fewest-hops` against the plain solve (issue 24, item 7)",
        "",
        f"`python benchmarks/bench_fewest_hops.py {' '.join(argv if argv is not None else sys.argv[1:])}`; "
        f"uniform traffic, h_max {args.hmax}, seed {args.seed}; before = `{args.baseline}`"
        + ("" if base else " (not run)")
        + f"; one fresh process per run, whole-command wall time, median of {args.repeats} alternating runs"
        f" (the baseline's --fewest-hops: {args.baseline_repeats}).",
        "",
        "| n | plain before | fh before | plain now | fh now | fh / plain before | fh / plain now "
        "| fh before / now | hops now (proof) | hops before | fh stages now (s) | fh peak MB now |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for n in args.sizes:
        path = work / f"uniform-n{n}-h{args.hmax}-s{args.seed}.json"
        make_instance("uniform", n, seed=args.seed, hmax=args.hmax).to_json(path)
        plain = ["solve", str(path), "--json"]
        fewest = [*plain, "--fewest-hops"]
        runs: dict[str, list[dict]] = {"pb": [], "fb": [], "pn": [], "fn": []}
        for r in range(args.repeats):
            runs["pn"].append(_run(ROOT, plain))
            runs["fn"].append(_run(ROOT, fewest))
            if base is not None:
                runs["pb"].append(_run(base, plain, kill_after=args.baseline_limit))
                if r < args.baseline_repeats:
                    runs["fb"].append(_run(base, fewest, kill_after=args.baseline_limit))
        med = {k: _median(v) if v else float("nan") for k, v in runs.items()}
        row = [
            n,
            _cell(runs["pb"]),
            _cell(runs["fb"]),
            _cell(runs["pn"]),
            _cell(runs["fn"]),
            f"{med['fb'] / med['pb']:.1f}",
            f"{med['fn'] / med['pn']:.2f}",
            f"{med['fb'] / med['fn']:.0f}x",
            _hops(runs["fn"]),
            _hops(runs["fb"]),
            _stages(runs["fn"]),
            f"{max(r['peak_mb'] for r in runs['fn']):.0f}",
        ]
        lines.append("| " + " | ".join(str(x) for x in row) + " |")
        print(lines[-1], flush=True)
    lines += [
        "",
        "fh = `--fewest-hops`.  The ratios are of medians taken in this session.  'hops bound': the",
        'stage\'s lower bound on the movement (models/milp_formulations.md, "Fewest hops") met the',
        "cost-neutral pass's tree, so no model was built; 'Optimal': HiGHS proved the pruned model.",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
