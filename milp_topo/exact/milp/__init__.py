"""The exact MILP: formulations, presolve, the HiGHS bridge and the method's policy.

- :mod:`.model`: :func:`build_model` (never solves), start values, reading a tree back;
- :mod:`.anchor`, :mod:`.ancestor`: the two formulations;
- :mod:`.presolve`: budget reductions;
- :mod:`.highs`: :func:`solve_model`, the hand-over to HiGHS;
- :mod:`.method`: :func:`solve_milp`, method ``milp``.
"""

from .highs import MilpResult, solve_model
from .method import solve_milp
from .model import DEFAULT_FORMULATION, FORMULATIONS, build_model, model_tree, set_start, solution_from_model

__all__ = [
    "DEFAULT_FORMULATION",
    "FORMULATIONS",
    "MilpResult",
    "build_model",
    "model_tree",
    "set_start",
    "solution_from_model",
    "solve_milp",
    "solve_model",
]
