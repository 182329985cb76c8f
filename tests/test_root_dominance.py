"""``root="best"`` solves one root per class: the forced-root lemma against enumeration, and its use."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.bounds.nonmoving import forced_nonmoving
from milp_topo.core.bounds.root_dominance import root_classes
from milp_topo.core.contract.result import Deadline
from milp_topo.core.contract.solution import Status
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.generators.paper_instances import paper_instance, random_instance


def _trees(n):
    for seq in itertools.product(range(n), repeat=n - 2):
        yield prufer_to_edges(list(seq), n)


def _cases():
    out = [paper_instance(5, s, h) for h in (1, 2, 3) for s in range(2)]
    out += [paper_instance(6, 0, 2), random_instance(6, 2, hmax=2, density=0.5, unlimited_share=0.2)]
    out += [
        paper_instance(6, 1, 3).with_limits(max_total_hops=3),
        paper_instance(6, 2, 2).with_limits(default_max_degree=3),
    ]
    return out


@pytest.mark.parametrize("inst", _cases(), ids=lambda i: f"{i.name}-team{i.max_total_hops}-deg{i.has_degree_limits}")
def test_a_forced_root_keeps_every_tree_and_the_kept_roots_hold_the_least_optimum(inst):
    """The lemma of core/bounds/root_dominance.py and its classes, by enumeration of every labelled tree."""
    n = inst.n
    at = [[evaluate(inst, root_tree(n, edges, r)) for r in range(n)] for edges in _trees(n)]
    pairs = 0
    for r in range(n):
        forced = np.flatnonzero(forced_nonmoving(inst, r))
        for row in at:
            if row[r].feasible:
                for s in forced[forced != r]:  # feasible at s too, each robot moving as much
                    assert row[s].feasible and (row[s].movement == row[r].movement).all()
                    assert (row[s].nonmoving == row[r].nonmoving).all()
                    pairs += 1
    assert pairs > 0
    per_root = [min((row[r].cost for row in at if row[r].feasible), default=np.inf) for r in range(n)]
    classes = root_classes(inst, deadline=Deadline.never())
    assert classes.complete and sorted([*classes.kept, *classes.dominated]) == list(range(n))
    for r, s in classes.dominated.items():  # each dominated root is no better than its kept root
        assert s in classes.kept and per_root[s] <= per_root[r] * (1 + 1e-12)
    assert min(per_root[r] for r in classes.kept) == pytest.approx(min(per_root), rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_the_best_root_solves_one_root_per_class_and_is_the_least_optimum(seed):
    inst = random_instance(8, seed=seed, hmax=2)
    best = solve(inst, root="best")
    every = min(solve(inst, root=v).objective for v in inst.nodes)
    assert best.status == Status.OPTIMAL and best.objective == pytest.approx(every, rel=1e-9)
    roots = best.info["roots"]
    assert roots["dominated"] == len(root_classes(inst, deadline=Deadline.never()).dominated) > 0
    assert roots["solved"] + roots["cut_off"] + roots["skipped_by_bound"] + roots["dominated"] == inst.n


def test_heuristics_and_the_milp_alone_keep_every_root():
    """A heuristic need not find a dominated root's tree at the root above it; certify's MILP shares no reduction."""
    inst = random_instance(8, seed=1, hmax=2)
    assert root_classes(inst, deadline=Deadline.never()).dominated
    assert solve(inst, root="best", method="local").info["roots"]["dominated"] == 0
    alone = solve(inst, root="best", shortcut=False, gomory_hu_cut=False, prune=False)
    assert alone.info["roots"]["dominated"] == 0


def test_a_passed_deadline_keeps_every_root():
    inst = random_instance(8, seed=1, hmax=2)
    classes = root_classes(inst, deadline=Deadline.after(0))
    assert not classes.complete and classes.kept == tuple(range(inst.n)) and not classes.dominated


def test_a_preferred_root_is_kept_for_its_class():
    """A root already solved stands for its class when the class is a sink (it is the same problem)."""
    inst = random_instance(8, seed=1, hmax=2)
    plain = root_classes(inst, deadline=Deadline.never())
    forced = [set(np.flatnonzero(forced_nonmoving(inst, r)).tolist()) for r in range(inst.n)]
    same = [(r, s) for r, s in plain.dominated.items() if s in forced[r] and r in forced[s]]
    assert same  # on this instance some roots are the kept root's own problem
    r, s = same[0]
    moved = root_classes(inst, deadline=Deadline.never(), prefer=[r])
    assert r in moved.kept and s in moved.dominated and len(moved.kept) == len(plain.kept)


def test_the_text_says_how_the_roots_were_settled():
    from milp_topo.cli.solution_text import format_solution

    inst = random_instance(8, seed=1, hmax=2)
    text = format_solution(solve(inst, root="best"))
    line = next(x for x in text.splitlines() if x.startswith("roots"))
    dominated = len(root_classes(inst, deadline=Deadline.never()).dominated)
    assert "best of 8:" in line and f"{dominated} contained in another root's problem" in line
    assert not any(x.startswith("roots") for x in format_solution(solve(inst)).splitlines())


@pytest.mark.parametrize("kind", ["uniform", "hotspot", "teams"])
@pytest.mark.parametrize("hmax", [1, 3, 10])
@pytest.mark.parametrize("seed", range(3))
def test_the_numpy_closure_gives_scipys_classes(monkeypatch, kind, hmax, seed):
    """The closure (no scipy import) against scipy's strong components on the same forced sets."""
    from milp_topo.core.bounds import root_dominance
    from milp_topo.generators.patterns import make_instance

    inst = make_instance(kind, 40, seed=seed, hmax=hmax)
    if seed == 2:
        inst = inst.with_limits(max_total_hops=6)
    prefer = [inst.root_index()]
    by_closure = root_dominance.root_classes(inst, deadline=Deadline.never(), prefer=prefer)
    monkeypatch.setattr(root_dominance, "CLOSURE_MAX_GROUPS", 0)
    by_scipy = root_dominance.root_classes(inst, deadline=Deadline.never(), prefer=prefer)
    assert by_closure.kept == by_scipy.kept
    assert set(by_closure.dominated) == set(by_scipy.dominated)
    # the root each dominated root maps to may differ (any sink class it reaches will do):
    # it must be kept and reached by a chain of forced roots (the lemma, applied along it)
    forced = [set(np.flatnonzero(forced_nonmoving(inst, r)).tolist()) for r in range(inst.n)]
    for r, s in by_closure.dominated.items():
        seen, todo = {r}, [r]
        while todo:
            for x in forced[todo.pop()] - seen:
                seen.add(x)
                todo.append(x)
        assert s in by_closure.kept and s != r and s in seen
