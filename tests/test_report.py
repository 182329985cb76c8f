"""Figures and tables of experiment results: intervals, Fig. 2's best-of-k, gaps, files."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest

from milp_topo.cli.main import main
from milp_topo.core.contract.result import Status, Termination, relative_gap
from milp_topo.experiments.report import (
    best_of_k,
    cell_summary,
    gap_to_bound,
    gap_to_bound_markdown,
    gap_to_exact,
    mean_ci,
    paper_comparison,
    plot_gap_to_bound,
    plot_roots,
    plot_traffic,
    summary_markdown,
    write_report,
)
from milp_topo.experiments.run import COLUMNS, available_methods, normalise, plan_tasks, run_experiment
from milp_topo.experiments.statistics import GAP_DEFINITION


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> tuple[pd.DataFrame, object]:
    """A small real experiment: Fig. 1 cells (with n = 7 for the paper table) and Fig. 2 cells."""
    methods = [m for m in ("initial", "greedy", "milp", "gomory-hu") if m in available_methods()]
    out = tmp_path_factory.mktemp("results") / "r.csv"
    run_experiment(
        plan_tasks(sizes=[3, 4, 7], hmax=[1, 10], instances=3, methods=methods), out=out, workers=1, progress=False
    )
    run_experiment(plan_tasks(sizes=[16], hmax=[1], instances=1, methods=methods), out=out, workers=1, progress=False)
    frame = run_experiment(
        plan_tasks(sizes=[4], hmax=[1, 10], instances=3, methods=methods, roots=3), out=out, workers=1, progress=False
    )
    return frame, out


def _rows(**cols) -> pd.DataFrame:
    """A synthetic results frame (defaults for the columns not given)."""
    k = len(next(iter(cols.values())))
    base = {
        "n": 5,
        "h_max": 1.0,
        "instance_seed": 0,
        "root": 0,
        "method": "milp",
        "status": "optimal",
        "objective": 1.0,
        "initial_objective": 2.0,
        "lower_bound": 1.0,
        "gap": 0.0,
        "moved_nodes": 0,
        "total_hops": 0,
        "seconds": 0.1,
        "root_rule": "all",
        "roots": 3,
        "draw": None,
        "budget_model": "uniform",
        "tree_feasible": True,
        "time_limit": None,
        "termination": "proven",
        "traffic": "uniform",
        "kind": "",  # derived from the method by normalise
    }
    data = {c: cols.get(c, [base[c]] * k) for c in COLUMNS}
    return normalise(pd.DataFrame(data))


def test_mean_ci_is_the_t_interval():
    m, lo, hi = mean_ci([1.0, 2.0, 3.0])
    assert m == 2.0 and math.isclose(hi - m, 4.302652729911275 / math.sqrt(3), rel_tol=1e-9)
    assert math.isclose(m - lo, hi - m)
    assert mean_ci([5.0])[0] == 5.0 and math.isnan(mean_ci([5.0])[1])
    x = np.random.default_rng(0).normal(size=400)
    m, lo, hi = mean_ci(x)
    assert lo < m < hi and math.isclose(hi - lo, 2 * 1.966 * x.std(ddof=1) / 20, rel_tol=1e-3)


def test_best_of_k_by_hand():
    # roots 0..3; draws: root 2 first, then 0, then 2 again (with replacement); root 1 is best but not drawn
    frame = _rows(root=[0, 1, 2, 3], draw=[2, None, 1, None], objective=[1.5, 1.1, 1.8, 1.3])
    bk = best_of_k(frame).set_index("k")["objective"]
    assert bk.to_dict() == {"1": 1.8, "2": 1.5, "3": 1.5, "best": 1.1}


def test_best_of_k_is_monotone(results):
    frame, _ = results
    bk = best_of_k(frame)
    assert set(bk["k"]) == {"1", "2", "3", "best"}
    for _, g in bk.groupby(["h_max", "instance_seed", "method"]):
        vals = g.set_index("k")["objective"]
        assert vals["1"] >= vals["2"] >= vals["3"] >= vals["best"]


def test_gap_to_exact_by_hand():
    frame = _rows(
        method=["milp", "greedy", "milp", "greedy"],
        instance_seed=[0, 0, 1, 1],
        objective=[1.0, 1.25, 2.0, 2.0],
        root_rule=["instance"] * 4,
        roots=[-1] * 4,
    )
    gaps = gap_to_exact(frame).set_index("instance_seed")["gap"]
    assert gaps.to_dict() == {0: 0.2, 1: 0.0}  # (1.25 - 1) / 1.25: relative to the tree, as the solver's gap
    # an unproven exact row is not an optimum to measure against
    frame.loc[0, ["status", "termination"]] = [Status.FEASIBLE, Termination.TIME_LIMIT]
    assert list(gap_to_exact(frame)["instance_seed"]) == [1]


def test_cell_summary_counts_unfinished():
    frame = _rows(
        status=["optimal", "feasible", "optimal"],
        termination=["proven", "time_limit", "proven"],
        objective=[1.0, 2.0, 3.0],
        instance_seed=[0, 1, 2],
    )
    cell = cell_summary(frame).iloc[0]
    assert cell["count"] == 3 and cell["unfinished"] == 1 and cell["mean"] == 2.0 and cell["worst"] == 3.0


def test_summary_tables_carry_the_means(results):
    frame, _ = results
    text = summary_markdown(frame)
    assert "## Mean aggregate traffic" in text and "## Best of k random roots" in text
    assert "## Gap to the exact optimum" in text and "## Solve time" in text
    sub = frame[
        (frame["n"] == 7) & (frame["h_max"] == 10) & (frame["method"] == "milp") & (frame["root_rule"] == "instance")
    ]
    m, lo, hi = mean_ci(sub["objective"])
    assert f"{m:.3f} [{lo:.3f}, {hi:.3f}]" in text


def test_time_limited_cells_are_marked():
    frame = _rows(
        status=["optimal", "feasible"],
        termination=["proven", "time_limit"],
        objective=[1.0, 2.0],
        instance_seed=[0, 1],
        root_rule=["instance"] * 2,
    )
    assert "*1/2" in summary_markdown(frame)


def test_paper_comparison(results):
    frame, _ = results
    text = paper_comparison(frame, command="milp-topo experiment fig1 --out x.csv")
    assert "| 1 | about 2 |" in text and "| 10 | about 1.6 |" in text
    assert "milp-topo experiment fig1 --out x.csv" in text and "Where ours differs" in text
    with pytest.raises(ValueError, match="no exact results at n = 7"):
        paper_comparison(frame[frame["n"] != 7])


def test_figures_have_one_panel_per_hmax(results):
    frame, _ = results
    fig = plot_traffic(frame, sizes=range(3, 16))
    assert len(fig.axes) == 2
    ax = fig.axes[0]
    # the plotted exact means are the data's means
    sub = frame[
        (frame["method"] == "milp") & (frame["root_rule"] == "instance") & (frame["h_max"] == 1) & (frame["n"] <= 15)
    ]
    means = sub.groupby("n")["objective"].mean()
    line = next(ln for ln in ax.get_lines() if ln.get_label() == "exact (MILP)")
    assert np.allclose(line.get_ydata(), means.to_numpy()) and list(line.get_xdata()) == list(means.index)


def test_fig2_plots_the_best_of_k_means(results):
    """Each h_max panel of plot_roots draws, per method, the mean best-of-k objective and the best root's mean."""
    frame, _ = results
    fig = plot_roots(frame)
    bk = best_of_k(frame)
    caps = sorted(bk["h_max"].unique())
    assert len(fig.axes) == len(caps) == 2
    for ax, h in zip(fig.axes, caps, strict=True):
        assert ax.get_title().endswith(f"= {int(h)}")
        sub = bk[(bk["h_max"] == h) & (bk["method"] == "milp")]
        per_k = sub[sub["k"] != "best"].groupby("k")["objective"].mean().sort_index(key=lambda k: k.astype(int))
        line = next(ln for ln in ax.get_lines() if ln.get_label() == "exact (MILP)")
        assert list(line.get_xdata()) == [1, 2, 3] and np.allclose(line.get_ydata(), per_k.to_numpy())
        best = sub.loc[sub["k"] == "best", "objective"].mean()
        marks = [c.lines[0].get_ydata()[0] for c in ax.containers]  # the best root's error bars, one per method
        assert any(math.isclose(y, best) for y in marks)
        floor = frame[(frame["method"] == "gomory-hu") & (frame["root_rule"] == "all") & (frame["h_max"] == h)]
        level = next(ln for ln in ax.get_lines() if ln.get_label() == "Gomory-Hu lower bound")
        drawn = floor.groupby("instance_seed")["objective"].min().mean()
        assert np.allclose(level.get_ydata(), drawn)


