"""The reconfiguration plan of one final tree: Algorithm 1's messages and the hop rounds.

:class:`Plan` holds the evaluator's verdict on ``Gf``, the ``M.Dest`` message of
every moving node (:class:`Message`) and the hop schedule in rounds; it is made
by :func:`~.schedule.build_plan` and checked by :func:`~.simulate.simulate`.

References
----------
.. [1] Navaravong et al., section III, Algorithm 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..core.instance.instance import Instance, NodeId
from ..core.tree.evaluate import Evaluation, format_label
from ..core.tree.parent_array import root_tree
from .hops import ROUND_RULE, Hop, Label, Move, resolve_hop
from .simulate import replay

__all__ = ["Message", "Plan"]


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
    def _moves(self) -> tuple[tuple[Move, ...], ...]:
        """:attr:`rounds` on node indices."""
        return tuple(tuple(resolve_hop(self.instance, h) for h in r) for r in self.rounds)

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
            for edges in replay(self.evaluation, self._moves)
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

    # ------------------------------------------------------------ for people
    SHOWN_ROUNDS = 4  # rounds that str() and the HTML table list; the rest are counted

    def __repr__(self) -> str:
        """The key figures; never the trees (``str()`` says more)."""
        return (
            f"Plan(instance={self.instance.name!r}, root={self.evaluation.root!r}, rounds={self.num_rounds}, "
            f"total_hops={self.total_hops}, messages={len(self.messages)})"
        )

    def _rows(self) -> list[tuple[str, str]]:
        """(key, value) rows of :meth:`__str__` and :meth:`_repr_html_`: traffic, moves, the first rounds."""
        from ..present.text import few, hops, moves_text, traffic_change, violations_text

        ev = self.evaluation
        rows = [
            ("traffic", traffic_change(ev.initial_cost, ev.cost)),
            ("moves", moves_text(ev)),
            ("schedule", f"{hops(self.total_hops)} in {self.num_rounds} round{'' if self.num_rounds == 1 else 's'}"),
        ]
        if ev.violations:
            rows.append(("limits", violations_text(ev)))
        for k, r in enumerate(self.rounds[: self.SHOWN_ROUNDS], start=1):
            rows.append((f"round {k}", few([f"{h.node}: {h.from_} -> {h.to}" for h in r], limit=4, sep="; ")))
        rest = self.num_rounds - self.SHOWN_ROUNDS
        if rest > 0:
            rows.append(("...", f"and {rest} more round{'' if rest == 1 else 's'}"))
        return rows

    def __str__(self) -> str:
        """A few lines: traffic before and after, the moves, the schedule's size and its first rounds.

        Examples
        --------
        >>> from milp_topo import read_instance, read_tree, evaluate
        >>> from milp_topo.plan import build_plan
        >>> inst = read_instance("instances/paper_example.json")
        >>> print(build_plan(evaluate(inst, read_tree("instances/paper_example_final.json", inst)[0])))
        Plan for paper-example (n = 6, root A)
          traffic   2.85 -> 1.85  (reduction 35.09%)
          moves     2 nodes, 6 hops: D (2 hops), E (4 hops)
          schedule  6 hops in 4 rounds
          round 1   E: D -> B
          round 2   D: B -> A; E: B -> A
          round 3   D: A -> C; E: A -> C
          round 4   E: C -> D
        """
        from ..present.text import text_block, title_of

        return text_block(title_of("Plan", self.instance, root=self.evaluation.root), self._rows())

    def _repr_html_(self) -> str:
        """Jupyter's display: a small table and, up to :data:`~milp_topo.present.text.MAX_DRAWN_NODES` nodes,
        ``Gi`` and ``Gf`` as SVG."""
        from ..present.text import MAX_DRAWN_NODES, figure_svg, html_block, note, title_of

        n = self.instance.n
        if n <= MAX_DRAWN_NODES:
            from ..present.picture import draw_before_after

            figure = figure_svg(draw_before_after(self.evaluation))
        else:
            figure = note(f"trees not drawn: {n} nodes (more than {MAX_DRAWN_NODES})")
        return html_block(title_of("Plan", self.instance, root=self.evaluation.root), self._rows(), figure)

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
