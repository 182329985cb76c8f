"""The greedy's candidate sums in a compact layout: unplaced rows by tree-member columns.

Algorithm 5 (:func:`~milp_topo.heuristics.paper.greedy.greedy_tree`) keeps, for
every unplaced ``A_M`` node ``u`` and every node ``v`` of the working tree,
``C[u, v] = sum_{w in tree} S(u, w) d(v, w)`` and ``s[u] = sum_{w in tree} S(u, w)``;
the step's candidates cost ``C[u, v] + s[u]``.  The first version kept ``C`` as an
``n x n`` matrix by node id and gathered the ``|unplaced| x |tree|`` block with
``np.ix_`` every step, gathered the movements from ``gi_distances`` again, masked,
then scattered the rank-1 update back: about 25 ms a step at n = 2000 (1106 steps,
25 s of the default command; ``benchmarks/results/bench_scale.md``).

Here the block itself is the storage: row ``i`` is the unplaced node ``rows[i]``
(a placed node's row is replaced by the last row), column ``j`` the ``j``-th node to
join the tree (``tree.members[j]``: members only grow, at the end).  A step reads a
contiguous block, and the update is a rank-1 product added in row chunks that stay
in cache.

**The same numbers as the first version.**  Every entry goes through the same
floating-point operations in the same order (the start product in the same row
blocks, ``C[r, u] = C[r, v] + s[r]`` for a new member ``u`` below ``v``, then
``C[r, w] += S[r, u] * d(u, w)`` for the older members), only stored elsewhere.
Two shortcuts give the same answers, exactly:

- A pair beyond the node's budget holds ``inf`` instead of its sum.  Its movement
  ``m(r, w)`` never changes, so the pair is marked once, when its column is made
  (``O(k)`` for a new member); a new member ``u`` below ``v`` has
  ``m(r, u) = m(r, v) + 1``, so a pair within the budget is only ever copied from
  a pair within it, and every pair within the budget holds exactly its sum.  (The
  first version gathered the movements and masked per step.)
- The least candidate cost is found row by row: ``min_j fl(C[i, j] + s_i) =
  fl(min_j C[i, j] + s_i)`` because rounding is monotone, so the full sum
  ``C + s`` is formed only for the rows that reach the tie threshold.

Tested against the reference greedy kept unchanged in ``tests/test_greedy_trace.py``
(tree, cost to the bit, attachments, work counts).
"""

from __future__ import annotations

import numpy as np

from ...core.contract.result import Deadline
from ...core.instance.instance import Instance
from .working import WorkingTree

__all__ = ["CandidateSums", "START_BLOCK_ENTRIES"]

#: Multiply-adds of the start product between deadline checks (as the first version's blocks:
#: the same row blocks give the same floating-point sums).
START_BLOCK_ENTRIES = 1 << 30

_CHUNK_ENTRIES = 1 << 16  # the rank-1 update is added in row chunks of about this many entries (512 kB)


