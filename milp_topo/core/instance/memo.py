"""What an instance computes once and keeps: its memo.

An :class:`~milp_topo.core.instance.instance.Instance` is frozen; results that cost
``O(n^2)`` or more and that several methods ask for (the Gomory-Hu tree, the lower
bounds, ``T(Gi)``) are kept in its :attr:`~milp_topo.core.instance.instance.Instance.memo`,
one :class:`InstanceMemo` per instance, and nowhere else.  Each slot is named and
documented below; the modules that fill them are the ones named there.

Growth is bounded: the per-root slots are keyed by a root index ``0..n-1``, so each
holds at most ``n`` entries (the forced-nonmoving masks, the largest, at most ``n^2``
bytes); the others hold one value.  A memo is never pickled (an unpickled or
copied-by-``dataclasses.replace`` instance starts with an empty one; a
:meth:`~milp_topo.core.instance.instance.Instance.with_limits` copy shares the
:class:`TreeMemo` and the :class:`FlowMemo`) and takes no part in equality.
"""

from __future__ import annotations

from typing import Any

__all__ = ["FlowMemo", "InstanceMemo", "TreeMemo"]


class TreeMemo:
    """Facts of the initial tree ``Gi`` alone, shared by an instance and its :attr:`normalized` copy.

    Attributes
    ----------
    gi_distances : numpy.ndarray or None
        All-pairs hop distances in ``Gi`` (:attr:`~milp_topo.core.instance.instance.Instance.gi_distances`).
    parents : dict of int to numpy.ndarray
        ``Gi``'s parent array per root index, read-only
        (:meth:`~milp_topo.core.instance.instance.Instance.initial_parent` hands out copies); the last
        few roots' only.
    """

    __slots__ = ("gi_distances", "parents")

    def __init__(self) -> None:
        self.gi_distances: Any = None
        self.parents: dict[int, Any] = {}

    def __reduce__(self) -> tuple[type, tuple[()]]:
        return (TreeMemo, ())


class FlowMemo:
    """Facts of the flows alone, shared by the copies of an instance that differ only in their limits.

    :meth:`~milp_topo.core.instance.instance.Instance.with_limits` hands its copy the same
    :class:`FlowMemo` (a team budget sweep makes one copy per point); the
    :attr:`~milp_topo.core.instance.instance.Instance.normalized` copy, whose flows differ, has its own.

    Attributes
    ----------
    max_spanning_weight : tuple of float or None
        ``(sum_{u<v} S[u, v], weight of a maximum spanning tree of S)`` for the symmetric flows ``S``
        (:func:`milp_topo.core.bounds.distance.max_spanning_tree_bound`).
    """

    __slots__ = ("max_spanning_weight",)

    def __init__(self) -> None:
        self.max_spanning_weight: tuple[float, float] | None = None

    def __reduce__(self) -> tuple[type, tuple[()]]:
        return (FlowMemo, ())


class InstanceMemo:
    """The memo of one instance: named slots, each filled by one module.

    Attributes
    ----------
    tree : TreeMemo
        Facts of ``Gi`` (shared with the normalised copy and the limit copies, whose tree is the same).
    flows : FlowMemo
        Facts of the flows (shared with the limit copies, whose flows are the same).
    gomory_hu : GomoryHu or None
        The Gomory-Hu tree in the instance's units (:func:`milp_topo.core.bounds.gomory_hu.gomory_hu`);
        only a completed one is kept.
    initial_cost : dict of int to float
        ``T(Gi)`` per root index (:mod:`milp_topo.core.tree.evaluate`).
    forced_nonmoving : dict of int to numpy.ndarray
        The nodes every feasible tree keeps, per root index (:mod:`milp_topo.core.bounds.nonmoving`).
    cheap_bound : dict of int to LowerBound
        The best of the bounds that need no deadline, per root index (:mod:`milp_topo.core.bounds.cascade`).
    bound : dict of int to LowerBound
        The reported bound when every stage of the cascade finished, per root index.
    strong_bound : dict of int to LowerBound
        The finished gap-only stages' bound (:attr:`~milp_topo.core.bounds.cascade.BoundStage.gap_only`),
        per root index.
    partial_bound : dict of int to tuple
        A bound a deadline cut short (a ``(LowerBound, seconds)`` pair: the seconds it had,
        ``None`` for none), per root index; returned again
        to a call with at most twice that time.
    placement_split : dict of int to PlacementTable
        The placement split bound's best multipliers and, once asked for, its per-placement
        bounds, per root index, in normalised units (the multipliers are kept on the
        normalised copy's memo too: :mod:`milp_topo.core.bounds.placement_split`).
    sweep : dict or None
        Shared by the instances of one team budget sweep
        (:func:`milp_topo.experiments.pareto.pareto_frontier` sets the same dict on every
        point): what a method carries from one budget to the next, each entry checked by
        the method that reads it (the greedy's steps:
        :class:`~milp_topo.heuristics.paper.greedy_trace.GreedyTrace`).  ``None`` outside a sweep.
    """

    __slots__ = (
        "tree",
        "flows",
        "gomory_hu",
        "initial_cost",
        "forced_nonmoving",
        "cheap_bound",
        "bound",
        "strong_bound",
        "partial_bound",
        "placement_split",
        "sweep",
    )

    def __init__(self) -> None:
        self.tree = TreeMemo()
        self.flows = FlowMemo()
        self.gomory_hu: Any = None
        self.initial_cost: dict[int, float] = {}
        self.forced_nonmoving: dict[int, Any] = {}
        self.cheap_bound: dict[int, Any] = {}
        self.bound: dict[int, Any] = {}
        self.strong_bound: dict[int, Any] = {}
        self.partial_bound: dict[int, tuple[Any, float | None]] = {}
        self.placement_split: dict[int, Any] = {}
        self.sweep: dict[str, Any] | None = None

    def __reduce__(self) -> tuple[type, tuple[()]]:
        return (InstanceMemo, ())  # a memo is rebuilt, never shipped to another process

    def __repr__(self) -> str:
        per_root = {name: len(getattr(self, name)) for name in self.__slots__[3:] if name != "sweep"}
        return f"InstanceMemo(gomory_hu={self.gomory_hu is not None}, per root: {per_root})"
