"""The command line's report of one solution: what was found, what was applied, where the time went.

The status, traffic and bound rows are the words of :mod:`milp_topo.present.words`,
the same as ``str(sol)``; the command line adds the instance and the method, what
was applied to the tree (``movement``: the cost-neutral pass, or ``--fewest-hops``
with whether it ran and why not; ``limits``: a team budget and degree limits in
force, and what the tree uses of them), how a time-limited method stopped, and the
``time`` line: the whole command and the solve's part, of which the final check
(the evaluator, the cost-neutral pass and the reported bound) is a part.
"""

from __future__ import annotations

from ..core.contract.result import Termination
from ..core.contract.solution import Solution
from ..present.tables import text_table
from ..present.text import hops, number
from ..present.words import summary_rows

__all__ = ["format_solution", "time_text", "movement_text", "limits_text"]


def time_text(sol: Solution, total_seconds: float | None) -> str:
    """The ``time`` line: the whole command's wall time and the solve's part, and the final check's part of that.

    Examples
    --------
    >>> from types import SimpleNamespace as S
    >>> time_text(S(method="milp", solve_seconds=5.5, info={"final_check_seconds": 3.7}), 5.67)
    '5.67 s (whole command; solve 5.50 s, of which the final check 3.70 s)'
    >>> time_text(S(method="evaluate", solve_seconds=0.04, info={}), None)
    '0.04 s (check and bounds)'
    """
    part = "check and bounds" if sol.method == "evaluate" else "solve"
    final = sol.info.get("final_check_seconds")
    detail = f", of which the final check {final:.2f} s" if isinstance(final, float) and part == "solve" else ""
    if total_seconds is None:
        return f"{sol.solve_seconds:.2f} s ({part}{detail})"
    return f"{total_seconds:.2f} s (whole command; {part} {sol.solve_seconds:.2f} s{detail})"


def movement_text(sol: Solution) -> str | None:
    """What was applied to the tree's movement: ``--fewest-hops`` (applied or not, and why) or the cost-neutral pass.

    ``None`` for a result without a tree, or when nothing was applied (``evaluate``).

    Examples
    --------
    >>> from types import SimpleNamespace as S
    >>> movement_text(S(has_tree=True, total_hops=6, info={"neutral": {"undone": [], "hops_before": 6}}))
    '6 hops; cost-neutral pass: no move to put back'
    >>> movement_text(S(has_tree=True, total_hops=505, info={"fewest_hops": {"applied": True, "proven": True,
    ...     "hops_before": 505, "hops_after": 505, "seconds": 3.2}}))
    '505 hops, the fewest among the trees of optimal traffic (--fewest-hops: proven; 505 before it, 3.2 s)'
    """
    if not sol.has_tree:
        return None
    info = sol.info
    fewest = info.get("fewest_hops")
    total = hops(sol.total_hops)
    if isinstance(fewest, dict) and fewest.get("applied"):
        how = "proven" if fewest.get("proven") else "not proven the fewest: its time ran out"
        seconds = fewest.get("seconds")
        spent = f", {seconds:.1f} s" if isinstance(seconds, float) else ""
        return (
            f"{total}, the fewest among the trees of optimal traffic "
            f"(--fewest-hops: {how}; {fewest.get('hops_before')} before it{spent})"
        )
    neutral = info.get("neutral")
    if not isinstance(fewest, dict) and not isinstance(neutral, dict):
        return None  # nothing was applied (``evaluate``: the tree as given)
    parts = [total]
    if isinstance(fewest, dict):
        parts.append(f"--fewest-hops not applied: {fewest.get('reason', 'no reason given')}")
    if isinstance(neutral, dict):
        undone = neutral.get("undone") or []
        if undone:
            back = "1 move" if len(undone) == 1 else f"{len(undone)} moves"
            change = f"{neutral.get('hops_before')} -> {neutral.get('hops_after')} hops"
            text = f"cost-neutral pass: {back} put back ({change})"
        else:
            text = "cost-neutral pass: no move to put back"
        if neutral.get("stopped"):
            text += f", stopped by the {str(neutral['stopped']).replace('_', ' ')}"
        parts.append(text)
    return "; ".join(parts)


