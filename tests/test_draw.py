"""Pictures: the before/after trees, the strip of frames and the animated GIF."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from milp_topo import evaluate, read_instance, read_tree, solve
from milp_topo.cli.main import main
from milp_topo.core.tree.evaluate import format_label
from milp_topo.core.tree.parent_array import children_lists, random_tree_edges, root_tree
from milp_topo.generators.paper_instances import random_instance
from milp_topo.plan import build_plan
from milp_topo.plan.draw import animate_plan, draw_frames, draw_trees, tree_layout

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def paper_plan(paper_example_path, paper_final_path):
    inst = read_instance(paper_example_path)
    return build_plan(evaluate(inst, read_tree(paper_final_path, inst)[0]))


def shown_labels(ax) -> set[str]:
    return {t.get_text() for t in ax.texts if "\n" in t.get_text()}


def expected_labels(ev, labels) -> set[str]:
    """Every node's id over its prefix label, as the pictures write it."""
    return {f"{node}\n{format_label(labels[v])}" for v, node in enumerate(ev.instance.nodes)}


def drawn_edges(ax, pos) -> set[frozenset[int]]:
    """The edges of the picture's edge collection, as node pairs found from the layout positions."""
    at = {tuple(np.round(xy, 9)): v for v, xy in pos.items()}
    segments = ax.collections[0].get_segments()
    return {frozenset(at[tuple(np.round(end, 9))] for end in seg) for seg in segments}


def tree_edges(parent) -> set[frozenset[int]]:
    return {frozenset((int(p), v)) for v, p in enumerate(parent) if p >= 0}


def test_draw_trees_writes_a_png(tmp_path, paper_plan):
    out = tmp_path / "trees.png"
    fig = draw_trees(paper_plan, out)
    assert out.read_bytes()[:8] == PNG_MAGIC and out.stat().st_size > 5_000
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0].startswith("initial tree Gi: traffic 2.85")
    assert titles[1].startswith("final tree Gf: traffic 1.85")
    # Prefix labels are drawn: E appears as 0.1.1.1 on the left and 0.2.2.1 on the right.
    left, right = shown_labels(fig.axes[0]), shown_labels(fig.axes[1])
    assert "E\n0.1.1.1" in left and "E\n0.2.2.1" in right
    ev = paper_plan.evaluation
    assert left == expected_labels(ev, ev.initial_labels) and right == expected_labels(ev, ev.labels)


def test_the_drawn_edges_are_the_trees_edges(paper_plan):
    fig = draw_trees(paper_plan)
    ev = paper_plan.evaluation
    ids = ev.instance.nodes
    for ax, parent in zip(fig.axes, (ev.initial_parent, ev.parent), strict=True):
        assert drawn_edges(ax, tree_layout(parent, ids)) == tree_edges(parent)


def carried(inst, parent) -> dict[int, float]:
    """Flow across the edge above each non-root v, summed pair by pair (independent of the package)."""
    n = inst.n
    flows = np.asarray(inst.flows, dtype=float)
    out = {}
    for v in range(n):
        if parent[v] < 0:
            continue
        below = np.zeros(n, dtype=bool)
        for u in range(n):
            w = u
            while w >= 0 and w != v:
                w = int(parent[w])
            below[u] = w == v
        out[v] = float(flows[below][:, ~below].sum() + flows[~below][:, below].sum())
    return out


def test_edge_widths_follow_the_carried_traffic(paper_plan):
    fig = draw_trees(paper_plan)
    ev = paper_plan.evaluation
    inst = ev.instance
    flow_i, flow_f = carried(inst, ev.initial_parent), carried(inst, ev.parent)
    scale = 5.0 / max(*flow_i.values(), *flow_f.values())  # the heaviest edge of either tree is 0.8 + 5 wide
    for ax, parent, flow in zip(fig.axes, (ev.initial_parent, ev.parent), (flow_i, flow_f), strict=True):
        widths = ax.collections[0].get_linewidths()  # one per edge, in child order (the edges' order)
        children = [v for v in range(inst.n) if parent[v] >= 0]
        assert widths == pytest.approx([0.8 + scale * flow[v] for v in children], rel=1e-9)
    assert max(flow_i.values()) != min(flow_i.values())  # the widths do differ on this example


