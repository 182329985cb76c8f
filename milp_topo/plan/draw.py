"""Pictures of a reconfiguration: the trees before and after, and the hop schedule.

Everything is drawn with matplotlib on the Agg canvas (headless: no display, no
pyplot state, so it is safe in scripts, tests and notebooks alike) through
networkx's drawing functions; no graphviz.  Trees are laid out top-down by
:func:`tree_layout` (root on top, children in label order, each parent centred
over its children), so the layout never crosses edges; the before/after picture
and the layout live in :mod:`milp_topo.present.picture` (the readable forms of a
solution draw them too) and are importable from here.

- :func:`draw_trees`: ``Gi`` and ``Gf`` side by side with prefix labels, moving
  nodes highlighted and edge widths by the traffic each edge carries
  (:func:`milp_topo.core.tree.cost.edge_traffic`).
- :func:`draw_frames`: the schedule as a strip of frames, one per round; every
  node shows its label in that frame's tree (:func:`frame_labels`), so a robot
  on its way shows where it is, not where it was.
- :func:`animate_plan`: the same frames as an animated GIF (Pillow).

References
----------
.. [1] Navaravong et al., Figs. 1-3.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..core.atomic_files import atomic_path, save_figure
from ..core.tree.evaluate import Evaluation, evaluate
from ..present.picture import (
    add_legend,
    add_note,
    draw_before_after,
    draw_tree,
    extent,
    heaviest,
    new_figure,
    short_caption,
    tree_layout,
    width_scale,
)
from ..present.scale import MAX_ANIMATION_PIXELS, MAX_PIXELS, detail_for, detail_note, fit, node_points
from .result import Plan
from .schedule import build_plan, evaluation_of

__all__ = ["tree_layout", "draw_trees", "draw_frames", "animate_plan", "animation_figure", "frame_labels"]


def _as_evaluation(obj: Plan | Evaluation | Any) -> Evaluation:
    if isinstance(obj, Plan):
        return obj.evaluation
    try:
        return evaluation_of(obj)  # NoTreeError for a solution without a tree
    except TypeError:
        raise TypeError(f"expected a Plan, an Evaluation or a Solution, got {type(obj).__name__}") from None


def draw_trees(obj: Plan | Evaluation | Any, path: str | Path | None = None) -> Figure:
    """``Gi`` and ``Gf`` side by side: prefix labels, moving nodes, edge widths by traffic.

    The legend names the node colours and the traffic of the widest edge
    (:func:`milp_topo.present.picture.draw_before_after` draws it).

    Parameters
    ----------
    obj : Plan, Evaluation or Solution
        The reconfiguration to draw.
    path : str or Path, optional
        Write the figure there (format by extension, e.g. PNG or SVG).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from milp_topo import read_instance, read_tree, evaluate
    >>> inst = read_instance("instances/paper_example.json")
    >>> ev = evaluate(inst, read_tree("instances/paper_example_final.json", inst)[0])
    >>> len(draw_trees(ev).axes)
    2
    """
    return draw_before_after(_as_evaluation(obj), path)


def frame_labels(ev: Evaluation, parent: np.ndarray) -> list[tuple[int, ...]]:
    """The prefix label of every node in an intermediate tree of the schedule, by node index.

    The evaluator's labels of that tree against ``Gi``: a node still where it
    was in ``Gi`` keeps its initial label, and a node on its way takes the label
    of where it is, under its current parent (at the start ``Gi``'s labels, at
    the end ``Gf``'s).
    """
    return evaluate(ev.instance, parent, root=ev.root).labels


def _frames(plan: Plan) -> list[tuple[np.ndarray, list[tuple[int, ...]], set[int], str, str]]:
    """(tree, labels, hopping nodes, title, caption) before the first round and after each."""
    ev = plan.evaluation
    states = plan._parents()
    frames = [(states[0], frame_labels(ev, states[0]), set(), "start: Gi", "")]
    for k, (r, moves) in enumerate(zip(plan.rounds, plan._moves, strict=True), start=1):
        caption = short_caption([f"{h.node}: {h.from_}\u2192{h.to}" for h in r])  # the first hops, and how many more
        frames.append((states[k], frame_labels(ev, states[k]), {h.node for h in moves}, f"after round {k}", caption))
    return frames


def _plan_of(obj: Plan | Evaluation | Any) -> Plan:
    return obj if isinstance(obj, Plan) else build_plan(_as_evaluation(obj))


def _grid(count: int, width: float, height: float) -> int:
    """Frames per row for ``count`` frames of ``width`` x ``height``: the grid nearest a 3:2 landscape (5 at most)."""
    best = min(range(1, count + 1), key=lambda c: abs(math.log(c * width / (-(-count // c) * height) / 1.5)))
    return max(1, min(best, 5))


def draw_frames(obj: Plan | Evaluation | Any, path: str | Path | None = None, *, columns: int | None = None) -> Figure:
    """The hop schedule as a strip of frames: ``Gi``, then the tree after each round.

    Nodes that hop in a round are red in the frame after it; every node shows its
    label in that frame's tree (:func:`frame_labels`) where there is room for it.
    The figure is at most :data:`~milp_topo.present.scale.MAX_PIXELS` a side; a
    large tree's frames show ids only, or no text (a note on top says so).

    Parameters
    ----------
    obj : Plan, Evaluation or Solution
    path : str or Path, optional
        Write the figure there (PNG by extension).
    columns : int, optional
        Frames per row (default 5, or, when five a row would pass the pixel cap,
        the grid nearest a 3:2 landscape).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plan = _plan_of(obj)
    ev = plan.evaluation
    frames = _frames(plan)
    leaves = max(extent(f[0])[0] for f in frames)
    depth = max(extent(f[0])[1] for f in frames)
    w, h = max(2.5, 0.7 * leaves + 1), max(2.5, 0.9 * depth + 2)
    dpi = 100
    if columns is None:  # five a row while that fits the pixel cap; past it, the grid nearest 3:2
        columns = min(5, len(frames))
        if columns * w * dpi > MAX_PIXELS or -(-len(frames) // columns) * h * dpi > MAX_PIXELS:
            columns = _grid(len(frames), w, h)
    columns = max(1, min(columns, len(frames)))
    rows = -(-len(frames) // columns)
    width, height, _ = fit(columns * w, rows * h, dpi, limit=MAX_PIXELS)
    fig = new_figure(width, height)
    detail = detail_for(0.9 * width / columns, leaves)
    size = node_points(0.9 * width / columns, leaves)
    add_note(fig, detail_note(detail, ev.instance.n, round(width * dpi), round(height * dpi)))
    axes = np.atleast_1d(fig.subplots(rows, columns)).ravel()
    trees = [f[0] for f in frames]
    scale = width_scale(ev.instance, trees)
    for ax, frame in zip(axes, frames, strict=False):
        _draw_frame(ax, ev, frame, scale=scale, detail=detail, size=size)
    for ax in axes[len(frames) :]:
        ax.set_axis_off()
    add_legend(fig, hop=True, top=heaviest(ev.instance, trees))
    if path is not None:
        save_figure(fig, path, dpi=dpi)  # atomically: a temporary file, then a rename
    return fig


def _draw_frame(ax: Any, ev: Evaluation, frame: tuple, *, scale: float, detail: str, size: float) -> None:
    """One frame ``(parent, labels, hopped, title, caption)`` of :func:`_frames`, as the strip and the GIF draw it."""
    parent, labels, hopped, title, caption = frame
    draw_tree(
        ax,
        ev,
        parent,
        labels,
        title=title,
        widths_scale=scale,
        highlight=hopped,
        caption=caption,
        detail=detail,
        node_size=size,
    )


def animation_figure(obj: Plan | Evaluation | Any, *, dpi: int = 90) -> tuple[Figure, Any, int]:
    """The GIF's figure, the function that draws its frame ``i`` and the number of frames.

    At most :data:`~milp_topo.present.scale.MAX_ANIMATION_PIXELS` a side at
    ``dpi``; the nodes' text follows the room (a note on top says what was left
    out), and the legend takes as many rows as the width needs.
    """
    plan = _plan_of(obj)
    ev = plan.evaluation
    frames = _frames(plan)
    leaves = max(extent(f[0])[0] for f in frames)
    depth = max(extent(f[0])[1] for f in frames)
    width, height, _ = fit(max(4.0, 0.8 * leaves + 1.5), max(3.5, 1.0 * depth + 2.5), dpi, limit=MAX_ANIMATION_PIXELS)
    fig = new_figure(width, height)
    detail = detail_for(0.9 * width, leaves)
    size = node_points(0.9 * width, leaves)
    add_note(fig, detail_note(detail, ev.instance.n, round(width * dpi), round(height * dpi)))
    ax = fig.subplots()
    trees = [f[0] for f in frames]
    scale = width_scale(ev.instance, trees)

    def show(i: int) -> list[Any]:
        ax.clear()
        _draw_frame(ax, ev, frames[i], scale=scale, detail=detail, size=size)
        return []

    add_legend(fig, hop=True, top=heaviest(ev.instance, trees))
    return fig, show, len(frames)


def animate_plan(obj: Plan | Evaluation | Any, path: str | Path, *, fps: float = 1.0, dpi: int = 90) -> Path:
    """Write the hop schedule as an animated GIF, one frame per round.

    Parameters
    ----------
    obj : Plan, Evaluation or Solution
    path : str or Path
        The GIF to write.
    fps : float
        Frames per second.
    dpi : int
        Resolution.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig, show, count = animation_figure(obj, dpi=dpi)
    # Each frame drawn once on the Agg canvas and handed to Pillow, which writes the GIF (as matplotlib's
    # PillowWriter does); FuncAnimation.save drew every frame three times (its step, the grab, the idle redraw).
    from PIL import Image

    fig.set_dpi(dpi)
    images = []
    for i in range(count):
        show(i)
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        # Pillow's fast octree palette (its default, median cut, took a third of the time at n = 200)
        images.append(Image.fromarray(rgba[..., :3]).quantize(colors=128, method=Image.Quantize.FASTOCTREE))
    path = Path(path)
    with atomic_path(path) as tmp:  # a temporary .gif beside it, then a rename
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return path
