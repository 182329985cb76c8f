"""Sphinx configuration of the milp_topo documentation.

The site is assembled from files that live elsewhere in the repository, so
that nothing is written twice: at configuration time the README (the guide),
``models/*.md``, ``benchmarks/results/*.md`` and ``notebooks/*.ipynb`` are copied
into this folder under the same relative paths (so their relative links keep
working); ``.gitignore`` here lists the copies.  The API reference is generated
by autosummary over the whole package (recursive), so new modules appear on
their own.  Notebooks are rendered with their stored outputs, never executed.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html``.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import shutil
import sys
import types
import typing
from pathlib import Path

from sphinx.ext import autosummary as _autosummary

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))


def _sync(pattern: str, target: str) -> None:
    """Copy ``ROOT/pattern`` into ``HERE/target``; copies whose original is gone are removed."""
    dest = HERE / target
    dest.mkdir(parents=True, exist_ok=True)
    wanted = set()
    for src in sorted(ROOT.glob(pattern)):
        out = dest / src.name
        wanted.add(out.name)
        shutil.copyfile(src, out)
        if out.suffix == ".md":
            _titled(out)
    for old in dest.iterdir():
        if old.is_file() and old.name not in wanted:
            old.unlink()


def _titled(path: Path) -> None:
    """Give a copied page without a level-1 heading one (a few benchmark tables start without)."""
    text = path.read_text(encoding="utf-8")
    if not text.startswith("# "):
        path.write_text(f"# {path.stem.replace('_', ' ').capitalize()}\n\n{text}", encoding="utf-8")


def _copy_readme() -> None:
    out = HERE / "guide.md"
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    if not out.exists() or out.read_text(encoding="utf-8") != text:
        out.write_text(text, encoding="utf-8")


_copy_readme()
# autosummary writes a page per module here; start afresh, so that a module since moved or
# removed leaves no stale page behind.
shutil.rmtree(HERE / "api" / "generated", ignore_errors=True)
_sync("models/*.md", "models")
_sync("benchmarks/results/*.md", "benchmarks/results")
_sync("notebooks/*.ipynb", "notebooks")

import milp_topo  # noqa: E402  (after the path is set)

_sphinx_import_by_name = _autosummary._import_by_name


def _module_first(name: str, grouped_exception: bool = True):
    """Autosummary's import, but a submodule is the module even where its package re-exports its namesake.

    ``milp_topo.plan`` exports the function ``simulate`` of ``milp_topo.plan.simulate``
    (and ``milp_topo.cli`` the function ``main``): autosummary reads the name as the
    package's attribute first, and documented the function under the module's name,
    leaving the module's other functions out.  Hooked here because autosummary has no
    option for it (Sphinx 9: ``sphinx.ext.autosummary._import_by_name``).
    """
    if name.startswith("milp_topo."):
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        if spec is not None:
            return importlib.import_module(name), None, name
    return _sphinx_import_by_name(name, grouped_exception)


_autosummary._import_by_name = _module_first

# ``python -m milp_topo`` runs the command line when imported; the API scan must not run it.
sys.modules.setdefault("milp_topo.__main__", types.ModuleType("milp_topo.__main__"))

project = "milp_topo"
author = "the milp_topo authors"
copyright = "the milp_topo authors"  # noqa: A001
release = milp_topo.__version__
version = release

extensions = [
    "myst_nb",  # Markdown (MyST) pages and notebooks
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",  # numpydoc sections
    "sphinx.ext.mathjax",
]
templates_path = ["_templates"]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", ".gitignore"]
root_doc = "index"

# MyST: headings get anchors (the README and the models link to sections), $...$ maths.
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 4

# Notebooks are committed with their outputs: render them, never run them here.
nb_execution_mode = "off"

autosummary_generate = True
autosummary_imported_members = False
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autoclass_content = "class"

napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
# Types in the numpydoc sections are parsed by napoleon ("int, optional", "{'a', 'b'}",
# "mapping of int to float"), each name a cross-reference; the informal names numpydoc
# allows stand for the classes they mean.
napoleon_preprocess_types = True
napoleon_type_aliases = {
    "callable": ":class:`~collections.abc.Callable`",
    "sequence": ":class:`~collections.abc.Sequence`",
    "sequences": ":class:`~collections.abc.Sequence`",
    "mapping": ":class:`~collections.abc.Mapping`",
    "iterable": ":class:`~collections.abc.Iterable`",
    "iterables": ":class:`~collections.abc.Iterable`",
    "iterator": ":class:`~collections.abc.Iterator`",
    "path": ":class:`~pathlib.Path`",
    "array": ":class:`~numpy.ndarray`",
    "array_like": ":class:`~numpy.typing.ArrayLike`",
    "node id": ":data:`~milp_topo.core.instance.checks.NodeId`",
}

html_theme = "furo"
html_title = f"milp_topo {release}"

# Warnings are errors in the test build (-W), and every cross-reference must resolve.
nitpicky = True
suppress_warnings: list[str] = []
nitpick_ignore: list[tuple[str, str]] = []
# The one scoped exception: names in other projects.  The site and its test build
# offline (this machine has no network, so no intersphinx inventories), and then a
# reference to numpy's ``ndarray`` or Python's ``pathlib.Path`` has nothing to point
# at.  Only these packages' names are let through; a name of the package's own that
# does not resolve is still an error.
_EXTERNAL = (
    "argparse",
    "collections",
    "concurrent",
    "contextlib",
    "dataclasses",
    "distributed",
    "enum",
    "highspy",
    "igraph",
    "matplotlib",
    "networkx",
    "numpy",
    "os",
    "pandas",
    "pathlib",
    "pyomo",
    "scipy",
    "threading",
)
# Annotations kept as strings (``from __future__ import annotations``, imports only for
# type checking) keep the short names these packages are imported under.
_SHORT = ("np", "pd", "nx", "pyo")
nitpick_ignore_regex = [
    (r"py:.*", rf"({'|'.join(_EXTERNAL)})(\..+)?"),
    (r"py:.*", rf"({'|'.join(_SHORT)})\..+"),
    (r"py:class", r"Path"),  # pathlib's, in annotations and docstrings
]

_REFERENCE = re.compile(r"^(\s*)\.\. \[(\w+)\]\s+(.*)$")


def _plain_references(lines: list[str]) -> None:
    """``.. [1] text`` (numpydoc References) as a plain ``[1] text`` line, and ``[1]_`` as ``[1]``.

    The package's docstrings list references without citing them in the text,
    and many objects on one page number theirs from 1: as footnotes they would
    warn (unreferenced, duplicate targets), so they are shown as text.
    """
    out: list[str] = []
    indent = None
    for line in lines:
        m = _REFERENCE.match(line)
        if m:
            indent = m.group(1)
            if out and out[-1].strip():
                out.append("")
            out.append(f"{indent}[{m.group(2)}] {m.group(3)}")
            continue
        if indent is not None and line.startswith(indent + " ") and line.strip():
            out[-1] += " " + line.strip()  # continuation of the reference
            continue
        indent = None
        out.append(re.sub(r"\[(\w+)\]_", r"[\1]", line))
    lines[:] = out


def _public_bases(app, name, obj, options, bases: list) -> None:
    """A class's private bases (``errors._Picklable``, a mixin) are not shown: nothing documents them."""
    bases[:] = [b for b in bases if not getattr(b, "__name__", "").startswith("_")]


