"""The copy of an instance with other limits, made without revalidating what did not change.

A team budget sweep (:func:`milp_topo.experiments.pareto.pareto_frontier`) makes one
copy per point with :meth:`~milp_topo.core.instance.instance.Instance.with_limits`;
``dataclasses.replace`` would validate every field again (``O(n^2)`` for the flows)
and start with nothing cached, twice per point with the normalised copy.
:func:`limits_copy` checks the two limits as ``Instance.__post_init__`` does (the
same functions, so the same messages), takes the other fields as they are (already
validated) and keeps the facts that read neither limit.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from .checks import check_limit
from .memo import InstanceMemo

__all__ = ["LIMIT_FREE", "limits_copy"]

#: The cached properties of an :class:`~milp_topo.core.instance.instance.Instance` that read
#: neither limit (the team budget and the degree limits): :func:`limits_copy` carries them.
LIMIT_FREE = ("flow_scale", "index", "_key_index", "sym_flows", "total_flow", "gi_distances", "_budget_caps")


def limits_copy(instance: Any, hops: int | None, degrees: tuple[int | None, ...]) -> Any:
    """``instance`` with the team budget ``hops`` and the degree limits ``degrees``; the rest carried over.

    ``instance`` is an :class:`~milp_topo.core.instance.instance.Instance` (not imported
    here: that module imports this one).

    The cached facts of :data:`LIMIT_FREE` are kept, and so are the memo's
    :class:`~milp_topo.core.instance.memo.TreeMemo` and
    :class:`~milp_topo.core.instance.memo.FlowMemo`; the rest of the memo starts
    empty, as a ``dataclasses.replace`` copy's does.  The normalised copy is built on
    ``instance`` once, so that every copy's own is a copy of it too.  The same
    instance as ``replace(instance, max_total_hops=hops, max_degree=degrees)``, fact
    by fact (``tests/test_instance_limits_copy.py``).

    Raises
    ------
    InstanceError
        If a limit is not a valid limit (named as the validator names it).
    """
    hops = check_limit(hops, instance.source, "max_total_hops", "team movement budget")
    degrees = instance._per_node_field("max_degree", "degree limit", degrees, instance.nodes)
    cls = type(instance)
    new = object.__new__(cls)
    for f in fields(cls):
        if f.init:
            object.__setattr__(new, f.name, getattr(instance, f.name))
    object.__setattr__(new, "max_total_hops", hops)
    object.__setattr__(new, "max_degree", degrees)
    memo = InstanceMemo()
    memo.tree = instance.memo.tree
    memo.flows = instance.memo.flows
    object.__setattr__(new, "memo", memo)
    kept = instance.__dict__
    for name in LIMIT_FREE:
        if name in kept:
            new.__dict__[name] = kept[name]
    unit = instance.normalized
    if unit is not instance:
        new.__dict__["normalized"] = limits_copy(unit, hops, degrees)
    return new
