"""The placement search's bounds and shortcuts (``models/bnb.md`` sections 2b and 3e), held to enumeration.

For every stay set of small instances (hotspot traffic, where the split pays, and
paper-style and sparse ones; budgets 1..unlimited), random walks through the
placement search check, at every state, that its bound, with the stay set's split
and without it, is below every feasible labelled tree that the state can still
become.  The memo of least cuts gives the values the flows give; a memo of another
requirement matrix is refused; the bnb's descent ends where no swap of a node with
its parent, hung anywhere, and no move of siblings under a sibling improves.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from milp_topo import evaluate
from milp_topo.core.contract.result import Deadline
from milp_topo.core.tree.parent_array import is_rooted_tree, prufer_to_edges, root_tree
from milp_topo.exact.bnb import flows
from milp_topo.exact.bnb.descent import descend
from milp_topo.exact.bnb.placement import Placement
from milp_topo.exact.bnb.problem import Problem
from milp_topo.exact.bnb.shares import shared_stay_detail
from milp_topo.exact.bnb.state import Search
from milp_topo.exact.bnb.staysets import enumerate_stay_sets, forced_of
from milp_topo.generators.patterns import make_instance
from tests.cases import make_case

NEVER = Deadline.never()

HOTSPOT = [(n, h, seed) for n in (5, 6) for h in (1, 2, 3) for seed in range(3)]
OTHER = [(gen, n, h, seed) for n in (5, 6) for h in (1, 3, None) for gen in ("paper", "sparse") for seed in (0, 1)]


def _trees(inst, root):
    """Every feasible labelled tree rooted at ``root``: (parent array, evaluation)."""
    n = inst.n
    for seq in itertools.product(range(n), repeat=n - 2):
        parent = root_tree(n, prufer_to_edges(list(seq), n), root)
        ev = evaluate(inst, parent)
        if ev.feasible:
            yield np.asarray(parent), ev


def _can_become(pl: Placement, parent: np.ndarray, ev) -> bool:
    """Whether the search can still reach this tree from the placement state ``pl``.

    The non-moving set is the stay set; every placed node has its parent; a closed
    node has no child that is not placed yet; the current node's refused candidates
    are not its children.
    """
    if not np.array_equal(ev.nonmoving, pl.stay):
        return False
    placed = np.flatnonzero(pl.placed)
    if not np.array_equal(parent[placed], pl.parent[placed]):
        return False
    unplaced = ~pl.placed
    if pl.closed[parent[unplaced]].any():
        return False
    if pl.qi < len(pl.queue):
        cur = pl.queue[pl.qi]
        if (pl.excluded & (parent == cur)).any():
            return False
    return True


def _walk(inst, seed: int, walks: int = 4) -> tuple[int, int]:
    """Random walks through every stay set's placement search; returns (states checked, with a split)."""
    r = inst.root_index()
    prob = Problem(inst, r)
    trees = list(_trees(inst, r))
    rng = np.random.default_rng(seed + 100 * inst.n)
    checked = with_split = 0
    for stay in enumerate_stay_sets(prob, forced_of(prob)):
        _, shares = shared_stay_detail(prob, stay, ~stay, NEVER, steps=3, grid=4)
        for t in (shares, np.ones_like(shares), None):
            for _ in range(walks):
                pl = Placement(prob, stay, Search(prob, NEVER), ~stay, t)
                while pl.n_placed < prob.n and pl.qi < len(pl.queue):
                    inside = [ev.cost for parent, ev in trees if _can_become(pl, parent, ev)]
                    if inside:
                        best = min(inside) * (1 + 1e-12)
                        assert pl.bound() <= best, (stay.tolist(), pl.parent.tolist(), t)
                        checked += 1
                        with_split += pl.split is not None
                    pl._branch(bool(rng.random() < 0.5))
    return checked, with_split


@pytest.mark.parametrize(("n", "h", "seed"), HOTSPOT)
def test_the_placement_bound_with_the_split_is_below_every_tree_it_can_become(n, h, seed):
    _walk(make_instance("hotspot", n, seed=seed, hmax=h).normalized, seed)


def test_the_hotspot_walks_check_states_and_use_the_split():
    totals = [_walk(make_instance("hotspot", n, seed=seed, hmax=h).normalized, seed, walks=1) for n, h, seed in HOTSPOT]
    assert sum(c for c, _ in totals) >= 100
    assert sum(s for _, s in totals) >= 50


