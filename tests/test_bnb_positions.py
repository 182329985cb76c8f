"""The bnb's positions bound (``models/bnb.md`` section 3j): below every tree of its stay state, and worth it."""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.contract.result import Deadline
from milp_topo.core.instance.instance import Instance
from milp_topo.exact.bnb.placement import Placement
from milp_topo.exact.bnb.positions import positions_bound
from milp_topo.exact.bnb.problem import Problem
from milp_topo.exact.bnb.staybound import split_stay_bound, stay_bound
from milp_topo.exact.bnb.staysets import forced_of
from milp_topo.generators.patterns import make_instance
from tests.cases import make_case
from tests.test_bnb_scale import states_with_their_least_tree

NEVER = Deadline.never()

# n = 4-7, budgets 1-3 and unlimited, degree limits 1-4 drawn per node (some nodes unlimited).
CASES = [
    pytest.param(gen, n, h, seed, marks=[pytest.mark.slow] if n == 7 else [])  # n = 7: 16 807 trees each
    for n in (4, 5, 6, 7)
    for h in (1, 2, 3, None)
    for gen in ("paper", "sparse")
    for seed in (0, 1)
]


def limited(gen: str, n: int, h: int | None, seed: int):
    inst = make_case(gen, n, h, seed, density=0.5, unlimited_share=0.2)
    rng = np.random.default_rng(1000 + 10 * n + seed)
    caps = [None if rng.random() < 0.15 else int(rng.integers(1, 5)) for _ in range(n)]
    if h is not None and seed == 1:
        return inst.with_limits(max_degree=caps, max_total_hops=int(rng.integers(1, n)))
    return inst.with_limits(max_degree=caps)


@pytest.mark.parametrize(("gen", "n", "h", "seed"), CASES)
def test_the_positions_bound_is_below_every_tree_of_its_state(gen, n, h, seed):
    """Random stay states of degree-limited instances: the bound is below every feasible tree the state allows."""
    for prob, stay, move, least in states_with_their_least_tree(limited(gen, n, h, seed).normalized, seed, 10):
        value = positions_bound(prob, prob.S, stay, move)
        if least is not None:
            assert value <= least * (1 + 1e-12), (stay.tolist(), move.tolist(), value, least)
        # With the bound in it, the stay-state bound stays below them too.
        for bound in (stay_bound, split_stay_bound):
            both = bound(prob, stay, move, NEVER)
            if least is not None:
                assert both <= least * (1 + 1e-12), bound.__name__


def test_the_positions_bound_is_exact_where_every_node_is_decided_and_stays():
    inst = make_case("paper", 6, 0, 0, density=0.5, unlimited_share=0.0).with_limits(default_max_degree=3).normalized
    prob = Problem(inst, inst.root_index())
    stay = np.ones(prob.n, dtype=bool)
    if not prob.feasible(prob.pi):
        pytest.skip("Gi breaks the limit")
    assert positions_bound(prob, prob.S, stay, ~stay) == pytest.approx(prob.cost(prob.pi), rel=1e-12)


def test_the_positions_bound_lifts_the_stay_bound_with_degree_limits():
    """Uniform n = 30, h_max 3, every degree at most 3: the root state's bound, 5.7% below the optimum, is 4.0% below.

    The optimum, 5.887253768641532 (user units), was proven by ``milp-topo certify`` (both methods).
    """
    inst = make_instance("uniform", 30, seed=0, hmax=3).with_limits(default_max_degree=3)
    work = inst.normalized
    prob = Problem(work, work.root_index())
    must = forced_of(prob)
    none = np.zeros(prob.n, dtype=bool)
    optimum = 5.887253768641532 / inst.flow_scale
    value = positions_bound(prob, prob.S, must, none)
    assert 0.955 * optimum < value <= optimum
    assert stay_bound(prob, must, none, NEVER) >= value


WALKS = [
    pytest.param(gen, n, h, seed, marks=[pytest.mark.slow] if n == 7 else [])
    for n in (5, 6, 7)
    for h in (1, 3, None)
    for gen in ("paper", "sparse")
    for seed in (0, 1)
]


