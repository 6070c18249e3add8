"""Imports run one way: format ← gridworld ← gridworld_files (issue 14 item 5), and no
module of crawlerlib is part of an import circle.

gridworld.py used to import gridworld_files inside ``save``/``load`` while
gridworld_files imported gridworld: the project's one import circle; crawler.py and
crawler_files.py, and the continuous problems and their pictures, did the same with
imports inside functions. These tests read every import statement (also those inside
functions), and import gridworld.py alone in a fresh interpreter.
"""

import ast
import subprocess
import sys
from pathlib import Path

import crawlerlib

PACKAGE = Path(crawlerlib.__file__).parent
GRID_MODULES = ["gridworld", "gridworld_files", "gridworld_format", "grid_env", "model", "recorded"]


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The crawlerlib modules ``path`` names in any import statement, at any depth."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                kept = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(kept + ([base] if base else []))
            targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        found |= {t for t in targets if t in modules and t != name}
    return found


def _graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    return {name: _imports(path, set(files)) for name, path in files.items()}


def _reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        for nxt in graph[todo.pop()] - seen:
            seen.add(nxt)
            todo.append(nxt)
    return seen


def test_the_import_reader_sees_imports_inside_functions():
    source = PACKAGE / "worlds" / "gridworld_files.py"
    graph_of_files = _imports(source, {"crawlerlib.worlds.gridworld", "crawlerlib.worlds.gridworld_format"})
    assert graph_of_files == {"crawlerlib.worlds.gridworld", "crawlerlib.worlds.gridworld_format"}
    # the editor imports gridworld_files inside its load() and save() methods
    assert "crawlerlib.worlds.gridworld_files" in _graph()["crawlerlib.ui.editor"]


def test_no_grid_world_module_is_part_of_an_import_circle():
    graph = _graph()
    for short in GRID_MODULES:
        name = f"crawlerlib.worlds.{short}"
        assert name not in _reachable(graph, name), f"{name} imports itself through other modules"


def test_no_module_of_the_package_is_part_of_an_import_circle():
    graph = _graph()
    assert "crawlerlib.worlds.crawler_files" in graph["crawlerlib.worlds.crawler"]  # the reader sees it
    circles = sorted(name for name in graph if name in _reachable(graph, name))
    assert circles == [], f"these modules import themselves through others: {circles}"


def test_gridworld_does_not_import_the_files_module_at_all():
    reached = _reachable(_graph(), "crawlerlib.worlds.gridworld")
    assert "crawlerlib.worlds.gridworld_files" not in reached
    assert "crawlerlib.worlds.gridworld_format" in reached  # the formats, over arrays


_ALONE = """
import sys, types
from pathlib import Path
package = types.ModuleType("crawlerlib")  # without crawlerlib/__init__.py, which imports everything
package.__path__ = [{package!r}]
sys.modules["crawlerlib"] = package
from crawlerlib.worlds.gridworld import GridWorld
world = GridWorld(2, 3, terminals=["C1"], slip=0.25)
world.set_wall("A0", "RIGHT")
path = world.save(Path({folder!r}) / "w.gridworld")
again = GridWorld.load(path)
assert again.walls[0, 0, 3] and again.terminal[1, 2] and again.slip == 0.25
print(sorted(m for m in sys.modules if m.startswith("crawlerlib.")))
"""


def test_gridworld_imports_alone_and_saves_and_loads_without_the_files_module(tmp_path):
    code = _ALONE.format(package=str(PACKAGE), folder=str(tmp_path))
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    loaded = result.stdout
    assert "crawlerlib.worlds.gridworld_format" in loaded
    for module in ("gridworld_files", "crawler", "recorded"):
        assert f"crawlerlib.worlds.{module}'" not in loaded
    assert "crawlerlib.ui" not in loaded and "crawlerlib.learning" not in loaded
