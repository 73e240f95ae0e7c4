"""The house rules of the source tree, read from the source itself: no private name read
across modules, no circle in the import graph, modules of one purpose (at most about 500
lines unless the module says why it is one thing), and no timing from one machine in a
comment or docstring of the package."""

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("rover_gym", "agents", "benchmarks")
MAX_LINES = 500
# a longer module says why in its docstring, in a sentence starting with this
LONG_MARK = "One module:"


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _package_of(name: str, path: Path) -> str:
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def _resolve(node: ast.ImportFrom, name: str, path: Path) -> str:
    if not node.level:
        return node.module or ""
    base = _package_of(name, path).split(".")
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _is_private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def _imports(name: str, path: Path, top_level_only: bool):
    """(imported module, imported names) of each import statement of a module."""
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    for node in nodes:
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, []
        elif isinstance(node, ast.ImportFrom):
            yield _resolve(node, name, path), [alias.name for alias in node.names]


def test_no_module_imports_a_private_name_of_another_top_package_or_module():
    """``from x import _y`` reads a private name of another module; a private module
    (``rover_gym._jit``) serves its own top package only."""
    found = []
    for name, path in MODULES.items():
        top = name.split(".")[0]
        for module, names in _imports(name, path, top_level_only=False):
            if module.split(".")[0] not in PACKAGES:
                continue
            if any(_is_private(p) for p in module.split(".")) and module.split(".")[0] != top:
                found.append(f"{name}: imports {module}")
            for imported in names:
                if _is_private(imported) and f"{module}.{imported}" not in MODULES:
                    found.append(f"{name}: imports {module}.{imported}")
                elif _is_private(imported) and top != module.split(".")[0]:
                    found.append(f"{name}: imports {module}.{imported}")
    assert not found, "\n".join(found)


def _graph() -> dict[str, set[str]]:
    """Module-level imports between the project's modules (``from a import b`` with ``a.b``
    a module is an edge to ``a.b``)."""
    graph = {name: set() for name in MODULES}
    for name, path in MODULES.items():
        for module, names in _imports(name, path, top_level_only=True):
            targets = [f"{module}.{n}" for n in names if f"{module}.{n}" in MODULES]
            if len(targets) < len(names) or not names:
                targets.append(module)
            graph[name] |= {t for t in targets if t in MODULES and t != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_the_import_graph_has_no_circle():
    graph = _graph()
    assert "rover_gym.physics.dynamics" in graph["rover_gym.envs.kernels.rhs"]  # edges are read
    assert _cycles(graph) == []


@pytest.mark.parametrize("name", sorted(MODULES))
def test_a_module_over_500_lines_says_why_it_is_one_thing(name):
    path = MODULES[name]
    lines = len(path.read_text().splitlines())
    if lines <= MAX_LINES:
        return
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    assert LONG_MARK in doc, f"{name}: {lines} lines and no '{LONG_MARK} ...' in its docstring"


# a time or a speed-up from one machine: "2 us", "0.1 ms", "1.7x faster", "45 instead of 19"
TIMING = re.compile(
    r"\b\d+(\.\d+)?\s?(ns|us|µs|ms)\b"
    r"|\b\d+(\.\d+)?\s?x (faster|slower)\b"
    r"|\b\d+(\.\d+)?\s?% (faster|slower)\b"
    r"|\b\d+(\.\d+)? (instead of|vs\.?|against) \d+(\.\d+)? ?(ns|us|ms|s)?\b"
)


def _comments_and_docstrings(path: Path):
    text = path.read_text()
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.COMMENT:
            yield tok.start[0], tok.string
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                yield node.body[0].lineno, doc


def test_the_timing_pattern_sees_timings_and_not_physics():
    assert TIMING.search("costs about 2 us of a 15 us step")
    assert TIMING.search("(1.7x faster kernels)") and TIMING.search("measured 45 instead of 19")
    assert not TIMING.search("RK4 substeps per control period (0.025 s), 0.1 m spacing")


@pytest.mark.parametrize("package", ["rover_gym", "agents"])
def test_no_machine_timing_in_a_comment_or_docstring(package):
    found = [
        f"{path.relative_to(ROOT)}:{line}: {TIMING.search(text).group(0)!r}"
        for path in sorted((ROOT / package).rglob("*.py"))
        for line, text in _comments_and_docstrings(path)
        if TIMING.search(text)
    ]
    assert not found, "\n".join(found)
