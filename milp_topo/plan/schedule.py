"""The reconfiguration plan: what the root sends (Algorithm 1) and what the robots do.

Given a final tree's :class:`~milp_topo.evaluate.Evaluation` (the one evaluator's
moving flags, anchors, labels and movements), :func:`build_plan` produces

- the ``M.Dest`` message of every moving node: its anchor label and its desired
  label (Algorithm 1), in breadth-first order of ``Gf``;
- a hop schedule in rounds (``PROBLEM.md`` section 5).  A **hop** is a leaf ``v``
  changing its single link from ``x`` to a neighbour ``y`` of ``x``.  Each moving
  node follows the path of section 5: up its ``Gi`` path to its anchor
  (``d_Gi(v, a) - 1`` hops), then down its ``Gf`` path to its parent
  (``d_Gf(v, a) - 1`` hops), ``m(v)`` (eq. 5) in all.  Hops are scheduled as early
  as the rules allow: a round holds every hop that is valid at its start.

:func:`simulate` replays **any** schedule on ``Gi`` and checks every rule; a plan
is checked by it before it is returned.

Rounds (:data:`ROUND_RULE`): every hop of a round is checked against the state at
the start of the round -- the hopping node is a leaf linked to ``from``, and
``to`` is a neighbour of ``from`` -- no node hops twice in a round, and no hop's
``from`` or ``to`` hops in the same round.  The hops of a round then commute:
applying them one after another in any order is valid hop by hop and gives the
same tree, which the simulator checks after every hop.

References
----------
.. [1] Navaravong et al., section III, Algorithm 1, eq. 5, Fig. 3.
.. [2] ``PROBLEM.md`` section 5; ``models/reconfiguration.md``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from ..core.evaluate import Evaluation, format_label
from ..core.instance import Instance, InstanceError, NodeId
from ..core.trees import depths, root_tree
from ..errors import MilpTopoError

__all__ = [
    "ROUND_RULE",
    "Hop",
    "Message",
    "Plan",
    "ScheduleError",
    "NoTreeError",
    "build_plan",
    "hop_paths",
    "schedule_rounds",
    "simulate",
    "rounds_from_json",
    "format_plan",
]

Label = tuple[int, ...]

ROUND_RULE = (
    "each hop is checked against the state at the start of its round (the node is a leaf linked to "
    "'from', and 'to' is a neighbour of 'from'); no node hops twice in a round and no hop's 'from' or "
    "'to' hops in the same round, so the hops of a round can run in any order"
)


class ScheduleError(MilpTopoError):
    """A schedule breaks a rule of the hop model: names the round, the hop and the rule.

    Attributes
    ----------
    round : int or None
        1-based round number (``None`` for the final checks).
    hop : int or None
        1-based position of the hop in its round.
    rule : str
        Short name of the rule broken (``leaf``, ``link``, ``neighbour``, ...).
    """

    def __init__(self, message: str, *, round_number: int | None = None, hop_number: int | None = None, rule: str = ""):
        self.round = round_number
        self.hop = hop_number
        self.rule = rule
        super().__init__(message)


class NoTreeError(MilpTopoError):
    """There is no final tree to plan for (a solution with status ``infeasible``)."""


class Hop(NamedTuple):
    """One hop: leaf ``node`` changes its link from ``from_`` to ``to`` (node ids)."""

    node: NodeId
    from_: NodeId
    to: NodeId


class _Move(NamedTuple):
    """A hop on node indices: the schedule's internal form of :class:`Hop`."""

    node: int
    from_: int
    to: int


@dataclass(frozen=True)
class Message:
    """The ``M.Dest`` message the root sends to one moving node (Algorithm 1).

    ``node`` and ``anchor`` are node ids; ``node_index`` and ``anchor_index``
    their positions in :attr:`Instance.nodes`.
    """

    node: NodeId
    anchor: NodeId
    anchor_label: Label
    desired_label: Label
    initial_label: Label
    hops: int
    node_index: int = field(repr=False, default=-1)
    anchor_index: int = field(repr=False, default=-1)