def test_write_report_files(results, tmp_path):
    frame, _ = results
    paths = write_report(frame, tmp_path)
    names = {p.name for p in paths}
    panels = int(frame["h_max"].nunique())
    for stem in ("fig1_traffic", "traffic_all_sizes", "fig2_roots", "gap_to_exact", "solve_time"):
        assert {f"{stem}.png", f"{stem}.svg"} <= names
        png = (tmp_path / f"{stem}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        # one panel per h_max, each 4.2 x 3.4 inches at 150 dpi (the PNG's IHDR width and height)
        width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
        assert (width, height) == (round(4.2 * panels * 150), round(3.4 * 150)), stem
        svg = ET.parse(tmp_path / f"{stem}.svg").getroot()
        axes = [g for g in svg.iter("{http://www.w3.org/2000/svg}g") if g.get("id", "").startswith("axes_")]
        assert len(axes) == panels, stem
    # the tables are those the functions make from the same rows
    assert (tmp_path / "summary.md").read_text() == summary_markdown(frame)
    assert (tmp_path / "paper_comparison.md").read_text() == paper_comparison(frame)
    assert (tmp_path / "gap_to_bound.md").read_text() == gap_to_bound_markdown(frame)


def test_cli_report(results, tmp_path, capsys):
    _, path = results
    assert main(["report", str(path), "--out", str(tmp_path / "rep"), "--formats", "png"]) == 0
    printed = capsys.readouterr().out
    assert "fig1_traffic.png" in printed and "summary.md" in printed
    assert not (tmp_path / "rep" / "fig1_traffic.svg").exists()
    table = tmp_path / "elsewhere" / "paper.md"
    assert (
        main(
            [
                "report",
                str(path),
                "--out",
                str(tmp_path / "rep2"),
                "--formats",
                "svg",
                "--paper-comparison",
                str(table),
                "--command",
                "milp-topo experiment fig1 --sizes 7",
            ]
        )
        == 0
    )
    assert "--sizes 7" in table.read_text() and not (tmp_path / "rep2" / "paper_comparison.md").exists()
    capsys.readouterr()
    assert main(["report", str(tmp_path / "none.csv"), "--out", str(tmp_path / "rep")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["report", str(path), "--out", str(tmp_path / "rep"), "--formats", "gif"]) == 2
    assert "--formats" in capsys.readouterr().err


@pytest.mark.parametrize("where", ["file/rep", "file"])
def test_report_into_an_unwritable_place_is_one_line(results, tmp_path, capsys, where):
    _, path = results
    (tmp_path / "file").write_text("a regular file, not a folder")
    assert main(["report", str(path), "--out", str(tmp_path / where), "--formats", "png"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("milp-topo: error: --out: cannot write") and "Traceback" not in err


def test_paper_comparison_into_an_unwritable_place_is_one_line(results, tmp_path, capsys):
    _, path = results
    (tmp_path / "file").write_text("a regular file, not a folder")
    table = tmp_path / "file" / "paper.md"
    argv = ["report", str(path), "--out", str(tmp_path / "rep"), "--formats", "png", "--paper-comparison", str(table)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"milp-topo: error: --paper-comparison: cannot write {table}")


# -------------------------------------------------- gap to the best proven bound (issue 11)
def _bound_rows() -> pd.DataFrame:
    """Two instances (uniform seed 0, and hotspot seed 0: another instance) by hand."""
    return _rows(
        traffic=["uniform"] * 3 + ["hotspot"] * 3,
        method=["milp", "greedy", "gomory-hu"] * 2,
        status=["feasible", "feasible", "", "optimal", "feasible", ""],
        termination=["time_limit", "completed", "", "proven", "completed", ""],
        objective=[1.0, 1.2, 0.95, 2.0, 2.5, 1.5],
        lower_bound=[0.9, 0.8, 0.95, 2.0, 1.5, 1.5],
        root_rule=["instance"] * 6,
        roots=[-1] * 6,
    )


def test_gap_to_bound_by_hand():
    gaps = gap_to_bound(_bound_rows()).set_index(["traffic", "method"])
    assert set(gaps.index) == {("uniform", "milp"), ("uniform", "greedy"), ("hotspot", "milp"), ("hotspot", "greedy")}
    # uniform: the best bound is Gomory-Hu's 0.95 (above milp's own 0.9); nothing meets it
    assert (
        gaps.loc[("uniform", "milp"), "best_bound"] == 0.95 and gaps.loc[("uniform", "milp"), "bound_by"] == "gomory-hu"
    )
    assert math.isclose(gaps.loc[("uniform", "milp"), "gap"], 0.05)
    assert math.isclose(gaps.loc[("uniform", "greedy"), "gap"], (1.2 - 0.95) / 1.2)
    assert not gaps.loc[("uniform", "greedy"), "solved"]
    # hotspot: the milp proved 2.0, so greedy is 20% off and the instance is solved
    assert gaps.loc[("hotspot", "milp"), "gap"] == 0 and gaps.loc[("hotspot", "greedy"), "gap"] == 0.2
    assert gaps.loc[("hotspot", "greedy"), "solved"] and gaps.loc[("hotspot", "greedy"), "bound_by"] == "milp"
    # a row without a tree, and an instance proven to have none, are left out
    frame = _bound_rows()
    frame.loc[1, "objective"] = math.inf
    frame.loc[3:5, "lower_bound"] = math.inf
    assert list(gap_to_bound(frame)["method"]) == ["milp"]


def test_gap_to_bound_table_and_figure():
    frame = _bound_rows()
    text = gap_to_bound_markdown(frame)
    assert "| traffic | h_max | n | instances | solved | greedy | milp |" in text
    assert "| uniform | 1 | 5 | 1 | 0 | 20.83 / 20.83 | 5.00 / 5.00 *1 |" in text
    assert "| hotspot | 1 | 5 | 1 | 1 | 20.00 / 20.00 | 0.00 / 0.00 |" in text
    assert text.index("| uniform") < text.index("| hotspot")  # the paper's pattern first
    fig = plot_gap_to_bound(frame)
    assert len(fig.axes) == 2  # one h_max, two patterns
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0].startswith("uniform") and titles[1].startswith("hotspot")
    line = next(ln for ln in fig.axes[1].get_lines() if ln.get_label() == "greedy (Alg. 5)")
    assert np.allclose(line.get_ydata(), [20.0])


def test_report_shows_every_pattern_but_the_paper_figures_only_uniform(results, tmp_path):
    frame, _ = results
    hot = frame.assign(traffic="hotspot", objective=frame["objective"] * 3, lower_bound=frame["lower_bound"] * 3)
    both = pd.concat([frame, hot], ignore_index=True)
    # the Fig. 1 means are those of the paper's traffic alone
    fig = plot_traffic(both, sizes=range(3, 16))
    line = next(ln for ln in fig.axes[0].get_lines() if ln.get_label() == "exact (MILP)")
    sub = frame[(frame["method"] == "milp") & (frame["root_rule"] == "instance") & (frame["h_max"] == 1)]
    assert np.allclose(line.get_ydata(), sub[sub["n"] <= 15].groupby("n")["objective"].mean().to_numpy())
    paths = {p.name for p in write_report(both, tmp_path, formats=["png"])}
    assert {"gap_to_bound.png", "gap_to_bound.md", "fig1_traffic.png", "summary.md"} <= paths
    table = (tmp_path / "gap_to_bound.md").read_text()
    assert "| uniform |" in table and "| hotspot |" in table
    assert "## Gap to the best proven bound" in (tmp_path / "summary.md").read_text()


def test_parquet_results_without_pyarrow_is_one_line(results, tmp_path, monkeypatch, capsys):
    import sys

    frame, _ = results
    path = tmp_path / "r.parquet"
    frame.to_parquet(path, index=False)
    for engine in ("pyarrow", "fastparquet"):
        monkeypatch.setitem(sys.modules, engine, None)  # as if not installed
    assert main(["report", str(path), "--out", str(tmp_path / "rep")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "RESULTS: " in err and "Parquet needs pyarrow" in err


def _tick_values(ax) -> list[float]:
    """The x ticks shown inside the axis' range (after a draw, as a reader sees them)."""
    ax.figure.canvas.draw()
    lo, hi = sorted(ax.get_xlim())
    return [t for t in ax.get_xticks() if lo - 1e-9 <= t <= hi + 1e-9]


def _is_whole(values) -> bool:
    return bool(values) and all(float(t).is_integer() for t in values)


def test_the_n_axis_has_integer_ticks(results):
    """Every figure over n puts ticks on whole numbers only (no 4.25 nodes; issue 19 item 7)."""
    from milp_topo.experiments.figures import plot_gaps, plot_times

    frame, _ = results
    figures = {
        "traffic": plot_traffic(frame, sizes=range(3, 8)),
        "gaps": plot_gaps(frame),
        "times": plot_times(frame),
        "gap to bound": plot_gap_to_bound(frame[frame["n"] <= 7]),
    }
    for name, fig in figures.items():
        for ax in fig.axes:
            ticks = _tick_values(ax)
            assert _is_whole(ticks), (name, ticks)
    assert len(_tick_values(figures["traffic"].axes[0])) >= 3  # ticks are still drawn, not removed


def test_the_frontier_plot_has_integer_hop_ticks():
    from milp_topo import Instance
    from milp_topo.experiments.pareto import pareto_frontier
    from milp_topo.experiments.pareto_plot import plot_frontier

    inst = Instance.create(
        ["A", "B", "C", "D"],
        [("A", "B"), ("B", "C"), ("C", "D")],
        flows={("A", "D"): 1.0, ("B", "D"): 0.5},
        default_budget=None,
        root="A",
    )
    exact = pareto_frontier(inst)
    fig = plot_frontier(exact, pareto_frontier(inst, method="greedy"))
    assert len(exact.points) >= 2
    assert _is_whole(_tick_values(fig.axes[0]))
    steps = [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() != "None"]
    assert len(steps) == 2 and steps[1].get_zorder() > steps[0].get_zorder()  # greedy's step over the exact one
    assert steps[1].get_linestyle() != steps[0].get_linestyle() and steps[0].get_linewidth() > steps[1].get_linewidth()


def test_a_heuristic_on_the_exact_line_is_drawn_over_it_distinguishably():
    """Paper B&B often equals the exact optimum: its line must not hide under the exact one."""
    both = pd.concat(
        [
            _rows(method=[m] * 3, n=[4, 5, 6], objective=[1.0, 2.0, 3.0], root_rule=["instance"] * 3)
            for m in ("milp", "paper-bnb")
        ],
        ignore_index=True,
    )
    fig = plot_traffic(both)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines() if not ln.get_label().startswith("_")}
    paper, milp = lines["paper B&B (Alg. 2-4)"], lines["exact (MILP)"]
    assert np.array_equal(paper.get_ydata(), milp.get_ydata())  # the same points
    assert paper.get_zorder() > milp.get_zorder()  # the narrower line on top
    assert milp.get_linewidth() > paper.get_linewidth()
    assert paper.get_linestyle() not in ("-", milp.get_linestyle())  # dashed over a solid line


def test_one_gap_relative_to_the_tree_in_both_tables():
    """Where the best bound is the exact optimum, gap_to_exact and gap_to_bound give one number (issue 30 item 8).

    Greedy at 1.25 against an optimum 1.0 proven by milp: 20% in both (it was 25%
    against the optimum in one table and 20% against the tree in the other), and
    the row's own ``gap`` column, the solver's, says the same.
    """
    frame = _rows(
        method=["milp", "greedy", "milp", "greedy"],
        instance_seed=[0, 0, 1, 1],
        objective=[1.0, 1.25, 2.0, 2.6],
        lower_bound=[1.0, 0.5, 2.0, 1.0],
        root_rule=["instance"] * 4,
        roots=[-1] * 4,
    )
    to_exact = gap_to_exact(frame).set_index("instance_seed")["gap"]
    to_bound = gap_to_bound(frame)
    to_bound = to_bound[to_bound["method"] == "greedy"].set_index("instance_seed")["gap"]
    assert to_exact.to_dict() == pytest.approx(to_bound.to_dict())
    assert to_exact.to_dict() == pytest.approx({0: 0.2, 1: 0.6 / 2.6})
    own = [relative_gap(1.25, 1.0), relative_gap(2.6, 2.0)]
    assert list(to_exact) == pytest.approx(own)
    text = summary_markdown(frame)
    assert text.count(GAP_DEFINITION) >= 2 and "/ objective." not in text
