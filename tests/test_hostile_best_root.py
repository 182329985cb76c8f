"""``--root best`` under any time limit, on worker processes, and when interrupted (issues 25 item 3 and 28).

The instance is the issues' own: ``generate --traffic hotspot --nodes 60 --hmax 3
--seed 5``, where every limit from 0.001 s to 5 s ended in ``ValueError: min() arg
is an empty sequence`` and ``--time-limit 10`` returned the initial tree with
bound ``-inf`` (every root had 1/60 of the time).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import math
import subprocess
import sys
import threading
import time

import pytest

from milp_topo import solve
from milp_topo.cli.main import main
from milp_topo.core.bounds.cascade import cheap_bound
from milp_topo.core.contract.result import Deadline
from milp_topo.dispatch import CLASSES_RESERVE, RootJob, RootSearch
from milp_topo.experiments.executors import process_pool
from milp_topo.generators.patterns import make_instance


@pytest.fixture(scope="module")
def h60():
    return make_instance("hotspot", 60, seed=5, hmax=3)


@pytest.fixture(scope="module")
def optimum(h60):
    sol = solve(h60, root="best")
    assert str(sol.status) == "optimal"
    return sol.objective


@pytest.mark.parametrize("limit", [0.001, 0.05, 0.3, 1.0, 2.0])
def test_any_time_limit_gives_a_checked_tree_within_the_limit(h60, optimum, limit):
    t = time.perf_counter()
    sol = solve(h60, root="best", time_limit=limit)
    took = time.perf_counter() - t
    assert sol.has_tree and sol.objective >= optimum * (1 - 1e-9)
    assert sol.lower_bound <= optimum * (1 + 1e-9)  # a valid bound on the best-root optimum
    roots = sol.info["roots"]
    accounted = roots["solved"] + roots["skipped_by_bound"] + roots["cut_off"] + roots["not_reached"]
    assert accounted + roots["dominated"] == h60.n
    assert took < limit + 3.0  # the final checks are fast at n = 60; the slack is for shared cores


def test_the_least_bound_over_the_roots_is_reported_when_roots_are_left(h60, optimum):
    """Roots the time left unsolved count with their best bound computed (here: the cheap one)."""
    search = RootSearch("milp", h60, Deadline.never(), None, {}, time.perf_counter())
    search.uses_classes = False  # every root kept (here one root's problem contains all the others)
    search._order()
    first = search.queue.popleft()
    search._record(first, solve(h60, root=h60.nodes[first]))
    sol = search._result()
    left = list(search.queue)
    assert sol.info["roots"]["not_reached"] + sol.info["roots"]["skipped_by_bound"] == len(left) == h60.n - 1
    unreached = [cheap_bound(h60, r).value for r in left if r not in search.skipped]
    expected = min([search.done[first].lower_bound, *unreached, *search.skipped.values()])
    assert math.isfinite(sol.lower_bound) and sol.lower_bound == pytest.approx(min(expected, sol.objective))
    assert sol.lower_bound <= optimum * (1 + 1e-9)


@pytest.mark.parametrize("limit", [10.0])  # shorter limits compare two timed runs: noise on shared cores
def test_at_least_as_good_as_the_files_own_root_with_the_same_limit(h60, limit):
    own = solve(h60, time_limit=limit)
    best = solve(h60, root="best", time_limit=limit)
    assert best.objective <= own.objective * (1 + 1e-9)


def test_the_instances_own_root_goes_first_under_a_limit(h60):
    search = RootSearch("milp", h60, Deadline.after(5.0), None, {}, time.perf_counter())
    search._order()
    assert list(search.queue) == [h60.root_index()]
    job = search._next_job()
    assert isinstance(job, RootJob) and job.root == h60.root_index()
    # the own root: the time its own solve would have, less the reserve for the classes after it
    assert job.seconds is not None and job.seconds >= 4.8 - CLASSES_RESERVE
    assert search._classes_pending and not search.dominated  # the classes wait for the own root
    unlimited = RootSearch("milp", h60, Deadline.never(), None, {}, time.perf_counter())
    unlimited.uses_classes = False  # the order of every root (the classes keep one root here)
    unlimited._order()
    bounds = [cheap_bound(h60, r).value for r in unlimited.queue]
    assert bounds == sorted(bounds) and len(bounds) == h60.n


def test_later_roots_get_the_best_trees_cost_as_cutoff_and_its_tree_as_start(h60):
    first = solve(h60, root=h60.nodes[0])
    search = RootSearch("milp", h60, Deadline.never(), None, {}, time.perf_counter())
    search._record(0, first)
    hints = search._hints(1)
    assert hints["cutoff"] == first.objective
    if "start" in hints:  # the best tree, rooted at root 1, is feasible there
        from milp_topo.core.tree.evaluate import evaluate

        ev = evaluate(h60, hints["start"])
        assert ev.feasible and ev.cost == pytest.approx(first.objective, rel=1e-12)
    assert "start" not in RootSearch("greedy", h60, Deadline.never(), None, {}, 0.0)._hints(1)


class _Counting(cf.Executor):
    """An executor with no ``_max_workers`` to read: counts the most roots in flight."""

    def __init__(self):
        self.inner = cf.ThreadPoolExecutor(4)
        self.lock, self.now, self.most = threading.Lock(), 0, 0

    def submit(self, fn, /, *args, **kwargs):
        with self.lock:
            self.now += 1
            self.most = max(self.most, self.now)

        def done(_):
            with self.lock:
                self.now -= 1

        fut = self.inner.submit(fn, *args, **kwargs)
        fut.add_done_callback(done)
        return fut

    def shutdown(self, wait=True, *, cancel_futures=False):
        self.inner.shutdown(wait=wait, cancel_futures=cancel_futures)


def test_the_width_is_the_callers_not_the_executors_private_field():
    inst = make_instance("uniform", 9, seed=2, hmax=2)
    ex = _Counting()
    try:
        sol = solve(inst, method="greedy", root="best", executor=ex, workers=3)
    finally:
        ex.shutdown()
    assert sol.has_tree and 1 <= ex.most <= 3
    with pytest.raises(ValueError, match="workers"):
        solve(inst, method="greedy", root="best", executor=ex, workers=0)


def test_jobs_are_named_records():
    fields = {f.name for f in dataclasses.fields(RootJob)}
    assert fields == {"method", "instance", "root", "seconds", "seed", "options"}


def test_parallel_roots_prove_what_one_at_a_time_proves(h60, optimum):
    import contextlib

    with contextlib.ExitStack() as stack:
        pool = process_pool(2, stack)
        sol = solve(h60, root="best", time_limit=20, executor=pool, workers=2)
    assert str(sol.status) == "optimal" and str(sol.termination) == "proven"
    assert sol.objective == pytest.approx(optimum, rel=1e-9)


def _write(tmp_path, inst, name="i.json"):
    path = tmp_path / name
    path.write_text(json.dumps(inst.to_dict()))
    return str(path)


def test_workers_are_capped_at_the_cores_and_the_roots_saying_so(tmp_path, capsys):
    path = _write(tmp_path, make_instance("uniform", 6, seed=1, hmax=2))
    assert main(["solve", path, "--root", "best", "--workers", "1000", "--json"]) == 0
    err = capsys.readouterr().err
    assert "--workers 1000: using" in err and ("cores" in err or "roots" in err)


def test_a_workers_error_is_one_line_with_exit_2(tmp_path):
    path = _write(tmp_path, make_instance("uniform", 12, seed=1, hmax=3))
    out = subprocess.run(
        [sys.executable, "-m", "milp_topo", "solve", path, "--root", "best", "--method", "brute", "--workers", "2"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr and out.stderr.count("\n") == 1 and "brute force" in out.stderr


_IDLE_POOL = """
import contextlib, os, signal, sys, time
from milp_topo.experiments.executors import process_pool
# as at a terminal: a test runner's process may pass on SIGINT ignored, which a child inherits
signal.signal(signal.SIGINT, signal.default_int_handler)
with contextlib.ExitStack() as stack:
    pool = process_pool(2, stack)
    list(pool.map(abs, [1, 2, 3, 4]))  # the workers exist, and now wait for work
    time.sleep(0.5)
    try:
        os.killpg(0, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole group
        time.sleep(1.0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        time.sleep(1.0)  # the parent is busy a moment before it stops its pool
"""


def test_ctrl_c_reaches_idle_workers_without_a_traceback():
    proc = subprocess.run(
        [sys.executable, "-c", _IDLE_POOL], capture_output=True, text=True, timeout=60, start_new_session=True
    )
    assert "interrupted" in proc.stderr
    assert "Traceback" not in proc.stderr and "KeyboardInterrupt" not in proc.stderr, proc.stderr


def test_the_classes_after_the_own_root_still_settle_the_bound_when_the_time_ran_out(h60):
    """Under a limit the classes come after the own root; a limit that ends with it still gets them."""
    search = RootSearch("milp", h60, Deadline.after(0.5), None, {}, time.perf_counter())
    search._order()
    first = search.queue.popleft()
    search._record(first, solve(h60, root=h60.nodes[first]))
    time.sleep(0.6)
    assert search.deadline.expired() and search._next_job() is None
    sol = search._result()
    # two sink classes on this instance (models/exact_speed.md 4b): the other's root is left, with its cheap bound
    assert sol.info["roots"]["dominated"] == h60.n - 2
    assert sol.info["roots"]["not_reached"] + sol.info["roots"]["skipped_by_bound"] == 1
    assert math.isfinite(sol.lower_bound) and sol.lower_bound <= search.done[first].lower_bound * (1 + 1e-12)
