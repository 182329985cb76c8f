"""Method ``milp``: the policy around the model (shortcuts, start, time and memory budget, HiGHS checks).

:func:`solve_milp` decides what to build and how to solve it: the Gomory-Hu
shortcut, the heuristic MIP start, whether a model fits the time and memory
left, and the re-solve when HiGHS's vector contradicts its objective.  Building
is :func:`~milp_topo.exact.milp.model.build_model`, solving
:func:`~milp_topo.exact.milp.highs.solve_model`.

Everything is computed on :attr:`Instance.normalized` (largest symmetric
requirement 1), so no tolerance of HiGHS or of ours meets the user's unit;
bounds and objectives are scaled back by :attr:`Instance.flow_scale`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from ...core.bounds.gomory_hu import gomory_hu_of, worth_computing_first
from ...core.bounds.team_budget import team_binds
from ...core.contract import progress
from ...core.contract.result import Deadline, RawResult, Termination
from ...core.instance.instance import Instance
from ...core.tolerances import CUTOFF_RTOL, agrees
from ...core.tree.evaluate import evaluate, traffic
from ...core.tree.parent_array import root_tree
from ...errors import SolverBug
from .degree_rows import root_lp_options
from .formulations import DEFAULT_FORMULATION, FORMULATIONS
from .highs import HighsResult
from .run import MilpRun
from .settings import MilpSettings
from .subsets_stage import (
    fewest_hops_record,
    neighbourhoods_apply,
    neighbourhoods_stage,
    subsets_applies,
    subsets_stage,
    with_neighbourhoods,
)

__all__ = ["solve_milp", "STAGES", "PolicyStage", "stages", "presolve_seconds"]


def solve_milp(
    instance: Instance,
    root: int,
    *,
    deadline: Deadline,
    seed: int | None = None,
    threads: int | None = None,
    formulation: str = DEFAULT_FORMULATION,
    presolve: bool = True,
    gomory_hu_cut: bool = True,
    shortcut: bool = True,
    start: np.ndarray | str | None = None,
    tee: bool = False,
    options: dict[str, Any] | None = None,
    memory_limit: int | None = None,
    cutoff: float | None = None,
    prune: bool = True,
    fewest_hops: bool = False,
) -> RawResult:
    """Method ``milp``: solve the rooted problem exactly with the MILP.

    Parameters
    ----------
    instance : Instance
    root : int
        Root index.
    deadline : Deadline
        For the whole method: Gomory-Hu, presolve, heuristic start, build and
        HiGHS.  It is checked between stages; a model whose estimated build
        time exceeds what is left is not built.  On expiry the best tree so far
        is returned with termination ``time_limit`` and its bound.
    shortcut : bool
        Bound first: if the Gomory-Hu tree meets every limit it is optimal (its
        cost is a lower bound); else the heuristic start (local search with hub
        moves) is computed, and the bound cascade
        (:func:`~milp_topo.core.bounds.cascade.reported_bound`: distance,
        budget-aware, split, Gomory-Hu and, while a gap is left, the
        placement-split bound); when the bound meets the tree (relative 1e-9) it
        is returned as proven and no model is built.  ``False``: the MILP alone
        (no shortcut, no bound, no pruning: what ``certify`` runs).
    cutoff : float, optional
        In the instance's units: look only for trees cheaper than this (``root
        = "best"`` passes the best tree of the roots solved so far).  When a
        bound or HiGHS proves that none exists, the result is the best tree
        found (or none) with termination ``completed``, a lower bound of at
        least ``cutoff`` and ``info["cut_off"] = True``.
    prune : bool
        Before building, drop the placements no tree cheaper than the incumbent
        (or ``cutoff``) can use (:func:`~milp_topo.exact.milp.prune.prune`).
    fewest_hops : bool
        Then, among the trees of optimal traffic (relative 1e-9), the one with the
        fewest total hops, by a second MILP
        (:func:`~milp_topo.exact.milp.fewest_hops.fewest_hops_stage`: from the
        cost-neutral pass's tree, on the placements the proven traffic leaves, and no
        model at all when the bound on the movement meets that tree); only after a
        proven optimum.  ``info["fewest_hops"]`` says whether it was applied (or why
        not), whether its hops are proven, their bound and how the stage ended.
    start : numpy.ndarray or {"initial", "heuristic"}, optional
        A feasible tree to start HiGHS from, or how to get one: ``"initial"``
        (the initial tree, when it meets every limit) or ``"heuristic"`` (the
        best of the initial tree, the repaired Gomory-Hu tree and the paper's
        greedy, improved by subtree and hub moves: :func:`milp_topo.heuristics.local.best_start`,
        :func:`milp_topo.heuristics.local.local_search`), kept only if it meets every
        limit.  It is the incumbent: the MIP start, the objective cutoff and the
        pruning's upper bound.  Default: ``"heuristic"`` (``"initial"`` for
        ``ancestor``, its behaviour as first measured, and with ``shortcut=False``).
    memory_limit : int, optional
        Bytes the model may take (Pyomo objects, the compiled matrix and
        HiGHS's copy, estimated from the row and nonzero counts before
        building).  Default: half the memory available when the method starts.
        A model estimated above it is not built; the start tree is returned
        with termination ``node_limit`` and the estimate in ``info``.

    Returns
    -------
    RawResult
        Bound and objective in the instance's units.  With limits
        (``PROBLEM.md`` section 9) no tree may exist: then ``parent`` is
        ``None``, the termination ``proven`` and ``reason`` names the limits.

    Raises
    ------
    SolverBug
        If HiGHS reports the model infeasible without limits (the initial tree
        is then always feasible, so this is a modelling error).
    """
    settings = MilpSettings.checked(
        formulation=formulation,
        threads=threads,
        tee=tee,
        options=options or {},
        memory_limit=memory_limit,
        cutoff=cutoff,
        presolve=presolve,
        gomory_hu_cut=gomory_hu_cut,
        shortcut=shortcut,
        prune=prune,
        fewest_hops=fewest_hops,
        start=start,
    )
    from ...heuristics.final_check import before_final_check

    run = MilpRun(instance, root, before_final_check(deadline, instance.n), settings)
    run.check_start()
    raw = _run_stages(run)
    if settings.fewest_hops:
        raw = _fewest_hops(run, raw)
    return raw


@dataclass(frozen=True)
class PolicyStage:
    """One stage of the policy: a named step whose seconds are recorded in ``info["stage_seconds"]``.

    Attributes
    ----------
    name : str
        The stage's name (the progress line shows it, ``stopped_after`` names it).
    run : callable
        ``(MilpRun) -> RawResult | None``: the stage's work; a result ends the solve.
    applies : callable
        ``(MilpRun) -> bool``: whether the stage runs at all for these settings.
    stop_when_late : callable
        ``(MilpRun) -> bool``: whether a deadline passed during the stage ends the
        solve with the best tree so far (most stages; the start goes on to the
        anytime bound when no model would fit anyway).
    """

    name: str
    run: Callable[[MilpRun], RawResult | None]
    applies: Callable[[MilpRun], bool] = lambda run: True
    stop_when_late: Callable[[MilpRun], bool] = lambda run: True


def _gomory_hu(run: MilpRun) -> RawResult | None:
    """The Gomory-Hu tree (``n - 1`` maximum flows): a feasible one is optimal; its value a bound and a row.

    It gets at most a third of the time: past that the method goes on without its
    shortcut and row rather than spend the whole limit on a bound.
    """
    run.gomory_hu_done = True
    gh_edges, value, run.heuristic_instance = gomory_hu_of(run.instance, run.deadline.share(1 / 3))
    run.bound = max(run.bound, value)
    if gh_edges is None:
        run.info["gomory_hu"] = "not computed within a third of the time limit"
        run.gomory_hu_row = False
    elif run.settings.shortcut:
        ev = evaluate(run.inst, root_tree(run.inst.n, gh_edges, run.root))
        if ev.feasible:  # the evaluator checks every limit, degree and team included
            return run.result(ev.parent, Termination.PROVEN, bound=ev.cost, shortcut="gomory_hu_feasible")
    return None


def _presolve(run: MilpRun) -> RawResult | None:
    """The budget reductions (``presolve.reduce``); they may prove the answer (no tree, only the initial one).

    Put after the start and the bound (:func:`stages`) because it would not fit, it is
    not begun when its estimate exceeds the time left: the best tree so far, with its
    bound, stopped by the time limit (no model of that size would fit either).
    """
    deferred = run.info.get("presolve_deferred")
    left = run.deadline.remaining()
    if deferred and left is not None and presolve_seconds(run.inst.n) > left:
        return run.stopped("presolve", why="no time left for the presolve")
    return run.presolved()


def _start(run: MilpRun) -> RawResult | None:
    """The MIP start, the incumbent.

    A model that will not fit anyway leaves the whole time to the heuristic start
    (measured: n = 1000 with 20 s, a tenth of the time cut the greedy short and the
    method returned a tree 13% worse than the greedy's).
    """
    if run.info.get("presolve_deferred"):  # no size estimate: the start shares the time with the bound
        run.start_tree(share=DEFERRED_START_SHARE)
        return None
    # With a team budget that binds the size is judged after the pruning (_team_led).
    run.start_misfit = None if run.red is None or _team_led(run) else run.misfit()
    if run.start_misfit is not None:
        share = 1.0
    else:
        share = DEGREE_START_SHARE if run.inst.has_degree_limits else START_SHARE
    run.start_tree(share=share)
    return None


#: The share of the time left the heuristic start may take when the model will fit.
START_SHARE = 0.1
#: The same with degree limits, where the local search's kicks need longer and HiGHS gains
#: little in the time it loses: at n = 100, d = 4, h_max 10 (uniform / hotspot, a 60 s
#: limit) the start stopped at 7.823 / 5.336 after 6 s with a tenth, at 7.775 / 5.279
#: (what local alone reaches) after 18 s with 0.3, and HiGHS did not finish its root LP
#: in the rest either way; where the search ends sooner (n <= 50: 2-5 s) nothing changes
#: (``models/degree_limits.md`` section 6).
DEGREE_START_SHARE = 0.3


def _bound(run: MilpRun) -> RawResult | None:
    """The bound cascade on the incumbent: the tree is proven when a valid bound meets it."""
    return run.bound_first()


def _estimate(run: MilpRun, share: float = 1.0) -> RawResult | None:
    """No model is built that is estimated not to fit the time (``share`` of it) or memory left."""
    why = run.misfit(share)
    if why is None:
        return None
    run.info["model_not_built"] = {"formulation": run.settings.formulation, **why.estimate}
    termination = Termination.TIME_LIMIT if why.kind == "time" else Termination.NODE_LIMIT
    return run.stopped("estimate", termination=termination, why=why.reason)


#: With a team budget that binds the pruned model must fit half the time left: HiGHS needs
#: the rest (hotspot n = 200, team budget 20, 306,000 rows: built in 22 s of the 50 s
#: left, HiGHS then overran its 26 s by 14 s on the loaded machine).
TEAM_BUILD_SHARE = 0.5


def _team_led(run: MilpRun) -> bool:
    """A team budget that binds and the pruning: the model's size is estimated after it, not before.

    The team bound's per-placement bounds remove most placements (uniform n = 200,
    team budget 20: 1.3 million estimated rows to 0.2 million, the built model 5,000
    rows), so the size before pruning would stop a solve that fits
    (``benchmarks/results/bench_team.md``).
    """
    return run.settings.prune and run.settings.shortcut and team_binds(run.inst)


def _prune(run: MilpRun) -> RawResult | None:
    """Drop the placements no tree cheaper than the incumbent (or the cutoff) can use."""
    upper = run.upper()
    if not np.isfinite(upper):
        return _estimate(run, TEAM_BUILD_SHARE) if _team_led(run) else None
    run.pruned(upper)
    assert run.red is not None
    if not run.red.movable:
        # Every node forced: the model holds the initial tree alone, and every tree of cost
        # <= upper keeps its placements.  Not within upper (a caller's cutoff below every
        # tree): a proof that no tree is cheaper than the cutoff, not a solver failure.
        initial = run.red.initial_parent
        if evaluate(run.inst, initial).feasible and traffic(run.inst, initial) <= upper * (1 + CUTOFF_RTOL):
            return run.result(initial, Termination.PROVEN, shortcut="prune_fixed_all")
        return run.cut_off(upper)
    return _estimate(run, TEAM_BUILD_SHARE) if _team_led(run) else None


def _build(run: MilpRun) -> RawResult | None:
    """The model: its rows straight to HiGHS's matrix when the formulation can assemble them, else Pyomo's."""
    s = run.settings
    assert run.red is not None
    start = run.start if run.start is not None else run.best
    if FORMULATIONS[s.formulation].assemble is not None:
        # No Pyomo objects, no Pyomo import.
        from .direct import build_direct

        run.model = build_direct(
            run.inst,
            run.red,
            formulation=s.formulation,
            gomory_hu_cut=_objective_floor(run),
            start=start,
        )
        run.info["model_size"] = run.model.size()
    else:
        # Pyomo and HiGHS load only here: a tree the bound proves never pays their import (about 2 s).
        from .model import build_model

        run.model = build_model(
            run.instance,
            run.root,
            formulation=s.formulation,
            presolve=s.presolve,
            gomory_hu_cut=run.gomory_hu_row,
            start=run.start,
            normalize=True,
            reductions=run.red,
        )
        run.info["model_size"] = _model_size(run.model)
    run.info["formulation"] = s.formulation
    return None


def _highs(run: MilpRun) -> RawResult:
    """HiGHS on the model, from the incumbent; its outcome as the method's result.

    With the placement rows of degree limits in the model (the anchor formulation), HiGHS
    solves its root LP by the interior point method
    (:data:`~.degree_rows.ROOT_LP_OPTIONS`); the caller's ``options`` come last and win.
    """
    s = run.settings
    assert run.red is not None
    extra = root_lp_options(run.inst, run.red) if s.formulation == "anchor" else {}
    if extra:
        s = dataclasses.replace(s, options=MappingProxyType({**extra, **s.options}))
        run.info["highs_options"] = {key: s.options[key] for key in extra}  # as applied (the caller's win)
    upper = run.upper()
    # The cutoff sits a hair above the incumbent, so the start itself stays admissible.
    cutoff = None if not s.shortcut or not np.isfinite(upper) else upper * (1 + CUTOFF_RTOL)

    def solve() -> HighsResult:
        if FORMULATIONS[s.formulation].assemble is not None:
            from .direct import solve_direct

            return solve_direct(run.model, deadline=run.deadline, settings=s, cutoff=cutoff)
        from .model import solve_built

        # The bridge re-solves without the start when HiGHS's vector contradicts its objective.
        return solve_built(run.model, deadline=run.deadline, settings=s, cutoff=cutoff)

    # Beside HiGHS, where they apply, the subset DP's neighbourhoods on a second core.
    return with_neighbourhoods(run, solve, lambda res: _outcome(run, res, cutoff))


def _gomory_hu_first(run: MilpRun) -> bool:
    """Whether the Gomory-Hu tree comes first: the package's one rule
    (:func:`~milp_topo.core.bounds.gomory_hu.worth_computing_first`).

    Elsewhere it is computed only for a model that will be built (the stage
    ``gomory_hu_row``).  The MILP alone (``shortcut=False``) computes it first for its
    row, as before.
    """
    s = run.settings
    if not s.shortcut:
        return s.gomory_hu_cut
    return worth_computing_first(run.inst, run.root)


#: The policy's stages; :func:`stages` gives the order they run in.  Each is timed
#: (``info["stage_seconds"]``) and may end the solve with its result.
STAGES: tuple[PolicyStage, ...] = (
    PolicyStage("gomory_hu", _gomory_hu, applies=_gomory_hu_first),
    PolicyStage("presolve", _presolve),
    PolicyStage("subsets", subsets_stage, applies=subsets_applies, stop_when_late=lambda run: False),
    PolicyStage(
        "start",
        _start,
        stop_when_late=lambda run: run.start_misfit is None and not run.info.get("presolve_deferred"),
    ),
    PolicyStage("neighbourhoods", neighbourhoods_stage, applies=neighbourhoods_apply),
    PolicyStage("bound", _bound, applies=lambda run: run.settings.shortcut),
    PolicyStage("estimate", _estimate, applies=lambda run: not _team_led(run)),
    PolicyStage(
        "gomory_hu_row",
        _gomory_hu,
        applies=lambda run: (
            run.settings.shortcut
            and run.settings.gomory_hu_cut
            and not run.gomory_hu_done
            and not _team_led(run)
            and not _bound_above_gomory_hu(run)
        ),
    ),
    PolicyStage("prune", _prune, applies=lambda run: run.settings.prune and run.settings.shortcut),
    PolicyStage("build", _build),
    PolicyStage("highs", _highs),
)


#: Seconds of the presolve per ``n^3`` (``presolve.reduce``, CPU time on the shared 2-core
#: machine, uniform h_max 10: 1.8 s at n = 1000, 9.3 s at n = 2000; fitted at n = 2000, so
#: above the n = 1000 figure; at n = 5000 the presolve ran the whole 120 s limit).
PRESOLVE_SECONDS_PER_N3 = 1.2e-9

#: Under a time limit the presolve runs before the start only if its estimate is at most
#: this share of the time left.
PRESOLVE_FIRST_SHARE = 0.25

#: The start's share (of the time left, for each of its two stages) when the presolve is
#: put after it: the bound cascade (anytime) gets the rest.
DEFERRED_START_SHARE = 0.6


def presolve_seconds(n: int) -> float:
    """The presolve's estimated seconds at ``n`` nodes (:data:`PRESOLVE_SECONDS_PER_N3`)."""
    return PRESOLVE_SECONDS_PER_N3 * float(n) ** 3


