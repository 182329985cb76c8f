"""Readable objects (issue 19 item 4): short ``str()``, bounded ``repr()``, Jupyter's HTML with the trees as SVG."""

from __future__ import annotations

import re

import pytest

from milp_topo import Instance, evaluate, read_instance, read_tree, solve
from milp_topo.core.contract.result import RawResult, Termination
from milp_topo.core.contract.solution import finalize
from milp_topo.generators.paper_instances import random_instance
from milp_topo.plan import build_plan
from milp_topo.present.text import MAX_DRAWN_NODES, few, hops, number


@pytest.fixture
def paper(paper_example_path):
    return read_instance(paper_example_path)


@pytest.fixture
def paper_final(paper, paper_final_path):
    return evaluate(paper, read_tree(paper_final_path, paper)[0])


@pytest.fixture(scope="module")
def large():
    """An instance whose dataclass repr was tens of kilobytes (the whole flow matrix)."""
    inst = random_instance(70, 3, hmax=2)
    return inst, solve(inst, method="greedy")


def no_matrix(text: str) -> None:
    assert "array(" not in text and "[[" not in text and "\n [" not in text, text


def test_solution_str_says_status_traffic_bound_gap_and_moves(paper):
    sol = solve(paper, method="bnb")
    text = str(sol)
    lines = text.splitlines()
    assert lines[0] == "Solution by bnb for paper-example (n = 6, root A)"
    assert len(lines) <= 8 and max(map(len, lines)) <= 120
    facts = dict(re.match(r"  (\w+)\s+(.*)", line).groups() for line in lines[1:])
    assert facts["status"] == f"{sol.status} ({sol.termination})" == "optimal (proven)"
    assert (
        facts["traffic"]
        == f"{sol.initial_objective:.6g} -> {sol.objective:.6g}  (reduction 35.09%)"
        == ("2.85 -> 1.85  (reduction 35.09%)")
    )
    assert facts["bound"].startswith(f"{sol.lower_bound:.6g}  (gap 0.00%, from the search's proof; ")
    ev = sol.evaluation
    each = ", ".join(f"{ev.instance.nodes[v]} ({hops(ev.movement[v])})" for v in ev.moving_order)
    assert facts["moves"] == f"{len(ev.moving_order)} nodes, {ev.total_hops} hops: {each}"
    assert "time" not in facts  # the same solve prints the same lines
    no_matrix(text)


def test_numbers_and_hops_are_written_one_way():
    assert number(11.737812345) == "11.7378" and number(9.201314) == "9.20131" and number(2.0) == "2"
    assert (hops(1), hops(2), hops(0)) == ("1 hop", "2 hops", "0 hops")
    assert few(range(9), limit=2) == "0, 1 and 7 more"


def test_a_solution_without_a_tree_says_why(paper):
    inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], root=0, name="line").with_limits(default_max_degree=1)
    raw = RawResult(None, Termination.PROVEN, reason="no tree meets the degree limits")
    sol = finalize(inst, raw, method="m", root=0)
    text = str(sol)
    assert "status   infeasible (proven)" in text and "reason   no tree meets the degree limits" in text
    html = sol._repr_html_()
    assert "no tree meets the degree limits" in html and "<svg" not in html
    assert repr(sol).startswith("Solution(method='m', status='infeasible'")


def test_repr_is_bounded_and_never_the_flow_matrix(large, paper, paper_final):
    inst, sol = large
    plan = build_plan(sol)
    for obj in (inst, sol, sol.evaluation, plan, paper, paper_final):
        text = repr(obj)
        assert len(text) < 300 and "\n" not in text, text
        assert text.startswith(type(obj).__name__ + "(")
        no_matrix(text)
    assert repr(paper) == f"Instance(name='paper-example', n=6, root='A', source={paper.source!r})"
    assert f"objective={sol.objective!r}" in repr(sol) and f"lower_bound={sol.lower_bound!r}" in repr(sol)
    assert repr(plan).endswith(
        f"rounds={plan.num_rounds}, total_hops={plan.total_hops}, messages={len(plan.messages)})"
    )


def test_str_stays_a_few_lines_for_a_large_instance(large):
    inst, sol = large
    for obj in (inst, sol, sol.evaluation, build_plan(sol)):
        text = str(obj)
        assert len(text.splitlines()) <= 10 and len(text) < 1200, text
        no_matrix(text)
    assert "and " in str(sol) and " more" in str(sol)  # 70 robots: the moves are cut short


