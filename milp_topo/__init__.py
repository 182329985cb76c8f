"""milp_topo: movement-constrained topology optimisation for teams of mobile robots.

Choose the final communication tree of a robot team that minimises aggregate
traffic when each robot may move only a limited number of hops and the network
stays connected throughout (Navaravong et al.), solved exactly by a Pyomo MILP
with HiGHS.

The public API, documented where you import it (``import milp_topo``; the API
reference's first page): an :class:`Instance` (from :func:`read_instance`,
:func:`read_ocst`, its final tree from :func:`read_tree`), :func:`solve` (every
method of :data:`METHODS`) and the :class:`Solution` it returns (its
:class:`Status` and :class:`Termination`), :func:`evaluate` (the one evaluator,
its :class:`Evaluation`), :func:`build_model` (the MILP, to extend) and
:func:`solution_from_model` (a checked solution from a model solved by any Pyomo
solver), :func:`build_plan` and :func:`simulate` (the reconfiguration plan, a
:class:`Plan`).  Every error a user's input can cause is a
:class:`MilpTopoError` (:class:`InstanceError`, :class:`OptionError`).  The
layers are described in ``models/architecture.md``.
"""

from .errors import InstanceError, MilpTopoError, OptionError, SolverBug
from .registry import METHODS

# The rest of the public API is loaded on first use (PEP 562), so that
# ``import milp_topo`` and ``milp-topo --version`` stay fast: numpy, networkx and
# scipy are imported only when a name that needs them is used, Pyomo only for the
# MILP builder.
_LAZY = {
    "gomory_hu": "core.bounds.gomory_hu",
    "Evaluation": "core.tree.evaluate",
    "evaluate": "core.tree.evaluate",
    "format_label": "core.tree.evaluate",
    "label_distance": "core.tree.evaluate",
    "traffic": "core.tree.evaluate",
    "Instance": "core.instance.instance",
    "read_instance": "core.instance.instance",
    "read_ocst": "core.instance.instance",
    "read_tree": "core.instance.instance",
    "RawResult": "core.contract.result",
    "Status": "core.contract.result",
    "Termination": "core.contract.result",
    "Solution": "core.contract.solution",
    "Plan": "plan.result",
    "build_plan": "plan.schedule",
    "simulate": "plan.simulate",
    "solve": "dispatch",
    "build_model": "exact.milp.model",
    "solution_from_model": "exact.milp.model",
}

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
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'milp_topo' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
