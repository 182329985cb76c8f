"""Benchmark of the team budget (issue 24 item 6): the default command before and now, and local's gap.

Every cell is one generated instance (``make_instance(traffic, n, seed, hmax)``, with
``"max_total_hops": H`` added to the file, or none for the cells marked ``-``), run as
``milp-topo solve FILE --time-limit T --json`` in a fresh process, once on a baseline
copy of the package ("before": an unpacked ``git archive`` of ``--baseline``) and once
on the working tree ("now"), alternately ``--repeats`` times so that the machine's
load hits both alike; then ``--method local`` (no time limit) on each.  A column shows
the median whole-command wall time and the median gap to the reported bound
(``proven`` when every run proved the tree optimal); ``ratio`` is before / now of the
median walls.  The cells without a team budget check that nothing else got slower.

Examples
--------
The issue's cells (team budget 20 at n = 200, h_max 10; uniform and hotspot; two seeds)::

    nice -n 5 python benchmarks/bench_team.py --baseline a9aed35 --repeats 3

A quick look, without the baseline::

    python benchmarks/bench_team.py --traffic uniform --seeds 0 --no-baseline --repeats 1

Every bound of the cascade on its own at the team cells (no solve)::

    python benchmarks/bench_team.py --traffic hotspot --seeds 0 1 --cascade
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_exact import _baseline_tree  # noqa: E402 (the same baseline copy)

from milp_topo.generators.patterns import make_instance  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"


def _run(tree: Path | None, args: list[str], *, kill_after: float | None = None) -> dict:
    """One CLI call in a fresh process on the code in ``tree``: wall, peak RSS (MB) and the parsed JSON.

    ``bench_exact._run``'s, but always reaped with ``os.wait4`` so that the peak memory is
    known (a timer kills the process past ``kill_after``).
    """
    env = dict(os.environ, PYTHONPATH=str(tree))
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        # cwd: a temporary folder, so that ``python -m`` does not put a checkout ahead of PYTHONPATH
        proc = subprocess.Popen(
            [sys.executable, "-m", "milp_topo", *args], stdout=out, stderr=err, env=env, cwd=tempfile.gettempdir()
        )
        timer = threading.Timer(kill_after, proc.kill) if kill_after is not None else None
        if timer is not None:
            timer.start()
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        killed = timer is not None and not timer.is_alive() and os.WIFSIGNALED(status)
        if timer is not None:
            timer.cancel()
        out.seek(0)
        text = out.read().decode()
    row: dict = {"wall": wall, "killed": killed, "peak_mb": usage.ru_maxrss / 1024}
    if not killed:
        try:
            row["json"] = json.loads(text)
        except json.JSONDecodeError:
            row["error"] = text.strip().splitlines()[-1:] or ["no output"]
    return row


def _gap(js: dict | None) -> float | None:
    if not js:
        return None
    if js.get("status") == "optimal":
        return 0.0
    return js.get("gap")


def _summary(runs: list[dict]) -> str:
    walls = [r["wall"] for r in runs]
    js = [r.get("json") for r in runs]
    proven = sum(bool(j) and j.get("status") == "optimal" for j in js)
    gaps = [g for g in (_gap(j) for j in js) if g is not None]
    what = "proven" if proven == len(runs) else (f"gap {100 * statistics.median(gaps):.3f}%" if gaps else "no answer")
    if 0 < proven < len(runs):
        what += f" ({proven}/{len(runs)} proven)"
    peak = f", {statistics.median(r['peak_mb'] for r in runs):.0f} MB"
    return f"{statistics.median(walls):.1f} s{peak}, {what}"


def _local(run: dict) -> str:
    js = run.get("json")
    if not js:
        return "no answer"
    return f"{100 * (js.get('gap') or 0.0):.2f}% ({run['wall']:.1f} s, traffic {js['objective']:.6g})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--traffic", nargs="+", default=["uniform", "hotspot"])
    ap.add_argument("--nodes", type=int, default=200)
    ap.add_argument("--hmax", type=int, default=10)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--team", type=int, default=20, help="the team budget (hops)")
    ap.add_argument("--no-team-cells", action="store_true", help="skip the cells without a team budget")
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", default="a9aed35", help="the revision of 'before'")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--out", default=str(RESULTS / "bench_team.md"))
    ap.add_argument("--cascade", action="store_true", help="print every stage of the bound table per cell, and stop")
    args = ap.parse_args(argv)
    if args.cascade:
        for kind in args.traffic:
            for seed in args.seeds:
                inst = make_instance(kind, args.nodes, seed=seed, hmax=args.hmax).with_limits(max_total_hops=args.team)
                print(f"{kind} seed {seed}: " + ", ".join(f"{k} {v:.4f} ({t:.2f} s)" for k, v, t in _cascade(inst)))
        return 0
    rows: list[str] = []
    raw: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        base = None if args.no_baseline else _baseline_tree(args.baseline, Path(tmp) / "base")
        for kind in args.traffic:
            for seed in args.seeds:
                for team in [args.team] + ([] if args.no_team_cells else [None]):
                    inst = make_instance(kind, args.nodes, seed=seed, hmax=args.hmax)
                    path = Path(tmp) / f"{kind}-{seed}-{team}.json"
                    _write(inst, path, team)
                    solve = ["solve", str(path), "--time-limit", str(args.time_limit), "--json", "-q"]
                    before, now = [], []
                    for _ in range(args.repeats):
                        if base is not None:
                            before.append(_run(base, solve, kill_after=args.time_limit + 60))
                        now.append(_run(ROOT, solve, kill_after=args.time_limit + 60))
                    local = ["solve", str(path), "--method", "local", "--json", "-q"]
                    lb = _run(base, local) if base is not None else None
                    ln = _run(ROOT, local)
                    walls = [statistics.median(r["wall"] for r in col) for col in (before, now) if col]
                    ratio = f"{walls[0] / walls[1]:.2f}" if before else "-"
                    cell = f"| {kind} | {seed} | {team if team is not None else '-'} | "
                    cell += f"{_summary(before) if before else '-'} | {_summary(now)} | {ratio} | "
                    cell += f"{_local(lb) if lb else '-'} | {_local(ln)} |"
                    rows.append(cell)
                    print(cell, flush=True)
                    raw.append(
                        {
                            "traffic": kind,
                            "seed": seed,
                            "team": team,
                            "before": [_slim(r) for r in before],
                            "now": [_slim(r) for r in now],
                            "local_before": _slim(lb) if lb else None,
                            "local_now": _slim(ln),
                        }
                    )
    head = [
        "# Team budget: the default command before and now",
        "",
        f"`python benchmarks/bench_team.py {' '.join(argv if argv is not None else sys.argv[1:])}`: "
        f"n = {args.nodes}, h ~ U{{0..{args.hmax}}}, team budget {args.team} hops (`-`: none), "
        f"`--time-limit {args.time_limit:g}`, {args.repeats} alternating runs per column, medians "
        "of the whole-command wall time (and of the peak memory); local: its gap to its own reported bound.",
        "",
        "| traffic | seed | team | before | now | ratio | local before | local now |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    Path(args.out).write_text("\n".join(head + rows) + "\n")
    Path(args.out).with_suffix(".json").write_text(json.dumps(raw, indent=1) + "\n")
    return 0


def _cascade(inst) -> list[tuple[str, float, float]]:
    """Every stage of ``BOUNDS`` at the instance's root, on its own: (source, value, seconds)."""
    from milp_topo.core.bounds.cascade import BOUNDS
    from milp_topo.core.contract.result import Deadline

    root = inst.root_index()
    out = []
    for stage in BOUNDS:
        t0 = time.perf_counter()
        value, _ = stage.compute(inst, root, Deadline.never())
        out.append((stage.source, float(value), time.perf_counter() - t0))
    return out


def _slim(run: dict) -> dict:
    js = run.get("json") or {}
    keys = ("status", "termination", "objective", "lower_bound", "gap", "bound_source", "total_seconds")
    return {
        "wall": run["wall"],
        "killed": run.get("killed", False),
        "peak_mb": run.get("peak_mb"),
        **{k: js.get(k) for k in keys},
        "stage_seconds": js.get("stage_seconds"),
    }


def _write(inst, path: Path, team: int | None) -> None:
    """The instance as a JSON file, with the team budget added."""
    data = inst.to_dict()
    if team is not None:
        data["max_total_hops"] = team
    path.write_text(json.dumps(data))


if __name__ == "__main__":
    raise SystemExit(main())
