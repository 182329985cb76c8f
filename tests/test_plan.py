"""The reconfiguration plan: Algorithm 1's messages, the hop schedule and its simulator."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import milp_topo
from milp_topo import Instance, InstanceError, evaluate, read_instance, read_tree
from milp_topo.cli.main import main
from milp_topo.core.contract.result import RawResult, Termination
from milp_topo.core.contract.solution import finalize
from milp_topo.core.tree.evaluate import format_label
from milp_topo.core.tree.parent_array import prufer_to_edges
from milp_topo.errors import MilpTopoError
from milp_topo.generators.paper_instances import random_instance
from milp_topo.plan import Hop, NoTreeError, ScheduleError, build_plan, hop_paths, rounds_from_json, simulate


@pytest.fixture
def paper_plan(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    edges, _ = read_tree(paper_final_path, inst)
    return build_plan(evaluate(inst, edges))


def named(plan, hops):
    return [tuple(h) for h in hops]


# ------------------------------------------------------------ the paper's example
def test_paper_example_messages(paper_plan):
    msgs = {m.node: m for m in paper_plan.messages}
    assert set(msgs) == {"D", "E"}
    assert [m.node for m in paper_plan.messages] == ["D", "E"]  # BFS of Gf
    assert msgs["D"].anchor == "C" and msgs["E"].anchor == "C"
    assert format_label(msgs["D"].anchor_label) == "0.2" and format_label(msgs["D"].desired_label) == "0.2.2"
    assert format_label(msgs["E"].anchor_label) == "0.2" and format_label(msgs["E"].desired_label) == "0.2.2.1"
    assert format_label(msgs["D"].initial_label) == "0.1.1" and format_label(msgs["E"].initial_label) == "0.1.1.1"


def test_paper_example_reproduces_the_narrative_of_section_3(paper_plan):
    # "node 0111 first has to move up to node 011 until it is able to connect to
    # node 01.  Then both nodes ... continue moving up to the root ... Once node 011
    # connects with 02 ... relabeled as 022.  Then node 0111 will move toward the
    # node 02 until it is able to connect to node 011 ... relabeled as 0221."
    timeline = [(k, hop) for k, r in enumerate(paper_plan.rounds) for hop in named(paper_plan, r)]
    d_hops = [(k, h) for k, h in timeline if h[0] == "D"]
    e_hops = [(k, h) for k, h in timeline if h[0] == "E"]
    # E first climbs to B's level (links to B), before D can move at all.
    assert e_hops[0][1] == ("E", "D", "B")
    assert e_hops[0][0] < d_hops[0][0]
    # D reaches the root's level, then attaches to C: m(D) = 2.
    assert [h for _, h in d_hops] == [("D", "B", "A"), ("D", "A", "C")]
    # E follows through the root to C and finally attaches to D (now 022) as 0221.
    assert [h for _, h in e_hops] == [("E", "D", "B"), ("E", "B", "A"), ("E", "A", "C"), ("E", "C", "D")]
    assert e_hops[-1][0] > d_hops[-1][0]
    assert paper_plan.labels_at(d_hops[-1][0] + 1)["D"] == (0, 2, 2)
    assert paper_plan.labels_at(paper_plan.num_rounds)["E"] == (0, 2, 2, 1)
    assert paper_plan.labels_at(0) == {
        "A": (0,),
        "B": (0, 1),
        "C": (0, 2),
        "D": (0, 1, 1),
        "E": (0, 1, 1, 1),
        "F": (0, 2, 1),
    }
    # As early as the rules allow: D and E travel together, 4 rounds for 6 hops.
    assert paper_plan.num_rounds == 4 and paper_plan.total_hops == 6


def test_plan_takes_everything_from_the_evaluator(paper_plan):
    ev = paper_plan.evaluation
    ids = paper_plan.instance.nodes
    assert paper_plan.hops == dict(zip(ids, ev.movement.tolist(), strict=True))
    assert paper_plan.total_hops == ev.total_hops
    assert paper_plan.moving == ev.moving == ["D", "E"]
    for m in paper_plan.messages:
        assert ids[m.node_index] == m.node and ids[m.anchor_index] == m.anchor
        assert m.anchor_index == ev.anchor[m.node_index] and m.desired_label == ev.labels[m.node_index]
    assert paper_plan.anchor_labels == {"A": None, "B": None, "C": None, "D": (0, 2), "E": (0, 2), "F": None}
    assert paper_plan.desired_labels["E"] == (0, 2, 2, 1) and paper_plan.desired_labels["A"] == (0,)


def test_plan_json_keys(paper_plan):
    doc = paper_plan.to_dict()
    assert doc["messages"][0] == {
        "node": "D",
        "anchor": "C",
        "anchor_label": "0.2",
        "desired_label": "0.2.2",
        "initial_label": "0.1.1",
        "hops": 2,
    }
    assert doc["rounds"][0] == [{"node": "E", "from": "D", "to": "B"}]
    assert doc["hops"] == {"A": 0, "B": 0, "C": 0, "D": 2, "E": 4, "F": 0}
    assert doc["total_hops"] == 6 and doc["num_rounds"] == 4
    assert json.loads(json.dumps(doc)) == doc


# --------------------------------------------------------------------- simulator
def test_simulator_names_the_round_hop_and_rule(paper_plan):
    ev = paper_plan.evaluation
    A, B, C, D, E, F = "ABCDEF"
    with pytest.raises(ScheduleError, match=r"round 1, hop 1 \(D: B -> A\): D is not a leaf \(linked to B, E\)") as err:
        simulate(ev, [[Hop(D, B, A)]])
    assert (err.value.round, err.value.hop, err.value.rule) == (1, 1, "leaf")
    with pytest.raises(ScheduleError, match=r"round 1, hop 1 \(E: B -> A\): E is not linked to B \(its link is D\)"):
        simulate(ev, [[Hop(E, B, A)]])
    with pytest.raises(ScheduleError, match=r"round 2, hop 1 \(E: B -> F\): F is not a neighbour of B"):
        simulate(ev, [[Hop(E, D, B)], [Hop(E, B, F)]])
    with pytest.raises(ScheduleError, match=r"round 1, hop 1 \(F: C -> A\): F does not move \(m = 0 in Gf\)"):
        simulate(ev, [[Hop(F, C, A)]])
    # Merging rounds 1 and 2: D is not a leaf at the start of the merged round.
    merged = [paper_plan.rounds[0] + paper_plan.rounds[1], *paper_plan.rounds[2:]]
    with pytest.raises(ScheduleError, match=r"round 1, hop 2 \(D: B -> A\): D is not a leaf"):
        simulate(ev, merged)
    # Each hop fine on its own at the round's start, but E's target D hops too.
    with pytest.raises(
        ScheduleError,
        match=r"round 2, hop 2 \(E: B -> D\): relies on D, which hops in the same "
        r"round \(hop 1\)",
    ) as err:
        simulate(ev, [[Hop(E, D, B)], [Hop(D, B, A), Hop(E, B, D)]])
    assert err.value.rule == "interference"
    with pytest.raises(ScheduleError, match=r"E already hops in this round"):
        simulate(ev, [[Hop(E, D, B), Hop(E, B, A)]])
    with pytest.raises(ScheduleError, match=r"after round 3: E made 3 hops, m = 4|after round 3: the graph is not Gf"):
        simulate(ev, paper_plan.rounds[:3])
    with pytest.raises(ScheduleError, match=r"E would make more than its m = 4 hops"):
        simulate(ev, [*paper_plan.rounds, [Hop(E, D, C)]])


def test_simulator_returns_every_state(paper_plan):
    states = simulate(paper_plan.evaluation, paper_plan.rounds)
    assert len(states) == paper_plan.num_rounds + 1
    ev = paper_plan.evaluation
    key = lambda p, v: (min(p, v), max(p, v))  # noqa: E731
    ids = paper_plan.instance.nodes
    assert states[0] == {tuple(ids[u] for u in key(int(p), v)) for v, p in enumerate(ev.initial_parent) if p >= 0}
    assert states[-1] == {tuple(ids[u] for u in key(int(p), v)) for v, p in enumerate(ev.parent) if p >= 0}
    assert states[-1] == {("A", "B"), ("A", "C"), ("C", "F"), ("C", "D"), ("D", "E")}
    trees = paper_plan.states()
    assert len(trees) == len(states)
    assert trees[0] == {"A": None, "B": "A", "C": "A", "D": "B", "E": "D", "F": "C"}
    assert trees[-1] == ev.parent_ids() == {"A": None, "B": "A", "C": "A", "D": "C", "E": "D", "F": "C"}


def sequential_schedule(ev):
    """PROBLEM.md section 5 literally: one hop per round, all "up" parts (deepest
    ``Gi`` node first), then all "down" parts in breadth-first order of ``Gf``."""
    paths = hop_paths(ev)  # node id -> (hops, number of "up" hops)
    inst = ev.instance
    depth = {}
    for v in paths:
        w, depth[v] = inst.resolve(v), 0
        while ev.initial_parent[w] >= 0:
            w, depth[v] = int(ev.initial_parent[w]), depth[v] + 1
    ups = [h for v in sorted(paths, key=lambda v: -depth[v]) for h in paths[v][0][: paths[v][1]]]
    downs = [h for v in ev.moving for h in paths[v][0][paths[v][1] :]]
    return [[h] for h in ups + downs]


def random_case(n: int, seed: int, tree_seq: list[int]):
    """A random instance whose ids are a shuffle of 0..n-1: an index mistaken for an id names another node."""
    base = random_instance(n, seed, hmax=(1, 3, None)[seed % 3], density=0.6)
    ids = [int(x) for x in np.random.default_rng(seed).permutation(n)]
    inst = Instance.create(
        ids, [(ids[u], ids[v]) for u, v in base.edges], flows=np.array(base.flows), budgets=list(base.budgets)
    )
    edges = prufer_to_edges([x % n for x in tree_seq][: max(n - 2, 0)], n) if n > 2 else [(0, 1)][: n - 1]
    return evaluate(inst, [(ids[u], ids[v]) for u, v in edges], root=ids[seed % n])


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(min_value=1, max_value=13),
    seed=st.integers(min_value=0, max_value=10_000),
    tree_seq=st.lists(st.integers(min_value=0, max_value=12), min_size=11, max_size=11),
)
def test_simulator_accepts_every_plan_and_rejects_broken_ones(n, seed, tree_seq):
    ev = random_case(n, seed, tree_seq)  # feasible or not: the plan needs only Gf
    inst = ev.instance
    ids = inst.nodes
    plan = build_plan(ev)  # runs the simulator
    # Every public field in node ids.
    assert plan.hops == {ids[v]: int(ev.movement[v]) for v in range(n)}
    assert plan.moving == ev.moving == [m.node for m in plan.messages]
    for m in plan.messages:
        v = inst.resolve(m.node)
        assert v == m.node_index and m.hops == ev.movement[v]
        assert m.anchor == ids[int(ev.anchor[v])] and m.anchor_index == ev.anchor[v]
    for r in plan.rounds:
        for h in r:
            assert {h.node, h.from_, h.to} <= set(ids) and h.node in plan.moving
    assert {str(k): p for k, p in plan.states()[-1].items()} == ev.parent_ids()
    rounds = [list(r) for r in plan.rounds]
    simulate(ev, rounds)
    # The literal section-5 schedule is accepted too, and is never shorter.
    sequential = sequential_schedule(ev)
    simulate(ev, sequential)
    assert plan.num_rounds <= len(sequential) == ev.total_hops
    if plan.total_hops == 0:
        assert plan.num_rounds == 0
        return
    # A missing hop.
    dropped = [r[:] for r in rounds]
    dropped[-1] = dropped[-1][:-1]
    with pytest.raises(ScheduleError):
        simulate(ev, dropped)
    # A hop to a node that is not a neighbour of `from`.
    first = rounds[0][0]
    gi_edges = [(ids[int(p)], ids[v]) for v, p in enumerate(ev.initial_parent) if p >= 0]
    around = {u for e in gi_edges if first.from_ in e for u in e}  # round 1 starts from Gi
    far = [z for z in ids if z not in around and z != first.node]
    if far:
        bad = [r[:] for r in rounds]
        bad[0][0] = Hop(first.node, first.from_, far[0])
        with pytest.raises(ScheduleError, match="is not a neighbour of") as err:
            simulate(ev, bad)
        assert err.value.rule == "neighbour" and err.value.round == 1
    # A non-leaf moves: a moving node with children in Gi hops first.
    degree = np.bincount(np.array([(inst.resolve(u), inst.resolve(v)) for u, v in gi_edges]).ravel(), minlength=n)
    inner = [v for v in range(n) if degree[v] >= 2 and ev.movement[v] >= 1]
    if inner:
        v = inner[0]
        x = int(ev.initial_parent[v])
        y = next((u for u in range(n) if u != v and (ev.initial_parent[u] == x or ev.initial_parent[x] == u)), x)
        with pytest.raises(ScheduleError, match="is not a leaf") as err:
            simulate(ev, [[Hop(ids[v], ids[x], ids[y])], *rounds])
        assert err.value.rule == "leaf"


def test_rounds_round_trip_through_json(paper_plan):
    doc = json.loads(json.dumps(paper_plan.to_dict()))
    rounds = rounds_from_json(paper_plan.instance, doc["rounds"])
    assert [tuple(r) for r in rounds] == [tuple(r) for r in paper_plan.rounds]
    with pytest.raises(InstanceError, match=r"rounds\[0\]\[0\].node: unknown node 'Z'"):
        rounds_from_json(paper_plan.instance, [[{"node": "Z", "from": "D", "to": "B"}]])
    with pytest.raises(InstanceError, match=r"rounds\[0\]\[0\]: expected \{node, from, to\}"):
        rounds_from_json(paper_plan.instance, [[{"node": "E", "to": "B"}]])


def test_simulator_names_an_unknown_node(paper_plan):
    ev = paper_plan.evaluation
    with pytest.raises(ScheduleError, match=r"^round 1, hop 1: to: unknown node 'Z'$") as err:
        simulate(ev, [[Hop("E", "D", "Z")]])
    assert err.value.rule == "node"
    with pytest.raises(ScheduleError, match=r"^round 2, hop 1: expected a hop \(node, from, to\), got 'EDB'$"):
        simulate(ev, [[Hop("E", "D", "B")], ["EDB"]])
    # indices are not ids: the paper example's ids are letters
    with pytest.raises(ScheduleError, match=r"^round 1, hop 1: node: unknown node 4$"):
        simulate(ev, [[Hop(4, 3, 1)]])


def test_rounds_from_json_gives_the_instances_ids():
    inst = Instance.create([10, 20, 30], [(10, 20), (20, 30)], budgets=[0, 0, 1], root=10)
    ev = evaluate(inst, [(10, 20), (10, 30)])
    plan = build_plan(ev)
    assert plan.rounds == ((Hop(30, 20, 10),),)
    doc = json.loads(json.dumps(plan.to_dict()))
    assert doc["hops"] == {"10": 0, "20": 0, "30": 1} and doc["moving"] == [30]
    assert rounds_from_json(inst, [[{"node": "30", "from": 20, "to": "10"}]]) == [[Hop(30, 20, 10)]]
    assert simulate(ev, plan.rounds)[-1] == {(10, 20), (10, 30)}
    assert plan.hops == {10: 0, 20: 0, 30: 1} and plan.moving == [30]


def test_no_tree_no_plan():
    # No tree on 3 nodes has every degree <= 1: the solution layer's "proven infeasible" result.
    inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], budgets=[3, 3, 3], root=0).with_limits(default_max_degree=1)
    raw = RawResult(None, Termination.PROVEN, reason="no tree meets the degree limits")
    sol = finalize(inst, raw, method="exact", root=0)
    assert not sol.has_tree and sol.status == "infeasible"
    with pytest.raises(
        NoTreeError, match=r"^no final tree to plan: exact returned status infeasible: no tree meets the degree limits$"
    ) as err:
        build_plan(sol)
    assert isinstance(err.value, MilpTopoError)
    with pytest.raises(NoTreeError, match=r"^no final tree to plan"):
        milp_topo.build_plan(sol)  # the package's own export
    with pytest.raises(NoTreeError, match=r"^no final tree to plan \(got None"):
        build_plan(None)
    with pytest.raises(TypeError, match=r"expected an Evaluation or a Solution, got str"):
        build_plan("tree")


def test_no_move_plan_is_empty(paper_example_path):
    inst = read_instance(paper_example_path)
    plan = build_plan(evaluate(inst, inst.initial_parent(inst.root_index())))
    assert plan.messages == () and plan.rounds == () and plan.num_rounds == 0
    simulate(plan.evaluation, [])


# ------------------------------------------------------------------------ CLI
def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_plan_with_a_tree_file(capsys, paper_example_path, paper_final_path):
    code, out, err = run(capsys, "plan", paper_example_path, paper_final_path)
    assert code == 0 and err == ""
    assert "D     0.1.1    C       0.2           0.2.2          2     2" in out
    assert "E     0.1.1.1  C       0.2           0.2.2.1        4     4" in out
    assert "6 hops in 4 rounds (checked by the simulator)" in out
    assert "round 1: E D[0.1.1] -> B[0.1]" in out
    assert "round 4: E C[0.2] -> D[0.2.2], now 0.2.2.1" in out


def test_cli_plan_json_replays(capsys, tmp_path, paper_example_path):
    out_file = tmp_path / "plan.json"
    code, out, _ = run(capsys, "plan", paper_example_path, "--method", "brute", "--json", "-o", out_file)
    assert code == 0
    doc = json.loads(out)
    assert json.loads(out_file.read_text()) == doc
    for key in ("messages", "rounds", "hops", "total_hops", "num_rounds"):
        assert key in doc
    assert doc["source"]["method"] == "brute" and doc["simulated"] is True
    inst = read_instance(paper_example_path)
    ev = evaluate(inst, doc["parent"], root=doc["root"])
    simulate(ev, rounds_from_json(inst, doc["rounds"]))
    assert doc["total_hops"] == sum(doc["hops"].values()) == ev.total_hops


def test_cli_plan_solves_with_the_default_method(capsys, paper_example_path):
    code, out, _ = run(capsys, "plan", paper_example_path, "--json")
    doc = json.loads(out)
    assert code == 0 and doc["source"] == {"method": "milp", "status": "optimal", "lower_bound": 1.85, "gap": 0.0}
    assert doc["objective"] == pytest.approx(1.85)


def test_cli_plan_of_an_infeasible_tree_warns(capsys, tmp_path, paper_example_path):
    tree = tmp_path / "t.json"
    tree.write_text(json.dumps({"edges": [["A", "B"], ["A", "C"], ["C", "F"], ["F", "E"], ["E", "D"]]}))
    code, out, err = run(capsys, "plan", paper_example_path, tree, "--json")
    doc = json.loads(out)
    assert code == 0 and doc["feasible"] is False and doc["violations"]
    assert err.startswith("milp-topo: warning: the final tree breaks limits")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["TREE", "--method", "greedy"], r"--method: applies when solving; a TREE file is given"),
        (["TREE", "--root", "best"], r"--root: 'best' needs solving"),
        (["--method", "greedy", "--bound", "paper"], r"--bound: applies to --method paper-bnb, not 'greedy'"),
        (["BADTREE"], r"edges\[0\]: unknown node 'Q'"),
        (["--animate", "OUT.png"], r"--animate: the animation is written as a GIF"),
        (["--draw", "/no/such/dir/x.png"], r"--draw: directory '/no/such/dir' does not exist"),
    ],
)
def test_cli_plan_bad_input_is_one_error_line(capsys, tmp_path, paper_example_path, paper_final_path, extra, message):
    bad_tree = tmp_path / "bad.json"
    bad_tree.write_text(json.dumps({"edges": [["A", "Q"]]}))
    subst = {"TREE": str(paper_final_path), "BADTREE": str(bad_tree), "OUT.png": str(tmp_path / "x.png")}
    code, out, err = run(capsys, "plan", paper_example_path, *[subst.get(a, a) for a in extra])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("milp-topo: error: ")
    assert re.search(message, err)
