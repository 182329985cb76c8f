"""The subset DP (``exact/subsets``): enumeration, the certified optima, the policy's stage, units, its kernels."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from milp_topo import read_instance, solve
from milp_topo.core.bounds.nonmoving import forced_nonmoving
from milp_topo.core.contract.result import Deadline, TimeUp
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.errors import InstanceError
from milp_topo.exact.bruteforce import brute_force
from milp_topo.exact.subsets import applies, kernels
from milp_topo.exact.subsets.dp import solve_by_subsets
from milp_topo.exact.subsets.layout import plan
from milp_topo.generators.patterns import make_instance
from tests.cases import feasible_trees, make_case

KNOWN = Path(__file__).resolve().parents[1] / "instances" / "known_optima"
RTOL = 1e-9


def _limited(seed: int):
    """A small instance with random degree limits (some 1, some none), budgets and now and then free budgets."""
    rng = np.random.default_rng(seed)
    n = 8 if seed % 10 == 9 else int(rng.integers(2, 8))
    inst = make_case("paper" if seed % 2 else "sparse", n, [1, 3, 10, None][seed % 4], seed)
    degree = [None if rng.random() < 0.3 else int(rng.integers(1, 4)) for _ in range(n)]
    return inst.with_limits(max_degree=degree)


def _check_against(inst, root, parent, cost):
    """The DP's value and tree against an optimum ``cost`` (``parent`` None: no tree)."""
    res = solve_by_subsets(inst.normalized, root, deadline=Deadline.never())
    if parent is None:
        assert res.parent is None and math.isinf(res.value)
        return
    assert res.parent is not None
    ev = evaluate(inst, res.parent)
    assert ev.feasible and res.parent[root] == -1
    assert ev.cost == pytest.approx(cost, rel=RTOL, abs=0.0)
    assert res.value * inst.flow_scale == pytest.approx(cost, rel=RTOL, abs=0.0)


_ENUMERATED: dict[tuple[int, int], tuple] = {}


def _optimum(seed: int, root: int) -> tuple:
    """The enumeration's tree and cost for case ``seed`` and ``root`` (each case enumerated once)."""
    if (seed, root) not in _ENUMERATED:
        _ENUMERATED[seed, root] = brute_force(_limited(seed), root)[:2]
    return _ENUMERATED[seed, root]


SEEDS = range(70)


@pytest.mark.parametrize("seed", SEEDS)
def test_equals_the_enumeration_with_degree_limits(seed):
    inst = _limited(seed)
    for root in range(min(inst.n, 2)):
        _check_against(inst, root, *_optimum(seed, root))


def test_the_cases_include_infeasible_ones_and_binding_limits():
    """The enumeration cases are not all easy: some have no tree, some optima differ from the limit-free ones."""
    none = binding = 0
    for seed in SEEDS:
        inst = _limited(seed)
        if inst.n > 7:
            continue
        parent, cost = _optimum(seed, 0)
        none += parent is None
        binding += parent is not None and cost > brute_force(inst.with_limits(max_degree=None), 0)[1] * (1 + 1e-9)
    assert none >= 5 and binding >= 10


def test_paths_and_stars_at_n_8():
    """Every limit 2 (paths only) and one robot of unlimited degree among leaves-only robots (stars)."""
    for seed in range(2):
        inst = make_case("paper", 7, None, seed)
        for degree in ([2] * 7, [None] + [1] * 6):
            limited = inst.with_limits(max_degree=degree)
            for root in (0, 3):
                parent, cost, _ = brute_force(limited, root)
                _check_against(limited, root, parent, cost)


def _known_files():
    """The certified optima the DP reaches within a tenth of a second or so (its plan's pairs)."""
    out = []
    for f in sorted(KNOWN.glob("*.json")):
        inst = read_instance(f)
        root = inst.root_index()
        if applies(inst, root) is None and plan(inst, root).pairs <= 1e8:
            out.append(f)
    return out


KNOWN_FILES = _known_files()


def test_the_known_optima_reach_far_past_the_enumeration():
    """Certified by the MILP alone and the bnb (certify): degree limits at n >= 20, and n = 100, among them."""
    insts = [read_instance(f) for f in KNOWN_FILES]
    assert len(insts) >= 110
    assert sum(i.has_degree_limits and i.n >= 20 for i in insts) >= 5
    movable = [int((~forced_nonmoving(i, i.root_index())).sum()) for i in insts]
    assert sum(m > 20 for m in movable) >= 7 and max(movable) >= 40  # past the first version's 2^m tables


