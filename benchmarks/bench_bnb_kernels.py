"""CPU seconds of the bnb's two bounds on fixed states: the stay-state bound and the placement bound.

The bnb's time to proof on a shared machine is noisy; the cost of one bound on one
fixed state is not, when measured in CPU seconds of this process (``time.process_time``)
as the median of several repetitions.  Run it on two trees in the same session
(this one, and a baseline via ``PYTHONPATH``) to get the ratio::

    python benchmarks/bench_bnb_kernels.py                                   # this tree
    PYTHONPATH=/work/main python /work/wt/certify/benchmarks/bench_bnb_kernels.py  # main

Instances: ``milp-topo generate --traffic T --nodes N --hmax H --seed 0`` (the generator's
``make_instance``).  States: the root stay state (the forced set stays, nothing decided),
the stay state after the search's first decision (the heaviest undecided node stays), and
the placement search's root state of the forced set.  Each bound's value is printed too, so
that two trees can be seen to compute the same bounds.  ``--one-blas-thread`` limits BLAS
to one thread, as :func:`~milp_topo.exact.bnb.search.branch_and_bound` does (and both
trees then run the kernels alone); CPU seconds include every BLAS thread's.

``--whole BEFORE NOW`` times the whole ``milp-topo solve FILE --method bnb --time-limit L
--json`` instead, in a fresh process per tree, the two trees one after the other per cell
(wall seconds, the load average as each starts, the termination and the bnb's
``solve_seconds``)::

    python benchmarks/bench_bnb_kernels.py --whole /work/main . --cells uniform:50:3 hotspot:100:3
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from milp_topo.core.contract.result import Deadline
from milp_topo.exact.bnb.placement import Placement
from milp_topo.exact.bnb.problem import Problem
from milp_topo.exact.bnb.state import Search
from milp_topo.exact.bnb.staybound import split_stay_detail
from milp_topo.exact.bnb.staysets import forced_of
from milp_topo.generators.patterns import make_instance


def _cpu(fn, reps: int) -> tuple[float, float]:
    """Median CPU seconds of ``fn()`` over ``reps`` calls, and its value."""
    times = []
    value = None
    for _ in range(reps):
        c = time.process_time()
        value = fn()
        times.append(time.process_time() - c)
    return statistics.median(times), float(value)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cells", nargs="+", default=["hotspot:100:3", "hotspot:100:10", "hotspot:50:10", "uniform:100:10"])
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--one-blas-thread", action="store_true", help="limit BLAS to one thread, as the bnb's search does")
    p.add_argument(
        "--whole",
        nargs=2,
        metavar=("BEFORE", "NOW"),
        type=Path,
        help="instead: the whole `milp-topo solve FILE --method bnb` on two trees, alternating, per cell",
    )
    p.add_argument("--time-limit", type=float, default=60.0, help="with --whole: the solve's --time-limit")
    args = p.parse_args(argv)
    if args.whole:
        return _whole(args)
    if args.one_blas_thread:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return _cells(args)
    return _cells(args)


def _cells(args: argparse.Namespace) -> int:
    never = Deadline.never()
    print("| cell | state | CPU s (median) | bound |")
    print("| --- | --- | --- | --- |")
    for cell in args.cells:
        traffic, n, h = cell.split(":")
        inst = make_instance(traffic, int(n), seed=0, hmax=int(h)).normalized
        prob = Problem(inst, inst.root_index())
        must = forced_of(prob)
        none = np.zeros(prob.n, dtype=bool)
        t, v = _cpu(lambda prob=prob, must=must, none=none: split_stay_detail(prob, must, none, never)[0], args.reps)
        print(f"| {cell} | root stay state | {t:.4f} | {v:.12g} |")
        frontier = np.flatnonzero(~must & (prob.pi >= 0) & must[np.maximum(prob.pi, 0)])
        if len(frontier):
            u = int(frontier[np.argmax(prob.total[frontier])])
            stay = must.copy()
            stay[u] = True
            t, v = _cpu(
                lambda prob=prob, stay=stay, none=none: split_stay_detail(prob, stay, none, never)[0], args.reps
            )
            print(f"| {cell} | first child (node {u} stays) | {t:.4f} | {v:.12g} |")
        pl = Placement(prob, must, Search(prob, never))
        if pl.qi < len(pl.queue):
            t, v = _cpu(pl.bound, args.reps)
            print(f"| {cell} | placement root of the forced set | {t:.4f} | {v:.12g} |")
    return 0


def _whole(args: argparse.Namespace) -> int:
    """Whole-command wall seconds of the bnb alone on two trees, one after the other per cell."""
    print("| cell | before: wall s (load) | termination | bnb s | now: wall s (load) | termination | bnb s |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp:
        for cell in args.cells:
            traffic, n, h = cell.split(":")
            path = Path(tmp) / f"{traffic}_{n}_h{h}.json"
            make_instance(traffic, int(n), seed=0, hmax=int(h)).to_json(path)
            cells = []
            for tree in args.whole:
                env = dict(os.environ, PYTHONPATH=str(tree))
                cmd = [sys.executable, "-m", "milp_topo", "solve", str(path), "--method", "bnb"]
                cmd += ["--time-limit", str(args.time_limit), "--json"]
                load = os.getloadavg()[0]
                t = time.perf_counter()
                out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp)
                wall = time.perf_counter() - t
                res = json.loads(out.stdout) if out.returncode == 0 else {}
                term = res.get("termination", f"exit {out.returncode}")
                secs = res.get("solve_seconds")
                cells += [f"{wall:.1f} ({load:.1f})", term, "-" if secs is None else f"{secs:.1f}"]
            print(f"| {cell} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
