"""Issue 18: bound first, a model that knows the incumbent, and the best root without solving every root.

Every tree the bound alone proves is checked against the MILP alone (no shortcut,
no bound, no pruning: what ``certify`` runs), on the known optima and on random
instances; ``root="best"`` is checked against every root solved one by one.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
from pathlib import Path

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.bounds.cascade import reported_bound
from milp_topo.core.contract.result import Status, Termination
from milp_topo.experiments.certify import MILP_ALONE
from milp_topo.generators.paper_instances import random_instance
from milp_topo.generators.patterns import make_instance

RTOL = 1e-9


def _random_instances(count: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    for k in range(count):
        n = int(rng.integers(5, 31 if k % 10 == 0 else 16))
        hmax = int(rng.integers(0, 6))
        inst = random_instance(n, seed=int(rng.integers(1 << 30)), hmax=hmax)
        if k % 7 == 3:
            inst = inst.with_limits(max_total_hops=int(rng.integers(0, 2 * n)))
        if k % 11 == 5:
            inst = inst.with_limits(default_max_degree=3)
        yield k, inst


def _agree(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=RTOL, abs_tol=0.0) or a == b


def _check_against_the_milp_alone(inst) -> str | None:
    sol = solve(inst)
    alone = solve(inst, **MILP_ALONE)
    assert sol.status == alone.status, (sol.status, alone.status)
    if sol.has_tree:
        assert _agree(sol.objective, alone.objective), (sol.objective, alone.objective)
    return sol.info.get("shortcut")


def test_fifty_random_instances_proven_by_a_bound_alone_are_the_milps():
    shortcuts = {}
    for k, inst in _random_instances(50):
        shortcuts[k] = _check_against_the_milp_alone(inst)
    # the check means something: the bound proved a good share of them without a model
    assert sum(1 for s in shortcuts.values() if s == "bound") >= 5, shortcuts


def test_no_gomory_hu_tree_where_the_budget_aware_bound_proves_the_tree():
    """Issue 25: n - 1 maximum flows are spent only where they can close a gap (or cost next to nothing)."""
    inst = make_instance("uniform", 150, seed=0, hmax=10)  # budgets bind: the budget-aware bound proves it
    sol = solve(inst)
    assert sol.status == Status.OPTIMAL and sol.info["shortcut"] == "bound"
    assert "gomory_hu" not in sol.info["stage_seconds"] and "gomory_hu_row" not in sol.info["stage_seconds"]
    assert inst.memo.gomory_hu is None and inst.normalized.memo.gomory_hu is None  # not even in the final check
    assert math.isnan(sol.unconstrained_optimum)
    free = make_instance("uniform", 150, seed=0, hmax=None)  # no budget binds: its tree is the answer, first
    sol = solve(free)
    assert sol.info["shortcut"] == "gomory_hu_feasible" and sol.info["stage_seconds"].keys() == {"gomory_hu"}
    small = make_instance("uniform", 40, seed=0, hmax=10)  # cheap: computed first, whatever the budgets
    sol = solve(small)
    assert "gomory_hu" in sol.info["stage_seconds"] and sol.unconstrained_optimum > 0


def test_local_search_computes_the_gomory_hu_tree_by_the_same_rule():
    """Issue 25: ``local``'s start computed the Gomory-Hu tree everywhere (80% of its time at
    n = 500, h_max 10, and then it could not be repaired); now by the milp policy's rule."""
    inst = make_instance("uniform", 150, seed=0, hmax=10)
    sol = solve(inst, method="local")
    assert "gomory_hu_repaired" not in sol.info["local"]["start_costs"]
    assert inst.memo.gomory_hu is None and inst.normalized.memo.gomory_hu is None
    free = make_instance("uniform", 150, seed=0, hmax=None)  # its tree may be the answer: computed
    assert "gomory_hu_repaired" in solve(free, method="local").info["local"]["start_costs"]


def test_the_shortcut_fires_only_when_the_bound_meets_the_tree():
    proven = make_instance("uniform", 40, seed=0, hmax=10)  # the budget-aware bound meets local's tree
    sol = solve(proven)
    assert sol.info["shortcut"] == "bound" and sol.info.get("model_size") is None
    assert sol.info["bound_first"]["bound"] >= sol.objective * (1 - RTOL)
    gap = make_instance("hotspot", 40, seed=1, hmax=10)  # every bound is 0.02% below the optimum
    sol = solve(gap)
    lb = reported_bound(gap, gap.root_index(), target=sol.info["start_cost"])
    assert lb.value < sol.info["start_cost"] * (1 - 1e-6)
    assert sol.info.get("shortcut") != "bound" and sol.info.get("model_size") is not None
    assert sol.status == Status.OPTIMAL and "prune" in sol.info


