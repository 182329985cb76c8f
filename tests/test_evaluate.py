"""The one evaluator: PROBLEM.md sections 2-3, facts 4 and 5, and the paper's example."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from milp_topo.core.instance.instance import Instance, InstanceError, read_instance, read_tree
from milp_topo.core.tree.evaluate import (
    evaluate,
    format_label,
    label_distance,
    prefix_labels,
    traffic,
    traffic_by_pairs,
)
from milp_topo.core.tree.parent_array import (
    ancestor_matrix,
    depths,
    random_tree_edges,
    root_tree,
    subtree_cut_flows,
    tree_distances,
)
from milp_topo.core.tree.state import TreeState


def random_case(n: int, seed: int, *, budget=None):
    rng = np.random.default_rng(seed)
    flows = rng.random((n, n)) * (rng.random((n, n)) < 0.6)
    np.fill_diagonal(flows, 0)
    inst = Instance.create(
        list(range(n)), random_tree_edges(n, rng), flows=flows, default_budget=budget, root=int(rng.integers(n))
    )
    final = root_tree(n, random_tree_edges(n, rng), inst.root_index())
    return inst, final


cases = st.tuples(st.integers(1, 12), st.integers(0, 10**6))


def test_paper_example_matches_the_papers_text(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    edges, _ = read_tree(paper_final_path, inst)
    ev = evaluate(inst, edges)
    assert [format_label(ev.initial_labels[inst.resolve(v)]) for v in "ABCDEF"] == [
        "0",
        "0.1",
        "0.2",
        "0.1.1",
        "0.1.1.1",
        "0.2.1",
    ]
    moves = {m["node"]: m for m in ev.moves()}
    assert set(moves) == {"D", "E"}
    assert moves["D"] == {
        "node": "D",
        "anchor": "C",
        "anchor_label": "0.2",
        "initial_label": "0.1.1",
        "desired_label": "0.2.2",
        "hops": 2,
    }
    assert moves["E"] == {
        "node": "E",
        "anchor": "C",
        "anchor_label": "0.2",
        "initial_label": "0.1.1.1",
        "desired_label": "0.2.2.1",
        "hops": 4,
    }
    assert ev.feasible and ev.label_ids()["F"] == "0.2.1"


def test_identity_tree_moves_nobody():
    inst, _ = random_case(9, 3)
    ev = evaluate(inst, inst.initial_parent(inst.root_index()))
    assert ev.nonmoving.all() and ev.total_hops == 0 and ev.cost == ev.initial_cost and ev.feasible


@settings(max_examples=60, deadline=None)
@given(cases)
def test_edge_form_equals_pair_form(case):
    inst, final = random_case(*case)
    assert traffic(inst, final) == pytest.approx(traffic_by_pairs(inst, final), rel=1e-12, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(cases)
def test_eq2_label_distance_is_the_path_length(case):
    inst, final = random_case(*case)
    ev = evaluate(inst, final)
    dist = tree_distances(inst.n, ev.final_edges)
    for a in range(inst.n):
        for b in range(inst.n):
            assert label_distance(ev.labels[a], ev.labels[b]) == dist[a, b]
            assert label_distance(ev.initial_labels[a], ev.initial_labels[b]) == inst.gi_distances[a, b]


@settings(max_examples=60, deadline=None)
@given(cases)
def test_moving_set_anchors_and_labels(case):
    inst, final = random_case(*case)
    ev = evaluate(inst, final)
    pi = ev.initial_parent
    r = ev.root_index
    z = ancestor_matrix(final)
    for v in range(inst.n):
        if v == r:
            assert ev.nonmoving[v]
            continue
        p = final[v]
        # N: closed under the Gf parent, same parent as in Gi, and largest such set.
        assert ev.nonmoving[v] == (ev.nonmoving[p] and pi[v] == p)
        if not ev.nonmoving[v]:
            a = ev.anchor[v]
            assert ev.nonmoving[a] and z[a, v] and a != v
            # nearest: every node strictly between a and v in Gf moves
            u = final[v]
            while u != a:
                assert not ev.nonmoving[u]
                u = final[u]
            # the desired label extends the anchor's label
            assert ev.labels[v][: len(ev.labels[a])] == ev.labels[a]
    # labels are unique and each extends its parent's by one suffix
    assert len(set(ev.labels)) == inst.n
    for v in range(inst.n):
        if v != r:
            assert ev.labels[v][:-1] == ev.labels[final[v]]
    # non-moving nodes keep their Gi labels
    for v in np.flatnonzero(ev.nonmoving):
        assert ev.labels[v] == ev.initial_labels[v]


@settings(max_examples=60, deadline=None)
@given(cases)
def test_fact4_nearest_nonmoving_ancestor_minimises_movement(case):
    inst, final = random_case(*case)
    ev = evaluate(inst, final)
    depth = depths(final)
    z = ancestor_matrix(final)
    for v in ev.moving_order:
        candidates = [w for w in range(inst.n) if ev.nonmoving[w] and z[w, v] and w != v]
        costs = {w: inst.gi_distances[v, w] + depth[v] - depth[w] - 2 for w in candidates}
        assert costs[ev.anchor[v]] == min(costs.values()) == ev.movement[v]


@settings(max_examples=60, deadline=None)
@given(cases)
def test_fact5_descendants_of_a_mover_move_at_least_their_distance(case):
    inst, final = random_case(*case)
    ev = evaluate(inst, final)
    zi = ancestor_matrix(ev.initial_parent)
    zf = ancestor_matrix(final)
    for v in ev.moving_order:
        for c in range(inst.n):
            if c != v and (zi[v, c] or zf[v, c]):
                assert not ev.nonmoving[c]  # every Gi- and Gf-descendant of a mover moves
            if c != v and zi[v, c]:
                assert ev.movement[c] >= inst.gi_distances[c, v]


def test_feasibility_against_budgets(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    edges, _ = read_tree(paper_final_path, inst)
    tight = inst.with_budgets({"E": 3})
    ev = evaluate(tight, edges)
    assert not ev.feasible
    assert [(x.node, x.hops, x.budget) for x in ev.violations] == [("E", 4, 3)]


def test_dotted_labels_whatever_the_suffixes():
    inst = Instance.create(list(range(12)), [(0, k) for k in range(1, 12)], root=0)
    labels = prefix_labels(inst.initial_parent(0), inst.nodes)
    assert format_label(labels[9]) == "0.9" and format_label(labels[11]) == "0.11"


def test_children_numbered_in_order_of_node_id():
    inst = Instance.create(["r", "b", "a", 3], [("r", "b"), ("r", "a"), ("r", 3)], root="r")
    labels = evaluate(inst, inst.initial_parent(0)).label_ids()
    assert labels == {"r": "0", "b": "0.3", "a": "0.2", "3": "0.1"}


def test_tree_forms_agree(paper_example_path):
    inst = read_instance(paper_example_path)
    edges = [("A", "B"), ("A", "C"), ("C", "F"), ("C", "D"), ("D", "E")]
    as_edges = evaluate(inst, edges)
    as_map = evaluate(inst, {"A": None, "B": "A", "C": "A", "D": "C", "E": "D", "F": "C"})
    as_graph = evaluate(inst, nx.Graph(edges))
    as_array = evaluate(inst, as_edges.parent)
    for ev in (as_map, as_graph, as_array):
        assert np.array_equal(ev.parent, as_edges.parent) and ev.cost == as_edges.cost


def test_evaluate_rejects_non_trees(paper_example_path):
    inst = read_instance(paper_example_path)
    with pytest.raises(InstanceError, match="not a spanning tree"):
        evaluate(inst, [("A", "B"), ("B", "A"), ("C", "D"), ("D", "E"), ("E", "F")])
    with pytest.raises(InstanceError, match="unknown node 'Z'"):
        evaluate(inst, [("A", "Z")])


def test_to_networkx_carries_traffic(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    ev = evaluate(inst, read_tree(paper_final_path, inst)[0])
    g = ev.to_networkx()
    assert sum(d["traffic"] for *_, d in g.edges(data=True)) == pytest.approx(ev.cost)
    assert g.nodes["E"]["moving"] and g.nodes["E"]["label"] == "0.2.2.1"


# ----------------------------------------------------------- parent arrays (issue 10)
@pytest.mark.parametrize(
    ("parent", "match"),
    [
        (np.array([-1, 0, 0, 2, 3, 7]), r"parent\[5\]: 7 is not a node index \(expected -1 at the root or 0..5\)"),
        (np.array([-1, 0, 0, 2, -5, 2]), r"parent\[4\]: -5 is not a node index"),
        (np.array([-1.0, 0, 0, 2, 3, 2]), r"parent\[0\]: expected integer node indices, got -1.0 \(dtype float64\)"),
        (np.array([-1, 0, 0, 2.5, 3, 2]), r"parent\[3\]: expected integer node indices, got 2.5"),
        (np.array([-1, 0, 0, 2, 3, np.nan]), r"parent\[5\]: expected integer node indices, got nan"),
        (np.array([-1, 0, 0, 2, 3]), r"parent: expected 6 entries, got 5"),
        (np.array([[-1, 0, 0, 2, 3, 2]]), r"parent: expected a one-dimensional array, got shape \(1, 6\)"),
        (np.array([-1, 0, 0, 2, 3, "x"], dtype=object), r"parent\[5\]: expected an integer node index, got 'x'"),
        (np.array([-1, 0, 0, 2, 3, True], dtype=object), r"parent\[5\]: expected an integer node index, got True"),
        (np.array([-1, 0, 0, 2, 3, -1]), r"exactly one root"),
        (np.array([-1, 0, 0, 2, 3, 5]), r"not a spanning tree: self-loop"),
    ],
)
def test_evaluate_checks_the_parent_array(paper_example_path, parent, match):
    inst = read_instance(paper_example_path)
    with pytest.raises(InstanceError, match=match):
        evaluate(inst, parent)


def test_parent_arrays_of_any_integer_dtype_are_accepted(paper_example_path):
    inst = read_instance(paper_example_path)
    ref = evaluate(inst, np.array([-1, 0, 0, 2, 3, 2]))
    for dtype in (np.int8, np.int32, np.uint16, object):
        parent = np.array([-1 if p < 0 else p for p in [-1, 0, 0, 2, 3, 2]], dtype=np.int64)
        if dtype is np.uint16:
            parent = np.array([0, 0, 0, 2, 3, 2], dtype=dtype)  # no -1: rooted at 0 by the root argument
            ev = evaluate(inst, [(inst.nodes[p], inst.nodes[v]) for v, p in enumerate(ref.parent) if p >= 0])
        else:
            ev = evaluate(inst, parent.astype(dtype))
        assert ev.cost == ref.cost and np.array_equal(ev.parent, ref.parent)


# ----------------------------------------------------------------- the tree state
@settings(max_examples=60, deadline=None)
@given(cases)
def test_tree_state_agrees_with_the_evaluation(case):
    inst, final = random_case(*case, budget=2)
    inst = inst.with_limits(default_max_degree=3, max_total_hops=inst.n)
    ev = evaluate(inst, final)
    state = TreeState(inst, final)
    assert np.array_equal(state.nonmoving, ev.nonmoving) and np.array_equal(state.anchor, ev.anchor)
    assert np.array_equal(state.movement, ev.movement) and state.cost == ev.cost
    assert state.feasible == ev.feasible
    kinds = {x.kind for x in ev.violations}
    assert bool(state.budget_violators()) == ("budget" in kinds)
    assert bool(state.degree_violators()) == ("degree" in kinds)
    assert bool(state.team_excess()) == ("team" in kinds)
    # feasible_after_move on a feasible tree answers for the moved tree
    if ev.feasible:
        for v in range(inst.n):
            if v == state.root:
                continue
            delta = state.move_deltas(v)
            for u in np.flatnonzero(np.isfinite(delta)):
                moved = state.parent.copy()
                moved[v] = u
                assert state.feasible_after_move(v, int(u)) == evaluate(inst, moved).feasible


def test_the_certifying_methods_do_not_use_the_tree_state():
    # bnb and brute force certify the heuristics: they must not share its Algorithm 1 code.
    import ast
    import inspect

    import milp_topo.exact.bnb.search as search
    import milp_topo.exact.bruteforce as brute

    for module in (search, brute):
        imported = set()
        for node in ast.walk(ast.parse(inspect.getsource(module))):
            if isinstance(node, ast.ImportFrom):
                imported.add("." * node.level + (node.module or ""))
            elif isinstance(node, ast.Import):
                imported |= {a.name for a in node.names}
        assert not {m for m in imported if "tree.state" in m or "heuristics" in m}, module.__name__


# --- the O(n^2) tree arithmetic against the obvious definitions ---------------------------


def _bfs_distances(n, edges):
    adj = [[] for _ in range(n)]
    for u, v in edges:
        adj[u].append(v)
        adj[v].append(u)
    dist = np.full((n, n), -1, dtype=np.int64)
    for s in range(n):
        dist[s, s] = 0
        queue = [s]
        for u in queue:
            for w in adj[u]:
                if dist[s, w] < 0:
                    dist[s, w] = dist[s, u] + 1
                    queue.append(w)
    return dist


@pytest.mark.parametrize("n", [1, 2, 3, 7, 40, 300])
@pytest.mark.parametrize("seed", range(3))
def test_tree_distances_and_cut_flows_match_their_definitions(n, seed):
    rng = np.random.default_rng([n, seed])
    edges = random_tree_edges(n, rng) if n > 1 else []
    np.testing.assert_array_equal(tree_distances(n, edges), _bfs_distances(n, edges))
    root = int(rng.integers(n))
    parent = root_tree(n, edges, root)
    S = rng.random((n, n)) * (rng.random((n, n)) < 0.3)
    S = S + S.T
    z = ancestor_matrix(parent).astype(float)
    expected = ((z @ S) * (1.0 - z)).sum(axis=1)  # S(sub(v), V - sub(v)) by the ancestor matrix
    expected[root] = 0.0
    np.testing.assert_allclose(subtree_cut_flows(parent, S), expected, rtol=1e-12, atol=1e-12 * max(S.sum(), 1))
    # edge form = pair form
    assert subtree_cut_flows(parent, S).sum() == pytest.approx(0.5 * (S * _bfs_distances(n, edges)).sum(), rel=1e-12)


def test_tree_distances_refuses_a_disconnected_graph():
    with pytest.raises(ValueError):
        tree_distances(4, [(0, 1), (2, 3)])
