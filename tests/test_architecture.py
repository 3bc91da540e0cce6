"""The core stays pure: kinematics/ imports numpy, scipy and the standard library, never a GUI.

trimesh is allowed in one place only, lazily: ``MeshObject.from_file`` in ``grasp.py`` reads
mesh files with it (as ``figures.py`` alone imports matplotlib, lazily, to write figures)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

KINEMATICS = Path(__file__).resolve().parent.parent / "kinematics"

#: Imports the core may never make (anywhere in kinematics/, at any depth of a function).
FORBIDDEN = ("viser", "app", "yourdfpy", "websockets")
#: Packages the core may import only lazily, in one named function: top-level package ->
#: {module file: function name}. Importing the core must not load them.
LAZY_ONLY = {"trimesh": {"grasp.py": "from_file"}, "matplotlib": {"figures.py": None}}
#: The one module allowed to use matplotlib (lazily, for writing figure files).
MATPLOTLIB_ALLOWED = {"figures.py"}


def _imported_modules(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
    return found


def _imports_by_function(path: Path) -> list[tuple[int, str, str | None]]:
    """(line, module, name of the innermost enclosing function or None) of every import."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found: list[tuple[int, str, str | None]] = []

    def visit(node: ast.AST, function: str | None) -> None:
        for child in ast.iter_child_nodes(node):
            inner = (
                child.name
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
                else function
            )
            if isinstance(child, ast.Import):
                found.extend((child.lineno, alias.name, function) for alias in child.names)
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                found.append((child.lineno, child.module, function))
            visit(child, inner)

    visit(tree, None)
    return found


@pytest.mark.parametrize("path", sorted(KINEMATICS.rglob("*.py")), ids=lambda p: p.name)
def test_kinematics_module_imports_no_gui(path: Path) -> None:
    for line, module, function in _imports_by_function(path):
        top = module.split(".")[0]
        assert top not in FORBIDDEN, f"{path.name}:{line} imports {module}"
        if top == "matplotlib":
            assert path.name in MATPLOTLIB_ALLOWED, f"{path.name}:{line} imports matplotlib"
        if top in LAZY_ONLY:
            allowed = LAZY_ONLY[top]
            assert path.name in allowed, f"{path.name}:{line} imports {module}"
            wanted = allowed[path.name]
            assert function is not None and (wanted is None or function == wanted), (
                f"{path.name}:{line} imports {module} outside "
                f"{wanted or 'a function'} (it must be imported lazily there)"
            )


def test_the_lazy_import_rule_catches_a_top_level_trimesh_import(tmp_path: Path) -> None:
    """The rule above fails for trimesh imported at module level or in another function."""
    probe = tmp_path / "grasp.py"
    probe.write_text("import trimesh\n\ndef f():\n    import trimesh\n")
    imports = _imports_by_function(probe)
    assert imports == [(1, "trimesh", None), (4, "trimesh", "f")]


def test_importing_the_core_loads_no_gui_package() -> None:
    """Importing every core module in a fresh interpreter pulls in neither viser nor app."""
    modules = sorted(
        f"kinematics.{p.stem}" for p in KINEMATICS.glob("*.py") if p.stem != "__init__"
    )
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}:\n"
        "    importlib.import_module(name)\n"
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN + tuple(LAZY_ONLY)!r}]\n"
        "print(','.join(sorted(bad)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=KINEMATICS.parent,
    )
    assert out.stdout.strip() == "", f"the core imported: {out.stdout.strip()}"


def test_ruff_rejects_a_gui_import_in_the_core() -> None:
    """The lint rule in pyproject.toml flags `import viser` in kinematics/ (not in app/)."""
    ruff = [sys.executable, "-m", "ruff", "check", "--no-cache", "--select", "TID251"]
    source = "import viser\nfrom app import server\n\nprint(viser, server)\n"
    core = subprocess.run(
        [*ruff, "--stdin-filename", "kinematics/_probe.py", "-"],
        input=source,
        capture_output=True,
        text=True,
        cwd=KINEMATICS.parent,
    )
    assert core.returncode != 0
    assert "TID251" in core.stdout and "`viser` is banned" in core.stdout, core.stdout
    assert "`app` is banned" in core.stdout, core.stdout
    allowed = subprocess.run(
        [*ruff, "--stdin-filename", "app/_probe.py", "-"],
        input=source,
        capture_output=True,
        text=True,
        cwd=KINEMATICS.parent,
    )
    assert allowed.returncode == 0, allowed.stdout


def test_no_two_core_modules_import_each_other() -> None:
    """The core's import graph (function-level imports included) has no cycle: a model knows
    nothing of what is built on it (issue 7: the params and the model imported each other)."""
    graph: dict[str, set[str]] = {}
    for path in KINEMATICS.glob("*.py"):
        name = path.stem
        graph[name] = {
            module.split(".")[1]
            for _, module in _imported_modules(path)
            if module.startswith("kinematics.") and module.count(".") == 1
        }
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):  # from kinematics import x
            if isinstance(node, ast.ImportFrom) and node.module == "kinematics":
                graph[name] |= {alias.name for alias in node.names}
    state: dict[str, int] = {}

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycle = " -> ".join([*trail[trail.index(nxt) :], nxt])
                raise AssertionError(f"import cycle in kinematics/: {cycle}")
            if nxt in graph and state.get(nxt) is None:
                visit(nxt, [*trail, nxt])
        state[node] = 2

    for node in sorted(graph):
        if state.get(node) is None:
            visit(node, [node])
