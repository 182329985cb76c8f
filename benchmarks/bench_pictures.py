"""Time, memory and pixel size of every tree picture at n = 200 (issue 30 item 1).

``milp-topo plan INSTANCE TREE`` with ``--draw``, ``--frames``, ``--animate`` and
all three, each run in a fresh process (so the peak resident memory is that run's
alone), against the same command without pictures as the baseline of the session.
The tree is the greedy's (the pictures' cost does not depend on how the tree was
found; the greedy is quick).  Medians of ``--repeat`` runs, and their ratio to the
baseline's; the pictures' pixel sizes (the cap is 4000 px a side, 1600 for a GIF).
Writes ``benchmarks/results/bench_pictures.md``.

Examples
--------
::

    python benchmarks/bench_pictures.py                 # n = 200, h_max 10, 3 runs a cell (about 2 minutes)
    python benchmarks/bench_pictures.py --nodes 400 --repeat 1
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

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

# A child that runs the command and reports its own peak resident memory (KiB on Linux).
CHILD = (
    "import json, resource, sys, time\n"
    "from milp_topo.cli.main import main\n"
    "t = time.perf_counter(); code = main(sys.argv[1:]); seconds = time.perf_counter() - t\n"
    "sys.stderr.write(json.dumps({'code': code, 'seconds': seconds,"
    " 'peak_kib': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}) + '\\n')\n"
)

CELLS = {
    "baseline (no picture)": [],
    "--draw": ["--draw", "d.png"],
    "--frames": ["--frames", "f.png"],
    "--animate": ["--animate", "a.gif"],
    "all three": ["--draw", "d.png", "--frames", "f.png", "--animate", "a.gif"],
}


def run_cell(where: Path, instance: Path, tree: Path, flags: list[str]) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    done = subprocess.run(
        [sys.executable, "-c", CHILD, "plan", str(instance), str(tree), *flags],
        cwd=where,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stderr.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--nodes", type=int, default=200)
    parser.add_argument("--hmax", default="10")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    from PIL import Image

    from milp_topo import read_instance, solve
    from milp_topo.cli.main import main as cli

    with tempfile.TemporaryDirectory() as tmp:
        where = Path(tmp)
        instance = where / "instance.json"
        cli(["generate", "--traffic", "uniform", "--nodes", str(args.nodes), "--hmax", args.hmax, "-o", str(instance)])
        sol = solve(read_instance(instance), method="greedy")
        tree = where / "tree.json"
        tree.write_text(json.dumps(sol.to_dict()))
        rows = []
        base = None
        for name, flags in CELLS.items():
            runs = [run_cell(where, instance, tree, flags) for _ in range(args.repeat)]
            assert all(r["code"] == 0 for r in runs), runs
            seconds = statistics.median(r["seconds"] for r in runs)
            peak = statistics.median(r["peak_kib"] for r in runs) / 1024
            base = base or (seconds, peak)
            sizes = []
            for flag, out in zip(flags[::2], flags[1::2], strict=True):
                with Image.open(where / out) as im:
                    sizes.append(f"{flag} {im.size[0]} x {im.size[1]}")
            rows.append((name, seconds, seconds / base[0], peak, peak / base[1], ", ".join(sizes) or "-"))
            print(f"{name:<22} {seconds:6.2f} s ({seconds / base[0]:.2f}x)  {peak:7.0f} MiB  {', '.join(sizes)}")
    load = os.getloadavg()[0]
    lines = [
        "# Pictures at n = 200 (issue 30 item 1)",
        "",
        f"`python benchmarks/bench_pictures.py --nodes {args.nodes} --hmax {args.hmax} --repeat {args.repeat}`, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores, load {load:.1f} at the end. "
        f"`milp-topo plan` on a generated uniform instance (n = {args.nodes}, h_max {args.hmax}) with the greedy's "
        f"tree ({sol.total_hops} hops), each run in a fresh process; medians of {args.repeat} runs. Seconds are the "
        "command's own (from `main`'s start, after Python's start-up); memory is the process's peak resident set. "
        "Before this issue the same command with all three pictures took 230 s and 1.87 GB and wrote a "
        "47 050 x 5 730 px frames PNG.",
        "",
        "| pictures | seconds | x baseline | peak MiB | x baseline | pixels |",
        "| --- | ---: | ---: | ---: | ---: | --- |",
    ]
    lines += [f"| {n} | {s:.2f} | {r:.2f} | {p:.0f} | {q:.2f} | {z} |" for n, s, r, p, q, z in rows]
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "bench_pictures.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS / 'bench_pictures.md'}")


if __name__ == "__main__":
    main()
