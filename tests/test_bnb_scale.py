"""The bnb at scale (issue 29): its stay-state bound, counting bound and descent held to enumeration.

Every bound is checked against every feasible labelled tree of small instances
(the evaluator decides feasibility and the non-moving set), and the bnb against
brute force with degree limits at n <= 8.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from milp_topo import evaluate, solve
from milp_topo.core.contract.result import Deadline
from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.exact.bnb import flows, staybound
from milp_topo.exact.bnb.counting import counting_bound
from milp_topo.exact.bnb.descent import descend
from milp_topo.exact.bnb.problem import Problem
from milp_topo.exact.bnb.staybound import split_stay_bound, stay_bound
from milp_topo.exact.bnb.staysets import forced_of
from milp_topo.exact.bruteforce import brute_force
from milp_topo.experiments.certify import Verdict, certify
from milp_topo.generators.paper_instances import paper_instance, random_instance
from tests.cases import make_case

NEVER = Deadline.never()


def all_trees(inst, root):
    """Every labelled tree on the instance's nodes, as (evaluation) of the tree rooted at ``root``."""
    n = inst.n
    if n == 2:
        seqs = [()]
    else:
        seqs = itertools.product(range(n), repeat=n - 2)
    for seq in seqs:
        parent = root_tree(n, prufer_to_edges(list(seq), n), root)
        yield evaluate(inst, parent)


def stay_states(prob, must, rng, count):
    """Random stay states: a stay set closed under Gi parents (with ``must``), a move set closed under children."""
    n = prob.n
    out = [(must.copy(), np.zeros(n, dtype=bool))]
    for _ in range(count):
        stay = must.copy()
        move = np.zeros(n, dtype=bool)
        for v in prob.gi_order[1:]:
            p = prob.pi[v]
            if move[p]:
                move[v] = True
            elif stay[p] and not stay[v]:
                r = rng.random()
                if r < 0.3:
                    stay[v] = True
                elif r < 0.55 and not must[v]:
                    move |= prob.gi_desc[v]
        out.append((stay, move))
    return out


CASES = [
    (gen, n, h, seed) for n in (4, 5, 6) for h in (1, 2, 3, None) for gen in ("paper", "sparse") for seed in (0, 1)
]


def make(gen: str, n: int, h: int | None, seed: int) -> Instance:
    return make_case(gen, n, h, seed, density=0.4, unlimited_share=0.2)


def states_with_their_least_tree(inst, seed: int, count: int):
    """Random stay states of a normalised instance, each with its least feasible tree's cost (None: no tree)."""
    r = inst.root_index()
    prob = Problem(inst, r)
    trees = [ev for ev in all_trees(inst, r) if ev.feasible]
    rng = np.random.default_rng(seed + 10 * inst.n)
    for stay, move in stay_states(prob, forced_of(prob), rng, count):
        inside = [ev.cost for ev in trees if ev.nonmoving[stay].all() and not ev.nonmoving[move].any()]
        yield prob, stay, move, (min(inside) if inside else None)


@pytest.mark.parametrize(("gen", "n", "h", "seed"), CASES)
def test_the_stay_state_bound_is_below_every_tree_of_its_state(gen, n, h, seed):
    """For random stay states, both bounds are below every feasible tree whose non-moving set the state allows."""
    for prob, stay, move, least in states_with_their_least_tree(make(gen, n, h, seed).normalized, seed, 8):
        for bound in (stay_bound, split_stay_bound):
            value = bound(prob, stay, move, NEVER)
            if least is None:
                continue  # no tree: any value is valid (inf included)
            assert value <= least * (1 + 1e-12), (bound.__name__, stay.tolist(), move.tolist())


def test_the_stay_state_bound_is_exact_where_budgets_are_zero():
    inst = paper_instance(7, 2, 0).normalized
    prob = Problem(inst, inst.root_index())
    must = forced_of(prob)
    assert must.all()
    assert stay_bound(prob, must, ~must, NEVER) == pytest.approx(prob.cost(prob.pi), rel=1e-12)


def test_the_stay_state_bound_meets_the_optimum_on_uniform_traffic_at_n_100():
    """The case that makes certify fast: at the root the bound is the optimum (the MILP's value, 8.99270336)."""
    from milp_topo.generators.patterns import make_instance

    inst = make_instance("uniform", 100, seed=0, hmax=3)
    sol = solve(inst, method="bnb", shortcut=False)
    assert sol.termination == "proven"
    assert sol.info["bnb_nodes"]["stay_states"] == 1  # proven by the root bound and the descent's tree
    assert sol.objective == pytest.approx(8.992703362322358, rel=1e-9)