@pytest.mark.parametrize(("gen", "n", "h", "seed"), OTHER)
def test_the_placement_bound_is_below_every_tree_it_can_become(gen, n, h, seed):
    inst = make_case(gen, n, h, seed, density=0.4, unlimited_share=0.2).normalized
    _walk(inst, seed, walks=2)


def _below_check(inst, seed: int, monkeypatch) -> int:
    """Section 3i on random walks: every unplaced robot below an unplaced ``x`` in a tree the state can
    become is one ``Placement._below`` lets hang below ``x``.  Returns the (x, y) pairs checked."""
    seen = []
    real = Placement._below

    def recorded(self, *args):
        seen.append(real(self, *args))
        return seen[-1]

    monkeypatch.setattr(Placement, "_below", recorded)
    r = inst.root_index()
    prob = Problem(inst, r)
    trees = list(_trees(inst, r))
    rng = np.random.default_rng(seed + 100 * inst.n)
    checked = 0
    for stay in enumerate_stay_sets(prob, forced_of(prob)):
        for _ in range(3):
            pl = Placement(prob, stay, Search(prob, NEVER), ~stay, None)
            while pl.n_placed < prob.n and pl.qi < len(pl.queue):
                seen.clear()
                if np.isfinite(pl.bound()) and seen:
                    below = seen[-1]
                    for parent, ev in trees:
                        if not _can_become(pl, parent, ev):
                            continue
                        for y in np.flatnonzero(~pl.placed):
                            x = parent[y]
                            while not pl.placed[x]:
                                assert below[x, y], (stay.tolist(), pl.parent.tolist(), parent.tolist(), x, y)
                                checked += 1
                                x = parent[x]
                pl._branch(bool(rng.random() < 0.5))
    return checked


def test_what_may_hang_below_a_mover_holds_every_tree_the_state_can_become(monkeypatch):
    """The sets below an unplaced robot, depth-aware, held to enumeration on hotspot and other cases."""
    cases = [make_instance("hotspot", n, seed=seed, hmax=h).normalized for n, h, seed in HOTSPOT[::2]]
    cases += [make_case(gen, n, h, seed, density=0.4, unlimited_share=0.2).normalized for gen, n, h, seed in OTHER[::3]]
    assert sum(_below_check(inst, i, monkeypatch) for i, inst in enumerate(cases)) >= 200


def test_the_depths_below_a_mover_prove_hotspot_n_100_h10_seed_4():
    """Section 3i: hotspot n = 100, h 10, seed 4 stopped 0.0028% short after a minute (the root 0.010%
    short, the cut bound of the light pairs); with the sets below a mover depth-aware the probe refuses
    every heavy link of a tree below the cutoff and the search ends at once."""
    from milp_topo import solve

    inst = make_instance("hotspot", 100, seed=4, hmax=10)
    sol = solve(inst, method="bnb", shortcut=False, time_limit=60)
    assert sol.termination == "proven"
    assert sol.info["bnb_nodes"]["explored"] <= 10


# ------------------------------------------------------------------ the memo
def test_least_cuts_with_a_memo_equal_the_flows_without_it():
    rng = np.random.default_rng(7)
    flows_run = 0
    for _ in range(20):
        n = int(rng.integers(6, 14))
        S = rng.random((n, n)) * (rng.random((n, n)) < 0.5)
        S = S + S.T
        np.fill_diagonal(S, 0.0)
        memo = flows.CutMemo(S)
        k = 12
        inside = rng.random((k, n)) < 0.25
        outside = (rng.random((k, n)) < 0.3) & ~inside
        plain = flows.least_cuts(S, inside, outside, NEVER)
        twice = np.concatenate([inside, inside]), np.concatenate([outside, outside])
        remembered = flows.least_cuts(S, *twice, NEVER, memo)
        assert np.array_equal(remembered, np.concatenate([plain, plain]))
        assert memo.hits >= memo.misses  # every set pair asked for twice: the second from the memo
        flows_run += memo.misses
    assert flows_run > 0  # the cases do need maximum flows


def test_a_memo_of_another_matrix_is_refused():
    S = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 3.0], [2.0, 3.0, 0.0]])
    memo = flows.CutMemo(S.copy())
    inside = np.array([[True, False, False]])
    outside = np.array([[False, False, True]])
    with pytest.raises(ValueError, match="another requirement matrix"):
        flows.least_cuts(S, inside, outside, NEVER, memo)


