"""The architecture holds: layers, no import cycles, the registry, the method contract.

``models/architecture.md`` describes the layers; these tests keep the code to it.
"""

from __future__ import annotations

import ast
import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import milp_topo
from milp_topo.errors import MilpTopoError, OptionError
from milp_topo.generators.paper_instances import paper_instance
from milp_topo.registry import METHODS

PACKAGE = Path(milp_topo.__file__).parent

PAGE = PACKAGE.parent / "models" / "architecture.md"


def _layer_table() -> dict[str, tuple[str, str]]:
    """The page's layer table: part -> (what it holds, what it may import), as written."""
    text = PAGE.read_text()
    section = text[text.index("## Layers") :]
    section = section[: section.index("\n## ", 1)]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 3 or not cells[0].startswith("`"):
            continue
        part = cells[0].strip("`").removesuffix("/").removesuffix(".py")
        rows[part] = (cells[1], cells[2])
    return rows


def _parts_on_disk() -> set[str]:
    """Top-level modules and packages of milp_topo (directories without Python files are data)."""
    parts = {p.stem for p in PACKAGE.glob("*.py")}
    parts |= {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    return parts


def _allowed() -> dict[str, set[str]]:
    """Part -> the parts it may import (itself included), from the page's last column."""
    rows = _layer_table()
    out = {}
    for part, (_, may) in rows.items():
        if may == "everything":
            out[part] = set(rows)
            continue
        listed = re.sub(r"\([^)]*\)", "", may)  # parenthesised text says why, it lists nothing
        names = {n.removesuffix("/").removesuffix(".py") for n in re.findall(r"`([^`]+)`", listed)}
        unknown = names - set(rows)
        assert not unknown, f"architecture.md: {part} may import unknown parts {sorted(unknown)}"
        assert may == "nothing" or names, f"architecture.md: cannot read what {part} may import: {may!r}"
        out[part] = names | {part}
    return out


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, module: str | None = None) -> list[tuple[str, bool]]:
    """``(imported module, at module level?)`` for every import of the file, resolved to absolute names.

    Every import statement counts: at module level, inside functions (lazy) and
    under ``if TYPE_CHECKING:`` (type-only).  ``module``: the file's module name
    (default: from its place in the package).
    """
    module = module or _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text())
    top_level = {id(node) for node in tree.body}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, id(node) in top_level) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.startswith("milp_topo"):
                # "from . import x" may name a submodule: record both the package and the submodule.
                out.append((name, id(node) in top_level))
                for alias in node.names:
                    candidate = f"{name}.{alias.name}"
                    if _exists(candidate):
                        out.append((candidate, id(node) in top_level))
    return [(name, top) for name, top in out if name.startswith("milp_topo")]


def _exists(module: str) -> bool:
    rel = Path(*module.split(".")[1:])
    return (PACKAGE / rel).with_suffix(".py").exists() or (PACKAGE / rel / "__init__.py").exists()


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def test_the_page_names_every_part_and_every_core_module():
    rows = _layer_table()
    assert set(rows) == _parts_on_disk(), (
        f"architecture.md's layer table: missing {sorted(_parts_on_disk() - set(rows))}, "
        f"extra {sorted(set(rows) - _parts_on_disk())}"
    )
    holds = rows["core"][0]
    missing = [
        p.relative_to(PACKAGE / "core").as_posix()
        for p in sorted((PACKAGE / "core").rglob("*.py"))
        if p.stem != "__init__" and f"`{p.stem}`" not in holds
    ]
    for package in sorted(p.parent for p in (PACKAGE / "core").glob("*/__init__.py")):
        assert f"`{package.name}/`" in holds, f"architecture.md does not name the core subpackage {package.name}/"
    assert not missing, f"architecture.md does not name these core modules: {missing}"


@pytest.mark.parametrize("module", MODULES)
def test_every_import_respects_the_layers(module):
    allowed = _allowed()
    mine = _part(module)
    assert mine in allowed, f"{module}: part {mine!r} has no row in architecture.md's layer table"
    bad = []
    for target, _ in _imports(MODULES[module]):
        target_part = "__init__" if target == "milp_topo" else _part(target)
        if target_part not in allowed[mine]:
            bad.append(f"{module} ({mine}) imports {target} ({target_part})")
    assert not bad, "\n".join(bad)


def test_no_import_cycle_inside_the_package():
    graph = {m: set() for m in MODULES}
    for module, path in MODULES.items():
        for target, _ in _imports(path):
            if target in graph and target != module:
                graph[module].add(target)
    # A package's __init__ importing its own submodules is not a cycle of ideas; drop parent -> child edges.
    for module in graph:
        graph[module] = {t for t in graph[module] if not t.startswith(module + ".")}
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                cycle = path[path.index(t) :] + [t]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        path.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_the_cycle_check_sees_lazy_and_type_only_imports(tmp_path):
    """The walk finds imports inside functions and under TYPE_CHECKING, which a cycle through them needs."""
    code = (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from .b import B\n"
        "def f():\n    from ..core.tree import parent_array\n"
    )
    probe = tmp_path / "probe.py"
    probe.write_text(code)
    found = {name for name, _ in _imports(probe, "milp_topo.plan.probe")}
    assert {"milp_topo.plan.b", "milp_topo.core.tree", "milp_topo.core.tree.parent_array"} <= found


