"""``Instance.with_limits`` copies without revalidating, and carries only the facts the limits do not enter.

The copy a team budget sweep makes per point (:func:`milp_topo.core.instance.copies.limits_copy`) must be
the instance ``dataclasses.replace`` would build, down to every cached fact, and
must not carry a fact that reads a limit (``has_degree_limits``, the degree caps,
the normalised copy's limits).
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest

from milp_topo import Instance
from milp_topo.core.bounds.distance import max_spanning_tree_bound
from milp_topo.errors import InstanceError
from milp_topo.generators.patterns import make_instance

FACTS = (
    "has_degree_limits",
    "_degree_caps",
    "flow_scale",
    "index",
    "_key_index",
    "sym_flows",
    "total_flow",
    "gi_distances",
    "_budget_caps",
)


def _warm(inst: Instance) -> Instance:
    """Ask every cached fact once, on the instance and on its normalised copy."""
    for unit in (inst, inst.normalized):
        for name in FACTS:
            getattr(unit, name)
        max_spanning_tree_bound(unit)
        unit.initial_parent(0)
    return inst


def _same(a: Instance, b: Instance) -> None:
    for f in fields(Instance):  # Instance compares by identity: field by field
        if f.init:
            x, y = getattr(a, f.name), getattr(b, f.name)
            if isinstance(x, np.ndarray):
                np.testing.assert_array_equal(x, y)
                assert not x.flags.writeable
            else:
                assert x == y, f.name
    for name in FACTS:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y, name
    assert a.max_total_hops == b.max_total_hops and a.max_degree == b.max_degree


@pytest.mark.parametrize(
    "limits",
    [
        {"max_total_hops": 4},
        {"default_max_degree": 3},
        {"max_total_hops": 2, "max_degree": {1: 2, 5: None}},
        {"max_degree": None},
        {"max_total_hops": None},
    ],
)
def test_the_copy_is_the_replaced_instance_in_every_fact(limits):
    base = make_instance("hotspot", 12, hmax=3, seed=4).with_limits(default_max_degree=4, max_total_hops=9)
    _warm(base)  # every fact cached on the base, so a wrongly carried one would show
    fast = base.with_limits(**limits)
    hops = limits.get("max_total_hops", base.max_total_hops)
    degrees = base.max_degree
    if "default_max_degree" in limits:
        degrees = (limits["default_max_degree"],) * base.n
    if "max_degree" in limits:
        degrees = (
            (None,) * base.n
            if limits["max_degree"] is None
            else tuple(limits["max_degree"].get(i, d) for i, d in enumerate(degrees))
        )
    slow = replace(base, max_total_hops=hops, max_degree=degrees)
    _same(fast, slow)
    _same(fast.normalized, slow.normalized)
    assert fast.normalized.max_degree == fast.max_degree  # not the base's limits
    assert max_spanning_tree_bound(fast) == max_spanning_tree_bound(slow)


def test_a_fact_that_reads_the_limits_is_not_carried():
    base = make_instance("uniform", 8, hmax=2, seed=1)
    assert not base.has_degree_limits and not base.normalized.has_degree_limits
    limited = base.with_limits(default_max_degree=2)
    assert limited.has_degree_limits and limited.normalized.has_degree_limits
    assert limited.degree_caps().tolist() == [2] * 8
    assert limited.normalized.degree_caps().tolist() == [2] * 8


def test_the_copy_starts_with_its_own_memo_but_shares_the_tree_and_flow_facts():
    base = _warm(make_instance("uniform", 9, hmax=2, seed=2))
    base.memo.initial_cost[0] = 1.0
    copy = base.with_limits(max_total_hops=3)
    assert copy.memo is not base.memo and copy.memo.initial_cost == {}
    assert copy.memo.tree is base.memo.tree and copy.memo.flows is base.memo.flows
    assert copy.normalized.memo.tree is base.memo.tree


def test_the_copy_checks_its_limits_as_the_validator_does():
    base = make_instance("uniform", 5, hmax=2, seed=0)
    with pytest.raises(InstanceError, match=r"max_degree\.3"):
        base.with_limits(max_degree={3: -1})
    with pytest.raises(InstanceError, match="max_total_hops"):
        base.with_limits(max_total_hops=-2)


def test_initial_parent_hands_out_copies_of_the_kept_array():
    inst = make_instance("uniform", 10, hmax=2, seed=3)
    first = inst.initial_parent(2)
    first[:] = 7  # a caller's scribbles stay its own
    again = inst.initial_parent(2)
    assert again.tolist() != [7] * 10 and again[2] == -1
    for root in range(10):  # the memo keeps only the last few roots
        inst.initial_parent(root)
    assert len(inst.memo.tree.parents) <= 8
