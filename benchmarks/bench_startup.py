"""Cold start-up of the command line: median wall time of fresh processes, and ratios.

Each command runs ``--repeat`` times in a new interpreter; the medians are shown
beside the same session's baseline (``python -c pass``), since the machine is
noisy.  Run from the repository root::

    python benchmarks/bench_startup.py --repeat 7
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

COMMANDS = {
    "python -c pass (baseline)": [sys.executable, "-c", "pass"],
    "import milp_topo; METHODS": [sys.executable, "-c", "import milp_topo; milp_topo.METHODS"],
    "milp-topo --version": [sys.executable, "-m", "milp_topo", "--version"],
    "milp-topo --help": [sys.executable, "-m", "milp_topo", "--help"],
    "milp-topo solve --help": [sys.executable, "-m", "milp_topo", "solve", "--help"],
    "solve paper example (milp)": [sys.executable, "-m", "milp_topo", "solve", "instances/paper_example.json"],
    "solve paper example (bnb)": [
        sys.executable,
        "-m",
        "milp_topo",
        "solve",
        "instances/paper_example.json",
        "--method",
        "bnb",
    ],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    medians = {}
    for name, cmd in COMMANDS.items():
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
        medians[name] = statistics.median(times)
    base = medians["python -c pass (baseline)"]
    print(f"| command | median (s), {args.repeat} runs | ratio to baseline |")
    print("| --- | --- | --- |")
    for name, m in medians.items():
        print(f"| {name} | {m:.3f} | {m / base:.1f} |")


if __name__ == "__main__":
    main()
