"""The documentation site builds with no warning (issue 19, item 5), every cross-reference resolved.

One Sphinx build (``-W --keep-going``: every warning is an error, all of them
reported; ``-n``: nitpicky, so a reference to a name that is not documented, as
``:func:`milp_topo.local.best_start``` was after the move to ``heuristics/``, is a
warning too) into a temporary folder, in a subprocess so that the build's imports
and ``sys.argv`` stay its own.  The notebooks are rendered, never executed.
``docs/conf.py`` lets through only names of other projects (no intersphinx offline).

The test builds with Sphinx's own ``alabaster`` theme instead of the site's
``furo``: every warning comes from reading the sources and resolving their
references, which the theme does not change, and furo's navigation (the whole
site's tree computed again for each of the ~110 pages) doubles the build time
(measured 29 s against 57 s on the shared 2 cores).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_site_builds_without_a_warning(tmp_path):
    out = tmp_path / "html"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-D",
            "html_theme=alabaster",
            "-W",
            "-n",
            "--keep-going",
            "-q",
            "-b",
            "html",
            "-d",
            str(tmp_path / "doctrees"),
            str(ROOT / "docs"),
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-5000:]
    assert "WARNING" not in proc.stderr, proc.stderr[-5000:]
    # the four parts: the README's guide, the models, the notebooks, the API reference
    guide = (out / "guide.html").read_text(encoding="utf-8")
    assert "Using it" in guide and "Documentation" in guide
    for name in ("problem_choices", "milp_formulations", "reconfiguration"):
        assert (out / "models" / f"{name}.html").is_file(), name
    notebooks = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
    assert notebooks and all((out / "notebooks" / f"{stem}.html").is_file() for stem in notebooks)
    evaluate_page = (out / "api" / "generated" / "milp_topo.core.tree.evaluate.html").read_text(encoding="utf-8")
    assert "milp_topo.core.tree.evaluate.evaluate" in evaluate_page and "Parameters" in evaluate_page
    # a module its package shadows with a same-named function is still documented as the module
    simulate_page = (out / "api" / "generated" / "milp_topo.plan.simulate.html").read_text(encoding="utf-8")
    assert (
        'id="milp_topo.plan.simulate.replay"' in simulate_page
        and 'id="module-milp_topo.plan.simulate"' in simulate_page
    )
    # module constants with a doc comment have entries of their own (``:data:`` references need them)
    assert 'id="milp_topo.core.tolerances.PROOF_RTOL"' in (
        out / "api" / "generated" / "milp_topo.core.tolerances.html"
    ).read_text(encoding="utf-8")
    # every module of the package has its page (autosummary, recursive)
    modules = {
        ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for p in (ROOT / "milp_topo").rglob("*.py")
        if not any(part.startswith("_") and part != "__init__.py" for part in p.relative_to(ROOT).parts)
    }
    missing = [m for m in sorted(modules) if not (out / "api" / "generated" / f"{m}.html").is_file()]
    assert not missing, missing
    # the public API is documented where users import it (issue 30 item 10): every name of
    # milp_topo.__all__ has its entry under milp_topo, and the package page links to them
    import milp_topo

    public = (out / "api" / "public.html").read_text(encoding="utf-8")
    undocumented = [n for n in milp_topo.__all__ if n != "__version__" and f'id="milp_topo.{n}"' not in public]
    assert not undocumented, undocumented
    package = (out / "api" / "generated" / "milp_topo.html").read_text(encoding="utf-8")
    for name in ("solve", "Instance", "evaluate", "build_model", "METHODS"):
        assert f'href="../public.html#milp_topo.{name}"' in package, name
    # a short reference to a class documented twice goes to the public name
    solution_page = (out / "api" / "generated" / "milp_topo.core.contract.solution.html").read_text(encoding="utf-8")
    assert "public.html#milp_topo.Instance" in solution_page or "public.html#milp_topo.Evaluation" in solution_page
