"""The experiment runner: PROBLEM.md section 8 instances, tidy rows, resume, workers, Dask."""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from milp_topo import InstanceError, OptionError, evaluate
from milp_topo.cli.commands.experiment import _int_list
from milp_topo.cli.main import main
from milp_topo.core.contract.result import Status, Termination
from milp_topo.experiments.results import ResultsLocked, ResultsWarning, lock_results
from milp_topo.experiments.run import (
    COLUMNS,
    KEY_COLUMNS,
    ExperimentError,
    available_methods,
    check_methods,
    experiment_instance,
    plan_tasks,
    read_results,
    root_draws,
    run_experiment,
    run_task,
)
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.registry import METHODS, MethodSpec

EXACT = "milp"


def _sorted(frame: pd.DataFrame) -> pd.DataFrame:
    """Rows in key order without the timing column: what must not depend on workers."""
    return frame.drop(columns=["seconds"]).sort_values(KEY_COLUMNS).reset_index(drop=True)


@pytest.fixture(scope="module")
def small() -> pd.DataFrame:
    methods = [m for m in ("initial", "greedy", "paper-bnb", "bnb", "milp", "gomory-hu") if m in available_methods()]
    tasks = plan_tasks(sizes=[3, 5], hmax=[1, 10], instances=3, methods=methods)
    return run_experiment(tasks, workers=1, progress=False)


def test_plan_follows_section_8():
    tasks = plan_tasks(sizes=[4, 6], hmax=[1, 3, 10], instances=2, methods=["initial", "milp"], seed=7)
    assert len(tasks) == 2 * 2 * 3 * 2
    # instance i has seed SEED + i; the generator's own root, the same for every h_max
    assert {t.instance_seed for t in tasks} == {7, 8}
    for t in tasks:
        assert t.root_rule == "instance"
        assert t.root == paper_instance(t.n, t.instance_seed, None).root_index()
    assert len({t.key() for t in tasks}) == len(tasks)


def test_same_tree_and_flows_for_every_hmax():
    a, b = experiment_instance(6, 3, 1), experiment_instance(6, 3, 10)
    assert a.edges == b.edges and np.array_equal(a.flows, b.flows) and a.root == b.root
    assert math.isclose(float(a.flows.sum()), 1.0)
    assert all(0 <= x <= 1 for x in a.budgets) and all(0 <= x <= 10 for x in b.budgets)


def test_budget_model_max_gives_every_node_hmax():
    inst = experiment_instance(5, 2, 3, budget_model="max")
    assert inst.budgets == (3,) * 5
    assert inst.edges == paper_instance(5, 2, 3).edges
    with pytest.raises(OptionError, match="unknown budget model 'odd'"):
        experiment_instance(5, 2, 3, budget_model="odd")


def test_root_draws_are_seeded_and_shared():
    assert root_draws(5, 4, 5) == root_draws(5, 4, 5)
    assert root_draws(5, 4, 3) == root_draws(5, 4, 8)[:3]
    assert all(0 <= r < 5 for r in root_draws(5, 4, 50))
    tasks = plan_tasks(sizes=[5], hmax=[1, 3], instances=1, methods=["initial"], roots=5, seed=4)
    assert sorted({t.root for t in tasks}) == list(range(5))  # every root, for the exact best root
    draws = root_draws(5, 4, 5)
    for t in tasks:
        assert t.root_rule == "all"
        if t.root in draws:
            assert t.draw == draws.index(t.root) + 1
        else:
            assert t.draw is None


def test_unknown_method_is_a_clear_error():
    with pytest.raises(OptionError, match=r"--methods: unknown method 'simplex' \(available: initial, gomory-hu"):
        check_methods(["initial", "simplex"])
    assert set(check_methods(None)) <= {"initial", "greedy", "paper-bnb", "milp", "gomory-hu"}
    assert {"initial", "gomory-hu", *METHODS} <= set(available_methods())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"sizes": [1, 4]}, "sizes must be integers >= 2"),
        ({"hmax": [-1]}, "budget caps must be integers >= 0"),
        ({"instances": 0}, "need at least one instance"),
        ({"roots": 0}, "need at least one root draw"),
        ({"time_limit": 0}, "--time-limit: expected a positive, finite number of seconds, got 0"),
        ({"time_limit": math.inf}, "--time-limit: expected a positive, finite number of seconds, got inf"),
        ({"time_limit": True}, "--time-limit: expected a positive, finite number of seconds, got True"),
    ],
)
def test_plan_validation(kwargs, match):
    args = {"sizes": [4], "hmax": [1], "instances": 1, "methods": ["initial"]} | kwargs
    with pytest.raises(OptionError, match=match):
        plan_tasks(**args)


