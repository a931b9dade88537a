"""The package's floors: no import circle, and the paper's track never imports the work beyond it.

The imports are read from the source (ast), not run: every ``import`` and ``from ... import``
of every module counts, those inside functions too (a lazy import is a dependency all the same).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent / "flexarm"

#: The paper's track (notebooks 01-06 and 08): the arm, its record, the ARX and NARX models,
#: their validation, the PID and the figures and report of the paper.
PAPER = {"params", "fd", "modes", "signals", "datasets", "arx", "narx_kernel", "narx", "validation", "pid",
         "report", "diagrams", "plotting",
         # the arm's drive (friction, backlash, dead zone; all off on the paper's track): fd
         # steps it with the FD arm, so it lives on the arm's floor
         "drive", "_drive_kernel",
         # the one order-selection result type and loop, which the paper's ARX selection and
         # ident's both build on
         "_order_selection"}
#: The work beyond it (notebooks 09-10): lab records and the linear estimators, the FD arm in a
#: digital loop, vibration control and the studies that compose them.
BEYOND = {"ident", "arm_loop", "vibration", "studies"}
#: The top floor, which may import both: the explorer (notebook 07) shows the paper's models and,
#: in its lab tab, the FD arm in the digital loop with vibration's designs.
TOP = {"widgets"}
#: Plumbing any floor may use: checks, errors, the compile-once helper, the disk cache, where
#: files live, the savers, the run naming and the runner.
PLUMBING = {"_checks", "_compile", "_progress", "cache", "errors", "paths", "files", "runs", "workbook"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(base: str, name: str, modules: set[str]) -> str:
    """``base.name`` when that is a module (``from pkg import submodule``), else ``base``."""
    full = f"{base}.{name}"
    return full if full in modules else base


def _from_base(node: ast.ImportFrom, package: str) -> str:
    """The absolute module a ``from ... import`` in ``package`` reads from."""
    if not node.level:
        return node.module or ""
    parts = package.split(".")[: len(package.split(".")) - node.level + 1]
    return ".".join(parts + ([node.module] if node.module else []))


def import_graph() -> dict[str, set[str]]:
    """Module -> the flexarm modules it imports."""
    paths = {_module_name(p): p for p in ROOT.rglob("*.py")}
    modules = set(paths)
    graph = {}
    for mod, path in paths.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name.split(".")[0] == "flexarm")
            elif isinstance(node, ast.ImportFrom):
                base = _from_base(node, package)
                if base.split(".")[0] == "flexarm":
                    deps.update(_resolve(base, a.name, modules) for a in node.names)
        unknown = {d for d in deps if d not in modules}
        assert not unknown, f"{mod} imports modules that do not exist: {unknown}"
        graph[mod] = deps - {mod}
    return graph


def unit(module: str) -> str:
    """The floor plan's unit of a module: its top-level module or subpackage (``flexarm.narx``)."""
    parts = module.split(".")
    return ".".join(parts[:2])


def unit_graph(graph):
    units = {}
    for mod, deps in graph.items():
        units.setdefault(unit(mod), set()).update(unit(d) for d in deps if unit(d) != unit(mod))
    return units


