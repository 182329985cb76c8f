"""Text and HTML forms of the results, for people: numbers, hop counts, short lists, tables.

Every readable form (``str()`` and Jupyter's ``_repr_html_`` of
:class:`~milp_topo.core.instance.instance.Instance`,
:class:`~milp_topo.core.tree.evaluate.Evaluation`,
:class:`~milp_topo.core.contract.solution.Solution` and :class:`~milp_topo.plan.result.Plan`)
formats through here, so they all write numbers the same way: 6 significant digits
(:func:`number`), hop counts as integers with their noun (:func:`hops`), and never
more than a few items of a list (:func:`few`).  No matrix is ever printed.

An HTML form is a small table (:func:`html_table`), optionally followed by a figure
as inline SVG (:func:`figure_svg`), which keeps text as text and is dropped with a
note when it would be large.
"""

from __future__ import annotations

import html
import io
import math
from collections.abc import Iterable, Sequence
from pathlib import PurePath
from typing import Any

__all__ = [
    "number",
    "percent",
    "percent2",
    "hops",
    "few",
    "html_table",
    "figure_svg",
    "note",
    "MAX_DRAWN_NODES",
    "MAX_SVG_BYTES",
    "text_block",
    "html_block",
    "instance_rows",
    "evaluation_rows",
    "title_of",
]

MAX_DRAWN_NODES = 60  # above this, the HTML form says so instead of drawing the trees
MAX_SVG_BYTES = 400_000  # an inline drawing larger than this is left out, with a note
MAX_FIGURE_INCHES = 9.0  #: the inline drawing is scaled down to at most this width


def number(value: float | None) -> str:
    """A number to 6 significant digits (``inf``, ``nan``, ``-`` for ``None``).

    Examples
    --------
    >>> number(2.85), number(11.73781234), number(2.0), number(float("inf")), number(None)
    ('2.85', '11.7378', '2', 'inf', '-')
    """
    if value is None:
        return "-"
    value = float(value)
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return f"{value:.6g}"


def percent(fraction: float) -> str:
    """A fraction as a percentage to 3 significant digits (``nan`` as ``-``).

    Examples
    --------
    >>> percent(0.298245), percent(0.0), percent(float("nan"))
    ('29.8%', '0%', '-')
    """
    if fraction is None or math.isnan(fraction):
        return "-"
    if math.isinf(fraction):
        return "inf"
    return f"{100 * fraction:.3g}%"


def percent2(fraction: float | None) -> str:
    """A fraction as a percentage with two decimals (``-`` for none): gaps and reductions.

    Examples
    --------
    >>> percent2(0.350877), percent2(3.9e-16), percent2(float("nan")), percent2(float("inf"))
    ('35.09%', '0.00%', '-', 'inf')
    """
    if fraction is None or math.isnan(fraction):
        return "-"
    if math.isinf(fraction):
        return "inf" if fraction > 0 else "-inf"
    return f"{100 * fraction:.2f}%"


def hops(count: int) -> str:
    """A hop count with its noun.

    Examples
    --------
    >>> hops(0), hops(1), hops(12)
    ('0 hops', '1 hop', '12 hops')
    """
    count = int(count)
    return f"{count} hop" if count == 1 else f"{count} hops"


def few(items: Sequence[Any] | Iterable[Any], *, limit: int = 5, sep: str = ", ") -> str:
    """The first ``limit`` items joined by ``sep``, and how many more there are.

    Examples
    --------
    >>> few(["D", "E"]), few(range(8), limit=3), few([])
    ('D, E', '0, 1, 2 and 5 more', 'none')
    """
    items = [str(x) for x in items]
    if not items:
        return "none"
    shown = sep.join(items[:limit])
    rest = len(items) - limit
    return f"{shown} and {rest} more" if rest > 0 else shown


def html_table(title: str, rows: Iterable[tuple[str, str]]) -> str:
    """A two-column HTML table with a caption; every cell is escaped.

    Examples
    --------
    >>> html_table("Solution", [("status", "optimal <proven>")])
    '<table><caption style="text-align:left"><b>Solution</b></caption><tr><th style="text-align:left">status</th><td style="text-align:left">optimal &lt;proven&gt;</td></tr></table>'
    """  # noqa: E501
    cells = "".join(
        f'<tr><th style="text-align:left">{html.escape(k)}</th><td style="text-align:left">{html.escape(v)}</td></tr>'
        for k, v in rows
    )
    return f'<table><caption style="text-align:left"><b>{html.escape(title)}</b></caption>{cells}</table>'


def figure_svg(fig: Any, *, max_bytes: int = MAX_SVG_BYTES) -> str:
    """A matplotlib figure as inline SVG, at most :data:`MAX_FIGURE_INCHES` wide.

    Text stays text (``svg.fonttype = "none"``), which keeps the SVG small.  A
    drawing larger than ``max_bytes`` is replaced by a one-line note.
    """
    from matplotlib import rc_context

    width, height = fig.get_size_inches()
    if width > MAX_FIGURE_INCHES:
        fig.set_size_inches(MAX_FIGURE_INCHES, height * MAX_FIGURE_INCHES / width)
    buf = io.StringIO()
    with rc_context({"svg.fonttype": "none"}):
        fig.savefig(buf, format="svg")
    svg = buf.getvalue()
    svg = svg[svg.find("<svg") :]  # drop the XML prologue and doctype: the SVG sits inside HTML
    if len(svg.encode()) > max_bytes:
        return note(f"drawing left out: its SVG would take {len(svg.encode()) // 1000} kB")
    return f'<div style="max-width:100%;overflow-x:auto">{svg}</div>'