def test_a_cutoff_no_tree_beats_gives_the_incumbent_back_as_proven():
    """The optimum as MIP start: HiGHS finds nothing below the cutoff a hair above it, so it is proven."""
    inst = make_instance("hotspot", 40, seed=1, hmax=10)  # no bound meets the optimum here
    opt = solve(inst, **MILP_ALONE)
    sol = solve(inst, start=opt.evaluation.parent, shortcut=True)
    assert sol.status == Status.OPTIMAL and sol.termination == Termination.PROVEN
    assert sol.objective == pytest.approx(opt.objective, rel=1e-9)
    # a caller's cutoff at the optimum: the optimum itself is still admissible, and proven
    tie = solve(inst, cutoff=opt.objective)
    assert tie.status == Status.OPTIMAL and tie.objective == pytest.approx(opt.objective, rel=1e-9)
    # below it: nothing on this root is cheaper, proven; the tree found comes back, unproven
    below = opt.objective * (1 - 1e-3)
    cut = solve(inst, cutoff=below)
    assert cut.info.get("cut_off") is True and cut.status == Status.FEASIBLE
    assert cut.lower_bound >= below * (1 - RTOL) and cut.objective >= opt.objective * (1 - RTOL)


def _every_root(inst, **options):
    return min(solve(inst, root=v, **options).objective for v in inst.nodes)


@pytest.mark.parametrize("seed", range(6))
def test_the_best_root_is_the_least_optimum_over_all_roots(seed):
    inst = random_instance(7 + seed % 3, seed=seed, hmax=2)
    best = solve(inst, root="best")
    assert best.status == Status.OPTIMAL
    assert _agree(best.objective, _every_root(inst))
    roots = best.info["roots"]
    assert roots["solved"] + roots["skipped_by_bound"] + roots["cut_off"] + roots["dominated"] == inst.n


def test_the_best_root_on_worker_processes_is_the_same():
    inst = random_instance(9, seed=11, hmax=3)
    alone = solve(inst, root="best")
    with cf.ProcessPoolExecutor(2) as pool:
        parallel = solve(inst, root="best", executor=pool)
    assert parallel.status == Status.OPTIMAL
    assert _agree(parallel.objective, alone.objective) and _agree(parallel.objective, _every_root(inst))


def test_the_best_root_skips_and_cuts_off_roots(tmp_path: Path):
    """At n = 30 most roots are skipped by their bound: far fewer solves than roots; the CLI reports it."""
    import subprocess
    import sys

    path = tmp_path / "u30.json"
    make_instance("uniform", 30, seed=0, hmax=3).to_json(path)
    out = subprocess.run(
        [sys.executable, "-m", "milp_topo", "solve", str(path), "--root", "best", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    js = json.loads(out.stdout)
    assert js["status"] == "optimal"
    roots = js["roots"]
    assert roots["solved"] < 30 and roots["skipped_by_bound"] + roots["cut_off"] + roots["dominated"] > 0
    assert sum(roots[k] for k in ("solved", "skipped_by_bound", "cut_off", "dominated")) == 30
    # a heuristic keeps every root (no classes): the roots it skips, it skips by their bound
    out = subprocess.run(
        [sys.executable, "-m", "milp_topo", "solve", str(path), "--root", "best", "--method", "local", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    roots = json.loads(out.stdout)["roots"]
    assert roots["dominated"] == 0 and roots["solved"] < 30 and roots["skipped_by_bound"] + roots["cut_off"] > 0
    bad = subprocess.run(
        [sys.executable, "-m", "milp_topo", "solve", str(path), "--scheduler", "localhost:1"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "only with --root best" in bad.stderr
    # without --root best, --workers is the Gomory-Hu tree's (tests/test_cut_workers.py): the same answer
    one = subprocess.run(
        [sys.executable, "-m", "milp_topo", "solve", str(path), "--workers", "2", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(one.stdout)["status"] == "optimal"
