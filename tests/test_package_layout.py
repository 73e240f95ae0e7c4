"""The package layout page names every folder and module of the layered packages, and
nothing that is not there (its tree is read here, not kept in a second list)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "layout.md"
LAYERED = ("rover_gym/physics", "rover_gym/analysis", "rover_gym/envs")


def _tree() -> set[str]:
    """The paths of the page's tree: two spaces of indent a level."""
    block = re.search(r"```\n(.*?)```", PAGE.read_text(), re.S).group(1)
    parents: list[str] = []
    paths = set()
    for line in block.splitlines():
        match = re.match(r"( *)([\w.]+/|[\w]+\.py)(?=\s|$)", line)
        if not match:
            continue
        depth = len(match.group(1)) // 2
        parents[depth:] = [match.group(2).rstrip("/")]
        paths.add("/".join(parents))
    return paths


def test_every_path_of_the_page_exists():
    tree = _tree()
    assert "rover_gym/physics/tires.py" in tree  # the parser reads nested entries
    missing = sorted(p for p in tree if not (ROOT / p).exists())
    assert not missing, missing


def test_every_module_of_the_layered_folders_is_on_the_page():
    tree = _tree()
    modules = {
        str(p.relative_to(ROOT))
        for folder in LAYERED
        for p in (ROOT / folder).glob("*.py")
        if not p.name.startswith("_")
    }
    folders = {
        str(p.parent.relative_to(ROOT))
        for top in ("rover_gym", "agents", "benchmarks")
        for p in (ROOT / top).glob("*/__init__.py")
    }
    assert not sorted((modules | folders) - tree), sorted((modules | folders) - tree)
