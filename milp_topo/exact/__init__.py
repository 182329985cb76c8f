"""Exact methods: the MILP (:mod:`.milp`), its certifier (:mod:`.bnb`), brute force, and ``certify``.

The branch-and-bound and the brute force share nothing with the MILP code nor with
the tree-state helper of the heuristics, so that one modelling error cannot hide in
two methods (a test walks their imports).
"""
