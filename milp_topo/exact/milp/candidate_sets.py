"""What every formulation reads off the reductions before it writes a row: one object, not two copies.

Both builders (:mod:`.anchor`, :mod:`.ancestor`) start from the same names: the
root, ``Gi``'s parent array and ancestor matrix, the symmetric requirement, the
movable nodes and the candidate anchors, level caps and parents of
:class:`~.presolve.Reductions`, and each movable node's deepest level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.instance.instance import Instance
from ...core.tree.parent_array import ancestor_matrix
from .presolve import Reductions

__all__ = ["ModelSets"]


@dataclass(frozen=True, eq=False)
class ModelSets:
    """The candidate sets of one model, named as in ``models/milp_formulations.md``.

    Attributes
    ----------
    n, root : int
    pi : numpy.ndarray
        ``Gi``'s parent array rooted at ``root``.
    zi : numpy.ndarray of bool
        ``zi[a, x]``: ``a`` is a ``Gi`` ancestor-or-self of ``x``.
    S : numpy.ndarray
        The symmetric requirement ``f + f^T`` of the instance the model is built on.
    movable : list of int
        The nodes some feasible tree may move (:attr:`Reductions.movable`).
    is_mov : numpy.ndarray of bool
        ``is_mov[v]``: ``v`` is movable (not forced to stay).
    anchors, cap, parents : dict
        As in :class:`~.presolve.Reductions` (``A(v)``, ``L(v, w)``, ``P(v)``).
    lmax : dict
        ``max_w L(v, w)``: the deepest ``v`` may sit below any anchor.
    """

    n: int
    root: int
    pi: np.ndarray
    zi: np.ndarray
    S: np.ndarray
    movable: list[int]
    is_mov: np.ndarray
    anchors: dict[int, list[int]]
    cap: dict[tuple[int, int], int]
    parents: list[list[int]]
    lmax: dict[int, int]

    @classmethod
    def of(cls, instance: Instance, red: Reductions) -> ModelSets:
        """The sets of ``red`` for a model of ``instance`` (its flows: the user's or the normalised ones)."""
        movable = red.movable
        return cls(
            n=instance.n,
            root=red.root,
            pi=red.initial_parent,
            zi=ancestor_matrix(red.initial_parent),
            S=instance.sym_flows,
            movable=movable,
            is_mov=~red.forced,
            anchors=red.anchors,
            cap=red.level_cap,
            parents=red.parents,
            lmax={v: max(red.level_cap[v, w] for w in red.anchors[v]) for v in movable},
        )
