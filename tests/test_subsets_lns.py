"""The subset DP's neighbourhoods (``exact/subsets/lns.py``): the restriction, the search, the worker, the policy."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.bounds.nonmoving import forced_nonmoving
from milp_topo.core.contract.result import Deadline
from milp_topo.core.tree.evaluate import evaluate, traffic
from milp_topo.exact.milp import subsets_stage
from milp_topo.exact.subsets import lns
from milp_topo.exact.subsets.dp import solve_by_subsets
from milp_topo.exact.subsets.lns import Beside, improve_by_subsets, neighbourhood
from milp_topo.generators.patterns import make_instance
from tests.cases import feasible_trees, make_case

RTOL = 1e-9


def _limited(seed: int):
    """A small instance with degree limits 1-3 (some none) and budgets 1, 3, 10 or free."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 7))
    inst = make_case("paper" if seed % 2 else "sparse", n, [1, 3, 10, None][seed % 4], seed)
    degree = [None if rng.random() < 0.3 else int(rng.integers(2, 4)) for _ in range(n)]
    return inst.with_limits(max_degree=degree).normalized


def _allowed(ev, anchors: np.ndarray) -> bool:
    """Whether the tree of ``ev`` is in the neighbourhood, as the DP reads it.

    The DP places each movable robot at its own spot or below an anchor; a robot that
    keeps its place may also be read as hung below an anchor of its own (the same tree).
    So: some staying set ``N'`` (a ``Gi`` subtree of the tree's staying robots, with the
    root and the forced robots) leaves every other robot below an anchor it may take.
    """
    inst, parent = ev.instance, ev.parent
    pi = inst.initial_parent(ev.root_index)
    forced = forced_nonmoving(inst, ev.root_index)
    stay = [v for v in range(inst.n) if ev.nonmoving[v]]
    for k in range(len(stay) + 1):
        for keep in itertools.combinations(stay, k):
            N = np.zeros(inst.n, dtype=bool)
            N[list(keep)] = True
            if not N[ev.root_index] or (forced & ~N).any():
                continue
            if any(N[v] and v != ev.root_index and not N[pi[v]] for v in range(inst.n)):
                continue
            ok = True
            for x in np.flatnonzero(~N):
                a = int(parent[x])
                while not N[a]:
                    a = int(parent[a])
                ok &= bool(anchors[x, a])
            if ok:
                return True
    return False


@pytest.mark.parametrize("seed", range(40))
def test_neighbourhood_optimum_is_the_enumerated_one(seed):
    """The DP with ``anchors`` finds the least cost over exactly the trees the neighbourhood allows.

    Every feasible tree is enumerated; the neighbourhood is built around a random one
    (a random free set, and every other kind: no free robot, near robots re-anchored).
    """
    inst = _limited(seed)
    root = inst.root_index()
    trees = list(feasible_trees(inst, root))
    if not trees:
        pytest.skip("no feasible tree")
    rng = np.random.default_rng(seed)
    start = trees[int(rng.integers(len(trees)))]
    free = rng.permutation(inst.n)[: int(rng.integers(0, inst.n))]
    near = rng.permutation(inst.n)[:3] if seed % 3 == 0 else None
    anchors = neighbourhood(inst, start.parent, free, near)
    assert _allowed(start, anchors)  # the incumbent is always a tree of its neighbourhood
    best = min(ev.cost for ev in trees if _allowed(ev, anchors))
    res = solve_by_subsets(inst, root, deadline=Deadline.never(), anchors=anchors)
    assert res.parent is not None
    ev = evaluate(inst, res.parent)
    assert ev.feasible and _allowed(ev, anchors)
    assert ev.cost == pytest.approx(best, rel=RTOL, abs=0.0)
    assert ev.cost <= start.cost * (1 + RTOL)


