"""The branch-and-bound's own Gomory-Hu tree, by networkx: its shortcut and its floor.

The bnb certifies the MILP (``milp-topo certify``), so it shares no bound with it:
the MILP's path takes its Gomory-Hu tree, cut row and bounds from
:mod:`milp_topo.core.bounds.gomory_hu` (Gusfield's algorithm on OR-Tools' or scipy's
max-flow), while this module asks :func:`networkx.gomory_hu_tree`, a separate,
well-kept implementation (preflow-push max-flows in pure Python).  That is slow
past a few dozen dense nodes, where the search itself is out of reach anyway, so
above :data:`MAX_NODES` the bnb goes on without it (no shortcut, floor 0).

References
----------
.. [1] R. E. Gomory, T. C. Hu, "Multi-terminal network flows", J. SIAM 9 (1961);
   T. C. Hu, "Optimum communication spanning trees", SIAM J. Comput. 3 (1974).
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from ...core.contract.result import Deadline

__all__ = ["MAX_NODES", "gomory_hu_edges"]

MAX_NODES = 60  #: above this the pure-Python cut tree costs more than the search it would help


def gomory_hu_edges(sym: np.ndarray, deadline: Deadline) -> tuple[list[tuple[int, int]] | None, float]:
    """The Gomory-Hu tree of the symmetric requirements ``sym`` and its value (the unconstrained optimum).

    ``(None, 0.0)`` when there are more than :data:`MAX_NODES` nodes or the deadline
    has passed (a floor of 0 is always valid).  The value is the sum of the tree's
    cut weights, which for a cut tree is its aggregate traffic (Hu, 1974).

    Examples
    --------
    >>> S = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 2.0], [0.0, 2.0, 0.0]])
    >>> edges, value = gomory_hu_edges(S, Deadline.never())
    >>> sorted(tuple(sorted(e)) for e in edges), value
    ([(0, 1), (1, 2)], 3.0)
    """
    n = len(sym)
    if n > MAX_NODES or deadline.expired():
        return None, 0.0
    if n < 2:
        return [], 0.0
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    iu, ju = np.nonzero(np.triu(sym, 1) > 0)
    graph.add_weighted_edges_from(((int(i), int(j), float(sym[i, j])) for i, j in zip(iu, ju, strict=True)), "capacity")
    if not nx.is_connected(graph):
        # Requirements of zero split the graph: join the parts by zero-capacity links (a cut of 0).
        parts = [min(c) for c in nx.connected_components(graph)]
        graph.add_edges_from((parts[0], p, {"capacity": 0.0}) for p in parts[1:])
    tree = nx.gomory_hu_tree(graph, capacity="capacity")
    edges = [(int(a), int(b)) for a, b in tree.edges()]
    return edges, float(sum(w for _, _, w in tree.edges(data="weight")))