def limits_text(sol: Solution) -> str | None:
    """The section-9 limits in force and what the tree uses of them; ``None`` when the instance has none.

    Examples
    --------
    >>> from milp_topo import read_instance, solve
    >>> inst = read_instance("instances/paper_example.json").with_limits(max_total_hops=6, default_max_degree=3)
    >>> limits_text(solve(inst))
    'team budget 6 hops (6 used); degree at most 3 on every node (largest 3)'
    """
    inst = sol.instance
    parts = []
    if inst.max_total_hops is not None:
        used = f" ({sol.total_hops} used)" if sol.has_tree else ""
        parts.append(f"team budget {hops(inst.max_total_hops)}{used}")
    caps = [d for d in inst.max_degree if d is not None]
    if caps:
        where = "every node" if len(caps) == inst.n else f"{len(caps)} nodes"
        span = str(min(caps)) if min(caps) == max(caps) else f"{min(caps)} to {max(caps)}"
        largest = ""
        if sol.has_tree:
            parent = sol.evaluation.parent
            degree = [int((parent == v).sum()) + int(parent[v] >= 0) for v in range(inst.n)]
            largest = f" (largest {max(degree)})"
        parts.append(f"degree at most {span} on {where}{largest}")
    return "; ".join(parts) or None


def _stopped_text(sol: Solution) -> str | None:
    """Where a method that did not finish stopped (its ``stopped_after`` stage), for an unproven result."""
    if sol.termination in (Termination.PROVEN, Termination.COMPLETED):
        return None
    stage = sol.info.get("stopped_after")
    return f"in the stage {stage} ({sol.termination})" if stage else None


def format_solution(
    sol: Solution,
    *,
    title: str = "",
    total_seconds: float | None = None,
    cutoff: float | None = None,
    extra_rows: list[tuple[str, str]] | None = None,
) -> str:
    """The short human report: a summary table and the moving nodes.

    ``cutoff`` (the caller's ``--cutoff``) adds a ``cutoff`` line when the method
    proved that no tree is cheaper than it (``info["cut_off"]``); ``extra_rows``
    (the command's own notes) go before the ``time`` line.

    ``total_seconds`` (the whole command's wall time,
    ``command_seconds`` in ``milp_topo.cli.commands._common``) is printed on the
    ``time`` line with the solve's part of it
    (:attr:`~milp_topo.core.contract.solution.Solution.solve_seconds`); without it, the
    solve's time alone.
    """
    inst = sol.instance
    lines = [title] if title else []
    rows = [("instance", f"{inst.name} ({inst.n} nodes, root {sol.root})"), ("method", sol.method)]
    rows += summary_rows(sol)
    if sol.info.get("cut_off") and cutoff is not None:
        rows.insert(3, ("cutoff", f"no tree cheaper than the cutoff {number(cutoff)} (proven)"))
    if (roots := _roots_text(sol)) is not None:
        rows.insert(1, ("roots", roots))
    for key, text in (("stopped", _stopped_text(sol)), ("movement", movement_text(sol)), ("limits", limits_text(sol))):
        if text:
            rows.append((key, text))
    rows += extra_rows or []
    rows.append(("time", time_text(sol, total_seconds)))
    width = max(len(k) for k, _ in rows)
    lines += [f"{k:<{width}}  {v}" for k, v in rows]
    if not sol.has_tree:
        return "\n".join(lines)
    moves = sol.evaluation.moves()
    lines.append("")
    if not moves:
        lines.append("no node moves")
    else:
        lines.append(f"moving nodes ({len(moves)}, {sol.evaluation.total_hops} hops):")
        header = ("node", "anchor", "anchor label", "from label", "desired label", "hops", "budget")
        body = [
            (
                str(m["node"]),
                str(m["anchor"]),
                m["anchor_label"],
                m["initial_label"],
                m["desired_label"],
                str(m["hops"]),
                _budget_text(inst.budgets[inst.resolve(m["node"])]),
            )
            for m in moves
        ]
        lines += text_table(header, body)
    if sol.evaluation.violations:
        lines.append("")
        lines.append("limit violations:")
        for v in sol.evaluation.violations:
            lines.append(f"  {v.describe()}")
    return "\n".join(lines)


def _roots_text(sol: Solution) -> str | None:
    """``root="best"``: how each root was settled (solved, cut off, skipped by its bound, contained, not reached)."""
    roots = sol.info.get("roots")
    if not isinstance(roots, dict):
        return None
    parts = [
        (roots.get("solved", 0), "solved"),
        (roots.get("cut_off", 0), "cut off by the best tree"),
        (roots.get("skipped_by_bound", 0), "skipped by their bound"),
        (roots.get("dominated", 0), "contained in another root's problem"),
        (roots.get("not_reached", 0), "not reached"),
    ]
    return f"best of {sol.instance.n}: " + ", ".join(f"{k} {what}" for k, what in parts if k)


def _budget_text(b: int | None) -> str:
    return "unlimited" if b is None else str(b)
