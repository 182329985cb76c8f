"""Speed of the Gomory-Hu tree per max-flow back end, and the strength of the lower bounds.

Part 1 (issue 11 item 6): Gusfield's cut tree (``bounds.gusfield_cut_tree``,
certified flows) with scipy's Dinic (``maximum_flow``, int32, usually two
rounds per cut) and python-igraph's push-relabel (exact on integer-valued
doubles, one round per cut), on dense flows (``paper_instance``: every pair) and
sparse flows (``random_instance`` with about 10 partners per node), at n = 100,
200, 400, 1000.  Medians over ``--reps`` runs of CPU seconds
(``time.process_time``: the machine is shared, wall time is printed beside it).
A full tree at n = 1000 on dense flows takes minutes per back end, so there it
times the first ``--queries`` cuts of Gusfield's sequence (median seconds per
cut) and extrapolates to ``n - 1`` cuts: the ``extrapolated`` column says so.

Part 2 (issue 11 item 5): on ``paper_instance(n, seed, h_max)`` the values and
seconds of the three bounds of ``core/bounds/cascade.py`` (max spanning tree,
Gomory-Hu, budget-aware) and the initial traffic ``T(Gi)`` (an upper bound);
Gomory-Hu only up to ``--gh-limit`` (dense flows at n = 1000 take minutes).

Part 3 (``--part aware``): the budget-aware bound on structured traffic
(``generators.patterns.make_instance``, seed 0) at ``--aware-sizes`` and ``--hmax``: the
previous computation (every cut by a certified scipy max-flow, nothing skipped:
``SATURATED_RTOL = -1``, ``backend="scipy"``) against the current one (cuts whose
two-hop flow meets an upper bound skipped, OR-Tools' max-flow; and the same with
scipy's, to tell the two changes apart), in the same session;
wall and CPU seconds as medians over ``--reps``, their ratio, and the two values
(they must agree to 1e-12 relative).

Usage (from the repository root, niced on a shared machine)::

    nice -n 10 python benchmarks/bench_bounds.py             # both parts
    nice -n 10 python benchmarks/bench_bounds.py --part speed --sizes 100 200
    nice -n 10 python benchmarks/bench_bounds.py --part aware --aware-sizes 1000 --hmax 10 --reps 1

Rows go to ``benchmarks/results/bench_bounds_{speed,strength}.csv``, the
Markdown tables to stdout and ``benchmarks/results/bench_bounds_{speed,strength}.md``.
"""

from __future__ import annotations

import argparse
import csv
import functools
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from milp_topo.core.bounds.cascade import budget_aware_bound, max_spanning_tree_bound  # noqa: E402
from milp_topo.core.bounds.gomory_hu import gomory_hu, gusfield_cut_tree  # noqa: E402
from milp_topo.core.bounds.min_cut import FlowNetwork, available_backends  # noqa: E402
from milp_topo.core.tree.evaluate import traffic  # noqa: E402
from milp_topo.generators.paper_instances import paper_instance, random_instance  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def _instance(kind: str, n: int, seed: int):
    if kind == "dense":
        return paper_instance(n, seed, None)
    return random_instance(n, seed, hmax=None, density=min(1.0, 5.0 / n))


def _timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - w0


def _first_cuts(S: np.ndarray, backend: str, queries: int) -> tuple[float, float]:
    """Median CPU and wall seconds per cut over the first ``queries`` cuts of Gusfield's sequence."""
    net = FlowNetwork(S, backend=backend)
    parent = np.zeros(len(S), dtype=np.int64)
    cpu, wall = [], []
    for s in range(1, queries + 1):
        t = int(parent[s])
        (side, _), c, w = _timed(lambda s=s, t=t: net.min_cut(s, t))
        cpu.append(c)
        wall.append(w)
        move = side & (parent == t)
        move[s] = False
        parent[move] = s
    return statistics.median(cpu), statistics.median(wall)


def speed(sizes, reps, queries, full_limit):
    rows = []
    for kind in ("dense", "sparse"):
        for n in sizes:
            for backend in available_backends():
                cpus, walls, costs = [], [], []
                extrapolated = kind == "dense" and n > full_limit
                for seed in range(1 if extrapolated else reps):
                    S = _instance(kind, n, seed).normalized.sym_flows
                    if extrapolated:
                        c, w = _first_cuts(S, backend, queries)
                        cpus.append(c * (n - 1))
                        walls.append(w * (n - 1))
                        continue
                    (parent, weight, flow), c, w = _timed(
                        lambda S=S, b=backend: gusfield_cut_tree(S, certified=True, backend=b)
                    )
                    cpus.append(c)
                    walls.append(w)
                    costs.append((weight[1:].sum() - flow.sum()) / max(weight[1:].sum(), 1e-300))
                row = {
                    "flows": kind,
                    "n": n,
                    "backend": backend,
                    "runs": len(cpus),
                    "cpu_s_median": round(statistics.median(cpus), 3),
                    "wall_s_median": round(statistics.median(walls), 3),
                    "extrapolated": extrapolated,
                    "max_cert_gap_rel": f"{max(costs):.1e}" if costs else "",
                }
                rows.append(row)
                print(row, flush=True)
    return rows