@pytest.mark.parametrize("seed", range(0, 40, 4))
def test_search_is_never_worse_and_reaches_the_optimum_at_small_n(seed):
    """From the worst feasible tree, the search ends feasible, never worse, and at small ``n`` at the optimum.

    (Free sets of twelve robots hold every robot of these instances: one step is the whole DP.)
    """
    inst = _limited(seed)
    root = inst.root_index()
    trees = list(feasible_trees(inst, root))
    if not trees:
        pytest.skip("no feasible tree")
    worst = max(trees, key=lambda ev: ev.cost)
    out = improve_by_subsets(inst, root, worst.parent, deadline=Deadline.after(30), seed=seed, patience=3)
    assert evaluate(inst, out.parent).feasible
    assert out.cost == pytest.approx(traffic(inst, out.parent), rel=RTOL)
    assert out.cost == pytest.approx(min(ev.cost for ev in trees), rel=RTOL, abs=0.0)
    assert out.better == (1 if worst.cost > out.cost * (1 + RTOL) else 0)


def test_search_refuses_an_infeasible_start():
    inst = make_case("paper", 6, 1, 3).with_limits(default_max_degree=2).normalized
    star = np.zeros(inst.n, dtype=np.int64)
    star[0] = -1
    assert not evaluate(inst, star).feasible
    with pytest.raises(ValueError, match="feasible tree"):
        improve_by_subsets(inst, 0, star, deadline=Deadline.after(5))


def test_beside_answers_from_its_process():
    """The worker's answer is the search's (the same seed, the same steps and trees), read once; then it is gone.

    Hotspot n = 40, d = 3, h_max 10 from local search's tree: the free sets the seed draws matter there.
    """
    inst = make_instance("hotspot", 40, seed=0, hmax=10).with_limits(default_max_degree=3)
    start = solve(inst, method="local", time_limit=10).evaluation.parent
    inst = inst.normalized
    root = inst.root_index()
    beside = Beside(inst, root, start, seconds=None, seed=3)
    procs = list(beside._pool._processes.values())
    out = beside.finish(wait=120)
    assert out is not None
    here = improve_by_subsets(inst, root, start, deadline=Deadline.never(), seed=3)
    assert out.trace == here.trace and out.steps == here.steps and out.better >= 1
    assert np.array_equal(out.parent, here.parent)
    assert procs and not any(p.is_alive() for p in procs)


def _wide():
    """Hotspot n = 80, d = 4, h_max 10: a table over 25 open robots, so the whole DP does not apply."""
    return make_instance("hotspot", 80, seed=1, hmax=10).with_limits(default_max_degree=4)


def test_default_command_keeps_the_workers_cheaper_tree(monkeypatch):
    """Beside HiGHS the worker improves the start, and the answer is its tree, re-checked, with HiGHS's bound.

    (At its usual niceness the worker gets no core while the test suite keeps both busy.)
    """
    monkeypatch.setattr(lns, "WORKER_NICENESS", 0)
    sol = solve(_wide(), time_limit=10)
    info = sol.info["neighbourhoods"]
    assert info["beside"] and info["better"] >= 1
    assert info["to"] < info["from"] * (1 - 1e-4)
    assert sol.objective == pytest.approx(info["to"], rel=1e-9)
    assert sol.lower_bound <= sol.objective


def test_one_core_runs_the_neighbourhoods_before_highs(monkeypatch):
    monkeypatch.setattr(subsets_stage, "available_cores", lambda: 1)
    sol = solve(_wide(), time_limit=10)
    info = sol.info["neighbourhoods"]
    assert "beside" not in info and info["better"] >= 1
    assert sol.objective <= info["to"] * (1 + 1e-9) < info["from"]


def test_the_milp_alone_runs_no_neighbourhoods():
    """``certify``'s MILP (no shortcut) never runs the DP, in any form.

    (Degree at most 4 keeps the initial tree of hotspot n = 40 feasible: the MILP alone has a tree
    from its start, which the neighbourhoods would take.)
    """
    inst = make_instance("hotspot", 40, seed=0, hmax=10).with_limits(default_max_degree=4)
    assert evaluate(inst, inst.initial_parent(inst.root_index())).feasible
    sol = solve(inst, method="milp", shortcut=False, time_limit=4)
    assert "neighbourhoods" not in sol.info and "subsets" not in sol.info


def test_no_worker_from_a_daemonic_process():
    """A ``multiprocessing.Pool`` worker (as Dask's) may not start processes: the neighbourhoods then run in it."""
    import multiprocessing

    assert subsets_stage._second_core() == (subsets_stage.available_cores() >= 2)
    with multiprocessing.get_context("fork").Pool(1) as pool:
        assert pool.apply(subsets_stage._second_core) is False
