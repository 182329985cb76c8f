"""The core every layer builds on, in four parts.

- :mod:`milp_topo.core.instance`: the frozen instance, its files and its rules;
- :mod:`milp_topo.core.tree`: parent arrays, the cost, the tree state and the one evaluator;
- :mod:`milp_topo.core.bounds`: the valid lower bounds and the table that orders them;
- :mod:`milp_topo.core.contract`: what a method returns, the status rule and the checked solution.

It imports numpy, networkx, scipy and OR-Tools' max-flow (python-igraph too, only
when the max-flow back ends are listed or that one is asked for), never Pyomo or
HiGHS.  pandas and matplotlib are imported only inside the functions that need them
(a :class:`~milp_topo.core.contract.solution.Solution`'s ``moves_frame`` and
``nodes_frame``; the pictures of the readable forms, through :mod:`milp_topo.present`),
so importing the core loads neither.  Of the package it imports only
:mod:`milp_topo.errors`, and :mod:`milp_topo.present` lazily for the readable forms.
"""
