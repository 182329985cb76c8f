"""A window of a mission, its phases ``first`` to ``last - 1`` planned together from one known state.

Every method that plans or bounds several phases at once works on a :class:`Window`:
the joint MILP (:mod:`milp_topo.mission.joint`), the rolling-horizon policy (a window
from the state the earlier phases left) and the mission's lower bound (a window
*relaxed* to start from ``Gi`` with the whole energy, valid by the triangle inequality
on movement, ``models/mission.md``).

A window's phase ``j`` (0-based inside the window, phase ``first + j`` of the mission)
has the rooted problem :meth:`Window.instance`: its flows (in the mission's one
normalised unit), the window's start tree as its initial tree, the window's budgets
and what is left of the team energy, and its degree limits.  Its own team budget
(``max_total_hops`` of the phase) applies to the move from the start tree only for
``j = 0`` and only when :attr:`Window.first_cap` holds: the other phases' trees are
reached through earlier phases, and their own caps are rows of the joint model.

References
----------
.. [1] ``PROBLEM.md`` sections 9 and 10; ``models/mission.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..core.instance.instance import Instance
from .model import Mission

__all__ = ["Window", "after_move"]


@dataclass(frozen=True, eq=False)
class Window:
    """Phases ``first`` to ``last - 1`` of ``mission``, started from ``start`` with ``budgets`` and ``team_left``.

    Attributes
    ----------
    mission : Mission
    first, last : int
        The window's phases (0-based, ``last`` excluded; ``0 <= first < last <= P``).
    start : numpy.ndarray
        The tree before phase ``first`` (a parent array of node indices rooted at the root).
    budgets : tuple of int or None
        Each robot's energy at the start (``None``: unlimited).
    team_left : int or None
        The mission's team energy left (``None``: the mission has none).
    first_cap : bool
        Phase ``first``'s own team budget bounds the move from ``start`` (``True`` for a
        real state; ``False`` for a relaxed window from ``Gi`` that skips earlier phases).

    Examples
    --------
    >>> from milp_topo.mission.model import mission_from_dict
    >>> m = mission_from_dict({"nodes": [0, 1, 2], "edges": [[0, 1], [1, 2]], "root": 0, "default_budget": 1,
    ...     "phases": [{"flows": [{"source": 0, "target": 2, "rate": 4.0}]}, {"flows": []}]})
    >>> w = Window.relaxed(m, 1, 2)
    >>> w.size, w.instance(0).budgets, w.first_cap
    (1, (1, 1, 1), False)
    """

    mission: Mission
    first: int
    last: int
    start: np.ndarray
    budgets: tuple[int | None, ...]
    team_left: int | None
    first_cap: bool = True

    def __post_init__(self) -> None:
        if not 0 <= self.first < self.last <= len(self.mission.phases):
            raise ValueError(f"a window needs 0 <= first < last <= {len(self.mission.phases)}")

    @classmethod
    def of_state(
        cls, mission: Mission, first: int, last: int, start: np.ndarray | None, budgets: Sequence | None, spent: int
    ) -> Window:
        """The window from a real state: ``start`` (``None``: ``Gi``), the energy left and the team hops ``spent``."""
        parent = mission.base.initial_parent(mission.root_index) if start is None else np.asarray(start)
        team = mission.base.max_total_hops
        left = None if team is None else max(int(team) - int(spent), 0)
        energy = tuple(mission.base.budgets if budgets is None else budgets)
        return cls(mission, first, last, parent.astype(np.int64), energy, left, True)

    @classmethod
    def relaxed(cls, mission: Mission, first: int, last: int) -> Window:
        """Phases ``first .. last - 1`` from ``Gi`` with the whole energy: a relaxation of every sequence.

        By the triangle inequality on movement (``models/mission.md``) the trees of
        phases ``first .. last - 1`` of any feasible sequence are a feasible sequence
        of this window; phase ``first``'s own team budget is dropped unless ``first`` is 0.
        """
        w = cls.of_state(mission, first, last, None, None, 0)
        return cls(w.mission, first, last, w.start, w.budgets, w.team_left, first == 0)

    @property
    def size(self) -> int:
        """The number of phases."""
        return self.last - self.first

    @property
    def durations(self) -> np.ndarray:
        return self.mission.durations[self.first : self.last]

    @property
    def root(self) -> int:
        return self.mission.root_index

    def cap(self, j: int) -> int | None:
        """Phase ``j``'s own team budget (the phase's ``max_total_hops``)."""
        return self.mission.phases[self.first + j].max_total_hops

    def team(self, j: int) -> int | None:
        """The team budget of phase ``j``'s rooted problem from :attr:`start` (see the module's docstring)."""
        caps = [c for c in (self.team_left, self.cap(j) if j == 0 and self.first_cap else None) if c is not None]
        return min(caps) if caps else None

    def instance(self, j: int) -> Instance:
        """Phase ``j``'s rooted problem from :attr:`start`, flows in the mission's normalised unit."""
        return self._instances[j]

    @cached_property
    def _instances(self) -> list[Instance]:
        return [
            self.mission.phase_instance(self.first + j, self.start, self.budgets, max_total_hops=self.team(j))
            for j in range(self.size)
        ]


def after_move(budgets: Sequence[int | None], movement: np.ndarray) -> tuple[int | None, ...]:
    """The energy left after a move: each finite budget less the robot's hops."""
    return tuple(None if b is None else int(b) - int(movement[v]) for v, b in enumerate(budgets))
