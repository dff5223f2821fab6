"""The documentation site builds strictly (``make docs``), and strict means strict.

The build runs ``mkdocs build --strict`` on mkdocs.yml into a temporary folder: a broken
link, an unknown anchor, a page of docs/ left out of the nav or an API reference that does
not resolve fails it. A second, one-page build from the same configuration checks that a
broken link really fails it.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MKDOCS = [sys.executable, "-m", "mkdocs", "build", "--strict"]
ENV = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run([*MKDOCS, "-f", str(REPO / "mkdocs.yml"), "--site-dir", str(out)],
                          cwd=REPO, env=ENV, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "WARNING" not in done.stderr, done.stderr
    return out


def test_every_page_is_built_and_in_the_nav(site):
    config = (REPO / "mkdocs.yml").read_text(encoding="utf-8")
    nav = set(re.findall(r"^\s*- (?:[^:\n]+: )?(\S+\.md)\s*$", config, flags=re.M))
    pages = {p.name for p in (REPO / "docs").glob("*.md")}
    assert pages == nav, (pages - nav, nav - pages)
    for page in pages:
        assert (site / page.replace(".md", ".html")).is_file(), page


def test_the_api_reference_comes_from_the_docstrings(site):
    from orbitland_viz.testing.app import OrbitlandApp

    html = (site / "api.html").read_text(encoding="utf-8")
    for name in ("orbitland_viz.pipeline.run", "OrbitlandApp", "assert_image_close",
                 "solve_periodic_riccati", "create_app"):
        assert name in html, name
    first_line = OrbitlandApp.set.__doc__.strip().splitlines()[0]
    assert first_line.replace("’", "'") in html.replace("&#39;", "'").replace("&quot;", '"')


def test_the_dashboard_page_shows_every_tab(site):
    html = (site / "dashboard.html").read_text(encoding="utf-8")
    for tab in ("plots", "phase", "design", "touchdown", "basin", "map", "robustness"):
        image = REPO / "docs" / "img" / f"tab_{tab}.png"
        assert image.read_bytes()[:4] == b"\x89PNG" and f"img/tab_{tab}.png" in html


def test_a_broken_link_fails_the_strict_build(tmp_path):
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "index.md").write_text("# One page\n\nSee [nowhere](missing.md).\n")
    (tmp_path / "mkdocs.yml").write_text(
        f"INHERIT: {REPO / 'mkdocs.yml'}\ndocs_dir: {docs}\nnav:\n  - Home: index.md\n")
    done = subprocess.run([*MKDOCS, "-f", str(tmp_path / "mkdocs.yml"), "--site-dir",
                           str(tmp_path / "site")], cwd=tmp_path, env=ENV,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode != 0 and "missing.md" in done.stderr, done.stderr


def test_readme_opens_with_the_two_commands_and_links_into_the_docs():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert readme.startswith("# orbitland_viz\n\n```sh\nmake run ")
    assert "\nmake test " in readme.split("```")[1]
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", readme)
    assert links and all((REPO / link).is_file() for link in links), links
    assert len(re.findall(r"!\[", readme)) == 1  # one screenshot
