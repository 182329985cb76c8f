"""Matheuristics: heuristics that call the exact MILP on restricted sub-problems.

- :mod:`.lns`: :func:`~.lns.solve_lns`, method ``lns`` (large-neighbourhood search);
- :mod:`.neighbourhoods`: which nodes a round frees, and how many.

Imports only :mod:`milp_topo.core`, :mod:`milp_topo.heuristics` and
:mod:`milp_topo.exact.milp`.
"""
