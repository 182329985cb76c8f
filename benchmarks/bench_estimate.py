"""The build-time and memory estimates of ``milp`` against the path that runs (issue 29 item 2).

Before it builds a model, the method ``milp`` estimates its rows and nonzeros from
the reductions (:attr:`milp_topo.exact.milp.formulations.Formulation.estimate_size`)
and turns them into seconds and bytes with the rates of
:mod:`milp_topo.exact.milp.estimate`; a model estimated not to fit is never built.
This script measures those rates on the path each formulation takes: ``anchor``
assembles its rows straight to HiGHS's matrix (:mod:`milp_topo.exact.milp.direct`),
``ancestor`` goes through Pyomo.  Each cell runs in a fresh process, so the peak
resident memory is that cell's alone: the build (CPU seconds and wall seconds),
its rows and nonzeros, and the peak of build + one second of HiGHS.

It prints the measured rates and the constants they give (the median rows per CPU
second; the largest bytes per nonzero), and writes ``benchmarks/results/bench_estimate.md``.

Examples
--------
::

    python benchmarks/bench_estimate.py                       # the default grid (a few minutes)
    python benchmarks/bench_estimate.py --cells uniform:100:10 hotspot:200:10 --formulations anchor
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

DEFAULT_CELLS = [
    "uniform:40:10",
    "uniform:100:10",
    "uniform:200:10",
    "hotspot:100:10",
    "hotspot:200:10",
    "mixed:200:10",
    "teams:200:3",
]


def measure(kind: str, n: int, hmax: int, formulation: str) -> dict:
    """One cell, in this process: build the model of ``formulation`` on the unpruned reductions and measure."""
    import resource
    import time

    from milp_topo.core.bounds.gomory_hu import gomory_hu_of
    from milp_topo.core.contract.result import Deadline
    from milp_topo.exact.milp import estimate
    from milp_topo.exact.milp.formulations import FORMULATIONS
    from milp_topo.exact.milp.presolve import reduce
    from milp_topo.exact.milp.settings import MilpSettings
    from milp_topo.generators.patterns import make_instance

    def rss() -> float:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096.0

    inst = make_instance(kind, n, seed=0, hmax=hmax)
    unit, root = inst.normalized, inst.root_index()
    _, cut, _ = gomory_hu_of(inst)
    red = reduce(unit, root)
    est_rows, est_nnz = FORMULATIONS[formulation].estimate_size(red)
    settings = MilpSettings(formulation=formulation)
    base = rss()
    t0, c0 = time.perf_counter(), time.process_time()
    if FORMULATIONS[formulation].assemble is not None:
        from milp_topo.exact.milp.direct import build_direct, solve_direct

        model = build_direct(unit, red, formulation=formulation, gomory_hu_cut=cut, start=None)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        rows, nnz = model.form.num_rows, int(len(model.form.value))
        solve_direct(model, deadline=Deadline.after(1.0), settings=settings)
        path = "direct"
    else:
        from milp_topo.exact.milp.model import build_model, solve_built
        from milp_topo.exact.milp.standard_form import pyomo_standard_form

        model = build_model(inst, root, formulation=formulation, normalize=True, reductions=red)
        form = pyomo_standard_form(model)  # the compile is part of the build on this path
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        rows, nnz = form.num_rows, int(len(form.value))
        del form
        solve_built(model, deadline=Deadline.after(1.0), settings=settings)
        path = "pyomo"
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    return {
        "cell": f"{kind}:{n}:{hmax}",
        "formulation": formulation,
        "path": path,
        "rows": rows,
        "nonzeros": nnz,
        "estimated_rows": est_rows,
        "estimated_nonzeros": est_nnz,
        "build_seconds": wall,
        "build_cpu_seconds": cpu,
        "rows_per_cpu_second": rows / max(cpu, 1e-9),
        "estimated_rows_per_cpu_second": est_rows / max(cpu, 1e-9),
        "peak_bytes": peak - base,
        "bytes_per_estimated_nonzero": (peak - base) / max(est_nnz, 1),
        "estimated_bytes": estimate.estimated_bytes(est_nnz, formulation),
        "estimated_build_seconds": estimate.build_seconds(est_rows, formulation),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cells", nargs="*", default=DEFAULT_CELLS, metavar="KIND:N:HMAX")
    p.add_argument("--formulations", nargs="*", default=["anchor", "ancestor"], choices=["anchor", "ancestor"])
    p.add_argument("--max-ancestor-n", type=int, default=100, help="larger cells skip the Pyomo path (minutes each)")
    p.add_argument("--out", type=Path, default=RESULTS / "bench_estimate.md")
    p.add_argument("--one", help=argparse.SUPPRESS)  # a worker: KIND:N:HMAX:FORMULATION
    args = p.parse_args(argv)
    if args.one:
        kind, n, hmax, formulation = args.one.split(":")
        print(json.dumps(measure(kind, int(n), int(hmax), formulation)))
        return 0
    rows = []
    for formulation in args.formulations:
        for cell in args.cells:
            kind, n, hmax = cell.split(":")
            if formulation == "ancestor" and int(n) > args.max_ancestor_n:
                continue
            cmd = [sys.executable, str(Path(__file__).resolve()), "--one", f"{cell}:{formulation}"]
            out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=True)
            row = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append(row)
            print(
                f"{formulation:9} {cell:16} rows {row['rows']:>8} (est {row['estimated_rows']:>8})  "
                f"build {row['build_cpu_seconds']:6.2f} s CPU  "
                f"{row['estimated_rows_per_cpu_second']:>9.0f} est rows/s  "
                f"peak {row['peak_bytes'] / 1e6:7.1f} MB  {row['bytes_per_estimated_nonzero']:6.1f} B/est nnz",
                flush=True,
            )
    lines = [
        "# Build-time and memory estimates against the path that runs",
        "",
        f"`python benchmarks/bench_estimate.py --cells {' '.join(args.cells)} --formulations "
        f"{' '.join(args.formulations)}`; seed 0, the unpruned model (what the estimate sees), one process per cell.",
        "",
        "| formulation | path | cell | rows (estimated) | nonzeros (estimated) | build CPU s "
        "| estimated rows per CPU s | peak MB | bytes per estimated nonzero | estimate: build s, MB |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['formulation']} | {r['path']} | {r['cell']} | {r['rows']} ({r['estimated_rows']}) | "
            f"{r['nonzeros']} ({r['estimated_nonzeros']}) | {r['build_cpu_seconds']:.2f} | "
            f"{r['estimated_rows_per_cpu_second']:.0f} | {r['peak_bytes'] / 1e6:.1f} | "
            f"{r['bytes_per_estimated_nonzero']:.1f} | {r['estimated_build_seconds']:.2f}, "
            f"{r['estimated_bytes'] / 1e6:.1f} |"
        )
    lines.append("")
    for path in sorted({r["path"] for r in rows}):
        mine = [r for r in rows if r["path"] == path and r["estimated_rows"] >= 10_000]
        if not mine:
            continue
        rate = min(r["estimated_rows_per_cpu_second"] for r in mine)
        median = statistics.median(r["estimated_rows_per_cpu_second"] for r in mine)
        big = [r for r in mine if r["estimated_nonzeros"] >= 1_000_000] or mine
        per_nnz = max(r["bytes_per_estimated_nonzero"] for r in big)
        fixed = max(0.0, *(r["peak_bytes"] - per_nnz * r["estimated_nonzeros"] for r in mine))
        lines.append(
            f"- `{path}` path: at least {rate:.0f} estimated rows per CPU second (median {median:.0f}); peak memory "
            f"at most {fixed / 1e6:.0f} MB + {per_nnz:.0f} bytes per estimated nonzero (cells with at least "
            "10 000 estimated rows; the per-nonzero part from those with a million or more).  These are the "
            "constants of `milp_topo/exact/milp/estimate.py` (`DIRECT`, `PYOMO`): the slowest cell's rate and the "
            "largest memory, so that on every measured cell the estimate errs long and high."
        )
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-3:]))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