def strength(sizes, hmaxes, seeds, gh_limit):
    rows = []
    for n in sizes:
        for hmax in hmaxes:
            for seed in range(seeds):
                inst = paper_instance(n, seed, hmax)
                root = inst.root_index()
                mst, t_mst, _ = _timed(lambda inst=inst: max_spanning_tree_bound(inst))
                gh, t_gh = None, None
                if n <= gh_limit:
                    gh, t_gh, _ = _timed(lambda inst=inst: gomory_hu(inst).cost)
                aware, t_aw, _ = _timed(lambda inst=inst, r=root: budget_aware_bound(inst, r))
                gi = traffic(inst, inst.initial_parent(root))
                row = {
                    "n": n,
                    "hmax": hmax,
                    "seed": seed,
                    "initial": round(gi, 6),
                    "max_spanning_tree": round(mst, 6),
                    "gomory_hu": "" if gh is None else round(gh, 6),
                    "budget_aware": round(aware, 6),
                    "aware_over_gh": "" if gh is None else round(aware / gh, 4),
                    "cpu_s_mst": round(t_mst, 3),
                    "cpu_s_gh": "" if t_gh is None else round(t_gh, 3),
                    "cpu_s_aware": round(t_aw, 3),
                }
                rows.append(row)
                print(row, flush=True)
    return rows


def aware(sizes, hmaxes, reps):
    """Part 3: the budget-aware bound, the previous computation against the current one."""
    import milp_topo.core.bounds.budget_aware as lb
    from milp_topo.generators.patterns import TRAFFIC_KINDS, make_instance

    rows = []
    for n in sizes:
        for hmax in hmaxes:
            for kind in TRAFFIC_KINDS:
                inst = make_instance(kind, n, seed=0, hmax=hmax)
                root = inst.root_index()
                lb.forced_nonmoving(inst, root)  # cached per instance: outside both timings
                timings = {}
                values = {}
                for label in ("previous", "current", "current_scipy"):
                    walls, cpus = [], []
                    for _ in range(reps):
                        saved = lb.SATURATED_RTOL
                        try:
                            backend = "scipy" if label != "current" else "auto"
                            if label == "previous":
                                lb.SATURATED_RTOL = -1.0
                            (value, exact), cpu, wall = _timed(
                                functools.partial(lb.partial_budget_aware_bound, inst, root, backend=backend)
                            )
                        finally:
                            lb.SATURATED_RTOL = saved
                        assert exact
                        walls.append(wall)
                        cpus.append(cpu)
                    timings[label] = (statistics.median(walls), statistics.median(cpus))
                    values[label] = value
                row = {
                    "pattern": kind,
                    "n": n,
                    "hmax": hmax,
                    "movable": int((~lb.forced_nonmoving(inst, root)).sum()),
                    "previous_wall_s": round(timings["previous"][0], 2),
                    "current_wall_s": round(timings["current"][0], 2),
                    "wall_ratio": round(timings["previous"][0] / max(timings["current"][0], 1e-9), 1),
                    "current_scipy_wall_s": round(timings["current_scipy"][0], 2),
                    "previous_cpu_s": round(timings["previous"][1], 2),
                    "current_cpu_s": round(timings["current"][1], 2),
                    "value": f"{values['current']:.10g}",
                    "rel_diff": f"{abs(values['current'] - values['previous']) / values['previous']:.1e}",
                }
                rows.append(row)
                print(row, flush=True)
    return rows


def _table(rows) -> str:
    if not rows:
        return ""
    keys = list(rows[0])
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    out += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(out)


def _write(name, rows):
    if rows:
        with open(RESULTS / name, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=["speed", "strength", "both", "aware"], default="both")
    ap.add_argument("--aware-sizes", type=int, nargs="+", default=[200, 1000])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 200, 400, 1000])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--queries", type=int, default=15, help="cuts timed where a full dense tree is too slow")
    ap.add_argument("--full-limit", type=int, default=400, help="largest dense n timed in full")
    ap.add_argument("--strength-sizes", type=int, nargs="+", default=[200, 1000])
    ap.add_argument("--hmax", type=int, nargs="+", default=[1, 3, 10])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--gh-limit", type=int, default=400, help="largest n of part 2 that also computes Gomory-Hu")
    ap.add_argument("--name", default="strength", help="file stem of part 2's results")
    args = ap.parse_args(argv)
    RESULTS.mkdir(exist_ok=True)
    if args.part in ("speed", "both"):
        rows = speed(args.sizes, args.reps, args.queries, args.full_limit)
        _report("speed", rows, "Gomory-Hu tree: CPU seconds per back end (median)")
    if args.part in ("strength", "both"):
        rows = strength(args.strength_sizes, args.hmax, args.seeds, args.gh_limit)
        _report(args.name, rows, "Lower bounds on paper instances")
    if args.part == "aware":
        rows = aware(args.aware_sizes, args.hmax, args.reps)
        _report("aware", rows, "Budget-aware bound: every cut by scipy (previous) against the anytime one (current)")


def _report(part: str, rows, title: str) -> None:
    _write(f"bench_bounds_{part}.csv", rows)
    text = f"# bench_bounds.py --part {part}\n\n## {title}\n\n{_table(rows)}\n"
    print(text)
    (RESULTS / f"bench_bounds_{part}.md").write_text(text)


if __name__ == "__main__":
    main()
