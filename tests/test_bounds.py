"""The fast Gomory-Hu tree: scipy max-flows refined to exact, against the exact networkx routine."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from milp_topo.core.bounds import certified_min_cut, gomory_hu, gusfield_cut_tree, gusfield_cut_tree_exact
from milp_topo.core.evaluate import traffic
from milp_topo.core.generate import paper_instance, random_instance
from milp_topo.core.trees import root_tree


def _cost(inst, parent):
    n = inst.n
    return traffic(inst, root_tree(n, [(v, int(parent[v])) for v in range(1, n)], 0))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("kind", ["paper", "integer", "sparse"])
def test_fast_tree_costs_what_the_exact_tree_costs(kind, seed):
    n = 25
    if kind == "paper":
        inst = paper_instance(n, seed, None)
    else:
        inst = random_instance(n, seed, density=0.3 if kind == "sparse" else 1.0, integer_rates=kind == "integer")
    fast, _, flows = gusfield_cut_tree(inst.sym_flows, certified=True)
    exact, _ = gusfield_cut_tree_exact(inst.sym_flows)
    cost = _cost(inst, fast)
    assert cost == pytest.approx(_cost(inst, exact), rel=1e-13, abs=1e-13)
    assert flows.sum() <= cost + 1e-13 and cost - flows.sum() <= 1e-12 * max(1.0, cost)
    gh = gomory_hu(inst)
    assert gh.cost == pytest.approx(cost, rel=1e-13) and gh.flow_bound <= gh.cost


@pytest.mark.parametrize("seed", range(5))
def test_certified_min_cut_is_a_minimum_cut(seed):
    inst = random_instance(14, seed, density=0.5)
    S = inst.sym_flows
    g = nx.Graph()
    for a in range(14):
        for b in range(a + 1, 14):
            if S[a, b] > 0:
                g.add_edge(a, b, capacity=float(S[a, b]))
    g.add_nodes_from(range(14))
    rng = np.random.default_rng(seed)
    for _ in range(5):
        s, t = (int(x) for x in rng.choice(14, size=2, replace=False))
        side, flow = certified_min_cut(S, s, t)
        value = S[np.ix_(side, ~side)].sum()
        assert side[s] and not side[t]
        reference, _ = nx.minimum_cut(g, s, t)
        assert value == pytest.approx(reference, rel=1e-9, abs=1e-12)
        assert flow <= value + 1e-15 and value - flow <= 1e-13 * max(value, 1e-300) + 1e-300


def test_no_flow_at_all_gives_a_zero_tree():
    inst = random_instance(5, 0, density=0.0)
    gh = gomory_hu(inst)
    assert gh.cost == 0.0 and len(gh.edges) == 4