def test_draw_frames_has_one_panel_per_state(tmp_path, paper_plan):
    out = tmp_path / "frames.png"
    fig = draw_frames(paper_plan, out)
    assert out.read_bytes()[:8] == PNG_MAGIC
    titled = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titled == ["start: Gi"] + [f"after round {k}" for k in range(1, paper_plan.num_rounds + 1)]


def test_animate_writes_a_gif_with_one_frame_per_state(tmp_path, paper_plan):
    out = animate_plan(paper_plan, tmp_path / "plan.gif")
    with Image.open(out) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == paper_plan.num_rounds + 1


def test_a_plan_without_moves_draws_one_frame(tmp_path, paper_example_path):
    inst = read_instance(paper_example_path)
    plan = build_plan(evaluate(inst, inst.initial_parent(inst.root_index())))
    with Image.open(animate_plan(plan, tmp_path / "still.gif")) as gif:
        assert gif.n_frames == 1
    fig = draw_frames(plan, tmp_path / "still.png")
    assert (tmp_path / "still.png").read_bytes()[:8] == PNG_MAGIC
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in panels] == ["start: Gi"]
    ev = plan.evaluation
    assert drawn_edges(panels[0], tree_layout(ev.initial_parent, inst.nodes)) == tree_edges(ev.initial_parent)
    assert shown_labels(panels[0]) == expected_labels(ev, ev.initial_labels)


def test_drawing_accepts_a_solution(tmp_path):
    sol = solve(random_instance(8, 1, hmax=3), method="greedy")
    fig = draw_trees(sol, tmp_path / "s.svg")
    assert (tmp_path / "s.svg").read_text().lstrip().startswith("<?xml")
    # What is drawn is the solution's own tree: its edges, its labels, its traffic.
    ev = sol.evaluation
    assert fig.axes[1].get_title().startswith(f"final tree Gf: traffic {sol.objective:.6g} ")
    assert drawn_edges(fig.axes[1], tree_layout(ev.parent, ev.instance.nodes)) == tree_edges(ev.parent)
    assert shown_labels(fig.axes[1]) == expected_labels(ev, ev.labels)


@pytest.mark.parametrize("seed", range(20))
def test_tree_layout_is_layered_and_crossing_free(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 40))
    parent = root_tree(n, random_tree_edges(n, rng), int(rng.integers(n)))
    pos = tree_layout(parent)
    assert len(set(pos.values())) == n
    children = children_lists(parent)
    for v in range(n):
        if parent[v] >= 0:
            assert pos[v][1] == pos[int(parent[v])][1] - 1
        xs = [pos[c][0] for c in children[v]]
        if xs:
            assert xs == sorted(xs) and pos[v][0] == pytest.approx(sum(xs) / len(xs))
    # No crossings: the subtrees of siblings occupy disjoint x intervals.
    span = {}
    order = sorted(range(n), key=lambda v: -pos[v][1])
    for v in reversed(order):
        lo = min([pos[v][0]] + [span[c][0] for c in children[v]])
        hi = max([pos[v][0]] + [span[c][1] for c in children[v]])
        span[v] = (lo, hi)
    for v in range(n):
        kids = sorted(children[v], key=lambda c: pos[c][0])
        for a, b in zip(kids, kids[1:], strict=False):
            assert span[a][1] < span[b][0]


