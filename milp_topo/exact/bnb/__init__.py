"""The native branch-and-bound that certifies the MILP (independent of it by design).

Modules, one idea each: :mod:`.problem` (the instance facts and the search's own
eq. 5 and cost), :mod:`.staysets` (the non-moving sets), :mod:`.staybound` (the
edge-form bound over partly decided stay sets), :mod:`.staytree` (branching on the
stay decisions), :mod:`.placement` (the depth-first placement below one stay set,
and its bounds), :mod:`.counting` (the counting bound of degree limits),
:mod:`.state` (the search's incumbent, counters and stack), :mod:`.cuttree` (its
own Gomory-Hu tree, igraph), :mod:`.flows` (its least cuts: two-hop flows, then
igraph's max-flow), :mod:`.descent` and :mod:`.polish` (the incumbent
heuristics), :mod:`.store` (the memory allowance), :mod:`.search` (the driver)
and :mod:`.method` (the method contract).
"""

from .search import BnbResult, branch_and_bound
from .staysets import forced_stay, stay_sets

__all__ = ["BnbResult", "branch_and_bound", "forced_stay", "stay_sets"]
