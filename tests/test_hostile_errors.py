"""Every package error survives pickling: a worker process's error reaches the parent as the same one line.

Issue 28 item 7: ``InstanceError`` raised in a worker became ``TypeError:
InstanceError.__init__() missing 2 required positional arguments`` and a
``BrokenProcessPool`` traceback.
"""

from __future__ import annotations

import importlib
import inspect
import pickle
import pkgutil
from pathlib import Path

import pytest

import milp_topo
from milp_topo.errors import InstanceError, MilpTopoError, OptionError, SolverBug
from milp_topo.exact.milp.fewest_hops import NoTreeAtOptimum
from milp_topo.experiments.results import ResultsLocked
from milp_topo.plan.hops import NoTreeError, ScheduleError

EXAMPLES = [
    InstanceError("inst.json", "nodes", "brute force enumerates n^(n-2) trees; n=12 > 9"),
    OptionError("--workers", "expected a positive integer"),
    ScheduleError("round 2: not a leaf", round_number=2, hop_number=1, rule="leaf"),
    NoTreeError("no tree to plan"),
    ResultsLocked(Path("r.csv"), "pid 7"),
    SolverBug("the evaluator disagrees"),
    NoTreeAtOptimum("fewest hops: no feasible tree has traffic within 1e-09 of 2.0"),
    InstanceError("inst.json", "<file>", "cannot read the instance: no such file"),
]


@pytest.mark.parametrize("error", EXAMPLES, ids=lambda e: type(e).__name__)
def test_the_error_pickles_to_the_same_message_and_attributes(error):
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error) and str(back) == str(error) and vars(back) == vars(error)


def _package_errors() -> set[type]:
    for info in pkgutil.walk_packages(milp_topo.__path__, "milp_topo."):
        if ".cli" in info.name or info.name.endswith("__main__"):
            continue
        try:
            importlib.import_module(info.name)
        except ImportError:  # an optional extra
            continue
    found: set[type] = set()
    stack = [MilpTopoError, SolverBug]
    while stack:
        cls = stack.pop()
        found.add(cls)
        stack.extend(cls.__subclasses__())
    return {c for c in found if c.__module__.startswith("milp_topo")}


def test_every_package_error_class_is_among_the_examples():
    """A new error class must be added above (and so be shown to pickle)."""
    assert _package_errors() <= {type(e) for e in EXAMPLES} | {MilpTopoError}
    assert all("__reduce__" not in vars(c) for c in _package_errors() if c.__name__ != "_Picklable")
    assert inspect.isclass(MilpTopoError)
