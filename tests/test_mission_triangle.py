"""The triangle inequality on movement (issue 27 item 1, proven in models/mission.md).

For trees ``A, B, C`` rooted at one root and every robot ``v``:
``m(A -> C)(v) <= m(A -> B)(v) + m(B -> C)(v)`` (eq. 5, each move with the labels
of its earlier tree).  The mission's lower bound and the joint MILP rest on it.
Checked exhaustively at n = 4 and 5 (n = 6, 2.2 billion triples, is ``slow``), and
on near-by trees (a few subtree moves apart, where movements are not trivial) at
n = 8-40 with the one evaluator.
"""

from __future__ import annotations

import numpy as np
import pytest

import milp_topo as mt
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.mission import mission_from_dict
from milp_topo.mission.exact import TreeTable


def _table(n: int) -> TreeTable:
    doc = {"nodes": list(range(n)), "edges": [[k - 1, k] for k in range(1, n)], "root": 0}
    doc["phases"] = [{"flows": [{"source": 0, "target": n - 1, "rate": 1.0}]}]
    return TreeTable(mission_from_dict(doc))


def _all_movements(table: TreeTable) -> np.ndarray:
    """``M[a, c, v]``: ``m(v)`` from tree ``a`` to tree ``c``."""
    return np.stack([table.movement(a) for a in range(len(table))]).astype(np.int16)


def _violations(M: np.ndarray) -> tuple[int, int]:
    """Triples (a, b, c) and robots where ``M[a, c] > M[a, b] + M[b, c]``; and the triples where the
    inequality is tight with both legs moving the robot (so the check is not vacuous)."""
    bad = tight = 0
    for b in range(M.shape[0]):
        via = M[:, b, None, :] + M[b][None, :, :]  # (a, c, v)
        bad += int(np.count_nonzero(M > via))
        tight += int(np.count_nonzero((M == via) & (M[:, b, None, :] > 0) & (M[b][None, :, :] > 0)))
    return bad, tight


@pytest.mark.parametrize("n", [4, 5])
def test_triangle_inequality_on_every_triple(n):
    table = _table(n)
    assert len(table) == n ** (n - 2)
    bad, tight = _violations(_all_movements(table))
    assert bad == 0
    assert tight > 0  # robots that move on both legs and whose direct move costs the sum


@pytest.mark.slow
def test_triangle_inequality_on_every_triple_at_six_robots():
    bad, tight = _violations(_all_movements(_table(6)))  # 1296^3 triples
    assert bad == 0 and tight > 0


def test_the_checker_finds_a_broken_movement():
    """The check can fail: movements to the *farthest* non-moving ancestor break it."""
    table = _table(5)
    M = _all_movements(table)
    broken = M.copy()
    rng = np.random.default_rng(0)
    a, c = rng.integers(0, len(table), 2)
    broken[a, c] += 3  # one direct move made dearer than any detour
    assert _violations(broken)[0] > 0


def _near(parent: np.ndarray, moves: int, rng: np.random.Generator) -> np.ndarray:
    """``parent`` with ``moves`` random subtree moves (a node and its subtree hung under another node)."""
    p = parent.copy()
    n = len(p)
    for _ in range(moves):
        v = int(rng.integers(1, n))
        inside = {v}
        changed = True
        while changed:  # v's subtree
            changed = False
            for u in range(n):
                if u not in inside and p[u] in inside:
                    inside.add(u)
                    changed = True
        outside = [u for u in range(n) if u not in inside]
        p[v] = int(rng.choice(outside))
    return p


def _movement(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    edges = [(int(a[v]), v) for v in range(n) if a[v] >= 0]
    inst = mt.Instance.create(list(range(n)), edges, flows={(0, 1): 1.0}, root=0)
    ev = evaluate(inst, b)
    return ev.movement


@pytest.mark.parametrize("n", [8, 15, 40])
def test_triangle_inequality_on_near_by_trees(n):
    rng = np.random.default_rng(n)
    moved = 0
    for _ in range(150 if n < 40 else 60):
        order = rng.permutation(np.arange(1, n)).tolist()
        a = np.full(n, -1, dtype=np.int64)
        placed = [0]
        for v in order:
            a[v] = int(rng.choice(placed))
            placed.append(v)
        b = _near(a, int(rng.integers(1, 4)), rng)
        c = _near(b, int(rng.integers(1, 4)), rng)
        ab, bc, ac = _movement(n, a, b), _movement(n, b, c), _movement(n, a, c)
        assert (ac <= ab + bc).all(), (a.tolist(), b.tolist(), c.tolist())
        moved += int(np.count_nonzero((ab > 0) & (bc > 0)))
    assert moved > 0
