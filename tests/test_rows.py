"""The direct standard form (method milp's path to HiGHS) is the same model as the Pyomo one users build.

``Assembly.standard_form`` and ``Assembly.to_pyomo`` come from the same rows; here
the Pyomo model is compiled by Pyomo's own row walk and compared with the direct
form key by key: the same columns (bounds and integrality, binaries included, and
cost), the same objective offset, and the same multiset of rows.

Two serialisers of one ``Assembly`` agree even when the ``Assembly`` is wrong, so
the model itself is checked against what does not share its rows: at n = 6 every
feasible tree (all 6^4 labelled trees, the evaluator deciding) is a point of the
direct form whose objective is the tree's traffic, and HiGHS's optimum of the
direct form is the enumeration's; the solved cases' optima are the native
branch-and-bound's (``bnb``, which shares no row, bound or reduction with the MILP).
"""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np
import pytest
import scipy.sparse as sp

from milp_topo import read_instance
from milp_topo.core.bounds.gomory_hu import gomory_hu_of
from milp_topo.core.contract.result import NEVER
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.exact.milp import build_model
from milp_topo.exact.milp.anchor import anchor_start_values, assemble_anchor
from milp_topo.exact.milp.direct import build_direct, solve_direct
from milp_topo.exact.milp.formulations import checked_start
from milp_topo.exact.milp.highs import solve_model, solve_standard_form
from milp_topo.exact.milp.method import solve_milp
from milp_topo.exact.milp.model import model_tree
from milp_topo.exact.milp.presolve import reduce
from milp_topo.exact.milp.prune import prune
from milp_topo.exact.milp.settings import MilpSettings
from milp_topo.exact.milp.standard_form import pyomo_standard_form
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.generators.patterns import make_instance

DIGITS = 10


def _cases():
    paper = read_instance("instances/paper_example.json")
    yield "paper example", paper
    yield "paper n=6 h=10 degree 2", paper_instance(6, 3, 10).with_limits(default_max_degree=2)
    yield "paper n=6 h=3 team 2", paper_instance(6, 4, 3).with_limits(max_total_hops=2)
    yield "paper n=12 h=3", paper_instance(12, 1, 3)
    yield "paper n=14 h=10 team 6", paper_instance(14, 2, 10).with_limits(max_total_hops=6)
    yield "paper n=9 h=10 degree 3", paper_instance(9, 3, 10).with_limits(default_max_degree=3)
    yield "hotspot n=25 h=10", make_instance("hotspot", 25, seed=4, hmax=10)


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
            round(float(form.col_lower[j]), DIGITS),
            round(float(form.col_upper[j]), DIGITS),
            bool(form.integer[j]),
            round(float(form.cost[j]), DIGITS),
        )
        for j in range(form.num_cols)
    }


def _check_against_the_evaluator(inst, red, form, cols) -> None:
    """Every feasible tree is a point of ``form`` at its traffic, and ``form``'s optimum is the enumeration's.

    The point of a tree: its parent arcs (:func:`checked_start`) and the values
    the anchor formulation's start gives every other column
    (:func:`anchor_start_values`, computed from the evaluator's anchors and
    depths, not from the rows).  A row that cuts off a feasible tree fails the
    first check; a missing or loose row lets a cheaper infeasible point in and
    fails the second.
    """
    unit = inst.normalized
    n = unit.n
    matrix = sp.csr_matrix((form.value, form.index, form.start), shape=(form.num_rows, form.num_cols))
    index = {name: [i for (c, i) in cols if c == name] for name in {c for c, _ in cols}}  # every component's
    best = np.inf
    feasible = 0
    for seq in itertools.product(range(n), repeat=n - 2):
        parent = root_tree(n, prufer_to_edges(list(seq), n), red.root)
        if not evaluate(unit, parent).feasible:
            continue
        ev, arcs = checked_start(unit, red, parent)  # raises if the presolve dropped an arc of a feasible tree
        keyed = {("parent", arc): float(x) for arc, x in arcs.items()}
        keyed.update(anchor_start_values(red, ev, index))
        assert set(keyed) == set(cols), set(cols) ^ set(keyed)
        x = np.zeros(form.num_cols)
        for key, value in keyed.items():
            x[cols[key]] = value
        assert np.all(x >= form.col_lower - 1e-9) and np.all(x <= form.col_upper + 1e-9), parent
        activity = matrix @ x
        bad = np.flatnonzero((activity < form.row_lower - 1e-9) | (activity > form.row_upper + 1e-9))
        assert bad.size == 0, (parent.tolist(), bad.tolist())
        assert form.objective_of(x) == pytest.approx(ev.cost, rel=1e-9), parent
        best = min(best, ev.cost)
        feasible += 1
    assert feasible > 0
    out = solve_standard_form(form, deadline=NEVER)
    assert out.proven and out.objective == pytest.approx(best, rel=1e-9)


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
    if inst.n <= 6:
        _check_against_the_evaluator(inst, model.reductions, direct, cols)


