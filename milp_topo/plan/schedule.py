"""The hop schedule: each moving node's path, and the rounds as early as the rules allow.

Given a final tree's :class:`~milp_topo.core.tree.evaluate.Evaluation` (the one
evaluator's moving flags, anchors, labels and movements), :func:`build_plan`
produces

- the ``M.Dest`` message of every moving node: its anchor label and its desired
  label (Algorithm 1), in breadth-first order of ``Gf``;
- a hop schedule in rounds (``PROBLEM.md`` section 5).  A **hop** is a leaf ``v``
  changing its single link from ``x`` to a neighbour ``y`` of ``x``.  Each moving
  node follows the path of section 5: up its ``Gi`` path to its anchor
  (``d_Gi(v, a) - 1`` hops), then down its ``Gf`` path to its parent
  (``d_Gf(v, a) - 1`` hops), ``m(v)`` (eq. 5) in all.  Hops are scheduled as early
  as the rules allow: a round holds every hop that is valid at its start.

:func:`~.simulate.simulate` replays **any** schedule on ``Gi`` and checks every
rule; a plan is checked by it before it is returned.

References
----------
.. [1] Navaravong et al., section III, Algorithm 1, eq. 5, Fig. 3.
.. [2] ``PROBLEM.md`` section 5; ``models/reconfiguration.md``.
"""

from __future__ import annotations

import numpy as np

from ..core.contract.solution import Solution
from ..core.instance.instance import NodeId
from ..core.tree.evaluate import Evaluation
from ..core.tree.parent_array import depths, parent_to_edges
from .hops import Hop, Move, NoTreeError, named_hop
from .result import Message, Plan
from .simulate import adjacency, replay

__all__ = ["build_plan", "hop_paths"]


def build_plan(evaluation: Evaluation | Solution | None, *, check: bool = True) -> Plan:
    """Algorithm 1's messages and the shortest-as-possible hop schedule for ``Gf``.

    The plan needs only ``Gf``: an infeasible tree gets a plan too (its
    :attr:`Evaluation.violations` say which limits it breaks).

    Parameters
    ----------
    evaluation : Evaluation or Solution
        The evaluator's result for the final tree, or a solution carrying one.
    check : bool
        Replay the schedule with :func:`simulate` (default).

    Returns
    -------
    Plan

    Raises
    ------
    NoTreeError
        If there is no final tree (a solution with status ``infeasible``, or ``None``).
    ScheduleError
        If ``check`` and the schedule fails the simulator (a bug).

    References
    ----------
    .. [1] Navaravong et al., Algorithm 1 and section III.

    Examples
    --------
    >>> from milp_topo import evaluate, format_label, read_instance, read_tree
    >>> inst = read_instance("instances/paper_example.json")
    >>> edges, _ = read_tree("instances/paper_example_final.json", inst)
    >>> plan = build_plan(evaluate(inst, edges))
    >>> [(m.node, format_label(m.anchor_label), format_label(m.desired_label)) for m in plan.messages]
    [('D', '0.2', '0.2.2'), ('E', '0.2', '0.2.2.1')]
    >>> plan.num_rounds, plan.total_hops, plan.rounds[0]
    (4, 6, (Hop(node='E', from_='D', to='B'),))
    """
    ev = evaluation_of(evaluation)
    ids = ev.instance.nodes
    messages = tuple(
        Message(
            node=ids[v],
            anchor=ids[int(ev.anchor[v])],
            anchor_label=ev.labels[int(ev.anchor[v])],
            desired_label=ev.labels[v],
            initial_label=ev.initial_labels[v],
            hops=int(ev.movement[v]),
            node_index=v,
            anchor_index=int(ev.anchor[v]),
        )
        for v in ev.moving_order
    )
    moves = schedule_moves(ev)
    plan = Plan(evaluation=ev, messages=messages, rounds=tuple(tuple(named_hop(ids, h) for h in r) for r in moves))
    plan.__dict__["_moves"] = moves  # the index form it was made from (Plan._moves would recompute it)
    if check:
        replay(ev, moves)
    return plan


def evaluation_of(obj: Evaluation | Solution | None) -> Evaluation:
    """The final tree's evaluation of an :class:`Evaluation` or a solution; :class:`NoTreeError` if none."""
    if isinstance(obj, Evaluation):
        return obj
    if obj is None:
        raise NoTreeError("no final tree to plan (got None: a result without a tree has nothing to reconfigure)")
    if isinstance(obj, Solution):
        if obj.evaluation is None:  # no tree (Solution.has_tree is False)
            why = f": {obj.reason}" if obj.reason else ""
            raise NoTreeError(f"no final tree to plan: {obj.method} returned status {obj.status}{why}")
        return obj.evaluation
    raise TypeError(f"expected an Evaluation or a Solution, got {type(obj).__name__}")


