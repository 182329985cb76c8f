"""Placements that no tree within the incumbent's cost can use: the model need not build them.

Given an upper bound ``U`` (the cost of a known tree) and :class:`~.presolve.Reductions`
for one root, :func:`prune` removes every *placement* ``(v, w, l)`` (node ``v`` moves,
anchored at ``w``, ``l`` levels below it in ``Gf``) that no feasible tree of cost
``<= U (1 + rtol)`` has: it bounds below the cost of every feasible tree with ``v`` at
``(w, l)`` and drops the placement when that bound is above the threshold.  What is
left is expressed in the candidate sets the builders already read:

- ``w`` leaves ``anchors[v]`` when no level below it survives;
- ``level_cap[v, w]`` falls to the deepest level that survives;
- ``v`` becomes *forced* (non-moving) when no placement survives, and so do its
  ``Gi`` ancestors (the non-moving set is closed under ``Gi`` parents);
- the candidate parents, moving parents and ancestors follow from these by the rules
  of :mod:`.presolve` (:func:`~.presolve.candidate_parents`), intersected with the
  input's.

Every tree of cost ``<= U (1 + rtol)`` keeps all its placements, so it is still a point
of the model: the optimum is unchanged whenever ``U`` is at least the optimum, and the
incumbent itself stays representable (it can be the MIP start).

The bound on a placement has two parts.  :func:`placement_distances` bounds
``d_Gf(v, x)`` for every other node ``x`` in every tree of the sets with ``v`` at
``(w, l)``.  Then, by linearity of the traffic in the requirements
(``T_S = T_S1 + T_S2`` for ``S = S1 + S2``), three sums each bound the whole cost:

- *distance*: ``models/bounds.md`` 1b with ``v``'s pair bounds raised to the
  placement's: ``sum_pairs S max(ell, 2) - (maximum spanning tree of S on the pairs
  with L = 1)`` (a tree's edges have ``ell = L = 1``; every other pair ``d >= 2``);
- *split*: ``models/bounds.md`` 3b for each quantile, with ``v``'s heavy pairs at the
  placement's ``ell`` instead of ``L`` (the budget-aware part is unchanged);
- *node row*: ``v``'s pairs at ``ell``, the best split's heavy pairs not involving
  ``v`` at ``L``, and the budget-aware bound on everything else, computed once per
  node (``row_bounds`` of them);
- *placement split*: the placement split bound's own bound with ``v`` fixed at the
  placement (:func:`~milp_topo.core.bounds.placement_table.placement_lower_bounds`: its
  decomposition ``S = S1 + S2`` with the best multipliers, the heavy-pair forest's
  dynamic program with ``v`` fixed, by an inside-outside pass).  When it is there the
  node rows use its split too: ``T_S1`` with ``v`` fixed, ``v``'s other pairs at
  ``ell``, and the budget-aware bound of the rest off ``v``'s row.

The largest is the placement's bound.  The proofs are written out in
``models/milp_formulations.md``, section "Pruning by the incumbent", and (the
placement split) ``models/strong_bounds.md`` section 8.

References
----------
.. [1] Navaravong et al., eq. 1 (traffic), eq. 5 (movement).
.. [2] ``PROBLEM.md`` sections 3 and 4 (fact 4); ``models/bounds.md`` sections 1b, 3, 3b.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...core.bounds.budget_aware import BudgetAwareBound
from ...core.bounds.distance import max_spanning_weight
from ...core.bounds.placement_table import placement_lower_bounds
from ...core.bounds.split import SPLIT_QUANTILES, quantile_threshold
from ...core.bounds.team_budget import team_placement_gains, team_table
from ...core.contract.result import NEVER, Deadline, TimeUp
from ...core.instance.instance import Instance
from ...core.tree.parent_array import ancestor_matrix
from .presolve import Reductions, candidate_ancestors, candidate_parents, fixed_degrees, moving_relations

__all__ = ["prune", "prune_keeping_bounds", "placement_distances", "PRUNE_RTOL", "IMPOSSIBLE_DISTANCE"]

PRUNE_RTOL = 1e-9  # a placement is dropped only when its bound exceeds U by this much, relative
_MAX_ROUNDS = 6  # rounds of the cheap bounds on the shrunken sets (each may tighten the next)


def prune(
    reductions: Reductions,
    instance: Instance,
    upper_bound: float,
    *,
    rtol: float = PRUNE_RTOL,
    row_bounds: int | None = None,
    placement_bounds: bool = True,
    deadline: Deadline = NEVER,
) -> Reductions:
    """Shrink ``reductions`` to the placements some feasible tree of cost ``<= upper_bound (1 + rtol)`` uses.

    Parameters
    ----------
    reductions : Reductions
        From :func:`~.presolve.reduce` on ``instance`` (without ``fixed_parents``).
    instance : Instance
        The instance the model is built on; the method builds on
        :attr:`Instance.normalized`, and then ``upper_bound`` is in its units.
    upper_bound : float
        The cost of a known feasible tree (or any number at least the optimum).
        ``inf`` prunes nothing.
    rtol : float
        Relative margin: a placement is removed only if its lower bound exceeds
        ``upper_bound * (1 + rtol)``, so that float rounding in the bounds can never
        remove the incumbent's own placements.
    row_bounds : int, optional
        At most how many nodes get the strongest bound, one budget-aware bound each
        (the "node row" bound above; about 0.02 s apiece at n = 200, sharing one
        :class:`~milp_topo.core.bounds.budget_aware.BudgetAwareBound` set-up and the sums of
        the rows' requirement, ``benchmarks/bench_prune_speed.py``), the nodes whose
        row bound varies most over their placements first.
        Default: every node whose row bound varies by more than the gap between
        ``upper_bound`` and the best bound computed once for all nodes (the others
        cannot gain from it in practice).  ``0``: only the bounds computed once.
    placement_bounds : bool
        Also use the placement split bound's per-placement bounds
        (:func:`~milp_topo.core.bounds.placement_table.placement_lower_bounds`, the "placement
        split" bound above; its multipliers are reused from the bound cascade's run when
        kept on ``instance``'s memo).  ``False``: only the three bounds above.
    deadline : Deadline
        Checked between nodes: once it passes, no further placement is examined
        and what was found so far is applied (any subset of the removals is sound).
        The final derivation of the parent sets raises
        :class:`~milp_topo.core.contract.result.TimeUp` if it has passed by then.

    Returns
    -------
    Reductions
        The shrunken sets.  ``stats`` keeps the input's entries and adds
        ``pruned_anchor_pairs``, ``pruned_levels``, ``pruned_forced``,
        ``pruned_parent_arcs``, ``pruned_moving_parent_arcs``,
        ``pruned_moving_ancestor_pairs``, ``pruned_ancestor_pairs``, ``prune_rounds``
        and ``prune_row_bounds`` (removed against the input; levels are the sum of
        the level caps' decreases, counting a removed anchor's whole cap).

    Raises
    ------
    ValueError
        If ``reductions`` were restricted by ``fixed_parents`` (not supported).

    Examples
    --------
    >>> from milp_topo import read_instance, solve
    >>> from milp_topo.exact.milp.presolve import reduce
    >>> inst = read_instance("instances/paper_example.json").normalized
    >>> red = reduce(inst, inst.root_index())
    >>> best = solve(inst, method="brute").objective
    >>> small = prune(red, inst, best)
    >>> small.stats["anchor_pairs"] <= red.stats["anchor_pairs"], small.stats["pruned_anchor_pairs"] >= 0
    (True, True)
    """
    return prune_keeping_bounds(
        reductions,
        instance,
        upper_bound,
        rtol=rtol,
        row_bounds=row_bounds,
        placement_bounds=placement_bounds,
        deadline=deadline,
    )[0]


def prune_keeping_bounds(
    reductions: Reductions,
    instance: Instance,
    upper_bound: float,
    *,
    rtol: float = PRUNE_RTOL,
    row_bounds: int | None = None,
    placement_bounds: bool = True,
    team_only: bool = False,
    deadline: Deadline = NEVER,
) -> tuple[Reductions, object | None]:
    """:func:`prune`, and the placement bounds it computed (``None`` when it pruned nothing) for further use.

    ``team_only``: only the team budget's per-placement bounds (``models/team_budget.md`` 3).
    The fewest-hops stage bounds the movement with them (:mod:`.hops_bound`).
    """
    if "fixed_parents" in reductions.stats:
        raise ValueError("prune: reductions restricted by fixed_parents are not supported")
    if not np.isfinite(upper_bound) or not reductions.movable:
        rebuilt = _rebuilt(
            reductions, instance, reductions.forced, reductions.anchors, reductions.level_cap, 0, 0, deadline
        )
        return rebuilt, None
    threshold = float(upper_bound) + rtol * abs(float(upper_bound))
    if team_only:
        row_bounds, placement_bounds = 0, False
    pb = _PlacementBounds(
        instance, reductions, row_bounds=row_bounds, placement_bounds=placement_bounds, deadline=deadline
    )
    pb.team_only = team_only
    forced = reductions.forced.copy()
    anchors = {v: list(a) for v, a in reductions.anchors.items()}
    cap = dict(reductions.level_cap)
    rounds = 0
    while rounds < _MAX_ROUNDS and not deadline.expired():
        rounds += 1
        changed = pb.round(forced, anchors, cap, threshold)
        if not changed:
            break
    return _rebuilt(reductions, instance, forced, anchors, cap, rounds, pb.rows_done, deadline), pb


class _PlacementBounds:
    """The parts of the placement bounds computed once per instance: the base bounds and the node rows."""

    team_only = False  # only the team budget's per-placement bounds (prune_keeping_bounds)

    def __init__(
        self, instance: Instance, red: Reductions, *, row_bounds: int | None, placement_bounds: bool, deadline: Deadline
    ) -> None:
        n = instance.n
        self.instance = instance
        self.red = red
        self.deadline = deadline
        self.row_budget = row_bounds
        self.rows_done = 0
        self._aware_setup: BudgetAwareBound | None = None  # built once, for every budget-aware bound below
        self._rest_terms = None  # the node rows' requirement's sums, shared by every node's row
        self.S = np.asarray(instance.sym_flows, dtype=float)
        self.D = np.asarray(instance.gi_distances, dtype=np.int64)
        self.zi = ancestor_matrix(red.initial_parent)  # zi[a, x]: a is a Gi ancestor-or-self of x
        h = instance.budget_caps()
        if instance.max_total_hops is not None:
            h = np.minimum(h, instance.max_total_hops)
        self.h = h
        shrink = np.where(red.forced, 0, h)
        self.Lb = np.maximum(self.D - shrink[:, None] - shrink[None, :], 1)  # models/bounds.md 1b
        S = self.S
        # Distance bound (models/bounds.md 1b) on these L: the base of the "distance" option.
        self.base_dist = 0.5 * float((S * np.maximum(self.Lb, 2)).sum()) - max_spanning_weight(
            np.where(self.Lb == 1, S, 0.0)
        )
        # Split bounds (models/bounds.md 3b): heavy far pairs at L, the rest by the budget-aware bound.
        self.splits: list[tuple[float, np.ndarray, float]] = []  # (value, heavy weights, part 1)
        far = (self.Lb >= 2) & (S > 0)
        best_part2 = None
        if far.any() and n > 2:
            weights = S[far]
            for q in SPLIT_QUANTILES:
                if deadline.expired():
                    break
                heavy = np.where(far & (S >= quantile_threshold(weights, q)), S, 0.0)
                part1 = 0.5 * float((heavy * self.Lb).sum())
                part2 = self._aware(S - heavy)
                self.splits.append((part1 + part2, heavy, part1))
                if best_part2 is None or part1 + part2 > best_part2[0]:
                    best_part2 = (part1 + part2, heavy, part1)
        # The node rows use the best split's heavy pairs (or none when the plain bound is better).
        plain = None
        if not deadline.expired() and n > 2:
            plain = self._aware(S)
        if best_part2 is None or (plain is not None and plain >= best_part2[0]):
            self.row_heavy = np.zeros_like(S)
            self.row_part1 = 0.0
        else:
            self.row_heavy, self.row_part1 = best_part2[1], best_part2[2]
        values = [self.base_dist, *(value for value, _, _ in self.splits)] + ([plain] if plain is not None else [])
        # The placement split bound's per-placement bounds (normalised units: scaled to the instance's)
        table = None
        if placement_bounds and n > 2 and not deadline.expired():
            table = placement_lower_bounds(instance, red.root, deadline=deadline)
        self.fixed: dict[int, dict[tuple[int, int], float]] = {}  # v -> {(w, l): the placement split's bound}
        self.first_fixed: dict[int, dict[tuple[int, int], float]] = {}  # v -> {(w, l): its bound on T_S1}
        self.table = table
        if table is not None:
            scale = instance.flow_scale
            self.S1 = table.first * scale
            self.first_value = table.first_value * scale
            values.append(table.value * scale)
            for v in red.anchors:
                at = table.at(v)
                if at:
                    self.fixed[v] = {key: b * scale for key, b in at.items()}
                    self.first_fixed[v] = {key: b * scale for key, b in table.first_at(v).items()}
        self.team = team_placement_gains(instance, red.root, deadline)  # models/team_budget.md 3
        if self.team is not None:
            values.append(self.team.value * instance.flow_scale)
        self.best_base = max(values)  # the best bound on the whole cost, before any placement
        self.row_base: dict[int, float] = {}  # v -> the bound on every pair not involving v
        self.rows_tried = False

    def _aware(self, flows: np.ndarray) -> float:
        """The budget-aware bound on the traffic of the requirement ``flows`` (in the instance's units)."""
        scale = self.instance.flow_scale  # the bound takes normalised requirements and scales back
        try:
            value, _ = self._shared_aware().value(flows / scale, deadline=self.deadline)
        except TimeUp:  # the deadline passed just before it started: no bound from it
            return -np.inf
        return value

    def _shared_aware(self) -> BudgetAwareBound:
        """The budget-aware bound's set-up for this instance and root, built once for every requirement."""
        if self._aware_setup is None:
            self._aware_setup = BudgetAwareBound(self.instance, self.red.root, deadline=self.deadline)
        return self._aware_setup

    def _aware_without(self, rest: np.ndarray, v: int) -> float:
        """:meth:`_aware` of ``rest`` with ``v``'s row and column zeroed (``rest`` the same matrix for every ``v``).

        The sums over ``rest`` are computed once (:meth:`BudgetAwareBound.terms`) and
        each node's bound updates them by its own terms (:meth:`BudgetAwareBound.without`).
        """
        aware = self._shared_aware()
        if self._rest_terms is None:
            self._rest_terms = aware.terms(rest / self.instance.flow_scale)
        try:
            value, _ = aware.without(self._rest_terms, v, deadline=self.deadline)
        except TimeUp:
            return -np.inf
        return value

    def _row_base(self, v: int) -> float:
        """A lower bound on the traffic of every pair not involving ``v`` (the "node row" option).

        With the placement split table: the budget-aware bound of ``S2 - R_v``, ``S2 = S - S1``
        off ``v``'s row and column.  For every tree with ``v`` at ``p``,
        ``T_S = T_S1 + T_Rv + T_(S2 - Rv) >= C_v(p) + sum_x R_v[x] ell(p, x) + B(S2 - R_v)``
        (linearity; ``C_v`` the table's first part with ``v`` fixed, or its value for all
        placements when ``v`` has no table; ``ell`` a bound on ``d_Gf(v, x)``; ``R_v >= 0``
        since the multipliers are at most 1), which :meth:`_bounds` adds up.
        """
        if self.table is not None:
            return self._aware_without(self.S - self.S1 if self._rest_terms is None else None, v)
        S, heavy = self.S, self.row_heavy
        part2 = self._aware_without(S - heavy if self._rest_terms is None else None, v)
        part1 = self.row_part1 - float((heavy[v] * self.Lb[v]).sum())
        return part1 + part2

    def round(self, forced: np.ndarray, anchors: dict[int, list[int]], cap: dict, threshold: float) -> bool:
        """One pass over every placement with the current sets; shrinks them in place. True if anything changed."""
        inA, CAP, E = self.sets(forced, anchors, cap)
        movable = [v for v in anchors if not forced[v]]
        if not self.rows_tried:
            self.rows_tried = True
            self._rows(movable, forced, inA, CAP, E, anchors, cap, threshold)
        changed = False
        for v in movable:
            if self.deadline.expired():
                break
            if forced[v]:  # forced earlier in this pass, as a Gi ancestor
                continue
            lb, _ = self._bounds(v, forced, inA, CAP, E, anchors[v], cap)
            keep = lb <= threshold  # (k, lmax)
            new_a, new_caps = [], {}
            g = int(self.red.initial_parent[v])
            for i, w in enumerate(anchors[v]):
                levels = np.flatnonzero(keep[i, : cap[v, w]])
                if len(levels):
                    new_a.append(w)
                    new_caps[w] = int(levels[-1]) + 1
            if new_a and g in anchors[v] and g not in new_caps:
                # The builders read "pi(v) is no candidate anchor" as "pi(v) moves" (see
                # presolve._restrict): keep it, at level 1, as long as v may move at all.
                new_a = sorted([*new_a, g])
                new_caps[g] = 1
            if len(new_a) == len(anchors[v]) and all(new_caps[w] == cap[v, w] for w in new_a):
                continue
            changed = True
            for w in anchors[v]:
                if w in new_caps:
                    cap[v, w] = new_caps[w]
                else:
                    del cap[v, w]
            anchors[v] = new_a
            if not new_a:
                _force(v, forced, anchors, cap, self.red.initial_parent)
        return changed

    def sets(self, forced: np.ndarray, anchors: dict[int, list[int]], cap: dict) -> tuple[np.ndarray, ...]:
        """``(inA, CAP, E)`` of the sets: candidate anchors, their level caps (by ``[w, x]``), nearest other anchors."""
        n = len(forced)
        inA = np.zeros((n, n), dtype=bool)  # inA[w, x]: w a candidate anchor of movable x
        CAP = np.zeros((n, n), dtype=np.int64)  # CAP[w, x] = level_cap[x, w]
        for x, a in anchors.items():
            if not forced[x]:
                inA[a, x] = True
                CAP[a, x] = [cap[x, w] for w in a]
        return inA, CAP, _nearest_other_anchor(self.D, anchors, forced)

    def _rows(self, movable, forced, inA, CAP, E, anchors, cap, threshold: float) -> None:
        """Compute the node-row bases, the nodes whose placements' row bounds vary most first.

        A node's row bound at its incumbent placement is at most ``U``, so over its
        placements it exceeds ``U`` by at most the *spread* of its row part ``V``.  In
        practice the bound on the other pairs is not far above the best base bound less
        ``v``'s row, so a node whose spread is below the gap ``U - best base`` gains
        nothing from a row bound and is skipped (a choice of which bounds to compute:
        any choice is sound).
        """
        if self.row_budget == 0 or len(self.S) <= 2:
            return
        spread = {}
        for v in movable:
            _, V = self._bounds(v, forced, inA, CAP, E, anchors[v], cap, rows_only=True)
            spread[v] = float(V.max() - V.min())
        gap = threshold - self.best_base
        order = [v for v in sorted(movable, key=lambda v: -spread[v]) if spread[v] > gap]
        if self.row_budget is not None:
            order = order[: self.row_budget]
        for v in order:
            if self.deadline.expired():
                break
            self.row_base[v] = self._row_base(v)
            self.rows_done += 1

    def _bounds(self, v, forced, inA, CAP, E, A, cap, rows_only: bool = False):
        """``(lb, V)``: the best lower bound per placement ``(w, l)`` of ``v`` and ``v``'s row part ``V``.

        Both arrays are ``(len(A), lmax)``; entries with ``l > cap(v, w)`` are
        ``inf`` in ``lb``.  ``V`` also holds, when ``rows_only``, the staying
        placement's row as one more entry (for the spread that orders the rows).
        """
        S = self.S
        if self.team_only and not rows_only:  # a robot without a table keeps every placement
            return team_table(self.team, v, A, [cap[v, w] for w in A], self.instance.flow_scale, -np.inf), None
        ell = placement_distances(v, A, [cap[v, w] for w in A], forced, inA, CAP, E, self.D, self.zi, self.Lb)
        Sv = S[v]
        V = ell @ Sv  # (k, lmax)
        if rows_only:
            stay = placement_distances(v, [v], [0], forced, inA, CAP, E, self.D, self.zi, self.Lb, stay=True)
            return None, np.concatenate([V.ravel(), (stay @ Sv).ravel()])
        big = ell.max(axis=2) >= _IMPOSSIBLE
        lb = self.base_dist + (np.maximum(ell, 2) - np.maximum(self.Lb[v], 2)) @ Sv
        for value, heavy, _ in self.splits:
            if heavy[v].any():
                lb = np.maximum(lb, value + (ell - self.Lb[v]) @ heavy[v])
            else:
                lb = np.maximum(lb, value)
        lmax = ell.shape[1]
        if v in self.fixed:
            at = self.fixed[v]
            lb = np.maximum(lb, [[at.get((w, lv), -np.inf) for lv in range(1, lmax + 1)] for w in A])
        if v in self.row_base and self.table is None:
            lb = np.maximum(lb, self.row_base[v] + V)
        elif v in self.row_base:  # T_S1 per placement, v's other pairs at ell, the rest's budget-aware bound
            rv = S[v] - self.S1[v]
            at = self.first_fixed.get(v, {})
            first = np.array([[at.get((w, lv), self.first_value) for lv in range(1, lmax + 1)] for w in A])
            lb = np.maximum(lb, self.row_base[v] + first + ell @ rv)
        team = team_table(self.team, v, A, [lmax] * len(A), self.instance.flow_scale)
        if team is not None:
            lb = np.maximum(lb, team)
        levels = np.arange(1, lmax + 1)[None, :]
        caps = np.array([cap[v, w] for w in A])[:, None]
        lb = np.where(big, np.inf, lb)
        return np.where(levels <= caps, lb, np.inf), V


_IMPOSSIBLE = 1 << 30  # a distance no tree has: the placement leaves some node nowhere to go
#: What :func:`placement_distances` returns for a node the placement leaves nowhere to go.
IMPOSSIBLE_DISTANCE = _IMPOSSIBLE


def placement_distances(
    v: int,
    A: list[int],
    caps: list[int],
    forced: np.ndarray,
    inA: np.ndarray,
    CAP: np.ndarray,
    E: np.ndarray,
    D: np.ndarray,
    zi: np.ndarray,
    Lb: np.ndarray,
    *,
    stay: bool = False,
) -> np.ndarray:
    """``ell[i, l - 1, x]``: a lower bound on ``d_Gf(v, x)`` in every tree of the sets with ``v`` at ``(A[i], l)``.

    Write ``w = A[i]``.  ``v`` moves and hangs ``l`` levels below ``w``, which
    stays; ``N`` (the non-moving set, a ``Gi`` subtree with its ``Gi`` edges, holding
    ``w``) gives the cases for another node ``x``:

    - ``x`` stays: ``d = l + D(w, x)`` (the path climbs to ``w``, then runs in ``N``).
      That is the only case when ``x`` is forced or a ``Gi`` ancestor-or-self of
      ``w`` (``N`` is closed under ``Gi`` parents), and impossible when ``x`` is in
      ``v``'s ``Gi`` subtree (all of it moves with ``v``);
    - ``x`` moves with another anchor ``b`` (a candidate of ``x``, ``b != w``), at
      level ``l_x >= 1``: the two anchors differ, so the lowest common ancestor is in
      ``N`` and ``d = l + D(w, b) + l_x >= l + 1 + E[w, x]``, ``E[w, x]`` the least
      ``D(w, b)`` over those ``b``;
    - ``x`` moves with anchor ``w`` (a candidate of ``x``), at a level
      ``l_x in 1..CAP[w, x]``: ``d >= |l - l_x|``, and ``>= 2`` when ``l_x = l``
      (two nodes of one depth below ``w``); so ``d >= 1`` if ``l_x = l - 1 >= 1`` or
      ``l_x = l + 1`` is allowed, else ``2`` if ``l_x = l`` is, else ``l - CAP[w, x]``.

    The bound is the least over the cases that remain, and at least ``Lb[v, x]``
    (the distance bound's pair bound, valid in every feasible tree).  When no case
    remains it is ``_IMPOSSIBLE``.  With ``stay=True`` the "placement" is ``v``
    staying (``A = [v]``, ``l = 0``): the same cases with ``w = v``, no node forced
    to move.
    """
    n = len(forced)
    k = len(A)
    if k == 0:
        return np.zeros((0, 1, n))
    lmax = 1 if stay else max(caps)
    Aa = np.asarray(A, dtype=np.int64)
    levels = np.zeros(1) if stay else np.arange(1, lmax + 1, dtype=float)
    lv = levels[None, :, None]  # (1, lmax, 1)
    Dw = D[Aa].astype(float)[:, None, :]  # (k, 1, n)
    stay_d = lv + Dw
    must_stay = forced[None, :] | zi[:, Aa].T  # (k, n): x forced, or a Gi ancestor-or-self of w
    can_stay = np.ones(n, dtype=bool) if stay else ~zi[v]  # v's Gi subtree moves with v
    other = lv + 1.0 + E[Aa][:, None, :]
    Lx = CAP[Aa][:, None, :].astype(float)
    same = np.where(
        (Lx >= lv + 1) | ((lv >= 2) & (Lx >= lv - 1)),
        1.0,
        np.where(Lx >= lv, 2.0, lv - Lx),
    )
    same = np.where(inA[Aa][:, None, :], same, np.inf)
    moving_best = np.minimum(np.where(can_stay[None, None, :], stay_d, np.inf), np.minimum(other, same))
    ell = np.where(must_stay[:, None, :], stay_d, moving_best)
    ell = np.maximum(ell, Lb[v][None, None, :])
    ell[:, :, v] = 0.0
    return np.where(np.isinf(ell), float(_IMPOSSIBLE), ell)


def _nearest_other_anchor(D: np.ndarray, anchors: dict[int, list[int]], forced: np.ndarray) -> np.ndarray:
    """``E[w, x]``: the least ``D(w, b)`` over candidate anchors ``b != w`` of movable ``x`` (``inf`` if none)."""
    n = len(D)
    E = np.full((n, n), np.inf)
    for x, a in anchors.items():
        if forced[x] or not a:
            continue
        sub = D[:, a].astype(float)  # (n, |a|)
        first = sub.min(axis=1)
        if len(a) >= 2:
            second = np.partition(sub, 1, axis=1)[:, 1]
        else:
            second = np.full(n, np.inf)
        own = np.zeros(n, dtype=bool)
        own[a] = True  # D(w, w) = 0 is the row's unique least entry
        E[:, x] = np.where(own, second, first)
    return E


def _force(v: int, forced: np.ndarray, anchors: dict, cap: dict, pi: np.ndarray) -> None:
    """``v`` stays in every tree considered, and so does its ``Gi`` parent chain."""
    while v >= 0 and not forced[v]:
        forced[v] = True
        for w in anchors.pop(v, []):
            cap.pop((v, w), None)
        v = int(pi[v])


def _rebuilt(
    red: Reductions,
    instance: Instance,
    forced: np.ndarray,
    anchors: dict[int, list[int]],
    cap: dict[tuple[int, int], int],
    rounds: int,
    rows: int,
    deadline: Deadline,
) -> Reductions:
    """The Reductions of the shrunken sets, with the parent and ancestor relations derived again."""
    n = len(forced)
    pi = red.initial_parent
    anchors = {v: a for v, a in anchors.items() if not forced[v]}
    cap = {(v, w): c for (v, w), c in cap.items() if v in anchors and w in anchors[v]}
    derived = candidate_parents(pi, forced, anchors, cap, deadline.check)
    parents = [[u for u in red.parents[v] if u in set(derived[v])] for v in range(n)]
    deadline.check()
    ancestors = candidate_ancestors(n, red.root, parents)
    moving_parents, moving_ancestors = moving_relations(n, forced, anchors, cap, parents, deadline.check)
    moving_ancestors = [q & red.moving_ancestors[v] for v, q in enumerate(moving_ancestors)]
    fixed_degree, infeasible = fixed_degrees(instance, red.root, pi, forced)
    old_levels = sum(red.level_cap.values())
    stats = dict(red.stats)
    stats.update(
        {
            "movable": int((~forced).sum()),
            "forced_nonmoving": int(forced.sum()) - 1,
            "parent_arcs": sum(len(p) for p in parents),
            "anchor_pairs": sum(len(a) for a in anchors.values()),
            "moving_parent_arcs": sum(len(p) for p in moving_parents),
            "moving_ancestor_pairs": sum(len(a) for a in moving_ancestors),
            "pruned_anchor_pairs": red.stats.get("anchor_pairs", 0) - sum(len(a) for a in anchors.values()),
            "pruned_levels": old_levels - sum(cap.values()),
            "pruned_forced": int(forced.sum() - red.forced.sum()),
            "pruned_parent_arcs": sum(len(p) for p in red.parents) - sum(len(p) for p in parents),
            "pruned_moving_parent_arcs": sum(len(p) for p in red.moving_parents) - sum(len(p) for p in moving_parents),
            "pruned_moving_ancestor_pairs": sum(len(a) for a in red.moving_ancestors)
            - sum(len(a) for a in moving_ancestors),
            "pruned_ancestor_pairs": sum(len(a) for a in red.ancestors) - sum(len(a) for a in ancestors),
            "prune_rounds": rounds,
            "prune_row_bounds": rows,
        }
    )
    return replace(
        red,
        forced=forced,
        anchors=anchors,
        level_cap=cap,
        parents=parents,
        ancestors=ancestors,
        stats=stats,
        moving_parents=moving_parents,
        moving_ancestors=moving_ancestors,
        fixed_degree=fixed_degree,
        infeasible=infeasible,
    )