def test_cli_plan_writes_the_pictures(capsys, tmp_path, paper_example_path, paper_final_path):
    paths = {opt: tmp_path / name for opt, name in (("--draw", "d.png"), ("--frames", "f.png"), ("--animate", "a.gif"))}
    args = ["plan", str(paper_example_path), str(paper_final_path)]
    for opt, p in paths.items():
        args += [opt, str(p)]
    assert main(args) == 0
    capsys.readouterr()
    for p in paths.values():
        assert p.stat().st_size > 1_000
    with Image.open(paths["--animate"]) as gif:
        assert gif.n_frames == 5


def test_a_solution_without_a_tree_is_a_clear_error():
    from milp_topo import Instance
    from milp_topo.core.contract.result import RawResult, Termination
    from milp_topo.core.contract.solution import finalize
    from milp_topo.plan import NoTreeError

    inst = Instance.create([0, 1, 2], [(0, 1), (1, 2)], root=0).with_limits(default_max_degree=1)
    sol = finalize(
        inst, RawResult(None, Termination.PROVEN, reason="no tree meets the degree limits"), method="m", root=0
    )
    for draw in (draw_trees, draw_frames):
        with pytest.raises(NoTreeError, match="no final tree to plan: m returned status infeasible"):
            draw(sol)
    with pytest.raises(TypeError, match="expected a Plan, an Evaluation or a Solution, got int"):
        draw_trees(3)


def test_frames_are_captioned_with_node_ids(paper_plan):
    fig = draw_frames(paper_plan)
    captions = [t.get_text() for ax in fig.axes for t in ax.texts if "\u2192" in t.get_text()]
    assert captions[0] == "E: D\u2192B"


def test_moving_robots_show_their_current_label_in_every_frame_of_the_gif(tmp_path, paper_plan, monkeypatch):
    """In a middle frame a robot on its way shows its label in that frame's tree, not its old one (issue 19)."""
    import milp_topo.plan.draw as draw

    drawn = []
    real = draw.draw_tree

    def record(ax, ev, parent, labels, **kw):
        real(ax, ev, parent, labels, **kw)
        drawn.append((parent.copy(), {t.get_text() for t in ax.texts if "\n" in t.get_text()}))

    monkeypatch.setattr(draw, "draw_tree", record)
    animate_plan(paper_plan, tmp_path / "plan.gif")
    ev = paper_plan.evaluation
    states = paper_plan._parents()
    frames = {}
    for parent, texts in drawn:  # the writer may draw a frame more than once
        k = next(i for i, s in enumerate(states) if np.array_equal(s, parent))
        frames.setdefault(k, texts)
    assert sorted(frames) == list(range(paper_plan.num_rounds + 1))
    e = ev.instance.resolve("E")
    middle = 0
    for k, texts in frames.items():
        tree = evaluate(ev.instance, states[k], root=ev.root)  # the labels of that frame's tree
        assert texts == expected_labels(ev, tree.labels)
        if 0 < k < paper_plan.num_rounds and states[k][e] == ev.root_index:
            middle += 1
            assert f"E\n{format_label(tree.labels[e])}" in texts and "E\n0.1.1.1" not in texts
    assert middle, "E is attached to the root A in some middle frame of the paper example's plan"
    assert frames[0] == expected_labels(ev, ev.initial_labels)
    assert frames[paper_plan.num_rounds] == expected_labels(ev, ev.labels)


def test_the_edge_width_is_explained(paper_plan):
    """Both pictures say what an edge's width means, with the traffic of the widest edge."""
    ev = paper_plan.evaluation
    top = max(max(carried(ev.instance, p).values()) for p in (ev.initial_parent, ev.parent))
    for fig in (draw_trees(paper_plan), draw_frames(paper_plan)):
        texts = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
        assert f"edge width: traffic carried ({top:.6g})" in texts, texts
        widths = [h.get_linewidth() for legend in fig.legends for h in legend.legend_handles if hasattr(h, "get_xdata")]
        assert sorted(widths) == pytest.approx([0.8, 5.8])  # the thinnest and the widest edge's width
