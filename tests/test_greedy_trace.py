"""The greedy resumed from an earlier budget's steps returns what a fresh run returns (the Pareto sweep).

:func:`~milp_topo.heuristics.paper.greedy.greedy_tree` with a
:class:`~milp_topo.heuristics.paper.greedy_trace.GreedyTrace` takes the steps an
earlier run at a larger team budget made while they fit the new budget
(``greedy_trace``'s proof).  Checked against the greedy as it was written before
(kept below, unchanged, as the reference): the same tree, cost (to the bit),
attachments and work counts, on many random instances and budget sequences,
with degree limits, with states kept only every few steps, and with traces that
must not be used (another instance, a larger budget).
"""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.core.contract.result import NEVER
from milp_topo.core.tree.evaluate import evaluate, traffic
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.heuristics.paper.greedy import greedy_tree
from milp_topo.heuristics.paper.greedy_trace import GreedyTrace
from milp_topo.heuristics.paper.passive import reposition_passive
from milp_topo.heuristics.paper.selection import select_moving_nodes
from milp_topo.heuristics.paper.working import RTOL, WorkingTree, limit_mask, traffic_within

_BLOCK_ENTRIES = 1 << 30


def _reference_greedy(instance, root):
    """Algorithm 5 as it was written before the trace (every step made at every budget): the reference."""
    deadline = NEVER
    n = instance.n
    sets = select_moving_nodes(instance, root)
    tree = WorkingTree(instance, sets)
    S = instance.sym_flows
    caps = instance.budget_caps()
    unplaced = list(sets.active)
    members = np.asarray(tree.members)
    # C[u, v] = sum_{w in tree} S[u, w] * d(v, w); s[u] = sum_{w in tree} S[u, w].
    C = np.zeros((n, n))
    timed_out = False
    if unplaced:
        # in row blocks with the deadline checked between them (at n = 5000 the one
        # product took seconds unchecked)
        dist_g = tree.dist[np.ix_(members, members)].astype(float)
        block = max(1, _BLOCK_ENTRIES // max(len(members) ** 2, 1))
        for start in range(0, len(unplaced), block):
            if deadline.expired():
                timed_out = True
                break
            rows = unplaced[start : start + block]
            C[np.ix_(rows, members)] = S[np.ix_(rows, members)] @ dist_g
    s = S[:, members].sum(axis=1)
    cost = traffic_within(instance, members, tree.dist)
    evaluations = feasible_pairs = 0
    limited = instance.has_limits
    blocked = None
    attach_order: list[tuple[int, int]] = []
    while unplaced and not timed_out:
        if deadline.expired():
            timed_out = True
            break
        U = np.asarray(unplaced)
        members = np.asarray(tree.members)
        delta = C[np.ix_(U, members)] + s[U, None]
        a = tree.gprime_anchor[members]
        move = instance.gi_distances[np.ix_(U, a)] + (tree.depth[members] - tree.depth[a] - 1)[None, :]
        ok = move <= caps[U, None]
        if limited:
            ok &= limit_mask(instance, tree, U, move)
        # Order the candidates as the pseudocode loops: u by index, then v by index.
        by_u = np.argsort(U, kind="stable")
        by_v = np.argsort(members, kind="stable")
        delta, ok = delta[np.ix_(by_u, by_v)], ok[np.ix_(by_u, by_v)]
        evaluations += delta.size
        feasible_pairs += int(ok.sum())
        masked = np.where(ok, delta, np.inf)
        best = masked.min()
        if not np.isfinite(best):
            if not limited:  # impossible by Algorithm 2 (see the docstring)
                raise AssertionError("greedy: no feasible attachment left")
            ids = ", ".join(repr(instance.nodes[x]) for x in sorted(unplaced))
            blocked = f"the degree limits or the team budget leave no feasible attachment for {ids}"
            break
        flat = int(np.flatnonzero(masked.ravel() <= best + RTOL * abs(cost + best))[0])
        iu, iv = divmod(flat, masked.shape[1])
        u, v = int(U[by_u[iu]]), int(members[by_v[iv]])
        cost += float(delta[iu, iv])
        tree.attach(u, v, int(move[by_u[iu], by_v[iv]]))
        attach_order.append((u, v))
        unplaced.remove(u)
        if unplaced:
            R = np.asarray(unplaced)
            old = members
            # The new column: d(u, w) = d(v, w) + 1 for w already in the tree.
            C[R, u] = C[R, v] + s[R]
            # Existing columns gain u's term: S[r, u] * d(w, u).
            C[np.ix_(R, old)] += np.outer(S[R, u], tree.dist[u, old])
        s += S[:, u]
    par = tree.parent.copy()
    par[sets.root] = -1
    for u in unplaced:  # only when the limits blocked or time ran out: below the nearest G' ancestor
        g = int(sets.initial_parent[u])
        while not sets.kept[g]:
            g = int(sets.initial_parent[g])
        par[u] = g
    placed = reposition_passive(instance, sets, par) if blocked is None else None
    if placed is None:
        if blocked is None:
            blocked = "the degree limits or the team budget leave a passive moving node no place"
        placed = reposition_passive(instance, sets, par, limits=False)
    par = placed
    return dict(
        parent=par,
        cost=float(cost) if blocked is None and not timed_out else traffic(instance, par),
        attach_order=tuple(attach_order),
        cost_evaluations=int(evaluations),
        feasible_pairs=int(feasible_pairs),
        blocked=blocked,
        timed_out=timed_out,
    )


def _same(got, want):
    assert np.array_equal(got.parent, want["parent"])
    assert got.cost == want["cost"]  # to the bit: the same operations in the same order
    assert got.attach_order == want["attach_order"]
    assert got.cost_evaluations == want["cost_evaluations"]
    assert got.feasible_pairs == want["feasible_pairs"]
    assert got.blocked == want["blocked"] and got.timed_out == want["timed_out"]


def _instance(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 45))
    inst = paper_instance(n, seed, int(rng.choice([1, 2, 3, 5, 10])))
    if seed % 4 == 3:
        inst = inst.with_limits(default_max_degree=int(rng.integers(2, 5)))
    return rng, inst


