"""The branch-and-bound's own Gomory-Hu tree, by python-igraph: its shortcut and its floor.

The bnb certifies the MILP (``milp-topo certify``), so it shares no bound with it:
the MILP's path takes its Gomory-Hu tree, cut row and bounds from
:mod:`milp_topo.core.bounds.gomory_hu` (Gusfield's algorithm on OR-Tools' or scipy's
max-flow), while this module asks :meth:`igraph.Graph.gomory_hu_tree`, a separate,
well-kept implementation in C (push-relabel max-flows).  It replaced networkx's
pure-Python tree, which the search dropped above 60 nodes: igraph's takes about
0.03 s at ``n = 50``, 0.6 s at ``n = 100`` and 1-6 s at ``n = 200`` on dense flows
(it cannot be stopped midway), so the search asks for it up to ``n = 100`` and
above that takes its floor from its stay-state bound (``models/bnb.md`` section 3b).

References
----------
.. [1] R. E. Gomory, T. C. Hu, "Multi-terminal network flows", J. SIAM 9 (1961);
   T. C. Hu, "Optimum communication spanning trees", SIAM J. Comput. 3 (1974);
   D. Gusfield, "Very simple methods for all pairs network flow analysis",
   SIAM J. Comput. 19 (1990).
"""

from __future__ import annotations

import numpy as np

from ...core.contract.result import Deadline
from ._igraph import igraph
from .flows import FLOW_RTOL

__all__ = ["gomory_hu_edges"]


def gomory_hu_edges(sym: np.ndarray, deadline: Deadline) -> tuple[list[tuple[int, int]] | None, float]:
    """The Gomory-Hu tree of the symmetric requirements ``sym`` and its value (the unconstrained optimum).

    The value is the sum of the tree's cut weights, which for a cut tree is its
    aggregate traffic (Hu, 1974); igraph computes in floating point, so it is
    lowered by ``FLOW_RTOL`` (relative) to stay a lower bound, and the tree is
    only an optimum where its own cost meets that value (the caller checks).
    ``(None, 0.0)`` when the deadline has passed (a floor of 0 is always valid).

    Examples
    --------
    >>> S = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 2.0], [0.0, 2.0, 0.0]])
    >>> edges, value = gomory_hu_edges(S, Deadline.never())
    >>> sorted(tuple(sorted(e)) for e in edges), round(value, 12)
    ([(0, 1), (1, 2)], 3.0)
    """
    n = len(sym)
    if deadline.expired():
        return None, 0.0
    if n < 2:
        return [], 0.0
    iu, ju = np.nonzero(np.triu(sym, 1) > 0)
    # Requirements of zero may split the graph; igraph's tree then joins the parts by cuts of 0.
    graph = igraph.Graph(n=n, edges=np.column_stack([iu, ju]), directed=False)
    tree = graph.gomory_hu_tree(capacity=sym[iu, ju].tolist())
    edges = [(int(a), int(b)) for a, b in tree.get_edgelist()]
    return edges, float(sum(tree.es["flow"])) * (1.0 - FLOW_RTOL)
