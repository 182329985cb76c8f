"""The subset DP's tables over their open robots (``exact/subsets/layout.py``, ``frontier.py``).

The lemma that lets a table drop the robots it closes is checked on every feasible
tree of small instances; the joins between tables of different rows against their
definition; and the whole DP, past the 20 movable robots it was once limited to,
against the MILP's certified optima and the default command.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.contract.result import Deadline
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.exact.subsets import kernels
from milp_topo.exact.subsets.dp import solve_by_subsets
from milp_topo.exact.subsets.frontier import divide, join, reshape
from milp_topo.exact.subsets.layout import Layout, Places, plan
from milp_topo.generators.patterns import make_instance
from tests.cases import feasible_trees, make_case


def _subtree(pi: np.ndarray, c: int) -> np.ndarray:
    """``c``'s subtree in the parent array ``pi``, as a mask over the robots."""
    n = len(pi)
    inside = np.zeros(n, dtype=bool)
    for v in range(n):
        u = v
        while u >= 0 and u != c:
            u = pi[u]
        inside[v] = u == c
    return inside


def test_every_feasible_tree_puts_a_row_of_each_layout_in_each_part():
    """In every feasible tree, the movable robots of ``c``'s part are ``done`` plus some of ``bits``.

    ``c``'s part: the robots of ``c``'s ``Gi`` subtree that stay, and the moving robots
    whose anchor (nearest staying ancestor) is in it.  Checked for every robot ``c``
    that stays, and for the partial regions (``c`` and its first ``Gi`` children), on
    every feasible tree of 16 instances (n = 5-6, budgets 1-3, degree limits 2-4).
    """
    checked = closing = with_trees = 0
    for seed in range(16):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(5, 7))
        inst = make_case("paper" if seed % 2 else "sparse", n, [1, 2, 3][seed % 3], seed)
        inst = inst.with_limits(max_degree=[int(rng.integers(2, 5)) for _ in range(n)])
        root = 0
        places = Places(inst, root)
        pi = inst.initial_parent(root)
        trees = list(feasible_trees(inst, root))
        with_trees += bool(trees)
        for ev in trees:
            for c in range(n):
                if not ev.nonmoving[c]:
                    continue
                kids = [k for k in range(n) if pi[k] == c]
                for first in range(len(kids) + 1):
                    region = np.zeros(n, dtype=bool)
                    region[c] = True
                    for k in kids[:first]:
                        region |= _subtree(pi, k)
                    here = [
                        b
                        for b, x in enumerate(places.movable)
                        if (ev.nonmoving[x] and region[x]) or (not ev.nonmoving[x] and region[ev.anchor[x]])
                    ]
                    lay = places.layout(places.at[:, region].sum(axis=1))
                    assert lay.holds(sum(1 << b for b in here)), (seed, c, first)
                    checked += 1
                    closing += lay.done != 0
    assert with_trees >= 12 and checked > 4000 and closing > 1000


def _random_layout(rng, pool: list[int], taken: int) -> Layout:
    bits = sorted(int(b) for b in rng.choice(pool, size=int(rng.integers(0, len(pool) + 1)), replace=False))
    done = sum(1 << b for b in range(12, 15) if rng.random() < 0.3 and not taken >> b & 1)
    return Layout(tuple(bits), done)


def _table(rng, lay: Layout, columns: int, holes: float) -> np.ndarray:
    t = rng.random((lay.rows, columns)) * 3
    t[rng.random((lay.rows, columns)) < holes] = np.inf
    return np.minimum.accumulate(t, axis=1)


class _Free:
    """A clock without a deadline."""

    pairs = 0

    def run(self, kernel, *args):
        out, pairs = kernel(*args, 1 << 60)
        self.pairs += int(pairs)
        return out


