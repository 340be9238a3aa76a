"""The import contracts of pyproject.toml ([tool.importlinter]): layers channels -> navsim -> algorithms ->
paper_figures -> cli, and learners independent of one another. A wrong arrow, lazy or not, fails here; so does an
import circle between two modules, inside a package too (the circle finder of the before-stop hook)."""

from __future__ import annotations

import ast
import collections
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOPS = ("channels", "navsim", "algorithms", "paper_figures", "cli")


def test_import_contracts_are_kept():
    command = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    result = subprocess.run([command, "--config", str(ROOT / "pyproject.toml")], cwd=ROOT, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "2 kept, 0 broken" in result.stdout


def _modules(root: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the top-level packages under ``root``."""
    mods = {}
    for top in TOPS:
        for f in sorted((root / top).rglob("*.py")):
            mods[".".join(f.relative_to(root).with_suffix("").parts).removesuffix(".__init__")] = f
    return mods


def import_graph(root: Path) -> dict[str, set[str]]:
    """Module -> the modules it imports anywhere in its file (function-level imports included); an import of a
    package by its own submodule, or of a submodule by its package, is left out."""
    mods = _modules(root)
    edges: dict[str, set[str]] = collections.defaultdict(set)
    for m, f in mods.items():
        for node in ast.walk(ast.parse(f.read_text(), filename=str(f))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:  # also `from pkg import mod`
                names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            else:
                continue
            for target in names:
                while target and target not in mods:
                    target = target.rpartition(".")[0]
                if target and target != m and not (m.startswith(target + ".") or target.startswith(m + ".")):
                    edges[m].add(target)
    for m in mods:
        edges.setdefault(m, set())
    return edges


def find_circles(edges: dict[str, set[str]]) -> list[str]:
    """One ``a -> b -> ... -> a`` line per circle met by a depth-first walk (each set of modules once)."""
    state: dict[str, int] = {}
    seen: set[frozenset[str]] = set()
    circles: list[str] = []

    def walk(u: str, stack: list[str]) -> None:
        state[u] = 1
        stack.append(u)
        for v in sorted(edges.get(u, ())):
            if state.get(v) == 1:
                circle = stack[stack.index(v):]
                if frozenset(circle) not in seen:
                    seen.add(frozenset(circle))
                    circles.append(" -> ".join([*circle, v]))
            elif not state.get(v):
                walk(v, stack)
        stack.pop()
        state[u] = 2

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10_000))
    try:
        for m in sorted(edges):
            if not state.get(m):
                walk(m, [])
    finally:
        sys.setrecursionlimit(limit)
    return circles


def test_finder_reports_a_circle_lazy_or_not_and_spares_a_package_and_its_submodules(tmp_path: Path) -> None:
    pkg = tmp_path / "navsim" / "demo"
    pkg.mkdir(parents=True)
    (tmp_path / "navsim" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("from navsim.demo.a import f\n")  # package -> its submodule: no circle
    (pkg / "a.py").write_text("import navsim.demo.b\n\ndef f():\n    from navsim.demo import a\n")
    (pkg / "b.py").write_text("def g():\n    from navsim.demo.a import f  # lazy\n    return f\n")
    assert find_circles(import_graph(tmp_path)) == ["navsim.demo.a -> navsim.demo.b -> navsim.demo.a"]
    (pkg / "b.py").write_text("def g():\n    from navsim.demo import a  # a submodule through its package\n")
    assert find_circles(import_graph(tmp_path)) == ["navsim.demo.a -> navsim.demo.b -> navsim.demo.a"]
    (pkg / "b.py").write_text("import navsim.demo\n")  # a submodule importing its own package
    assert find_circles(import_graph(tmp_path)) == []


def test_no_import_circle_between_modules() -> None:
    circles = find_circles(import_graph(ROOT))
    assert not circles, "import circles (untie each with one move):\n" + "\n".join(circles)


#: the longest a module of the packages may be (issue 28: a module past it does more than one job)
MAX_MODULE_LINES = 400


def test_no_module_is_over_400_lines() -> None:
    long = {str(p.relative_to(ROOT)): n for top in TOPS for p in sorted((ROOT / top).rglob("*.py"))
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split them along a seam): {long}"