def test_rows_are_tidy_and_checked(small):
    assert list(small.columns) == COLUMNS
    assert not small.duplicated(KEY_COLUMNS).any()
    methods = set(small["method"])
    assert len(small) == 2 * 3 * 2 * len(methods)
    piv = small.pivot_table(index=["n", "h_max", "instance_seed"], columns="method", values="objective")
    tol = 1e-9
    assert (piv["gomory-hu"] <= piv[EXACT] + tol).all()
    for m in methods - {"gomory-hu"}:
        assert (piv[EXACT] <= piv[m] + tol).all(), m  # the exact optimum is the least feasible traffic
    if "bnb" in methods:
        assert np.allclose(piv["bnb"], piv[EXACT])
    exact = small[small["method"] == EXACT]
    assert (exact["status"] == "optimal").all() and (exact["gap"] == 0).all()
    initial = small[small["method"] == "initial"]
    assert (initial["moved_nodes"] == 0).all() and np.allclose(initial["objective"], initial["initial_objective"])
    # the pseudo-methods' rows are references: no status, no termination
    reference = small[small["method"].isin(["initial", "gomory-hu"])]
    assert (reference["kind"] == "reference").all() and (reference[["status", "termination"]] == "").all().all()
    assert (small.loc[~small["method"].isin(["initial", "gomory-hu"]), "kind"] == "solve").all()
    assert (small.loc[small["method"] != "gomory-hu", "tree_feasible"]).all()


def test_row_matches_the_evaluator():
    task = plan_tasks(sizes=[6], hmax=[3], instances=1, methods=[EXACT], seed=5)[0]
    row = run_task(task)
    from milp_topo import solve

    inst = experiment_instance(6, 5, 3)
    sol = solve(inst, method=EXACT)
    ev = evaluate(inst, sol.evaluation.parent)
    assert math.isclose(row["objective"], ev.cost) and row["total_hops"] == ev.total_hops
    assert row["moved_nodes"] == len(ev.moving_order) and math.isclose(row["initial_objective"], ev.initial_cost)


def test_results_do_not_depend_on_workers(small):
    tasks = plan_tasks(sizes=[3, 5], hmax=[1, 10], instances=3, methods=sorted(set(small["method"])))
    parallel = run_experiment(tasks, workers=2, progress=False)
    pd.testing.assert_frame_equal(_sorted(parallel), _sorted(small))


def test_dask_local_cluster_gives_the_same_rows(small):
    distributed = pytest.importorskip("distributed")
    tasks = plan_tasks(sizes=[3, 5], hmax=[1, 10], instances=3, methods=sorted(set(small["method"])))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        frame = run_experiment(tasks, scheduler=cl.scheduler_address, progress=False)
    pd.testing.assert_frame_equal(_sorted(frame), _sorted(small))


def test_unreachable_scheduler_is_bad_input(monkeypatch):
    pytest.importorskip("distributed")
    import milp_topo.experiments.executors as experiment

    monkeypatch.setattr(experiment, "DASK_CONNECT_SECONDS", 1.0)
    tasks = plan_tasks(sizes=[3], hmax=[1], instances=1, methods=["initial"])
    with pytest.raises(OptionError, match="--scheduler: cannot reach"):
        run_experiment(tasks, scheduler="tcp://127.0.0.1:9", progress=False)


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_rerun_skips_rows_and_resumes(tmp_path, small, suffix):
    out = tmp_path / f"results.{suffix}"
    methods = sorted(set(small["method"]))
    part = plan_tasks(sizes=[3], hmax=[1, 10], instances=3, methods=methods)
    run_experiment(part, out=out, workers=1, progress=False)
    first = read_results(out)
    assert len(first) == len(part)
    full = plan_tasks(sizes=[3, 5], hmax=[1, 10], instances=3, methods=methods)
    both = run_experiment(full, out=out, workers=1, progress=False)
    again = read_results(out)
    assert len(again) == len(full) and not again.duplicated(KEY_COLUMNS).any()
    # the earlier rows are kept as they were (their timings too), not recomputed
    kept = again.merge(first, on=KEY_COLUMNS, suffixes=("", "_first"))
    assert len(kept) == len(first) and (kept["seconds"] == kept["seconds_first"]).all()
    pd.testing.assert_frame_equal(_sorted(again), _sorted(small))
    pd.testing.assert_frame_equal(_sorted(both), _sorted(small))
    # a third run has nothing left to do
    assert len(run_experiment(full, out=out, workers=1, progress=False)) == len(full)
    assert len(read_results(out)) == len(full)


