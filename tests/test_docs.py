"""The documentation: the site builds strictly, its code runs, its tables are the generated
files, every env keyword argument is documented, and the built site renders in a browser.

Independent routes: the kwargs the env accepts (``ENV_KWARGS``, from the config dataclass)
against the kwargs the docstring's table documents; the README's verdict table against the
file the benchmark writes, and that file against the benchmark's function applied to the
saved results; the code blocks against the Python interpreter; the built pages against a
real browser's rendering.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README = ROOT / "README.md"
SNIPPET = re.compile(r'^--8<-- "([^"]+)"\s*$', re.MULTILINE)
BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)
VERDICT_MARK = "<!-- verdict table: docs/results/benchmark_verdict.md -->"


def _pages() -> list[Path]:
    return sorted(p for p in DOCS.rglob("*.md") if "results" not in p.relative_to(DOCS).parts)


def _python_blocks():
    """(id, code) of every Python block of the README, the site's pages and the generated
    environment pages."""
    sources = [(README.name, README.read_text())]
    sources += [(str(p.relative_to(ROOT)), p.read_text()) for p in _pages()]
    out = []
    for name, text in sources:
        for m in BLOCK.finditer(text):
            line = text[: m.start()].count("\n") + 1
            out.append((f"{name}:{line}", m.group(1)))
    return out


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built by ``mkdocs build --strict`` (the command ``make docs`` runs)."""
    out = tmp_path_factory.mktemp("site")
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )  # fmt: skip
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-5000:]
    return out


def test_site_builds_strictly_with_every_page(site):
    """Strict mode fails on a broken link, a missing include or a docstring the API page
    cannot read; beyond that, every page of the nav is in the built site."""
    import yaml

    class _Loader(yaml.SafeLoader):
        pass

    _Loader.add_multi_constructor("", lambda loader, suffix, node: None)
    config = yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=_Loader)

    def leaves(nav):
        for item in nav:
            if isinstance(item, str):
                yield item
            else:
                for value in item.values():
                    yield from ([value] if isinstance(value, str) else leaves(value))

    pages = list(leaves(config["nav"]))
    assert len(pages) >= 14
    for page in pages:
        rel = Path(page)
        leaf = "index.html" if rel.name == "index.md" else f"{rel.stem}/index.html"
        assert (site / rel.parent / leaf).is_file(), page
    env_page = (site / "environments" / "SlipSteerRover-v0" / "index.html").read_text()
    assert "max_wheel_speed" in env_page and "prev_differential" in env_page


def test_every_env_kwarg_is_documented():
    """Every keyword argument the env accepts has a row in its docstring's table (the one
    definition the environment pages are generated from), and no row names a kwarg the env
    does not accept."""
    import rover_gym
    from rover_gym.envs.docpages import documented_kwargs
    from rover_gym.envs.rover_env import ENV_KWARGS

    for env_id in rover_gym.ENV_IDS:
        documented = documented_kwargs(env_id)
        missing = sorted(set(ENV_KWARGS) - set(documented))
        assert not missing, f"{env_id}: undocumented kwargs {missing}"
        assert not set(documented) - set(ENV_KWARGS), env_id
        assert len(documented) == len(set(documented)), f"{env_id}: a kwarg documented twice"


def test_env_pages_are_current():
    """The committed environment pages are what the generator makes of the code today
    (regenerate with ``python -m rover_gym.envs.docpages docs``)."""
    from rover_gym.envs.docpages import pages

    for rel, text in pages().items():
        path = DOCS / rel
        assert path.is_file(), f"{rel} missing: python -m rover_gym.envs.docpages docs"
        assert path.read_text() == text, f"{rel} stale: python -m rover_gym.envs.docpages docs"


def test_env_pages_follow_the_env():
    """Each environment page lists the env's own action and observation elements, in order,
    and the kwargs its id sets."""
    import gymnasium as gym

    import rover_gym
    from rover_gym.envs.docpages import env_page

    for env_id in rover_gym.ENV_IDS:
        page = env_page(env_id)
        env = gym.make(env_id)
        names = list(env.unwrapped.observation_names)
        actions = list(env.unwrapped.action_layout.names)
        env.close()
        rows = re.findall(r"^\| (\d+) \| `(\w+)` \|", page, re.MULTILINE)
        assert [n for _, n in rows] == actions + names, env_id
        for key, value in gym.spec(env_id).kwargs.items():
            assert f"`{key}={value!r}`" in page