def circles(graph) -> list[frozenset]:
    """The strongly connected components of more than one node (Tarjan's algorithm)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(frozenset(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


GRAPH = import_graph()
UNITS = unit_graph(GRAPH)


def test_the_walker_sees_known_imports():
    # a check of the walker itself, on imports the package cannot do without
    assert "flexarm.narx_kernel" in GRAPH["flexarm.pid.loops"]
    assert "flexarm.narx._model" in GRAPH["flexarm.narx._training"]
    assert "flexarm.arm_loop" in GRAPH["flexarm.ident._experiment"]  # inside a function
    assert "flexarm.ident" in UNITS["flexarm.vibration"]


def test_circles_are_found():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [frozenset("abc")]
    assert circles({"a": {"b"}, "b": set()}) == []


def test_every_unit_has_a_floor():
    named = PAPER | BEYOND | TOP | PLUMBING
    units = {u.removeprefix("flexarm.") for u in UNITS if u != "flexarm"}
    assert units == named, f"unclassified: {sorted(units - named)}, gone: {sorted(named - units)}"


def test_no_import_circle_between_modules():
    found = [c for c in circles(GRAPH)]
    assert not found, f"import circles: {[sorted(c) for c in found]}"


def test_no_import_circle_between_packages():
    found = [c for c in circles(UNITS)]
    assert not found, f"import circles: {[sorted(c) for c in found]}"


@pytest.mark.parametrize("name", sorted(PAPER))
def test_the_paper_track_imports_nothing_beyond_it(name):
    deps = {d.removeprefix("flexarm.") for d in UNITS[f"flexarm.{name}"]}
    assert deps <= PAPER | PLUMBING, f"{name} imports {sorted(deps - PAPER - PLUMBING)}"


@pytest.mark.parametrize("name", sorted(BEYOND | PLUMBING))
def test_nothing_below_imports_the_top_floor(name):
    deps = {d.removeprefix("flexarm.") for d in UNITS[f"flexarm.{name}"]}
    assert not deps & TOP, f"{name} imports {sorted(deps & TOP)}"


def test_plumbing_imports_only_plumbing():
    for name in PLUMBING:
        deps = {d.removeprefix("flexarm.") for d in UNITS[f"flexarm.{name}"]}
        assert deps <= PLUMBING, f"{name} imports {sorted(deps - PLUMBING)}"


def test_the_package_lazily_offers_every_public_unit():
    import flexarm

    names = {u.removeprefix("flexarm.") for u in UNITS if u != "flexarm"}
    public = {n for n in names if not n.startswith("_")}
    assert flexarm._SUBMODULES | {"params"} == public  # params: imported by the package itself


def private_reaches(mod: str, source: str, package: str, modules: set[str]) -> list[str]:
    """Where module ``mod`` reaches into another module's private names: ``from x import _name``,
    ``x._name`` on an imported flexarm module, or a private module imported from outside its own
    package. A helper two modules need is public, or lives with a plain name in a shared private
    module (``_checks``, ``ident._core``, ``vibration._common``)."""

    def private(name):
        return name.startswith("_") and not name.startswith("__")

    found, bound = [], {}
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            base = _from_base(node, package)
            if base.split(".")[0] != "flexarm":
                continue
            for a in node.names:
                target = _resolve(base, a.name, modules)
                if target != base:  # a module
                    bound[a.asname or a.name] = target
                    if private(a.name) and base != package:
                        found.append(f"{mod}:{node.lineno} imports the private module {target}")
                elif private(a.name):
                    found.append(f"{mod}:{node.lineno} imports {a.name} from {base}")
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] != "flexarm":
                    continue
                if a.asname:
                    bound[a.asname] = a.name
                parent, _, last = a.name.rpartition(".")
                if private(last) and parent != package:
                    found.append(f"{mod}:{node.lineno} imports the private module {a.name}")
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and private(node.attr):
            if node.value.id in bound and node.value.id != "flexarm":
                found.append(f"{mod}:{node.lineno} reads {bound[node.value.id]}.{node.attr}")
    return found


def test_the_private_reach_walker_sees_one():
    modules = {"flexarm", "flexarm.a", "flexarm.a._x", "flexarm.a._y", "flexarm.b"}
    src = "from ._x import helper, _secret\nfrom . import _y\nfrom .. import b\nb._hidden()\n"
    assert private_reaches("flexarm.a._z", src, "flexarm.a", modules) == [
        "flexarm.a._z:1 imports _secret from flexarm.a._x",
        "flexarm.a._z:4 reads flexarm.b._hidden",
    ]
    outside = "from .a import _x\n"
    assert private_reaches("flexarm.b", outside, "flexarm", modules) == [
        "flexarm.b:1 imports the private module flexarm.a._x"
    ]


def test_no_module_reaches_into_another_modules_private_names():
    modules = set(GRAPH)
    found = []
    for path in sorted(ROOT.rglob("*.py")):
        mod = _module_name(path)
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        found += private_reaches(mod, path.read_text(), package, modules)
    assert not found, "\n".join(found)