@dataclass(frozen=True, eq=False)
class Plan:
    """A reconfiguration plan for one final tree, checked by :func:`simulate`.

    Attributes
    ----------
    evaluation : Evaluation
        The evaluator's verdict on ``Gf`` (anchors, labels and movements come from it).
    messages : tuple of Message
        Algorithm 1's ``M.Dest`` per moving node, in breadth-first order of ``Gf``.
    rounds : tuple of tuple of Hop
        The hop schedule.
    """

    evaluation: Evaluation
    messages: tuple[Message, ...]
    rounds: tuple[tuple[Hop, ...], ...]

    @property
    def instance(self) -> Instance:
        """The instance."""
        return self.evaluation.instance

    @property
    def moving(self) -> list[NodeId]:
        """Ids of the moving nodes, in breadth-first order of ``Gf`` (the order of :attr:`messages`)."""
        return [m.node for m in self.messages]

    @property
    def anchor_labels(self) -> dict[NodeId, Label | None]:
        """Node id -> its anchor's label (``None`` for non-moving nodes)."""
        ev = self.evaluation
        return {
            node: None if ev.nonmoving[v] else ev.labels[int(ev.anchor[v])]
            for v, node in enumerate(self.instance.nodes)
        }

    @property
    def desired_labels(self) -> dict[NodeId, Label]:
        """Node id -> its label in ``Gf`` (a non-moving node keeps its initial label)."""
        return dict(zip(self.instance.nodes, self.evaluation.labels, strict=True))

    @property
    def num_rounds(self) -> int:
        """Number of rounds."""
        return len(self.rounds)

    @property
    def total_hops(self) -> int:
        """Number of hops, ``sum m(v)``."""
        return sum(len(r) for r in self.rounds)

    @cached_property
    def hops(self) -> dict[NodeId, int]:
        """Node id -> hops it makes, for every node (equals the evaluator's ``movement``)."""
        return dict(zip(self.instance.nodes, self._hop_counts.tolist(), strict=True))

    @cached_property
    def _moves(self) -> tuple[tuple[_Move, ...], ...]:
        """:attr:`rounds` on node indices."""
        return tuple(tuple(_resolve_hop(self.instance, h) for h in r) for r in self.rounds)

    @cached_property
    def _hop_counts(self) -> np.ndarray:
        count = np.zeros(self.instance.n, dtype=np.int64)
        for r in self._moves:
            for h in r:
                count[h.node] += 1
        return count

    def states(self) -> list[dict[NodeId, NodeId | None]]:
        """The tree before the first round and after each round, as node id -> parent id (root -> ``None``)."""
        ids = self.instance.nodes
        return [{ids[v]: None if p < 0 else ids[int(p)] for v, p in enumerate(parent)} for parent in self._parents()]

    def _parents(self) -> list[np.ndarray]:
        """:meth:`states` as parent arrays over node indices."""
        return [
            root_tree(self.instance.n, edges, self.evaluation.root_index)
            for edges in _replay(self.evaluation, self._moves)
        ]

    def labels_at(self, round_index: int) -> dict[NodeId, Label]:
        """Node id -> its label after ``round_index`` rounds (0: before the first).

        A moving node keeps its initial label until its last hop, when it takes
        its desired label (the paper's relabelling on arrival).
        """
        return dict(zip(self.instance.nodes, self._labels_at(round_index), strict=True))

    def _labels_at(self, round_index: int) -> list[Label]:
        """:meth:`labels_at` by node index."""
        ev = self.evaluation
        labels = list(ev.initial_labels)
        done = self._finish_round()
        for v in range(self.instance.n):
            if done[v] is not None and done[v] <= round_index:
                labels[v] = ev.labels[v]
        return labels

    def _finish_round(self) -> list[int | None]:
        """1-based round of each moving node's last hop, by node index (``None`` if it never moves)."""
        last: list[int | None] = [None] * self.instance.n
        for k, r in enumerate(self._moves, start=1):
            for h in r:
                last[h.node] = k
        return last

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plan in the user's node ids.

        Keys: ``messages`` (``{node, anchor, anchor_label, desired_label,
        initial_label, hops}``), ``rounds`` (lists of ``{node, from, to}``),
        ``hops`` (node -> count, every node), ``total_hops``, ``num_rounds``, plus
        the instance, root, costs, feasibility and the round rule.
        """
        ev = self.evaluation
        ids = self.instance.nodes
        out: dict[str, Any] = {
            "instance": self.instance.name,
            "root": ev.root,
            "n": self.instance.n,
            "objective": ev.cost,
            "initial_objective": ev.initial_cost,
            "feasible": ev.feasible,
            "moving": self.moving,
            "messages": [
                {
                    "node": m.node,
                    "anchor": m.anchor,
                    "anchor_label": format_label(m.anchor_label),
                    "desired_label": format_label(m.desired_label),
                    "initial_label": format_label(m.initial_label),
                    "hops": m.hops,
                }
                for m in self.messages
            ],
            "rounds": [[{"node": h.node, "from": h.from_, "to": h.to} for h in r] for r in self.rounds],
            "hops": {str(ids[v]): int(c) for v, c in enumerate(self._hop_counts)},
            "total_hops": self.total_hops,
            "num_rounds": self.num_rounds,
            "round_rule": ROUND_RULE,
            "parent": ev.parent_ids(),
        }
        if ev.violations:
            out["violations"] = [x.to_dict() for x in ev.violations]
        return out


def build_plan(evaluation: Evaluation | Any, *, check: bool = True) -> Plan:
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
    >>> from milp_topo import read_instance, read_tree, evaluate
    >>> inst = read_instance("instances/paper_example.json")
    >>> edges, _ = read_tree("instances/paper_example_final.json", inst)
    >>> plan = build_plan(evaluate(inst, edges))
    >>> [(m.node, format_label(m.anchor_label), format_label(m.desired_label)) for m in plan.messages]
    [('D', '02', '022'), ('E', '02', '0221')]
    >>> plan.num_rounds, plan.total_hops, plan.rounds[0]
    (4, 6, (Hop(node='E', from_='D', to='B'),))
    """
    ev = _evaluation_of(evaluation)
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
    moves = _schedule_moves(ev)
    plan = Plan(evaluation=ev, messages=messages, rounds=tuple(tuple(_named_hop(ids, h) for h in r) for r in moves))
    plan.__dict__["_moves"] = moves  # the index form it was made from (Plan._moves would recompute it)
    if check:
        _replay(ev, moves)
    return plan