SOLVED = [
    pytest.param(paper_instance(12, 1, 3), id="paper n=12 h=3"),
    pytest.param(paper_instance(12, 2, 10).with_limits(max_total_hops=6), id="paper n=12 h=10 team 6"),
    pytest.param(paper_instance(6, 3, 10).with_limits(default_max_degree=2), id="paper n=6 h=10 degree 2"),
    pytest.param(
        paper_instance(14, 2, 10).with_limits(max_total_hops=6), id="paper n=14 h=10 team 6", marks=pytest.mark.slow
    ),
]


@pytest.mark.parametrize("inst", SOLVED)
def test_direct_and_pyomo_models_have_the_same_optimum(inst):
    """The Pyomo model, the direct form and ``solve_milp`` reach one optimum, and it is ``bnb``'s.

    The three share one ``Assembly``, so their agreement alone would hold for a
    wrong row too; the native branch-and-bound shares none of it.  (n = 14 with
    the team budget takes ``bnb`` 9-13 s: slow; n = 12 covers the team row.)
    """
    root = inst.root_index()
    unit = inst.normalized
    red = reduce(unit, root)
    model = build_model(inst, root, normalize=True, reductions=red)
    res = solve_model(model)
    direct = build_direct(unit, red, formulation="anchor", gomory_hu_cut=gomory_hu_of(inst)[1], start=None)
    out = solve_direct(direct, deadline=NEVER, settings=MilpSettings())
    tree = out.tree
    assert res.proven and out.proven
    assert out.objective == pytest.approx(res.objective, rel=1e-9)
    from milp_topo import solve, traffic

    assert traffic(unit, tree) == pytest.approx(traffic(unit, model_tree(model)), rel=1e-9)
    assert solve_milp(inst, root, deadline=NEVER, shortcut=False).objective == pytest.approx(
        res.objective * inst.flow_scale, rel=1e-9
    )
    independent = solve(inst, method="bnb", root=inst.root)
    assert independent.termination == "proven"
    assert res.objective * inst.flow_scale == pytest.approx(independent.objective, rel=1e-9)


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
    out = solve_direct(direct, deadline=NEVER, settings=MilpSettings())
    assert out.proven and traffic(unit, out.tree) <= traffic(unit, start) * (1 + 1e-9)


def test_an_infeasible_start_is_refused():
    inst = paper_instance(10, 0, 10).with_limits(max_total_hops=1)
    root = inst.root_index()
    unit = inst.normalized
    far = np.array(unit.initial_parent(root))
    movers = [v for v in range(unit.n) if v != root and far[v] != root]
    far[movers] = root  # everyone to the root: more than one hop in all
    with pytest.raises(ValueError, match="infeasible"):
        build_direct(unit, reduce(unit, root), formulation="anchor", gomory_hu_cut=None, start=far)