def test_the_memo_is_bounded():
    memo = flows.CutMemo(np.zeros((4, 4)), max_bytes=0)
    for i in range(memo.capacity + 50):
        memo.put(i.to_bytes(4, "little"), float(i))
    assert len(memo) == memo.capacity
    assert memo.get((0).to_bytes(4, "little")) is None  # the oldest went first
    assert memo.get((memo.capacity + 49).to_bytes(4, "little")) == memo.capacity + 49


# ------------------------------------------------------------------ the descent's swaps
def _swap_neighbours(parent: np.ndarray):
    """Every tree one swap of a node and its parent away, the node then hung anywhere."""
    n = len(parent)
    for v in range(n):
        p = parent[v]
        if p < 0 or parent[p] < 0:
            continue
        for w in range(n):
            trial = parent.copy()
            trial[v] = parent[p]
            trial[p] = v
            trial[v] = w
            yield trial


@pytest.mark.parametrize("seed", range(30))
def test_the_descent_ends_where_no_swap_with_a_parent_improves(seed):
    inst = make_instance(("hotspot", "uniform", "teams")[seed % 3], 7, seed=seed, hmax=(2, 3, 10)[seed % 3]).normalized
    r = inst.root_index()
    prob = Problem(inst, r)
    start = prob.pi.copy()  # Gi: feasible, no limits here
    parent, cost = descend(prob, start, prob.cost(start), NEVER)
    for trial in _swap_neighbours(parent):
        if not is_rooted_tree(trial):
            continue
        ev = evaluate(inst, trial)
        if ev.feasible:
            assert ev.cost >= cost * (1 - 1e-12), trial.tolist()


def _adoptions(parent: np.ndarray):
    """Every tree where two or more children of one node move under one of their siblings, or up under its parent."""
    for u in range(len(parent)):
        kids = np.flatnonzero(parent == u)
        targets = [*kids, parent[u]] if parent[u] >= 0 else list(kids)
        for c in targets:
            others = [k for k in kids if k != c]
            for size in range(2, len(others) + 1):
                for chosen in itertools.combinations(others, size):
                    trial = parent.copy()
                    trial[list(chosen)] = c
                    yield trial


@pytest.mark.parametrize("seed", range(30))
def test_the_descent_ends_where_no_siblings_moved_under_a_sibling_or_up_improve(seed):
    inst = make_instance(("uniform", "hotspot", "teams")[seed % 3], 7, seed=seed, hmax=(10, 3, 2)[seed % 3]).normalized
    prob = Problem(inst, inst.root_index())
    parent, cost = descend(prob, prob.pi.copy(), prob.cost(prob.pi), NEVER)
    for trial in _adoptions(parent):
        ev = evaluate(inst, trial)
        if ev.feasible:
            assert ev.cost >= cost * (1 - 1e-12), trial.tolist()


def test_the_lifted_children_prove_hotspot_n_50_h10_seed_1():
    """Hotspot n = 50, h 10, seed 1: the descent stopped 0.12% above the optimum, which lifts 12 of
    the 14 children of robot 10 up to the root, 9; the search never found it (0.139% short after a
    minute).  With the lift the descent ends at the optimum and the root bound meets it."""
    from milp_topo import solve

    inst = make_instance("hotspot", 50, seed=1, hmax=10)
    sol = solve(inst, method="bnb", shortcut=False, time_limit=60)
    assert sol.termination == "proven"
    assert sol.info["bnb_nodes"]["explored"] <= 10


# ------------------------------------------------------------------ the root probe (section 3g)
def _probe_everything(monkeypatch) -> None:
    """Probe every mover whatever the gap (section 3g's limits lifted)."""
    from milp_topo.exact.bnb import placement

    monkeypatch.setattr(placement, "PROBE_GAP", np.inf)
    monkeypatch.setattr(placement, "PROBE_HEAVY", 0.0)