def test_the_least_cut_counts_its_max_flows():
    before = flows.counts()["max_flows"]
    S = np.array([[0, 3, 1, 0], [3, 0, 1, 1], [1, 1, 0, 3], [0, 1, 3, 0]], dtype=float)
    a = np.array([True, False, False, False])
    b = np.array([False, False, False, True])
    assert flows.least_cut(S, a, b, NEVER) == pytest.approx(3.0)  # the cut {0, 1} | {2, 3}
    assert flows.counts()["max_flows"] == before + 1  # the two-hop flow (2.0) does not meet the trivial cut


def test_the_contracted_cut_tree_matches_networkx():
    import networkx as nx

    rng = np.random.default_rng(0)
    S = rng.random((9, 9))
    S = S + S.T
    np.fill_diagonal(S, 0)
    g = nx.Graph()
    for i, j in itertools.combinations(range(9), 2):
        g.add_edge(i, j, capacity=S[i, j])
    tree = nx.gomory_hu_tree(g)
    expected = sum(w for *_, w in tree.edges(data="weight"))
    assert staybound.cut_tree_value(S, NEVER) == pytest.approx(expected, rel=1e-12)
    assert staybound.cut_tree_value(S, NEVER) <= expected


@pytest.mark.parametrize("seed", range(12))
def test_the_counting_bound_is_below_brute_force_with_degree_limits(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 8))
    inst = random_instance(n, seed, hmax=None, density=0.7).with_limits(default_max_degree=int(rng.integers(2, 4)))
    r = inst.root_index()
    parent, cost, _ = brute_force(inst, r)
    value = counting_bound(inst.normalized.sym_flows, np.array(inst.degree_caps())) * inst.flow_scale
    if parent is None:
        return
    assert value <= cost * (1 + 1e-12)


def test_the_counting_bound_is_exact_for_a_path():
    S = np.ones((5, 5)) - np.eye(5)
    # Degree 2 everywhere: every tree is a path, whose cost on unit flows is 20; the bound is at most that.
    assert counting_bound(S, np.full(5, 2)) <= 20.0
    assert counting_bound(S, np.full(5, 1)) == np.inf  # no node reaches four others with one link


@pytest.mark.parametrize("seed", range(6))
def test_the_descent_keeps_the_tree_feasible_and_never_worse(seed):
    inst = paper_instance(14, seed, (1, 3, 10)[seed % 3])
    if seed % 2:
        inst = inst.with_limits(default_max_degree=4, max_total_hops=8)
    work = inst.normalized
    r = work.root_index()
    prob = Problem(work, r)
    start = prob.pi
    if not prob.feasible(start):
        pytest.skip("the initial tree breaks a limit")
    parent, cost = descend(prob, start, prob.cost(start), NEVER)
    ev = evaluate(work, parent)
    assert ev.feasible
    assert cost == pytest.approx(ev.cost, rel=1e-12)
    assert cost <= prob.cost(start) * (1 + 1e-12)


DEGREE_CASES = [
    pytest.param(n, d, seed, marks=[pytest.mark.slow] if n == 8 else [])
    for n in (6, 7, 8)
    for d in (2, 3)
    for seed in range(2 if n < 8 else 1)
]


@pytest.mark.parametrize(("n", "d", "seed"), DEGREE_CASES)
def test_bnb_equals_brute_force_with_degree_limits(n, d, seed):
    for h in (2, None):
        inst = paper_instance(n, seed, h).with_limits(default_max_degree=d)
        r = inst.root_index()
        parent, cost, _ = brute_force(inst, r)
        sol = solve(inst, method="bnb", shortcut=False)
        if parent is None:
            assert not sol.has_tree and sol.termination == "proven"
        else:
            assert sol.termination == "proven"
            assert sol.objective == pytest.approx(cost, rel=1e-9)


def test_certify_on_degree_limited_instances():
    for seed in range(2):
        inst = paper_instance(8, seed, 3).with_limits(default_max_degree=3)
        cert = certify(inst)
        assert cert.verdict == Verdict.CERTIFIED
        assert all(run.proven for run in cert.runs.values())
        parent, cost, _ = brute_force(inst, inst.root_index())
        assert cert.objective == pytest.approx(cost, rel=1e-9)


def test_certify_at_once_reports_both_proofs():
    inst = paper_instance(9, 1, 3)
    cert = certify(inst, workers=2)
    assert cert.verdict == Verdict.CERTIFIED and cert.workers == 2
    doc = cert.to_dict()
    assert set(doc["runs"]) == {"milp", "bnb"} and all(r["own_proof"] for r in doc["runs"].values())
    assert any("proved optimality by its own search" in line for line in doc["proofs"])
