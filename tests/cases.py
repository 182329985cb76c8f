"""The small seeded instances the enumeration tests share: the paper's set-up, or sparse random flows with ties."""

from __future__ import annotations

from milp_topo.core.instance.instance import Instance
from milp_topo.generators.paper_instances import paper_instance, random_instance


def make_case(
    gen: str, n: int, h: int | None, seed: int, *, density: float = 0.35, unlimited_share: float = 0.15
) -> Instance:
    """``paper``: :func:`paper_instance`; ``sparse``: a random instance of the given flow density,
    integer rates (many ties) and a share of unlimited budgets."""
    if gen == "paper":
        return paper_instance(n, seed, h)
    return random_instance(n, seed, hmax=h, density=density, integer_rates=True, unlimited_share=unlimited_share)