def _evaluation_of(obj: Any) -> Evaluation:
    """The final tree's evaluation of an :class:`Evaluation` or a solution; :class:`NoTreeError` if none."""
    if isinstance(obj, Evaluation):
        return obj
    if obj is None:
        raise NoTreeError("no final tree to plan (got None: a result without a tree has nothing to reconfigure)")
    if hasattr(obj, "has_tree") and hasattr(obj, "evaluation"):  # a Solution (imported lazily elsewhere)
        if not obj.has_tree:
            why = f": {obj.reason}" if getattr(obj, "reason", None) else ""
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
    return {ids[v]: ([_named_hop(ids, h) for h in hops], up) for v, (hops, up) in _move_paths(evaluation).items()}


def _move_paths(evaluation: Evaluation) -> dict[int, tuple[list[_Move], int]]:
    """:func:`hop_paths` on node indices."""
    ev = evaluation
    gi_parent, gf_parent = ev.initial_parent, ev.parent
    gi_depth = depths(gi_parent)
    paths: dict[int, tuple[list[_Move], int]] = {}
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
        hops = [_Move(v, walk[i], walk[i + 1]) for i in range(len(walk) - 1)]
        paths[v] = (hops, len(gi_path) - 2)
    return paths


def schedule_rounds(evaluation: Evaluation) -> tuple[tuple[Hop, ...], ...]:
    """The hop schedule in rounds (node ids), each hop as early as the rules allow.

    Every node follows its :func:`hop_paths`.  In each round, every moving node
    whose next hop is valid at the round's start joins it (in breadth-first order
    of ``Gf``; hops that would break :data:`ROUND_RULE` wait): it is a leaf, it is
    linked to ``from``, ``to`` is a neighbour of ``from``, and, for a hop of the
    "down" part, ``to`` is the anchor or a node that has made all its hops (so a
    node only ever descends onto nodes in their final place).

    No deadlock: while "up" hops remain, the deepest node with one left is a leaf
    and its next node has not moved (it is a ``Gi`` ancestor still holding it, or
    a non-moving node); afterwards the first unfinished node in breadth-first
    order of ``Gf`` is a leaf whose path lies over finished nodes.
    """
    ids = evaluation.instance.nodes
    return tuple(tuple(_named_hop(ids, h) for h in r) for r in _schedule_moves(evaluation))