def test_the_core_reaches_the_presentation_only_lazily():
    """``core`` may import ``present`` for its readable forms, from inside a function only."""
    eager = [
        f"{m} imports {target} at module level"
        for m, path in MODULES.items()
        if _part(m) == "core"
        for target, top_level in _imports(path)
        if _part(target) == "present" and top_level
    ]
    assert not eager, eager


def _private_imports(path: Path, module: str | None = None) -> list[str]:
    """``module.name`` for every private name (``_x``) the file imports from another module of the package."""
    module = module or _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = package.split(".")
            source = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
        else:
            source = node.module or ""
        if source.startswith("milp_topo") and source != module:
            out += [f"{source}.{a.name}" for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    return out


def test_no_module_imports_a_private_name_of_another():
    found = [f"{m} imports {name}" for m, path in MODULES.items() for name in _private_imports(path)]
    assert not found, "\n".join(found)


def test_the_private_name_check_sees_relative_imports(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("from ..core.tree.cost import _secret, public\nfrom .x import __version__\n")
    assert _private_imports(probe, "milp_topo.plan.probe") == ["milp_topo.core.tree.cost._secret"]


def test_no_module_is_over_600_lines():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text().splitlines())) > 600}
    assert not long, long


def test_highspy_is_imported_by_the_highs_bridge_only():
    users = sorted(
        m for m, p in MODULES.items() if any(t == "highspy" or t.startswith("highspy.") for t in _all_imports(p))
    )
    assert users == ["milp_topo.exact.milp.highs"], users


def _all_imports(path: Path) -> set[str]:
    """Every module an import statement of the file names (any package, any depth)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.add(node.module)
    return out


# The dispatcher and the layers above it turn a user's time limit into a Deadline.
ABOVE_THE_DISPATCHER = ("milp_topo.dispatch", "milp_topo.cli", "milp_topo.experiments")


def _optional_deadlines(path: Path) -> list[str]:
    """Functions of the file whose ``deadline`` parameter defaults to None or is typed ``Deadline | None``."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        args = node.args
        positional = args.posonlyargs + args.args
        defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
        pairs = list(zip(positional, defaults, strict=True)) + list(zip(args.kwonlyargs, args.kw_defaults, strict=True))
        for arg, default in pairs:
            if arg.arg != "deadline":
                continue
            none_default = isinstance(default, ast.Constant) and default.value is None
            note = ast.unparse(arg.annotation) if arg.annotation is not None else ""
            optional = "Deadline" in note and ("None" in note or "Optional" in note)
            default_text = ast.unparse(default) if default is not None else "none"
            if none_default or optional:
                out.append(
                    f"{path.name}:{node.lineno} {node.name}(deadline: {note or 'unannotated'}, default {default_text})"
                )
    return out


