"""The placement split bound (``core/bounds/placement_split.py``): its lemma tree by tree, validity, strength, units."""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from pathlib import Path

import numpy as np
import pytest

from milp_topo import read_instance, solve
from milp_topo.core.bounds.cascade import budget_aware_bound, reported_bound, split_bound
from milp_topo.core.bounds.placement_split import (
    _golden,
    _pair_distances,
    placement_split_bound,
    placement_split_detail,
    placements,
)
from milp_topo.core.bounds.placement_table import placement_lower_bounds
from milp_topo.core.bounds.split import quantile_threshold
from milp_topo.core.contract.result import Deadline
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.exact.bruteforce import brute_force
from milp_topo.generators.paper_instances import random_instance
from milp_topo.generators.patterns import make_instance

KNOWN = Path(__file__).resolve().parents[1] / "instances" / "known_optima"
RTOL = 1e-9


def _gf_distances(parent: np.ndarray) -> np.ndarray:
    n = len(parent)
    up = []
    for v in range(n):
        path = [v]
        while parent[path[-1]] >= 0:
            path.append(int(parent[path[-1]]))
        up.append({w: k for k, w in enumerate(path)})
    d = np.zeros((n, n), dtype=np.int64)
    for a in range(n):
        for b in range(n):
            d[a, b] = min(up[a][w] + k for w, k in up[b].items() if w in up[a])
    return d


def _heavy_instance(n: int, seed: int, hmax: int) -> Instance:
    """Background traffic plus a few heavy pairs sharing robots: where placements must be shared."""
    base = random_instance(n, seed, hmax=hmax, density=0.5)
    rng = np.random.default_rng([11, n, seed])
    flows = base.flows * 0.05
    hub = int(rng.integers(n))
    for other in rng.choice([v for v in range(n) if v != hub], size=min(3, n - 1), replace=False):
        flows[hub, other] += 1.0 + rng.random()
    return dataclasses.replace(base, flows=flows)


@pytest.mark.parametrize(
    ("n", "seed"), [(n, seed) for n in range(4, 7) for seed in range(3)] + [pytest.param(7, 1, marks=pytest.mark.slow)]
)
def test_every_feasible_tree_places_its_nodes_as_the_lemma_says(n, seed):
    """Each node's (anchor, depth) is one of ``placements``; ``delta`` of two placements is at most their distance."""
    inst = _heavy_instance(n, seed, hmax=(1, 2, 3)[seed])
    if seed == 2:
        inst = inst.with_limits(max_total_hops=2)
    root = inst.root_index()
    places = placements(inst, root)
    options = [set(zip(a.tolist(), depth.tolist(), strict=True)) for a, depth in places]
    checked = 0
    for seq in itertools.product(range(n), repeat=n - 2):
        parent = root_tree(n, prufer_to_edges(list(seq), n), root)
        ev = evaluate(inst, parent)
        if not ev.feasible:
            continue
        d = _gf_distances(parent)
        anchor = np.where(ev.nonmoving, np.arange(n), ev.anchor)
        depth = d[np.arange(n), anchor]
        for u in range(n):
            assert (int(anchor[u]), int(depth[u])) in options[u]
        for u, v in itertools.combinations(range(n), 2):
            pu = (anchor[u : u + 1], depth[u : u + 1])
            pv = (anchor[v : v + 1], depth[v : v + 1])
            assert _pair_distances(inst.gi_distances, pu, pv)[0, 0] <= d[u, v]
        checked += 1
    assert checked >= 1


# (n, seed, hmax, team budget): cases where the bound couples placements (a spread over some node's
# placements); n = 7 enumerates 16,807 trees per case (about 30 s on the shared machine): slow
# Cases whose table couples placements (5, 14, 2 and 6, 6, 2 did only by float noise, issue 28: their bound
# ties with the budget-aware bound at every split, and a search that took noise for gains walked off t = 0)
_PER_PLACEMENT = [
    (5, 7, 1, None),
    (5, 12, 2, None),
    (5, 18, 3, 2),
    (6, 14, 2, None),
    (6, 6, 3, 1),
    (6, 8, 1, None),
    (6, 11, 2, None),
    (6, 15, 3, 1),
    (6, 21, 1, 3),
] + [pytest.param(7, seed, h, None, marks=pytest.mark.slow) for seed, h in ((0, 2), (9, 1), (10, 2), (18, 2))]