def _schedule_moves(evaluation: Evaluation) -> tuple[tuple[_Move, ...], ...]:
    """:func:`schedule_rounds` on node indices."""
    ev = evaluation
    n = ev.instance.n
    paths = _move_paths(ev)
    adj = _adjacency(n, _edges_of(ev.initial_parent))
    nonmoving = ev.nonmoving
    done = np.zeros(n, dtype=bool)
    done[nonmoving] = True
    step = {v: 0 for v in paths}
    for v, (hops, _) in paths.items():
        if not hops:  # cannot happen: a moving node moves at least one hop
            done[v] = True
    rounds: list[tuple[_Move, ...]] = []
    order = [v for v in ev.moving_order if not done[v]]
    while order:
        chosen: list[_Move] = []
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


def simulate(evaluation: Evaluation, rounds: Iterable[Sequence[Any]]) -> list[frozenset[tuple[NodeId, NodeId]]]:
    """Replay a schedule on ``Gi`` and check every rule of the hop model.

    Checked, for every hop, against the state at the start of its round (see
    :data:`ROUND_RULE`): the node hops at most ``m(v)`` times in all and once per
    round; it is a leaf; it is linked to ``from``; ``to`` is a neighbour of
    ``from`` (and not the node itself); neither ``from`` nor ``to`` hops in the
    same round.  After every hop: the graph is a connected tree.  At the end: the
    graph is ``Gf`` and every node made exactly ``m(v)`` hops.

    Parameters
    ----------
    evaluation : Evaluation
        Gives ``Gi``, ``Gf`` and ``m(v)``.
    rounds : iterable of sequences of Hop
        Any schedule: hops ``(node, from, to)`` in node ids (:class:`Hop`, or
        any triple).

    Returns
    -------
    list of frozenset
        The undirected edges before the first round and after each, as id
        pairs ``(u, v)`` with ``u`` before ``v`` in :attr:`Instance.nodes`.

    Raises
    ------
    ScheduleError
        Naming the round, the hop and the rule broken.

    Examples
    --------
    >>> from milp_topo import read_instance, read_tree, evaluate
    >>> inst = read_instance("instances/paper_example.json")
    >>> ev = evaluate(inst, read_tree("instances/paper_example_final.json", inst)[0])
    >>> simulate(ev, [[Hop("D", "B", "A")]])
    Traceback (most recent call last):
    ...
    milp_topo.plan.schedule.ScheduleError: round 1, hop 1 (D: B -> A): D is not a leaf (linked to B, E)
    """
    inst = evaluation.instance
    moves: list[list[_Move]] = []
    for r, hops in enumerate(rounds, start=1):
        row = []
        for k, h in enumerate(hops, start=1):
            where = f"round {r}, hop {k}"
            if isinstance(h, str | bytes) or not isinstance(h, Sequence) or len(h) != 3:
                raise ScheduleError(
                    f"{where}: expected a hop (node, from, to), got {h!r}", round_number=r, hop_number=k, rule="node"
                )
            try:
                row.append(_resolve_hop(inst, h))
            except InstanceError as exc:
                raise ScheduleError(
                    f"{where}: {exc.field}: {exc.problem}", round_number=r, hop_number=k, rule="node"
                ) from None
        moves.append(row)
    ids = inst.nodes
    return [frozenset((ids[u], ids[v]) for u, v in state) for state in _replay(evaluation, moves)]


