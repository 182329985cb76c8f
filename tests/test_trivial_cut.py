"""The trivial-cut shortcut of Gusfield's program: its flow is a flow, and the tree it makes is a cut tree."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from milp_topo.core.bounds import trivial_cut as tc_module
from milp_topo.core.bounds.gomory_hu import gusfield_cut_tree
from milp_topo.core.bounds.trivial_cut import IntegerCapacities, trivial_cut_flow
from milp_topo.generators.patterns import make_instance

from .test_gomory_hu import _check_cut_tree


def _max_flow_units(units: np.ndarray, a: int, b: int) -> int:
    """The exact maximum flow of the integer matrix (networkx on Python integers)."""
    g = nx.Graph()
    n = len(units)
    g.add_nodes_from(range(n))
    for x in range(n):
        for y in range(x + 1, n):
            if units[x, y] > 0:
                g.add_edge(x, y, capacity=int(units[x, y]))
    return int(nx.maximum_flow_value(g, a, b))


def _random_capacity(rng: np.random.Generator, n: int, density: float) -> np.ndarray:
    cap = rng.random((n, n)) * (rng.random((n, n)) < density)
    cap = np.triu(cap, 1)
    return cap + cap.T


@pytest.mark.parametrize("seed", range(12))
def test_the_flow_never_exceeds_the_maximum_flow(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 14))
    caps = IntegerCapacities(_random_capacity(rng, n, density=float(rng.choice([0.3, 0.7, 1.0]))))
    for _ in range(6):
        a, b = (int(v) for v in rng.choice(n, size=2, replace=False))
        if caps.degree[a] > caps.degree[b]:
            a, b = b, a
        assert 0 <= trivial_cut_flow(caps, a, b) <= _max_flow_units(caps.units, a, b)


def test_dense_uniform_cuts_are_proven_by_the_short_paths():
    rng = np.random.default_rng(3)
    caps = IntegerCapacities(_random_capacity(rng, 60, density=1.0))
    proven = 0
    for a in range(1, 60):
        small, large = (a, 0) if caps.degree[a] <= caps.degree[0] else (0, a)
        left = int(caps.degree[small]) - trivial_cut_flow(caps, small, large, enough=int(caps.degree[small] * 1e-13))
        proven += 0 <= left <= caps.degree[small] * 4e-13
    assert proven >= 55


def test_the_integer_matrix_never_exceeds_the_capacities():
    rng = np.random.default_rng(5)
    cap = _random_capacity(rng, 30, density=0.8) * 1e-9
    caps = IntegerCapacities(cap)
    assert np.all(caps.units / caps.scale <= cap + 0.0)
    assert int(caps.degree.max()) < 2**61
    big = 2**61 + 1
    assert caps.to_flow(big) * caps.scale <= big


@pytest.mark.parametrize("kind", ["uniform", "teams", "mixed", "hotspot"])
@pytest.mark.parametrize("seed", range(2))
def test_gusfield_with_the_shortcut_makes_a_cut_tree(kind, seed, monkeypatch):
    cap = make_instance(kind, 24, seed=seed, hmax=None).normalized.sym_flows
    calls = []
    shortcut = tc_module.proven_trivial_cut
    monkeypatch.setattr(tc_module, "proven_trivial_cut", lambda *a: calls.append(found := shortcut(*a)) or found)
    parent, weight, flows = gusfield_cut_tree(cap, certified=True, trivial_cuts=True)
    _check_cut_tree(cap, parent, weight)
    assert np.all(flows <= weight * (1 + 1e-12))
    plain = gusfield_cut_tree(cap, trivial_cuts=False)[1]
    assert weight[1:].sum() == pytest.approx(plain[1:].sum(), rel=1e-12)
    if kind == "uniform":
        assert sum(found is not None for found in calls) >= 15  # the shortcut did the work


def test_both_sides_of_a_trivial_cut_are_used(monkeypatch):
    """Where ``s``'s partner is the smaller end, the side is every node but the partner."""
    rng = np.random.default_rng(8)
    cap = _random_capacity(rng, 40, density=1.0)
    cap[0] *= 0.2  # node 0, every node's first partner, is the smaller end
    cap[:, 0] *= 0.2
    sizes = []
    shortcut = tc_module.proven_trivial_cut

    def counted(*args):
        found = shortcut(*args)
        sizes.append(None if found is None else int(found[0].sum()))
        return found

    monkeypatch.setattr(tc_module, "proven_trivial_cut", counted)
    parent, weight = gusfield_cut_tree(cap, trivial_cuts=True)
    _check_cut_tree(cap, parent, weight)
    assert 1 in sizes and 39 in sizes
