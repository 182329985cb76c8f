"""The direct standard form (method milp's path to HiGHS) is the same model as the Pyomo one users build.

``Assembly.standard_form`` and ``Assembly.to_pyomo`` come from the same rows; here
the Pyomo model is compiled by Pyomo's own row walk and compared with the direct
form key by key: the same columns (bounds, integrality, cost), the same objective
offset, and the same multiset of rows.  Then both are solved: the same optimum, and
``solve_milp`` (which uses the direct form) agrees with the Pyomo model's optimum.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from milp_topo import read_instance
from milp_topo.core.bounds import gomory_hu_of
from milp_topo.core.generate import paper_instance
from milp_topo.core.result import NEVER
from milp_topo.core.traffic import make_instance
from milp_topo.exact.milp import build_model
from milp_topo.exact.milp.anchor import assemble_anchor
from milp_topo.exact.milp.direct import build_direct, solve_direct
from milp_topo.exact.milp.highs import solve_model
from milp_topo.exact.milp.method import solve_milp
from milp_topo.exact.milp.model import model_tree
from milp_topo.exact.milp.presolve import reduce
from milp_topo.exact.milp.prune import prune
from milp_topo.exact.milp.standard_form import pyomo_standard_form

DIGITS = 10


def _cases():
    paper = read_instance("instances/paper_example.json")
    yield "paper example", paper
    yield "paper n=12 h=3", paper_instance(12, 1, 3)
    yield "paper n=14 h=10 team 6", paper_instance(14, 2, 10).with_limits(max_total_hops=6)
    yield "paper n=9 h=10 degree 3", paper_instance(9, 3, 10).with_limits(default_max_degree=3)
    yield "hotspot n=25 h=10", make_instance("hotspot", 25, seed=4, hmax=10)
    # the placement rows of degree limits (exact/milp/degree_rows.py) in both forms
    yield "uniform n=16 h=10 degree 3", make_instance("uniform", 16, seed=0, hmax=10).with_limits(default_max_degree=3)


def _rows_by_key(form, keys):
    """Each row as (lower, upper, sorted (key, coefficient)), rounded; rows without entries left out."""
    per_row: dict[int, list] = {}
    for j in range(form.num_cols) if not form.rowwise else range(form.num_rows):
        lo, hi = form.start[j], form.start[j + 1]
        for p in range(lo, hi):
            i, c = (form.index[p], j) if not form.rowwise else (j, form.index[p])
            per_row.setdefault(int(i), []).append((repr(keys[int(c)]), round(float(form.value[p]), DIGITS)))
    out = Counter()
    for i, entries in per_row.items():
        out[
            (round(float(form.row_lower[i]), DIGITS), round(float(form.row_upper[i]), DIGITS), tuple(sorted(entries)))
        ] += 1
    return out


def _columns_by_key(form, keys):
    return {
        repr(keys[j]): (
            round(float(form.col_lower[j]), DIGITS) if not form.integer[j] else 0.0,
            round(float(form.col_upper[j]), DIGITS) if not form.integer[j] else 1.0,
            bool(form.integer[j]),
            round(float(form.cost[j]), DIGITS),
        )
        for j in range(form.num_cols)
    }


@pytest.mark.parametrize("name,inst", list(_cases()), ids=[c[0] for c in _cases()])
def test_direct_form_has_the_pyomo_models_rows_and_columns(name, inst):
    root = inst.root_index()
    model = build_model(inst, root, normalize=True)
    pyo_form = pyomo_standard_form(model, walk=True)
    pyo_keys = [(v.parent_component().name, v.index()) for v in pyo_form.cols]
    _, cut, _ = gomory_hu_of(inst)
    direct, cols = assemble_anchor(inst.normalized, model.reductions, gomory_hu_cut=cut).standard_form()
    keys = [None] * len(cols)
    for k, j in cols.items():
        keys[j] = k
    assert direct.rowwise and direct.minimize
    # Pyomo's compile leaves out the columns no row or objective uses; the direct form keeps them
    used = set(map(repr, pyo_keys))
    mine = {k: v for k, v in _columns_by_key(direct, keys).items() if k in used}
    assert mine == _columns_by_key(pyo_form, pyo_keys)
    assert round(direct.offset, DIGITS) == round(pyo_form.offset, DIGITS)
    assert _rows_by_key(direct, keys) == _rows_by_key(pyo_form, pyo_keys)
    assert model.nconstraints() == direct.num_rows
    assert model.nvariables() == direct.num_cols


SOLVED = [
    ("paper n=12 h=3", paper_instance(12, 1, 3)),
    ("paper n=14 h=10 team 6", paper_instance(14, 2, 10).with_limits(max_total_hops=6)),
    ("paper n=6 h=10 degree 2", paper_instance(6, 3, 10).with_limits(default_max_degree=2)),
]


@pytest.mark.parametrize("name,inst", SOLVED, ids=[c[0] for c in SOLVED])
def test_direct_and_pyomo_models_have_the_same_optimum(name, inst):
    root = inst.root_index()
    unit = inst.normalized
    red = reduce(unit, root)
    model = build_model(inst, root, normalize=True, reductions=red)
    res = solve_model(model)
    direct = build_direct(unit, red, formulation="anchor", gomory_hu_cut=gomory_hu_of(inst)[1], start=None)
    out, tree = solve_direct(direct, deadline=NEVER)
    assert res.proven and out.proven
    assert out.objective == pytest.approx(res.objective, rel=1e-9)
    from milp_topo import traffic

    assert traffic(unit, tree) == pytest.approx(traffic(unit, model_tree(model)), rel=1e-9)
    assert solve_milp(inst, root, deadline=NEVER, shortcut=False).objective == pytest.approx(
        res.objective * inst.flow_scale, rel=1e-9
    )


def test_the_start_is_the_incumbent_and_a_pruned_model_keeps_it():
    inst = make_instance("hotspot", 30, seed=2, hmax=10)
    root = inst.root_index()
    unit = inst.normalized
    from milp_topo import solve, traffic

    start = solve(inst, method="local").evaluation.parent
    red = prune(reduce(unit, root), unit, traffic(unit, start))
    direct = build_direct(unit, red, formulation="anchor", gomory_hu_cut=None, start=start)
    x = np.zeros(direct.form.num_cols)
    for j, value in direct.start.items():
        x[j] = value
    # the binaries pin the tree: the parent arcs read back give the start
    assert (direct.tree(x) == start).all()
    out, tree = solve_direct(direct, deadline=NEVER)
    assert out.proven and traffic(unit, tree) <= traffic(unit, start) * (1 + 1e-9)


def test_an_infeasible_start_is_refused():
    inst = paper_instance(10, 0, 10).with_limits(max_total_hops=1)
    root = inst.root_index()
    unit = inst.normalized
    far = np.array(unit.initial_parent(root))
    movers = [v for v in range(unit.n) if v != root and far[v] != root]
    far[movers] = root  # everyone to the root: more than one hop in all
    with pytest.raises(ValueError, match="infeasible"):
        build_direct(unit, reduce(unit, root), formulation="anchor", gomory_hu_cut=None, start=far)
