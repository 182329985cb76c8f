"""Benchmark of issue 28's last item: does any stage of the reported bound depend on the flows' unit?

For every generated instance (``make_instance(pattern, n, seed, hmax)``) and every
factor of ``--factors``, the instance is rebuilt with its rates times the factor
through the validating reader (as a user's file in that unit), and every stage of
:data:`milp_topo.core.bounds.cascade.BOUNDS` is computed on it (no deadline).  For
each stage the table gives the worst relative difference, over the instances and
the factors, between ``value / factor`` and the value in the generated unit, and
how many instances differ by more than ``1e-12``; each such instance is listed.

With ``--baseline REV`` the same sweep also runs on the package at ``REV``
(unpacked by ``git archive``, in a child process), so that a fix is seen beside
the code it fixes.  The machine's load plays no part: nothing here is timed.

Examples
--------
::

    nice -n 5 python benchmarks/bench_units.py --baseline a9aed35
    nice -n 5 python benchmarks/bench_units.py --patterns hotspot --sizes 60 --seeds 2 --no-write
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
TIE = 1e-12  # an instance "differs" above this (float sums give ~1e-15)


def _in_unit(inst, factor: float):
    """``inst`` with every rate times ``factor``, rebuilt through the validating reader."""
    from milp_topo.core.instance.instance import Instance

    doc = inst.to_dict()
    for flow in doc["flows"]:
        flow["rate"] *= factor
    return Instance.from_dict(doc)


def sweep(patterns, sizes, seeds, hmaxes, factors) -> dict:
    """``{"worst": {stage: rel}, "differ": {stage: count}, "cases": [...], "instances": count}``."""
    from milp_topo.core.bounds.cascade import BOUNDS
    from milp_topo.core.contract.result import NEVER
    from milp_topo.generators.patterns import make_instance

    worst: dict[str, float] = {}
    differ: dict[str, int] = {}
    cases = []
    count = 0
    for pattern in patterns:
        for n in sizes:
            for seed in range(seeds):
                for hmax in hmaxes:
                    inst = make_instance(pattern, n, seed=seed, hmax=hmax)
                    root = inst.root_index()
                    count += 1
                    rows = []
                    for factor in factors:
                        scaled = inst if factor == 1.0 else _in_unit(inst, factor)
                        rows.append({s.source: s.compute(scaled, root, NEVER)[0] / factor for s in BOUNDS})
                    for stage, ref in rows[0].items():
                        rel = max(abs(row[stage] - ref) / abs(ref) if ref else abs(row[stage]) for row in rows)
                        worst[stage] = max(worst.get(stage, 0.0), rel)
                        differ.setdefault(stage, 0)
                        if rel > TIE:
                            differ[stage] += 1
                            values = [row[stage] for row in rows]
                            cases.append({"case": f"{pattern} n={n} seed={seed} hmax={hmax}", "stage": stage,
                                          "rel": rel, "values": values})  # fmt: skip
    return {"worst": worst, "differ": differ, "cases": cases, "instances": count}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--patterns", nargs="+", default=["hotspot", "uniform", "teams", "gravity", "mixed", "convergecast"])
    p.add_argument("--sizes", nargs="+", type=int, default=[12, 30, 60])
    p.add_argument("--seeds", type=int, default=8, help="seeds 0..S-1")
    p.add_argument("--hmax", nargs="+", type=int, default=[3, 5, 10])
    p.add_argument("--factors", nargs="+", type=float, default=[1.0, 3.0, 1e6, 1e-3, 7.0])
    p.add_argument("--baseline", default=None, help="also sweep the package at this revision")
    p.add_argument("--json", action="store_true", help="print the sweep as JSON and stop (the baseline's child)")
    p.add_argument("--out", type=Path, default=RESULTS / "bench_units.md")
    p.add_argument("--no-write", action="store_true", help="print the table only")
    args = p.parse_args(argv)
    if args.factors[0] != 1.0:
        p.error("--factors must start with 1 (the generated unit, the reference)")
    grid = (args.patterns, args.sizes, args.seeds, args.hmax, args.factors)
    if args.json:
        print(json.dumps(sweep(*grid)))
        return 0
    started = time.strftime("%Y-%m-%d %H:%M")
    now = sweep(*grid)
    before = None
    if args.baseline:
        # bench_exact puts this tree's package first on the path: imported here only, never in the child
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_exact import _baseline_tree

        tree = _baseline_tree(args.baseline, Path(tempfile.mkdtemp(prefix="bench_units_")))
        child = [sys.executable, __file__, "--json", *(argv if argv is not None else sys.argv[1:])]
        env = dict(os.environ, PYTHONPATH=str(tree))
        out = subprocess.run(child, env=env, check=True, capture_output=True, text=True, cwd=tree).stdout
        before = json.loads(out.strip().splitlines()[-1])
    command = " ".join(argv if argv is not None else sys.argv[1:])
    at = f" worst at `{args.baseline}` | differ at `{args.baseline}` |" if before else ""
    lines = [
        "# bench_units: every stage of the reported bound in five units (issue 28)",
        "",
        f"`python benchmarks/bench_units.py {command}`; started {started}.",
        f"{now['instances']} instances (`make_instance(pattern, n, seed, hmax)`: patterns {', '.join(args.patterns)};"
        f" n {', '.join(map(str, args.sizes))}; seeds 0-{args.seeds - 1}; h_max {', '.join(map(str, args.hmax))}),"
        f" the rates times {', '.join(f'{f:g}' for f in args.factors)}. Worst relative difference of"
        f" `value / factor` from the value at x1, and how many instances differ by more than {TIE:g}.",
        "",
        "| stage | worst now | differ now |" + at,
        "| --- | --- | --- |" + (" --- | --- |" if before else ""),
    ]
    for stage in now["worst"]:
        row = f"| {stage} | {now['worst'][stage]:.1e} | {now['differ'][stage]} |"
        if before:
            row += f" {before['worst'].get(stage, float('nan')):.1e} | {before['differ'].get(stage, '-')} |"
        lines.append(row)
    for label, result in (("now", now), (args.baseline, before)):
        if result and result["cases"]:
            lines += ["", f"Instances that differ ({label}):", ""]
            for c in result["cases"]:
                values = ", ".join(f"{v:.10g}" for v in c["values"])
                lines.append(f"- {c['case']}, {c['stage']}: {c['rel']:.1e} ({values})")
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_write:
        args.out.write_text(text)
        print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
