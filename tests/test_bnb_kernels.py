"""The bnb's vectorised kernels give the values of the loops they replaced (issue 29: its hot loops in numpy).

``flows.least_cuts`` (every cut of a bound in one call) against ``flows.least_cut``
(one call a cut) and against the enumerated least cut; ``placement.through_ancestors``
(the minimisations over the live first placed ancestors only) against the full
``n^3`` arrays it replaced; and the bnb's optimum, with both in use, against
enumeration at small ``n`` (``tests/test_bnb.py`` holds the rest).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from milp_topo.core.contract.result import Deadline, TimeUp
from milp_topo.exact.bnb import flows
from milp_topo.exact.bnb.placement import through_ancestors

NEVER = Deadline.never()


def _random_sets(rng, n, k):
    """``k`` random disjoint pairs of node sets (``inside`` non-empty) as two ``k x n`` boolean arrays."""
    inside = np.zeros((k, n), dtype=bool)
    outside = np.zeros((k, n), dtype=bool)
    for i in range(k):
        perm = rng.permutation(n)
        a = int(rng.integers(1, n))
        b = int(rng.integers(0, n - a + 1))
        inside[i, perm[:a]] = True
        outside[i, perm[a : a + b]] = True
    return inside, outside


def _enumerated_cut(S, src, snk):
    n = len(S)
    free = np.flatnonzero(~src & ~snk)
    return min(
        S[x][:, ~x].sum()
        for bits in itertools.product([False, True], repeat=len(free))
        for x in [src | np.isin(np.arange(n), free[np.array(bits, dtype=bool)])]
    )


def test_least_cuts_equal_the_one_at_a_time_cuts_and_the_enumerated_cut():
    rng = np.random.default_rng(11)
    needed_flow = 0
    for _ in range(40):
        n = int(rng.integers(3, 10))
        S = rng.random((n, n)) * (rng.random((n, n)) < 0.6)
        S = S + S.T
        np.fill_diagonal(S, 0.0)
        inside, outside = _random_sets(rng, n, 6)
        before = flows.counts()["max_flows"]
        batch = flows.least_cuts(S, inside, outside, NEVER)
        needed_flow += flows.counts()["max_flows"] - before
        for i in range(len(inside)):
            one = flows.least_cut(S, inside[i], outside[i], NEVER)
            assert batch[i] == pytest.approx(one, rel=1e-12, abs=1e-12)
            least = _enumerated_cut(S, inside[i], outside[i])
            assert batch[i] == pytest.approx(least, rel=1e-12, abs=1e-12)
            assert batch[i] <= least * (1 + 1e-12) + 1e-300  # a flow: never above the cut
    assert needed_flow > 0  # some rows were not settled by the two-hop flow


def test_least_cuts_of_no_rows_and_an_expired_deadline():
    S = np.array([[0, 3, 1, 0], [3, 0, 1, 1], [1, 1, 0, 3], [0, 1, 3, 0]], dtype=float)
    assert flows.least_cuts(S, np.zeros((0, 4), bool), np.zeros((0, 4), bool), NEVER).shape == (0,)
    src = np.array([[True, False, False, False]])
    snk = np.array([[False, False, False, True]])
    assert flows.least_cuts(S, src, snk, NEVER)[0] == pytest.approx(3.0)  # two-hop 2 < trivial 4: a max flow
    with pytest.raises(TimeUp):
        flows.least_cuts(S, src, snk, Deadline.after(-1.0))


def _reference(D, J, placed, eye):
    """The full n^3 arrays that ``through_ancestors`` replaced (main before issue 29's kernels)."""
    Doff = np.where(eye, np.inf, D)
    via = (Doff[:, None, :] + J[None, :, :]).min(axis=2)
    K = (J[:, :, None] + D[None, :, :]).min(axis=1)
    far = (K[:, None, :] + J[None, :, :]).min(axis=2)
    return via, far


def test_through_ancestors_equals_the_full_arrays_where_the_bound_reads_them():
    rng = np.random.default_rng(5)
    for _ in range(200):
        n = int(rng.integers(2, 12))
        placed = rng.random(n) < 0.5
        placed[0] = True
        U = ~placed
        live = placed & (rng.random(n) < 0.7)
        # D: distances among placed nodes (inf elsewhere); J: 1, 2 or inf, finite only in live columns.
        D = np.full((n, n), np.inf)
        p = np.flatnonzero(placed)
        sym = rng.integers(1, 6, size=(len(p), len(p)))
        D[np.ix_(p, p)] = sym + sym.T
        D[p, p] = 0
        J = np.where(rng.random((n, n)) < 0.5, 1.0, 2.0)
        J = np.where(U[:, None] & live[None, :] & (rng.random((n, n)) < 0.8), J, np.inf)
        via, far = through_ancestors(D, J, placed, live)
        ref_via, ref_far = _reference(D, J, placed, np.eye(n, dtype=bool))
        PU = placed[:, None] & U[None, :]
        UU = U[:, None] & U[None, :]
        np.testing.assert_array_equal(via[PU], ref_via[PU])
        np.testing.assert_array_equal(far[UU], ref_far[UU])


def test_the_bnb_imports_igraph_without_matplotlib_and_leaves_matplotlib_usable():
    """igraph's import pulled in matplotlib.pyplot (1.3 of 1.4 s, most of the bnb's command at n = 50)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import milp_topo.exact.bnb as bnb\n"
        "from milp_topo.exact.bnb._igraph import igraph\n"
        "assert 'matplotlib' not in sys.modules, 'matplotlib was imported with igraph'\n"
        "assert igraph.Graph(n=3, edges=[(0, 1), (1, 2)]).maxflow_value(0, 2, capacity=[1.0, 2.0]) == 1.0\n"
        "import matplotlib\n"
        "matplotlib.use('Agg')\n"
        "import matplotlib.pyplot as plt\n"
        "plt.plot([0, 1], [1, 0])\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