def hop_paths(evaluation: Evaluation) -> dict[NodeId, tuple[list[Hop], int]]:
    """Each moving node's hops in order (node ids), and how many of them are the "up" part.

    Up: along the ``Gi`` path from the node's ``Gi`` parent to its anchor ``a``
    (``d_Gi(v, a) - 1`` hops).  Down: along the ``Gf`` path from ``a`` to its
    ``Gf`` parent (``d_Gf(v, a) - 1`` hops).  The total is ``m(v)`` (eq. 5).
    Keys are the moving nodes' ids in breadth-first order of ``Gf``.
    """
    ids = evaluation.instance.nodes
    return {ids[v]: ([named_hop(ids, h) for h in hops], up) for v, (hops, up) in move_paths(evaluation).items()}


def move_paths(evaluation: Evaluation) -> dict[int, tuple[list[Move], int]]:
    """:func:`hop_paths` on node indices."""
    ev = evaluation
    gi_parent, gf_parent = ev.initial_parent, ev.parent
    gi_depth = depths(gi_parent)
    paths: dict[int, tuple[list[Move], int]] = {}
    for v in ev.moving_order:
        a = int(ev.anchor[v])
        # Gi path v -> a: climb both ends to their lowest common ancestor.
        up_side, down_side = [v], [a]
        x, y = v, a
        while gi_depth[x] > gi_depth[y]:
            x = int(gi_parent[x])
            up_side.append(x)
        while gi_depth[y] > gi_depth[x]:
            y = int(gi_parent[y])
            down_side.append(y)
        while x != y:
            x, y = int(gi_parent[x]), int(gi_parent[y])
            up_side.append(x)
            down_side.append(y)
        gi_path = up_side + down_side[-2::-1]
        below = []  # Gf ancestors of v strictly between a and v, top first
        w = int(gf_parent[v])
        while w != a:
            below.append(w)
            w = int(gf_parent[w])
        walk = gi_path[1:] + below[::-1]
        hops = [Move(v, walk[i], walk[i + 1]) for i in range(len(walk) - 1)]
        paths[v] = (hops, len(gi_path) - 2)
    return paths


def schedule_moves(evaluation: Evaluation) -> tuple[tuple[Move, ...], ...]:
    """The hop schedule in rounds (node indices), each hop as early as the rules allow.

    Every node follows its :func:`hop_paths`.  In each round, every moving node
    whose next hop is valid at the round's start joins it (in breadth-first order
    of ``Gf``; hops that would break :data:`~.hops.ROUND_RULE` wait): it is a leaf, it is
    linked to ``from``, ``to`` is a neighbour of ``from``, and, for a hop of the
    "down" part, ``to`` is the anchor or a node that has made all its hops (so a
    node only ever descends onto nodes in their final place).

    No deadlock: while "up" hops remain, the deepest node with one left is a leaf
    and its next node has not moved (it is a ``Gi`` ancestor still holding it, or
    a non-moving node); afterwards the first unfinished node in breadth-first
    order of ``Gf`` is a leaf whose path lies over finished nodes.
    """
    ev = evaluation
    n = ev.instance.n
    paths = move_paths(ev)
    adj = adjacency(n, parent_to_edges(ev.initial_parent))
    nonmoving = ev.nonmoving
    done = np.zeros(n, dtype=bool)
    done[nonmoving] = True
    step = {v: 0 for v in paths}
    for v, (hops, _) in paths.items():
        if not hops:  # cannot happen: a moving node moves at least one hop
            done[v] = True
    rounds: list[tuple[Move, ...]] = []
    order = [v for v in ev.moving_order if not done[v]]
    while order:
        chosen: list[Move] = []
        hopping: set[int] = set()
        relied: set[int] = set()
        for v in order:
            hops, n_up = paths[v]
            h = hops[step[v]]
            if len(adj[v]) != 1 or h.from_ not in adj[v] or h.to not in adj[h.from_]:
                continue
            if step[v] >= n_up and not done[h.to]:
                continue
            if v in relied or h.from_ in hopping or h.to in hopping:
                continue
            chosen.append(h)
            hopping.add(v)
            relied.update((h.from_, h.to))
        if not chosen:
            raise AssertionError("hop schedule is stuck (a bug: section 5 guarantees progress)")
        for h in chosen:
            adj[h.node].discard(h.from_)
            adj[h.from_].discard(h.node)
            adj[h.node].add(h.to)
            adj[h.to].add(h.node)
            step[h.node] += 1
        for h in chosen:
            if step[h.node] == len(paths[h.node][0]):
                done[h.node] = True
        rounds.append(tuple(chosen))
        order = [v for v in order if not done[v]]
    return tuple(rounds)