@pytest.mark.parametrize("path", KNOWN_FILES, ids=[f.stem for f in KNOWN_FILES])
def test_equals_every_certified_optimum_it_applies_to(path):
    inst = read_instance(path)
    root = inst.root_index()
    value = inst.meta["known_optimum"]["objective"]
    cost = math.inf if value is None else float(value)
    res = solve_by_subsets(inst.normalized, root, deadline=Deadline.never())
    if math.isinf(cost):
        assert res.parent is None
        return
    assert evaluate(inst, res.parent).cost == pytest.approx(cost, rel=RTOL, abs=0.0)


def test_a_team_budget_is_refused_unless_its_hops_are_counted():
    inst = make_case("paper", 7, 3, 1).with_limits(default_max_degree=2)
    assert applies(inst, 0) is None
    team = inst.with_limits(max_total_hops=2)
    assert "team movement budget" in applies(team, 0)
    assert "team movement budget" in applies(team, 0, hops=3)  # counting past the budget does not enforce it
    assert applies(team, 0, hops=2) is None
    with pytest.raises(ValueError, match="team movement budget"):
        solve_by_subsets(team, 0, deadline=Deadline.never())


def _hop_case(seed: int):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(3, 7))
    inst = make_case("paper" if seed % 2 else "sparse", n, [1, 3, 10, None][seed % 4], seed)
    degree = [None if rng.random() < 0.3 else int(rng.integers(1, 4)) for _ in range(n)]
    return inst.with_limits(max_degree=degree), int(rng.integers(0, 8))


@pytest.mark.parametrize("seed", range(40))
def test_counting_hops_equals_the_enumeration(seed):
    """The least traffic within each number of hops (the frontier), under a team budget, and the fewest hops."""
    inst, K = _hop_case(seed)
    trees = list(feasible_trees(inst, 0))
    team = inst.with_limits(max_total_hops=K)
    res = solve_by_subsets(team.normalized, 0, deadline=Deadline.never(), hops=K)
    for k in range(K + 1):
        best = min((e.cost for e in trees if e.total_hops <= k), default=math.inf)
        got = res.info["frontier"][k] * inst.flow_scale
        assert got == best or got == pytest.approx(best, rel=RTOL, abs=0.0), k
    best = min((e.cost for e in trees if e.total_hops <= K), default=math.inf)
    if math.isinf(best):
        assert res.parent is None
    else:
        ev = evaluate(team, res.parent)
        assert ev.feasible and ev.total_hops <= K and ev.cost == pytest.approx(best, rel=RTOL, abs=0.0)
    if trees:
        optimum = min(e.cost for e in trees)
        limit = optimum * (1 + 1e-9)
        fewest = min(e.total_hops for e in trees if e.cost <= limit)
        most = max(e.total_hops for e in trees)
        scale = inst.flow_scale
        res = solve_by_subsets(inst.normalized, 0, deadline=Deadline.never(), hops=most, traffic_at_most=limit / scale)
        ev = evaluate(inst, res.parent)
        assert ev.total_hops == res.info["hops"] == fewest and ev.cost <= limit


def test_the_policy_counts_a_team_budget_with_degree_limits():
    """Uniform n = 20, d = 3, h_max 10, team budget 12: proven by the DP with its hops counted."""
    team = U20.with_limits(max_total_hops=12)
    result = solve(team, method="milp", time_limit=60)
    assert result.status == "optimal" and result.info["shortcut"] == "subsets"
    assert result.evaluation.total_hops <= 12 and result.evaluation.feasible
    free = solve(U20, method="milp", time_limit=60)
    assert result.objective >= free.objective  # the budget binds: 42 hops without it
    assert result.objective > free.objective * (1 + 1e-6)


def test_fewest_hops_with_degree_limits_is_proven_by_the_dp():
    """``--fewest-hops``: the model's stage ran a minute unproven on this instance; the DP proves 42."""
    result = solve(U20, method="milp", time_limit=60, fewest_hops=True)
    record = result.info["fewest_hops"]
    assert record["proven"] and record["termination"] == "subsets"
    assert record["hops_after"] == result.evaluation.total_hops <= record["hops_start"]
    assert result.objective == pytest.approx(3.6811997657546502, rel=1e-9)


WIDE = make_instance("uniform", 100, seed=2, hmax=10).with_limits(default_max_degree=4)  # a table over 41 robots


def test_too_many_open_robots_are_refused():
    assert "open movable robots" in applies(WIDE, WIDE.root_index())


U20 = make_instance("uniform", 20, seed=0, hmax=10).with_limits(default_max_degree=3)