def _probe_check(inst) -> int:
    """Every stay set's placement root probed against an incumbent a third of the way up its trees' costs.

    A refused link ``x`` child of ``o`` must be used by no feasible tree of the stay set that
    costs less than the cutoff.  Returns how many links were refused.
    """
    r = inst.root_index()
    prob = Problem(inst, r)
    trees = list(_trees(inst, r))
    refused = 0
    for stay in enumerate_stay_sets(prob, forced_of(prob)):
        mine = sorted(
            ((ev.cost, parent) for parent, ev in trees if np.array_equal(ev.nonmoving, stay)), key=lambda t: t[0]
        )
        if len(mine) < 2:
            continue
        cost, tree = mine[len(mine) // 3]
        _, shares = shared_stay_detail(prob, stay, ~stay, NEVER, steps=3, grid=4)
        for t in (shares, None):
            search = Search(prob, NEVER, parent=tree, cost=cost)
            pl = Placement(prob, stay, search, ~stay, t)
            pl._probe(pl.bound())
            for c, parent in mine:
                if c < search.cutoff():
                    x = np.flatnonzero(pl.refused[np.arange(prob.n), np.maximum(parent, 0)] & (parent >= 0))
                    assert not len(x), (stay.tolist(), parent.tolist(), x.tolist(), c, search.cutoff())
            refused += int(pl.refused.sum())
    return refused


def test_the_probe_refuses_no_link_of_a_tree_below_the_cutoff_on_hotspot_traffic(monkeypatch):
    """On every hotspot case; and they do refuse links (else the check would test nothing)."""
    _probe_everything(monkeypatch)
    assert sum(_probe_check(make_instance("hotspot", n, seed=seed, hmax=h).normalized) for n, h, seed in HOTSPOT) >= 20


@pytest.mark.parametrize(("gen", "n", "h", "seed"), OTHER)
def test_the_probe_refuses_no_link_of_a_tree_below_the_cutoff(monkeypatch, gen, n, h, seed):
    _probe_everything(monkeypatch)
    _probe_check(make_case(gen, n, h, seed, density=0.4, unlimited_share=0.2).normalized)


def test_the_bnb_with_probes_everywhere_finds_the_brute_force_optimum(monkeypatch):
    """Probing every mover at every placement root, from the initial tree as the only incumbent
    (no heuristic): the search still ends at the optimum enumeration finds."""
    from milp_topo import solve

    _probe_everything(monkeypatch)
    checked = 0
    for n, h, seed in HOTSPOT[::2]:
        inst = make_instance("hotspot", n, seed=seed, hmax=h)
        best = min(ev.cost for _, ev in _trees(inst, inst.root_index()))
        sol = solve(inst, method="bnb", shortcut=False, heuristic=False)
        assert sol.termination == "proven"
        assert sol.objective == pytest.approx(best, rel=1e-9, abs=1e-12)
        checked += 1
    assert checked >= 8


def test_the_probe_proves_hotspot_n_100_h10_seed_3():
    """Section 3g: hotspot n = 100, h 10, seed 3.  The root bound is 0.0029% below the optimum and the
    bound stays there until robot 62's parent is decided, 117 decisions deep: no proof in 60 s.  The
    probe refuses the heavy movers' links that no tree below the cutoff uses, and the search ends at once."""
    from milp_topo import solve

    inst = make_instance("hotspot", 100, seed=3, hmax=10)
    sol = solve(inst, method="bnb", shortcut=False, time_limit=60)
    assert sol.termination == "proven"
    assert sol.objective == pytest.approx(11.671842038638646, rel=1e-9)
    assert sol.info["bnb_nodes"]["explored"] <= 10


def test_the_probe_stops_at_the_deadline_and_leaves_the_state_as_it_was(monkeypatch):
    """A time limit bounds the probe too: past the deadline it raises TimeUp (the callers report the
    bound so far), and the state it was probing is the state it found."""
    from milp_topo.core.contract.result import TimeUp

    _probe_everything(monkeypatch)

    inst = make_instance("hotspot", 6, seed=0, hmax=3).normalized
    prob = Problem(inst, inst.root_index())
    stay = forced_of(prob)
    tree, cost = min(((p, ev.cost) for p, ev in _trees(inst, inst.root_index())), key=lambda t: t[1])
    search = Search(prob, Deadline.after(0.0), parent=tree, cost=cost * 1.5)
    pl = Placement(prob, stay, search, ~stay, None)
    before = (pl.placed.copy(), pl.parent.copy(), pl.deg.copy(), pl.known, list(pl.queue))
    with pytest.raises(TimeUp):
        pl._probe(0.0)
    after = (pl.placed, pl.parent, pl.deg, pl.known, pl.queue)
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))
    assert not pl.refused.any()
