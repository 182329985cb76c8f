"""The picture of one reconfiguration: ``Gi`` and ``Gf`` side by side (matplotlib, imported lazily).

Trees are laid out top-down by :func:`tree_layout` (root on top, children in label
order, each parent centred over its children), so the layout never crosses edges,
and drawn with networkx's drawing functions on the Agg canvas (headless: no
display, no pyplot state).  Each node shows its id over its prefix label; moving
nodes are coloured; an edge is as wide as the traffic it carries
(:func:`milp_topo.core.tree.cost.edge_traffic`), which the legend says.

It lives with the evaluator rather than with the plan because the readable forms
of :class:`~milp_topo.core.contract.solution.Solution` draw it, and the core imports no
other layer; :mod:`milp_topo.plan.draw` builds the schedule's frames from the same
pieces.

References
----------
.. [1] Navaravong et al., Figs. 1-3.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core.atomic_files import save_figure
from ..core.instance.instance import Instance, node_sort_key
from ..core.tree.cost import edge_traffic
from ..core.tree.evaluate import Evaluation, format_label
from ..core.tree.parent_array import bfs_order, children_lists, depths, parent_to_edges
from .scale import MAX_PIXELS, detail_for, detail_note, fit, legend_columns, node_points
from .text import hops, number

__all__ = [
    "tree_layout",
    "draw_before_after",
    "draw_tree",
    "new_figure",
    "extent",
    "width_scale",
    "add_legend",
    "add_note",
    "short_caption",
]

STAY = "#cfe2f3"
MOVE = "#f6b26b"
HOP = "#e06666"
EDGE = "#555555"
THINNEST = 0.8  # points: an edge that carries nothing
WIDEST = 5.0  # points added for the heaviest edge of the drawing


def tree_layout(parent: np.ndarray, nodes: Any = None) -> dict[int, tuple[float, float]]:
    """Top-down positions of a rooted tree: ``{index: (x, y)}``, root at ``y = 0``.

    Leaves take consecutive ``x`` slots in depth-first order (children in order of
    node id, as the prefix labels number them) and each parent sits at the mean
    of its children, so no two edges cross.  ``y`` is minus the depth.

    Examples
    --------
    >>> import numpy as np
    >>> tree_layout(np.array([-1, 0, 0]))
    {0: (0.5, 0.0), 1: (0.0, -1.0), 2: (1.0, -1.0)}
    """
    children = children_lists(parent)
    if nodes is not None:
        children = [sorted(c, key=lambda v: node_sort_key(nodes[v])) for c in children]
    root = bfs_order(parent, children)[0]
    pos: dict[int, tuple[float, float]] = {}
    next_slot = 0.0

    # Iterative post-order (the depth can reach n): place leaves, then parents.
    stack: list[tuple[int, int, bool]] = [(root, 0, False)]
    while stack:
        v, depth, expanded = stack.pop()
        if not children[v]:
            pos[v] = (next_slot, float(-depth))
            next_slot += 1.0
        elif expanded:
            xs = [pos[c][0] for c in children[v]]
            pos[v] = (sum(xs) / len(xs), float(-depth))
        else:
            stack.append((v, depth, True))
            for c in reversed(children[v]):
                stack.append((c, depth + 1, False))
    return dict(sorted(pos.items()))


def new_figure(width: float, height: float) -> Any:
    """A constrained-layout figure on the Agg canvas (no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def extent(parent: np.ndarray) -> tuple[int, int]:
    """(number of leaves, depth) of a rooted tree."""
    children = children_lists(parent)
    return sum(1 for c in children if not c), int(depths(parent, bfs_order(parent, children)).max(initial=0))


def draw_tree(
    ax: Any,
    ev: Evaluation,
    parent: np.ndarray,
    labels: list[tuple[int, ...]],
    *,
    title: str,
    widths_scale: float,
    highlight: set[int] | None = None,
    caption: str = "",
    detail: str = "labels",
    node_size: float = 900.0,
) -> None:
    """One tree on ``ax``: node ids over ``labels``, moving nodes coloured, edges as wide as their traffic.

    ``detail`` (:func:`milp_topo.present.scale.detail_for`) is what each node
    shows: ``"labels"`` its id over its label, ``"ids"`` its id, ``"none"`` no
    text; ``node_size`` is its disc's area in points squared.
    """
    import networkx as nx

    inst = ev.instance
    ids = inst.nodes
    pos = tree_layout(parent, ids)
    g = nx.Graph()
    g.add_nodes_from(range(inst.n))
    edges = parent_to_edges(parent)
    g.add_edges_from(edges)
    carried = edge_traffic(inst, parent)
    widths = [THINNEST + widths_scale * float(carried[v]) for _, v in edges]
    highlight = highlight or set()
    colours = [HOP if v in highlight else (STAY if ev.nonmoving[v] else MOVE) for v in range(inst.n)]
    borders = ["black" if v == ev.root_index else "#777777" for v in range(inst.n)]
    linewidths = [2.5 if v == ev.root_index else 0.8 for v in range(inst.n)]
    nx.draw_networkx_edges(g, pos, ax=ax, edgelist=edges, width=widths, edge_color=EDGE)
    if node_size < 900:  # thinner borders on small discs
        linewidths = [w * max(0.3, (node_size / 900) ** 0.5) for w in linewidths]
    nx.draw_networkx_nodes(
        g, pos, ax=ax, node_color=colours, edgecolors=borders, linewidths=linewidths, node_size=node_size
    )
    if detail == "labels":
        text = {v: f"{ids[v]}\n{format_label(labels[v])}" for v in range(inst.n)}
        nx.draw_networkx_labels(g, pos, labels=text, ax=ax, font_size=8)
    elif detail == "ids":
        nx.draw_networkx_labels(g, pos, labels={v: str(ids[v]) for v in range(inst.n)}, ax=ax, font_size=6)
    ax.set_title(title, fontsize=10)
    if caption:
        ax.text(0.5, -0.02, caption, transform=ax.transAxes, ha="center", va="top", fontsize=8, wrap=True)
    ax.margins(0.15)
    ax.set_axis_off()


def heaviest(inst: Instance, parents: list[np.ndarray]) -> float:
    """The largest traffic any edge of these trees carries."""
    return max(float(edge_traffic(inst, p).max(initial=0.0)) for p in parents)


def width_scale(inst: Instance, parents: list[np.ndarray]) -> float:
    """Points of edge width per unit of traffic: the heaviest edge of ``parents`` is ``0.8 + 5`` wide."""
    top = heaviest(inst, parents)
    return WIDEST / top if top > 0 else 0.0


def short_caption(parts: list[str], *, most: int = 6) -> str:
    """The first ``most`` parts of a caption, joined by semicolons, and how many more there are.

    Examples
    --------
    >>> short_caption(["a", "b", "c"], most=2)
    'a; b; and 1 more'
    """
    shown = "; ".join(parts[:most])
    return shown + (f"; and {len(parts) - most} more" if len(parts) > most else "")


def add_note(fig: Any, note: str) -> None:
    """A one-line note on top of the figure (what was left out to fit it), when there is one."""
    if note:
        fig.suptitle(note, fontsize=7, color="#555555")


def add_legend(fig: Any, *, hop: bool, top: float) -> Any:
    """The figure's legend: node colours, and what an edge's width says (``top``: the heaviest edge's traffic).

    As many entries a row as fit the figure's width
    (:func:`milp_topo.present.scale.legend_columns`), so that none is cut at the
    edges of a narrow figure.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Patch(facecolor=STAY, edgecolor="#777777", label="non-moving"),
        Patch(facecolor=MOVE, edgecolor="#777777", label="moving"),
    ]
    if hop:
        handles.append(Patch(facecolor=HOP, edgecolor="#777777", label="hops in this round"))
    if top > 0:
        handles.append(
            Line2D([], [], color=EDGE, lw=THINNEST + WIDEST, label=f"edge width: traffic carried ({number(top)})")
        )
        handles.append(Line2D([], [], color=EDGE, lw=THINNEST, label="(0)"))
    columns = legend_columns([h.get_label() for h in handles], float(fig.get_figwidth()))
    return fig.legend(handles=handles, loc="outside lower center", ncols=columns, fontsize=8, frameon=False)


def draw_before_after(ev: Evaluation, path: str | Path | None = None) -> Any:
    """``Gi`` and ``Gf`` side by side: prefix labels, moving nodes, edge widths by traffic (with their legend).

    Parameters
    ----------
    ev : Evaluation
        The reconfiguration to draw.
    path : str or Path, optional
        Write the figure there (format by extension, e.g. PNG or SVG).

    Returns
    -------
    matplotlib.figure.Figure
    """
    leaves = max(extent(ev.initial_parent)[0], extent(ev.parent)[0])
    depth = max(extent(ev.initial_parent)[1], extent(ev.parent)[1])
    dpi = 110
    # at most MAX_PIXELS a side; the nodes' text follows the room per leaf (milp_topo.present.scale)
    width, height, _ = fit(2 * max(3.0, 0.8 * leaves + 1), max(3.0, 1.0 * depth + 2), dpi, limit=MAX_PIXELS)
    fig = new_figure(width, height)
    detail = detail_for(0.45 * width, leaves)
    size = node_points(0.45 * width, leaves)
    add_note(fig, detail_note(detail, ev.instance.n, round(width * dpi), round(height * dpi)))
    axes = fig.subplots(1, 2)
    trees = [ev.initial_parent, ev.parent]
    scale = width_scale(ev.instance, trees)
    draw_tree(
        axes[0],
        ev,
        ev.initial_parent,
        ev.initial_labels,
        title=f"initial tree Gi: traffic {number(ev.initial_cost)}",
        widths_scale=scale,
        detail=detail,
        node_size=size,
    )
    moved = len(ev.moving_order)
    draw_tree(
        axes[1],
        ev,
        ev.parent,
        ev.labels,
        title=f"final tree Gf: traffic {number(ev.cost)} ({moved} moving, {hops(ev.total_hops)})",
        widths_scale=scale,
        detail=detail,
        node_size=size,
    )
    add_legend(fig, hop=False, top=heaviest(ev.instance, trees))
    if path is not None:
        save_figure(fig, path, dpi=dpi)  # atomically: a temporary file, then a rename
    return fig
