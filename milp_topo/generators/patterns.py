"""Seeded instances with the traffic robot teams produce (issue 11; ``models/experiments.md``).

:func:`make_instance` builds an instance from three ingredients, each named by
a keyword: the **traffic** pattern (:data:`TRAFFIC_KINDS`), the initial **tree**
(:data:`TREE_KINDS`) and the **budgets** (``hmax`` and ``budget_model``).

Randomness comes in fixed streams, so that one ingredient never shifts another:

- the paper's stream ``default_rng([n, seed])`` draws, in the paper's order, the
  Pruefer sequence (the ``uniform`` tree), the root, then the ``U(0,1)`` matrix
  (the ``uniform`` traffic, and the background of ``hotspot`` and ``teams``).
  The Pruefer sequence is drawn whatever the tree, so every tree and every
  pattern of one ``(n, seed)`` share the root;
- every other ingredient has its own stream ``default_rng([n, seed, 0x74726166, k])``
  (``k`` in ``_STREAM``): the positions (shared by the ``geometric`` tree and
  the ``gravity`` flows), the recursive tree, and each pattern's own parameters;
- the budgets come from the paper's stream ``default_rng([n, seed, hmax])``.

So ``make_instance("uniform", n, seed=s, hmax=h)`` is
:func:`milp_topo.generators.paper_instances.paper_instance` ``(n, s, h)`` (same tree, root,
flows and budgets), and the ``mixed`` pattern's components are the other
patterns' own flows.

References
----------
.. [1] ``PROBLEM.md`` section 8 (the paper's set-up); issue 11, item 1.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..core.instance.instance import Instance
from ..core.tree.parent_array import random_tree_edges
from ..errors import OptionError

__all__ = ["TRAFFIC_KINDS", "TREE_KINDS", "BUDGET_MODELS", "default_tree", "make_instance"]

#: The traffic patterns :func:`make_instance` draws.
TRAFFIC_KINDS = ("uniform", "convergecast", "hotspot", "teams", "gravity", "mixed")
#: The initial trees :func:`default_tree` draws.
TREE_KINDS = ("uniform", "recursive", "geometric")
BUDGET_MODELS = ("uniform", "max")

# The parameters of the patterns (written in models/experiments.md, "Traffic patterns").
RATE_SIGMA = 0.5  # convergecast: uplink rate per robot ~ LogNormal(0, RATE_SIGMA), median 1
DOWNLINK_SHARE = 0.05  # convergecast: base station -> robot = this share of the robot's uplink
HOT_FACTOR = (20.0, 50.0)  # hotspot: a heavy pair carries U(20, 50) times a robot's whole background
TEAM_COUNTS = (2, 4)  # teams: k ~ U{2..4}, at most n // 2 (every team has two robots or more)
INTRA_SHARE = 0.9  # teams: share of all traffic inside the teams
MASS_SIGMA = 0.5  # gravity: mass per robot ~ LogNormal(0, MASS_SIGMA)
MIXED_PARTS = ("uniform", "convergecast", "hotspot", "teams", "gravity")  # mixed: Dirichlet(1, ..., 1) weights

_TAG = 0x74726166  # "traf": keeps these streams apart from the paper's [n, seed] and [n, seed, hmax]
_STREAM = {"positions": 1, "recursive": 2, "convergecast": 3, "hotspot": 4, "teams": 5, "gravity": 6, "mixed": 7}


def default_tree(traffic: str) -> str:
    """The tree a pattern is meant with: ``geometric`` for ``gravity``, ``uniform`` otherwise.

    :func:`make_instance` does not apply it (its ``tree`` defaults to
    ``uniform``); ``milp-topo generate`` does when ``--tree`` is left out.
    """
    return "geometric" if traffic == "gravity" else "uniform"


def make_instance(
    traffic: str,
    n: int,
    *,
    seed: int,
    hmax: int | None,
    tree: str = "uniform",
    budget_model: str = "uniform",
) -> Instance:
    """Instance number ``seed`` of size ``n`` with traffic pattern ``traffic``.

    Nodes are ``0..n-1``; flows are normalised to a total of 1 (the paper's
    1 Mbps); the root is uniformly random (for ``convergecast`` it is the base
    station).  Deterministic per argument tuple.

    Parameters
    ----------
    traffic : str
        One of :data:`TRAFFIC_KINDS`:

        - ``uniform``: the paper's ``f(u,v) ~ U(0,1)`` i.i.d.;
        - ``convergecast``: every robot streams to the base station (the root) at
          its own rate ``~ LogNormal(0, 0.5)``, and receives a downlink of 5% of it;
        - ``hotspot``: ``max(1, n // 10)`` heavy pairs, each ``U(20, 50)`` times a
          robot's whole background, over the background ``U(0,1) / (n-1)``;
        - ``teams``: ``k ~ U{2..4}`` teams (at most ``n // 2``) of near-equal size;
          ``U(0,1)`` flows scaled so that 90% of the traffic stays inside the teams;
        - ``gravity``: robots at uniform positions on the unit square with masses
          ``~ LogNormal(0, 0.5)``; ``f(u,v) = m_u m_v / (d(u,v)^2 + 1/n)``;
        - ``mixed``: a ``Dirichlet(1, ..., 1)`` mixture of the five above.
    n : int
        Number of robots, ``>= 1``.
    seed : int
        Instance number, ``>= 0``.
    hmax : int or None
        Budget cap; ``None``: unlimited budgets.
    tree : str
        One of :data:`TREE_KINDS`: ``uniform`` (uniform Pruefer sequence, the
        paper's), ``recursive`` (in a random order, each robot links to a
        uniformly random earlier one) or ``geometric`` (the Euclidean minimum
        spanning tree of the positions; the same positions as ``gravity``).
    budget_model : str
        ``uniform``: ``h(v) ~ U{0..hmax}`` i.i.d. (the paper's); ``max``: every
        ``h(v) = hmax``.

    Returns
    -------
    Instance
        With ``meta["generator"]`` recording the arguments and the drawn
        parameters (positions, teams, heavy pairs, mixture weights).

    Raises
    ------
    OptionError
        Naming the argument, for an unknown kind or a bad number.

    References
    ----------
    .. [1] ``PROBLEM.md`` section 8; ``models/experiments.md``, "Traffic patterns".

    Examples
    --------
    >>> inst = make_instance("convergecast", 5, seed=1, hmax=3)
    >>> base = inst.root_index()
    >>> bool(np.delete(np.delete(inst.flows, base, 0), base, 1).any())  # no robot-to-robot flow
    False
    >>> round(float(inst.flows.sum()), 12)
    1.0
    """
    _check_args(traffic, n, seed, hmax, tree, budget_model)
    n, seed, hmax = int(n), int(seed), None if hmax is None else int(hmax)
    draw = _Draws(n, seed)
    edges = draw.tree(tree)
    flows, params = _PATTERNS[traffic](draw)
    total = flows.sum()
    if total > 0:
        flows /= total
    if hmax is None:
        budgets: list[int | None] = [None] * n
    elif budget_model == "max":
        budgets = [hmax] * n
    else:
        brng = np.random.default_rng([n, seed, hmax])
        budgets = [int(b) for b in brng.integers(0, hmax + 1, size=n)]
    generator: dict[str, Any] = {
        "kind": "traffic",
        "traffic": traffic,
        "tree": tree,
        "n": n,
        "seed": seed,
        "hmax": hmax,
        "budget_model": budget_model,
        **params,
    }
    if draw.used_positions:
        generator["positions"] = draw.positions.tolist()
    hname = "inf" if hmax is None else str(hmax)
    return Instance.create(
        list(range(n)),
        edges,
        flows=flows,
        budgets=budgets,
        root=draw.root,
        name=f"{traffic}-{tree}-n{n}-s{seed}-h{hname}" + ("-max" if budget_model == "max" else ""),
        meta={"generator": generator},
    )


# ------------------------------------------------------------------ ingredients
@dataclass
class _Draws:
    """The random ingredients of one ``(n, seed)``, each drawn once from its own stream."""

    n: int
    seed: int
    pruefer_edges: list[tuple[int, int]] = field(init=False)
    root: int = field(init=False)
    _paper: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # The paper's order: Pruefer sequence, root, then (lazily) the U(0,1) matrix.
        self._paper = np.random.default_rng([self.n, self.seed])
        self.pruefer_edges = random_tree_edges(self.n, self._paper)
        self.root = int(self._paper.integers(self.n))

    def stream(self, name: str) -> np.random.Generator:
        return np.random.default_rng([self.n, self.seed, _TAG, _STREAM[name]])

    @cached_property
    def _uniform(self) -> np.ndarray:
        u = self._paper.random((self.n, self.n))
        np.fill_diagonal(u, 0.0)
        u.setflags(write=False)
        return u

    def uniform(self) -> np.ndarray:
        """The paper's ``U(0,1)`` matrix with a zero diagonal (a fresh copy)."""
        return self._uniform.copy()

    @cached_property
    def positions(self) -> np.ndarray:
        """Robot positions, uniform on the unit square (``n x 2``)."""
        return self.stream("positions").random((self.n, 2))

    @property
    def used_positions(self) -> bool:
        """True once the positions were drawn (a geometric tree, gravity flows)."""
        return "positions" in vars(self)

    def squared_distances(self) -> np.ndarray:
        x, y = self.positions[:, 0], self.positions[:, 1]
        return (x[:, None] - x[None, :]) ** 2 + (y[:, None] - y[None, :]) ** 2

    def tree(self, kind: str) -> list[tuple[int, int]]:
        if kind == "uniform":
            return self.pruefer_edges
        if kind == "recursive":
            return _recursive_tree(self.n, self.stream("recursive"))
        return _euclidean_mst(self.positions)


def _recursive_tree(n: int, rng: np.random.Generator) -> list[tuple[int, int]]:
    """A uniform random recursive tree, built in a random order of the nodes.

    The order is random so that a node's id says nothing about its place (in
    insertion order, early nodes have high degree).
    """
    if n <= 1:
        return []
    order = rng.permutation(n)
    earlier = rng.integers(0, np.arange(1, n))  # the i-th new node picks one of the i before it
    return [(int(order[j]), int(order[i])) for i, j in enumerate(earlier.tolist(), start=1)]


def _euclidean_mst(points: np.ndarray) -> list[tuple[int, int]]:
    """Edges of the Euclidean minimum spanning tree (Prim's algorithm, ``O(n^2)`` time, ``O(n)`` memory)."""
    n = len(points)
    if n <= 1:
        return []
    in_tree = np.zeros(n, dtype=bool)
    in_tree[0] = True
    best = ((points - points[0]) ** 2).sum(axis=1)
    link = np.zeros(n, dtype=np.int64)
    best[0] = np.inf
    edges = []
    for _ in range(n - 1):
        v = int(np.argmin(best))
        edges.append((int(link[v]), v))
        in_tree[v] = True
        best[v] = np.inf
        d = ((points - points[v]) ** 2).sum(axis=1)
        closer = (d < best) & ~in_tree
        best[closer] = d[closer]
        link[closer] = v
    return edges


# --------------------------------------------------------------------- patterns
# Each pattern returns an n x n matrix of non-negative rates (zero diagonal, any
# scale: make_instance normalises it) and the drawn parameters for the record.
Pattern = Callable[[_Draws], tuple[np.ndarray, dict[str, Any]]]


def _uniform(draw: _Draws) -> tuple[np.ndarray, dict[str, Any]]:
    return draw.uniform(), {}


def _convergecast(draw: _Draws) -> tuple[np.ndarray, dict[str, Any]]:
    n, base = draw.n, draw.root
    rate = draw.stream("convergecast").lognormal(0.0, RATE_SIGMA, size=n)
    rate[base] = 0.0
    flows = np.zeros((n, n))
    flows[:, base] = rate
    flows[base, :] = DOWNLINK_SHARE * rate
    return flows, {"base_station": base, "rate_sigma": RATE_SIGMA, "downlink_share": DOWNLINK_SHARE}


def _hotspot(draw: _Draws) -> tuple[np.ndarray, dict[str, Any]]:
    n = draw.n
    if n < 2:
        return np.zeros((n, n)), {"hot_pairs": []}
    flows = draw.uniform() / (n - 1)  # a robot's background, summed over its partners, averages 0.5
    rng = draw.stream("hotspot")
    k = min(max(1, n // 10), n * (n - 1) // 2)
    pairs: list[list[Any]] = []
    taken: set[tuple[int, int]] = set()
    while len(pairs) < k:  # k <= n/10 of n(n-1)/2 pairs: rejections are rare
        u, v = (int(x) for x in rng.integers(0, n, size=2))
        if u == v or (min(u, v), max(u, v)) in taken:
            continue
        taken.add((min(u, v), max(u, v)))
        rate = float(rng.uniform(*HOT_FACTOR)) * 0.5
        flows[u, v] += rate
        pairs.append([u, v, rate])
    return flows, {"hot_pairs": pairs, "hot_factor": list(HOT_FACTOR)}


def _teams(draw: _Draws) -> tuple[np.ndarray, dict[str, Any]]:
    n = draw.n
    rng = draw.stream("teams")
    drawn = int(rng.integers(TEAM_COUNTS[0], TEAM_COUNTS[1] + 1))
    k = max(1, min(drawn, n // 2))
    team = np.empty(n, dtype=np.int64)
    team[rng.permutation(n)] = np.arange(n) % k  # near-equal sizes, random members
    base = draw.uniform()
    inside = team[:, None] == team[None, :]
    intra, inter = np.where(inside, base, 0.0), np.where(inside, 0.0, base)
    si, sx = intra.sum(), inter.sum()
    if si > 0 and sx > 0:
        flows = intra * (INTRA_SHARE / si) + inter * ((1.0 - INTRA_SHARE) / sx)
    else:  # one team (n < 4): all traffic is inside it
        flows = base
    return flows, {"teams": k, "intra_share": INTRA_SHARE, "team_of": team.tolist()}


def _gravity(draw: _Draws) -> tuple[np.ndarray, dict[str, Any]]:
    n = draw.n
    mass = draw.stream("gravity").lognormal(0.0, MASS_SIGMA, size=n)
    # Softening 1/n: the area per robot, so the pattern has the same shape at every n.
    eps = 1.0 / n
    flows = np.outer(mass, mass) / (draw.squared_distances() + eps)
    np.fill_diagonal(flows, 0.0)
    return flows, {"mass_sigma": MASS_SIGMA, "eps": eps, "masses": mass.tolist()}


def _mixed(draw: _Draws) -> tuple[np.ndarray, dict[str, Any]]:
    weights = draw.stream("mixed").dirichlet(np.ones(len(MIXED_PARTS)))
    flows = np.zeros((draw.n, draw.n))
    params: dict[str, Any] = {"weights": dict(zip(MIXED_PARTS, weights.tolist(), strict=True))}
    for name, w in zip(MIXED_PARTS, weights.tolist(), strict=True):
        part, extra = _PATTERNS[name](draw)
        total = part.sum()
        if total > 0:
            flows += (w / total) * part
        params.update(extra)
    return flows, params


_PATTERNS: dict[str, Pattern] = {
    "uniform": _uniform,
    "convergecast": _convergecast,
    "hotspot": _hotspot,
    "teams": _teams,
    "gravity": _gravity,
    "mixed": _mixed,
}


def _check_args(traffic: Any, n: Any, seed: Any, hmax: Any, tree: Any, budget_model: Any) -> None:
    """One-line :class:`OptionError` naming the bad argument."""
    if traffic not in TRAFFIC_KINDS:
        raise OptionError("traffic", f"unknown traffic pattern {traffic!r} (choose from {', '.join(TRAFFIC_KINDS)})")
    if tree not in TREE_KINDS:
        raise OptionError("tree", f"unknown tree kind {tree!r} (choose from {', '.join(TREE_KINDS)})")
    if budget_model not in BUDGET_MODELS:
        raise OptionError(
            "budget_model", f"unknown budget model {budget_model!r} (choose from {', '.join(BUDGET_MODELS)})"
        )
    for name, value, least in (("n", n, 1), ("seed", seed, 0), ("hmax", hmax, 0)):
        if name == "hmax" and value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise OptionError(name, f"expected an integer, got {value!r}")
        if value < least:
            raise OptionError(name, f"must be at least {least}, got {value!r}")
