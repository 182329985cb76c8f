"""A mission of phases whose traffic changes, with movement energy that carries over (``PROBLEM.md`` section 10).

- :mod:`.model`: :class:`Mission`, :class:`Phase`, :func:`read_mission` (validation);
- :mod:`.result`: :func:`~milp_topo.mission.result.replay` (each phase checked by the one evaluator and the
  simulator), :class:`MissionResult`;
- :mod:`.policies`: :func:`run_mission` with ``myopic``, ``reserve``, ``lookahead``, ``exact``;
- :mod:`.exact`: the dynamic program over (tree, energy left) and the tests' brute force;
- :mod:`.bounds`: the mission's lower bound;
- :mod:`.generate`: seeded missions; :mod:`.draw`: the plot and the animation.
"""

from .model import Mission, Phase, mission_from_dict, read_mission
from .policies import POLICIES, run_mission
from .result import MissionResult, PhaseResult, replay

__all__ = [
    "Mission",
    "Phase",
    "read_mission",
    "mission_from_dict",
    "POLICIES",
    "run_mission",
    "MissionResult",
    "PhaseResult",
    "replay",
]