@pytest.mark.parametrize(("n", "seed", "hmax", "hops"), _PER_PLACEMENT)
def test_per_placement_bounds_never_exceed_a_tree_with_that_placement(n, seed, hmax, hops):
    """``placement_lower_bounds``: every feasible labelled tree costs at least the bound of each of its placements."""
    inst = _heavy_instance(n, seed, hmax)
    if hops is not None:
        inst = inst.with_limits(max_total_hops=hops)
    root = inst.root_index()
    table = placement_lower_bounds(inst, root)
    assert table is not None and table.lower, "the case is chosen for a bound that couples placements"
    at = {v: table.at(v) for v in table.lower}
    for bounds in table.lower.values():
        # the outside pass is consistent with the inside one: v's best placement gives the bound itself
        assert float(bounds.min()) == pytest.approx(table.value, rel=1e-12, abs=1e-12)
    # the table is the cascade's stage's bound, in normalised units
    assert table.value * inst.flow_scale == pytest.approx(placement_split_bound(inst, root), rel=1e-12)
    checked = 0
    for seq in itertools.product(range(n), repeat=n - 2):
        parent = root_tree(n, prufer_to_edges(list(seq), n), root)
        ev = evaluate(inst, parent)
        if not ev.feasible:
            continue
        d = _gf_distances(parent)
        anchor = np.where(ev.nonmoving, np.arange(n), ev.anchor)
        depth = d[np.arange(n), anchor]
        cost = ev.cost / inst.flow_scale
        for v, bounds in at.items():
            assert bounds[int(anchor[v]), int(depth[v])] <= cost * (1 + RTOL)
        checked += 1
    assert checked >= 1


def test_per_placement_bounds_separate_placements():
    """Not vacuous: on hotspot n = 100 some placements are bounded above the best tree (they can be pruned)."""
    inst = make_instance("hotspot", 100, seed=0, hmax=10)
    root = inst.root_index()
    best = solve(inst, method="local").objective / inst.flow_scale
    table = placement_lower_bounds(inst, root)
    assert table is not None and table.lower
    assert table.value <= best * (1 + RTOL)
    assert any(float(b.max()) > best * (1 + RTOL) for b in table.lower.values())
    # kept on the memo: asked again, the same table; the normalised copy reuses the multipliers
    assert placement_lower_bounds(inst, root) is table
    again = placement_lower_bounds(inst.normalized, root)
    assert again.multipliers is table.multipliers
    assert again.value * inst.normalized.flow_scale == pytest.approx(table.value, rel=1e-12)


_SMALL = [(n, seed, hmax) for n in range(3, 8) for seed in range(5) for hmax in (0, 1, 2, 3, 10)]


