"""Statistics of experiment results: intervals, per-cell summaries, best of k roots, gaps.

Every function takes the tidy frame of :func:`~milp_topo.experiments.results.read_results`
(one row per instance, root and method), or a path to read it from, and derives
what it shows from it; nothing is stored twice.  Statuses and terminations are
compared as :class:`~milp_topo.core.contract.result.Status` and
:class:`~milp_topo.core.contract.result.Termination`; which methods are exact is the
registry's (:attr:`~milp_topo.registry.MethodSpec.exact`).

References
----------
.. [1] Navaravong et al., section VI, Figs. 1 and 2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.contract.result import Status, Termination
from ..core.tolerances import PROOF_RTOL
from ..registry import exact_methods
from .results import KEY_COLUMNS, REFERENCE_METHODS, read_results

__all__ = [
    "EXACT_METHODS",
    "mean_ci",
    "traffic_frame",
    "cell_summary",
    "best_of_k",
    "gap_to_exact",
    "gap_to_bound",
    "relative_gaps",
    "GAP_DEFINITION",
]

#: The one definition of a gap in the report, the solver's: ``(objective - reference) /
#: objective`` (0 when the objective is 0), as a row's own ``gap`` column and
#: :attr:`~milp_topo.core.contract.solution.Solution.gap`; the reference is the exact optimum
#: (:func:`gap_to_exact`) or the best proven bound (:func:`gap_to_bound`), so a
#: heuristic's gap is the same number in both where the bound is the optimum.
GAP_DEFINITION = "gap = (traffic - reference) / traffic, the solver's gap"


#: Methods that prove optimality (their proven rows are the optimum), from the
#: registry in its order; the first one present is "the exact" curve.
EXACT_METHODS = exact_methods()

_ORDER = ("initial", "greedy", "paper-bnb", "local", "milp", "bnb", "brute", "gomory-hu")


def method_order(methods: Iterable[str]) -> list[str]:
    methods = list(dict.fromkeys(methods))
    known = [m for m in _ORDER if m in methods]
    return known + sorted(m for m in methods if m not in known)


def hmax_text(h: float) -> str:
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


def load_results(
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
    df = load_results(results)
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
                "unfinished": int((g["termination"] == Termination.TIME_LIMIT).sum()),
            }
        )
    return pd.DataFrame(rows, columns=[*by, "count", "mean", "low", "high", "worst", "median", "unfinished"])


def best_of_k(results) -> pd.DataFrame:
    """Fig. 2's values per instance: the best objective over the first ``k`` random roots.

    Returns one row per (``n``, ``h_max``, ``instance_seed``, ``method``, ``k``)
    with ``k = 1..K`` and ``k = "best"`` (every root), and ``objective`` and
    ``termination`` (``time_limit`` if a solve among those roots stopped early,
    else ``completed``).
    Uses the rows of ``root_rule == "all"`` (``milp-topo experiment fig2``):
    a root is among the first ``k`` draws iff its first draw ``draw <= k``.
    """
    df = load_results(results)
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
                    "termination": _stopped(sub),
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
                "termination": _stopped(g),
            }
        )
    return pd.DataFrame(out, columns=["n", "h_max", "instance_seed", "method", "k", "objective", "termination"])


def _stopped(rows: pd.DataFrame) -> Termination:
    """``time_limit`` if some solve among ``rows`` stopped at its time limit, else ``completed``."""
    return Termination.TIME_LIMIT if (rows["termination"] == Termination.TIME_LIMIT).any() else Termination.COMPLETED


def relative_gaps(objective, reference) -> np.ndarray:
    """:data:`GAP_DEFINITION`, elementwise: ``(objective - reference) / |objective|``, 0 where the objective is 0.

    The report's one gap, :func:`milp_topo.core.contract.result.relative_gap` over columns.

    Examples
    --------
    >>> relative_gaps([1.25, 2.0, 0.0], [1.0, 2.0, 0.0]).tolist()
    [0.2, 0.0, 0.0]
    """
    objective = np.asarray(objective, dtype=float)
    reference = np.asarray(reference, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(objective == 0, 0.0, (objective - reference) / np.abs(objective))


def gap_to_exact(results, *, exact: str | None = None) -> pd.DataFrame:
    """Every non-exact method's relative gap to the proven optimum, per row.

    ``gap = (objective - optimum) / objective`` (:data:`GAP_DEFINITION`, the
    definition :func:`gap_to_bound` uses) against the same instance, root and
    budgets solved by ``exact`` (default: the first of :data:`EXACT_METHODS`
    present), using only its rows with status ``optimal``.
    """
    df = load_results(results)
    df = df[df["budget_model"] == "uniform"]
    present = set(df["method"])
    exact = exact or next((m for m in EXACT_METHODS if m in present), None)
    if exact is None:
        return pd.DataFrame(columns=["n", "h_max", "instance_seed", "root", "method", "gap"])
    keys = ["n", "h_max", "budget_model", "instance_seed", "root_rule", "root"]
    opt = df[(df["method"] == exact) & (df["status"] == Status.OPTIMAL)][[*keys, "objective"]]
    opt = opt.rename(columns={"objective": "optimum"})
    others = df[~df["method"].isin([*EXACT_METHODS, *REFERENCE_METHODS])]
    merged = others.merge(opt, on=keys, how="inner")
    merged["gap"] = relative_gaps(merged["objective"], merged["optimum"])
    return merged[[*keys, "method", "objective", "optimum", "gap"]]


def gap_to_bound(results, *, root_rule: str = "instance", budget_model: str = "uniform") -> pd.DataFrame:
    """Every tree's relative gap to the best proven bound of its instance, per row.

    The best bound of an instance (one key of :data:`KEY_COLUMNS` but the
    method: traffic, size, budgets, seed and root) is the largest
    ``lower_bound`` of any row on it, every method and the ``gomory-hu`` row
    included: each is a valid bound, so their maximum is too.  ``gap =
    (objective - best_bound) / objective`` (:data:`GAP_DEFINITION`, the
    definition of the rows' own ``gap`` column and of :func:`gap_to_exact`);
    it is 0 for a proven optimum.  ``bound_by`` is the method
    whose bound is the best and ``solved`` whether some tree meets it (the
    instance is solved to proven optimality).  Rows without a tree, the
    pseudo-methods and instances proven to have no tree are left out.  Every
    traffic pattern is included; by default only each instance's own root
    (Fig. 1's rows, not Fig. 2's every root) and the generators' budgets.
    """
    df = load_results(results, traffic=None)
    df = df[(df["root_rule"] == root_rule) & (df["budget_model"] == budget_model)]
    cols = [*INSTANCE_KEY, "method", "objective", "best_bound", "bound_by", "solved", "termination", "gap"]
    if not len(df):
        return pd.DataFrame(columns=cols)
    bounds = df[np.isfinite(df["lower_bound"])].sort_values("lower_bound", ascending=False, kind="stable")
    best = bounds.drop_duplicates(INSTANCE_KEY)[[*INSTANCE_KEY, "lower_bound", "method"]]
    best = best.rename(columns={"lower_bound": "best_bound", "method": "bound_by"})
    trees = df[~df["method"].isin(REFERENCE_METHODS) & np.isfinite(df["objective"])]
    merged = trees.merge(best, on=INSTANCE_KEY, how="inner")
    top = merged.groupby(INSTANCE_KEY, dropna=False)["objective"].transform("min")
    merged["solved"] = top <= merged["best_bound"] * (1 + PROOF_RTOL)
    merged["gap"] = relative_gaps(merged["objective"], merged["best_bound"])
    return merged[cols].reset_index(drop=True)


# The instance of a row: its key without the method.
INSTANCE_KEY = [c for c in KEY_COLUMNS if c != "method"]


def exact_rows(results, exact: str | None) -> pd.DataFrame:
    df = load_results(results)
    return df[(df["root_rule"] == "instance") & df["method"].isin([exact] if exact else list(EXACT_METHODS))]


def traffic_order(kinds: Iterable[str]) -> list[str]:
    """Traffic patterns, the paper's first, then the generators' order."""
    from ..generators.patterns import TRAFFIC_KINDS

    kinds = list(dict.fromkeys(kinds))
    known = [k for k in TRAFFIC_KINDS if k in kinds]
    return known + sorted(k for k in kinds if k not in known)