def test_interrupted_csv_loses_nothing(tmp_path, small):
    """A run killed mid-way leaves complete rows; the rerun fills in the rest."""
    out = tmp_path / "cut.csv"
    tasks = plan_tasks(sizes=[3, 5], hmax=[1, 10], instances=3, methods=sorted(set(small["method"])))
    run_experiment(tasks, out=out, workers=1, progress=False)
    lines = out.read_text().splitlines(keepends=True)
    half = lines[len(lines) // 2]
    # the first half of the rows survived, and the next one was cut mid-write
    out.write_text("".join(lines[: len(lines) // 2]) + half[: len(half) // 2])
    with pytest.warns(ResultsWarning, match=rf"line {len(lines) // 2 + 1} was torn"):
        run_experiment(tasks, out=out, workers=1, progress=False)
    pd.testing.assert_frame_equal(_sorted(read_results(out)), _sorted(small))


def boom(instance, root, **kwargs):
    raise RuntimeError("solver exploded")


def test_failed_solves_are_reported_not_written(tmp_path, monkeypatch):
    monkeypatch.setitem(METHODS._specs, "boom", MethodSpec("boom", f"{__name__}:boom", "fails", exact=False))
    out = tmp_path / "r.csv"
    tasks = plan_tasks(sizes=[3], hmax=[1], instances=2, methods=["initial", "boom"])
    with pytest.raises(ExperimentError, match=r"2 of 4 solves failed(.|\n)*solver exploded"):
        run_experiment(tasks, out=out, workers=1, progress=False)
    written = read_results(out)
    assert sorted(written["method"].unique()) == ["initial"] and len(written) == 2


def test_bad_results_file(tmp_path):
    with pytest.raises(InstanceError, match="must end in .csv or .parquet"):
        run_experiment([], out=tmp_path / "r.txt", progress=False)
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    with pytest.raises(InstanceError, match="not a results file"):
        read_results(other)
    with pytest.raises(InstanceError, match="no such file"):
        read_results(tmp_path / "missing.csv")


def test_time_limit_rows_are_partial_not_optimal():
    """A solve stopped by its limit is a time_limit row with its gap, never 'optimal'."""
    task = plan_tasks(
        sizes=[14],
        hmax=[10],
        instances=1,
        methods=["paper-bnb"] if "paper-bnb" in METHODS else [EXACT],
        seed=0,
        time_limit=0.05,
    )[0]
    row = run_task(task)
    assert row["status"] in (Status.FEASIBLE, Status.OPTIMAL)
    if row["termination"] == Termination.TIME_LIMIT:
        assert row["gap"] >= 0 and row["lower_bound"] <= row["objective"]
    assert row["time_limit"] == 0.05


def test_progress_bar_only_when_asked(capsys):
    tasks = plan_tasks(sizes=[3], hmax=[1], instances=2, methods=["initial"])
    run_experiment(tasks, workers=1)  # stderr is not a terminal here: quiet
    assert capsys.readouterr().err == ""
    run_experiment(tasks, workers=1, progress=True)
    err = capsys.readouterr().err
    assert "2/2" in err and "solve/s" in err  # count, rate (and time left while running)


def test_cli_experiment(tmp_path, capsys):
    out = tmp_path / "fig2.csv"
    rc = main(
        [
            "experiment",
            "fig2",
            "--sizes",
            "4",
            "--hmax",
            "1",
            "--instances",
            "2",
            "--roots",
            "3",
            "--methods",
            "initial,milp",
            "--workers",
            "1",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    frame = read_results(out)
    assert len(frame) == 2 * 4 * 2 and set(frame["root_rule"]) == {"all"}
    assert (frame["time_limit"] == 60).all()  # the command line's default limit per solve
    assert f"16 solved, 0 already in {out} (16 rows for 16 solves)" in capsys.readouterr().out


def test_a_rerun_says_it_solved_nothing(tmp_path, capsys):
    """A rerun over the same OUT solves nothing and says so (issue 30 item 7), not ``16 rows for 16 solves``."""
    out = tmp_path / "fig1.csv"
    argv = ["experiment", "fig1", "--sizes", "4", "--hmax", "1,3", "--instances", "3", "--methods", "initial,greedy"]
    assert main([*argv, "--workers", "1", "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"12 solved, 0 already in {out} ")
    lines = out.read_text().splitlines()
    assert main([*argv, "--workers", "1", "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"0 solved, 12 already in {out} ")
    assert out.read_text().splitlines() == lines  # nothing solved, nothing written
    # a larger grid over the same file solves only what is new
    assert main([*argv, "--instances", "4", "--workers", "1", "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"4 solved, 12 already in {out} (16 rows for 16 solves)")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["experiment", "fig1", "--methods", "initial,nope"], "unknown method 'nope'"),
        (["experiment", "sweep"], "sweep needs --sizes"),
        (["experiment", "fig1", "--roots", "3"], "fig1 uses each instance's own root"),
    ],
)
def test_cli_bad_input(tmp_path, capsys, argv, message):
    assert main([*argv, "--out", str(tmp_path / "x.csv")]) == 2
    assert message in capsys.readouterr().err


def test_size_lists():
    assert _int_list("3..6") == [3, 4, 5, 6]
    assert _int_list("3-5,9") == [3, 4, 5, 9]
    assert _int_list("16..30:7") == [16, 23, 30]
    import argparse

    with pytest.raises(argparse.ArgumentTypeError, match="expected integers like"):
        _int_list("3..x")


# ------------------------------------------------- one writer, whole rows (issue 10)
def _methods_small() -> list[str]:
    return [m for m in ("initial", "greedy", "gomory-hu") if m in available_methods()]


def _one_line_error(err: str, text: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("milp-topo: error: ") and text in lines[0], err


def test_second_writer_is_refused_at_once(tmp_path, capsys):
    out = tmp_path / "r.csv"
    argv = ["experiment", "sweep", "--sizes", "3", "--hmax", "1", "--instances", "2", "--methods", "initial"]
    with lock_results(out):  # another run holds the file
        assert main([*argv, "--workers", "1", "--out", str(out)]) == 2
        _one_line_error(capsys.readouterr().err, f"{out} is being written by another `milp-topo experiment`")
        with pytest.raises(ResultsLocked, match=rf"pid {os.getpid()}"):
            run_experiment(plan_tasks(sizes=[3], hmax=[1], instances=1, methods=["initial"]), out=out)
    assert not out.exists() or read_results(out).empty  # nothing was solved while refused
    assert not (tmp_path / "r.csv.lock").exists()  # the lock file goes with its holder
    assert main([*argv, "--workers", "1", "--out", str(out)]) == 0


def test_two_writers_with_wait_do_not_duplicate(tmp_path):
    """Two runs on one file at once (the issue's 1797 duplicates): with wait, the second skips the first's rows."""
    out = tmp_path / "r.csv"
    tasks = plan_tasks(sizes=[3, 4], hmax=[1, 3], instances=3, methods=_methods_small())
    errors: list[BaseException] = []

    def run() -> None:
        try:
            run_experiment(tasks, out=out, workers=1, progress=False, wait=True)
        except BaseException as exc:  # pragma: no cover  (reported below)
            errors.append(exc)

    threads = [threading.Thread(target=run) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert not errors
    lines = out.read_text().splitlines()
    assert len(lines) == 1 + len(tasks)  # the header, then each row once
    assert not read_results(out).duplicated(KEY_COLUMNS).any()


def test_rows_are_single_appends(tmp_path, monkeypatch):
    """Each CSV row reaches the file in one write on an O_APPEND descriptor."""
    import milp_topo.experiments.results as results

    writes: list[bytes] = []
    real = os.write

    def spy(fd, data):
        writes.append(bytes(data))
        return real(fd, data)

    monkeypatch.setattr(results.os, "write", spy)
    out = tmp_path / "r.csv"
    tasks = plan_tasks(sizes=[3], hmax=[1], instances=2, methods=["initial", "gomory-hu"])
    run_experiment(tasks, out=out, workers=1, progress=False)
    assert len(writes) == 1 + len(tasks) and all(w.endswith(b"\r\n") and w.count(b"\n") == 1 for w in writes)
    assert b"".join(writes) == out.read_bytes()


def _damage(path, changes: dict[int, str]) -> None:
    """Replace lines (1-based numbers) of a file."""
    lines = path.read_text().splitlines(keepends=True)
    for number, text in changes.items():
        lines[number - 1] = text
    path.write_text("".join(lines))


def test_damaged_lines_are_reported_and_skipped(tmp_path, capsys):
    out = tmp_path / "r.csv"
    tasks = plan_tasks(sizes=[3, 4], hmax=[1], instances=3, methods=["initial", "gomory-hu"])
    clean = run_experiment(tasks, out=out, workers=1, progress=False)
    lines = out.read_text().splitlines(keepends=True)
    # garbage; a number that is not one; a stray quote; two rows run together (a torn row, then another)
    _damage(
        out,
        {
            3: "\x00\x00garbage\r\n",
            5: "4x" + lines[4][1:],
            7: '"' + lines[6],
            9: lines[8][:20] + lines[9],
        },
    )
    with pytest.warns(ResultsWarning, match=r"skipped 4 damaged line\(s\): line 3 \(.*\), 5 \(.*\), 7 \(.*\), 9 "):
        frame = read_results(out)
    assert len(frame) == len(tasks) - 4
    # the report reads past them (a warning line on stderr), and so does a resumed run, which
    # solves the four lost rows again
    assert main(["report", str(out), "--out", str(tmp_path / "rep"), "--formats", "png"]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"milp-topo: warning: {out}: skipped 4 damaged line(s): line 3") and "Traceback" not in err
    argv = ["experiment", "sweep", "--sizes", "3,4", "--hmax", "1", "--instances", "3", "--workers", "1"]
    assert main([*argv, "--methods", "initial,gomory-hu", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    said = f"4 solved, {len(tasks) - 4} already in {out} ({len(tasks)} rows for {len(tasks)} solves)"
    assert "milp-topo: warning:" in captured.err and said in captured.out
    with pytest.warns(ResultsWarning, match="skipped 4 damaged"):
        again = read_results(out)
    same = ["seconds", "time_limit"]  # the command line's default limit: 60 s
    pd.testing.assert_frame_equal(_sorted(again.drop(columns=same[1:])), _sorted(clean.drop(columns=same[1:])))


def test_torn_last_line_is_named_and_cut(tmp_path):
    out = tmp_path / "r.csv"
    tasks = plan_tasks(sizes=[3], hmax=[1], instances=3, methods=["initial"])
    clean = run_experiment(tasks, out=out, workers=1, progress=False)
    data = out.read_bytes()
    out.write_bytes(data[:-10])  # the last row lost its end
    with pytest.warns(ResultsWarning, match=r"line 4 \(torn\)"):
        assert len(read_results(out)) == 2  # the report's view: skipped, file untouched
    assert out.read_bytes() == data[:-10]
    with pytest.warns(ResultsWarning, match="line 4 was torn"):
        run_experiment(tasks, out=out, workers=1, progress=False)
    assert out.read_bytes()[: data.rfind(b"\n", 0, -2)] == data[: data.rfind(b"\n", 0, -2)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResultsWarning)  # mended: nothing left to report
        pd.testing.assert_frame_equal(_sorted(read_results(out)), _sorted(clean))


def test_whole_last_row_without_end_of_line_is_kept(tmp_path):
    out = tmp_path / "r.csv"
    tasks = plan_tasks(sizes=[3], hmax=[1], instances=2, methods=["initial"])
    run_experiment(tasks, out=out, workers=1, progress=False)
    data = out.read_bytes()
    out.write_bytes(data.rstrip(b"\r\n"))  # an editor dropped the final end of line
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResultsWarning)
        assert len(run_experiment(tasks, out=out, workers=1, progress=False)) == 2
    assert out.read_bytes() == data


def test_parquet_without_pyarrow_is_refused_before_any_solve(tmp_path, monkeypatch, capsys):
    _CALLS.clear()
    monkeypatch.setitem(METHODS._specs, "count", MethodSpec("count", f"{__name__}:count", "counts", exact=False))
    for engine in ("pyarrow", "fastparquet"):
        monkeypatch.setitem(sys.modules, engine, None)  # import fails as if not installed
    out = tmp_path / "r.parquet"
    tasks = plan_tasks(sizes=[3], hmax=[1], instances=2, methods=["count"])
    with pytest.raises(OptionError, match=r"--out: .*r\.parquet: Parquet needs pyarrow"):
        run_experiment(tasks, out=out, workers=1, progress=False)
    argv = ["experiment", "sweep", "--sizes", "3", "--instances", "2", "--methods", "count", "--workers", "1"]
    assert main([*argv, "--out", str(out)]) == 2
    _one_line_error(capsys.readouterr().err, "Parquet needs pyarrow (pip install pyarrow)")
    assert _CALLS == [] and not out.exists()


_CALLS: list[int] = []


def count(instance, root, **kwargs):
    from milp_topo.core.contract.result import RawResult, Termination

    _CALLS.append(root)
    return RawResult(instance.initial_parent(root), Termination.COMPLETED)


@pytest.mark.parametrize("where", ["file/r.csv", "dir"])
def test_unwritable_out_is_one_line(tmp_path, capsys, where):
    (tmp_path / "file").write_text("a regular file, not a folder")
    (tmp_path / "dir").mkdir()
    argv = ["experiment", "sweep", "--sizes", "3", "--instances", "1", "--methods", "initial", "--workers", "1"]
    assert main([*argv, "--out", str(tmp_path / where)]) == 2
    _one_line_error(capsys.readouterr().err, "--out:")


def test_duplicate_keys_are_dropped_with_a_warning(tmp_path, capsys):
    """A file that two old runs wrote at once: report counts each instance once, and says so."""
    out = tmp_path / "r.csv"
    methods = ["initial", "gomory-hu"]
    tasks = plan_tasks(sizes=[3, 4], hmax=[1], instances=3, methods=methods)
    run_experiment(tasks, out=out, workers=1, progress=False)
    body = out.read_text().splitlines(keepends=True)[1:]
    with out.open("a") as fh:
        fh.writelines(body)  # every row twice
    with pytest.warns(ResultsWarning, match=rf"dropped {len(tasks)} row\(s\) repeating the key .*identical results"):
        frame = read_results(out)
    assert len(frame) == len(tasks)
    assert main(["report", str(out), "--out", str(tmp_path / "rep"), "--formats", "png"]) == 0
    assert "repeating the key" in capsys.readouterr().err
    summary = (tmp_path / "rep" / "summary.md").read_text()
    assert "| 3 | 3 |" in summary and "| 3 | 6 |" not in summary  # n = 3: 3 instances, not 6


# ------------------------------------------------------- workers die with their parent
_SLEEPY_RUN = """
import os, sys, time
from milp_topo.registry import METHODS, MethodSpec
import milp_topo.experiments.run as run
import milp_topo.experiments.executors as executors

def sleepy(instance, root, **kwargs):
    open(os.path.join({marks!r}, str(os.getpid())), "w").close()
    time.sleep(120)

METHODS._specs["sleepy"] = MethodSpec("sleepy", "__main__:sleepy", "sleeps", exact=False)
executors.USE_PDEATHSIG = {pdeathsig!r}
tasks = run.plan_tasks(sizes=[3], hmax=[1], instances=2, methods=["sleepy"])
run.run_experiment(tasks, out={out!r}, workers=2, progress=False)
"""


def _gone(pid: int) -> bool:
    """Whether process ``pid`` and every thread of it have exited.

    A killed process's leader shows as a zombie while its other threads (the
    parent watchdog, say) are still exiting, and its files, the results lock
    among them, close only when the last thread is gone: so look at every task.
    """
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except (FileNotFoundError, ProcessLookupError):
        return True
    for tid in tasks:
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X"):
                    return False
        except (FileNotFoundError, ProcessLookupError):
            continue
    return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork and /proc")
@pytest.mark.parametrize("pdeathsig", [True, False], ids=["pdeathsig", "watchdog"])
def test_workers_exit_when_the_main_process_is_killed(tmp_path, capsys, pdeathsig):
    marks = tmp_path / "marks"
    marks.mkdir()
    out = tmp_path / "r.csv"
    code = _SLEEPY_RUN.format(marks=str(marks), out=str(out), pdeathsig=pdeathsig)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while len(list(marks.iterdir())) < 2:  # both workers are in their solve
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "workers did not start"
            time.sleep(0.1)
        workers = [int(p.name) for p in marks.iterdir()]
        # while it runs, the file is its own: a second writer is refused, naming it
        assert main(["experiment", "sweep", "--sizes", "3", "--methods", "initial", "--out", str(out)]) == 2
        _one_line_error(capsys.readouterr().err, f"(pid {proc.pid})")
        proc.kill()
        proc.wait(10)
        deadline = time.monotonic() + 10
        while not all(_gone(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        alive = [pid for pid in workers if not _gone(pid)]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in [int(p.name) for p in marks.iterdir()]:
            with contextlib.suppress(ProcessLookupError):
                if not _gone(pid):
                    os.kill(pid, signal.SIGKILL)
    assert alive == [], "worker processes outlived their killed parent"
    # and nothing holds the file any more: the next run takes it
    run_experiment(plan_tasks(sizes=[3], hmax=[1], instances=1, methods=["initial"]), out=out, workers=1)


def test_worker_initializer_notices_a_dead_parent(monkeypatch):
    import milp_topo.experiments.executors as run

    exits: list[int] = []
    watched: list[int] = []
    monkeypatch.setattr(run.os, "_exit", lambda code: exits.append(code))
    monkeypatch.setattr(run, "PARENT_POLL_SECONDS", 0.01)
    real_watch = run._watch_parent
    monkeypatch.setattr(run, "_watch_parent", watched.append)
    monkeypatch.setattr(run, "USE_PDEATHSIG", False)  # not on the test process itself
    run._die_with_parent(os.getppid())  # the parent lives: a watchdog starts, nothing exits
    time.sleep(0.2)
    assert exits == [] and watched == [os.getppid()]
    run._die_with_parent(os.getppid() + 1)  # "the parent" died before the worker started
    assert exits[:1] == [1]
    exits.clear()
    real_watch(os.getppid() + 1)  # the watchdog ends the worker once its parent is gone
    assert exits == [1]


# -------------------------------------------------------------- traffic patterns (issue 11)
def _fake_make_instance(traffic, n, *, seed, hmax, tree="uniform", budget_model="uniform"):
    """A stand-in generator: the paper's instance, plus one heavy pair for ``hotspot``."""
    from milp_topo import Instance

    base = paper_instance(n, seed, hmax)
    if traffic == "uniform":
        return base
    flows = base.flows.copy()
    i, j = np.random.default_rng([n, seed, 99]).choice(n, 2, replace=False)
    flows[i, j] += 5.0
    return Instance.create(
        list(range(n)), list(base.edges), flows=flows / flows.sum(), budgets=list(base.budgets), root=base.root
    )


@pytest.fixture
def fake_traffic(monkeypatch):
    """``milp_topo.generators.patterns`` as its API is agreed, whether or not the real module is installed."""
    import types

    module = types.ModuleType("milp_topo.generators.patterns")
    module.TRAFFIC_KINDS = ("uniform", "hotspot")
    module.make_instance = _fake_make_instance
    monkeypatch.setitem(sys.modules, "milp_topo.generators.patterns", module)
    return module


def _same_instance(a, b) -> bool:
    return (
        a.nodes == b.nodes
        and a.edges == b.edges
        and np.array_equal(a.flows, b.flows)
        and a.budgets == b.budgets
        and a.root == b.root
        and a.max_total_hops == b.max_total_hops
        and a.max_degree == b.max_degree
    )


def test_uniform_traffic_is_the_paper_instance():
    for n, seed, h in [(3, 0, 1), (7, 4, 10), (12, 2, None), (30, 1, 3)]:
        assert _same_instance(experiment_instance(n, seed, h, traffic="uniform"), paper_instance(n, seed, h))


def test_the_generators_uniform_reproduces_the_paper_instances():
    traffic = pytest.importorskip(
        "milp_topo.generators.patterns", reason="the traffic generators are not installed yet"
    )
    assert "uniform" in traffic.TRAFFIC_KINDS
    for n, seed, h in [(3, 0, 1), (7, 4, 10), (12, 2, None), (30, 1, 3), (60, 9, 0)]:
        made = traffic.make_instance("uniform", n, seed=seed, hmax=h)
        assert _same_instance(made, experiment_instance(n, seed, h)), (n, seed, h)


def test_traffic_is_part_of_the_key(tmp_path, fake_traffic):
    base = plan_tasks(sizes=[4, 5], hmax=[1, 10], instances=2, methods=["initial", "milp"])
    both = plan_tasks(
        sizes=[4, 5], hmax=[1, 10], instances=2, methods=["initial", "milp"], traffic=["uniform", "hotspot"]
    )
    assert len(both) == 2 * len(base) and len({t.key() for t in both}) == len(both)
    assert [t for t in both if t.traffic == "uniform"] == base  # the paper's tasks are unchanged
    out = tmp_path / "r.csv"
    frame = run_experiment(both, out=out, workers=1, progress=False)
    assert sorted(frame["traffic"].unique()) == ["hotspot", "uniform"] and len(frame) == len(both)
    piv = frame[frame["method"] == "initial"].pivot_table(
        index=["n", "h_max", "instance_seed"], columns="traffic", values="objective"
    )
    assert (piv["hotspot"] != piv["uniform"]).all()  # other flows, the same trees
    assert (frame.loc[frame["method"] == "milp", "status"] == "optimal").all()
    # a rerun of either pattern alone has nothing to do
    assert len(run_experiment(base, out=out, workers=1, progress=False)) == len(both)
    assert len(read_results(out)) == len(both)


def test_old_results_files_are_uniform_traffic(tmp_path):
    out = tmp_path / "old.csv"
    tasks = plan_tasks(sizes=[3], hmax=[1], instances=2, methods=["initial"])
    run_experiment(tasks, out=out, workers=1, progress=False)
    pd.read_csv(out).drop(columns=["traffic", "termination"]).to_csv(out, index=False)  # as written before
    frame = read_results(out)
    assert (frame["traffic"] == "uniform").all() and len(frame) == 2
    # resuming appends under today's header: the file is rewritten first, its rows unchanged
    more = plan_tasks(sizes=[3], hmax=[1], instances=3, methods=["initial"])
    with pytest.warns(ResultsWarning, match=r"rewritten with the current columns \(added termination, traffic;"):
        run_experiment(more, out=out, workers=1, progress=False)
    assert out.read_text().splitlines()[0] == ",".join(COLUMNS)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResultsWarning)
        again = read_results(out)
    assert len(again) == 3 and (again["traffic"] == "uniform").all()
    pd.testing.assert_frame_equal(again.iloc[:2], frame)  # the old rows, exactly


def test_cli_sweep_over_traffic(tmp_path, capsys, fake_traffic):
    out = tmp_path / "t.csv"
    argv = ["experiment", "sweep", "--sizes", "4", "--hmax", "1", "--instances", "2", "--methods", "initial,greedy"]
    assert main([*argv, "--traffic", "uniform,hotspot", "--workers", "1", "--out", str(out)]) == 0
    assert "8 solved, 0 already" in capsys.readouterr().out
    assert sorted(read_results(out)["traffic"].unique()) == ["hotspot", "uniform"]
    assert main([*argv, "--traffic", "uniform,nope", "--out", str(out)]) == 2
    _one_line_error(capsys.readouterr().err, "--traffic: unknown traffic pattern 'nope' (available: uniform, hotspot)")


def test_cli_names_the_presets():
    from milp_topo.cli.commands.experiment import KINDS
    from milp_topo.experiments.run import PRESETS

    assert KINDS == tuple(sorted(PRESETS))
