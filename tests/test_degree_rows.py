"""The placement rows of degree limits (``exact/milp/degree_rows.py``): valid at every tree, stronger LP, same model."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pyomo.environ as pyo
import pytest

from milp_topo.core.contract.result import NEVER
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.exact.bruteforce import brute_force
from milp_topo.exact.milp import build_model
from milp_topo.exact.milp.anchor import assemble_anchor
from milp_topo.exact.milp.highs import solve_standard_form
from milp_topo.exact.milp.presolve import reduce
from milp_topo.generators.paper_instances import paper_instance, random_instance
from milp_topo.generators.patterns import make_instance


def _trees(n, root, seed):
    """Every labelled tree on ``n`` nodes, in a seeded random order."""
    seqs = list(itertools.product(range(n), repeat=n - 2))
    for i in np.random.default_rng(seed).permutation(len(seqs)):
        yield root_tree(n, prufer_to_edges(list(seqs[i]), n), root)


CASES = [
    ("paper n=6 h=10 d=2", paper_instance(6, 1, 10).with_limits(default_max_degree=2)),
    ("paper n=7 h=3 d=3", paper_instance(7, 2, 3).with_limits(default_max_degree=3)),
    (
        "sparse n=7 h=10 d=3, some 2",
        random_instance(7, 4, hmax=10, density=0.5).with_limits(default_max_degree=3, max_degree={0: 2, 3: 2}),
    ),
    ("paper n=7 h=10 d=3 team 5", paper_instance(7, 5, 10).with_limits(default_max_degree=3, max_total_hops=5)),
]


@pytest.mark.parametrize("name,inst", CASES, ids=[c[0] for c in CASES])
def test_every_tree_within_the_limits_satisfies_the_placement_rows(name, inst):
    """Loaded from feasible trees (30 drawn from all labelled trees), each row holds and the price is exact."""
    r = inst.root_index()
    checked = moved_deep = 0
    for parent in _trees(inst.n, r, seed=len(name)):
        ev = evaluate(inst, parent)
        if not ev.feasible:
            continue
        if checked >= 30:
            break
        m = build_model(inst, r, start=parent)
        assert hasattr(m, "place") and hasattr(m, "depth_room")
        assert pyo.value(m.traffic) == pytest.approx(ev.cost, rel=1e-12, abs=1e-12)
        for con in m.component_data_objects(pyo.Constraint, active=True):
            body = pyo.value(con.body)
            assert con.lower is None or body >= pyo.value(con.lower) - 1e-9, con.name
            assert con.upper is None or body <= pyo.value(con.upper) + 1e-9, con.name
        checked += 1
        moved_deep += any(pyo.value(m.place[k]) > 0.5 and k[2] >= 2 for k in m.place)
    assert checked >= 20 and moved_deep >= 5  # trees with robots two or more levels below an anchor


def test_without_degree_limits_the_model_is_unchanged():
    inst = paper_instance(9, 0, 10)
    asm = assemble_anchor(inst.normalized, reduce(inst.normalized, inst.root_index()))
    names = {c.name for c in asm.components} | {g.name for g in asm.rows}
    assert not names & {"place", "place_def", "depth_room", "depth_branch"}


PLACEMENT = {"place", "place_def", "depth_room", "depth_branch"}


def _lp(inst, rows: bool) -> float:
    """The LP relaxation of the anchor model in normalised units, with or without the placement rows."""
    unit = inst.normalized
    asm = assemble_anchor(unit, reduce(unit, unit.root_index()))
    if not rows:
        asm.components = [c for c in asm.components if c.name not in PLACEMENT]
        asm.rows = [g for g in asm.rows if g.name not in PLACEMENT]
    form, _ = asm.standard_form()
    out = solve_standard_form(replace(form, integer=np.zeros_like(form.integer)), deadline=NEVER)
    assert out.proven
    return out.objective


def test_the_rows_raise_the_lp_bound_where_degrees_bind():
    """Uniform traffic, d = 3: the LP relaxation rises by at least 10% (measured 140.7 -> 160.0 at n = 16)."""
    inst = make_instance("uniform", 16, seed=0, hmax=10).with_limits(default_max_degree=3)
    plain, placed = _lp(inst, rows=False), _lp(inst, rows=True)
    assert placed >= plain * 1.10


def test_the_lp_with_the_rows_never_exceeds_the_optimum():
    """The LP relaxation is a lower bound: below the brute-force optimum on small degree-limited instances."""
    checked = 0
    for seed in range(12):
        inst = paper_instance(7, seed, 10).with_limits(default_max_degree=2 + seed % 2)
        parent, cost, _ = brute_force(inst, inst.root_index())
        if parent is None:
            continue
        checked += 1
        assert _lp(inst, rows=True) * inst.flow_scale <= cost * (1 + 1e-9)
    assert checked >= 6