def test_the_deadline_check_finds_an_optional_deadline(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text(
        "def a(x, deadline=None): ...\n"
        "def b(*, deadline: Deadline | None = Deadline.never()): ...\n"
        "def c(deadline: 'Optional[Deadline]'): ...\n"
        "def d(*, deadline: Deadline = NEVER): ...\n"
    )
    assert [line.split()[1].split("(")[0] for line in _optional_deadlines(probe)] == ["a", "b", "c"]


def test_one_clock_below_the_dispatcher():
    bad = []
    for module, path in MODULES.items():
        if not module.startswith(ABOVE_THE_DISPATCHER):
            bad += [f"{module}: {line}" for line in _optional_deadlines(path)]
    assert not bad, "\n".join(bad)


def _closure(start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        m = todo.pop()
        if m in seen or m not in MODULES:
            continue
        seen.add(m)
        todo += [t for t, _ in _imports(MODULES[m])]
    return seen


@pytest.mark.parametrize("certifier", ["milp_topo.exact.bnb", "milp_topo.exact.bruteforce"])
def test_the_certifiers_are_independent_of_the_milp_and_the_heuristics(certifier):
    """bnb and brute force certify the MILP: they share neither its code, its bounds, nor the heuristics' state."""
    reach = set()
    for m in [m for m in MODULES if m == certifier or m.startswith(certifier + ".")]:
        reach |= _closure(m)
    forbidden = [
        m
        for m in reach
        if m.startswith(
            ("milp_topo.exact.milp", "milp_topo.heuristics", "milp_topo.core.tree.state", "milp_topo.core.bounds")
        )
    ]
    assert not forbidden, forbidden


def test_methods_are_listed_right_after_import_without_loading_pyomo():
    code = (
        "import json, sys, milp_topo; "
        "print(json.dumps([list(milp_topo.METHODS), sorted(m for m in sys.modules if m.split('.')[0] in "
        "('pyomo', 'highspy', 'pandas', 'matplotlib', 'scipy'))]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    methods, heavy = json.loads(out)
    assert methods == list(METHODS) and {"milp", "bnb", "brute", "greedy", "paper-bnb", "local"} <= set(methods)
    assert heavy == []


@pytest.mark.parametrize("method", list(METHODS))
def test_every_method_rejects_an_unknown_option_the_same_way(method):
    inst = paper_instance(5, 0, 2)
    with pytest.raises(OptionError) as info:
        milp_topo.solve(inst, method=method, no_such_option=1)
    assert str(info.value).startswith(f"option 'no_such_option': method '{method}' takes no option 'no_such_option'")
    assert isinstance(info.value, MilpTopoError) and isinstance(info.value, ValueError)


@pytest.mark.parametrize("method", list(METHODS))
def test_every_registry_entry_matches_its_function(method):
    spec = METHODS[method]
    params = inspect.signature(spec.load()).parameters
    names = list(params)
    assert names[:2] == ["instance", "root"], names
    for required in ("deadline", "seed"):
        assert params[required].kind is inspect.Parameter.KEYWORD_ONLY, (method, required)
    declared = {n for n, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY} - {"deadline", "seed"}
    assert declared == set(spec.options), (
        f"{method}: function takes {sorted(declared)}, registry {sorted(spec.options)}"
    )
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()), (
        "methods take declared options only"
    )


def test_method_modules_never_import_the_dispatcher():
    for method, spec in METHODS.items():
        module = spec.target.partition(":")[0]
        assert "milp_topo.dispatch" not in _closure(module), method


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"time_limit": 0}, OptionError, "time_limit: expected a positive, finite number of seconds, got 0"),
        ({"time_limit": -1}, OptionError, "got -1"),
        ({"time_limit": float("nan")}, OptionError, "got nan"),
        ({"time_limit": "10"}, OptionError, "got '10'"),
        ({"time_limit": True}, OptionError, "got True"),
        ({"seed": -1}, OptionError, "seed: expected a non-negative integer, got -1"),
        ({"seed": 1.5}, OptionError, "got 1.5"),
        ({"method": "simplex"}, OptionError, "method: unknown method 'simplex' \\(available: milp, bnb"),
        ({"method": "milp", "threads": 0}, OptionError, "threads' of method 'milp': must be at least 1, got 0"),
        ({"method": "local", "swaps": "yes"}, OptionError, "swaps' of method 'local': expected true or false"),
    ],
)
def test_solve_checks_its_arguments_at_the_door(kwargs, error, match):
    with pytest.raises(error, match=match):
        milp_topo.solve(paper_instance(5, 0, 2), **kwargs)


@pytest.mark.parametrize("bad", [None, {"nodes": [1]}, "instances/paper_example.json", 3])
def test_solve_refuses_what_is_not_an_instance(bad):
    with pytest.raises(TypeError, match="solve\\(\\) needs an Instance"):
        milp_topo.solve(bad)


def test_public_results_name_nodes_by_id():
    inst = milp_topo.read_instance("instances/paper_example.json")
    sol = milp_topo.solve(inst)
    ev = sol.evaluation
    assert sol.root == ev.root == "A" and isinstance(ev.root_index, int)
    assert ev.moving == ["D", "E"]
    tight = inst.with_budgets({"E": 3})
    bad = milp_topo.evaluate(tight, ev.parent)
    assert [(v.node, v.hops, v.budget) for v in bad.violations] == [("E", 4, 3)]


def test_the_worked_example_runs(tmp_path, monkeypatch):
    """models/architecture.md's method example, run as written: its code and its registry entry."""
    import re
    import types

    from milp_topo import registry
    from milp_topo.registry import MethodSpec, Option

    text = (PACKAGE.parent / "models" / "architecture.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    module_code, entry_code = blocks[0], blocks[1]
    assert len(module_code.strip().splitlines()) <= 45
    module = types.ModuleType("milp_topo.heuristics.sample")
    module.__package__ = "milp_topo.heuristics"
    exec(compile(module_code, "architecture.md", "exec"), module.__dict__)
    monkeypatch.setitem(sys.modules, "milp_topo.heuristics.sample", module)
    spec = eval(entry_code.strip().rstrip(","), {"MethodSpec": MethodSpec, "Option": Option})
    monkeypatch.setitem(registry.METHODS._specs, "sample", spec)
    inst = paper_instance(7, 3, 3)
    sol = milp_topo.solve(inst, method="sample", seed=1, tries=50)
    assert sol.evaluation.feasible and sol.objective <= sol.initial_objective
    with pytest.raises(OptionError, match="tries' of method 'sample': must be at least 1"):
        milp_topo.solve(inst, method="sample", tries=0)
    with pytest.raises(OptionError, match="method 'sample' takes no option 'depth'"):
        milp_topo.solve(inst, method="sample", depth=3)
