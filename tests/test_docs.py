"""The README is the front door and the docs/ pages hold the rest: README.md at most 150 lines, every relative
link of README.md, BENCHMARKS.md, docs/*.md and the package READMEs resolving to a file, and docs/layout.md naming
exactly the tree (read as text; nothing of navsim is imported)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 150
LAYOUT_ROOTS = ("navsim", "algorithms", "channels", "cli", "paper_figures")
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_CODE_BLOCK = re.compile(r"^```.*?^```", re.M | re.S)
_PATH = re.compile(r"`((?:" + "|".join(LAYOUT_ROOTS) + r")/[A-Za-z0-9_./-]*)`")


def _pages() -> list[Path]:
    """README.md, BENCHMARKS.md, docs/*.md and the package READMEs (paper_figures/output/README.md among them)."""
    package_readmes = sorted(f for top in LAYOUT_ROOTS for f in (ROOT / top).rglob("README.md"))
    return [ROOT / "README.md", ROOT / "BENCHMARKS.md", *sorted((ROOT / "docs").glob("*.md")), *package_readmes]


def relative_links(text: str) -> list[str]:
    """The file part of every relative markdown link of ``text`` (code blocks left out; URLs and pure anchors
    skipped)."""
    links = []
    for target in _LINK.findall(_CODE_BLOCK.sub("", text)):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue
        links.append(target.split("#", 1)[0])
    return links


def layout_expected(root: Path) -> set[str]:
    """Every package directory (``dir/``, one holding ``__init__.py``) and every top-level module (``dir/x.py``,
    ``__init__.py`` aside) under the layout roots."""
    expected = set()
    for top in LAYOUT_ROOTS:
        for init in (root / top).rglob("__init__.py"):
            package = init.parent.relative_to(root).as_posix()
            if package != top:
                expected.add(package + "/")
        expected.update(f.relative_to(root).as_posix() for f in (root / top).glob("*.py") if f.name != "__init__.py")
    return expected


def layout_named(text: str) -> set[str]:
    """Every path under a layout root that ``text`` names in backticks."""
    return set(_PATH.findall(text))


def test_readme_is_short():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines (limit {README_MAX_LINES})"


def test_every_relative_link_resolves():
    broken = []
    for page in _pages():
        for target in relative_links(page.read_text(encoding="utf-8")):
            if not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert not broken, broken


def test_link_finder_sees_links_and_skips_urls():
    text = "[a](docs/x.md#part) ![f](img.png) [u](https://e.org) [s](#here)\n```\n[c](in_code.md)\n```\n"
    assert relative_links(text) == ["docs/x.md", "img.png"]


def test_layout_names_the_tree_and_nothing_else():
    named = layout_named((ROOT / "docs" / "layout.md").read_text(encoding="utf-8"))
    missing = sorted(layout_expected(ROOT) - named)
    absent = sorted(p for p in named if not (ROOT / p).exists())
    assert not missing, f"docs/layout.md does not name: {missing}"
    assert not absent, f"docs/layout.md names what does not exist: {absent}"


def test_layout_check_sees_a_module_left_out(tmp_path):
    for rel in ("navsim/__init__.py", "navsim/files.py", "navsim/env/__init__.py", "cli/main.py"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("")
    assert layout_expected(tmp_path) == {"navsim/files.py", "navsim/env/", "cli/main.py"}
    assert layout_named("`navsim/files.py` and `navsim/env/` but not navsim/geometry.py") == {
        "navsim/files.py", "navsim/env/"}