@pytest.mark.parametrize(("n", "seed", "hmax"), _SMALL)
def test_never_above_brute_force(n, seed, hmax):
    plain = random_instance(n, seed, hmax=hmax, density=(0.4, 1.0)[seed % 2], unlimited_share=0.2 * (seed % 3 == 2))
    heavy = _heavy_instance(n, seed, hmax)
    for inst in (plain, heavy):
        for root in {inst.root_index(), (seed * 5) % n}:
            _, opt, _ = brute_force(inst, root)
            detail = placement_split_detail(inst, root)
            assert detail.exact
            assert detail.value <= opt * (1 + RTOL) + 1e-300
            # never below the bounds it contains: the budget-aware bound (no split) and the split bound
            assert detail.value >= budget_aware_bound(inst, root) * (1 - 1e-12)
            assert detail.value >= split_bound(inst, root)[0] * (1 - 1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_never_above_brute_force_at_n8(seed):
    inst = _heavy_instance(8, seed, hmax=1 + seed % 3)
    root = inst.root_index()
    _, opt, _ = brute_force(inst, root)
    assert placement_split_bound(inst, root) <= opt * (1 + RTOL)


@pytest.mark.parametrize("seed", range(6))
def test_never_above_brute_force_with_team_and_degree_limits(seed):
    inst = _heavy_instance(6, seed, hmax=3)
    root = inst.root_index()
    for limits in (
        {"max_total_hops": 0},
        {"max_total_hops": 1},
        {"max_total_hops": 3},
        {"default_max_degree": 2},
        {"max_total_hops": 2, "default_max_degree": 3},
    ):
        limited = inst.with_limits(**limits)
        _, opt, _ = brute_force(limited, root)
        if math.isfinite(opt):
            assert placement_split_bound(limited, root) <= opt * (1 + RTOL)


def test_the_brute_method_agrees_on_a_coupled_instance():
    """The docstring's example: robot 3 comes next to one heavy partner, not both; the bound is the optimum."""
    inst = Instance.create(
        list(range(5)),
        [(1, 0), (2, 0), (3, 0), (4, 2)],
        flows={(3, 4): 1.0, (3, 1): 1.0},
        budgets={2: 1, 3: 1, 4: 1},
        root=0,
    )
    sol = solve(inst, method="brute", root=0)
    # the cascade before its gap-only stage (a target already met skips it) is 10% short;
    # the stage itself, which the cascade runs when a gap is left, is the optimum
    assert reported_bound(inst, 0, target=-math.inf).value < sol.objective * (1 - 0.1)
    assert placement_split_bound(inst, 0) == pytest.approx(sol.objective, rel=1e-12)
    assert reported_bound(inst, 0, target=sol.objective * 1.5).source == "placement_split"


def test_never_above_the_known_optima():
    files = sorted(KNOWN.glob("*.json"))
    assert len(files) >= 60
    for path in files:
        inst = read_instance(path)
        known = inst.meta["known_optimum"]["objective"]
        if known is None:  # proven infeasible: every value is a valid bound
            continue
        root = inst.root_index()
        assert placement_split_bound(inst, root) <= float(known) * (1 + RTOL) + 1e-300, path.name


class _AfterChecks(Deadline):
    """A deadline that passes at its ``k``-th look (the clock plays no part)."""

    def __init__(self, k: int):
        super().__init__(time.perf_counter() + 1e6)
        object.__setattr__(self, "left", [k])  # a Deadline is frozen: the count is a mutable cell

    def expired(self) -> bool:
        self.left[0] -= 1
        return self.left[0] < 0


def test_valid_wherever_a_deadline_stops_it():
    inst = make_instance("hotspot", 40, seed=0, hmax=10)
    root = inst.root_index()
    full = placement_split_detail(inst, root)
    assert full.exact and full.value <= 5.7253 * (1 + 1e-5)  # the proven optimum (bench_traffic.md)
    for passed in (Deadline.after(0.0), _AfterChecks(0)):  # passed before the start: 0 is a valid bound
        cut = placement_split_detail(inst, root, deadline=passed)
        assert cut.value == 0.0 and not cut.exact
    values = []
    for k in (1, 2, 3, 5, 8, 13, 30, 60, 120, 240, 480):
        cut = placement_split_detail(inst, root, deadline=_AfterChecks(k))
        assert cut.value <= full.value * (1 + 1e-12)
        if not cut.exact:
            values.append(cut.value)
    assert values, "some deadline cut it short"
    assert min(values) < full.value


def test_a_real_deadline_is_kept():
    inst = make_instance("hotspot", 200, seed=0, hmax=10)
    root = inst.root_index()
    start = time.perf_counter()
    value = placement_split_bound(inst, root, deadline=Deadline.after(0.5))
    assert time.perf_counter() - start < 2.0
    assert 0.0 <= value <= 9.91343 * (1 + 1e-5)


@pytest.mark.parametrize("factor", [1e-9, 1e9, 3.0, 7.0])
def test_the_unit_does_not_change_the_bound(factor):
    for inst in (make_instance("hotspot", 40, seed=1, hmax=10), _heavy_instance(7, 1, 2)):
        root = inst.root_index()
        base = placement_split_bound(inst, root)
        scaled = dataclasses.replace(inst, flows=inst.flows * factor)
        assert placement_split_bound(scaled, root) == pytest.approx(base * factor, rel=1e-9)


def _plateau_search(slope: float) -> tuple[list[float], np.ndarray, float]:
    """:func:`_golden` on ``1 + min(t, 0.5)``, flat from 0.5 on, with float-sized noise ``slope * t`` added."""
    seen = []

    def value(t):
        seen.append(float(t[0]))
        return 1.0 + min(float(t[0]), 0.5) + slope * float(t[0])

    best_t, best_f = _golden(value, np.zeros(1), value(np.zeros(1)), 0, Deadline.never())
    return seen, best_t, best_f


def test_the_line_search_breaks_ties_the_same_way_whatever_the_noise():
    """Issue 28: flat stretches are common, and their values differ in the last digits with the unit.

    With ``>`` the noise chose the path and the point kept (noise rising along the flat
    stretch kept its last point, falling noise its first); ties now go one way.
    """
    runs = [_plateau_search(slope) for slope in (1e-13, -1e-13, 0.0)]
    for seen, best_t, best_f in runs:
        assert seen == runs[0][0]
        assert best_t.tolist() == runs[0][1].tolist()
        assert best_f == pytest.approx(1.5, rel=1e-12)
    seen, best_t, _ = runs[0]
    assert best_t[0] == next(x for x in seen if x >= 0.5)  # the first point seen on the flat stretch


def test_heavy_pairs_are_the_same_set_in_every_unit():
    """A quantile interpolated between two close flows fell on one side of the lower at x1, the other at x3.

    Twenty flows a few ulps apart; the 0.95 quantile lies between the two largest, so
    exactly one is heavy in every unit (numpy's linear interpolation took two at x3).
    """
    ulps = [0, 13, 31, 62, 66, 78, 82, 100, 139, 144, 159, 175, 211, 219, 239, 249, 249, 279, 281, 292]
    flows = 1.5 + np.spacing(1.5) * np.array(ulps, dtype=float)
    for factor in (1.0, 3.0, 7.0, 1e6, 1e-3):
        scaled = flows * factor
        heavy = scaled >= quantile_threshold(scaled, 0.95)
        assert heavy.tolist() == [False] * 19 + [True], factor


def test_stronger_than_the_split_bound_on_hotspot_traffic():
    """n = 100: the split bound is 1.28% below local's tree (4.95266); this bound comes within 0.1%."""
    inst = make_instance("hotspot", 100, seed=0, hmax=10)
    root = inst.root_index()
    local = solve(inst, method="local", root=inst.root).objective
    split = split_bound(inst, root)[0]
    value = placement_split_bound(inst, root)
    assert split < local * (1 - 0.01)
    assert local * (1 - 1e-3) < value <= local * (1 + RTOL)


@pytest.mark.slow
def test_hotspot_n200_within_a_tenth_of_a_percent_of_the_proven_optimum():
    """The proven optimum 9.91343 (milp, models/bounds.md 3b); the split bound is 9.8108 there."""
    inst = make_instance("hotspot", 200, seed=0, hmax=10)
    root = inst.root_index()
    value = placement_split_bound(inst, root)
    assert 9.91343 * (1 - 1e-3) < value <= 9.91343 * (1 + 1e-5)


@pytest.mark.parametrize("seed", range(4))
def test_nodes_with_too_many_placements_are_left_to_their_least_distance(seed, monkeypatch):
    """Large budgets: a node over the placement limit gets ``L`` on its pairs; still valid, never below the split."""
    import milp_topo.core.bounds.placement_split as strong

    inst = _heavy_instance(7, seed, hmax=3)
    root = inst.root_index()
    _, opt, _ = brute_force(inst, root)
    full = placement_split_bound(inst, root)
    built = []

    class Recorded(strong.Coupled):
        """The bound's placement model, kept so that the test sees which nodes it left to ``L``."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            built.append(self)

    monkeypatch.setattr(strong, "Coupled", Recorded)
    monkeypatch.setattr(strong, "_MAX_PLACEMENTS", 6)
    over = {u for u, p in enumerate(placements(inst, root, limit=6)) if p is None}
    assert over
    loose = placement_split_detail(inst, root)
    # the patched limit is the one the bound used: exactly those nodes were left to L
    assert len(built) == 1 and set(built[0].loose.tolist()) == over
    assert loose.exact and loose.value <= opt * (1 + RTOL)
    assert loose.value >= split_bound(inst, root)[0] * (1 - 1e-12)
    assert full <= opt * (1 + RTOL)


def test_unlimited_budgets_leave_every_movable_node_to_l_and_the_optimum_is_gomory_hu():
    """Every budget unlimited: the optimum is the Gomory-Hu value (fact 2); nearly no placements are built."""
    from milp_topo import gomory_hu

    inst = make_instance("hotspot", 100, seed=0, hmax=None)
    root = inst.root_index()
    places = placements(inst, root, limit=4096)
    assert sum(p is None for p in places) >= 0.9 * (inst.n - 1)  # nearly every node but the root
    value = placement_split_bound(inst, root)
    assert value <= gomory_hu(inst).cost * (1 + RTOL)
    assert value >= budget_aware_bound(inst, root) * (1 - 1e-12)