@pytest.mark.parametrize(("gen", "n", "h", "seed"), WALKS)
def test_the_placement_bound_with_degree_limits_is_below_every_tree_it_can_become(gen, n, h, seed, monkeypatch):
    """Random walks through every stay set's placement search (``tests/test_bnb_placement.py``), degree-limited.

    The positions bound is checked alone too, so that a larger cut bound cannot hide it.
    """
    from tests.test_bnb_placement import _walk

    fired = []
    original = Placement._positions_bound

    def alone(self, *args):
        value = original(self, *args)
        fired.append(value)
        return value

    monkeypatch.setattr(Placement, "_positions_bound", alone)
    monkeypatch.setattr(Placement, "_cut_bound", lambda self, *args: 0.0)
    inst = limited(gen, n, h, seed).normalized
    _walk(inst, seed, walks=2 if n < 7 else 1)
    if n == 6 and h == 3 and seed == 0:
        assert fired  # the walks reach the bound


def test_the_positions_bound_cuts_the_placement_search():
    """Uniform n = 14, h_max 10, d 3: proven; the bnb explored 38 965 placement states without the bound, 2 812 with."""
    inst = make_instance("uniform", 14, seed=0, hmax=10).with_limits(default_max_degree=3)
    sol = solve(inst, method="bnb", time_limit=120)
    assert sol.termination == "proven"
    assert sol.objective == pytest.approx(3.1517469570479038, rel=1e-9)
    assert sol.info["bnb_nodes"]["explored"] < 10_000


@pytest.mark.slow
def test_the_positions_bound_cuts_the_placement_search_at_n_30():
    """Uniform n = 30, h_max 3, d 3: the bnb proves the optimum; without the bound it explored 308 593 states.

    With it: 7 346 (measured); held here to a tenth of the old count.
    """
    inst = make_instance("uniform", 30, seed=0, hmax=3).with_limits(default_max_degree=3)
    sol = solve(inst, method="bnb", time_limit=120)
    assert sol.termination == "proven"
    assert sol.objective == pytest.approx(5.887253768641532, rel=1e-9)
    assert sol.info["bnb_nodes"]["explored"] < 30_000


def test_the_positions_bound_gives_way_past_its_work_limit(monkeypatch):
    """Past the limit the bound is 0 (valid) at once, before any large array is built."""
    from milp_topo.exact.bnb import positions

    inst = make_instance("uniform", 30, seed=0, hmax=3).with_limits(default_max_degree=3).normalized
    prob = Problem(inst, inst.root_index())
    must = forced_of(prob)
    none = np.zeros(prob.n, dtype=bool)
    assert positions_bound(prob, prob.S, must, none) > 0
    monkeypatch.setattr(positions, "POSITIONS_MAX_WORK", 10)
    assert positions_bound(prob, prob.S, must, none) == 0.0


def test_a_forced_node_over_its_degree_limit_admits_no_tree_in_the_stay_tree(monkeypatch):
    """Robots 1-4 cannot move, so robot 0 keeps its four links in every tree: over its limit of 3.

    The stay tree (forced here by listing no stay set) started from the forced set unchecked and
    offered the initial tree, which breaks the limit (teams n = 40, h_max 3, d 3, seed 243 did so).
    """
    from milp_topo.exact.bnb import search as bnb_search
    from milp_topo.exact.bruteforce import brute_force

    monkeypatch.setattr(bnb_search, "_ENUMERATE_MAX", 0)
    rng = np.random.default_rng(3)
    inst = Instance.create(
        list(range(6)),
        [(0, 1), (0, 2), (0, 3), (0, 4), (4, 5)],
        flows=rng.random((6, 6)),
        budgets=[None, 0, 0, 0, 0, 2],
        root=0,
        default_max_degree=3,
    )
    assert brute_force(inst, 0)[0] is None
    sol = solve(inst, method="bnb", shortcut=False)
    assert not sol.has_tree and sol.termination == "proven"
    assert "node 0 keeps 4 links" in sol.reason
