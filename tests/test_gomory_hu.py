"""The Gomory-Hu bound (PROBLEM.md fact 2): our cut tree is optimal with unlimited budgets."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from milp_topo.core.bounds.gomory_hu import gomory_hu, gusfield_cut_tree
from milp_topo.core.instance.instance import read_ocst
from milp_topo.core.tree.evaluate import traffic
from milp_topo.core.tree.parent_array import root_tree
from milp_topo.exact.bruteforce import brute_force
from milp_topo.generators.paper_instances import paper_instance, random_instance

from .conftest import OCST


def test_our_tree_is_optimal_where_float_min_cuts_mislead():
    # paper_instance(6, 6, None): a tree built from float min-cut sides costs 1.638377 here;
    # the optimum (brute force) is the star at node 5, 1.635882.
    inst = paper_instance(6, 6, None)
    _, best, _ = brute_force(inst, inst.root_index())
    gh = gomory_hu(inst)
    assert gh.cost == pytest.approx(best, rel=1e-12)
    assert gh.cut_sum == pytest.approx(best, rel=1e-12)
    assert traffic(inst, root_tree(6, gh.edges, 0)) == pytest.approx(best, rel=1e-12)


@pytest.mark.parametrize("seed", range(8))
def test_cut_tree_property(seed):
    inst = random_instance(9, seed, density=0.5, integer_rates=seed % 2 == 0)
    s = inst.sym_flows
    parent, weight = gusfield_cut_tree(s)
    tree = nx.Graph([(v, int(parent[v])) for v in range(1, inst.n)])
    g = nx.Graph()
    for a in range(inst.n):
        for b in range(a + 1, inst.n):
            g.add_edge(a, b, capacity=float(s[a, b]))
    for v in range(1, inst.n):
        u = int(parent[v])
        cut_value, _ = nx.minimum_cut(g, u, v)
        t2 = tree.copy()
        t2.remove_edge(u, v)
        side = nx.node_connected_component(t2, v)
        split = sum(s[a, b] for a in side for b in range(inst.n) if b not in side)
        assert weight[v] == pytest.approx(cut_value, abs=1e-9) == pytest.approx(split, abs=1e-9)


@pytest.mark.parametrize(("name", "value"), [("Raidl_20ORSTP", 17095), ("Berry_35u", 16167)])
def test_documented_ocst_optima(name, value):
    inst = read_ocst(OCST / f"{name}.txt")
    gh = gomory_hu(inst)
    assert gh.cost == pytest.approx(value) and gh.cut_sum == pytest.approx(value)


def test_gomory_hu_is_a_lower_bound_for_every_root():
    inst = random_instance(6, 3, hmax=2, density=0.6)
    gh = gomory_hu(inst).cost
    for r in range(inst.n):
        _, best, _ = brute_force(inst, r)
        assert gh <= best + 1e-12
    assert np.isclose(gomory_hu(inst).cost, gh)  # cached


def _check_cut_tree(cap: np.ndarray, parent: np.ndarray, weight: np.ndarray) -> None:
    """Every tree edge's weight is the minimum cut between its ends and the split it makes."""
    n = len(cap)
    g = nx.Graph()
    g.add_nodes_from(range(n))
    for a in range(n):
        for b in range(a + 1, n):
            if cap[a, b] > 0:
                g.add_edge(a, b, capacity=float(cap[a, b]))
    tree = nx.Graph([(v, int(parent[v])) for v in range(1, n)])
    for v in range(1, n):
        u = int(parent[v])
        cut_value, _ = nx.minimum_cut(g, u, v)
        t2 = tree.copy()
        t2.remove_edge(u, v)
        side = list(nx.node_connected_component(t2, v))
        rest = [b for b in range(n) if b not in side]
        split = float(cap[np.ix_(side, rest)].sum())
        assert weight[v] == pytest.approx(cut_value, rel=1e-12, abs=1e-15)
        assert split == pytest.approx(cut_value, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("kind", ["uniform", "hotspot", "teams", "gravity", "convergecast", "mixed"])
@pytest.mark.parametrize("seed", range(3))
def test_gusfield_makes_a_cut_tree_on_every_traffic_pattern(kind, seed):
    """Every edge of the tree is a minimum cut, and the certified flows are below the cuts."""
    from milp_topo.generators.patterns import make_instance

    cap = make_instance(kind, 12, seed=seed, hmax=None).normalized.sym_flows
    parent, weight, flows = gusfield_cut_tree(cap, certified=True)
    _check_cut_tree(cap, parent, weight)
    assert np.all(flows <= weight * (1 + 1e-12))  # certified flows: lower bounds on the cuts
