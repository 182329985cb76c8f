"""Exact solution by dynamic programming over the sets of movable robots (few movable robots, any degree limits)."""

from .dp import MAX_MOVABLE, SubsetResult, applies, solve_by_subsets

__all__ = ["MAX_MOVABLE", "SubsetResult", "applies", "solve_by_subsets"]
