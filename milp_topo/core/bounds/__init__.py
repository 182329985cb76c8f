"""Valid lower bounds on the rooted constrained optimum, and the one table that orders them.

- :mod:`~milp_topo.core.bounds.cascade`: the table :data:`~milp_topo.core.bounds.cascade.BOUNDS` and
  :func:`~milp_topo.core.bounds.cascade.reported_bound`, which walks it;
- :mod:`~milp_topo.core.bounds.distance`: the ``O(n^2)`` maximum-spanning-tree and distance bounds;
- :mod:`~milp_topo.core.bounds.nonmoving`: the nodes every feasible tree keeps in place;
- :mod:`~milp_topo.core.bounds.root_dominance`: the roots whose problem another root's contains (``root="best"``);
- :mod:`~milp_topo.core.bounds.budget_aware`: forced-stay edges and their cuts;
- :mod:`~milp_topo.core.bounds.split`: the distance bound on far pairs plus the budget-aware bound;
- :mod:`~milp_topo.core.bounds.placement_split`: heavy pairs placed together, with Lagrangian multipliers;
  :mod:`~milp_topo.core.bounds.placement_table` (its per-placement bounds) and
  :mod:`~milp_topo.core.bounds.placement_memo` (what it keeps);
- :mod:`~milp_topo.core.bounds.gomory_hu`: the unconstrained optimum (eq. 3), a Gomory-Hu cut tree;
- :mod:`~milp_topo.core.bounds.min_cut`: certified least cuts on a C max-flow.

Every bound is proved in its module and in ``models/bounds.md``.
"""
