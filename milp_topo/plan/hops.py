"""The hop model: a hop, the round rule, the errors, and hops read from JSON.

A **hop** is a leaf ``v`` changing its single link from ``x`` to a neighbour
``y`` of ``x`` (``PROBLEM.md`` section 5).  Public hops name nodes by the user's
ids (:class:`Hop`); the builder and the simulator work on node indices
(:class:`Move`).

References
----------
.. [1] ``PROBLEM.md`` section 5; ``models/reconfiguration.md``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

from ..core.instance.instance import Instance, InstanceError, NodeId
from ..errors import MilpTopoError

__all__ = ["ROUND_RULE", "Hop", "Move", "ScheduleError", "NoTreeError", "rounds_from_json"]

Label = tuple[int, ...]

#: The rule of a round, in the words the plans and ``plan --json`` print.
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


class Move(NamedTuple):
    """A hop on node indices: the schedule's internal form of :class:`Hop`."""

    node: int
    from_: int
    to: int


def named_hop(ids: Sequence[NodeId], h: Move) -> Hop:
    """The :class:`Hop` in node ids of a :class:`Move`."""
    return Hop(ids[h.node], ids[h.from_], ids[h.to])


def resolve_hop(instance: Instance, h: Sequence[Any]) -> Move:
    """A hop in node ids on node indices; :class:`InstanceError` naming an unknown node."""
    return Move(*(instance.resolve(x, where=f) for f, x in zip(("node", "from", "to"), h, strict=True)))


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
