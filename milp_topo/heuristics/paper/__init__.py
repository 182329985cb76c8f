"""The paper's own algorithms (Navaravong et al., Algorithms 2-5), the baselines it reports.

One module per idea: :mod:`.selection` (``CheckFlow``, Algorithm 2),
:mod:`.greedy` (Algorithm 5), :mod:`.branch_and_bound` (Algorithm 3 with both
bounds), :mod:`.passive` (Algorithm 4), :mod:`.working` (the searches' working
tree) and :mod:`.method` (methods ``greedy`` and ``paper-bnb``).

Both searches only build trees that keep ``G'`` and put ``A_M`` (then ``P_M``)
below it, a smaller space than the problem of ``PROBLEM.md`` section 4, so neither
claims optimality.  During the searches a node's anchor is its nearest ``G'``
ancestor (``PROBLEM.md`` section 7); every final tree is re-evaluated by the one
evaluator, which can only lower movements.

References
----------
.. [1] Navaravong et al., Algorithms 2-5, eq. 5 (movement), eq. 7 (passive
   repositioning), eq. 8 (greedy step), eqs. 9-10 (complexity).
.. [2] ``PROBLEM.md`` section 7; ``models/paper_algorithms.md``.
"""

from .branch_and_bound import BOUNDS, BranchAndBoundResult, paper_branch_and_bound
from .greedy import GreedyResult, greedy_tree
from .passive import reposition_passive
from .selection import MovingSets, check_flow, select_moving_nodes

__all__ = [
    "BOUNDS",
    "BranchAndBoundResult",
    "GreedyResult",
    "MovingSets",
    "check_flow",
    "greedy_tree",
    "paper_branch_and_bound",
    "reposition_passive",
    "select_moving_nodes",
]