@pytest.mark.parametrize("seed", range(30))
def test_join_reshape_and_divide_against_their_definitions(seed):
    rng = np.random.default_rng(seed)
    columns = [1, 3][seed % 2]
    pool = list(range(6))
    F = _random_layout(rng, pool, 0)
    G = _random_layout(rng, pool, F.done)
    open_ = sorted(set(F.bits) | set(G.bits))
    closed = [b for b in open_ if rng.random() < 0.3]
    out = Layout(tuple(b for b in open_ if b not in closed), F.done | G.done | sum(1 << b for b in closed))
    f, g = _table(rng, F, columns, 0.3), _table(rng, G, columns, 0.3)
    got = join((F, f), (G, g), out, _Free())
    for X in range(out.rows):
        U = out.whole(X)
        for k in range(columns):
            best = math.inf
            for A in range(F.rows):
                for B in range(G.rows):
                    UA, UB = F.whole(A), G.whole(B)
                    if UA & UB or UA | UB != U:
                        continue
                    best = min([best] + [f[A, a] + g[B, k - a] for a in range(k + 1)])
            assert (got[1][X, k] if got is not None else math.inf) == pytest.approx(best), (X, k)
            if math.isfinite(best):
                v, U1, a = divide((F, f), (G, g), U, k)
                assert v == pytest.approx(best)
                assert f[F.local(U1), a] + g[G.local(U & ~U1), k - a] == pytest.approx(best)
    # a table carried into a region that closes some of its robots and adds others that it holds none of
    shut = sum(1 << b for b in closed if b in F.bits)
    wider = Layout(tuple(b for b in sorted(set(F.bits) | {9, 10}) if b not in closed), F.done | shut)
    moved = reshape((F, f), wider)
    for X in range(wider.rows):
        U = wider.whole(X)
        want = f[F.local(U)] if F.holds(U) else np.full(columns, np.inf)
        have = moved[1][X] if moved is not None else np.full(columns, np.inf)
        assert np.array_equal(have, want)


def test_the_join_kernel_counts_and_respects_its_pair_budget():
    rng = np.random.default_rng(4)
    F, G = Layout((0, 1, 2, 3), 0), Layout((2, 3, 4, 5), 0)
    out = Layout((0, 1, 2, 3, 4, 5), 0)
    f, g = _table(rng, F, 1, 0.0), _table(rng, G, 1, 0.0)
    clock = _Free()
    join((F, f), (G, g), out, clock)
    assert clock.pairs == 2**2 * 3**2 * 2**2  # 2^(a + b - 2o) 3^o pairs with every row finite (layout.join_pairs)
    to = np.zeros(F.rows, dtype=np.int64)
    _, pairs = kernels.join(f, g, to, to, to[: G.rows], 0, 0, out.rows, 5)
    assert pairs > 5


def _certified_by_the_milp_alone(inst) -> float:
    result = solve(inst, method="milp", shortcut=False, time_limit=120)
    assert result.status == "optimal"
    return result.objective


@pytest.mark.parametrize(
    "traffic,n,degree,movable,widest",
    [
        ("uniform", 60, 3, 32, 8),  # past the dense DP's 20 movable robots
        ("hotspot", 60, 4, 32, 8),
        ("uniform", 200, 4, 81, 10),  # past a 64-bit mask: the sets are Python integers
    ],
)
def test_past_twenty_movable_robots_it_equals_the_milp_alone(traffic, n, degree, movable, widest):
    """h_max 3: many movable robots, narrow tables; the model alone proves the same optimum."""
    seed = 1 if n == 60 else 0
    inst = make_instance(traffic, n, seed=seed, hmax=3).with_limits(default_max_degree=degree)
    root = inst.root_index()
    res = solve_by_subsets(inst.normalized, root, deadline=Deadline.never())
    assert res.movable == movable and res.info["widest"] <= widest
    ev = evaluate(inst, res.parent)
    assert ev.feasible
    assert ev.cost == pytest.approx(_certified_by_the_milp_alone(inst), rel=1e-9)


def test_the_default_command_proves_n_50_with_degree_4():
    """Uniform n = 50, d = 4, h_max 10: 31 movable robots; HiGHS ended a minute at a 2.3% gap."""
    inst = make_instance("uniform", 50, seed=0, hmax=10).with_limits(default_max_degree=4)
    result = solve(inst, method="milp", time_limit=60)
    assert result.status == "optimal" and result.info["shortcut"] == "subsets"
    assert result.info["subsets"]["movable"] == 31 and result.info["subsets"]["widest"] <= 17
    assert result.lower_bound == pytest.approx(result.objective, rel=1e-12)
    assert evaluate(inst, result.evaluation.parent).feasible


def test_the_plan_counts_at_most_what_the_dp_does():
    """The plan's pair count is an upper count of the pairs the DP's loops enumerate (its time estimate)."""
    for inst in (
        make_instance("uniform", 30, seed=0, hmax=10).with_limits(default_max_degree=3),
        make_instance("hotspot", 20, seed=1, hmax=10).with_limits(default_max_degree=3),
    ):
        root = inst.root_index()
        res = solve_by_subsets(inst.normalized, root, deadline=Deadline.never())
        p = plan(inst, root)
        assert res.info["pairs"] <= p.pairs and res.info["widest"] <= p.widest
