"""Figures and tables from the results of :mod:`milp_topo.experiment`.

Every function takes the tidy frame of :func:`milp_topo.experiment.read_results`
(one row per instance, root and method) and derives what it shows from it; nothing
is stored twice.

- :func:`plot_traffic`: the Fig. 1 analogue (mean traffic vs ``n``, one panel per
  ``h_max``), and with all sizes the exact curve past the paper's range.
- :func:`plot_roots`: the Fig. 2 analogue (best of ``k`` random roots, and the
  best root).
- :func:`plot_gaps`: each heuristic's mean and worst gap to the exact optimum.
- :func:`plot_times`: solve time vs ``n`` per method, log axis.
- :func:`summary_markdown`, :func:`paper_comparison`: the tables, as Markdown.
- :func:`write_report`: all of it into a folder (PNG and SVG).

Means carry Student-t 95% intervals over instances (:func:`mean_ci`).  A cell in
which some solve stopped at its time limit is marked (hollow marker, ``*`` in the
tables): its mean is over incumbents, not optima.

References
----------
.. [1] Navaravong et al., section VI, Figs. 1 and 2.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import OptionError
from .results import KEY_COLUMNS, read_results
from .run import PSEUDO_METHODS

__all__ = [
    "EXACT_METHODS",
    "PAPER_VALUES",
    "mean_ci",
    "traffic_frame",
    "cell_summary",
    "best_of_k",
    "gap_to_exact",
    "gap_to_bound",
    "plot_traffic",
    "plot_gap_to_bound",
    "plot_roots",
    "plot_gaps",
    "plot_times",
    "summary_markdown",
    "gap_to_bound_markdown",
    "paper_comparison",
    "write_report",
]

# Methods that prove optimality (their proven rows are the optimum); the first
# one present is "the exact" curve.
EXACT_METHODS = ("milp", "bnb")
# Section VI of the paper: "for a network with seven nodes, if h_max = 1, the
# minimum aggregate traffic is approximately 2.  If h_max = 10, ... 1.6".
PAPER_VALUES = {"n": 7, "values": {1: 2.0, 10: 1.6}}

_STYLE = {
    "initial": {"color": "0.45", "marker": "s", "label": "initial tree"},
    "greedy": {"color": "tab:orange", "marker": "v", "label": "greedy (Alg. 5)"},
    "paper-bnb": {"color": "tab:green", "marker": "^", "label": "paper B&B (Alg. 2-4)"},
    "local": {"color": "tab:purple", "marker": "D", "label": "local search"},
    "bnb": {"color": "tab:red", "marker": "x", "label": "exact (native B&B)"},
    "milp": {"color": "tab:blue", "marker": "o", "label": "exact (MILP)"},
    "brute": {"color": "tab:brown", "marker": "*", "label": "exact (brute force)"},
    "gomory-hu": {"color": "black", "marker": "", "linestyle": "--", "label": "Gomory-Hu lower bound"},
}
_ORDER = ("initial", "greedy", "paper-bnb", "local", "milp", "bnb", "brute", "gomory-hu")


def _style(method: str) -> dict:
    return dict(_STYLE.get(method, {"marker": ".", "label": method}))


def _method_order(methods: Iterable[str]) -> list[str]:
    methods = list(dict.fromkeys(methods))
    known = [m for m in _ORDER if m in methods]
    return known + sorted(m for m in methods if m not in known)


def _hmax_text(h: float) -> str:
    return "unlimited" if math.isinf(h) else str(int(h))


def mean_ci(values: Sequence[float] | np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student-t confidence interval ``(mean, low, high)`` of a sample.

    A sample of one has an undefined interval (``nan`` bounds).

    Examples
    --------
    >>> m, lo, hi = mean_ci([1.0, 2.0, 3.0])
    >>> m, round(lo, 3), round(hi, 3)
    (2.0, -0.484, 4.484)
    """
    from scipy import stats

    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    mean = float(x.mean())
    if x.size == 1:
        return (mean, math.nan, math.nan)
    half = float(stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return (mean, mean - half, mean + half)


def _load(
    results: pd.DataFrame | str | Path | Iterable[str | Path], *, traffic: str | None = "uniform"
) -> pd.DataFrame:
    """The results as a frame; by default only the paper's traffic (the paper's figures are about it)."""
    df = results if isinstance(results, pd.DataFrame) else read_results(results)
    if "traffic" not in df.columns:  # a frame of rows made before traffic patterns existed
        df = df.assign(traffic="uniform")
    return df if traffic is None else df[df["traffic"] == traffic]


def traffic_frame(results, *, budget_model: str = "uniform") -> pd.DataFrame:
    """The Fig. 1 rows: each instance's own root, the paper's budgets.

    When both exact methods are present the native branch-and-bound is left out
    here (its proven optima are the MILP's); :func:`plot_times` still shows it.
    """
    df = _load(results)
    df = df[(df["root_rule"] == "instance") & (df["budget_model"] == budget_model)]
    if "milp" in set(df["method"]):
        df = df[df["method"] != "bnb"]
    return df


def cell_summary(
    frame: pd.DataFrame, *, value: str = "objective", by: Sequence[str] = ("h_max", "n", "method")
) -> pd.DataFrame:
    """Per cell: ``count``, ``mean``, ``low``, ``high`` (95% t-interval), ``worst``
    (max), ``median`` and ``unfinished`` (solves stopped by their time limit)."""
    rows = []
    for key, g in frame.groupby(list(by), sort=True):
        mean, lo, hi = mean_ci(g[value].to_numpy())
        rows.append(
            dict(zip(by, key if isinstance(key, tuple) else (key,), strict=True))
            | {
                "count": len(g),
                "mean": mean,
                "low": lo,
                "high": hi,
                "worst": float(g[value].max()),
                "median": float(g[value].median()),
                "unfinished": int((g["termination"] == "time_limit").sum()),
            }
        )
    return pd.DataFrame(rows, columns=[*by, "count", "mean", "low", "high", "worst", "median", "unfinished"])


def best_of_k(results) -> pd.DataFrame:
    """Fig. 2's values per instance: the best objective over the first ``k`` random roots.

    Returns one row per (``n``, ``h_max``, ``instance_seed``, ``method``, ``k``)
    with ``k = 1..K`` and ``k = "best"`` (every root), and ``objective`` and
    ``status`` (``time_limit`` if a solve among those roots stopped early).
    Uses the rows of ``root_rule == "all"`` (``milp-topo experiment fig2``):
    a root is among the first ``k`` draws iff its first draw ``draw <= k``.
    """
    df = _load(results)
    df = df[(df["root_rule"] == "all") & (df["budget_model"] == "uniform")]
    out = []
    for (n, h, seed, method), g in df.groupby(["n", "h_max", "instance_seed", "method"], sort=True):
        drawn = g[g["draw"].notna()]
        for k in range(1, int(g["roots"].max()) + 1):
            sub = drawn[drawn["draw"] <= k]
            out.append(
                {
                    "n": n,
                    "h_max": h,
                    "instance_seed": seed,
                    "method": method,
                    "k": str(k),
                    "objective": float(sub["objective"].min()),
                    "termination": "time_limit" if (sub["termination"] == "time_limit").any() else "done",
                }
            )
        out.append(
            {
                "n": n,
                "h_max": h,
                "instance_seed": seed,
                "method": method,
                "k": "best",
                "objective": float(g["objective"].min()),
                "termination": "time_limit" if (g["termination"] == "time_limit").any() else "done",
            }
        )
    return pd.DataFrame(out, columns=["n", "h_max", "instance_seed", "method", "k", "objective", "termination"])


def gap_to_exact(results, *, exact: str | None = None) -> pd.DataFrame:
    """Every non-exact method's relative gap to the proven optimum, per row.

    ``gap = (objective - optimum) / optimum`` against the same instance, root and
    budgets solved by ``exact`` (default: the first of :data:`EXACT_METHODS`
    present), using only its rows with status ``optimal``.
    """
    df = _load(results)
    df = df[df["budget_model"] == "uniform"]
    present = set(df["method"])
    exact = exact or next((m for m in EXACT_METHODS if m in present), None)
    if exact is None:
        return pd.DataFrame(columns=["n", "h_max", "instance_seed", "root", "method", "gap"])
    keys = ["n", "h_max", "budget_model", "instance_seed", "root_rule", "root"]
    opt = df[(df["method"] == exact) & (df["status"] == "optimal")][[*keys, "objective"]]
    opt = opt.rename(columns={"objective": "optimum"})
    others = df[~df["method"].isin([*EXACT_METHODS, *PSEUDO_METHODS])]
    merged = others.merge(opt, on=keys, how="inner")
    merged["gap"] = (merged["objective"] - merged["optimum"]) / merged["optimum"]
    return merged[[*keys, "method", "objective", "optimum", "gap"]]


def gap_to_bound(results, *, root_rule: str = "instance", budget_model: str = "uniform") -> pd.DataFrame:
    """Every tree's relative gap to the best proven bound of its instance, per row.

    The best bound of an instance (one key of :data:`KEY_COLUMNS` but the
    method: traffic, size, budgets, seed and root) is the largest
    ``lower_bound`` of any row on it, every method and the ``gomory-hu`` row
    included: each is a valid bound, so their maximum is too.  ``gap =
    (objective - best_bound) / objective``, the definition of the rows' own
    ``gap`` column; it is 0 for a proven optimum.  ``bound_by`` is the method
    whose bound is the best and ``solved`` whether some tree meets it (the
    instance is solved to proven optimality).  Rows without a tree, the
    pseudo-methods and instances proven to have no tree are left out.  Every
    traffic pattern is included; by default only each instance's own root
    (Fig. 1's rows, not Fig. 2's every root) and the generators' budgets.
    """
    df = _load(results, traffic=None)
    df = df[(df["root_rule"] == root_rule) & (df["budget_model"] == budget_model)]
    cols = [*_INSTANCE_KEY, "method", "objective", "best_bound", "bound_by", "solved", "termination", "gap"]
    if not len(df):
        return pd.DataFrame(columns=cols)
    bounds = df[np.isfinite(df["lower_bound"])].sort_values("lower_bound", ascending=False, kind="stable")
    best = bounds.drop_duplicates(_INSTANCE_KEY)[[*_INSTANCE_KEY, "lower_bound", "method"]]
    best = best.rename(columns={"lower_bound": "best_bound", "method": "bound_by"})
    trees = df[~df["method"].isin(PSEUDO_METHODS) & np.isfinite(df["objective"])]
    merged = trees.merge(best, on=_INSTANCE_KEY, how="inner")
    top = merged.groupby(_INSTANCE_KEY, dropna=False)["objective"].transform("min")
    merged["solved"] = top <= merged["best_bound"] * (1 + _SOLVED_RTOL)
    objective = merged["objective"].to_numpy(dtype=float)
    bound = merged["best_bound"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        gap = np.where(objective == 0, 0.0, (objective - bound) / np.abs(objective))
    merged["gap"] = gap
    return merged[cols].reset_index(drop=True)


# The instance of a row: its key without the method.
_INSTANCE_KEY = [c for c in KEY_COLUMNS if c != "method"]
# A tree within this relative distance of the best bound counts as solving the instance
# (the solution layer's own tolerance for "a bound meets the cost").
_SOLVED_RTOL = 1e-9


# ------------------------------------------------------------------- figures
def _figure(panels: int, *, width: float = 4.2, height: float = 3.4) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=(width * max(panels, 1), height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, max(panels, 1), squeeze=False, sharey=True)[0]
    return fig, list(axes)


def _line(ax: Axes, cells: pd.DataFrame, method: str, x: str, *, band: bool = True) -> None:
    style = _style(method)
    label = style.pop("label")
    cells = cells.sort_values(x)
    done = cells["unfinished"] == 0
    color = style.get("color")
    ls = style.pop("linestyle", "-")
    marker = style.pop("marker")
    (line,) = ax.plot(cells[x], cells["mean"], linestyle=ls, marker="", color=color, label=label, lw=1.5)
    color = line.get_color()
    if marker:
        ax.plot(cells.loc[done, x], cells.loc[done, "mean"], linestyle="", marker=marker, color=color, ms=4)
        ax.plot(
            cells.loc[~done, x],
            cells.loc[~done, "mean"],
            linestyle="",
            marker=marker,
            ms=6,
            markerfacecolor="none",
            markeredgecolor=color,
        )
    if band and cells["low"].notna().any():
        ax.fill_between(cells[x], cells["low"], cells["high"], color=color, alpha=0.15, lw=0)


def plot_traffic(
    results, *, sizes: Iterable[int] | None = None, methods: Iterable[str] | None = None, title: str | None = None
) -> Figure:
    """Mean aggregate traffic vs ``n`` per method, one panel per ``h_max`` (Fig. 1).

    Bands are 95% intervals over instances; a hollow marker means some solves of
    that cell stopped at their time limit (mean of incumbents).
    """
    df = traffic_frame(results)
    if sizes is not None:
        df = df[df["n"].isin(list(sizes))]
    if methods is not None:
        df = df[df["method"].isin(list(methods))]
    cells = cell_summary(df)
    caps = sorted(cells["h_max"].unique())
    fig, axes = _figure(len(caps))
    for ax, h in zip(axes, caps, strict=False):
        sub = cells[cells["h_max"] == h]
        for m in _method_order(sub["method"]):
            _line(ax, sub[sub["method"] == m], m, "n")
        ax.set_title(f"$h_{{max}}$ = {_hmax_text(h)}")
        ax.set_xlabel("nodes $n$")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean aggregate traffic")
    if caps:
        axes[-1].legend(fontsize=7, loc="upper left")
    if title:
        fig.suptitle(title)
    return fig


def plot_roots(results, *, methods: Iterable[str] | None = None) -> Figure:
    """Best of ``k`` random roots, ``k = 1..K``, and the best root, per ``h_max`` (Fig. 2)."""
    df = _load(results)
    bk = best_of_k(df)
    if methods is not None:
        bk = bk[bk["method"].isin(list(methods))]
    if "milp" in set(bk["method"]):
        bk = bk[bk["method"] != "bnb"]
    caps = sorted(bk["h_max"].unique())
    fig, axes = _figure(len(caps))
    ks = sorted({k for k in bk["k"] if k != "best"}, key=int)
    xpos = {k: i + 1 for i, k in enumerate(ks)} | {"best": len(ks) + 1.5}
    for ax, h in zip(axes, caps, strict=False):
        sub = bk[bk["h_max"] == h].copy()
        sub["x"] = sub["k"].map(xpos)
        sub["unfinished"] = (sub["termination"] == "time_limit").astype(int)
        solvers = [m for m in _method_order(sub["method"]) if m not in PSEUDO_METHODS]
        for m in _method_order(sub["method"]):
            s = sub[sub["method"] == m]
            cells = cell_summary(s.assign(termination=np.where(s["unfinished"] > 0, "time_limit", "done")), by=("x",))
            style = _style(m)
            if m in PSEUDO_METHODS:
                # root-independent: one level for every k
                ax.axhline(
                    cells["mean"].iloc[0],
                    color=style.get("color", "k"),
                    linestyle=style.get("linestyle", ":"),
                    lw=1,
                    label=style["label"],
                )
                continue
            _line(ax, cells[cells["x"] <= len(ks)], m, "x")
            best = cells[cells["x"] == xpos["best"]]
            # side by side, so that the intervals do not hide each other
            shift = 0.12 * (solvers.index(m) - (len(solvers) - 1) / 2)
            ax.errorbar(
                best["x"] + shift,
                best["mean"],
                yerr=[best["mean"] - best["low"], best["high"] - best["mean"]],
                fmt=style.get("marker") or "o",
                color=style.get("color"),
                ms=5,
                capsize=3,
            )
        ax.set_xticks([xpos[k] for k in [*ks, "best"]], [*ks, "best\nroot"])
        ax.set_title(f"n = {int(sub['n'].iloc[0])}, $h_{{max}}$ = {_hmax_text(h)}")
        ax.set_xlabel("random roots considered $k$")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean of best aggregate traffic")
    if caps:
        axes[-1].legend(fontsize=7)
    return fig


def plot_gaps(results, *, exact: str | None = None) -> Figure:
    """Each heuristic's mean (solid) and worst (dotted) gap to the exact optimum vs ``n``."""
    gaps = gap_to_exact(
        traffic_frame(results).pipe(lambda d: pd.concat([d, _exact_rows(results, exact)])).drop_duplicates(),
        exact=exact,
    )
    caps = sorted(gaps["h_max"].unique())
    fig, axes = _figure(len(caps))
    for ax, h in zip(axes, caps, strict=False):
        sub = gaps[gaps["h_max"] == h]
        for m in _method_order(sub["method"]):
            g = sub[sub["method"] == m].groupby("n")["gap"].agg(["mean", "max"]).reset_index()
            style = _style(m)
            ax.plot(
                g["n"],
                100 * g["mean"],
                marker=style.get("marker"),
                color=style.get("color"),
                label=f"{style['label']}: mean",
                ms=4,
            )
            ax.plot(g["n"], 100 * g["max"], linestyle=":", color=style.get("color"), label=f"{style['label']}: worst")
        ax.set_title(f"$h_{{max}}$ = {_hmax_text(h)}")
        ax.set_xlabel("nodes $n$")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("gap to the exact optimum (%)")
    if caps:
        axes[-1].legend(fontsize=7)
    return fig


def _exact_rows(results, exact: str | None) -> pd.DataFrame:
    df = _load(results)
    return df[(df["root_rule"] == "instance") & df["method"].isin([exact] if exact else list(EXACT_METHODS))]


def plot_times(results) -> Figure:
    """Median solve time vs ``n`` per method, log axis; the band spans the 10% to 90%
    quantiles and ``|`` marks each solve stopped by its time limit."""
    df = _load(results)
    df = df[(df["root_rule"] == "instance") & ~df["method"].isin(PSEUDO_METHODS)]
    caps = sorted(df["h_max"].unique())
    fig, axes = _figure(len(caps))
    for ax, h in zip(axes, caps, strict=False):
        sub = df[df["h_max"] == h]
        for m in _method_order(sub["method"]):
            sec = sub[sub["method"] == m].groupby("n")["seconds"]
            g = pd.DataFrame({"median": sec.median(), "p10": sec.quantile(0.1), "p90": sec.quantile(0.9)}).reset_index()
            style = _style(m)
            (line,) = ax.plot(
                g["n"], g["median"], marker=style.get("marker"), color=style.get("color"), label=style["label"], ms=4
            )
            ax.fill_between(g["n"], g["p10"].clip(lower=1e-5), g["p90"], color=line.get_color(), alpha=0.12, lw=0)
            limits = sub[(sub["method"] == m) & (sub["termination"] == "time_limit")]
            if len(limits):
                ax.plot(limits["n"], limits["seconds"], linestyle="", marker="|", color=line.get_color(), ms=8)
        ax.set_yscale("log")
        ax.set_title(f"$h_{{max}}$ = {_hmax_text(h)}")
        ax.set_xlabel("nodes $n$")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("solve time (s): median, 10-90% band")
    if caps:
        axes[-1].legend(fontsize=7)
    return fig


def _traffic_order(kinds: Iterable[str]) -> list[str]:
    """Traffic patterns, the paper's first, then the generators' order."""
    from .run import traffic_kinds

    kinds = list(dict.fromkeys(kinds))
    known = [k for k in traffic_kinds() if k in kinds]
    return known + sorted(k for k in kinds if k not in known)


def plot_gap_to_bound(results, *, methods: Iterable[str] | None = None) -> Figure:
    """Each method's mean (solid) and worst (dotted) gap to the best proven bound vs ``n``.

    One panel per traffic pattern (columns) and ``h_max`` (rows); see
    :func:`gap_to_bound`.  A hollow marker means some solves of that cell
    stopped at their time limit.
    """
    gaps = gap_to_bound(results)
    if methods is not None:
        gaps = gaps[gaps["method"].isin(list(methods))]
    kinds = _traffic_order(gaps["traffic"].unique())
    caps = sorted(gaps["h_max"].unique())
    rows, cols = max(len(caps), 1), max(len(kinds), 1)
    fig = Figure(figsize=(3.6 * cols, 2.9 * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey="row")
    wide = len(gaps) and gaps["n"].max() > 20 * max(gaps["n"].min(), 1)
    for i, h in enumerate(caps):
        for j, kind in enumerate(kinds):
            ax = axes[i][j]
            sub = gaps[(gaps["h_max"] == h) & (gaps["traffic"] == kind)]
            for m in _method_order(sub["method"]):
                g = sub[sub["method"] == m]
                cells = g.groupby("n").agg(
                    mean=("gap", "mean"),
                    worst=("gap", "max"),
                    stopped=("termination", lambda t: (t == "time_limit").any()),
                )
                cells = cells.reset_index()
                style = _style(m)
                color = style.get("color")
                (line,) = ax.plot(cells["n"], 100 * cells["mean"], color=color, label=style["label"], lw=1.5)
                color = line.get_color()
                ax.plot(cells["n"], 100 * cells["worst"], linestyle=":", color=color, lw=1)
                marker = style.get("marker") or "o"
                done, stopped = cells[~cells["stopped"]], cells[cells["stopped"]]
                ax.plot(done["n"], 100 * done["mean"], linestyle="", marker=marker, color=color, ms=4)
                ax.plot(
                    stopped["n"],
                    100 * stopped["mean"],
                    linestyle="",
                    marker=marker,
                    ms=6,
                    markerfacecolor="none",
                    markeredgecolor=color,
                )
            ax.set_title(f"{kind}, $h_{{max}}$ = {_hmax_text(h)}", fontsize=9)
            if wide:
                ax.set_xscale("log")
            ax.grid(alpha=0.3)
            if i == rows - 1:
                ax.set_xlabel("nodes $n$")
            if j == 0:
                ax.set_ylabel("gap to best bound (%)")
    if len(gaps):
        axes[0][-1].legend(fontsize=7, title="mean (solid), worst (dotted)", title_fontsize=7)
    return fig


# -------------------------------------------------------------------- tables
def _fmt_cell(row: pd.Series, digits: int = 3) -> str:
    if math.isnan(row["mean"]):
        return ""
    text = f"{row['mean']:.{digits}f}"
    if not math.isnan(row["low"]):
        text += f" [{row['low']:.{digits}f}, {row['high']:.{digits}f}]"
    if row["unfinished"]:
        text += f" *{int(row['unfinished'])}/{int(row['count'])}"
    return text


def _markdown_table(header: Sequence[str], body: Iterable[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(map(str, r)) + " |" for r in body]
    return lines


def summary_markdown(results) -> str:
    """The Markdown summary: traffic per cell with 95% intervals, Fig. 2, gaps, times."""
    everything = _load(results, traffic=None)
    df = everything[everything["traffic"] == "uniform"]
    out = ["# Experiment summary", ""]
    methods = _method_order(everything["method"].unique())
    kinds = _traffic_order(everything["traffic"].unique())
    out.append(
        f"{len(everything)} rows; methods: {', '.join(methods)}; traffic: {', '.join(kinds)}. "
        "The paper's tables (traffic, Fig. 2, gap to the exact optimum, time) use the paper's uniform "
        "traffic; the gap to the best proven bound covers every pattern. "
        "Cells: mean [95% t-interval over instances]; `*k/N`: k of the N solves stopped at their time "
        "limit (the mean is over incumbents). Traffic is with the flows normalised to total 1, so it "
        "is the flow-weighted mean path length."
    )
    tf = traffic_frame(df)
    if len(tf):
        cells = cell_summary(tf)
        order = _method_order(cells["method"].unique())
        out += ["", "## Mean aggregate traffic (Fig. 1; each instance's own root)"]
        for h in sorted(cells["h_max"].unique()):
            sub = cells[cells["h_max"] == h]
            counts = sub.groupby("n")["count"].max()
            out += ["", f"### h_max = {_hmax_text(h)}", ""]
            body = []
            for n in sorted(sub["n"].unique()):
                row = [str(n), str(int(counts[n]))]
                for m in order:
                    c = sub[(sub["n"] == n) & (sub["method"] == m)]
                    row.append(_fmt_cell(c.iloc[0]) if len(c) else "")
                body.append(row)
            out += _markdown_table(["n", "instances", *order], body)
    bk = best_of_k(df)
    if len(bk):
        out += ["", "## Best of k random roots (Fig. 2)"]
        for h in sorted(bk["h_max"].unique()):
            sub = bk[bk["h_max"] == h]
            order = _method_order(sub["method"].unique())
            out += [
                "",
                f"### n = {int(sub['n'].iloc[0])}, h_max = {_hmax_text(h)} "
                f"({sub['instance_seed'].nunique()} instances)",
                "",
            ]
            body = []
            for k in sorted(sub["k"].unique(), key=lambda k: (k == "best", int(k) if k != "best" else 0)):
                row = [k if k != "best" else "best root"]
                for m in order:
                    s = sub[(sub["k"] == k) & (sub["method"] == m)]
                    c = cell_summary(s, by=("method",))
                    row.append(_fmt_cell(c.iloc[0]) if len(c) else "")
                body.append(row)
            out += _markdown_table(["k", *order], body)
    gaps = gap_to_exact(pd.concat([tf, _exact_rows(df, None)]).drop_duplicates())
    if len(gaps):
        out += ["", "## Gap to the exact optimum (mean / worst, %)", ""]
        order = _method_order(gaps["method"].unique())
        body = []
        for (h, n), g in gaps.groupby(["h_max", "n"]):
            row = [_hmax_text(h), str(n)]
            for m in order:
                x = g[g["method"] == m]["gap"]
                row.append(f"{100 * x.mean():.2f} / {100 * x.max():.2f}" if len(x) else "")
            body.append(row)
        out += _markdown_table(["h_max", "n", *order], body)
    times = df[(df["root_rule"] == "instance") & ~df["method"].isin(PSEUDO_METHODS)]
    if len(times):
        out += ["", "## Solve time (median / max seconds, all h_max pooled)", ""]
        order = _method_order(times["method"].unique())
        body = []
        for n, g in times.groupby("n"):
            row = [str(n)]
            for m in order:
                x = g[g["method"] == m]
                limit = int((x["termination"] == "time_limit").sum())
                cell = f"{x['seconds'].median():.3g} / {x['seconds'].max():.3g}" if len(x) else ""
                row.append(cell + (f" *{limit}" if limit else ""))
            body.append(row)
        out += _markdown_table(["n", *order], body)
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
    order = _method_order(gaps["method"].unique())
    out = [
        "## Gap to the best proven bound (mean / worst, %)",
        "",
        "Per instance the best bound is the largest lower bound any method (or Gomory-Hu) proved on it; "
        "gap = (objective - best bound) / objective. `solved`: instances on which some tree meets that bound "
        "(proven optimal). `*k`: k solves stopped at their time limit.",
        "",
    ]
    body = []
    kinds = _traffic_order(gaps["traffic"].unique())
    for kind in kinds:
        for (h, n), g in gaps[gaps["traffic"] == kind].groupby(["h_max", "n"]):
            per_instance = g.drop_duplicates(_INSTANCE_KEY)
            row = [kind, _hmax_text(h), str(n), str(len(per_instance)), f"{int(per_instance['solved'].sum())}"]
            for m in order:
                x = g[g["method"] == m]
                if not len(x):
                    row.append("")
                    continue
                limit = int((x["termination"] == "time_limit").sum())
                cell = f"{100 * x['gap'].mean():.2f} / {100 * x['gap'].max():.2f}"
                row.append(cell + (f" *{limit}" if limit else ""))
            body.append(row)
    out += _markdown_table(["traffic", "h_max", "n", "instances", "solved", *order], body)
    return "\n".join(out) + "\n"


def _cell(df: pd.DataFrame, method: str, h: float) -> pd.Series | None:
    sub = df[(df["method"] == method) & (df["h_max"] == h)]
    if not len(sub):
        return None
    return cell_summary(sub, by=("method",)).iloc[0]


def paper_comparison(results, *, command: str | None = None) -> str:
    """The README table: the paper's stated values at 7 nodes beside ours, and why they differ."""
    df = _load(results)
    n = PAPER_VALUES["n"]
    base = df[(df["n"] == n) & (df["root_rule"] == "instance")]
    uni = base[base["budget_model"] == "uniform"]
    whatif = base[base["budget_model"] == "max"]
    exact = next((m for m in EXACT_METHODS if m in set(uni["method"])), None)
    if exact is None:
        raise ValueError(f"no exact results at n = {n} (run `milp-topo experiment fig1`)")
    caps = sorted(uni["h_max"].unique())
    count = int(uni[uni["method"] == exact].groupby("h_max").size().min())
    header = ["h_max", "paper (Fig. 1, text)", f"exact optimum ({exact})", "initial tree", "Gomory-Hu bound"]
    extra = [m for m in ("greedy", "paper-bnb") if m in set(uni["method"])]
    header += [{"greedy": "greedy", "paper-bnb": "paper B&B"}[m] for m in extra]
    if len(whatif):
        header.append("exact, every h(v) = h_max (what-if)")
    body = []
    ex = {}
    for h in caps:
        paper = PAPER_VALUES["values"].get(int(h)) if not math.isinf(h) else None
        ex[h] = _cell(uni, exact, h)
        row = [
            _hmax_text(h),
            f"about {paper:g}" if paper is not None else "not stated",
            _fmt_cell(ex[h]),
            _fmt_cell(_cell(uni, "initial", h)) if _cell(uni, "initial", h) is not None else "",
            _fmt_cell(_cell(uni, "gomory-hu", h)) if _cell(uni, "gomory-hu", h) is not None else "",
        ]
        for m in extra:
            c = _cell(uni, m, h)
            row.append(_fmt_cell(c) if c is not None else "")
        if len(whatif):
            c = _cell(whatif, exact, h)
            row.append(_fmt_cell(c) if c is not None else "")
        body.append(row)
    gh = _cell(uni, "gomory-hu", caps[0]) if "gomory-hu" in set(uni["method"]) else None
    lines = [f"## Our exact results beside the paper's (n = {n}, {count} instances per cell)", ""]
    lines += _markdown_table(header, body)
    lines += [
        "",
        "Mean aggregate traffic [95% t-interval over instances]; flows are normalised to a total of 1 "
        "(the paper's 1 Mbps), budgets h(v) ~ U{0..h_max}, uniform random labelled tree and root "
        "(`PROBLEM.md` section 8). Every exact value is a proven optimum checked by the evaluator; "
        "paper B&B is the paper's Algorithms 2-4 with its bound as written"
        + ("; the last column is a what-if, not the paper's set-up." if len(whatif) else "."),
    ]
    if command:
        lines += ["", "Regenerate:", "", "```sh", command.strip(), "```"]
    lines += ["", "### Where ours differs, and why", ""]
    lines += _explain(uni, whatif, exact, ex, gh, n)
    return "\n".join(lines) + "\n"


def _explain(uni: pd.DataFrame, whatif: pd.DataFrame, exact: str, ex: dict, gh: pd.Series | None, n: int) -> list[str]:
    pairs = n * (n - 1) // 2
    star = (n - 1) ** 2 / pairs  # a star's mean distance over all pairs (the least of any tree)
    floor = _adjacency_floor(uni, n)
    out = [
        f"- **What values are possible.** With the flows summing to 1, the traffic is the flow-weighted mean "
        f"path length, so it lies in [1, {n - 1}] at n = {n}. A tree makes only {n - 1} of the {pairs} node "
        f"pairs adjacent and every other pair is at least 2 hops apart, so `T >= 2 - s`, where `s` is the "
        f"flow share of the {n - 1} adjacent pairs, at most the share of the {n - 1} largest pair flows. "
        f"With equal flows the best tree is the star, {star:.3f}."
        + (
            f" On our instances `2 - (share of the {n - 1} largest pair flows)` averages {floor:.3f}, a floor "
            "that no tree reaches below."
            if floor is not None
            else ""
        ),
    ]
    if gh is not None:
        out.append(
            f"- **The floor at n = {n}.** Our Gomory-Hu (unconstrained) mean is {gh['mean']:.3f} "
            f"[{gh['low']:.3f}, {gh['high']:.3f}]: no method under any budget can average below it on these "
            "instances."
        )
    for h, paper in PAPER_VALUES["values"].items():
        c = ex.get(float(h))
        if c is None:
            continue
        rel = "above" if c["low"] > paper else ("below" if c["high"] < paper else "consistent with")
        out.append(
            f"- **h_max = {h}.** The paper says about {paper:g}; our exact mean is {c['mean']:.3f} "
            f"[{c['low']:.3f}, {c['high']:.3f}], {rel} it"
            + (f" by {abs(c['mean'] - paper):.2f}." if rel != "consistent with" else ".")
        )
    h10 = ex.get(10.0)
    if gh is not None and h10 is not None:
        out.append(
            f"- **The paper's h_max = 10 value is essentially the unconstrained optimum.** About 1.6 sits at "
            f"our Gomory-Hu floor ({gh['mean']:.2f}) although, with h(v) ~ U{{0..10}}, about one node in "
            "eleven may not move at all and many may move only a few hops; the true constrained optimum is "
            f"{h10['mean']:.3f}. The paper's own algorithm searches a subset of the feasible trees "
            "(Algorithm 2 keeps passive and unreachable nodes in place), so it cannot beat the exact optimum "
            "on the same instances: the stated values are not consistent with the stated set-up as we read it."
        )
    if len(whatif):
        parts = []
        for h in sorted(whatif["h_max"].unique()):
            c = _cell(whatif, exact, h)
            if c is not None:
                parts.append(f"h_max = {_hmax_text(h)}: {c['mean']:.3f} [{c['low']:.3f}, {c['high']:.3f}]")
        out.append(
            "- **A set-up that reproduces the paper's numbers.** Giving every node the budget h_max itself "
            "(same trees, flows and roots; `--budget-model max`) yields " + "; ".join(parts) + ". These match "
            '"about 2" and "about 1.6" closely, so the paper\'s experiment most likely gave the nodes larger '
            "budgets than U{0..h_max} (e.g. h(v) = h_max), or its figure shows something else; we cannot tell "
            "which from the text, and we follow `PROBLEM.md` (U{0..h_max})."
        )
    out.append(
        "- **Other differences.** The paper states its two values as approximate and computes its optimum "
        "only up to 7 nodes; ours is a proven optimum at every size, with intervals. Its Fig. 1 image is not "
        "in the source we have, so only the two values in its text can be compared."
    )
    return out


def _adjacency_floor(frame: pd.DataFrame, n: int) -> float | None:
    """Mean over the instances in ``frame`` of ``2 - (share of the n-1 largest pair flows)``."""
    from ..core.generate import paper_instance

    seeds = sorted(frame.loc[frame["n"] == n, "instance_seed"].unique())
    if not seeds:
        return None
    values = []
    for seed in seeds:
        s = paper_instance(n, int(seed), None).sym_flows
        pair = np.sort(s[np.triu_indices(n, 1)])[::-1]
        values.append(2.0 - pair[: n - 1].sum() / pair.sum())
    return float(np.mean(values))


# -------------------------------------------------------------------- writer
FIGURES = {
    "fig1_traffic": "Fig. 1 analogue: mean traffic vs n = 3..15 per method, one panel per h_max",
    "traffic_all_sizes": "the exact curve past the paper: every size in the results (to n = 30)",
    "fig2_roots": "Fig. 2 analogue: best of k random roots (n = 5) and the best root",
    "gap_to_exact": "each heuristic's mean and worst gap to the exact optimum vs n",
    "solve_time": "solve time vs n per method, log axis (median, 10-90% band)",
    "gap_to_bound": "each method's mean and worst gap to the best proven bound, by traffic pattern, h_max and n",
}


def write_report(
    results,
    out_dir: str | Path,
    *,
    formats: Sequence[str] = ("png", "svg"),
    fig1_sizes: Iterable[int] = range(3, 16),
    command: str | None = None,
    comparison_path: str | Path | None = None,
) -> list[Path]:
    """Write every figure that the results support, ``summary.md``,
    ``gap_to_bound.md`` and, when exact results at ``n = 7`` exist, the paper
    comparison (default ``out_dir/paper_comparison.md``); returns the paths
    written.

    Raises
    ------
    OptionError
        If ``out_dir`` or ``comparison_path`` cannot be created or written (one
        line, naming the path and the reason).
    """
    everything = _load(results, traffic=None)
    df = everything[everything["traffic"] == "uniform"]
    out = Path(out_dir)
    with _writing(out, "--out"):
        out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    figures: dict[str, Figure] = {}
    tf = traffic_frame(df)
    if len(tf):
        sizes = list(fig1_sizes)
        if tf["n"].isin(sizes).any():
            figures["fig1_traffic"] = plot_traffic(df, sizes=sizes, title="Fig. 1 analogue")
        if (~tf["n"].isin(sizes)).any():
            figures["traffic_all_sizes"] = plot_traffic(df, title="All sizes (exact past the paper's 7 nodes)")
        if len(gap_to_exact(pd.concat([tf, _exact_rows(df, None)]))):
            figures["gap_to_exact"] = plot_gaps(df)
        if (~tf["method"].isin(PSEUDO_METHODS)).any():
            figures["solve_time"] = plot_times(df)
    if len(best_of_k(df)):
        figures["fig2_roots"] = plot_roots(df)
    bound_table = gap_to_bound_markdown(everything)
    if bound_table:
        figures["gap_to_bound"] = plot_gap_to_bound(everything)
    for name, fig in figures.items():
        for ext in formats:
            path = out / f"{name}.{ext}"
            with _writing(path, "--out"):
                fig.savefig(path, dpi=150)
            written.append(path)
    texts = [(out / "summary.md", summary_markdown(everything), "--out")]
    if bound_table:
        texts.append((out / "gap_to_bound.md", bound_table, "--out"))
    exact_at_7 = df[(df["n"] == PAPER_VALUES["n"]) & df["method"].isin(EXACT_METHODS) & (df["root_rule"] == "instance")]
    if len(exact_at_7):
        path = out / "paper_comparison.md" if comparison_path is None else Path(comparison_path)
        option = "--out" if comparison_path is None else "--paper-comparison"
        with _writing(path, option):
            path.parent.mkdir(parents=True, exist_ok=True)
        texts.append((path, paper_comparison(df, command=command), option))
    for path, text, option in texts:
        with _writing(path, option):
            path.write_text(text)
        written.append(path)
    return written


@contextlib.contextmanager
def _writing(path: Path, option: str) -> Iterator[None]:
    """Turn a failed write into a one-line :class:`OptionError` naming ``path``."""
    try:
        yield
    except OSError as exc:
        raise OptionError(option, f"cannot write {path}: {exc.strerror or exc}") from None
