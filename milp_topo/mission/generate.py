"""Seeded missions from the existing traffic patterns (``milp-topo generate --mission KIND``).

- ``explore-converge-split``: ``uniform`` traffic (exploring, duration 1), then
  ``convergecast`` (everyone streams to the base, duration 3), then ``teams``
  (the team splits, duration 2).  The three phases are
  :func:`milp_topo.generators.patterns.make_instance` of the same ``(n, seed)``, so they
  share the tree, the root and the budgets.
- ``shifting-hotspot``: ``phases`` phases (default 4) of duration 1, each the
  light ``U(0,1)/(n-1)`` background plus one heavy pair carrying ``U(20, 50)``
  times a robot's whole background, drawn anew every phase (its own seeded stream).

Every phase's flows total 1, so the durations alone weigh the phases.  The command
line (``milp-topo generate --mission``, its flags, ``-o``/``--force`` and what it
prints) is :mod:`milp_topo.cli.commands.generate`'s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import OptionError
from ..generators.patterns import HOT_FACTOR, make_instance

__all__ = ["MISSION_KINDS", "make_mission"]

MISSION_KINDS = ("explore-converge-split", "shifting-hotspot")
_ECS = (("explore", "uniform", 1.0), ("converge", "convergecast", 3.0), ("split", "teams", 2.0))
_TAG = 0x6D697373  # "miss": the hotspot pairs' own stream, apart from the traffic module's


def make_mission(kind: str, n: int, *, seed: int = 0, hmax: int | None = 3, phases: int = 4) -> dict[str, Any]:
    """Mission number ``seed`` of kind ``kind`` as a JSON-able document (``read_mission``'s input).

    Examples
    --------
    >>> doc = make_mission("explore-converge-split", 5, seed=1, hmax=2)
    >>> [(p["name"], p["duration"]) for p in doc["phases"]]
    [('explore', 1.0), ('converge', 3.0), ('split', 2.0)]
    """
    if kind not in MISSION_KINDS:
        raise OptionError("--mission", f"unknown mission kind {kind!r} (choose from {', '.join(MISSION_KINDS)})")
    if isinstance(phases, bool) or not isinstance(phases, int) or phases < 1:
        raise OptionError("--phases", f"expected an integer >= 1, got {phases!r}")
    base = make_instance("uniform", n, seed=seed, hmax=hmax)
    doc = base.to_dict(flows_as="list")
    doc.pop("flows", None)
    doc["name"] = f"{kind}-n{n}-s{seed}-h{'inf' if hmax is None else hmax}"
    doc["generator"] = {"kind": "mission", "mission": kind, "n": n, "seed": seed, "hmax": hmax}
    out: list[dict[str, Any]] = []
    if kind == "explore-converge-split":
        for name, traffic, duration in _ECS:
            flows = make_instance(traffic, n, seed=seed, hmax=hmax).flows
            out.append(_phase(name, duration, flows))
    else:
        doc["generator"]["phases"] = phases
        background = base.flows * (n / 2)  # U(0,1)/(n-1) in scale: the flows total 1 over n(n-1) pairs
        for t in range(phases):
            flows = np.array(background, dtype=np.float64)
            rng = np.random.default_rng([n, seed, _TAG, t])
            if n >= 2:
                u, v = (int(x) for x in rng.choice(n, size=2, replace=False))
                flows[u, v] += float(rng.uniform(*HOT_FACTOR)) * 0.5
            total = flows.sum()
            out.append(_phase(f"hotspot {t + 1}", 1.0, flows / total if total > 0 else flows))
    doc["phases"] = out
    return doc


def _phase(name: str, duration: float, flows: np.ndarray) -> dict[str, Any]:
    n = len(flows)
    if n >= 200:
        return {"name": name, "duration": duration, "flow_matrix": np.asarray(flows).tolist()}
    src, dst = np.nonzero(flows)
    rates = [
        {"source": int(s), "target": int(t), "rate": float(flows[s, t])}
        for s, t in zip(src.tolist(), dst.tolist(), strict=True)
    ]
    return {"name": name, "duration": duration, "flows": rates}