def _replay(evaluation: Evaluation, rounds: Iterable[Sequence[_Move]]) -> list[frozenset[tuple[int, int]]]:
    """:func:`simulate` on node indices; the states as index pairs ``(min, max)``."""
    inst = evaluation.instance
    n, ids = inst.n, inst.nodes
    movement = evaluation.movement
    edges = {_key(u, v) for u, v in _edges_of(evaluation.initial_parent)}
    adj = _adjacency(n, edges)
    count = np.zeros(n, dtype=np.int64)
    states = [frozenset(edges)]

    def name(v: int) -> str:
        return str(ids[v])

    r = 0
    for r, hops in enumerate(rounds, start=1):
        hops = list(hops)
        hopping: dict[int, int] = {}
        for k, h in enumerate(hops, start=1):
            v, x, y = h
            where = f"round {r}, hop {k} ({name(v)}: {name(x)} -> {name(y)})"
            broken = _hop_problem(v, x, y, adj, hopping, int(count[v]), int(movement[v]), name)
            if broken:
                problem, rule = broken
                raise ScheduleError(f"{where}: {problem}", round_number=r, hop_number=k, rule=rule)
            hopping[v] = k
            count[v] += 1
        for k, h in enumerate(hops, start=1):
            v, x, y = h
            for other in (x, y):
                if other in hopping:
                    raise ScheduleError(
                        f"round {r}, hop {k} ({name(v)}: {name(x)} -> {name(y)}): relies on {name(other)}, "
                        f"which hops in the same round (hop {hopping[other]})",
                        round_number=r,
                        hop_number=k,
                        rule="interference",
                    )
        for k, h in enumerate(hops, start=1):
            v, x, y = h
            edges.discard(_key(v, x))
            edges.add(_key(v, y))
            adj[v].discard(x)
            adj[x].discard(v)
            adj[v].add(y)
            adj[y].add(v)
            problem = _tree_problem(n, adj, len(edges))
            if problem:
                raise ScheduleError(
                    f"round {r}, hop {k} ({name(v)}: {name(x)} -> {name(y)}): after it, {problem}",
                    round_number=r,
                    hop_number=k,
                    rule="tree",
                )
        states.append(frozenset(edges))
    final = {_key(u, v) for u, v in _edges_of(evaluation.parent)}
    if edges != final:
        missing = ", ".join(f"{name(u)}-{name(v)}" for u, v in sorted(final - edges))
        extra = ", ".join(f"{name(u)}-{name(v)}" for u, v in sorted(edges - final))
        raise ScheduleError(
            f"after round {r}: the graph is not Gf (missing {missing or 'none'}; extra {extra or 'none'})",
            round_number=None,
            rule="final",
        )
    short = [v for v in range(n) if count[v] != movement[v]]
    if short:
        v = short[0]
        raise ScheduleError(
            f"after round {r}: {name(v)} made {int(count[v])} hops, m = {int(movement[v])}", rule="movement"
        )
    return states


def rounds_from_json(instance: Instance, rounds: Any, *, source: str = "<rounds>") -> list[list[Hop]]:
    """Rounds given in the user's node ids (``plan --json``'s ``rounds``) as :class:`Hop` lists.

    Ids given in their string form (JSON object keys) become the instance's ids.

    Raises
    ------
    InstanceError
        If the shape is wrong or a node is unknown.
    """
    if not isinstance(rounds, list):
        raise InstanceError(source, "rounds", f"expected a list of rounds, got {rounds!r}")
    ids = instance.nodes
    out: list[list[Hop]] = []
    for r, hops in enumerate(rounds):
        if not isinstance(hops, list):
            raise InstanceError(source, f"rounds[{r}]", f"expected a list of hops, got {hops!r}")
        row = []
        for k, h in enumerate(hops):
            where = f"rounds[{r}][{k}]"
            if not isinstance(h, Mapping) or set(h) != {"node", "from", "to"}:
                raise InstanceError(source, where, f"expected {{node, from, to}}, got {h!r}")
            try:
                row.append(Hop(*(ids[instance.resolve(h[f], where=f"{where}.{f}")] for f in ("node", "from", "to"))))
            except InstanceError as exc:
                raise InstanceError(source, exc.field, exc.problem) from None
        out.append(row)
    return out


