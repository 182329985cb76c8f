"""The budget-aware bound's O(n^2) set-up and sparse sums equal the products they replaced (issue 25 item 2).

Reference kept here: ``A_v``, ``B_v`` and the free nodes from the product
``zi[fixed] @ cand_t`` (the hits), and the sums ``inside @ S`` and ``B_v @ S`` as dense
products; the bound computed from them equals the one computed now.
"""

from __future__ import annotations

import numpy as np
import pytest

from milp_topo.core.bounds.budget_aware import BudgetAwareBound, partial_budget_aware_bound
from milp_topo.core.bounds.nonmoving import forced_nonmoving
from milp_topo.core.contract.result import NEVER
from milp_topo.core.tree.parent_array import ancestor_matrix
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.generators.patterns import make_instance


def _case(seed: int):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 60))
    if seed % 2:
        inst = paper_instance(n, seed, int(rng.choice([1, 2, 3, 10])))
    else:
        kind = ["uniform", "hotspot", "teams", "convergecast"][seed // 2 % 4]
        inst = make_instance(kind, n, seed=seed, hmax=int(rng.choice([0, 1, 3, 10])))
    return inst, inst.root_index()


def _reference_sets(instance, root):
    """(inside, outside, free) per fixed edge, from the product as it was computed before."""
    pi = instance.initial_parent(root)
    zi = ancestor_matrix(pi)
    forced = forced_nonmoving(instance, root)
    movable = np.flatnonzero(~forced)
    fixed = np.flatnonzero(forced & (pi >= 0))
    h, dist = instance.budget_caps(), instance.gi_distances
    cand_t = (~zi[movable] & (dist[movable] <= (h[movable] + 1)[:, None])).T.astype(np.float32)
    size = cand_t.sum(axis=0)
    below = zi[fixed]
    hits = below.astype(np.float32) @ cand_t
    inside, outside = below.copy(), ~below
    inside[:, movable] = hits == size[None, :]
    outside[:, movable] = hits == 0
    return inside, outside, ~(inside | outside)


@pytest.mark.parametrize("seed", range(40))
def test_sets_equal_the_product_hits(seed):
    inst, root = _case(seed)
    aware = BudgetAwareBound(inst, root)
    inside, outside, free = _reference_sets(inst, root)
    if not aware.blocks:
        assert len(inside) == 0
        return
    got_in = np.vstack([b[1] for b in aware.blocks])
    got_out = np.vstack([b[2] for b in aware.blocks])
    assert (got_in == inside).all() and (got_out == outside).all()
    got_free = [f for b in aware.blocks for f in b[3]]
    assert all((g == np.flatnonzero(f)).all() for g, f in zip(got_free, free, strict=True))


@pytest.mark.parametrize("seed", range(40))
def test_terms_and_value_equal_the_dense_products(seed, monkeypatch):
    from milp_topo.core.bounds import budget_aware

    monkeypatch.setattr(budget_aware, "SPARSE_FROM_N", 0)  # the sparse sums at every size
    inst, root = _case(seed)
    aware = BudgetAwareBound(inst, root)
    rng = np.random.default_rng(seed)
    S = inst.normalized.sym_flows
    for R in (S, S * (rng.random(S.shape) < 0.5)):  # a part of S, as the split bound passes
        R = np.triu(R) + np.triu(R, 1).T
        _, sums, cap = aware.terms(R)
        dense = [(inside @ R, b @ R) for _, inside, b, _ in aware.blocks]
        scale = float(R.sum()) + 1e-300
        for (a_s, b_s), (a_ref, b_ref) in zip(sums, dense, strict=True):
            assert np.abs(a_s - a_ref).max(initial=0.0) <= 1e-13 * scale
            assert np.abs(b_s - b_ref).max(initial=0.0) <= 1e-13 * scale
            assert (b_s >= 0).all()
        if inst.n > 1:
            value, exact = aware._finish(R, sums, cap, NEVER)
            ref, ref_exact = aware._finish(R, dense, cap, NEVER)
            assert exact == ref_exact
            assert value == pytest.approx(ref, rel=1e-12, abs=1e-12 * scale)


def test_the_bound_of_a_known_instance_is_unchanged():
    """A generated instance past SPARSE_FROM_N: the value against the dense computation."""
    inst = make_instance("hotspot", 320, seed=3, hmax=3)
    root = inst.root_index()
    aware = BudgetAwareBound(inst, root)
    S = inst.normalized.sym_flows
    dense = [(inside @ S, b @ S) for _, inside, b, _ in aware.blocks]
    ref, _ = aware._finish(S, dense, aware._contracted(S), NEVER)
    value, exact = partial_budget_aware_bound(inst, root)
    assert exact and value == pytest.approx(ref, rel=1e-12)
