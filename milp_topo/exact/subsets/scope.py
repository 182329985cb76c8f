"""Where the subset DP applies and what it will cost, without loading its compiled loops (numba)."""

from __future__ import annotations

import numpy as np

from ...core.bounds.team_budget import team_binds
from ...core.instance.instance import Instance
from .layout import plan

__all__ = ["MAX_OPEN", "MAX_ENTRIES", "PLANNED_PAIRS_PER_SECOND", "applies", "counted_hops", "estimated_seconds"]

#: No table of the DP ranges over more open robots than this, nor an anchor over more robots that can hang
#: below it (``2^24`` floats a table, ``3^24`` pairs a product).
MAX_OPEN = 24


#: At most this many array entries are held (the staying robots' tables with one robot's fold, or an anchor's
#: forests while they are built, times the hop columns).
MAX_ENTRIES = 1 << 26


def counted_hops(instance: Instance) -> int | None:
    """The hops the DP must count for this instance: its team budget when one may bind, else none."""
    return instance.max_total_hops if team_binds(instance) else None


def applies(instance: Instance, root: int, *, hops: int | None = None, anchors: np.ndarray | None = None) -> str | None:
    """Why the DP cannot solve this instance, or ``None`` when it can.

    ``hops``: the DP counts the team's movement up to that many hops (a team budget
    is then within its reach when ``hops`` is at most the budget).
    """
    if team_binds(instance) and (hops is None or hops > instance.max_total_hops):
        return "a team movement budget that may bind is modelled by the subset DP only with its hops counted up to it"
    columns = 1 if hops is None else hops + 1
    p = plan(instance, root, columns, widest=MAX_OPEN, anchors=anchors)
    if p.widest > MAX_OPEN:
        return f"a table over {p.widest} or more open movable robots, more than the subset DP's {MAX_OPEN}"
    links = int(max(instance.degree_caps().max(), 1))
    held = max(p.entries + p.steps, (links + 2) * (1 << p.widest) * columns)
    if held > MAX_ENTRIES:
        return f"{held} table entries, more than {MAX_ENTRIES}"
    return None


#: The pairs :func:`~.layout.plan` counts (an upper count) that the DP gets through a second: about half of
#: the 1.1-1.5e9 measured on uniform n = 50, d = 4, h_max 10 (seeds 0 and 2: 2.2e9 in 2.0 s of loops, 8.8e9
#: in 6.0 s).  The deadline itself is kept by the pair budgets of the loops (``dp.PAIRS_PER_SECOND``).
PLANNED_PAIRS_PER_SECOND = 6e8


def estimated_seconds(
    instance: Instance, root: int, *, hops: int | None = None, anchors: np.ndarray | None = None
) -> float:
    """A rough upper estimate of the DP's seconds: its planned pairs at :data:`PLANNED_PAIRS_PER_SECOND`.

    Counting hops up to ``hops`` multiplies the work of each pair of sets by up to
    ``(hops + 1)(hops + 2) / 2``, which the plan counts.  Half a second is added for
    loading the compiled loops.
    """
    columns = 1 if hops is None else hops + 1
    return 0.5 + plan(instance, root, columns, anchors=anchors).pairs / PLANNED_PAIRS_PER_SECOND
