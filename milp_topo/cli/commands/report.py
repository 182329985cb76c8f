"""Draw the figures and tables of `milp-topo experiment` results.

Writes into DIR, for whatever the results support: fig1_traffic (Fig. 1
analogue, n = 3..15), traffic_all_sizes (every size, e.g. the exact curve to
n = 30), fig2_roots (Fig. 2 analogue), gap_to_exact (each heuristic's mean and
worst gap to the exact optimum), solve_time (log axis), gap_to_bound (each
method's gap to the best proven bound, by traffic pattern, h_max and n), each as
PNG and SVG; summary.md (mean [95% interval] per cell); gap_to_bound.md; and
paper_comparison.md (the paper's values at 7 nodes beside ours) when exact
results at n = 7 exist.  The paper's figures use the uniform (paper's) traffic.
Several results files are read as one table; damaged lines are skipped and
repeated keys dropped but the first, each with a warning.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ...errors import OptionError
from ..outputs import Output, check_outputs, write_stdout

NAME = "report"
HELP = "figures (PNG, SVG) and Markdown tables from experiment results"


def configure(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("results", nargs="+", metavar="RESULTS", help="results files (.csv or .parquet)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--formats", default="png,svg", metavar="EXT,EXT", help="figure formats (default png,svg)")
    p.add_argument(
        "--command", metavar="TEXT", help="the commands that regenerate the results, quoted in paper_comparison.md"
    )
    p.add_argument(
        "--paper-comparison",
        metavar="FILE",
        help="where to write the paper comparison (default DIR/paper_comparison.md)",
    )


def run(args: argparse.Namespace) -> int:
    from ...experiments.report import write_report
    from ...experiments.results import warnings_to_stderr

    formats = [f.strip().lower() for f in args.formats.split(",") if f.strip()]
    bad = [f for f in formats if f not in ("png", "svg", "pdf")]
    if bad or not formats:
        raise OptionError("--formats", f"expected png, svg or pdf, got {args.formats!r}")
    _check_paths(args, formats)
    with warnings_to_stderr():
        paths = write_report(
            args.results, args.out, formats=formats, command=args.command, comparison_path=args.paper_comparison
        )
    write_stdout("".join(f"{path}\n" for path in paths))
    return 0


#: The files ``write_report`` may write into DIR (figures in every format asked for, and the tables).
FIGURES = ("fig1_traffic", "traffic_all_sizes", "gap_to_exact", "solve_time", "fig2_roots", "gap_to_bound")
TABLES = ("summary.md", "gap_to_bound.md", "paper_comparison.md")


def _check_paths(args: argparse.Namespace, formats: list[str]) -> None:
    """The one output check: DIR, the files it may get and ``--paper-comparison``, against the results read."""
    out = Path(args.out)
    outputs = [Output("--out", args.out, "dir")]
    outputs += [Output("--out", str(out / f"{name}.{ext}")) for name in FIGURES for ext in formats]
    outputs += [Output("--out", str(out / name)) for name in TABLES if name != "paper_comparison.md"]
    comparison = args.paper_comparison or str(out / "paper_comparison.md")
    outputs.append(Output("--paper-comparison" if args.paper_comparison else "--out", comparison))
    # A file whose folder does not exist yet (write_report creates it) can be no input.
    check_outputs([o for o in outputs if o.kind == "dir" or Path(o.path).parent.is_dir()], args.results)
