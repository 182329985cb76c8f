"""Exact solution by dynamic programming over the sets of movable robots (few open ones, any degree limits).

:mod:`.scope` says where it applies and estimates its time without loading numba;
:mod:`.layout` counts each table's open robots (its frontier); :mod:`.dp` is the DP itself
(``solve_by_subsets``, the method ``subsets``), :mod:`.kernels` its compiled loops.
"""

from .scope import MAX_OPEN, applies, estimated_seconds

__all__ = ["MAX_OPEN", "applies", "estimated_seconds"]