def test_the_default_command_proves_degree_limits_at_n_20_by_the_dp():
    """Uniform n = 20, d = 3, h_max 10: HiGHS ended a minute at a 10.5% gap; the DP proves it."""
    result = solve(U20, method="milp", time_limit=60)
    assert result.status == "optimal" and result.info["shortcut"] == "subsets"
    assert result.info["subsets"]["movable"] == 13
    assert result.lower_bound == pytest.approx(result.objective, rel=1e-12)
    assert evaluate(U20, result.evaluation.parent).feasible


def test_the_milp_alone_never_runs_it():
    """certify's MILP (no shortcut) is the model alone: its proof must not be the DP's."""
    inst = make_case("paper", 7, 3, 2).with_limits(default_max_degree=2)
    result = solve(inst, method="milp", shortcut=False, gomory_hu_cut=False, prune=False)
    assert "subsets" not in result.info
    assert result.objective == pytest.approx(brute_force(inst, inst.root_index())[1], rel=RTOL)


def test_without_degree_limits_the_policy_is_unchanged():
    inst = make_case("paper", 7, 3, 2)
    assert "subsets" not in solve(inst, method="milp").info


def test_a_dp_out_of_time_leaves_the_rest_of_the_policy(monkeypatch):
    from milp_topo.exact.subsets import dp

    monkeypatch.setattr(dp, "PAIRS_PER_SECOND", 1.0)  # its loops run out of pairs at once
    inst = make_case("paper", 7, 10, 4).with_limits(default_max_degree=2)
    result = solve(inst, method="milp", time_limit=30)
    assert "stopped" in result.info["subsets"]
    assert result.info.get("shortcut") != "subsets"
    assert result.objective == pytest.approx(brute_force(inst, inst.root_index())[1], rel=RTOL)


def test_a_passed_deadline_stops_it():
    with pytest.raises(TimeUp):
        solve_by_subsets(U20.normalized, U20.root_index(), deadline=Deadline.after(0.0))


def test_infeasible_limits_are_proven_infeasible_by_the_policy():
    inst = make_case("paper", 6, 0, 1).with_limits(default_max_degree=1)  # n = 6: a degree-1 tree does not exist
    result = solve(inst, method="milp")
    assert result.status == "infeasible"


@pytest.mark.parametrize("factor", [1e-9, 1e9])
def test_the_same_tree_in_any_unit(factor):
    inst = make_instance("hotspot", 16, seed=3, hmax=10).with_limits(default_max_degree=3)
    scaled = dataclasses.replace(inst, flows=inst.flows * factor)
    root = inst.root_index()
    a = solve_by_subsets(inst.normalized, root, deadline=Deadline.never())
    b = solve_by_subsets(scaled.normalized, root, deadline=Deadline.never())
    assert np.array_equal(a.parent, b.parent)
    assert b.value * scaled.flow_scale == pytest.approx(a.value * inst.flow_scale * factor, rel=1e-12)
    ra, rb = solve(inst, method="milp"), solve(scaled, method="milp")  # and the whole command
    assert ra.info["shortcut"] == rb.info["shortcut"] == "subsets"
    assert np.array_equal(ra.evaluation.parent, rb.evaluation.parent)


# ------------------------------------------------------------------ kernels
def test_cut_weights_and_linear_weights_against_their_definitions():
    rng = np.random.default_rng(3)
    m = 6
    S = rng.random((m + 3, m + 3))
    S = S + S.T
    np.fill_diagonal(S, 0.0)
    total = S.sum(axis=1)
    cut = kernels.cut_weights(np.ascontiguousarray(S[:m, :m]), total[:m])
    w = rng.random(m)
    lin = kernels.linear_weights(w)
    for X in range(1 << m):
        inside = [v for v in range(m) if X >> v & 1]
        outside = [v for v in range(m + 3) if v not in inside]
        assert cut[X] == pytest.approx(S[np.ix_(inside, outside)].sum(), abs=1e-12)
        assert lin[X] == pytest.approx(w[inside].sum(), abs=1e-12)


def _at_most(rng, size, columns, holes):
    """A random table of least traffic with at most k hops: non-increasing along k, inf where not built."""
    t = rng.random((size, columns)) * 3
    t[rng.random((size, columns)) < holes] = np.inf
    return np.minimum.accumulate(t, axis=1)