def test_instance_str_names_root_budgets_limits_and_flows(paper):
    inst = paper.with_limits(max_total_hops=3, default_max_degree=2)
    text = str(inst)
    assert text.splitlines()[0] == "Instance paper-example (n = 6)"
    assert "  nodes    6: A, B, C, D, E, F" in text and "  root     A" in text
    assert text.endswith("\n  file     paper_example.json") and "/" not in text
    lo, hi = min(inst.budgets), max(inst.budgets)
    assert f"  budgets  {lo} to {hops(hi)}" in text
    assert "  limits   team budget 3 hops; degree at most 2 on every node" in text
    assert f"total {float(inst.flows.sum()):.6g} over {int((inst.flows > 0).sum())} positive rates" in text
    open_root = Instance.create(["x", "y"], [("x", "y")], default_budget=None)
    assert "root     none (give one)" in str(open_root) and "budgets  all unlimited" in str(open_root)


def test_evaluation_str_lists_the_broken_limits(paper, paper_final):
    assert str(paper_final).splitlines()[1:3] == ["  traffic  2.85 -> 1.85  (reduction 35.09%)", "  limits   feasible"]
    tight = paper.with_budgets({"E": 1}).with_limits(max_total_hops=2)
    ev = evaluate(tight, paper_final.parent)
    assert not ev.feasible
    line = next(x for x in str(ev).splitlines() if x.startswith("  limits"))
    assert line.startswith("  limits   infeasible: ") and ev.violations[0].describe() in line
    unchanged = evaluate(paper, paper.initial_parent(paper.root_index()))
    assert "traffic  2.85 -> 2.85  (reduction 0.00%)" in str(unchanged) and "moves    no node moves" in str(unchanged)


def test_plan_str_lists_the_first_rounds(paper_final):
    plan = build_plan(paper_final)
    lines = str(plan).splitlines()
    assert lines[0] == "Plan for paper-example (n = 6, root A)"
    assert f"  schedule  {plan.total_hops} hops in {plan.num_rounds} rounds" in lines
    for k, r in enumerate(plan.rounds, start=1):
        want = "; ".join(f"{h.node}: {h.from_} -> {h.to}" for h in r)
        assert f"  round {k:<3} {want}" in lines
    many = build_plan(solve(random_instance(30, 2, hmax=6), method="greedy"))
    assert many.num_rounds > plan.SHOWN_ROUNDS
    rest = many.num_rounds - plan.SHOWN_ROUNDS
    assert str(many).splitlines()[-1].endswith(f"and {rest} more round{'' if rest == 1 else 's'}")


def test_html_has_a_table_and_the_trees_as_svg_for_small_solutions(paper, paper_final):
    sol = solve(paper, method="bnb")
    plan = build_plan(sol)
    for obj in (sol, plan):
        html = obj._repr_html_()
        assert html.count("<table") == 1 and "<svg" in html and "<?xml" not in html
        assert "2.85 -&gt; 1.85  (reduction 35.09%)" in html
        assert len(html) < 100_000
        assert "initial tree Gi" in html and "edge width" in html  # the picture's text stays text
    for obj in (paper, paper_final):
        html = obj._repr_html_()
        assert "<table" in html and "<svg" not in html
        no_matrix(html)


def test_html_leaves_the_drawing_out_above_the_size_cap(large):
    inst, sol = large
    assert inst.n > MAX_DRAWN_NODES
    for obj in (sol, build_plan(sol)):
        html = obj._repr_html_()
        assert "<svg" not in html and f"trees not drawn: {inst.n} nodes" in html
        assert len(html) < 5_000


def test_html_escapes_node_ids():
    inst = Instance.create(["<b>", "a&b"], [("<b>", "a&b")], flows={("<b>", "a&b"): 1.0}, root="<b>")
    sol = solve(inst, method="greedy")
    html = sol._repr_html_()
    assert "&lt;b&gt;" in html and "<b>" not in html.replace("<b>Solution", "").replace("<b>Instance", "")


def test_mission_result_str_and_repr_are_short():
    from milp_topo.mission import mission_from_dict, run_mission
    from milp_topo.mission.generate import make_mission

    mission = mission_from_dict(make_mission("explore-converge-split", 6, seed=3, hmax=2))
    result = run_mission(mission, policy="myopic")
    lines = str(result).splitlines()
    assert lines[0] == f"Mission {mission.name} by myopic (milp; n = 6, 3 phases)"
    assert f"  total    {result.total:.6g}, bound {result.lower_bound:.6g}, gap " in str(result)
    for k, p in enumerate(result.phases, start=1):
        want = f"  phase {k}  {p.name}: traffic {p.initial_traffic:.6g} -> {p.traffic:.6g}, {hops(p.hops)}"
        assert want in lines
    assert len(repr(result)) < 300 and repr(result).startswith("MissionResult(mission=")
    no_matrix(repr(result))
    assert "<table" in result._repr_html_()
