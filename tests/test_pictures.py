"""Pictures at n = 200 (issue 30 item 1): capped sizes, text that fits or a note, legends inside, text first.

At n = 200 ``plan --draw/--frames/--animate`` made PNGs of 23 628 x 2 310 and
47 050 x 5 730 pixels (PIL refuses the second) with every label on top of its
neighbours, in 230 s and 1.9 GB.  Here: no picture over
:data:`~milp_topo.present.scale.MAX_PIXELS` a side (a GIF over
:data:`~milp_topo.present.scale.MAX_ANIMATION_PIXELS`), the nodes' text left out
past a size with a note in the picture saying so, the paper example's pictures
unchanged (every label shown, no note), the GIF's legend inside the figure, and
``plan``'s text printed before any picture is drawn.  Speed and memory are
measured by ``benchmarks/bench_pictures.py``, not asserted here.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from PIL import Image

import milp_topo.plan.draw as draw
from milp_topo import read_instance, read_tree, solve
from milp_topo.cli.main import main
from milp_topo.core.tree.evaluate import evaluate
from milp_topo.plan import build_plan
from milp_topo.present.scale import MAX_ANIMATION_PIXELS, MAX_PIXELS

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def plan200(tmp_path_factory):
    """A greedy tree's plan on a generated uniform instance, n = 200, h_max 10 (13 rounds)."""
    where = tmp_path_factory.mktemp("n200")
    path = where / "u200h10.json"
    assert main(["generate", "--traffic", "uniform", "--nodes", "200", "--hmax", "10", "-o", str(path)]) == 0
    inst = read_instance(path)
    sol = solve(inst, method="greedy")
    return build_plan(sol.evaluation)


@pytest.fixture(scope="module")
def paper_plan():
    inst = read_instance(ROOT / "instances" / "paper_example.json")
    return build_plan(evaluate(inst, read_tree(ROOT / "instances" / "paper_example_final.json", inst)[0]))


def _texts(fig) -> list[str]:
    return [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text") and callable(a.get_text))]


def test_pictures_at_n200_fit_and_say_what_they_left_out(plan200, tmp_path):
    assert plan200.evaluation.instance.n == 200 and plan200.num_rounds > 5
    draw.draw_trees(plan200, tmp_path / "d.png")
    frames = draw.draw_frames(plan200, tmp_path / "f.png")
    draw.animate_plan(plan200, tmp_path / "a.gif")
    for name, limit in (("d.png", MAX_PIXELS), ("f.png", MAX_PIXELS), ("a.gif", MAX_ANIMATION_PIXELS)):
        with Image.open(tmp_path / name) as im:  # PIL opens it (it refused the 47 050 px strip)
            assert max(im.size) <= limit, (name, im.size)
    note = [t for t in _texts(frames) if "200 nodes in" in t]
    assert note and "left out" in note[0] and "--json" in note[0]
    # no node's label is drawn (they overlapped), and a round's caption is cut to its first hops
    labels = {f"{plan200.evaluation.instance.nodes[v]}\n" for v in range(200)}
    assert not [t for t in _texts(frames) if any(t.startswith(x) for x in labels)]
    assert any("more" in t for t in _texts(frames))


def test_the_paper_example_keeps_every_label_and_no_note(paper_plan):
    fig = draw.draw_trees(paper_plan)
    texts = _texts(fig)
    ev = paper_plan.evaluation
    assert all(any(t.startswith(f"{node}\n") for t in texts) for node in ev.instance.nodes)
    assert not [t for t in texts if "left out" in t]


@pytest.mark.parametrize("which", ["paper", "n200"])
def test_the_gif_legend_is_inside_the_figure(paper_plan, plan200, which):
    fig, show, count = draw.animation_figure(paper_plan if which == "paper" else plan200)
    show(count - 1)
    fig.canvas.draw()
    box = fig.legends[0].get_window_extent()
    width, height = fig.bbox.width, fig.bbox.height
    assert box.x0 >= 0 and box.x1 <= width and box.y0 >= 0 and box.y1 <= height, (box, width, height)


def test_frames_are_drawn_after_the_text_is_printed(monkeypatch, capsys, tmp_path):
    seen = []

    def spy(plan, path):
        seen.append(capsys.readouterr().out)
        Path(path).write_bytes(b"")

    for name in ("draw_trees", "draw_frames", "animate_plan"):
        monkeypatch.setattr(draw, name, spy)
    paper = ROOT / "instances" / "paper_example.json"
    final = ROOT / "instances" / "paper_example_final.json"
    pictures = ["--draw", tmp_path / "d.png", "--frames", tmp_path / "f.png", "--animate", tmp_path / "a.gif"]
    assert main(["plan", str(paper), str(final), *map(str, pictures)]) == 0
    assert len(seen) == 3 and "schedule" in seen[0]  # the whole text was out before the first picture


def test_html_of_a_solution_at_n200_draws_nothing_and_says_so(plan200):
    from milp_topo.present.text import MAX_DRAWN_NODES

    sol = solve(plan200.evaluation.instance, method="greedy")
    html = sol._repr_html_()
    assert "<svg" not in html and str(MAX_DRAWN_NODES) in html and len(html) < 20_000