#: The stages after the presolve, in every order.
LATER_STAGES = ("estimate", "gomory_hu_row", "prune", "build", "highs")


def stages(
    settings: MilpSettings, deadline: Deadline, n: int = 0, degree_limits: bool = False
) -> tuple[PolicyStage, ...]:
    """:data:`STAGES` in the order they run.

    With a time limit (or the MILP alone) as listed: the presolve's size estimate
    decides how much of the time the heuristic start may take, so it comes before the
    start, unless its own estimate (:func:`presolve_seconds` of ``n``) exceeds
    :data:`PRESOLVE_FIRST_SHARE` of the time left (n = 5000, 120 s: the presolve took it
    all and the answer was the initial tree).  Without a limit, and then, the bound comes
    before the presolve, whose sets only the model needs (measured: 0.07-0.13 s at n =
    200-300, where the whole command takes 1-3 s when the bound proves the tree).  With
    ``degree_limits`` the presolve and the subset DP come before the start either way
    (the DP proves in well under the start's second where it applies).
    """
    left = deadline.remaining()
    cheap = left is None or presolve_seconds(n) <= PRESOLVE_FIRST_SHARE * left
    if not settings.shortcut or (deadline.limited and cheap):
        return STAGES
    by_name = {stage.name: stage for stage in STAGES}
    # With degree limits the presolve (whose refusals name the robot) and the subset DP come first.
    first = ("gomory_hu", "presolve", "subsets", "start", "neighbourhoods", "bound") if degree_limits else None
    order = (*(first or ("gomory_hu", "subsets", "start", "neighbourhoods", "bound", "presolve")), *LATER_STAGES)
    return tuple(by_name[name] for name in order)


