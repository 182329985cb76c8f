"""The paper's own algorithms (Navaravong et al., Algorithms 2-5), the baselines it reports."""

from .algorithms import (
    BranchAndBoundResult,
    GreedyResult,
    MovingSets,
    check_flow,
    greedy_tree,
    paper_branch_and_bound,
    reposition_passive,
    select_moving_nodes,
)

__all__ = [
    "BranchAndBoundResult",
    "GreedyResult",
    "MovingSets",
    "check_flow",
    "greedy_tree",
    "paper_branch_and_bound",
    "reposition_passive",
    "select_moving_nodes",
]