def format_plan(plan: Plan) -> str:
    """The messages table and the rounds, for people (node ids and labels)."""
    inst = plan.instance
    ids = inst.nodes
    ev = plan.evaluation
    lines = []
    if not plan.messages:
        lines.append("no node moves: Gf is Gi")
        return "\n".join(lines)
    lines.append(f"M.Dest messages from the root {ev.root} ({len(plan.messages)} moving nodes, breadth-first in Gf):")
    header = ("node", "label", "anchor", "anchor label", "desired label", "hops", "budget")
    body = [
        (
            str(m.node),
            format_label(m.initial_label),
            str(m.anchor),
            format_label(m.anchor_label),
            format_label(m.desired_label),
            str(m.hops),
            "unlimited" if inst.budgets[m.node_index] is None else str(inst.budgets[m.node_index]),
        )
        for m in plan.messages
    ]
    lines += _table(header, body)
    lines.append("")
    lines.append(
        f"hop schedule: {plan.total_hops} hops in {plan.num_rounds} rounds "
        "(a leaf changes its link from a node to one of that node's neighbours):"
    )
    finish = plan._finish_round()
    for k, r in enumerate(plan._moves, start=1):
        before = plan._labels_at(k - 1)
        parts = []
        for h in r:
            text = (
                f"{ids[h.node]} {ids[h.from_]}[{format_label(before[h.from_])}] -> "
                f"{ids[h.to]}[{format_label(before[h.to])}]"
            )
            if finish[h.node] == k:
                text += f", now {format_label(ev.labels[h.node])}"
            parts.append(text)
        lines.append(f"  round {k}: " + "; ".join(parts))
    return "\n".join(lines)


# ---------------------------------------------------------------------- helpers
def _named_hop(ids: Sequence[NodeId], h: _Move) -> Hop:
    return Hop(ids[h.node], ids[h.from_], ids[h.to])


def _resolve_hop(instance: Instance, h: Sequence[Any]) -> _Move:
    """A hop in node ids on node indices; :class:`InstanceError` naming an unknown node."""
    return _Move(*(instance.resolve(x, where=f) for f, x in zip(("node", "from", "to"), h, strict=True)))


def _hop_problem(
    v: int, x: int, y: int, adj: list[set[int]], hopping: Mapping[int, int], done: int, allowed: int, name: Any
) -> tuple[str, str] | None:
    """The first rule hop ``v: x -> y`` breaks at the round's start, as (problem, rule)."""
    if v in hopping:
        return f"{name(v)} already hops in this round (hop {hopping[v]})", "once-per-round"
    if done + 1 > allowed:
        if allowed == 0:
            return f"{name(v)} does not move (m = 0 in Gf)", "movement"
        return f"{name(v)} would make more than its m = {allowed} hops", "movement"
    if len(adj[v]) != 1:
        links = ", ".join(sorted(name(u) for u in adj[v]))
        return f"{name(v)} is not a leaf (linked to {links})", "leaf"
    if x not in adj[v]:
        return f"{name(v)} is not linked to {name(x)} (its link is {name(next(iter(adj[v])))})", "link"
    if y == v or y not in adj[x]:
        return f"{name(y)} is not a neighbour of {name(x)}", "neighbour"
    return None


def _table(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    widths = [max(len(h), *(len(row[i]) for row in body)) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in body]
    return lines


def _key(u: int, v: int) -> tuple[int, int]:
    return (u, v) if u < v else (v, u)


def _edges_of(parent: np.ndarray) -> list[tuple[int, int]]:
    return [(int(p), v) for v, p in enumerate(parent) if p >= 0]


def _adjacency(n: int, edges: Iterable[tuple[int, int]]) -> list[set[int]]:
    adj: list[set[int]] = [set() for _ in range(n)]
    for u, v in edges:
        adj[u].add(v)
        adj[v].add(u)
    return adj


def _tree_problem(n: int, adj: list[set[int]], n_edges: int) -> str:
    """Why the graph is not a connected tree, or ``""``."""
    if n_edges != n - 1:
        return f"the graph has {n_edges} edges, a tree on {n} nodes has {n - 1}"
    seen = {0}
    stack = [0]
    while stack:
        u = stack.pop()
        for w in adj[u]:
            if w not in seen:
                seen.add(w)
                stack.append(w)
    if len(seen) != n:
        return "the graph is disconnected"
    return ""
