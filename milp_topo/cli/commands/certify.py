"""Certify an optimum: solve with the MILP and with the native branch-and-bound, compare.

Both trees are re-checked by the evaluator.  The verdict is `certified` (both
proved optimal, objectives equal within 1e-9 relative), `disagree` (the results
contradict each other: exit status 2, both trees are shown) or `unproven` (a
time limit stopped a method; both bounds are shown).  --time-limit bounds the
whole command; each method gets half of what is left after reading the input.
"""

from __future__ import annotations

import argparse

from ...core.contract.solution import Solution
from ...experiments.certify import Certificate, Verdict, certify
from ...present.tables import text_table
from ..progress_display import add_progress_options, showing_progress, verbose_options
from ._common import (
    add_instance_options,
    add_output_options,
    add_root_options,
    check_output,
    emit,
    format_solution,
    load_instance,
    time_left,
    time_limit_type,
)

NAME = "certify"
HELP = "check the MILP's optimum against the independent branch-and-bound"
EXIT_DISAGREE = 2


def configure(p: argparse.ArgumentParser) -> None:
    add_instance_options(p)
    add_root_options(p)
    p.add_argument(
        "--time-limit", type=time_limit_type, metavar="S", help="seconds for the whole command (half for each method)"
    )
    add_output_options(p)
    add_progress_options(p)


def run(args: argparse.Namespace) -> int:
    instance = load_instance(args)
    check_output(args)  # -o against the instance, its side files and the tree file, before any solve
    left = time_left(args)  # the limit bounds the whole command: half of what is left for each method
    milp_options = verbose_options(args, "milp", {})
    with showing_progress(args, label="certify", log=bool(milp_options.get("tee"))):
        limit = None if left is None else left / 2
        cert = certify(instance, root=args.root, seed=args.seed, time_limit=limit, milp_options=milp_options)
    emit(args, cert.to_dict(), format_certificate(cert))
    return EXIT_DISAGREE if cert.verdict == Verdict.DISAGREE else 0


def _tree_text(sol: Solution) -> str:
    parent = sol.evaluation.parent_ids()
    return ", ".join(f"{v}<-{p}" for v, p in parent.items() if p is not None)


def format_certificate(cert: Certificate) -> str:
    """The human report: the verdict, one row per method, and the trees when they disagree."""
    lines = [f"verdict: {cert.verdict}", f"  {cert.reason}", ""]
    header = ("method", "status", "objective", "lower bound", "gap", "time")
    body = [
        (
            name,
            str(sol.status),
            f"{sol.objective:.12g}",
            f"{sol.lower_bound:.12g}",
            f"{100 * sol.gap:.4f}%",
            f"{sol.solve_seconds:.3f} s",
        )
        for name, sol in cert.results.items()
    ]
    lines += text_table(header, body)
    if cert.verdict == Verdict.DISAGREE:
        for name, sol in cert.results.items():
            lines += [
                "",
                format_solution(sol, title=f"--- {name}: objective {sol.objective!r}"),
                f"tree (node<-parent): {_tree_text(sol)}",
            ]
    return "\n".join(lines)
