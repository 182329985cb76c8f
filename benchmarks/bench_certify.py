"""Benchmark ``milp-topo certify`` (the MILP alone against the native bnb): before and now, n = 20-200.

Each cell is one instance from ``milp-topo generate --traffic T --nodes N --hmax H
--seed S`` (written once by this tree's generator, so both columns read the same
file), certified by one CLI call in a fresh process with ``--time-limit L --json``:
once on a baseline revision ("before", unpacked by ``git archive`` into a
temporary folder) and once on this tree ("now"), in the same session.  Whole-command
wall time, the verdict, and each method's own time and proof are recorded.

Rows are kept in ``benchmarks/results/bench_certify.json`` (one per column, pattern,
n, h_max, seed), so the two columns may be run at different times of one session
(``--which before``, then ``--which now``); the table is written from what is there
to ``benchmarks/results/bench_certify.md``.

The issue's grid (the before column runs to its limits from n = 50 on)::

    nice -n 10 python benchmarks/bench_certify.py --baseline e6012b3 --which both

This session's cells (``benchmarks/results/bench_certify.md``; the grid of the session
before, with ``e6012b3`` as before, is kept as ``bench_certify_s3.md``)::

    nice -n 5 python benchmarks/bench_certify.py --baseline 316f7f4 --which both \
        --sizes 50 100 --patterns uniform hotspot --hmax 3 10 --time-limit 60

One cell::

    python benchmarks/bench_certify.py --sizes 100 --patterns hotspot --hmax 3 --which now --no-write
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
STORE = RESULTS / "bench_certify.json"  # --results STEM: RESULTS / STEM.json and STEM.md instead


def _run(tree: Path, args: list[str], kill_after: float) -> dict:
    """One CLI call in a fresh process on the code in ``tree``: wall seconds and the parsed JSON."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    load = os.getloadavg()[0]  # the 1-minute load average as the call starts (the machine is shared)
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        # cwd is the temporary folder: ``python -m`` puts the cwd first on sys.path, ahead of PYTHONPATH.
        proc = subprocess.Popen(
            [sys.executable, "-m", "milp_topo", *args], stdout=out, stderr=err, env=env, cwd=tempfile.gettempdir()
        )
        try:
            proc.wait(timeout=kill_after)
            killed = False
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            killed = True
        wall = time.perf_counter() - t0
        out.seek(0)
        text = out.read().decode()
        err.seek(0)
        errtext = err.read().decode()
    row: dict = {"wall": wall, "killed": killed, "load": load}
    if not killed:
        try:
            row["json"] = json.loads(text)
        except json.JSONDecodeError:
            row["error"] = ((errtext or text).strip().splitlines() or ["no output"])[-1]
    return row


def _summary(run: dict) -> dict:
    """What the table shows of one certify run."""
    out = {"wall": run["wall"], "killed": run["killed"], "load": run.get("load")}
    if "error" in run:
        out["error"] = run["error"]
    js = run.get("json")
    if js is None:
        return out
    out["verdict"] = js["verdict"]
    for name in ("milp", "bnb"):
        res = js["results"][name]
        own = (js.get("runs") or {}).get(name)
        out[name] = {
            "status": res["status"],
            "termination": res["termination"],
            "seconds": own["seconds"] if own else res.get("solve_seconds"),
            "own_proof": own["own_proof"] if own else res["termination"] == "proven",
            "own_gap": own.get("own_gap") if own else None,
            "objective": res.get("objective"),
        }
    return out


def _baseline_tree(rev: str, into: Path) -> Path:
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    return into


def _method_cell(m: dict | None) -> str:
    if not m:
        return "-"
    t = "-" if m["seconds"] is None else f"{m['seconds']:.1f} s"
    if m["own_proof"]:
        return f"proved, {t}"
    gap = m.get("own_gap")
    return f"{m['termination']}, {t}" + ("" if gap is None else f", own gap {100 * gap:.3g}%")


