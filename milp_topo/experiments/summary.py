"""The Markdown summary of experiment results: traffic per cell, Fig. 2, gaps, times.

Cells are mean [95% t-interval over instances]; ``*k/N`` marks a cell in which
k of the N solves stopped at their time limit (the mean is over incumbents).
"""

from __future__ import annotations

import math

import pandas as pd

from ..core.contract.result import Termination
from ..present.tables import markdown_table
from .results import REFERENCE_METHODS
from .statistics import (
    GAP_DEFINITION,
    INSTANCE_KEY,
    best_of_k,
    cell_summary,
    exact_rows,
    gap_to_bound,
    gap_to_exact,
    hmax_text,
    load_results,
    method_order,
    traffic_frame,
    traffic_order,
)

__all__ = ["summary_markdown", "gap_to_bound_markdown"]


def format_cell(row: pd.Series, digits: int = 3) -> str:
    if math.isnan(row["mean"]):
        return ""
    text = f"{row['mean']:.{digits}f}"
    if not math.isnan(row["low"]):
        text += f" [{row['low']:.{digits}f}, {row['high']:.{digits}f}]"
    if row["unfinished"]:
        text += f" *{int(row['unfinished'])}/{int(row['count'])}"
    return text


def summary_markdown(results) -> str:
    """The Markdown summary: traffic per cell with 95% intervals, Fig. 2, gaps, times."""
    everything = load_results(results, traffic=None)
    df = everything[everything["traffic"] == "uniform"]
    out = ["# Experiment summary", ""]
    methods = method_order(everything["method"].unique())
    kinds = traffic_order(everything["traffic"].unique())
    out.append(
        f"{len(everything)} rows; methods: {', '.join(methods)}; traffic: {', '.join(kinds)}. "
        "The paper's tables (traffic, Fig. 2, gap to the exact optimum, time) use the paper's uniform "
        "traffic; the gap to the best proven bound covers every pattern. "
        "Cells: mean [95% t-interval over instances]; `*k/N`: k of the N solves stopped at their time "
        "limit (the mean is over incumbents). Traffic is with the flows normalised to total 1, so it "
        "is the flow-weighted mean path length. Every gap in this report is one definition: "
        f"{GAP_DEFINITION}, the reference being the exact optimum or the best proven bound."
    )
    tf = traffic_frame(df)
    if len(tf):
        cells = cell_summary(tf)
        order = method_order(cells["method"].unique())
        out += ["", "## Mean aggregate traffic (Fig. 1; each instance's own root)"]
        for h in sorted(cells["h_max"].unique()):
            sub = cells[cells["h_max"] == h]
            counts = sub.groupby("n")["count"].max()
            out += ["", f"### h_max = {hmax_text(h)}", ""]
            body = []
            for n in sorted(sub["n"].unique()):
                row = [str(n), str(int(counts[n]))]
                for m in order:
                    c = sub[(sub["n"] == n) & (sub["method"] == m)]
                    row.append(format_cell(c.iloc[0]) if len(c) else "")
                body.append(row)
            out += markdown_table(["n", "instances", *order], body)
    bk = best_of_k(df)
    if len(bk):
        out += ["", "## Best of k random roots (Fig. 2)"]
        for h in sorted(bk["h_max"].unique()):
            sub = bk[bk["h_max"] == h]
            order = method_order(sub["method"].unique())
            out += [
                "",
                f"### n = {int(sub['n'].iloc[0])}, h_max = {hmax_text(h)} ({sub['instance_seed'].nunique()} instances)",
                "",
            ]
            body = []
            for k in sorted(sub["k"].unique(), key=lambda k: (k == "best", int(k) if k != "best" else 0)):
                row = [k if k != "best" else "best root"]
                for m in order:
                    s = sub[(sub["k"] == k) & (sub["method"] == m)]
                    c = cell_summary(s, by=("method",))
                    row.append(format_cell(c.iloc[0]) if len(c) else "")
                body.append(row)
            out += markdown_table(["k", *order], body)
    gaps = gap_to_exact(pd.concat([tf, exact_rows(df, None)]).drop_duplicates())
    if len(gaps):
        out += [
            "",
            "## Gap to the exact optimum (mean / worst, %)",
            "",
            f"{GAP_DEFINITION}, the reference the optimum.",
            "",
        ]
        order = method_order(gaps["method"].unique())
        body = []
        for (h, n), g in gaps.groupby(["h_max", "n"]):
            row = [hmax_text(h), str(n)]
            for m in order:
                x = g[g["method"] == m]["gap"]
                row.append(f"{100 * x.mean():.2f} / {100 * x.max():.2f}" if len(x) else "")
            body.append(row)
        out += markdown_table(["h_max", "n", *order], body)
    times = df[(df["root_rule"] == "instance") & ~df["method"].isin(REFERENCE_METHODS)]
    if len(times):
        out += ["", "## Solve time (median / max seconds, all h_max pooled)", ""]
        order = method_order(times["method"].unique())
        body = []
        for n, g in times.groupby("n"):
            row = [str(n)]
            for m in order:
                x = g[g["method"] == m]
                limit = int((x["termination"] == Termination.TIME_LIMIT).sum())
                cell = f"{x['seconds'].median():.3g} / {x['seconds'].max():.3g}" if len(x) else ""
                row.append(cell + (f" *{limit}" if limit else ""))
            body.append(row)
        out += markdown_table(["n", *order], body)
    bound_table = gap_to_bound_markdown(everything)
    if bound_table:
        out += ["", bound_table.rstrip("\n")]
    return "\n".join(out) + "\n"


def gap_to_bound_markdown(results) -> str:
    """The table of :func:`gap_to_bound`: mean / worst gap (%) per traffic, ``h_max``, ``n`` and method.

    ``solved`` counts the instances some tree meets the best bound on (proven
    optimal); ``*k``: k of the method's solves stopped at their time limit.
    """
    gaps = gap_to_bound(results)
    if not len(gaps):
        return ""
    order = method_order(gaps["method"].unique())
    out = [
        "## Gap to the best proven bound (mean / worst, %)",
        "",
        "Per instance the best bound is the largest lower bound any method (or Gomory-Hu) proved on it; "
        f"{GAP_DEFINITION}, the reference the best bound. `solved`: instances on which some tree meets that bound "
        "(proven optimal). `*k`: k solves stopped at their time limit.",
        "",
    ]
    body = []
    kinds = traffic_order(gaps["traffic"].unique())
    for kind in kinds:
        for (h, n), g in gaps[gaps["traffic"] == kind].groupby(["h_max", "n"]):
            per_instance = g.drop_duplicates(INSTANCE_KEY)
            row = [kind, hmax_text(h), str(n), str(len(per_instance)), f"{int(per_instance['solved'].sum())}"]
            for m in order:
                x = g[g["method"] == m]
                if not len(x):
                    row.append("")
                    continue
                limit = int((x["termination"] == Termination.TIME_LIMIT).sum())
                cell = f"{100 * x['gap'].mean():.2f} / {100 * x['gap'].max():.2f}"
                row.append(cell + (f" *{limit}" if limit else ""))
            body.append(row)
    out += markdown_table(["traffic", "h_max", "n", "instances", "solved", *order], body)
    return "\n".join(out) + "\n"


def summary_cell(df: pd.DataFrame, method: str, h: float) -> pd.Series | None:
    sub = df[(df["method"] == method) & (df["h_max"] == h)]
    if not len(sub):
        return None
    return cell_summary(sub, by=("method",)).iloc[0]
