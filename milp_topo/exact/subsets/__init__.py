"""Exact solution by dynamic programming over the sets of movable robots (few movable robots, any degree limits).

:mod:`.scope` says where it applies and estimates its time without loading numba;
:mod:`.dp` is the DP itself (``solve_by_subsets``, the method ``subsets``), :mod:`.kernels`
its compiled loops.
"""

from .scope import MAX_MOVABLE, applies, estimated_seconds

__all__ = ["MAX_MOVABLE", "applies", "estimated_seconds"]