def _hops(inst, parent):
    return int(evaluate(inst, parent).total_hops)


def _budgets(rng, inst, root):
    """None, then random drops from the unlimited greedy tree's hops down to 0."""
    out = [None]
    top = _hops(inst, greedy_tree(inst.normalized, root).parent)
    budget = top + int(rng.integers(0, 3))
    while budget >= 0 and len(out) < 12:
        out.append(budget)
        budget -= int(rng.integers(1, max(2, top // 6)))
    return out


@pytest.mark.parametrize("seed", range(50))
def test_a_resumed_greedy_is_a_fresh_one(seed):
    rng, inst = _instance(seed)
    root = inst.root_index()
    trace = GreedyTrace(max_bytes=GreedyTrace().max_bytes if seed % 2 else 1)  # odd: every state; even: replays
    for budget in _budgets(rng, inst, root):
        point = inst.with_limits(max_total_hops=budget).normalized
        _same(greedy_tree(point, root, trace=trace), _reference_greedy(point, root))


@pytest.mark.parametrize("seed", range(20))
def test_the_sweeps_own_budgets(seed):
    """The budgets a sweep visits: each the greedy tree's team hops minus one."""
    rng, inst = _instance(100 + seed)
    root = inst.root_index()
    trace, budget = GreedyTrace(), None
    for _ in range(40):
        point = inst.with_limits(max_total_hops=budget).normalized
        got = greedy_tree(point, root, trace=trace)
        _same(got, _reference_greedy(point, root))
        budget = _hops(inst, got.parent) - 1  # (the sweep repairs a tree over its budget; not needed here)
        if budget < 0:
            break


def test_a_trace_is_not_used_for_a_larger_budget_or_another_instance():
    rng, inst = _instance(7)
    root = inst.root_index()
    trace = GreedyTrace()
    small = inst.with_limits(max_total_hops=1).normalized
    _same(greedy_tree(small, root, trace=trace), _reference_greedy(small, root))
    large = inst.with_limits(max_total_hops=None).normalized
    assert not trace.fits(large, root)
    _same(greedy_tree(large, root, trace=trace), _reference_greedy(large, root))
    other = paper_instance(inst.n, 8, 3).normalized
    assert not trace.fits(other, root)
    _same(greedy_tree(other, root, trace=trace), _reference_greedy(other, root))
    assert trace.fits(other.with_limits(max_total_hops=3), root)  # the trace is now the other's


def test_the_trace_is_used():
    """A sweep's second run starts from the first one's state (not from G' again)."""
    _, inst = _instance(5)
    root = inst.root_index()
    trace = GreedyTrace()
    first = greedy_tree(inst.normalized, root, trace=trace)
    assert len(first.attach_order) > 2
    hops = _hops(inst, first.parent)
    assert hops > 1 and trace.fits(inst.with_limits(max_total_hops=hops - 1).normalized, root)
    assert trace.shared_steps(None) == len(first.attach_order)
    assert 0 < trace.shared_steps(hops - 1) < len(first.attach_order)  # resumed part-way


@pytest.mark.parametrize("seed", range(30))
def test_the_tie_break_is_the_pseudocodes_loop_order(seed):
    """The first tied pair in (u, v) order, found among the ties only, as the old reordered matrix's first."""
    from milp_topo.heuristics.paper.greedy import _first_in_loop_order

    rng = np.random.default_rng(seed)
    rows, cols = int(rng.integers(1, 9)), int(rng.integers(1, 9))
    U = rng.permutation(40)[:rows]
    members = rng.permutation(40)[:cols]
    tied = rng.random((rows, cols)) < rng.choice([0.05, 0.3, 0.9])
    tied[rng.integers(rows), rng.integers(cols)] = True
    by_u, by_v = np.argsort(U, kind="stable"), np.argsort(members, kind="stable")
    flat = int(np.flatnonzero(tied[np.ix_(by_u, by_v)].ravel())[0])
    iu, iv = divmod(flat, cols)
    assert _first_in_loop_order(tied, U, members) == (int(by_u[iu]), int(by_v[iv]))