@pytest.mark.parametrize("columns", [1, 3])
def test_blocks_against_its_definition(columns):
    rng = np.random.default_rng(5 + columns)
    m = 6
    size = 1 << m
    universe = 0b101111
    T = _at_most(rng, size, columns, 0.2)
    T[0] = np.inf
    empty = np.full((size, columns), np.inf)
    empty[0] = 0.0
    one, _ = kernels.blocks(T, empty, universe, False, 1 << 40)
    two, _ = kernels.blocks(T, one, universe, False, 1 << 40)
    anyhow, _ = kernels.blocks(T, empty, universe, True, 1 << 40)

    def partitions(X):
        if X == 0:
            yield []
            return
        low = X & -X
        rest = X ^ low
        B = rest
        while True:
            for tail in partitions(rest ^ B):
                yield [B | low, *tail]
            if B == 0:
                break
            B = (B - 1) & rest

    def spread(blocks, k):
        """The least sum of the blocks' tables over the ways to share k hops among them."""
        best = np.zeros(k + 1)
        for b in blocks:
            best = np.array([min(best[j] + T[b, i - j] for j in range(i + 1)) for i in range(k + 1)])
        return best[k]

    for X in range(size):
        if X & ~universe:
            assert (one[X] == np.inf).all() and (anyhow[X] == np.inf).all()
            continue
        for k in range(columns):
            costs = [(len(p), spread(p, k)) for p in partitions(X)]
            assert one[X, k] == pytest.approx(min((c for n, c in costs if n <= 1), default=np.inf))
            assert two[X, k] == pytest.approx(min((c for n, c in costs if n <= 2), default=np.inf))
            assert anyhow[X, k] == pytest.approx(min(c for _, c in costs))


# ------------------------------------------------------------------ the method
def test_the_method_equals_the_enumeration_and_reports_its_proof():
    for seed in (3, 7, 12):
        inst = _limited(seed)
        root = inst.root_index()
        parent, cost, _ = brute_force(inst, root)
        result = solve(inst, method="subsets")
        if parent is None:
            assert result.status == "infeasible" and "subset DP" in result.reason
        else:
            assert result.status == "optimal" and result.objective == pytest.approx(cost, rel=RTOL)
            assert result.lower_bound == pytest.approx(cost, rel=RTOL)


def test_the_method_refuses_what_it_cannot_solve_in_one_line(tmp_path):
    import subprocess
    import sys

    with pytest.raises(InstanceError, match="open movable robots, more than the subset DP's 24"):
        solve(WIDE, method="subsets")
    path = tmp_path / "big.json"
    WIDE.to_json(path)
    out = subprocess.run(
        [sys.executable, "-m", "milp_topo", "solve", str(path), "--method", "subsets"], capture_output=True, text=True
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "subset DP" in out.stderr


def test_a_dp_estimated_past_its_share_is_skipped(monkeypatch):
    from milp_topo.exact.subsets import scope

    monkeypatch.setattr(scope, "PLANNED_PAIRS_PER_SECOND", 1e-12)
    inst = make_case("paper", 7, 10, 4).with_limits(default_max_degree=2)
    result = solve(inst, method="milp", time_limit=30)
    assert "skipped" in result.info["subsets"] and result.info.get("shortcut") != "subsets"
    assert result.objective == pytest.approx(brute_force(inst, inst.root_index())[1], rel=RTOL)


def test_the_pair_budget_stops_a_loop_before_the_deadline(monkeypatch):
    """The compiled loops cannot look at the clock: the deadline reaches them as a budget of pairs."""
    import time

    from milp_topo.exact.subsets import dp

    monkeypatch.setattr(dp, "PAIRS_PER_SECOND", 1.0)  # ten seconds left: a budget of ten pairs
    t0 = time.perf_counter()
    with pytest.raises(TimeUp):
        solve_by_subsets(U20.normalized, U20.root_index(), deadline=Deadline.after(10.0))
    assert time.perf_counter() - t0 < 5.0


def test_subtrees_against_its_definition_and_its_pair_budget():
    rng = np.random.default_rng(11)
    m, columns, rows = 5, 3, 2
    size = 1 << m
    cut = rng.random(size)
    below = np.stack([_at_most(rng, size, columns, 0.3) for _ in range(rows)])
    row_of = rng.integers(0, rows, m).astype(np.int64)
    may = rng.random(m) < 0.8
    hop_of = rng.integers(0, 2, m).astype(np.int64)
    universe = 0b11011
    T, pairs = kernels.subtrees(cut, below, row_of, may, hop_of, universe, m, 1 << 40)
    for X in range(1, size):
        for k in range(columns):
            options = [
                cut[X] + below[row_of[v], X ^ (1 << v), k - hop_of[v]]
                for v in range(m)
                if X >> v & 1 and may[v] and k >= hop_of[v]
            ]
            want = min(options, default=np.inf) if not X & ~universe else np.inf
            assert T[X, k] == want
    assert pairs > 0
    # Out of pairs it stops at once and says so (the clock then raises TimeUp).
    _, few = kernels.subtrees(cut, below, row_of, may, hop_of, universe, m, 0)
    assert 0 < few < pairs