class CandidateSums:
    """``C`` (rows: unplaced nodes, columns: tree members in joining order) and ``s``.

    Parameters
    ----------
    C : numpy.ndarray
        A buffer of at least ``len(rows)`` rows and ``len(members) + len(rows)``
        columns whose top-left block holds the sums (``inf`` beyond the budget).
    s : numpy.ndarray
        ``s[u]`` for every node (length ``n``).
    rows : numpy.ndarray
        The unplaced node of each row.
    moves : numpy.ndarray, optional
        The ``G'``-anchored movements, same layout as ``C``; kept only when a
        caller needs them (the limits' masks, the trace's histogram).
    """

    def __init__(self, C: np.ndarray, s: np.ndarray, rows: np.ndarray, m: int, moves: np.ndarray | None = None):
        self.C = C
        self.s = s
        self.rows = np.array(rows, dtype=np.int64)
        self.k = len(self.rows)
        self.m = int(m)
        self.moves = moves
        n = len(s)
        self.pos = np.full(n, -1, dtype=np.int64)  # node -> its row
        self.pos[self.rows] = np.arange(self.k)
        finite = np.isfinite(C[: self.k, : self.m])
        self.row_ok = finite.sum(axis=1).astype(np.int64)  # pairs within the budget, per row
        self.pairs_ok = int(self.row_ok.sum())
        self._tmp = np.empty(max(_CHUNK_ENTRIES, self.m + self.k))

    # -- building ------------------------------------------------------------------------------

    @classmethod
    def start(
        cls, instance: Instance, tree: WorkingTree, unplaced: list[int], deadline: Deadline, *, moves: bool
    ) -> tuple[CandidateSums, bool]:
        """The sums for ``G'`` alone (the tree before any step); and whether the deadline cut the product.

        The product ``S[unplaced, members] @ d`` is taken in the first version's row
        blocks (:data:`START_BLOCK_ENTRIES`), so every entry is the same float.
        """
        S = instance.sym_flows
        members = np.asarray(tree.members)
        rows = np.asarray(unplaced, dtype=np.int64)
        k, m0 = len(rows), len(members)
        C = np.empty((k, m0 + k))
        timed_out = False
        if k:
            dist_g = tree.dist[np.ix_(members, members)].astype(float)
            block = max(1, START_BLOCK_ENTRIES // max(m0**2, 1))
            for start in range(0, k, block):
                if deadline.expired():
                    timed_out = True
                    break
                sel = rows[start : start + block]
                C[start : start + len(sel), :m0] = S[np.ix_(sel, members)] @ dist_g
        s = S[:, members].sum(axis=1)
        if timed_out:
            return cls(C[:0], s, rows[:0], m0), True
        move = cls.movements(instance, tree, rows, members)
        C[:, :m0][move > instance.budget_caps()[rows, None]] = np.inf
        kept = None
        if moves:
            kept = np.empty((k, m0 + k), dtype=np.int64)
            kept[:, :m0] = move
        return cls(C, s, rows, m0, kept), False

    @classmethod
    def from_block(
        cls, instance: Instance, tree: WorkingTree, rows: np.ndarray, block: np.ndarray, s: np.ndarray, *, moves: bool
    ) -> CandidateSums:
        """Sums rebuilt from a saved :meth:`block` (rows ``rows``, columns ``tree.members``)."""
        k, m = block.shape
        C = np.empty((k, m + k))
        C[:, :m] = block
        kept = None
        if moves:
            kept = np.empty((k, m + k), dtype=np.int64)
            kept[:, :m] = cls.movements(instance, tree, np.asarray(rows), np.asarray(tree.members))
        return cls(C, s.copy(), rows, m, kept)

    @staticmethod
    def movements(instance: Instance, tree: WorkingTree, xs: np.ndarray, members: np.ndarray) -> np.ndarray:
        """Eq. 5 for each ``xs[i]`` below each member, anchor = nearest ``G'`` ancestor."""
        a = tree.gprime_anchor[members]
        return instance.gi_distances[np.ix_(xs, a)] + (tree.depth[members] - tree.depth[a] - 1)[None, :]

    def block(self) -> np.ndarray:
        """The sums read by the next step (a view: rows ``rows``, columns the members)."""
        return self.C[: self.k, : self.m]

    def move_block(self) -> np.ndarray:
        """The movements of :meth:`block`'s pairs (only when kept)."""
        assert self.moves is not None
        return self.moves[: self.k, : self.m]

    # -- a step --------------------------------------------------------------------------------

    def least(self, ok: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """Per row the least candidate cost ``fl(min_j C[i, j] + s_i)`` over the allowed pairs, and its minimum.

        ``ok`` (optional) further restricts the pairs within the budget.
        """
        blk = self.block()
        masked = blk if ok is None else np.where(ok, blk, np.inf)
        if self.m == 0 or self.k == 0:
            return np.full(self.k, np.inf), np.inf
        row_min = masked.min(axis=1) + self.s[self.rows]
        return row_min, float(row_min.min())

    def ties(
        self, row_min: np.ndarray, threshold: float, ok: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The rows that reach ``threshold`` and, for them, which pairs do (``C + s <= threshold``)."""
        cand = np.flatnonzero(row_min <= threshold)
        delta = self.C[cand, : self.m] + self.s[self.rows[cand], None]
        tied = delta <= threshold
        if ok is not None:
            tied &= ok[cand]
        return cand, tied

    def value(self, i: int, j: int) -> float:
        """The candidate cost of row ``i`` below column ``j``: ``C[i, j] + s_i``."""
        return float(self.C[i, j] + self.s[self.rows[i]])

    def attach(self, instance: Instance, u: int, j_v: int, dist_u: np.ndarray, anchor: int, offset: int) -> None:
        """``u`` (unplaced) joins the tree below the member of column ``j_v``: the first version's update.

        ``dist_u``: ``u``'s tree distances to the members before it joined, in column order;
        ``anchor`` and ``offset``: its nearest ``G'`` ancestor and ``depth(u) - depth(anchor) - 1``
        (a node below ``u`` moves ``d_Gi(x, anchor) + offset``).
        """
        S = instance.sym_flows
        i = int(self.pos[u])
        last = self.k - 1
        m = self.m
        self.pairs_ok -= int(self.row_ok[i])
        if i != last:  # the last row takes the placed node's place
            w = int(self.rows[last])
            self.C[i, :m] = self.C[last, :m]
            if self.moves is not None:
                self.moves[i, :m] = self.moves[last, :m]
            self.rows[i] = w
            self.row_ok[i] = self.row_ok[last]
            self.pos[w] = i
        self.pos[u] = -1
        self.k = k = last
        self.rows = self.rows[:k]
        self.row_ok = self.row_ok[:k]
        if k:
            R = self.rows
            # The new column: d(u, w) = d(v, w) + 1 for w already in the tree.
            self.C[:k, m] = self.C[:k, j_v] + self.s[R]
            move = instance.gi_distances[R, anchor] + offset
            new_ok = move <= instance.budget_caps()[R]
            self.C[:k, m][~new_ok] = np.inf
            self.row_ok += new_ok
            self.pairs_ok += int(new_ok.sum())
            if self.moves is not None:
                self.moves[:k, m] = move
            # The older columns gain u's term: S[r, u] * d(w, u), in chunks of rows.
            a = S[R, u]
            b = np.asarray(dist_u, dtype=float)
            step = max(1, _CHUNK_ENTRIES // max(m, 1))
            for r0 in range(0, k, step):
                r1 = min(k, r0 + step)
                tmp = self._tmp[: (r1 - r0) * m].reshape(r1 - r0, m)
                np.multiply.outer(a[r0:r1], b, out=tmp)
                chunk = self.C[r0:r1, :m]
                np.add(chunk, tmp, out=chunk)
        self.m = m + 1
        self.s += S[:, u]
