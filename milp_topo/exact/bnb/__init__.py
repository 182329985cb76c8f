"""The native branch-and-bound that certifies the MILP (independent of it by design)."""

from .search import BnbResult, branch_and_bound, forced_stay, stay_sets

__all__ = ["BnbResult", "branch_and_bound", "forced_stay", "stay_sets"]
