"""The picture of a traffic/movement frontier (matplotlib, imported only here)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..core.atomic_files import save_figure
from .pareto import Frontier

__all__ = ["plot_frontier"]


def plot_frontier(
    exact: Frontier, greedy: Frontier | None = None, *, path: str | Path | None = None, title: str = ""
) -> Figure:
    """Step plot of aggregate traffic against total hops; the greedy's points beside the exact ones.

    Hops are whole numbers, and so are the ticks.  Where the greedy meets the
    exact frontier its dashed step is drawn over the exact one, not hidden by it.
    """
    fig = Figure(figsize=(5.2, 3.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    lines = (
        (exact, {"color": "C0", "marker": "o", "ms": 7}, {"lw": 3.0, "linestyle": "-", "zorder": 2}),
        (greedy, {"color": "C1", "marker": "s", "ms": 4}, {"lw": 1.5, "linestyle": (0, (5, 2)), "zorder": 3}),
    )
    for frontier, style, step in lines:
        if frontier is None or not frontier.points:
            continue
        xs = [p.total_hops for p in frontier.points]
        ys = [p.objective for p in frontier.points]
        proven = " (proven)" if frontier.proven else ""
        ax.step(xs, ys, where="post", color=style["color"], alpha=0.6, **step)
        ax.plot(xs, ys, linestyle="none", label=f"{frontier.method}{proven}", zorder=step["zorder"], **style)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("team's total hops (at most)")
    ax.set_ylabel("aggregate traffic")
    ax.set_title(title or "traffic / movement trade-off")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path, dpi=120)  # atomically: a temporary file, then a rename
    return fig
