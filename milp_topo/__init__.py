"""milp_topo: movement-constrained topology optimisation for teams of mobile robots.

Choose the final communication tree of a robot team that minimises aggregate
traffic when each robot may move only a limited number of hops and the network
stays connected throughout (Navaravong et al.), solved exactly by a Pyomo MILP
with HiGHS.

The public API: :class:`Instance` and the readers, :func:`evaluate` (the one
evaluator), :func:`solve` (every method of :data:`METHODS`), :func:`build_model`
(the MILP, to extend) and :func:`solution_from_model` (a checked solution from a
model solved by any Pyomo solver).  The layers are described in
``models/architecture.md``.
"""

from .core.bounds import gomory_hu
from .core.evaluate import Evaluation, evaluate, format_label, label_distance, traffic
from .core.instance import Instance, read_instance, read_ocst, read_tree
from .core.result import RawResult, Status, Termination
from .core.solution import Solution
from .errors import InstanceError, MilpTopoError, OptionError, SolverBug
from .plan.schedule import Plan, build_plan, simulate
from .registry import METHODS
from .solve import solve

__version__ = "0.1.0"

__all__ = [
    "Instance",
    "InstanceError",
    "MilpTopoError",
    "OptionError",
    "SolverBug",
    "read_instance",
    "read_ocst",
    "read_tree",
    "Evaluation",
    "evaluate",
    "traffic",
    "format_label",
    "label_distance",
    "gomory_hu",
    "Plan",
    "build_plan",
    "simulate",
    "RawResult",
    "Solution",
    "Status",
    "Termination",
    "solve",
    "METHODS",
    "build_model",
    "solution_from_model",
    "__version__",
]


def __getattr__(name: str):
    # Pyomo takes ~1 s to import; load the MILP builder only when asked for.
    if name in ("build_model", "solution_from_model"):
        from .exact.milp import model

        return getattr(model, name)
    raise AttributeError(f"module 'milp_topo' has no attribute {name!r}")
