"""Gusfield's cuts on worker processes: the same tree as one process, within the deadline, wired to ``solve``."""

from __future__ import annotations

import multiprocessing

import numpy as np
import pytest

from milp_topo import solve
from milp_topo.core.bounds import cut_workers as cw
from milp_topo.core.bounds import gomory_hu as gh
from milp_topo.core.bounds.gomory_hu import gusfield_cut_tree
from milp_topo.core.contract.result import Deadline, TimeUp
from milp_topo.generators.patterns import make_instance

from .test_gomory_hu import _check_cut_tree


@pytest.mark.parametrize(("kind", "seed"), [("uniform", 0), ("hotspot", 1), ("teams", 2), ("mixed", 3)])
def test_workers_make_the_tree_one_process_makes(kind, seed):
    """Without the shortcut every cut is the max-flow's own: the trees are equal, not only their values."""
    cap = make_instance(kind, 40, seed=seed, hmax=None).normalized.sym_flows
    alone = gusfield_cut_tree(cap, certified=True, trivial_cuts=False)
    ahead = gusfield_cut_tree(cap, certified=True, trivial_cuts=False, workers=2)
    for a, b in zip(alone, ahead, strict=True):
        assert np.array_equal(a, b)
    _check_cut_tree(cap, ahead[0], ahead[1])


def test_workers_with_the_shortcut_make_a_cut_tree():
    cap = make_instance("uniform", 40, seed=4, hmax=None).normalized.sym_flows
    parent, weight, flows = gusfield_cut_tree(cap, certified=True, trivial_cuts=True, workers=2)
    _check_cut_tree(cap, parent, weight)
    assert np.all(flows <= weight * (1 + 1e-12))


def test_a_cut_whose_partner_changed_is_cut_again(monkeypatch):
    """A node cut ahead from a partner it no longer has is resubmitted (else the tree is wrong)."""
    cap = make_instance("hotspot", 40, seed=1, hmax=None).normalized.sym_flows
    submitted = []
    real = cw.CutWorkers.submit
    monkeypatch.setattr(cw.CutWorkers, "submit", lambda self, s, t, f: submitted.append((s, t)) or real(self, s, t, f))
    parent, weight = gusfield_cut_tree(cap, trivial_cuts=False, workers=2)
    assert len(submitted) > len(cap) - 1  # some partners changed
    _check_cut_tree(cap, parent, weight)


def test_the_deadline_stops_the_workers():
    cap = make_instance("hotspot", 60, seed=0, hmax=None).normalized.sym_flows
    before = len(multiprocessing.active_children())
    with pytest.raises(TimeUp):
        gusfield_cut_tree(cap, trivial_cuts=False, workers=2, deadline=Deadline.after(1e-4))
    assert len(multiprocessing.active_children()) == before


def test_solve_passes_its_workers_to_the_gomory_hu_tree(monkeypatch):
    inst = make_instance("uniform", 24, seed=5, hmax=None)
    seen = []
    real = gh.gusfield_cut_tree

    def recording(*args, **kwargs):
        seen.append(kwargs.get("workers", 1))
        return real(*args, **kwargs)

    monkeypatch.setattr(gh, "gusfield_cut_tree", recording)
    monkeypatch.setattr(cw, "CUT_WORKERS_MIN_N", 10)
    plain = solve(inst)
    with_workers = solve(make_instance("uniform", 24, seed=5, hmax=None), workers=2)
    assert seen == [1, 2]
    assert with_workers.objective == pytest.approx(plain.objective, rel=1e-12)
    assert gh._CUT_WORKERS.get() == 1  # the setting ends with the solve


def test_a_lost_worker_leaves_the_rest_to_this_process(monkeypatch):
    """A worker killed mid-tree (out of memory, a signal): the tree is finished here, and it is right."""
    import os
    import signal

    cap = make_instance("hotspot", 40, seed=1, hmax=None).normalized.sym_flows
    real = cw.CutWorkers.submit
    calls = []

    def submit(self, s, t, flag):
        calls.append(s)
        if len(calls) == 12:
            os.kill(self.processes[0].pid, signal.SIGKILL)
        return real(self, s, t, flag)

    monkeypatch.setattr(cw.CutWorkers, "submit", submit)
    alone = gusfield_cut_tree(cap, trivial_cuts=False)
    parent, weight = gusfield_cut_tree(cap, trivial_cuts=False, workers=2)
    assert np.array_equal(parent, alone[0]) and np.array_equal(weight, alone[1])
