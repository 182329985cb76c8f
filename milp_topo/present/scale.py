"""How large a tree picture may be, and how much text fits in it (issue 30 item 1).

A picture is sized from its tree (about an inch per leaf), which at n = 200 made
PNGs of 47 050 x 5 730 pixels that PIL refuses to open and drawings whose labels
lie on top of each other.  Here the size is capped and the text follows the room
left for it:

- :func:`fit` scales a figure down, keeping its aspect, until no side is over
  :data:`MAX_PIXELS` at its resolution (:data:`MAX_ANIMATION_PIXELS` for a GIF,
  whose frames are all kept in memory while it is written);
- :func:`detail_for` picks what each node shows from the horizontal room per
  leaf: its id and its prefix label, its id alone, or nothing but its disc, and
  :func:`node_points` the disc's size; :func:`detail_note` is the sentence the
  picture carries when text was left out;
- :func:`legend_columns` spreads a legend over as many rows as it needs to fit
  the figure's width (a one-row legend was cut at both edges of the GIF).

Only arithmetic on sizes: no matplotlib import.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = [
    "MAX_PIXELS",
    "MAX_ANIMATION_PIXELS",
    "LABEL_POINTS",
    "ID_POINTS",
    "fit",
    "detail_for",
    "node_points",
    "detail_note",
    "legend_columns",
]

#: No picture is wider or taller than this many pixels (PIL refuses images over about 89 Mpx).
MAX_PIXELS = 4000
#: The cap for an animated GIF's frames: watched on a screen, every frame held in memory while written.
MAX_ANIMATION_PIXELS = 1600
#: Points of width per leaf slot needed for a node's id and its prefix label (two lines of 8 pt text).
LABEL_POINTS = 30.0
#: Points of width per leaf slot needed for a node's id alone (6 pt text); below it, no text.
ID_POINTS = 14.0


def fit(width: float, height: float, dpi: float, *, limit: int = MAX_PIXELS) -> tuple[float, float, bool]:
    """``(width, height, shrunk)`` in inches: the figure scaled down to at most ``limit`` pixels a side at ``dpi``.

    Examples
    --------
    >>> fit(10.0, 4.0, 100)
    (10.0, 4.0, False)
    >>> w, h, shrunk = fit(470.5, 57.3, 100)
    >>> round(w * 100), round(h * 100), shrunk
    (4000, 487, True)
    """
    scale = min(1.0, limit / (width * dpi), limit / (height * dpi))
    return width * scale, height * scale, scale < 1.0


def detail_for(axis_width_inches: float, leaves: int) -> str:
    """What each node of a tree drawn ``axis_width_inches`` wide with ``leaves`` leaves shows.

    ``"labels"`` (its id over its prefix label), ``"ids"`` (its id) or ``"none"``
    (its disc, coloured), from the points of width per leaf slot
    (:data:`LABEL_POINTS`, :data:`ID_POINTS`).

    Examples
    --------
    >>> detail_for(9.0, 6), detail_for(18.0, 80), detail_for(18.0, 130)
    ('labels', 'ids', 'none')
    """
    slot = 72.0 * axis_width_inches / max(1, leaves + 1)
    if slot >= LABEL_POINTS:
        return "labels"
    return "ids" if slot >= ID_POINTS else "none"


def node_points(axis_width_inches: float, leaves: int) -> float:
    """A node's disc area (points squared, matplotlib's ``node_size``): 900 where it fits, less where it does not.

    Examples
    --------
    >>> node_points(9.0, 6), round(node_points(18.0, 130), 1)
    (900.0, 62.6)
    """
    slot = 72.0 * axis_width_inches / max(1, leaves + 1)
    return float(min(900.0, max(4.0, (0.8 * slot) ** 2)))


def detail_note(detail: str, n: int, width_px: int, height_px: int) -> str:
    """The sentence a picture carries when its nodes' text was left out (empty when nothing was).

    Examples
    --------
    >>> detail_note("ids", 200, 4000, 900)
    '200 nodes in 4000 x 900 px: prefix labels left out (the text output and --json list them)'
    >>> detail_note("labels", 6, 900, 400)
    ''
    """
    if detail == "labels":
        return ""
    what = "prefix labels" if detail == "ids" else "node ids and prefix labels"
    return f"{n} nodes in {width_px} x {height_px} px: {what} left out (the text output and --json list them)"


def legend_columns(labels: Sequence[str], width_inches: float, *, fontsize: float = 8.0) -> int:
    """The most legend entries per row that fit ``width_inches`` (at least 1).

    An entry is its handle (2 em), the gap to its text (0.8 em), its text (0.6 em a
    character, a generous average) and the gap to the next column (2 em), as
    matplotlib's legend lays them out by default.

    Examples
    --------
    >>> labels = ["non-moving", "moving", "hops in this round", "edge width: traffic carried (0.3)", "(0)"]
    >>> legend_columns(labels, 4.0), legend_columns(labels, 6.0), legend_columns(labels, 12.0)
    (1, 3, 5)
    """
    em = fontsize
    room = 72.0 * width_inches * 0.96
    entries = [(2.0 + 0.8 + 2.0) * em + 0.6 * em * len(text) for text in labels]
    for columns in range(len(entries), 0, -1):
        rows = [entries[i : i + columns] for i in range(0, len(entries), columns)]
        # a column is as wide as its widest entry
        widths = [max(row[c] for row in rows if c < len(row)) for c in range(columns)]
        if math.fsum(widths) <= room:
            return columns
    return 1
