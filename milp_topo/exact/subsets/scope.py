"""Where the subset DP applies and what it will cost, without loading its compiled loops (numba)."""

from __future__ import annotations

from ...core.bounds.nonmoving import forced_nonmoving
from ...core.bounds.team_budget import team_binds
from ...core.instance.instance import Instance

__all__ = ["MAX_MOVABLE", "MAX_ENTRIES", "applies", "counted_hops", "estimated_seconds"]

#: Above this many movable robots the DP is not run (``2^m`` floats an array, ``3^m`` pairs a product).
MAX_MOVABLE = 20


#: At most this many array entries are held (the staying robots' tables, ``n 2^m`` floats).
MAX_ENTRIES = 1 << 25


def counted_hops(instance: Instance) -> int | None:
    """The hops the DP must count for this instance: its team budget when one may bind, else none."""
    return instance.max_total_hops if team_binds(instance) else None


def applies(instance: Instance, root: int, *, hops: int | None = None) -> str | None:
    """Why the DP cannot solve this instance, or ``None`` when it can.

    ``hops``: the DP counts the team's movement up to that many hops (a team budget
    is then within its reach when ``hops`` is at most the budget).
    """
    if team_binds(instance) and (hops is None or hops > instance.max_total_hops):
        return "a team movement budget that may bind is modelled by the subset DP only with its hops counted up to it"
    m = int((~forced_nonmoving(instance, root)).sum())
    if m > MAX_MOVABLE:
        return f"{m} movable robots, more than the subset DP's {MAX_MOVABLE}"
    columns = 1 if hops is None else hops + 1
    if instance.n * (1 << m) * columns > MAX_ENTRIES:
        return f"{instance.n} x 2^{m} x {columns} table entries, more than {MAX_ENTRIES}"
    return None


#: An upper estimate of the DP's seconds at m = 20 movable robots and n = 30 (``benchmarks/bench_subsets.py``:
#: 19-34 s); each robot fewer divides it by about 4 (m = 19: 5-8 s, m = 18: 1.7-2 s).
SECONDS_AT_20 = 40.0


def estimated_seconds(instance: Instance, root: int, *, hops: int | None = None) -> float:
    """A rough upper estimate of the DP's seconds: :data:`SECONDS_AT_20` scaled by ``4^(m - 20)`` and ``n / 30``.

    Counting hops up to ``hops`` multiplies the work of each pair of sets by up to
    ``(hops + 1)(hops + 2) / 2``.
    """
    m = int((~forced_nonmoving(instance, root)).sum())
    pairs = 1.0 if hops is None else (hops + 1) * (hops + 2) / 2.0
    return SECONDS_AT_20 * 4.0 ** (m - 20) * max(instance.n, 1) / 30.0 * pairs