def _table(rows: dict, limit_of: dict) -> list[str]:
    lines = [
        "| pattern | n | h_max | limit s | before: wall s | verdict | milp | bnb "
        "| now: wall s | verdict | milp | bnb |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    keys = sorted({tuple(k.split("/")[1:]) for k in rows}, key=lambda k: (k[0], int(k[1]), int(k[2]), int(k[3])))
    for pattern, n, h, seed in keys:
        cells = []
        for which in ("before", "now"):
            r = rows.get(f"{which}/{pattern}/{n}/{h}/{seed}")
            if r is None:
                cells += ["-", "-", "-", "-"]
            elif r.get("killed"):
                cells += [f"> {r['wall']:.0f} (killed)", "-", "-", "-"]
            elif "error" in r:
                cells += [f"{r['wall']:.1f}", "error: " + r["error"][:60], "-", "-"]
            else:
                wall = f"{r['wall']:.1f}" + ("" if r.get("load") is None else f" (load {r['load']:.1f})")
                cells += [wall, r["verdict"], _method_cell(r.get("milp")), _method_cell(r.get("bnb"))]
        lim = limit_of.get(f"{pattern}/{n}/{h}/{seed}", "-")
        lines.append(f"| {pattern} | {n} | {h} | {lim} | " + " | ".join(cells) + " |")
    return lines


def _text(rows: dict, limits: dict, args: argparse.Namespace) -> str:
    lines = [
        "# `certify` before and now (`benchmarks/bench_certify.py`)",
        "",
        "One instance a cell (`milp-topo generate --traffic T --nodes N --hmax H --seed 0`), one",
        "`milp-topo certify FILE --time-limit L --json` in a fresh process per column, whole-command",
        f"wall seconds on the shared 2-core machine (the 1-minute load average as each call started in"
        f" brackets). before = `{args.baseline}`; now = this tree; the two columns of a cell run one"
        " after the other. A method's",
        "cell says whether its own search proved the optimum, its seconds, and when it did not, the gap",
        "to its own bound.",
        "",
        *_table(rows, limits),
        "",
    ]
    return "\n".join(lines)


def _write(stored: dict, rows: dict, limits: dict, columns: list, args: argparse.Namespace, final: bool = False):
    """Merge this run's rows into the store (another column may have written since) and write the table."""
    store, table = _paths(args)
    if store.exists():
        again = json.loads(store.read_text())
        mine = {k: v for k, v in rows.items() if k.split("/")[0] in {w for w, _ in columns}}
        again["rows"].update(mine)
        again["limits"].update(limits)
        again.setdefault("runs", [])
        stored, rows, limits = again, again["rows"], again["limits"]
    if final:
        stored["runs"].append(
            {"which": args.which, "time_limit": args.time_limit, "ended": time.strftime("%Y-%m-%d %H:%M")}
        )
    if not args.no_write:
        store.write_text(json.dumps(stored, indent=1, sort_keys=True))
        table.write_text(_text(rows, limits, args))
    return stored, rows, limits


def _paths(args: argparse.Namespace) -> tuple[Path, Path]:
    """The store and the table of this run (``--results STEM``)."""
    return RESULTS / f"{args.results}.json", RESULTS / f"{args.results}.md"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--patterns", nargs="+", default=["uniform", "hotspot"])
    p.add_argument("--sizes", nargs="+", type=int, default=[20, 40, 60, 100, 150, 200])
    p.add_argument("--hmax", nargs="+", type=int, default=[3, 10])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-limit", type=float, default=60.0, help="certify's --time-limit (whole command) per cell")
    p.add_argument("--which", choices=["before", "now", "both"], default="both")
    p.add_argument("--baseline", default="e6012b3", help="the revision 'before' runs (default: main before this work)")
    p.add_argument("--baseline-tree", type=Path, help="an unpacked copy of the baseline instead of git archive")
    p.add_argument("--no-write", action="store_true", help="print the table, keep the results files as they are")
    p.add_argument("--results", default="bench_certify", help="stem of the results files in benchmarks/results/")
    args = p.parse_args(argv)

    store, table = _paths(args)
    stored = json.loads(store.read_text()) if store.exists() else {"rows": {}, "limits": {}, "runs": []}
    rows, limits = stored["rows"], stored["limits"]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        columns = []
        if args.which in ("before", "both"):
            base = args.baseline_tree or _baseline_tree(args.baseline, work / "baseline")
            columns.append(("before", base))
        if args.which in ("now", "both"):
            columns.append(("now", ROOT))
        for pattern in args.patterns:
            for n in args.sizes:
                for h in args.hmax:
                    path = work / f"{pattern}_{n}_h{h}_s{args.seed}.json"
                    gen = ["generate", "--traffic", pattern, "--nodes", str(n), "--hmax", str(h)]
                    made = _run(ROOT, [*gen, "--seed", str(args.seed), "-o", str(path), "--force"], 120)
                    if not path.exists():
                        print(f"could not generate {path.name}: {made.get('error')}", file=sys.stderr)
                        continue
                    key = f"{pattern}/{n}/{h}/{args.seed}"
                    for which, tree in columns:
                        cmd = ["certify", str(path), "--time-limit", str(args.time_limit), "--json"]
                        run = _run(tree, cmd, args.time_limit + 120)
                        rows[f"{which}/{key}"] = _summary(run)
                        limits[key] = args.time_limit
                        r = rows[f"{which}/{key}"]
                        print(f"{which:6} {key:22} {r['wall']:7.1f} s  {r.get('verdict', r.get('error', 'killed'))}")
                        sys.stdout.flush()
                        if not args.no_write:  # after every cell: a stopped run keeps what it measured
                            _write(stored, rows, limits, columns, args)
    stored, rows, limits = _write(stored, rows, limits, columns, args, final=True)
    print(table.read_text() if not args.no_write else _text(rows, limits, args))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
