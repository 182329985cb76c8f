"""A mission: the phases of one team's task, each with its own traffic, sharing one energy.

The file is an instance document (``instance.schema.json``) with a ``phases``
list instead of the top-level flows.  :func:`read_mission` validates the phases
itself and builds the base :class:`~milp_topo.core.instance.instance.Instance` (nodes,
initial tree, root, budgets ``h(v)``, mission-wide limits) through the public
instance reader, from the rest of the document.

Each phase gives a name, a duration ``d_t > 0`` (the weight of its traffic) and
its flows, as ``flows`` (a list of ``{source, target, rate}``) or ``flow_matrix``
(rows, or a ``.npy``/``.csv`` side file; a 3-D ``.npy`` of shape ``P x n x n`` is
indexed by the phase's position), and may add its own ``max_total_hops``,
``max_degree`` and ``default_max_degree`` (``PROBLEM.md`` section 10).

References
----------
.. [1] ``PROBLEM.md`` sections 9 and 10; ``models/mission.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..core.instance.instance import Instance, load_json
from ..errors import InstanceError

__all__ = ["Phase", "Mission", "read_mission", "mission_from_dict", "MAX_PHASES"]

#: Largest number of phases accepted (each phase holds an ``n x n`` flow matrix).
MAX_PHASES = 1000
_PHASE_KEYS = {"name", "duration", "description", "flows", "flow_matrix", "max_total_hops", "max_degree"}
_PHASE_KEYS |= {"default_max_degree"}


@dataclass(frozen=True, eq=False)
class Phase:
    """One phase of a mission.

    Attributes
    ----------
    name : str
    duration : float
        ``d_t > 0``: the weight of the phase's aggregate traffic in the objective.
    flows : numpy.ndarray
        ``f_t``, in the user's units (``n x n``, zero diagonal, read-only).
    max_total_hops : int or None
        The phase's own team budget (section 9), for this phase alone.
    max_degree : tuple of int or None
        The degree limits that apply in this phase (the mission's, overridden
        by the phase's own).
    """

    name: str
    duration: float
    flows: np.ndarray
    max_total_hops: int | None
    max_degree: tuple[int | None, ...]


@dataclass(frozen=True, eq=False)
class Mission:
    """A sequence of phases over one team (``PROBLEM.md`` section 10).

    Attributes
    ----------
    base : Instance
        Nodes, ``Gi``, the root, the mission's energy ``h(v)`` (``budgets``), the
        mission-wide team energy ``max_total_hops`` (the sum of all hops over
        all phases) and the default degree limits; its flows are zero.
    phases : tuple of Phase
    name, source : str

    Examples
    --------
    >>> m = mission_from_dict({"nodes": ["a", "b", "c"], "edges": [["a", "b"], ["b", "c"]], "root": "a",
    ...     "default_budget": 2, "phases": [{"name": "p1", "duration": 2, "flows": [
    ...     {"source": "a", "target": "c", "rate": 1.0}]}]})
    >>> m.n, [p.name for p in m.phases], m.phases[0].duration
    (3, ['p1'], 2.0)
    """

    base: Instance
    phases: tuple[Phase, ...]
    name: str = ""
    source: str = "<mission>"
    meta: Mapping[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of robots."""
        return self.base.n

    @property
    def nodes(self) -> tuple:
        """The user's node ids."""
        return self.base.nodes

    @property
    def root_index(self) -> int:
        """Index of the root (the same in every phase)."""
        return self.base.root_index()

    @cached_property
    def durations(self) -> np.ndarray:
        """``d_t`` per phase."""
        return np.array([p.duration for p in self.phases], dtype=np.float64)

    @cached_property
    def flow_scale(self) -> float:
        """One magnitude for the whole mission, the largest requirement ``f_t(u,v) + f_t(v,u)`` of any phase.

        Every phase is solved on its flows divided by this one number, so no
        answer depends on the unit of the rates and the phases keep their
        relative weights (1.0 when every flow is zero).
        """
        top = max((float((p.flows + p.flows.T).max()) for p in self.phases), default=0.0)
        return top if top > 0 and math.isfinite(top) else 1.0

    def phase_instance(
        self,
        t: int,
        initial: Sequence[tuple[int, int]] | np.ndarray | None = None,
        budgets: Sequence[int | None] | None = None,
        *,
        max_total_hops: int | None = None,
        normalized: bool = True,
    ) -> Instance:
        """The rooted problem of phase ``t`` (0-based): ``Gi`` = ``initial``, budgets ``h_t``.

        Parameters
        ----------
        t : int
            The phase (0-based).
        initial : list of tuple of int or numpy.ndarray, optional
            ``G_{t-1}``; default ``Gi``.
        budgets : sequence, optional
            ``h_t(v)`` in node order; default the mission's ``h(v)``.
        max_total_hops : int, optional
            The team budget of this phase (the caller combines the phase's own
            cap with what is left of the mission's team energy).
        normalized : bool
            Flows divided by :attr:`flow_scale` (default), else the user's.
        """
        phase = self.phases[t]
        edges = self.base.edges if initial is None else _edges(initial)
        flows = phase.flows / self.flow_scale if normalized else phase.flows
        inst = replace(
            self.base,
            edges=tuple(edges),
            flows=flows,
            budgets=self.base.budgets if budgets is None else tuple(budgets),
            max_total_hops=max_total_hops,
            max_degree=phase.max_degree,
            name=f"{self.name}:{phase.name}",
        )
        return inst

    def team_cap(self, t: int, spent: int) -> int | None:
        """Phase ``t``'s team budget: its own cap and what is left of the mission's team energy."""
        caps = [c for c in (self.phases[t].max_total_hops,) if c is not None]
        if self.base.max_total_hops is not None:
            caps.append(max(self.base.max_total_hops - spent, 0))
        return min(caps) if caps else None


def _edges(tree: Any) -> list[tuple[int, int]]:
    if isinstance(tree, np.ndarray):
        return [(int(p), v) for v, p in enumerate(tree.tolist()) if p >= 0]
    return [(int(u), int(v)) for u, v in tree]


def read_mission(path: str | Path) -> Mission:
    """Read and validate a mission file (an instance document with ``phases``).

    Raises
    ------
    InstanceError
        One line naming the file, the field (``phases[1].duration``) and the value.
    """
    return mission_from_dict(load_json(path, "mission"), source=str(path), base_dir=Path(path).parent)


def mission_from_dict(data: Any, *, source: str = "<mission>", base_dir: str | Path | None = None) -> Mission:
    """Validate a decoded mission document; see :func:`read_mission`."""
    if not isinstance(data, Mapping):
        raise InstanceError(source, "<top level>", f"expected a JSON object, got {type(data).__name__}")
    if "phases" not in data:
        raise InstanceError(source, "phases", "missing required field (a mission is a list of phases)")
    for key in ("flows", "flow_matrix"):
        if key in data:
            raise InstanceError(source, key, "a mission gives its flows in each phase, not at the top level")
    raw = data["phases"]
    if not isinstance(raw, list) or not raw:
        raise InstanceError(source, "phases", f"expected a non-empty list of phases, got {_short(raw)}")
    if len(raw) > MAX_PHASES:
        raise InstanceError(source, "phases", f"{len(raw)} phases: at most {MAX_PHASES} are supported")
    rest = {k: v for k, v in data.items() if k != "phases"}
    base = Instance.from_dict(rest, source=source, base_dir=base_dir)
    if base.root is None:
        raise InstanceError(source, "root", "a mission needs a root (the same in every phase)")
    if base_dir is None:
        base_dir = Path(source).parent if not source.startswith("<") else Path()
    skeleton = {"nodes": list(base.nodes), "edges": [[base.nodes[u], base.nodes[v]] for u, v in base.edges]}
    phases: list[Phase] = []
    names: set[str] = set()
    for t, item in enumerate(raw):
        phase = _phase(item, t, len(raw), base, skeleton, source, Path(base_dir))
        if phase.name in names:
            raise InstanceError(source, f"phases[{t}].name", f"duplicate phase name {_short(phase.name)}")
        names.add(phase.name)
        phases.append(phase)
    mission = Mission(base=base, phases=tuple(phases), name=base.name, source=source, meta=dict(base.meta))
    _check_scale(mission)
    return mission


def _phase(item: Any, t: int, count: int, base: Instance, skeleton: dict, source: str, base_dir: Path) -> Phase:
    where = f"phases[{t}]"
    if not isinstance(item, Mapping):
        raise InstanceError(source, where, f"expected an object {{name, duration, flows}}, got {_short(item)}")
    unknown = sorted(map(str, set(item) - _PHASE_KEYS))
    if unknown:
        raise InstanceError(source, f"{where}.{unknown[0]}", f"unknown key (allowed: {', '.join(sorted(_PHASE_KEYS))})")
    name = item.get("name", f"phase {t + 1}")
    if not isinstance(name, str) or not name:
        raise InstanceError(source, f"{where}.name", f"expected a non-empty string, got {_short(name)}")
    duration = item.get("duration", 1.0)
    if isinstance(duration, bool) or not isinstance(duration, int | float):
        raise InstanceError(source, f"{where}.duration", f"expected a positive number, got {_short(duration)}")
    try:
        as_float = float(duration)
    except OverflowError:  # an integer past the float range
        as_float = math.inf
    if not (math.isfinite(as_float) and as_float > 0):
        raise InstanceError(source, f"{where}.duration", f"must be positive and finite, got {_short(duration)}")
    if "flows" in item and "flow_matrix" in item:
        raise InstanceError(source, f"{where}.flow_matrix", "give either flows or flow_matrix, not both")
    if "flows" not in item and "flow_matrix" not in item:
        raise InstanceError(source, f"{where}.flows", "missing required field (flows or flow_matrix)")
    raw = item.get("flow_matrix")
    try:
        if isinstance(raw, str) and raw.lower().endswith(".npy") and _ndim(base_dir / raw, source, where) == 3:
            flows = _slice_of(base_dir / raw, t, count, base, source, where)
        else:
            doc = dict(skeleton)
            doc["flows" if "flows" in item else "flow_matrix"] = item.get("flows", raw)
            flows = Instance.from_dict(doc, source=source, base_dir=base_dir).flows
        limits = {k: item[k] for k in ("max_degree", "default_max_degree") if k in item}
        if "default_max_degree" in limits:
            degrees = base.with_limits(default_max_degree=limits["default_max_degree"]).max_degree
        else:
            degrees = base.max_degree
        if limits.get("max_degree") is not None:
            if not isinstance(limits["max_degree"], Mapping):
                raise InstanceError(
                    source, "max_degree", f"expected an object node -> degree limit, got {_short(limits['max_degree'])}"
                )
            degrees = replace(base, max_degree=degrees).with_limits(max_degree=limits["max_degree"]).max_degree
        hops = base.with_limits(max_total_hops=item.get("max_total_hops")).max_total_hops
    except InstanceError as exc:
        field_name = exc.field if exc.field.startswith(where) else f"{where}.{exc.field}"
        raise InstanceError(source, field_name, exc.problem) from None
    return Phase(name=name, duration=float(duration), flows=flows, max_total_hops=hops, max_degree=degrees)


def _ndim(path: Path, source: str, where: str) -> int:
    """The number of dimensions of a ``.npy`` side file, read from its header only."""
    try:
        with open(path, "rb") as fh:
            if fh.read(6) != b"\x93NUMPY":
                return 2  # the instance reader names the problem
        return int(np.load(path, mmap_mode="r", allow_pickle=False).ndim)
    except (OSError, ValueError, EOFError):
        return 2  # the instance reader gives the one-line error


def _slice_of(path: Path, t: int, count: int, base: Instance, source: str, where: str) -> np.ndarray:
    """Phase ``t``'s ``n x n`` slice of a 3-D ``P x n x n`` side file, checked as any flow matrix."""
    n = base.n
    a = np.load(path, mmap_mode="r", allow_pickle=False)
    if a.shape != (count, n, n):
        raise InstanceError(
            source, f"{where}.flow_matrix", f"expected a {count} x {n} x {n} array in {path.name}, got {a.shape}"
        )
    if a.dtype.kind not in "fiu":
        raise InstanceError(source, f"{where}.flow_matrix", f"rates must be real numbers, got {a.dtype} in {path.name}")
    m = np.array(a[t], dtype=np.float64)
    diagonal = np.flatnonzero(np.diagonal(m))
    if len(diagonal):
        i = int(diagonal[0])
        raise InstanceError(
            source,
            f"{where}.flow_matrix[{i}][{i}] (in {path.name})",
            f"flow from a node to itself must be 0, got {float(m[i, i])!r}",
        )
    try:
        return replace(base, flows=m).flows  # the instance's own rate rules
    except InstanceError as exc:
        raise InstanceError(source, f"{where}.flow_matrix (in {path.name}): {exc.field}", exc.problem) from None


#: The largest weighted total accepted: sums of ``d_t T_t`` stay far from the float range's end.
MAX_WEIGHTED_TOTAL = 1e300


def _check_scale(mission: Mission) -> None:
    """Every phase's flows, divided by the mission's one scale, must still be valid rates; the
    weighted total ``sum_t d_t T_t`` of every sequence must be a finite float (in the user's units
    and in the normalised ones): the same one-line refusal as a rate that overflows."""
    total = 0.0
    hops = max(mission.n - 1, 1)  # no pair is further apart than n - 1 hops
    scale = max(mission.flow_scale, 1.0)
    for t, phase in enumerate(mission.phases):
        most = float(phase.flows.sum()) / mission.flow_scale * hops * scale  # T_t of any tree, at most
        total += phase.duration * most
        if not total <= MAX_WEIGHTED_TOTAL:
            raise InstanceError(
                mission.source,
                f"phases[{t}].duration",
                f"{_short(phase.duration)} times the phase's traffic takes the mission's weighted total past "
                f"{MAX_WEIGHTED_TOTAL:g} (floats overflow): give the durations in a larger unit",
            )
    for t in range(len(mission.phases)):
        try:
            mission.phase_instance(t)
        except InstanceError as exc:
            raise InstanceError(
                mission.source,
                f"phases[{t}].flows",
                f"divided by the mission's largest requirement {mission.flow_scale!r} the rates leave the normal "
                f"float range ({exc.problem}); narrow the range across phases",
            ) from None


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