@pytest.mark.parametrize("block", _python_blocks(), ids=lambda b: b[0])
def test_python_block_runs(block, tmp_path, monkeypatch):
    """Every Python code block of the README and the site runs as written, and uses none of
    the package's deprecated names."""
    name, code = block
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.filterwarnings("error", r"rover_gym\.\S+ is now", DeprecationWarning)
        exec(compile(code, name, "exec"), {"__name__": "__docs__"})


def test_included_files_exist_and_pages_name_their_command():
    """Every file a page includes exists, and a page that includes a generated result names
    the command that writes it."""
    for page in _pages():
        text = page.read_text()
        for m in SNIPPET.finditer(text):
            target = ROOT / m.group(1)
            assert target.is_file(), f"{page.name} includes missing {m.group(1)}"
            if "/results/" in m.group(1):
                before = text[max(0, m.start() - 600) : m.start()]
                assert re.search(r"`python (-m \S+|train\.py)[^`]*`", before), (
                    f"{page.name}: no command named before the include of {m.group(1)}"
                )


def test_readme_verdict_is_the_benchmark_file():
    """The README's verdict table equals the file the benchmark writes, and that file equals
    what the benchmark's own function makes of the saved results."""
    from benchmarks.steering import verdict_table
    from benchmarks.steering.reporting import read_csv

    readme = README.read_text()
    assert VERDICT_MARK in readme
    after = readme.split(VERDICT_MARK, 1)[1].lstrip("\n")
    table = after.split("\n\n", 1)[0].strip()
    generated = (DOCS / "results" / "benchmark_verdict.md").read_text().strip()
    assert table == generated
    assert generated == verdict_table(read_csv(DOCS / "benchmark_results.csv")).strip()


def test_readme_is_a_landing_page():
    """At most about 200 lines, nothing dated, no commit hashes, and links into the site."""
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    assert not re.search(r"\b20\d\d-\d\d-\d\d\b", text), "a date in the README"
    assert not re.search(r"\bcommit [0-9a-f]{7,}\b", text), "a commit hash in the README"
    assert "docs/" in text


def test_no_file_names_anything_outside_the_repository():
    """The project stands on its own: no file points to the internal spec files or to
    folders outside the repository."""
    pattern = re.compile(r"MODEL\.md|RELIABILITY(\.md| item)|STYLE\.md|\.\./shared")
    offenders = []
    for path in ROOT.rglob("*"):
        parts = path.relative_to(ROOT).parts
        if any(p.startswith(".") or p in {"site", "build"} or p.endswith(".egg-info")
               for p in parts):  # fmt: skip
            continue
        if path.suffix in {".py", ".md", ".yml", ".yaml", ".toml", ".txt", ".cfg"} or (
            path.name == "Makefile"
        ):
            text = path.read_text(errors="ignore")
            if path.name != "test_docs.py" and pattern.search(text):
                offenders.append(str(path.relative_to(ROOT)))
    assert not offenders, offenders


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.mark.parametrize("page", ["index.html", "environments/SlipSteerRover-v0/index.html"])
def test_site_renders_in_a_headless_browser(site, page, tmp_path):
    """The built page opened in headless Chromium gives a screenshot that is not blank:
    many distinct colours and dark text on the light background."""
    browser = _browser()
    if browser is None:
        pytest.skip("no Chromium: `apt-get install chromium` (make setup tries it as root)")
    shot = tmp_path / "shot.png"
    run = subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         "--window-size=1200,900", f"--screenshot={shot}", (site / page).as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 0 and shot.is_file(), run.stderr[-2000:]
    import matplotlib.image as mpimg

    pixels = mpimg.imread(shot)[..., :3]
    assert pixels.shape[0] >= 800 and pixels.shape[1] >= 1100
    colours = np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 50, "a blank page"
    dark = np.mean(pixels.mean(axis=2) < 0.3)
    assert 0.001 < dark < 0.5, f"{dark:.4f} of the page dark: no text, or nothing but dark"