def note(text: str) -> str:
    """A short HTML paragraph (escaped)."""
    return f"<p><i>{html.escape(text)}</i></p>"


# ------------------------------------------------------------------ blocks
def text_block(title: str, rows: Sequence[tuple[str, str]]) -> str:
    """A title line and ``key  value`` rows, keys aligned.

    Examples
    --------
    >>> print(text_block("Plan", [("traffic", "2.85 -> 1.85"), ("round 1", "E: D -> B")]))
    Plan
      traffic  2.85 -> 1.85
      round 1  E: D -> B
    """
    width = max((len(k) for k, _ in rows), default=0)
    return "\n".join([title, *(f"  {k:<{width}}  {v}" for k, v in rows)])


def html_block(title: str, rows: Sequence[tuple[str, str]], figure: str = "") -> str:
    """:func:`html_table` followed by ``figure`` (HTML, e.g. from :func:`figure_svg`)."""
    return f"<div>{html_table(title, rows)}{figure}</div>"


# ------------------------------------------------------- what each object says
def traffic_change(initial: float, final: float) -> str:
    """``initial -> final  (reduction x%)``, the reduction with two decimals (:func:`percent2`).

    Examples
    --------
    >>> traffic_change(2.85, 1.85), traffic_change(2.0, 2.0), traffic_change(0.0, 0.0)
    ('2.85 -> 1.85  (reduction 35.09%)', '2 -> 2  (reduction 0.00%)', '0 -> 0  (reduction 0.00%)')
    """
    reduction = 0.0 if initial == 0 else 1.0 - final / initial
    return f"{number(initial)} -> {number(final)}  (reduction {percent2(reduction)})"


def moves_text(ev: Any, *, limit: int = 5) -> str:
    """An evaluation's moves: ``2 nodes, 4 hops: D (2 hops), E (2 hops)`` (the first ``limit`` nodes)."""
    order = ev.moving_order
    if not order:
        return "no node moves"
    nodes = ev.instance.nodes
    each = few([f"{nodes[v]} ({hops(ev.movement[v])})" for v in order], limit=limit)
    count = "1 node" if len(order) == 1 else f"{len(order)} nodes"
    return f"{count}, {hops(ev.total_hops)}: {each}"


def violations_text(ev: Any) -> str:
    """``feasible``, or ``infeasible:`` and the first broken limits."""
    if not ev.violations:
        return "feasible"
    return "infeasible: " + few([x.describe() for x in ev.violations], limit=3, sep="; ")


def instance_rows(inst: Any) -> list[tuple[str, str]]:
    """What an :class:`~milp_topo.core.instance.instance.Instance` says of itself: size, root, budgets, limits."""
    budgets = inst.budgets
    limited = [b for b in budgets if b is not None]
    if not limited:
        budget_text = "all unlimited"
    elif min(limited) == max(limited):
        budget_text = f"all {hops(limited[0])}" if len(limited) == len(budgets) else f"{hops(limited[0])}"
    else:
        budget_text = f"{min(limited)} to {hops(max(limited))}"
    if limited and len(limited) < len(budgets):
        budget_text += f", {len(budgets) - len(limited)} unlimited"
    limits = []
    if inst.max_total_hops is not None:
        limits.append(f"team budget {hops(inst.max_total_hops)}")
    caps = [d for d in inst.max_degree if d is not None]
    if caps:
        where = "every node" if len(caps) == inst.n else f"{len(caps)} nodes"
        span = str(min(caps)) if min(caps) == max(caps) else f"{min(caps)} to {max(caps)}"
        limits.append(f"degree at most {span} on {where}")
    positive = int((inst.flows > 0).sum())
    rows = [
        ("nodes", f"{inst.n}: {few(inst.nodes, limit=8)}"),
        ("root", "none (give one)" if inst.root is None else str(inst.root)),
        ("budgets", budget_text),
        ("limits", "; ".join(limits) or "none"),
        ("flows", f"total {number(float(inst.flows.sum()))} over {positive} positive rates"),
    ]
    if not (inst.source.startswith("<") and inst.source.endswith(">")):
        rows.append(("file", PurePath(inst.source).name))  # the name only: no machine's directories
    return rows


def evaluation_rows(ev: Any) -> list[tuple[str, str]]:
    """What :class:`~milp_topo.core.tree.evaluate.Evaluation` says: traffic, feasibility, moves."""
    return [
        ("traffic", traffic_change(ev.initial_cost, ev.cost)),
        ("limits", violations_text(ev)),
        ("moves", moves_text(ev)),
    ]


def title_of(kind: str, inst: Any, *, root: Any = None) -> str:
    """``Solution by milp for paper_example (n = 6, root A)``-style titles.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> title_of("Plan", SimpleNamespace(name="paper", source="p.json", n=6), root="A")
    'Plan for paper (n = 6, root A)'
    """
    name = inst.name or inst.source
    where = f"n = {inst.n}" if root is None else f"n = {inst.n}, root {root}"
    return f"{kind} for {name} ({where})"
