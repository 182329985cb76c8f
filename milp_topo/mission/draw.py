"""Pictures of a mission: traffic per phase and energy spent per policy; the moves of every phase in order.

:func:`plot_policies` draws, for one or more results of the same mission, the
weighted traffic ``d_t T_t`` of every phase (bars) and the team's cumulative hops
(lines).  :func:`animate_mission` writes one GIF with the hop schedules of all
phases in order, each phase's frames made by :func:`milp_topo.plan.draw.animate_plan`.
Both use matplotlib's Agg canvas (no display needed).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..core.atomic_files import atomic_path, save_figure
from .result import MissionResult

__all__ = ["plot_policies", "animate_mission"]


def plot_policies(results: Sequence[MissionResult], path: str | Path | None = None, *, title: str = ""):
    """Weighted traffic per phase (bars) and cumulative hops (lines), one colour per result.

    Parameters
    ----------
    results : sequence of MissionResult
        Results of one mission (different policies or methods).
    path : str or Path, optional
        Write the figure there (PNG by extension).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not results:
        raise ValueError("plot_policies needs at least one result")
    mission = results[0].mission
    names = [p.name for p in mission.phases]
    fig = Figure(figsize=(max(6.0, 1.6 * len(names) + 3), 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax_t, ax_e = fig.subplots(1, 2)
    x = np.arange(len(names))
    width = 0.8 / len(results)
    for j, r in enumerate(results):
        label = f"{r.policy} ({r.method})"
        weighted = [p.weighted for p in r.phases] + [np.nan] * (len(names) - len(r.phases))
        ax_t.bar(x - 0.4 + width * (j + 0.5), weighted, width, label=label)
        hops = np.cumsum([0] + [p.hops for p in r.phases])
        ax_e.plot(np.arange(len(hops)), hops, marker="o", label=label)
    ax_t.set_xticks(x, names)
    ax_t.set_ylabel("duration x aggregate traffic")
    ax_t.set_title("traffic per phase")
    ax_e.set_xticks(np.arange(len(names) + 1), ["start"] + names)
    ax_e.set_ylabel("team hops so far")
    ax_e.set_title("energy spent (cumulative)")
    ax_e.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path, dpi=100)  # atomically: a temporary file, then a rename
    return fig


def animate_mission(result: MissionResult, path: str | Path, *, fps: float = 1.0, dpi: int = 80) -> Path:
    """One GIF with every phase's hop schedule in order (``Gi``, the rounds of phase 1, then phase 2, ...).

    Each phase's frames are made by :func:`milp_topo.plan.draw.animate_plan` from
    the phase's checked :class:`~milp_topo.plan.Plan`, then joined (padded to one
    size) with Pillow.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    from PIL import Image, ImageDraw, ImageSequence

    from ..plan.draw import animate_plan

    frames: list[Image.Image] = []
    with tempfile.TemporaryDirectory() as tmp:
        for t, phase in enumerate(result.phases):
            gif = Path(tmp) / f"phase{t}.gif"
            animate_plan(phase.plan, gif, fps=fps, dpi=dpi)
            with Image.open(gif) as im:
                for frame in ImageSequence.Iterator(im):
                    rgb = frame.convert("RGB")
                    ImageDraw.Draw(rgb).text((6, 4), f"phase {t + 1}: {phase.name}", fill=(0, 0, 0))
                    frames.append(rgb)
    width = max(f.width for f in frames)
    height = max(f.height for f in frames)
    padded = []
    for f in frames:
        canvas = Image.new("RGB", (width, height), (255, 255, 255))
        canvas.paste(f, ((width - f.width) // 2, (height - f.height) // 2))
        padded.append(canvas)
    path = Path(path)
    with atomic_path(path) as tmp:  # a temporary .gif beside it, then a rename
        padded[0].save(tmp, format="GIF", save_all=True, append_images=padded[1:], duration=int(1000 / fps), loop=0)
    return path