def _process_docstring(app, what, name, obj, options, lines) -> None:
    if what == "module" and name.startswith("milp_topo.cli.commands."):
        # A command module's docstring is its --help text (plain text, not reStructuredText).
        lines[:] = ["::", ""] + ["   " + line for line in lines]
        return
    _plain_references(lines)


_PROSE_FIRST_LINE = re.compile(r"^[A-Z][a-z]+ [^:`]*:\s")


def _attribute_prose(app, what, name, obj, options, lines) -> None:
    """An attribute's doc comment that opens with prose and a colon is kept as prose.

    napoleon reads the first line of an attribute's (or property's) docstring as ``type: text``;
    the package's ``#:`` comments are sentences (``Seconds a scheduler has to
    send its handshake: ...``), whose words before the colon are no type.  Runs
    before napoleon (priority 400) to keep the lines, and after it to put them back.
    """
    if what in ("attribute", "data", "property") and lines and _PROSE_FIRST_LINE.match(lines[0]):
        _PROSE[name] = list(lines)


def _attribute_prose_back(app, what, name, obj, options, lines) -> None:
    """After napoleon (priority 600): the prose :func:`_attribute_prose` kept, put back as it was written."""
    if name in _PROSE:
        lines[:] = _PROSE.pop(name)
        _plain_references(lines)


_PROSE: dict[str, list[str]] = {}


def _public_bases(app, name, obj, options, bases) -> None:
    """A private base class (``_Picklable``) has no page: the ``Bases:`` line names the public ones only."""
    bases[:] = [b for b in bases if not getattr(b, "__name__", "").startswith("_")] or bases[:0]


def _preferred(names: list[str]) -> str | None:
    """Among documented names of one object, the one users import: the shortest path (``milp_topo.solve``).

    The public API is documented where users import it (``docs/api/public.rst``)
    and again where it is defined; a reference resolves to the public one when
    the object is the same (``None`` when two names of equal length remain).
    """
    if not names:
        return None
    ranked = sorted(names, key=lambda full: full.count("."))
    if len(ranked) > 1 and ranked[0].count(".") == ranked[1].count("."):
        return None
    return ranked[0]