def _run_stages(run: MilpRun) -> RawResult:
    """Run the stages in order until one gives the result; a deadline passed stops at the stage's end."""
    order = stages(run.settings, run.deadline, run.inst.n, run.inst.has_degree_limits)
    if run.deadline.limited and order is not STAGES:  # the presolve would not fit first
        run.info["presolve_deferred"] = f"estimated {presolve_seconds(run.inst.n):.0f} s, after the start and the bound"
    for stage in order:
        if not stage.applies(run):
            continue
        progress.update(stage.name.replace("_", "-"))
        outcome = stage.run(run)
        run.stage(stage.name)
        if outcome is not None:
            return run.finished(outcome)
        if run.deadline.expired() and stage.stop_when_late(run):
            return run.stopped(stage.name)
    raise AssertionError("the last stage always gives a result")


def _outcome(run: MilpRun, res: HighsResult, cutoff: float | None) -> RawResult:
    """HiGHS's result as the method's: proven, cut off, infeasible, or the best tree and the bound so far."""
    instance = run.instance
    if res.cut_off:
        # HiGHS proved nothing cheaper than the cutoff: the incumbent is optimal, or
        # (a caller's cutoff below it) this problem has no tree worth reporting.
        return run.cut_off(cutoff)
    run.info.update({"highs_seconds": res.seconds, "highs_termination": res.status, "mip_nodes": res.nodes})
    if res.infeasible:
        if not instance.has_limits and cutoff is None:
            raise SolverBug("HiGHS reports the model infeasible, but without limits the initial tree is feasible")
        return run.infeasible(_no_tree_reason(instance))
    mismatch = res.mismatch
    if res.tree is not None:
        parent, objective = res.tree, res.objective
        if not res.proven and not agrees(objective, traffic(run.inst, parent)):
            # An unproven incumbent whose vector disagrees: report the vector's true cost, never the claim.
            mismatch, objective = True, None
    else:
        parent, objective = run.best, None
        if not res.time_limited and not instance.has_limits:
            raise SolverBug(f"HiGHS found no solution ({res.status}); the initial tree is always feasible")
    if mismatch:
        run.info["highs_vector_mismatch"] = True
    termination = (
        Termination.PROVEN if res.proven else Termination.TIME_LIMIT if res.time_limited else Termination.INTERRUPTED
    )
    if res.bound is not None and not res.proven:
        run.bound = max(run.bound, res.bound)
    if parent is None:
        return run.no_tree(termination, f"HiGHS stopped ({res.status}) without a tree meeting the limits")
    return run.result(parent, termination, bound=res.bound if res.proven else None, objective=objective)


