"""The second MILP stage (issue 19, item 1, ``--fewest-hops``) against enumeration.

Ground truth: ``solve(method="brute")`` gives the optimum; this file's own
enumeration of every labelled tree (Pruefer sequences, as
``milp_topo/exact/bruteforce.py`` does, with its own lean eq. 5 and limits) gives
the fewest total hops among the feasible trees of that traffic (relative 1e-9).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.contract.result import Deadline, TimeUp
from milp_topo.core.instance.instance import Instance, read_instance
from milp_topo.core.tolerances import SAME_TRAFFIC_RTOL
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.parent_array import prufer_to_edges
from milp_topo.errors import OptionError
from milp_topo.exact.milp.fewest_hops import NoTreeAtOptimum, fewest_hops, fewest_hops_stage
from milp_topo.generators.paper_instances import paper_instance, random_instance


def fewest_hops_by_enumeration(inst: Instance, root: int, optimum: float) -> int:
    """Fewest total hops over the feasible trees of traffic within SAME_TRAFFIC_RTOL of ``optimum``."""
    n = inst.n
    pi = inst.initial_parent(root).tolist()
    dist = inst.gi_distances.tolist()
    caps = inst.budget_caps().tolist()
    limited = [b is not None for b in inst.budgets]
    degree_caps = inst.degree_caps().tolist()
    team = inst.max_total_hops
    S = inst.sym_flows
    pairs = [(a, b, float(S[a, b])) for a in range(n) for b in range(a + 1, n) if S[a, b] > 0]
    limit = optimum * (1 + SAME_TRAFFIC_RTOL)
    best = None
    for seq in itertools.product(range(n), repeat=max(n - 2, 0)):
        adj: list[list[int]] = [[] for _ in range(n)]
        for u, v in prufer_to_edges(list(seq), n):
            adj[u].append(v)
            adj[v].append(u)
        if any(len(adj[v]) > degree_caps[v] for v in range(n)):
            continue
        parent, depth, anc = [-2] * n, [0] * n, [0] * n
        parent[root], anc[root] = -1, 1 << root
        order = [root]
        for u in order:
            for w in adj[u]:
                if parent[w] == -2:
                    parent[w], depth[w], anc[w] = u, depth[u] + 1, anc[u] | (1 << w)
                    order.append(w)
        stays = [False] * n
        stays[root] = True
        anchor = [-1] * n
        hops, ok = 0, True
        for v in order[1:]:
            p = parent[v]
            if stays[p] and pi[v] == p:
                stays[v] = True
                continue
            anchor[v] = a = p if stays[p] else anchor[p]
            m = dist[v][a] + depth[v] - depth[a] - 2
            hops += m
            if limited[v] and m > caps[v]:
                ok = False
                break
        if not ok or (team is not None and hops > team):
            continue
        cost = sum(s * (depth[a] + depth[b] - 2 * ((anc[a] & anc[b]).bit_count() - 1)) for a, b, s in pairs)
        if cost <= limit and (best is None or hops < best):
            best = hops
    assert best is not None
    return best


def case(k: int) -> Instance:
    """Instance number ``k`` of the 30: n = 4..7, sparse integer flows (many ties), some limits."""
    n = 4 + k % 4
    if k % 5 == 4:
        inst = paper_instance(n, k, 3)
    else:
        inst = random_instance(
            n, k, hmax=[1, 3, None][k % 3], density=[0.15, 0.3, 0.5][k % 3], integer_rates=True, unlimited_share=0.3
        )
    if k % 3 == 1:
        inst = inst.with_limits(default_max_degree=3)
    if k % 7 == 2:
        inst = inst.with_limits(max_total_hops=4)
    return inst


def test_fewest_hops_matches_enumeration_on_30_random_instances():
    fewer = 0
    for k in range(30):
        inst = case(k)
        root = inst.root_index()
        brute = solve(inst, method="brute")
        assert brute.status == "optimal"
        optimum = brute.objective
        expected = fewest_hops_by_enumeration(inst, root, optimum)
        found = fewest_hops_stage(inst, root, optimum, deadline=Deadline.never(), start=brute.evaluation.parent)
        ev = evaluate(inst, found.parent)
        assert ev.root_index == root and ev.feasible, k
        assert ev.cost <= optimum * (1 + SAME_TRAFFIC_RTOL), k
        assert found.proven and found.total_hops == ev.total_hops == expected, (k, found.total_hops, expected)
        # the solution layer's cost-neutral pass already undid brute's idle moves: never below the exact stage
        assert expected <= brute.evaluation.total_hops <= brute.info["neutral"]["hops_before"], k
        fewer += expected < brute.info["neutral"]["hops_before"]
    # The check has teeth: on several instances brute's own optimal tree moves more than needed.
    assert fewer >= 4, fewer  # 4 of these 30 (seeded)


def test_paper_example_with_degree_limit_two_needs_no_move(paper_example_path):
    inst = read_instance(paper_example_path).with_limits(default_max_degree=2)
    milp = solve(inst, method="milp")
    tree = fewest_hops(inst, 0, milp.objective, deadline=Deadline.never(), start=milp.evaluation.parent)
    assert evaluate(inst, tree).total_hops == 0
    # without degree limits the paper's desired tree is the unique optimum: its 6 hops stay
    inst = read_instance(paper_example_path)
    stage = fewest_hops_stage(inst, 0, solve(inst, method="brute").objective, deadline=Deadline.never())
    assert stage.proven and stage.total_hops == 6


def test_the_traffic_row_is_relative_to_the_unit():
    """The same fewest hops at every unit, on an instance where the traffic row decides them.

    Case 7 (n = 7) builds a model (nobody is fixed) and needs 9 hops by
    enumeration: with a traffic row in the wrong unit the stage would find the
    initial tree's 0 hops (row too loose) or no tree (row too tight).
    """
    base = case(7)
    root = base.root_index()
    expected = fewest_hops_by_enumeration(base, root, solve(base, method="brute").objective)
    assert expected > 0
    hops = set()
    for scale in (1e-9, 1.0, 1e9):
        inst = Instance.create(
            list(base.nodes),
            [(base.nodes[u], base.nodes[v]) for u, v in base.edges],
            flows=base.flows * scale,
            budgets=dict(zip(base.nodes, base.budgets, strict=True)),
            root=base.root,
            max_degree=list(base.max_degree),
            max_total_hops=base.max_total_hops,
        )
        opt = solve(inst, method="brute").objective
        stage = fewest_hops_stage(inst, root, opt, deadline=Deadline.never())
        assert stage.proven and stage.termination != "fixed", (scale, stage.termination)
        assert evaluate(inst, stage.parent).cost <= opt * (1 + SAME_TRAFFIC_RTOL), scale
        hops.add(stage.total_hops)
    assert hops == {expected}


def test_an_optimum_below_the_true_one_is_an_error():
    inst = case(5)
    opt = solve(inst, method="brute").objective
    with pytest.raises(NoTreeAtOptimum, match=r"fewest hops: no feasible tree has traffic within 1e-09 of"):
        fewest_hops(inst, inst.root_index(), opt * 0.99, deadline=Deadline.never())
    with pytest.raises(OptionError, match=r"optimum: expected a finite, non-negative traffic, got nan"):
        fewest_hops(inst, inst.root_index(), float("nan"), deadline=Deadline.never())


def test_a_start_that_is_not_optimal_is_an_error():
    inst = case(5)
    root = inst.root_index()
    opt = solve(inst, method="brute").objective
    initial = inst.initial_parent(root)
    if evaluate(inst, initial).cost <= opt * (1 + SAME_TRAFFIC_RTOL):
        pytest.skip("the initial tree is optimal here")
    with pytest.raises(OptionError, match=r"start: expected a feasible tree rooted at index"):
        fewest_hops(inst, root, opt, deadline=Deadline.never(), start=initial)


def test_an_expired_deadline_keeps_the_start_or_raises(monkeypatch):
    """Each place the stage can run out of time keeps the start, or raises ``TimeUp`` without one.

    An expired deadline stops the presolve; with the presolve let through, the
    fits-in-time check; with that let through too, HiGHS.  Each branch is shown
    taken by the termination it reports.
    """
    import milp_topo.exact.milp.fewest_hops as stage_module

    inst = case(7)
    root = inst.root_index()
    brute = solve(inst, method="brute")
    start = brute.evaluation.parent
    gone = Deadline(0.0)

    def stops_in(termination: str) -> None:
        stage = fewest_hops_stage(inst, root, brute.objective, deadline=gone, start=start)
        assert not stage.proven and stage.termination.startswith(termination), stage.termination
        assert np.array_equal(stage.parent, start) and stage.total_hops == brute.evaluation.total_hops
        with pytest.raises(TimeUp):
            fewest_hops_stage(inst, root, brute.objective, deadline=gone)

    stops_in("presolve stopped by the time limit")
    real_reduce = stage_module.reduce

    def reduce_in_time(*args, deadline, **kwargs):
        return real_reduce(*args, deadline=Deadline.never(), **kwargs)

    monkeypatch.setattr(stage_module, "reduce", reduce_in_time)
    stops_in("model not built: ")
    monkeypatch.setattr(stage_module, "misfit", lambda *args, **kwargs: None)
    stops_in("Time limit reached")


def test_every_node_forced_to_stay_gives_the_initial_tree():
    inst = case(2).with_budgets([0] * case(2).n)
    root = inst.root_index()
    opt = evaluate(inst, inst.initial_parent(root)).cost
    stage = fewest_hops_stage(inst, root, opt, deadline=Deadline.never())
    assert np.array_equal(stage.parent, inst.initial_parent(root)) and stage.proven and stage.termination == "fixed"
