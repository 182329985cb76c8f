"""python-igraph for the bnb's cuts, imported without its drawing back end's matplotlib.

``import igraph`` imports ``matplotlib.pyplot`` (igraph's drawing shapes look for it at
import time): 1.3 of its 1.4 s (``python -X importtime -c "import igraph"``), which was
most of the bnb's whole command at ``n = 50`` where its search takes 0.2 s.  The bnb only
computes flows and Gomory-Hu trees, so igraph is imported here with ``matplotlib`` marked
absent (``sys.modules["matplotlib"] = None`` makes ``import matplotlib`` raise
``ImportError``, which igraph answers with a stand-in module) and the mark removed at once:
0.14 s.  Matplotlib itself stays importable and works; only igraph's *own* plotting with
matplotlib is unavailable in a process that imported igraph first through the bnb (the
package never plots with igraph).  When matplotlib or igraph is already imported, this is
a plain ``import igraph``.
"""

from __future__ import annotations

import sys

__all__ = ["igraph"]


def _load():
    """``igraph``, without importing matplotlib when neither is imported yet."""
    if "igraph" in sys.modules or "matplotlib" in sys.modules:
        import igraph

        return igraph
    sys.modules["matplotlib"] = None  # type: ignore[assignment]
    try:
        import igraph
    finally:
        if "matplotlib" in sys.modules and sys.modules["matplotlib"] is None:
            del sys.modules["matplotlib"]
    return igraph


igraph = _load()