def _fewest_hops(run: MilpRun, raw: RawResult) -> RawResult:
    """The second stage on a proven optimum: the same traffic, the fewest total hops, with the user's settings."""
    if raw.parent is None or raw.termination != Termination.PROVEN:
        info = {**raw.info, "fewest_hops": {"applied": False, "reason": "the traffic is not proven optimal"}}
        return dataclasses.replace(raw, info=info)
    from ...core.tree.neutral import undo_neutral_moves
    from .fewest_hops import fewest_hops_stage

    instance = run.instance
    progress.update("fewest hops")
    optimum = traffic(instance, raw.parent)
    # The cost-neutral pass's tree (same traffic, fewer hops) is the MIP start and the fallback.
    t0 = time.perf_counter()
    start, neutral = undo_neutral_moves(instance, raw.parent, run.root, deadline=run.deadline)
    neutral_seconds = time.perf_counter() - t0
    stage = fewest_hops_record(run, optimum, int(neutral["hops_after"]))
    if stage is None:
        stage = fewest_hops_stage(
            instance, run.root, optimum, deadline=run.deadline, start=start, settings=run.settings
        )
    record = {
        "applied": True,
        "proven": stage.proven,
        "hops_before": int(neutral["hops_before"]),
        "hops_start": int(neutral["hops_after"]),
        "hops_after": int(stage.total_hops),
        "hops_bound": stage.hops_bound,
        "termination": stage.termination,
        "seconds": stage.seconds,
        "stage_seconds": {"neutral": neutral_seconds, **stage.info.get("stage_seconds", {})},
    }
    return dataclasses.replace(raw, parent=stage.parent, objective=None, info={**raw.info, "fewest_hops": record})


