"""The small seeded instances the enumeration tests share: the paper's set-up, or sparse random flows with ties."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from milp_topo.core.instance.instance import Instance
from milp_topo.core.tree.evaluate import Evaluation, evaluate
from milp_topo.core.tree.parent_array import prufer_to_edges, root_tree
from milp_topo.core.tree.state import TreeState
from milp_topo.generators.paper_instances import paper_instance, random_instance


def make_case(
    gen: str, n: int, h: int | None, seed: int, *, density: float = 0.35, unlimited_share: float = 0.15
) -> Instance:
    """``paper``: :func:`paper_instance`; ``sparse``: a random instance of the given flow density,
    integer rates (many ties) and a share of unlimited budgets."""
    if gen == "paper":
        return paper_instance(n, seed, h)
    return random_instance(n, seed, hmax=h, density=density, integer_rates=True, unlimited_share=unlimited_share)


def random_tree(rng: np.random.Generator, n: int, root: int) -> np.ndarray:
    """A random tree rooted at ``root``: each node below a random earlier one of a random order."""
    order = [root, *rng.permutation([v for v in range(n) if v != root]).tolist()]
    parent = np.full(n, -1, dtype=np.int64)
    for i, v in enumerate(order[1:], start=1):
        parent[v] = order[int(rng.integers(i))]
    return parent


def random_feasible_tree(inst: Instance, root: int, rng: np.random.Generator, moves: int) -> np.ndarray:
    """``Gi`` changed by up to ``moves`` random feasible subtree moves."""
    state = TreeState(inst, inst.initial_parent(root))
    for _ in range(moves):
        v, u = (int(x) for x in rng.integers(inst.n, size=2))
        if v == root or state.z[v, u] or not state.feasible_after_move(v, u):
            continue
        tree = state.parent.copy()
        tree[v] = u
        state = TreeState(inst, tree)
    return state.parent


def feasible_trees(inst: Instance, root: int) -> Iterator[Evaluation]:
    """The evaluation of every feasible tree rooted at ``root`` (all Pruefer sequences: small ``n`` only)."""
    n = inst.n
    for seq in itertools.product(range(n), repeat=n - 2):
        ev = evaluate(inst, root_tree(n, prufer_to_edges(list(seq), n), root))
        if ev.feasible:
            yield ev