def _documented_as(env, target: str, reftype: str) -> str | None:
    """The one documented name that ``target`` means, or ``None`` (none, or more than one).

    Two ways a correct reference misses Sphinx's exact lookup:

    - a name the package re-exports (``milp_topo.solve``, ``milp_topo.METHODS``,
      ``milp_topo.exact.milp.build_model``): documented once, where it is defined;
      the reference is resolved to the documented name that is the same object;
    - a short name (``Instance``, ``Deadline``, ``simulate.simulate``): in a
      docstring's types, in a signature whose annotations name a class imported only
      for type checking, or in the text of a module that imports it.  Resolved as
      Sphinx resolves ``.name`` (a unique documented name ending in it).

    A name matching nothing, or more than one object, stays unresolved: an error.
    """
    domain = env.get_domain("py")
    head, _, name = target.rpartition(".")
    if head.startswith("milp_topo"):
        try:
            obj = getattr(importlib.import_module(head), name)
        except (ImportError, AttributeError):
            return None
        same = [full for full in domain.objects if full.endswith("." + name) and _object(full) is obj]
        return _preferred(same)
    matches = domain.find_obj(env, None, None, target, reftype, 1)
    if not matches and reftype == "class":  # as Sphinx does: a type alias is documented as data
        matches = domain.find_obj(env, None, None, target, "data", 1)
    if len(matches) > 1:  # one object documented twice (public and defined) is no ambiguity
        objects = {id(_object(full)) for full, _ in matches}
        return _preferred([full for full, _ in matches]) if len(objects) == 1 else None
    return matches[0][0] if matches else None


def _one_object_once(find_obj):
    """Sphinx's ``PythonDomain.find_obj``, where one object documented twice is one match.

    The public API is documented where users import it (``milp_topo.Instance``,
    ``docs/api/public.rst``) and where it is defined: a short reference
    (``Instance`` in an annotation) then matches both names of the same class.
    Such matches are one target, the public name (:func:`_preferred`); matches
    of different objects stay ambiguous, as Sphinx reports them.
    """

    def find(self, env, modname, classname, name, type, searchmode=0):  # noqa: A002  (Sphinx's signature)
        matches = find_obj(self, env, modname, classname, name, type, searchmode)
        if len(matches) > 1 and len({id(_object(full)) for full, _ in matches}) == 1:
            best = _preferred([full for full, _ in matches])
            if best is not None:
                return [m for m in matches if m[0] == best]
        return matches

    return find


def _object(full: str):
    """The Python object of a documented dotted name (``None`` if it cannot be imported)."""
    parts = full.split(".")
    for cut in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr, None)
        return obj
    return None


def _member_of_public(env, node) -> str | None:
    """A member named in a public class's docstring (``:attr:`root``` in ``milp_topo.Evaluation``).

    The public page documents a class without its members; a member its
    docstring names is the defining class's (``milp_topo.core.tree.evaluate.Evaluation.root``).
    """
    cls = node.get("py:class")
    if node.get("py:module") != "milp_topo" or not cls or "." in node["reftarget"]:
        return None
    obj = getattr(milp_topo, cls.split(".")[0], None)
    full = f"{getattr(obj, '__module__', '')}.{getattr(obj, '__qualname__', '')}.{node['reftarget']}"
    return full if full in env.get_domain("py").objects else None


def _missing_reference(app, env, node, contnode):
    """Resolve a re-exported or short name of the package (:func:`_documented_as`); else leave it.

    A type variable of the package (``T`` in ``Callable[[T], R]``) has no page of
    its own: its name is shown as text.
    """
    if node.get("refdomain") != "py":
        return None
    if node["reftarget"].startswith("milp_topo.") and isinstance(_object(node["reftarget"]), typing.TypeVar):
        return contnode
    full = _documented_as(env, node["reftarget"], node["reftype"]) or _member_of_public(env, node)
    if full is None:
        return None
    entry = env.get_domain("py").objects[full]
    title = contnode.astext()
    from sphinx.util.nodes import make_refnode

    return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, title)


def setup(app):
    from sphinx.domains.python import PythonDomain

    PythonDomain.find_obj = _one_object_once(PythonDomain.find_obj)
    app.connect("autodoc-process-docstring", _attribute_prose, priority=400)
    app.connect("autodoc-process-docstring", _process_docstring)
    app.connect("autodoc-process-docstring", _attribute_prose_back, priority=600)
    app.connect("autodoc-process-bases", _public_bases)
    app.connect("missing-reference", _missing_reference)
    app.connect("autodoc-process-bases", _public_bases)