def _no_tree_reason(instance: Instance) -> str:
    limits = []
    if instance.has_degree_limits:
        limits.append("the degree limits")
    if instance.max_total_hops is not None:
        limits.append(f"the team budget of {instance.max_total_hops} hops")
    return f"no tree meets the budgets and {' and '.join(limits)} (proven by the MILP)"


def _objective_floor(run: MilpRun) -> float | None:
    """The right-hand side of the model's row ``traffic >= floor`` (normalised), or ``None`` for no row.

    The Gomory-Hu value; with a team budget that binds, the cascade's bound instead
    (the team bound is far above the Gomory-Hu value there: uniform n = 200, team budget
    20: 15.50 against 1.99), a hair below it so that rounding never cuts off the optimum.
    """
    if (_team_led(run) or _bound_above_gomory_hu(run)) and run.settings.gomory_hu_cut and np.isfinite(run.bound):
        return run.bound * (1.0 - CUTOFF_RTOL)
    return _gomory_hu_cut(run.instance) if run.gomory_hu_row else None


def _bound_above_gomory_hu(run: MilpRun) -> bool:
    """Whether the cascade's bound already exceeds the Gomory-Hu value, known without computing it.

    The Gomory-Hu value is the least traffic of any spanning tree (eq. 3), so it is at
    most that of the best star, ``2 W - max_c S(c)`` (``W`` the total requirement; the
    centre's pairs one hop apart, every other pair two): ``models/exact_speed.md`` 4c.
    A bound above that makes the tree's row ``traffic >= GH`` and the shortcut of a
    feasible Gomory-Hu tree (which would be optimal, so equal to the bound) useless:
    the ``n - 1`` maximum flows are skipped and the row is the cascade's bound
    (hotspot n = 500, h_max 10: 50 s of max-flows under load for a row 10x below it).
    Only with the shortcuts (``shortcut=True``): the MILP alone keeps its own row.
    """
    if not run.settings.shortcut or not np.isfinite(run.bound):
        return False
    sym = run.inst.sym_flows
    star = float(sym.sum()) - float(sym.sum(axis=1).max())  # sym.sum() counts each pair twice: 2 W
    return run.bound > star * (1.0 + CUTOFF_RTOL)


def _gomory_hu_cut(instance: Instance) -> float:
    """The right-hand side of ``traffic >= GH`` on the normalised instance (as :func:`~.model.build_model`)."""
    _, cut, _ = gomory_hu_of(instance)
    return cut


def _model_size(model: Any) -> dict[str, int]:
    import pyomo.environ as pyo

    return {
        "variables": model.nvariables(),
        "binaries": sum(1 for v in model.component_data_objects(pyo.Var) if v.is_binary()),
        "constraints": model.nconstraints(),
    }
